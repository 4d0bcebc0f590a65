"""Track control: integral line-of-sight guidance (ILOS) giving the heading the PD autopilot steers.

On a straight leg of bearing chi_p with the ship e metres to starboard of it (the cross-track error),
ILOS (Borhaug, Pavlov and Pettersen 2008; Fossen 2021, 12.4.3) orders the heading

    psi_d = chi_p - atan((e + kappa e_i) / Delta),   de_i/dt = Delta e / (Delta^2 + (e + kappa e_i)^2),

Delta the lookahead distance (m) and kappa (m/s) the integral gain. The integral e_i takes up whatever
holds the ship off the track at a steady heading: the current's drift (the crab angle) and the
compass's error (deviation, heeling error), so the ship sails the track although neither is known.

Tuning from the ship's Nomoto model. With the heading following psi_d exactly, the cross-track error
obeys, linearised, e' = -(U / Delta)(e + kappa e_i) + v (v the cross-track drift), the characteristic
s^2 + (U / Delta) s + U kappa / Delta^2: damping ratio zeta = sqrt(U / kappa) / 2, so
kappa = U / 4 gives critical damping (a double pole at -U / (2 Delta)). That holds while the heading
loop (the PD on the ship's Nomoto model) is much faster than the guidance: with tau_h the slowest
time constant of the heading loop's closed-loop poles, Delta = n U tau_h puts the guidance's poles
at -1 / (2 n tau_h), 2 n times slower (n = 2: four times, the usual time-scale separation of a
cascade). For the Mariner at 15 kn with its tuned PD (tau_h = 20.3 s) Delta = 314 m, about 2 ship
lengths (Fossen's 1.5 to 2.5 L).

Turns at a preset radius. At the wheel-over point the environment switches to the next leg
(envs.Route: R tan(abs(dchi) / 2) + reach before the waypoint). In track mode the path is then the
circle of radius R tangent to both legs, up to its tangent point on the new leg, and the leg after it:
ILOS steers off the path's direction (the circle's tangent, or the leg's bearing) from the
cross-track error to the path, and the circle's rate U / R is the PD's rate reference (its
derivative acts on r - r_ref). In heading mode the ordered heading turns from the old bearing to the
new one at U / R, then holds the bearing (no position feedback). The ship lags a turning reference
by its heading loop's velocity error, 1 / (K Kp) seconds (the steady rudder r / K needs the error
r / (K Kp)): the reach U / (K Kp) of :func:`reach`.

Sources: E. Borhaug, A. Pavlov and K. Y. Pettersen, Integral LOS control for path following of
underactuated marine surface vessels in the presence of constant ocean currents, 47th IEEE CDC
(2008) 4984-4991; T. I. Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed.
(2021), 12.4 (LOS and ILOS guidance, the lookahead); IMO MSC.74(69) annex 2 (track control: the
turn at a preset radius from the wheel-over point).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from compass.frames import wrap_angle

from .._checks import real_array, real_scalar
from .controller import PDAutopilot, PDPolicy

__all__ = ["ILOS", "TrackPolicy", "heading_loop_time_constant", "lookahead", "reach", "track_policy"]

OBS_TRACK_SIZE = 13
"""TrackKeeping's observation length (envs.TrackKeepingEnv): CourseKeeping's six, then the cross-track
error, the along-track distance and the distance to go (/ L), and the sin and cos of the course changes at
the leg's start and end."""

SEPARATION = 2.0
"""n of the lookahead rule Delta = n U tau_h (the module docstring)."""

SWITCH_JUMP = 0.5
"""A jump up of the distance to go by more than this many L between calls marks a new leg."""


def heading_loop_time_constant(ship: object, controller: PDAutopilot) -> float:
    """tau_h: the slowest time constant of the heading loop's closed-loop poles, s.

    Parameters
    ----------
    ship : plant.Ship, a Nomoto model or a preset name
        The ship (its linear part; autopilot.control.loop.closed_loop).
    controller : PDAutopilot
        The heading autopilot (scalar gains).
    """
    from .loop import closed_loop

    poles = np.linalg.eigvals(closed_loop(ship, controller).a)
    slowest = float(np.min(-poles.real))
    if not slowest > 0.0:
        raise ValueError(f"the heading loop of {controller!r} is not stable (poles {poles})")
    return 1.0 / slowest


def lookahead(speed: float, time_constant: float, separation: float = SEPARATION) -> float:
    """The lookahead Delta = n U tau_h, m (the module docstring).

    Parameters
    ----------
    speed : float
        U, m/s.
    time_constant : float
        tau_h, s (:func:`heading_loop_time_constant`).
    separation : float, optional
        n (default SEPARATION).
    """
    u = real_scalar("speed", speed, positive=True)
    return real_scalar("separation", separation, positive=True) * u * real_scalar(
        "time_constant", time_constant, positive=True)


def reach(speed: float, steering_gain: float, controller: PDAutopilot) -> float:
    """The reach U / (K Kp), m: how far the ship lags a turning reference (the module docstring).

    Parameters
    ----------
    speed : float
        U, m/s.
    steering_gain : float
        K of the ship's Nomoto model, 1/s.
    controller : PDAutopilot
        The heading autopilot (its gain Kp).
    """
    u = real_scalar("speed", speed, nonnegative=True)
    k = real_scalar("steering_gain", steering_gain, positive=True)
    return u / (k * float(controller.gain))


@dataclass(frozen=True)
class ILOS:
    """Integral line-of-sight guidance (the module docstring).

    Parameters
    ----------
    lookahead : float
        Delta, m (> 0).
    integral_gain : float
        kappa, m/s (>= 0; 0 is plain LOS).
    """

    lookahead: float
    integral_gain: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "lookahead", real_scalar("lookahead", self.lookahead, positive=True))
        object.__setattr__(self, "integral_gain", real_scalar("integral_gain", self.integral_gain,
                                                              nonnegative=True))

    @classmethod
    def for_ship(cls, ship: object, controller: PDAutopilot, separation: float = SEPARATION) -> ILOS:
        """Delta = n U tau_h and kappa = U / 4 for ``ship`` steered by ``controller``."""
        import plant

        s = plant.as_ship(ship, "ship")
        tau = heading_loop_time_constant(s, controller)
        return cls(lookahead(s.speed, tau, separation), 0.25 * s.speed)

    def heading_offset(self, cross_track: ArrayLike, integral: ArrayLike) -> NDArray[np.float64]:
        """psi_d - chi_p = -atan((e + kappa e_i) / Delta), rad."""
        e = np.asarray(cross_track) + self.integral_gain * np.asarray(integral)
        return -np.arctan(e / self.lookahead)

    def integral_rate(self, cross_track: ArrayLike, integral: ArrayLike) -> NDArray[np.float64]:
        """de_i/dt = Delta e / (Delta^2 + (e + kappa e_i)^2) (e_i in s: kappa e_i is in m)."""
        e = np.asarray(cross_track, dtype=np.float64)
        d = self.lookahead
        return d * e / (d * d + (e + self.integral_gain * np.asarray(integral)) ** 2)


class TrackPolicy:
    """Track or heading mode as a callable from TrackKeeping's observations to actions, like PDPolicy.

    Each call reads the cross-track error, the along-track distance and the distance to go
    (observations 6, 7, 8, times L) and the course change at the leg's start (9, 10). When the
    distance to go jumps up by more than SWITCH_JUMP L the environment has switched to the next leg.
    Track mode follows the path of legs and turns: on the turn's circle (radius R, tangent to the leg
    R tan(abs(dchi) / 2) past its start waypoint) while the ship is short of that point, on the leg
    after it; ILOS orders the heading off the path's direction from the cross-track error to the
    path, and the circle's rate U / R is the PD's rate reference. Heading mode turns the ordered
    heading from the old bearing to the new one at U / R from the switch, then holds the bearing. The
    PD steers the compass's error to the ordered heading (its derivative on r - r_ref).

    Parameters
    ----------
    controller : PDAutopilot
        The heading autopilot (memoryless: no filter, no integral).
    guidance : ILOS or None
        ILOS for track mode, None for heading mode.
    speed : float
        The ship's speed, m/s (the turn's rate U / R).
    turn_radius : float
        R, m: the environment's ``turn_radius``.
    track_scale : float
        L, m: the environment's ``track_scale``.
    dt : float
        Time between calls, s (the environment's dt).
    rudder_limit : float, optional
        The ship's rudder limit, rad (default the controller's).
    """

    def __init__(self, controller: PDAutopilot, guidance: ILOS | None, speed: float, turn_radius: float,
                 track_scale: float, dt: float, rudder_limit: float | None = None) -> None:
        if not isinstance(controller, PDAutopilot) or controller.has_state:
            raise ValueError("controller must be a memoryless PDAutopilot (no derivative filter or integral "
                             f"action: the turn's rate enters its derivative), got {controller!r}")
        if guidance is not None and not isinstance(guidance, ILOS):
            raise TypeError(f"guidance must be an ILOS or None, got {type(guidance).__name__}")
        self.pd = PDPolicy(controller, rudder_limit)
        self.guidance = guidance
        self.speed = real_scalar("speed", speed, positive=True)
        self.turn_radius = real_scalar("turn_radius", turn_radius, positive=True)
        self.track_scale = real_scalar("track_scale", track_scale, positive=True)
        self.dt = real_scalar("dt", dt, positive=True)
        self._state: tuple[NDArray, ...] | None = None
        self.last_offset: NDArray[np.float64] | None = None
        """The ordered heading off the leg's bearing of the last call, rad."""
        self._restart: NDArray[np.bool_] | None = None

    @property
    def state(self) -> dict[str, NDArray[np.float64]] | None:
        """The per-ship state: the ILOS integral (s), the turn still to make in heading mode (rad) and
        the last distance to go (m); None before the first call."""
        if self._state is None:
            return None
        return dict(zip(("integral", "turn", "to_go"), (a.copy() for a in self._state), strict=True))

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Restart all ships (mask None) or those where ``mask`` is True (their next call starts afresh)."""
        if mask is None or self._state is None:
            self._state, self._restart = None, None
            return
        m = np.asarray(mask, dtype=bool)
        if m.shape != self._state[0].shape:
            raise ValueError(f"mask must have the batch shape {self._state[0].shape}, got {m.shape}")
        self._restart = m if self._restart is None else (self._restart | m)

    def desired(self, observation: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Advance the state by one call and return the ordered heading off the leg's bearing (rad) and
        the reference rate of turn (rad/s) for ``observation`` ((13,) or (N, 13))."""
        obs = real_array("observation", observation)
        if obs.ndim not in (1, 2) or obs.shape[-1] != OBS_TRACK_SIZE:
            raise ValueError(f"observation must have shape ({OBS_TRACK_SIZE},) or (N, {OBS_TRACK_SIZE}), got "
                             f"{obs.shape}")
        scale, radius = self.track_scale, self.turn_radius
        cross, along, to_go = obs[..., 6] * scale, obs[..., 7] * scale, obs[..., 8] * scale
        change = np.arctan2(obs[..., 9], obs[..., 10])
        if self._state is not None and self._state[0].shape != cross.shape:
            raise ValueError(f"observation batch shape {cross.shape} differs from the policy state "
                             f"{self._state[0].shape}: call reset() first")
        if self._state is None:
            self._state = (np.zeros(cross.shape), np.zeros(cross.shape), to_go.copy())
        integral, turn, last_to_go = (a.copy() for a in self._state)
        if self._restart is not None:
            r = self._restart
            integral[r], turn[r], last_to_go[r] = 0.0, 0.0, to_go[r]
            self._restart = None
        switched = to_go > last_to_go + SWITCH_JUMP * scale
        integral = np.where(switched, 0.0, integral)
        rate_limit = self.speed / radius
        if self.guidance is None:  # heading mode: the turn from the old bearing at U / R, then the bearing
            turn = np.where(switched, -change, turn)
            step = rate_limit * self.dt
            offset = turn
            rate = np.where(turn != 0.0, -np.sign(turn) * rate_limit, 0.0)
            turn = np.where(np.abs(turn) <= step, 0.0, turn - np.sign(turn) * step)
        else:
            g = self.guidance
            sigma = np.sign(change)
            tangent = radius * np.tan(0.5 * np.abs(change))
            on_arc = (sigma != 0.0) & (along < tangent)
            q_s, q_y = along - tangent, cross - sigma * radius  # from the circle's centre
            arc_course = wrap_angle(np.arctan2(q_y, q_s) + sigma * (0.5 * np.pi))
            error = np.where(on_arc, sigma * (radius - np.hypot(q_s, q_y)), cross)
            offset = np.where(on_arc, arc_course, 0.0) + g.heading_offset(error, integral)
            rate = np.where(on_arc, sigma * rate_limit, 0.0)
            integral = integral + self.dt * g.integral_rate(error, integral)
        self._state = (integral, turn, to_go)
        return offset, rate

    def __call__(self, observation: ArrayLike) -> NDArray[np.float32]:
        obs = real_array("observation", observation)
        offset, rate = self.desired(obs)
        self.last_offset = offset
        steer = obs[..., :6].copy()
        steer[..., 0] = wrap_angle(obs[..., 0] - offset)
        steer[..., 1] = obs[..., 1] - rate
        return self.pd(steer)


def track_policy(ship: object, controller: PDAutopilot, mode: str, turn_radius: float, track_scale: float,
                 dt: float, separation: float = SEPARATION) -> TrackPolicy:
    """The TrackPolicy of ``mode`` for ``ship``.

    Parameters
    ----------
    ship : plant.Ship or str
        The ship (a preset name or a ship file's path): its speed and rudder limit.
    controller : PDAutopilot
        The heading autopilot (memoryless).
    mode : str
        "track" (ILOS.for_ship) or "heading" (no guidance).
    turn_radius, track_scale : float
        The environment's ``turn_radius`` and ``track_scale``, m.
    dt : float
        The environment's control period, s.
    separation : float, optional
        n of the lookahead rule (default SEPARATION).

    Returns
    -------
    TrackPolicy
    """
    import plant

    s = plant.as_ship(ship, "ship")
    if mode not in ("track", "heading"):
        raise ValueError(f"mode must be 'track' or 'heading', got {mode!r}")
    guidance = ILOS.for_ship(s, controller, separation) if mode == "track" else None
    return TrackPolicy(controller, guidance, s.speed, turn_radius, track_scale, dt, s.gear.rudder_limit)

