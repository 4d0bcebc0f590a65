"""The course-keeping co-simulation with a position, a current and a route: what TrackKeeping steps.

:class:`TrackSim` composes :class:`envs.cosim.CoSim` (the ships' hull, gear, waves and compass,
unchanged) and adds each ship's position, north and east of the route's origin, m: after every step
it is advanced by the exact chord of the step's turn (plant.kinematics.chord: exact for a constant
rate of turn over the step) plus the current's drift (its velocity times dt; no sway of the turn).
Each ship follows the legs of its route: the active leg becomes the next one at its wheel-over
point (R tan(abs(dchi) / 2) + reach before the waypoint, envs.route), and the ordered course of the
co-simulation (``ref``, what the compass's course error is measured from) is the active leg's
bearing, set before each step. The step's cost adds the cross-track term

    cost_track = weight * integral over the step of (e / L)^2 dt,

e the cross-track error (m, on the leg active during the step, linear in time over the step: the
integral (e0^2 + e0 e1 + e1^2) dt / 3), L the length scale (m).

The episode's draws. With a given route every ship starts on its first waypoint (moved across the
track by the drawn offset) heading along the first leg. Without one every ship sails its own
straight track: the bearing is the co-simulation's drawn ordered course, the initial heading its
drawn initial heading (envs.Scenario), the ship starts the drawn cross-track offset off the track.
The offset, the current's speed and the direction it comes from are drawn uniform in their ranges from
one block of the ship's counter-based stream (envs.streams, purpose TRACK = 2, index 0), so a
ship draws the same whether stepped alone or in a batch. The per-step arithmetic runs in one
compiled loop over the ships (numba), each ship's numbers on their own, for the same bits in any
batch.

The waves: the co-simulation computes the waves' encounter with the ordered course at the reset
(the first leg's bearing); on later legs the ship meets them from another side, which the wave
gains do not follow (envs.cosim: exact while the ship holds its course).

Source: T. I. Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed. (2021),
2.2 and 10.3 (kinematics, currents), 12.4 (path following, cross-track error).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

import plant
from compass import compiled
from compass._checks import real_scalar
from compass.frames import wrap
from plant.kinematics import chord

from . import compilation, kernel, streams
from .config import CourseKeepingConfig, Scenario, _interval
from .cosim import INFO_KEYS, OBS_SIZE, CoSim, StepOutput
from .route import Route

_jit = compilation.njit(nogil=True, error_model="numpy")
_inline = compilation.njit(nogil=True, error_model="numpy", inline="always")
_wrap = compiled.jit(wrap, _inline)
_chord = _inline(chord)

TRACK = np.uint64(2)
"""Counter purpose (envs.streams) of a ship's track draws at a reset: offset, current speed, direction."""

TRACK_KEYS = ("north", "east", "cross_track", "along_track", "leg", "waypoints_reached", "cost_track")
"""The info keys TrackKeeping adds (m; the leg's index and the waypoints reached as floats; rad^2 s)."""

TRACK_INFO_KEYS = INFO_KEYS + TRACK_KEYS
"""All info keys of TrackKeeping, in order."""

TRACK_OBS = ("cross_track", "along_track", "to_go", "sin_change", "cos_change", "sin_next_change",
             "cos_next_change")
"""The observations TrackKeeping appends to CourseKeeping's six (see TrackKeepingEnv)."""

OBS_TRACK_SIZE = OBS_SIZE + len(TRACK_OBS)

CROSS_TRACK_BOUND = 50.0
"""Bound of observation 6, the cross-track error / L (50 ship lengths for the default L)."""

TO_GO_BOUND = 100.0
"""Bound of observations 7 and 8, the distance along the leg and to its wheel-over point (or the last
waypoint), / L."""

DEFAULT_TURN_RADIUS = 1000.0
"""Default turn radius of the wheel-over, m (the Mariner turns on 603 m hard over, the least radius
TrackSettings takes for it)."""

_BASE_ROWS = len(kernel.INFO_FIELDS)
_REWARD = kernel.INFO_FIELDS.index("reward")
_BASE_INFO = len(INFO_KEYS)
_ORDERED = INFO_KEYS.index("ordered_course")
_TRUE_HEADING = INFO_KEYS.index("true_heading")
_TRUE_ERROR = INFO_KEYS.index("true_error")
_COMPASS_HEADING = INFO_KEYS.index("compass_heading")
_COMPASS_ERROR = INFO_KEYS.index("compass_error")


def _range(name: str, value: object, unit: str, *, nonnegative: bool = False) -> tuple[float, float]:
    """A number or a (low, high) range, as (low, high) floats, or an error naming ``name``."""
    if isinstance(value, Sequence) and not isinstance(value, str | bytes):
        return _interval(f"{name} ({unit})", value, nonnegative=nonnegative)
    v = real_scalar(name, value, nonnegative=nonnegative)
    return v, v


@dataclass(frozen=True)
class TrackSettings:
    """What TrackKeeping adds to CourseKeeping's configuration, resolved and validated.

    Build it with :meth:`from_keywords` (what the environments do with their track keywords).

    Parameters
    ----------
    route : Route or None
        The route every episode sails, or None for a straight track of its own per episode.
    current_speed : (float, float)
        The current's speed range, m/s (drawn uniform; equal ends fix it).
    current_from : (float, float)
        The range of the direction it comes FROM, rad (it sets towards that + pi).
    cross_track_offset : (float, float)
        The initial cross-track offset's range, m (positive: to starboard of the track).
    turn_radius : float
        The preset turn radius of the wheel-over, m.
    reach : float
        The distance a ship runs on after the wheel-over before it turns, m.
    track_weight : float
        The weight of the cross-track term of the cost (dimensionless).
    track_scale : float
        The length scale L of the cross-track term and of observations 6 and 7, m.
    """

    route: Route | None
    current_speed: tuple[float, float]
    current_from: tuple[float, float]
    cross_track_offset: tuple[float, float]
    turn_radius: float
    reach: float
    track_weight: float
    track_scale: float

    @classmethod
    def from_keywords(cls, config: CourseKeepingConfig, *, route: Route | None = None,
                      current_speed: float | tuple[float, float] = (0.0, 0.5),
                      current_from: float | tuple[float, float] = (0.0, 2.0 * math.pi),
                      cross_track_offset: float | tuple[float, float] | None = None,
                      turn_radius: float = DEFAULT_TURN_RADIUS, reach: float | None = None,
                      track_weight: float = 1.0, track_scale: float | None = None) -> TrackSettings:
        """The track keywords checked against the ship of ``config`` (documented in TrackKeepingEnv)."""
        if route is not None and not isinstance(route, Route):
            raise TypeError(f"route must be an envs.Route or None, got {type(route).__name__}")
        ship = config.ship
        speed = _range("current_speed", current_speed, "m/s", nonnegative=True)
        if speed[1] >= ship.speed:
            raise ValueError(f"current_speed must stay below the ship's speed ({ship.speed:g} m/s: a current "
                             f"as fast sets the ship back along its track), got {current_speed!r}")
        direction = _range("current_from", current_from, "rad")
        if cross_track_offset is None:
            cross_track_offset = 0.0 if route is not None else (-2.0 * ship.length, 2.0 * ship.length)
        offset = _range("cross_track_offset", cross_track_offset, "m")
        radius = real_scalar("turn_radius", turn_radius, positive=True)
        hard_over = plant.steady_rate_of_turn(ship, ship.gear.rudder_limit)
        if math.isfinite(hard_over) and radius < ship.speed / abs(hard_over):
            raise ValueError(f"turn_radius must be at least the radius the ship turns on hard over "
                             f"({ship.speed / abs(hard_over):.0f} m: its steady turn at the rudder limit), "
                             f"got {turn_radius!r}")
        reach_ = ship.length if reach is None else real_scalar("reach", reach, nonnegative=True)
        weight = real_scalar("track_weight", track_weight, nonnegative=True)
        scale = ship.length if track_scale is None else real_scalar("track_scale", track_scale, positive=True)
        if route is not None:
            switch = route.wheel_over_along_track(radius, reach_)
            if (switch[:-1] < 0.0).any():
                k = int(np.flatnonzero(switch[:-1] < 0.0)[0])
                raise ValueError(f"turn_radius={radius:g} m with reach {reach_:g} m puts the wheel-over "
                                 "point "
                                 f"of waypoint {k + 1} ({route.names[k + 1]}) before the start of leg "
                                 f"{k} "
                                 f"({route.lengths[k]:.0f} m long): give a smaller turn_radius")
        return cls(route, speed, direction, offset, radius, reach_, weight, scale)

    @staticmethod
    def scenario_of(route: Route) -> Scenario:
        """The co-simulation's scenario a route fixes: the heading and course along its first leg."""
        return Scenario.fixed(route.bearing(0), 0.0)


class TrackStepOutput(StepOutput):
    """What TrackSim's step or reset returns: envs.cosim.StepOutput with the track's observations
    (n, 13) and info rows (TRACK_INFO_KEYS); its reward row holds the track's reward."""

    __slots__ = ()

    @property
    def info(self) -> dict[str, NDArray[np.float64]]:
        """The info arrays, (n,) each."""
        if self._info is None:
            m = self.matrix
            self._info = dict(zip(INFO_KEYS, m[:_BASE_INFO], strict=True))
            self._info.update(zip(TRACK_KEYS, m[_BASE_ROWS:], strict=True))
        return self._info

    @property
    def floats(self) -> dict[str, float]:
        """The first ship's info as Python floats (a new dict)."""
        column = self.matrix[:, 0].tolist()
        out = dict(zip(INFO_KEYS, column[:_BASE_INFO], strict=True))
        out.update(zip(TRACK_KEYS, column[_BASE_ROWS:], strict=True))
        return out


@_jit
def _track_uniforms(keys, episodes, rows, out):
    """The track's three uniforms of the episodes starting now for the ships ``rows`` (into out[j])."""
    for j in range(len(rows)):
        i = rows[j]
        block = streams.philox(np.uint64(0), episodes[i], TRACK, np.uint64(0), keys[0, i], keys[1, i])
        for q in range(3):
            out[j, q] = streams.uniform(block[q])


@_inline
def _load_leg(i, k, route, legs, leg):
    """Make leg ``k`` of the route ship i's active leg (the rows of TrackSim._legs)."""
    leg[i] = k
    legs[0, i], legs[1, i], legs[2, i] = route[0, k], route[1, k], route[2, k]
    legs[3, i], legs[4, i], legs[5, i], legs[6, i] = route[3, k], route[4, k], route[5, k], route[6, k]


@_inline
def _along_cross(n, e, legs, i):
    dn, de = n - legs[0, i], e - legs[1, i]
    c, s = math.cos(legs[2, i]), math.sin(legs[2, i])
    return dn * c + de * s, -dn * s + de * c


@_jit
def _reset_ships(rows, u, heading, course, ranges, route, given, track_length, pos, legs, leg, flags,
                 velocity):
    """Start the episodes of ships ``rows`` from their track uniforms ``u`` (module docstring)."""
    for j in range(len(rows)):
        i = rows[j]
        offset = ranges[0] + (ranges[1] - ranges[0]) * u[j, 0]
        speed = ranges[2] + (ranges[3] - ranges[2]) * u[j, 1]
        came = ranges[4] + (ranges[5] - ranges[4]) * u[j, 2]
        velocity[0, i], velocity[1, i] = -speed * math.cos(came), -speed * math.sin(came)
        if given:
            _load_leg(i, 0, route, legs, leg)
            b = legs[2, i]
            pos[0, i] = legs[0, i] - offset * math.sin(b)
            pos[1, i] = legs[1, i] + offset * math.cos(b)
        else:
            b = course[j]
            leg[i] = 0
            legs[0, i], legs[1, i], legs[2, i] = offset * math.sin(b), -offset * math.cos(b), b
            legs[3, i], legs[4, i], legs[5, i], legs[6, i] = track_length, math.inf, 0.0, 0.0
            pos[0, i] = 0.0
            pos[1, i] = 0.0
        flags[0, i] = 0.0  # the last waypoint passed
        pos[2, i] = heading[j]
        pos[3, i] = _along_cross(pos[0, i], pos[1, i], legs, i)[1]


@_jit
def _finish(rows, stepping, state, dt, speed, route, last, pos, legs, leg, flags, velocity, weight, scale,
            error_bound, base_obs, base_matrix, obs, matrix):
    """Advance the positions of ships ``rows`` over the step just made (``stepping``), switch their legs,
    and write the observations and info rows of TrackSim (module docstring)."""
    k_obs = base_obs.shape[1]
    for j in range(len(rows)):
        i = rows[j]
        psi = state[0, i]
        cost = 0.0
        if stepping:
            dn, de = _chord(pos[2, i], psi, dt, speed)
            pos[0, i] += dn + velocity[0, i] * dt
            pos[1, i] += de + velocity[1, i] * dt
            pos[2, i] = psi
            y0 = pos[3, i]
            y1 = _along_cross(pos[0, i], pos[1, i], legs, i)[1]
            cost = weight * dt * (y0 * y0 + y0 * y1 + y1 * y1) / (3.0 * scale * scale)
        along, cross = _along_cross(pos[0, i], pos[1, i], legs, i)
        old = legs[2, i]
        while along >= legs[4, i] and leg[i] < last:
            _load_leg(i, leg[i] + 1, route, legs, leg)
            along, cross = _along_cross(pos[0, i], pos[1, i], legs, i)
        if leg[i] == last and along >= legs[3, i] and last >= 0:
            flags[0, i] = 1.0
        pos[3, i] = cross
        for q in range(k_obs):
            obs[j, q] = base_obs[j, q]
        for r in range(base_matrix.shape[0]):
            matrix[r, j] = base_matrix[r, j]
        b = legs[2, i]
        if b != old:  # the step's errors were measured from the old leg: from the new one now
            ce = _wrap(base_matrix[_COMPASS_HEADING, j] - b)
            matrix[_ORDERED, j] = b
            matrix[_TRUE_ERROR, j] = _wrap(base_matrix[_TRUE_HEADING, j] - b)
            matrix[_COMPASS_ERROR, j] = ce
            obs[j, 0] = min(max(ce, -error_bound), error_bound)
        to_go = (legs[4, i] if legs[4, i] < math.inf else legs[3, i]) - along
        obs[j, k_obs] = min(max(cross / scale, -CROSS_TRACK_BOUND), CROSS_TRACK_BOUND)
        obs[j, k_obs + 1] = min(max(along / scale, -TO_GO_BOUND), TO_GO_BOUND)
        obs[j, k_obs + 2] = min(max(to_go / scale, -TO_GO_BOUND), TO_GO_BOUND)
        obs[j, k_obs + 3] = math.sin(legs[6, i])
        obs[j, k_obs + 4] = math.cos(legs[6, i])
        obs[j, k_obs + 5] = math.sin(legs[5, i])
        obs[j, k_obs + 6] = math.cos(legs[5, i])
        t = _BASE_ROWS
        matrix[t, j], matrix[t + 1, j], matrix[t + 2, j] = pos[0, i], pos[1, i], cross
        matrix[t + 3, j], matrix[t + 4, j] = along, float(leg[i])
        matrix[t + 5, j] = float(leg[i]) + flags[0, i]
        matrix[t + 6, j] = cost
        matrix[_REWARD, j] = base_matrix[_REWARD, j] - cost


class TrackSim:
    """N co-simulated ships with positions, currents and routes (the module's docstring).

    Parameters
    ----------
    config : CourseKeepingConfig
        The co-simulation's configuration (its scenario the one :meth:`TrackSettings.scenario_of` gives
        when a route is set).
    settings : TrackSettings
        The track's.
    n : int
        Number of ships.
    """

    def __init__(self, config: CourseKeepingConfig, settings: TrackSettings, n: int) -> None:
        if config.turn is not None or config.course_schedule:
            raise ValueError(f"turn={config.turn!r} and course_schedule={config.course_schedule!r} are "
                             "course keeping's: on a track the route sets the ordered course (each leg's "
                             "bearing) and turn_radius the turns; give neither")
        self.cosim = CoSim(config, n)
        self.info_keys = TRACK_INFO_KEYS
        self.settings = s = settings
        self.n = n
        self.dt = config.dt
        self.obs_high = np.concatenate((self.cosim.obs_high, np.array(
            [CROSS_TRACK_BOUND, TO_GO_BOUND, TO_GO_BOUND, 1.0, 1.0, 1.0, 1.0], dtype=np.float32)))
        self.obs_low = -self.obs_high
        self._error_bound = float(self.cosim.obs_high[0])
        self._ranges = np.array([*s.cross_track_offset, *s.current_speed, *s.current_from])
        route = s.route
        if route is not None:
            legs = route.legs
            switch = route.wheel_over_along_track(s.turn_radius, s.reach)
            change = np.array([route.course_change(k + 1) for k in range(legs - 1)] + [0.0])
            self._route = np.array([route.north_m[:-1], route.east_m[:-1], route.bearings, route.lengths,
                                    switch, change, np.concatenate(([0.0], change[:-1]))])
            self._last = legs - 1
        else:
            self._route = np.zeros((7, 1))
            self._last = 0
        self._pos = np.zeros((4, n))  # north, east, the heading at the last step (rad), the cross-track
        # the active leg: start north, east, bearing, length, switch (along-track), the course change at its
        # end waypoint and at its start waypoint
        self._legs = np.zeros((7, n))
        self._leg = np.zeros(n, dtype=np.int64)
        self._flags = np.zeros((1, n))
        self._velocity = np.zeros((2, n))  # the current's, north and east, m/s
        self._u = np.zeros((n, 3))

    @property
    def config(self) -> CourseKeepingConfig:
        """The co-simulation's configuration."""
        return self.cosim.config

    @config.setter
    def config(self, value: CourseKeepingConfig) -> None:
        self.cosim.config = value

    @property
    def current(self) -> NDArray[np.float64]:
        """The ships' currents (north, east), m/s, shape (2, N) (a copy)."""
        return self._velocity.copy()

    def _track_length(self) -> float:
        """The length of a drawn straight track: longer than any episode sails."""
        c = self.cosim.config
        return 2.0 * (c.ship.speed + self.settings.current_speed[1]) * c.episode_duration + 1.0

    def _finish(self, rows: NDArray[np.int64], stepping: bool, out) -> TrackStepOutput:
        k = len(rows)
        obs = np.empty((k, OBS_TRACK_SIZE), dtype=np.float32)
        matrix = np.empty((_BASE_ROWS + len(TRACK_KEYS), k))
        s = self.settings
        speed = float(self.cosim.config.ship.speed)
        _finish(rows, stepping, self.cosim._state_rows, self.dt, speed, self._route, self._last, self._pos,
                self._legs, self._leg, self._flags, self._velocity, s.track_weight, s.track_scale,
                self._error_bound, out.observation, out.matrix, obs, matrix)
        # the ordered course of the next step: the active leg's bearing
        self.cosim.ordered_course[rows] = self._legs[2, rows]
        return TrackStepOutput(obs, matrix)

    def reset(self, rows: NDArray[np.intp], seeds: int | Sequence[int | None] | None = None
              ) -> TrackStepOutput:
        """Start new episodes for ships ``rows`` (as CoSim.reset), with their positions and tracks."""
        rows = np.asarray(rows, dtype=np.int64)
        out = self.cosim.reset(rows, seeds)
        c = self.cosim
        u = self._u[:len(rows)]
        _track_uniforms(c._keys, c._episodes, rows, u)
        info = out.info
        _reset_ships(rows, u, c._state[0, rows], info["ordered_course"], self._ranges, self._route,
                     self.settings.route is not None, self._track_length(), self._pos, self._legs, self._leg,
                     self._flags, self._velocity)
        return self._finish(rows, False, out)

    def step(self, action: NDArray[np.float64]) -> TrackStepOutput:
        """Advance every ship by dt with rudder commands ``action`` (as CoSim.step)."""
        out = self.cosim.step(action)
        return self._finish(self.cosim._all, True, out)

    @property
    def common_steps(self) -> int | None:
        """As CoSim.common_steps."""
        return self.cosim.common_steps

    def truncated(self, max_steps: int) -> NDArray[np.bool_]:
        """As CoSim.truncated."""
        return self.cosim.truncated(max_steps)
