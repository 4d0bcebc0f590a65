"""Where the compass's deviation puts the ship: a route sailed in heading mode against track mode.

A route is sailed on lubberline/TrackKeeping-v0 (envs.TrackKeepingVectorEnv) by the tuned PD
autopilot on the magnetic compass, in two modes (autopilot.control.guidance.TrackPolicy): heading
mode (the course set from the chart, each leg's bearing, steered on the compass: its deviation and
heeling error uncorrected) and track mode (ILOS on the ship's position). Both turn onto the next leg
at the preset radius from the same wheel-over points. What the study reports per run is the
cross-track error on the legs, each leg measured from the end of the turn onto it (where the turn's
circle meets the leg, R tan(abs(dchi) / 2) past the waypoint; the first leg from its start) up to the
next wheel-over point (the last leg up to its last waypoint): its RMS and maximum, and the
waypoints reached (envs.TrackKeepingEnv's count).

The study runs per deviation card (none: a ship without magnetism; card B 6 deg: B = 6 deg alone,
J = 1), sea (calm, moderate: plant.sea_states) and current (none, or one of a given speed and
direction), for both modes.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

import compass
import envs
import plant

from ..control.controller import PDAutopilot
from ..control.guidance import TrackPolicy, reach, track_policy

MODES = ("heading", "track")
"""The two modes: the chart's course steered on the compass, and ILOS track control."""

CARDS: dict[str, dict[str, float] | None] = {
    "none": None,
    "card B 6 deg": {"A": 0.0, "B": 6.0, "C": 0.0, "D": 0.0, "E": 0.0, "J": 1.0},
}
"""The study's deviation cards: none (no ship magnetism) and B = 6 deg alone."""

MARGIN = 180.0
"""Seconds sailed beyond the route's length at the ship's speed (to pass the last waypoint)."""


@dataclasses.dataclass(frozen=True)
class RouteRun:
    """One route sailed: the step-by-step record and its figures.

    Parameters
    ----------
    info : dict of str to ndarray
        TrackKeeping's info keys, one value per step (the reset's first), float64 (steps + 1,).
    desired_offset : ndarray
        The ordered heading off the active leg's bearing, rad, per step (the policy's, before it acts;
        the last one after the last step).
    route : envs.Route
        The route.
    turn_radius : float
        R, m.
    mode : str
        "heading" or "track".
    """

    info: dict[str, NDArray[np.float64]]
    desired_offset: NDArray[np.float64]
    route: envs.Route
    turn_radius: float
    mode: str

    @property
    def on_legs(self) -> NDArray[np.bool_]:
        """Which steps count: on a leg from the end of the turn onto it (the module docstring)."""
        leg = self.info["leg"].astype(int)
        along = self.info["along_track"]
        r = self.route
        start = np.array([0.0] + [r.turn_distance(k, self.turn_radius) for k in range(1, r.legs)])
        end = np.where(leg == r.legs - 1, r.lengths[-1], np.inf)
        return (along >= start[leg]) & (along <= end[leg])

    @property
    def cross_track_rms(self) -> float:
        """RMS of the cross-track error on the legs, m."""
        e = self.info["cross_track"][self.on_legs]
        return float(np.sqrt(np.mean(e * e))) if e.size else math.nan

    @property
    def cross_track_max(self) -> float:
        """Largest abs(cross-track error) on the legs, m."""
        e = self.info["cross_track"][self.on_legs]
        return float(np.max(np.abs(e))) if e.size else math.nan

    @property
    def waypoints_reached(self) -> int:
        """Waypoints reached (the environment's count at the end)."""
        return int(self.info["waypoints_reached"][-1])


def route_keywords(route: envs.Route, ship: plant.Ship, controller: PDAutopilot, *,
                   turn_radius: float = envs.track_sim.DEFAULT_TURN_RADIUS, current_speed: float = 0.0,
                   current_from: float = 0.0, **env_keywords: Any) -> dict[str, Any]:
    """The keywords of TrackKeeping for ``route``: the ship, the current, R, the reach of ``controller``'s
    loop (autopilot.control.guidance.reach), an episode as long as the route (plus MARGIN)."""
    duration = float(np.sum(route.lengths)) / max(ship.speed - current_speed, 0.1 * ship.speed) + MARGIN
    kw = {"ship": ship, "route": route, "current_speed": current_speed, "current_from": current_from,
          "turn_radius": turn_radius, "reach": reach(ship.speed, ship.steering.K, controller),
          "episode_duration": duration}
    kw.update(env_keywords)
    return kw


def sail(policy: TrackPolicy, env_keywords: Mapping[str, Any], seed: int, mode: str = "track") -> RouteRun:
    """Sail one episode of TrackKeeping with ``policy`` and record it.

    Parameters
    ----------
    policy : TrackPolicy
        Heading or track mode (reset here).
    env_keywords : mapping
        TrackKeeping's keywords (a ``route`` among them).
    seed : int
        The episode's seed.
    mode : str
        The mode's name, for the record.
    """
    env = envs.TrackKeepingVectorEnv(num_envs=1, **env_keywords)
    policy.reset()
    obs, info = env.reset(seed=seed)
    rows = {k: [float(info[k][0])] for k in envs.track_sim.TRACK_INFO_KEYS}
    offsets = []
    for _ in range(env.max_episode_steps):
        action = policy(obs)
        offsets.append(float(np.ravel(policy.last_offset)[0]))
        obs, _, _, _, info = env.step(action)
        for k in rows:
            rows[k].append(float(info[k][0]))
    offsets.append(offsets[-1])  # (the order after the last step is not taken)
    env.close()
    return RouteRun({k: np.array(v) for k, v in rows.items()}, np.array(offsets), env_keywords["route"],
                    env.unwrapped.track.turn_radius, mode)


@dataclasses.dataclass(frozen=True)
class TrackStudyRow:
    """One run of the study: its conditions and figures (m; the waypoints reached)."""

    mode: str
    card: str
    sea: str
    current_knots: float
    cross_track_rms_m: float
    cross_track_max_m: float
    waypoints_reached: int


def track_study(route: envs.Route, ship: str | plant.Ship = "mariner", *, current_knots: float = 1.0,
                current_from: float = 0.0, cards: Sequence[str] = tuple(CARDS),
                seas: Sequence[str] = ("calm", "moderate"),
                modes: Sequence[str] = MODES, seed: int = 0, dt: float = 1.0,
                turn_radius: float = envs.track_sim.DEFAULT_TURN_RADIUS, **env_keywords: Any
                ) -> list[TrackStudyRow]:
    """The study of the module docstring: every card, sea, current (none and ``current_knots``) and mode.

    Parameters
    ----------
    route : envs.Route
        The route (north/east m).
    ship : str or plant.Ship
        The ship (default the Mariner at its service speed).
    current_knots : float
        The current's speed in the runs with a current, kn.
    current_from : float
        The direction it comes from, rad.
    cards, seas, modes : sequences of str
        Keys of CARDS, names of plant.sea_states.SEA_STATES, members of MODES.
    seed : int
        Every run's seed (paired runs: the same waves and noise in both modes).
    dt : float
        Control period, s.
    turn_radius : float
        R, m.
    **env_keywords
        Further TrackKeeping keywords (the field, the compass's sensors, ...).
    """
    from plant.sea_states import SEA_STATES

    from ..control.tuning import tune

    s = plant.as_ship(ship, "ship")
    controller = tune(s).controller
    rows = []
    for card in cards:
        if card not in CARDS:
            raise ValueError(f"cards must be among {list(CARDS)}, got {card!r}")
        magnetism = ({"magnetism": compass.ShipMagnetism.none()} if CARDS[card] is None
                     else {"deviation_card": CARDS[card]})
        for sea in seas:
            if sea not in SEA_STATES:
                raise ValueError(f"seas must be among {sorted(SEA_STATES)}, got {sea!r}")
            hs, tp = SEA_STATES[sea]
            sea_state = plant.SeaState(significant_height=hs, peak_period=tp,
                                       direction=envs.DEFAULT_SEA_STATE.direction)
            for knots in (0.0, current_knots):
                kw = route_keywords(route, s, controller, turn_radius=turn_radius,
                                    current_speed=knots * 1852.0 / 3600.0, current_from=current_from,
                                    sea_state=sea_state, dt=dt, **magnetism, **env_keywords)
                for mode in modes:
                    policy = track_policy(s, controller, mode, turn_radius, s.length, dt)
                    run = sail(policy, kw, seed, mode)
                    rows.append(TrackStudyRow(mode, card, sea, knots, run.cross_track_rms,
                                              run.cross_track_max, run.waypoints_reached))
    return rows
