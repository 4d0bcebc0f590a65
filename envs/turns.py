"""The reference of a course change: a turn at a preset rate of turn (or radius), without overshoot.

A heading control system turns "at a preset rate of turn or radius" and "without significant
overshoot" (IMO A.342(IX) as amended by MSC.64(67) annex 3; ISO 11674). The ordered course then
moves from the ship's heading to the set course along a reference psi_d(t) with rate r_d and
angular acceleration rdot_d, which the autopilot follows (its PD on psi - psi_d and r - r_d, the
rudder of the turn fed forward through the ship's Nomoto inverse).

The reference here is the exact, time-optimal profile of a double integrator with a rate limit R
and an acceleration limit A: constant angular acceleration A up to the preset rate R, the rate held,
then the symmetric stop at -A that ends with zero rate exactly on the set course (a short change
never reaches R: accelerate, then stop, peak rate sqrt(A abs(change))). From a moving start (a new set
course given during a turn) the same profile starts at the reference's present rate. Closed form in
time, evaluated (not integrated) at each step, so the reference at a given time is the same whatever
the control period. It is chosen over the reference filter of Fossen (a third-order low pass with
saturated rate and acceleration) because it cannot overshoot by construction: the rate of a turn from
rest keeps its sign and reaches zero exactly at the set course; a saturated filter's states wind up
against its limits and its overshoot, and its time discretisation, depend on its tuning.

The preset rate R is given, or a radius rho gives R = U / rho at the ship's speed U. The acceleration
A defaults to R / T, T the ship's Nomoto time constant (T1 + T2 - T3 of a second-order model): the
reference then gains its rate in the time the ship's own yaw takes to respond. The rudder limit
bounds R: the steady turn of rate r needs the rudder H(r) / K (plant.nomoto's characteristic), so
the largest rate is the stable root of H(r) = K delta_max (plant.steady_rate_of_turn at the gear's
limit), and the smallest radius U over it.

Sources: T. I. Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed., Wiley
(2021), ch. 12 (reference models, feed-forward through the ship's model); IMO Resolution A.342(IX)
as amended by MSC.64(67) annex 3 (performance standards for heading control systems).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

import plant
from compass._checks import real_scalar as _real
from compass.frames import wrap_angle

FloatArray = NDArray[np.float64]

DEG_PER_MIN = math.pi / 180.0 / 60.0
"""One degree per minute, rad/s: the unit rates of turn are given in on a bridge."""


def yaw_time_constant(ship: plant.Ship) -> float:
    """The ship's Nomoto time constant, s: abs(T), or abs(T1 + T2 - T3) of a second-order model.

    Parameters
    ----------
    ship : plant.Ship
        The ship (its steering model, gear and speed).

    Returns
    -------
    float
        s (> 0).
    """
    st = ship.steering
    t = st.T if isinstance(st, plant.NomotoFirstOrder) else st.equivalent_time_constant
    return abs(t)


def achievable_rate(ship: plant.Ship) -> float:
    """The largest steady rate of turn the rudder allows, rad/s (> 0).

    The stable root r of H(r) = K delta_max, H the ship's steering characteristic and delta_max its
    gear's rudder limit (plant.steady_rate_of_turn); inf for a model without a stable steady turn at
    full rudder (a linear, directionally unstable one, which no rudder angle holds in a steady turn).

    Parameters
    ----------
    ship : plant.Ship
        The ship (its steering model, gear and speed).

    Returns
    -------
    float
        rad/s.
    """
    rate = plant.steady_rate_of_turn(ship, ship.gear.rudder_limit)
    return math.inf if math.isnan(rate) else abs(rate)


def smallest_radius(ship: plant.Ship) -> float:
    """The radius of the steady turn at full rudder, U / :func:`envs.achievable_rate`, m.

    Parameters
    ----------
    ship : plant.Ship
        The ship (its steering model, gear and speed).

    Returns
    -------
    float
        m (0 when every rate is achievable).
    """
    return ship.speed / achievable_rate(ship)


class TurnPlan(NamedTuple):
    """The profiles of a batch of turns (each field an (N,) array; angles rad, rates rad/s, times s).

    The turn moves the heading by ``change`` from ``start``; mirrored by ``side`` (+1 or -1) it is
    the profile of a positive distance: from the rate ``initial`` accelerate at A to ``peak`` for
    ``accelerating`` s, hold ``peak`` for ``holding`` s, stop at -A for ``stopping`` s.
    """

    start: FloatArray
    change: FloatArray
    side: FloatArray
    initial: FloatArray
    peak: FloatArray
    accelerating: FloatArray
    holding: FloatArray
    stopping: FloatArray

    @property
    def duration(self) -> FloatArray:
        """The time each turn takes, s."""
        return self.accelerating + self.holding + self.stopping


@dataclass(frozen=True)
class TurnReference:
    """A turn at a preset rate of turn, or radius, with a limited angular acceleration.

    Give exactly one of ``rate_of_turn`` and ``radius``, and at most one of ``acceleration`` and
    ``time_constant``. What the ship decides (the rate of a radius, the default acceleration, the
    checks against the rudder limit) needs the ship: :meth:`envs.TurnReference.for_ship` binds it
    (the environments bind their own ship; a reference given with a ``ship`` is checked at
    construction).

    Parameters
    ----------
    rate_of_turn : float, optional
        The preset rate of turn R, rad/s (> 0; at most the rate the rudder allows,
        :func:`envs.achievable_rate`).
    radius : float, optional
        Instead, the preset radius rho, m (> 0; at least the ship's steady radius at full rudder,
        :func:`envs.turns.smallest_radius`): R = U / rho at the ship's speed U.
    acceleration : float, optional
        The angular acceleration A, rad/s^2 (> 0).
    time_constant : float, optional
        Instead, the time the reference takes to gain the rate R from rest, s (> 0): A = R / time.
        Default (neither given): the ship's Nomoto time constant (:func:`envs.turns.yaw_time_constant`).
    ship : plant.Ship, optional
        The ship the turn is for (see :meth:`envs.TurnReference.for_ship`).

    Raises
    ------
    ValueError, TypeError
        A value that is not a positive finite number, both or neither of ``rate_of_turn`` and
        ``radius``, both ``acceleration`` and ``time_constant``, a rate above the rudder's or a
        radius below the ship's smallest (naming the argument).

    Examples
    --------
    A turn at 30 deg/min, bound to the Mariner:

    >>> turn = TurnReference(rate_of_turn=30 * DEG_PER_MIN).for_ship(plant.presets.get("mariner"))
    >>> round(turn.angular_acceleration / DEG_PER_MIN * 60, 3)  # deg/min per minute: 30 deg/min in T s
    16.775
    """

    rate_of_turn: float | None = None
    radius: float | None = None
    acceleration: float | None = None
    time_constant: float | None = None
    ship: plant.Ship | None = None

    def __post_init__(self) -> None:
        if (self.rate_of_turn is None) == (self.radius is None):
            raise ValueError("give exactly one of rate_of_turn (rad/s) and radius (m), got rate_of_turn="
                             f"{self.rate_of_turn!r}, radius={self.radius!r}")
        if self.acceleration is not None and self.time_constant is not None:
            raise ValueError("give at most one of acceleration (rad/s^2) and time_constant (s), got "
                             f"acceleration={self.acceleration!r}, time_constant={self.time_constant!r}")
        for name in ("rate_of_turn", "radius", "acceleration", "time_constant"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _real(name, value, positive=True))
        if self.ship is None:
            return
        if not isinstance(self.ship, plant.Ship):
            raise TypeError(f"ship must be None or a plant.Ship, got {self.ship!r}")
        limit = achievable_rate(self.ship)
        where = (f"{self.ship.name or 'the ship'}'s rudder limit "
                 f"{math.degrees(self.ship.gear.rudder_limit):g} deg allows a steady turn of at most "
                 f"{limit / DEG_PER_MIN:.4g} deg/min")
        if self.rate_of_turn is not None and self.rate_of_turn > limit:
            raise ValueError(f"rate_of_turn must be at most {limit:.6g} rad/s, got {self.rate_of_turn!r} "
                             f"rad/s ({self.rate_of_turn / DEG_PER_MIN:.4g} deg/min): {where} (the stable "
                             "root of H(r) = K delta_max, plant.steady_rate_of_turn)")
        if self.radius is not None and self.radius < self.ship.speed / limit:
            raise ValueError(f"radius must be at least {self.ship.speed / limit:.6g} m, got {self.radius!r} "
                             f"m: {where}, a radius of U / r = {self.ship.speed / limit:.4g} m at "
                             f"{self.ship.speed:g} m/s (the steady turn at full rudder)")

    def for_ship(self, ship: plant.Ship | str) -> TurnReference:
        """This turn for ``ship`` (a plant.Ship or a preset name), checked against its rudder limit.

        Parameters
        ----------
        ship : plant.Ship or str
            The ship, or a preset name.

        Returns
        -------
        TurnReference
            A new reference bound to the ship (whatever this one was bound to).
        """
        return replace(self, ship=plant.as_ship(ship, "ship"))

    def _needs_ship(self, what: str) -> plant.Ship:
        if self.ship is None:
            raise ValueError(f"{what} needs the ship: bind it with TurnReference.for_ship(ship) (or give "
                             "rate_of_turn and acceleration)")
        return self.ship

    @property
    def rate(self) -> float:
        """The preset rate of turn R, rad/s: ``rate_of_turn``, or U / ``radius``."""
        if self.rate_of_turn is not None:
            return self.rate_of_turn
        return self._needs_ship("a turn of a given radius").speed / self.radius

    @property
    def angular_acceleration(self) -> float:
        """The angular acceleration A, rad/s^2: ``acceleration``, or R over the time constant (given, else
        the ship's Nomoto T)."""
        if self.acceleration is not None:
            return self.acceleration
        if self.time_constant is not None:
            return self.rate / self.time_constant
        return self.rate / yaw_time_constant(self._needs_ship("the default acceleration (R / T)"))

    def plan(self, start: ArrayLike, change: ArrayLike, rate: ArrayLike = 0.0) -> TurnPlan:
        """The profiles of turns by ``change`` from the heading ``start`` at the reference rate ``rate``.

        Parameters
        ----------
        start : array_like
            Reference heading at the turn's start, rad (continuous).
        change : array_like
            Signed change to turn through, rad (+ to starboard; any size).
        rate : array_like, optional
            Reference rate at the start, rad/s, at most R in size (0: from a steady course).

        Returns
        -------
        TurnPlan
            Broadcast over the arguments, as (N,) arrays.
        """
        big_r, big_a = self.rate, self.angular_acceleration
        p0, d, v0 = (np.atleast_1d(np.asarray(x, dtype=np.float64)) for x in (start, change, rate))
        p0, d, v0 = np.broadcast_arrays(p0, d, v0)
        if not (np.isfinite(p0).all() and np.isfinite(d).all() and np.isfinite(v0).all()):
            raise ValueError("start, change and rate must be finite")
        if np.any(np.abs(v0) > big_r * (1.0 + 1e-12)):
            raise ValueError(f"rate must be at most the preset rate {big_r:.6g} rad/s in size, got "
                             f"{v0[np.abs(v0) > big_r][0]!r}")
        # Turn towards the side the target lies on once the present rate is stopped (the time-optimal
        # choice: a start already moving too fast towards the target stops beyond it and comes back).
        stop = v0 * np.abs(v0) / (2.0 * big_a)
        side = np.where(d - stop > 0.0, 1.0, np.where(d - stop < 0.0, -1.0, np.where(v0 < 0.0, -1.0, 1.0)))
        dist, u0 = side * d, side * v0
        peak = np.minimum(np.sqrt(np.maximum(big_a * dist + 0.5 * u0 * u0, 0.0)), big_r)
        accelerating = np.maximum((peak - u0) / big_a, 0.0)
        stopping = peak / big_a
        cover = (2.0 * peak * peak - u0 * u0) / (2.0 * big_a)  # distance of the two ramps
        with np.errstate(invalid="ignore", divide="ignore"):
            holding = np.where(peak > 0.0, np.maximum(dist - cover, 0.0) / peak, 0.0)
        return TurnPlan(p0.copy(), d.copy(), side, u0, peak, accelerating, holding, stopping)

    def at(self, plan: TurnPlan, time: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The reference heading, rate and acceleration of ``plan`` at ``time`` s after its start.

        Parameters
        ----------
        plan : TurnPlan
            The turns (:meth:`plan`).
        time : array_like
            Time since each turn's start, s (>= 0; broadcast against the plan).

        Returns
        -------
        heading, rate, acceleration : (N,) arrays
            psi_d (rad, continuous: start + change at the end exactly), r_d (rad/s), rdot_d
            (rad/s^2; at a switch of phase, the next phase's).
        """
        a = self.angular_acceleration
        tau = np.asarray(time, dtype=np.float64)
        t1 = plan.accelerating
        t2 = t1 + plan.holding
        end = t2 + plan.stopping
        u0, vp, dist = plan.initial, plan.peak, plan.side * plan.change
        ramp = u0 * tau + 0.5 * a * tau * tau
        hold = 0.5 * (vp * vp - u0 * u0) / a + vp * (tau - t1)
        left = np.maximum(end - tau, 0.0)  # time to the end: the stop measured back from the set course
        stop = dist - 0.5 * a * left * left
        x = np.where(tau < t1, ramp, np.where(tau < t2, hold, stop))
        v = np.where(tau < t1, u0 + a * tau, np.where(tau < t2, vp, a * left))
        acc = np.where(tau < t1, a, np.where(tau < t2, 0.0, np.where(tau < end, -a, 0.0)))
        done = tau >= end
        heading = np.where(done, plan.start + plan.change, plan.start + plan.side * x)
        return heading, np.where(done, 0.0, plan.side * v), plan.side * acc

    def reference(self, psi_start: ArrayLike, psi_set: ArrayLike, time: ArrayLike, rate: ArrayLike = 0.0
                  ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The reference of a change from ``psi_start`` to ``psi_set`` (the shorter way), at ``time``.

        Parameters
        ----------
        psi_start, psi_set : array_like
            Heading at the start and the set course, rad.
        time : array_like
            Time since the start, s (>= 0).
        rate : array_like, optional
            Reference rate at the start, rad/s (default 0).

        Returns
        -------
        psi_d, r_d, rdot_d : (N,) arrays
            The reference heading (rad, wrapped to [-pi, pi)), rate (rad/s) and acceleration (rad/s^2).
        """
        start = np.asarray(psi_start, dtype=np.float64)
        plan = self.plan(start, wrap_angle(np.asarray(psi_set, dtype=np.float64) - start), rate)
        heading, r, rdot = self.at(plan, time)
        return np.asarray(wrap_angle(heading)), r, rdot

    def duration(self, change: ArrayLike) -> FloatArray:
        """The time a turn from a steady course through ``change`` (rad) takes, s."""
        return self.plan(0.0, change).duration


def course_schedule(time_s: ArrayLike, course_rad: ArrayLike) -> tuple[tuple[float, float], ...]:
    """The changes of a logged set course, as the environments' ``course_schedule``.

    Parameters
    ----------
    time_s : array_like
        Times of the log's samples, s from the episode's start (non-decreasing).
    course_rad : array_like
        The set course at each sample, rad (true), e.g. the heading to steer of an APB log.

    Returns
    -------
    tuple of (float, float)
        (time s, course rad) at the first sample and wherever the course changes.

    Raises
    ------
    ValueError
        Arrays of different lengths, non-finite values or times that go back.
    """
    t = np.asarray(time_s, dtype=np.float64).reshape(-1)
    c = np.asarray(course_rad, dtype=np.float64).reshape(-1)
    if t.shape != c.shape or t.size == 0:
        raise ValueError(f"time_s and course_rad must be non-empty and of one length, got {t.size} and "
                         f"{c.size}")
    if not (np.isfinite(t).all() and np.isfinite(c).all()):
        raise ValueError("time_s and course_rad must be finite")
    if np.any(np.diff(t) < 0.0):
        raise ValueError("time_s must not decrease")
    keep = np.concatenate(([True], np.asarray(wrap_angle(np.diff(c))) != 0.0))
    return tuple((float(a), float(b)) for a, b in zip(t[keep], c[keep], strict=True))


def check_schedule(value: object) -> tuple[tuple[float, float], ...]:
    """``value`` as a course schedule: a sequence of (time s, course rad) pairs, times increasing and >= 0.

    Raises
    ------
    TypeError, ValueError
        Naming ``course_schedule``, the entry and what is allowed.
    """
    if isinstance(value, str | bytes) or not isinstance(value, Sequence):
        raise TypeError(f"course_schedule must be a sequence of (time_s, course_rad) pairs, got {value!r}")
    out: list[tuple[float, float]] = []
    for k, item in enumerate(value):
        if isinstance(item, str | bytes) or not isinstance(item, Sequence | np.ndarray) or len(item) != 2:
            raise TypeError(f"course_schedule[{k}] must be a (time_s, course_rad) pair, got {item!r}")
        t = _real(f"course_schedule[{k}][0] (time_s)", item[0], nonnegative=True)
        c = _real(f"course_schedule[{k}][1] (course_rad)", item[1])
        if out and not t > out[-1][0]:
            raise ValueError(f"course_schedule's times must increase, got {t!r} s after {out[-1][0]!r} s "
                             f"at entry {k}")
        out.append((t, c))
    return tuple(out)


REFERENCE_INFO_KEYS = ("set_course", "reference_rate", "reference_acceleration")
"""The info an environment with a turn or a course schedule adds: the set course (rad, wrapped), the
reference's rate r_d (rad/s) and acceleration rdot_d (rad/s^2) at the step's end."""


class CourseReferences:
    """The ordered courses of N ships that follow a reference to their set courses, per episode.

    Each ship's episode starts with the scenario's course change at its reset (time 0); the
    ``schedule``'s entries (time s, course rad) change its set course when its clock first reaches
    them. With a ``turn`` every change is followed along the reference from the reference's present
    heading and rate; without one the ordered course jumps to the set course at that sample.

    Parameters
    ----------
    turn : TurnReference or None
        Bound to the ship.
    schedule : tuple of (float, float)
        As :func:`envs.turns.check_schedule` gives it.
    n : int
        Number of ships.
    """

    def __init__(self, turn: TurnReference | None, schedule: tuple[tuple[float, float], ...], n: int) -> None:
        self.turn = turn
        self.schedule = schedule
        self._times = np.array([t for t, _ in schedule])
        self._courses = np.array([c for _, c in schedule])
        self.set_course = np.zeros(n)
        self.heading = np.zeros(n)  # psi_d, continuous
        self.rate = np.zeros(n)
        self.acceleration = np.zeros(n)
        self._next = np.zeros(n, dtype=np.int64)  # the next schedule entry of each ship
        self._start_time = np.zeros(n)
        self._plan = None if turn is None else turn.plan(np.zeros(n), np.zeros(n))

    def _begin(self, rows: NDArray[np.intp], time: FloatArray, change: FloatArray) -> None:
        """Start turns of ``change`` (rad) for ships ``rows`` at ``time`` from their present reference."""
        if self.turn is None:
            self.heading[rows] = self.heading[rows] + change
            self.rate[rows] = self.acceleration[rows] = 0.0
            return
        new = self.turn.plan(self.heading[rows], change, self.rate[rows])
        for old, part in zip(self._plan, new, strict=True):
            old[rows] = part
        self._start_time[rows] = time
        self.heading[rows], self.rate[rows], self.acceleration[rows] = self.turn.at(new, 0.0)

    def _apply_schedule(self, rows: NDArray[np.intp], time: FloatArray) -> None:
        """Apply the schedule's entries due by ``time`` (s, per row) to ships ``rows``."""
        m = self._times.size
        while m:
            due = self._next[rows] < m
            due[due] = self._times[self._next[rows[due]]] <= time[due] + 1e-9
            if not due.any():
                return
            sel = rows[due]
            course = self._courses[self._next[sel]]
            self.set_course[sel] = wrap_angle(course)
            self._begin(sel, time[due], np.asarray(wrap_angle(course - self.heading[sel])))
            self._next[sel] += 1

    def reset(self, rows: NDArray[np.intp], heading: FloatArray, change: FloatArray) -> FloatArray:
        """Start the episodes of ships ``rows`` on ``heading`` with the set course ``heading + change``;
        the ordered courses at time 0 (rad, wrapped)."""
        self.heading[rows] = heading
        self.rate[rows] = self.acceleration[rows] = 0.0
        self.set_course[rows] = wrap_angle(heading + change)
        self._next[rows] = 0
        zero = np.zeros(len(rows))
        self._begin(rows, zero, change)
        self._apply_schedule(rows, zero)
        return np.asarray(wrap_angle(self.heading[rows]))

    def advance(self, time: FloatArray) -> FloatArray:
        """Move every ship's reference to its clock ``time`` (s); the new ordered courses (rad, wrapped)."""
        if self.turn is not None:
            self.heading[:], self.rate[:], self.acceleration[:] = self.turn.at(self._plan,
                                                                               time - self._start_time)
        if self._times.size:
            self._apply_schedule(np.arange(time.size), time)
        return np.asarray(wrap_angle(self.heading))

    def info(self, rows: NDArray[np.intp] | None) -> dict[str, FloatArray]:
        """REFERENCE_INFO_KEYS of ships ``rows`` (all for None), new arrays."""
        sel = slice(None) if rows is None else rows
        return {"set_course": self.set_course[sel].copy(), "reference_rate": self.rate[sel].copy(),
                "reference_acceleration": self.acceleration[sel].copy()}
