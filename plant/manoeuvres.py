"""Standard manoeuvres (zig-zag, turning circle, direct and reverse spiral) and the IMO criteria.

Definitions and criteria: IMO Resolution MSC.137(76), "Standards for ship manoeuvrability"
(adopted 4 December 2002), annex, 4.2 (manoeuvres) and 5.3 (criteria), checked against the
text published at imorules.com (MSC.137(76) annex 5.3):

- turning ability: advance <= 4.5 L and tactical diameter <= 5 L (35 deg rudder turn);
- initial turning ability: with 10 deg rudder, at most 2.5 L travelled by the time the heading
  has changed by 10 deg;
- yaw checking (10/10 zig-zag), first overshoot <= 10 deg if L/V < 10 s, <= 20 deg if
  L/V >= 30 s, else <= 5 + (L/V)/2 deg; second overshoot <= 25 deg if L/V < 10 s, <= 40 deg
  if L/V >= 30 s, else <= 17.5 + 0.75 (L/V) deg;
- 20/20 zig-zag: first overshoot <= 25 deg.

(The stopping criterion, track reach <= 15 L, needs a surge model and is not covered.)

Numerics. The manoeuvres run on :func:`plant.step`. The rudder is reversed at the exact
moment the heading reaches the switching angle: the crossing time inside a step is found
from the cubic Hermite interpolant of psi (values and rates at both ends, O(dt^4)), and the
ship is advanced to that instant by a partial step (a ShipBatch for that shorter dt). The
overshoot peaks are the maxima of the same interpolant. So the results converge with dt at
the integrator's order, not at the O(dt) of switching on the sample grid.

The track of a Nomoto model is integrated from U and psi (no drift angle, no speed loss in
the turn; see simulate.py). A linear Nomoto model over-predicts the rate of turn at large
rudder angles (its steady rate K delta grows without bound), so its turning circles are
small; the steering characteristic H(r) (plant.nomoto) is what bends the curve. The spirals
(IMO MSC/Circ.1053, the explanatory notes to MSC.137(76): Dieudonne's direct spiral and
Bech's reverse spiral) measure that curve point by point.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ._checks import real_scalar
from .dynamics import ShipBatch, ShipState, initial_state, step
from .nomoto import NomotoFirstOrder, NomotoSecondOrder, SteeringModel
from .ship import Ship
from .simulate import MAX_STEPS, Trajectory, track_increment


# ---------------------------------------------------------------- IMO MSC.137(76)
def _overshoot_limit(length_over_speed: float, short_deg: float, long_deg: float,
                     base_deg: float, slope_deg: float) -> float:
    """MSC.137(76)'s piecewise-linear overshoot limit: short_deg below L/V = 10 s, long_deg from
    30 s, base_deg + slope_deg * L/V between (continuous at both ends), in rad."""
    lv = real_scalar("length_over_speed", length_over_speed, positive=True)
    if lv < 10.0:
        return math.radians(short_deg)
    if lv >= 30.0:
        return math.radians(long_deg)
    return math.radians(base_deg + slope_deg * lv)


def imo_first_overshoot_limit(length_over_speed: float) -> float:
    """Largest first overshoot of the 10/10 zig-zag allowed by IMO MSC.137(76) 5.3.3.1.

    Parameters
    ----------
    length_over_speed : float
        L / V of the ship, s (length over service speed).

    Returns
    -------
    float
        The limit, rad: 10 deg for L/V < 10 s, 20 deg for L/V >= 30 s, 5 + L/(2V) deg between.
    """
    return _overshoot_limit(length_over_speed, 10.0, 20.0, 5.0, 0.5)


def imo_second_overshoot_limit(length_over_speed: float) -> float:
    """Largest second overshoot of the 10/10 zig-zag allowed by IMO MSC.137(76) 5.3.3.2.

    Parameters
    ----------
    length_over_speed : float
        L / V of the ship, s (length over service speed).

    Returns
    -------
    float
        The limit, rad: 25 deg for L/V < 10 s, 40 deg for L/V >= 30 s, 17.5 + 0.75 L/V deg between.
    """
    return _overshoot_limit(length_over_speed, 25.0, 40.0, 17.5, 0.75)


IMO_20_20_FIRST_OVERSHOOT = math.radians(25.0)
"""Largest first overshoot of the 20/20 zig-zag, rad (MSC.137(76) 5.3.3.3)."""
IMO_ADVANCE = 4.5
"""Largest advance in ship lengths (MSC.137(76) 5.3.1)."""
IMO_TACTICAL_DIAMETER = 5.0
"""Largest tactical diameter in ship lengths (MSC.137(76) 5.3.1)."""
IMO_INITIAL_TURNING = 2.5
"""Largest distance run, in ship lengths, to a 10 deg heading change with 10 deg rudder (5.3.2)."""


# ---------------------------------------------------------------- interpolation
def _hermite(dt: float, p0: float, p1: float, v0: float, v1: float) -> np.ndarray:
    """Coefficients (highest first) of the cubic with p(0)=p0, p(dt)=p1, p'(0)=v0, p'(dt)=v1."""
    d = p1 - p0
    a = (v0 + v1) * dt - 2.0 * d
    b = 3.0 * d - (2.0 * v0 + v1) * dt
    # in s = tau / dt: p = a s^3 + b s^2 + v0 dt s + p0; convert to tau
    return np.array([a / dt**3, b / dt**2, v0, p0])


def _first_root(coef: np.ndarray, dt: float) -> float | None:
    """Smallest real root of the polynomial in [0, dt], or None."""
    roots = np.roots(coef) if np.any(coef[:-1] != 0) else np.array([])
    real = [
        r.real
        for r in roots
        if abs(r.imag) <= 1e-9 * max(1.0, abs(r.real)) and -1e-12 <= r.real <= dt * (1 + 1e-12)
    ]
    return min(real) if real else None


class _Recorder:
    """Samples of one ship's run (irregular times) and its track."""

    def __init__(self, ship: Ship, state: ShipState, command: float) -> None:
        self.speed = ship.speed
        self.rows = [(0.0, *self._row(state), command, 0.0, 0.0)]

    @staticmethod
    def _row(s: ShipState) -> tuple[float, ...]:
        return (
            float(s.heading[0]),
            float(s.yaw_rate[0]),
            float(s.rudder[0]),
            float(s.roll[0]),
            float(s.pitch[0]),
        )

    def add(self, t: float, state: ShipState, command: float) -> None:
        t0, psi0 = self.rows[-1][0], self.rows[-1][1]
        row = self._row(state)
        dx, dy = track_increment(self.speed, t - t0, np.array(psi0), np.array(row[0]))
        self.rows.append((t, *row, command, self.rows[-1][7] + float(dx), self.rows[-1][8] + float(dy)))

    def trajectory(self) -> Trajectory:
        a = np.array(self.rows)
        return Trajectory(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 6], a[:, 4], a[:, 5], a[:, 7], a[:, 8])


# ---------------------------------------------------------------- zig-zag
@dataclass(frozen=True, eq=False)
class ZigZagResult:
    """Result of a zig-zag test (angles rad, times s from the first execute).

    Parameters
    ----------
    rudder, change : float
        The test's rudder angle and heading change, rad (10/10: both 10 deg).
    overshoots : tuple of float
        Overshoot angles after each rudder reversal (first, second, third), rad; nan for those not
        reached within max_time (the ship was not checked: it fails the test).
    overshoot_times : tuple of float
        Times of the heading extremes, s (nan where not reached).
    execute_times : tuple of float
        Times of the rudder orders, s (0 = first execute, then each reversal).
    period : float
        Time from the first to the third reversal (one full yaw cycle), s.
    length_over_speed : float
        L / U, s.
    first_limit, second_limit : float or None
        IMO limits for the first and second overshoot, rad (second_limit None for a 20/20 test;
        both None for other tests).
    trajectory : plant.Trajectory
        The run (times s, angles rad, positions m).
    """

    rudder: float
    change: float
    overshoots: tuple[float, ...]
    overshoot_times: tuple[float, ...]
    execute_times: tuple[float, ...]
    period: float
    length_over_speed: float
    first_limit: float | None
    second_limit: float | None
    trajectory: Trajectory

    @property
    def first_overshoot(self) -> float:
        """First overshoot angle, rad."""
        return self.overshoots[0]

    @property
    def second_overshoot(self) -> float:
        """Second overshoot angle, rad."""
        return self.overshoots[1]

    @property
    def passes_imo(self) -> bool | None:
        """True/False against MSC.137(76) for a 10/10 or 20/20 test, None for other tests."""
        if self.first_limit is None:
            return None
        ok = self.first_overshoot <= self.first_limit  # False for nan
        if self.second_limit is not None:
            ok = ok and self.second_overshoot <= self.second_limit
        return bool(ok)

    def table(self) -> str:
        """The result as a short text table in degrees and seconds."""
        name = f"{math.degrees(self.rudder):g}/{math.degrees(self.change):g} zig-zag"
        lines = [f"{name}  (L/U = {self.length_over_speed:.1f} s)"]
        for i, (o, t) in enumerate(zip(self.overshoots, self.overshoot_times, strict=True)):
            lim = self.first_limit if i == 0 else self.second_limit if i == 1 else None
            lim_s = f"  (IMO <= {math.degrees(lim):.1f} deg)" if lim is not None else ""
            lines.append(f"  overshoot {i + 1}: {math.degrees(o):6.2f} deg at t = {t:7.1f} s{lim_s}")
        lines.append(f"  period: {self.period:.1f} s   IMO: {self.passes_imo}")
        return "\n".join(lines)


def zigzag(
    ship: Ship,
    rudder: float = math.radians(10.0),
    change: float | None = None,
    *,
    dt: float = 0.1,
    overshoots: int = 3,
    max_time: float | None = None,
) -> ZigZagResult:
    """Zig-zag test (MSC.137(76) 4.2.6): rudder to starboard, reversed at +-change of heading.

    Parameters
    ----------
    ship : Ship
        The ship (its steering model, gear and speed).
    rudder : float, optional
        Rudder angle, rad (> 0, within the gear's limit). Default 10 deg.
    change : float, optional
        Heading change at which the rudder is reversed, rad (> 0). Default: equal to rudder.
    dt : float, optional
        Step, s.
    overshoots : int, optional
        Number of overshoots to record (>= 3 for the period; default 3).
    max_time : float, optional
        Give up after this time, s (default 100 L/U).

    Returns
    -------
    ZigZagResult
        Overshoots not reached within ``max_time`` are nan (the ship fails the test).
    """
    if not isinstance(ship, Ship):
        raise TypeError(f"ship must be a Ship, got {type(ship).__name__}")
    rudder = real_scalar("rudder", rudder, positive=True)
    if rudder > ship.gear.rudder_limit:
        raise ValueError(
            f"rudder must be within the gear's limit {ship.gear.rudder_limit!r} rad, got {rudder!r}"
        )
    change = rudder if change is None else real_scalar("change", change, positive=True)
    dt = real_scalar("dt", dt, positive=True)
    if isinstance(overshoots, bool) or not isinstance(overshoots, int) or overshoots < 3:
        raise ValueError(f"overshoots must be an integer >= 3, got {overshoots!r}")
    max_time = (
        100.0 * ship.length_over_speed
        if max_time is None
        else real_scalar("max_time", max_time, positive=True)
    )
    _check_steps(max_time, dt)
    batch = ShipBatch.from_ship(ship, 1, dt)
    state = initial_state(batch)
    sign = 1.0  # side of the current rudder order
    command = sign * rudder
    rec = _Recorder(ship, state, command)
    t = 0.0
    executes = [0.0]
    peaks: list[float] = []
    peak_times: list[float] = []
    searching_peak = False  # after a reversal, until the heading turns back
    peak_sign = 1.0
    while len(peaks) < overshoots:
        if t > max_time:
            break  # an unstable or sluggish ship may never complete the test: report what it did
        # The inputs were checked above and the state is step's own: no check per step (a third
        # of the step's cost).
        new = step(batch, state, command, check=False)
        p0, p1 = float(state.heading[0]), float(new.heading[0])
        v0, v1 = float(state.yaw_rate[0]), float(new.yaw_rate[0])
        coef = _hermite(dt, p0, p1, v0, v1)
        # heading extreme (overshoot peak) inside this step?
        if searching_peak and peak_sign * v1 <= 0.0 < peak_sign * v0:
            tau = _first_root(np.polyder(coef), dt)
            tau = dt if tau is None else tau
            peaks.append(peak_sign * float(np.polyval(coef, tau)) - change)
            peak_times.append(t + tau)
            searching_peak = False
        # switching heading reached inside this step?
        target = sign * change
        if sign * p1 >= change > sign * p0:
            shifted = coef.copy()
            shifted[-1] -= target
            tau = _first_root(shifted, dt)
            tau = dt if tau is None else min(max(tau, 0.0), dt)
            if 1e-9 < tau < dt:
                state = step(ShipBatch.from_ship(ship, 1, tau), state, command, check=False)
            else:
                state = new if tau >= dt else state
            t += tau
            rec.add(t, state, command)
            peak_sign = sign
            searching_peak = True
            sign = -sign
            command = sign * rudder
            executes.append(t)
            continue
        state = new
        t += dt
        rec.add(t, state, command)
    lv = ship.length_over_speed
    first_limit = second_limit = None
    if math.isclose(rudder, math.radians(10.0)) and math.isclose(change, math.radians(10.0)):
        first_limit, second_limit = imo_first_overshoot_limit(lv), imo_second_overshoot_limit(lv)
    elif math.isclose(rudder, math.radians(20.0)) and math.isclose(change, math.radians(20.0)):
        first_limit = IMO_20_20_FIRST_OVERSHOOT
    period = executes[3] - executes[1] if len(executes) > 3 else math.nan
    missing = overshoots - len(peaks)
    peaks += [math.nan] * missing
    peak_times += [math.nan] * missing
    return ZigZagResult(
        rudder,
        change,
        tuple(peaks),
        tuple(peak_times),
        tuple(executes),
        period,
        lv,
        first_limit,
        second_limit,
        rec.trajectory(),
    )


# ---------------------------------------------------------------- turning circle
@dataclass(frozen=True, eq=False)
class TurningCircleResult:
    """Result of a turning circle (distances m, times s from the rudder order).

    Parameters
    ----------
    rudder : float
        Rudder angle, rad (positive: to starboard).
    advance : float
        Distance along the original course at 90 deg heading change, m.
    transfer : float
        Distance across the original course at 90 deg heading change, m.
    tactical_diameter : float
        Distance across the original course at 180 deg heading change, m.
    steady_diameter : float
        2 U / abs(r_ss) of the steady turn the model settles in, m (r_ss the stable root of
        H(r) = K delta, :func:`steady_rate_of_turn`); nan when the model has no stable steady turn
        (a linear directionally unstable model diverges).
    time_90, time_180 : float
        Times to 90 and 180 deg of heading change, s.
    length : float
        Ship length L, m.
    trajectory : plant.Trajectory
        The run (times s, angles rad, positions m).
    """

    rudder: float
    advance: float
    transfer: float
    tactical_diameter: float
    steady_diameter: float
    time_90: float
    time_180: float
    length: float
    trajectory: Trajectory

    @property
    def passes_imo(self) -> bool:
        """Advance <= 4.5 L and tactical diameter <= 5 L (MSC.137(76) 5.3.1)."""
        return (
            self.advance <= IMO_ADVANCE * self.length
            and self.tactical_diameter <= IMO_TACTICAL_DIAMETER * self.length
        )

    def table(self) -> str:
        """The result as a short text table, in metres and ship lengths."""
        ell = self.length
        return "\n".join(
            [
                f"turning circle, rudder {math.degrees(self.rudder):g} deg",
                f"  advance           {self.advance:8.1f} m = {self.advance / ell:5.2f} L"
                f"  (IMO <= {IMO_ADVANCE} L)",
                f"  transfer          {self.transfer:8.1f} m = {self.transfer / ell:5.2f} L",
                f"  tactical diameter {self.tactical_diameter:8.1f} m = {self.tactical_diameter / ell:5.2f} L"
                f"  (IMO <= {IMO_TACTICAL_DIAMETER} L)",
                f"  steady diameter   {self.steady_diameter:8.1f} m = {self.steady_diameter / ell:5.2f} L",
                f"  IMO: {self.passes_imo}",
            ]
        )


def _crossing(rec_rows: list, target: float, speed: float) -> tuple[float, float, float]:
    """Time, x, y where abs(psi) first reaches target (Hermite in time, track within the step)."""
    for (t0, p0, v0, *_a, x0, y0), (t1, p1, v1, *_b) in itertools.pairwise(rec_rows):
        s = 1.0 if p1 >= 0 else -1.0
        if s * p1 >= target > s * p0:
            h = t1 - t0
            coef = _hermite(h, s * p0, s * p1, s * v0, s * v1)
            coef[-1] -= target
            tau = _first_root(coef, h)
            tau = h if tau is None else tau
            dx, dy = track_increment(speed, tau, np.array(p0), np.array(s * target))
            return t0 + tau, x0 + float(dx), y0 + float(dy)
    raise ValueError(f"the heading never changed by {math.degrees(target):g} deg")


def steady_rate_of_turn(ship: Ship, rudder: float) -> float:
    """Rate of turn of the stable steady turn with a constant rudder angle.

    The real root r of H(r) = n1 r + n2 abs(r) r + n3 r^3 + n5 r^5 = K delta (plant.nomoto) that is a
    stable equilibrium: H'(r) / T > 0 (first order), H'(r) / (T1 T2) > 0 and (T1 + T2) / (T1 T2) > 0
    (second order); with several, the one turning the way the rudder turns a stable ship.

    Parameters
    ----------
    ship : Ship
        The ship (its steering model).
    rudder : float
        Rudder angle delta, rad (positive to starboard).

    Returns
    -------
    float
        The steady rate of turn r, rad/s (positive to starboard); nan when no stable steady turn
        exists.
    """
    rudder = real_scalar("rudder", rudder)
    rates = _steady_rates(ship.steering, rudder, stable=True)
    return rates[-1] if rates else math.nan


def _steady_rates(st: SteeringModel, rudder: float, *, stable: bool) -> list[float]:
    """The real roots r of H(r) = K delta that are stable (or unstable) equilibria, ordered so that the
    last turns most the way the rudder turns a stable ship."""
    # H is a polynomial on either side of r = 0 (abs(r) r = r^2 or -r^2): the roots of each on its side
    roots = [root for side in (1.0, -1.0)
             for root in np.roots([st.n5, 0.0, st.n3, side * st.n2, st.n1, -st.K * rudder])
             if np.isfinite(root) and side * root.real >= 0.0]
    if isinstance(st, NomotoSecondOrder):
        scale, damped = st.T1 * st.T2, (st.T1 + st.T2) / (st.T1 * st.T2) > 0.0
    else:
        scale, damped = st.T, True
    out = []
    for root in roots:
        if abs(root.imag) > 1e-9 * max(1.0, abs(root)):
            continue
        r = root.real
        slope = st.n1 + 2.0 * st.n2 * abs(r) + r * r * (3.0 * st.n3 + 5.0 * st.n5 * r * r)
        if (damped and slope / scale > 0.0) == stable and not any(abs(r - o) <= 1e-12 * abs(r) for o in out):
            out.append(float(r))
    return sorted(out, key=lambda r: r * math.copysign(1.0, rudder) if rudder else r)


def turning_circle(
    ship: Ship,
    rudder: float | None = None,
    *,
    dt: float = 0.1,
    max_time: float | None = None,
) -> TurningCircleResult:
    """Turning circle (MSC.137(76) 4.2.2): rudder put over from a straight approach.

    Parameters
    ----------
    ship : Ship
        The ship (its steering model, gear and speed).
    rudder : float, optional
        Rudder angle, rad (non-zero, within the gear's limit; negative turns to port).
        Default: 35 deg or the gear's limit if smaller.
    dt : float, optional
        Step, s.
    max_time : float, optional
        Give up after this time, s (default 200 L/U).

    Returns
    -------
    TurningCircleResult
        Distances are given positive; transfer and tactical diameter towards the turn.
    """
    if not isinstance(ship, Ship):
        raise TypeError(f"ship must be a Ship, got {type(ship).__name__}")
    rudder = (
        min(math.radians(35.0), ship.gear.rudder_limit)
        if rudder is None
        else real_scalar("rudder", rudder, nonzero=True)
    )
    if abs(rudder) > ship.gear.rudder_limit:
        raise ValueError(
            f"rudder must be within the gear's limit {ship.gear.rudder_limit!r} rad, got {rudder!r}"
        )
    dt = real_scalar("dt", dt, positive=True)
    max_time = (
        200.0 * ship.length_over_speed
        if max_time is None
        else real_scalar("max_time", max_time, positive=True)
    )
    _check_steps(max_time, dt)
    batch = ShipBatch.from_ship(ship, 1, dt)
    state = initial_state(batch)
    rec = _Recorder(ship, state, rudder)
    t = 0.0
    side = 1.0 if rudder > 0 else -1.0
    while side * float(state.heading[0]) < 2.0 * math.pi:  # one full turn, so the turn is steady
        if t > max_time:
            raise ValueError(
                f"the ship did not turn through 360 deg in max_time = {max_time:g} s "
                f"with rudder {rudder!r} rad"
            )
        state = step(batch, state, rudder, check=False)  # inputs checked above; the state is step's
        t += dt
        rec.add(t, state, rudder)
    t90, x90, y90 = _crossing(rec.rows, math.pi / 2, ship.speed)
    t180, _x180, y180 = _crossing(rec.rows, math.pi, ship.speed)
    r_ss = steady_rate_of_turn(ship, rudder)
    steady = 2.0 * ship.speed / abs(r_ss) if r_ss != 0 else math.inf
    return TurningCircleResult(
        rudder, x90, side * y90, side * y180, steady, t90, t180, ship.length, rec.trajectory()
    )


def initial_turning(ship: Ship, *, dt: float = 0.1) -> float:
    """Initial turning ability of IMO MSC.137(76) 5.3.2: distance run until a 10 deg heading change.

    Parameters
    ----------
    ship : Ship
        The ship (its steering model, gear and speed).
    dt : float, optional
        Step, s (> 0, default 0.1).

    Returns
    -------
    float
        Distance run along the track by the time the heading has changed by 10 deg with 10 deg of
        rudder, m (IMO: at most 2.5 ship lengths).
    """
    if not isinstance(ship, Ship):
        raise TypeError(f"ship must be a Ship, got {type(ship).__name__}")
    dt = real_scalar("dt", dt, positive=True)
    batch = ShipBatch.from_ship(ship, 1, dt)
    state = initial_state(batch)
    rudder = math.radians(10.0)
    rec = _Recorder(ship, state, rudder)
    t = 0.0
    while float(state.heading[0]) < math.radians(10.0):
        if t > 100.0 * ship.length_over_speed:
            raise ValueError("the heading never changed by 10 deg with 10 deg rudder")
        state = step(batch, state, rudder, check=False)  # the state is step's own
        t += dt
        rec.add(t, state, rudder)
    t10, _x, _y = _crossing(rec.rows, math.radians(10.0), ship.speed)
    return ship.speed * t10


def _check_steps(max_time: float, dt: float) -> None:
    """Refuse a manoeuvre whose max_time / dt exceeds plant.simulate's MAX_STEPS (a unit mistake in dt)."""
    steps = max_time / dt
    if steps > MAX_STEPS:
        raise ValueError(f"max_time / dt must be at most {MAX_STEPS:,} steps, got max_time {max_time:g} s "
                         f"and dt {dt!r} s ({steps:,.0f} steps): is dt in seconds?")


# ---------------------------------------------------------------- spirals
SPIRAL_RUDDERS_DEG = (25.0, 20.0, 15.0, 10.0, 5.0, 3.0, 2.0, 1.0, 0.5, 0.0, -0.5, -1.0, -2.0, -3.0, -5.0,
                      -10.0, -15.0, -20.0, -25.0)
"""The direct spiral's rudder angles, deg, from starboard to port (run down and back up)."""


@dataclass(frozen=True, eq=False)
class SpiralResult:
    """Result of a direct or reverse spiral: the steady rate of turn against the rudder angle.

    Parameters
    ----------
    rudder : (n,) array
        Rudder angle of each point, rad, in the order run (direct: as ordered; reverse: the mean
        rudder that held the rate).
    rate : (n,) array
        Steady rate of turn of each point, rad/s (direct: reached with the rudder held; reverse:
        as ordered).
    settled : (n,) bool array
        True where the point settled within the time allowed (its rate changed by less than the
        tolerance over the last window), False where it was cut off.
    reverse : bool
        True for a reverse spiral (Bech), False for a direct one (Dieudonne).
    trajectory : plant.Trajectory
        The whole run (times s, angles rad, positions m).
    """

    rudder: np.ndarray
    rate: np.ndarray
    settled: np.ndarray
    reverse: bool
    trajectory: Trajectory

    @property
    def loop(self) -> tuple[float, float] | None:
        """The hysteresis loop of a direct spiral run down and back up: (lowest, highest) rudder angle, rad,
        at which the two passes settled on steady turns of opposite sides; None without a loop (a
        directionally stable ship, or a reverse spiral, which has a single valued curve)."""
        if self.reverse:
            return None
        inside = []
        seen: dict[float, float] = {}
        floor = 1e-3 * float(np.max(np.abs(self.rate)))  # rates this small are straight running
        for d, r in zip(self.rudder, self.rate, strict=True):
            key = round(float(d), 12)
            if key in seen and seen[key] * r < 0.0 and min(abs(seen[key]), abs(r)) > floor:
                inside.append(float(d))
            seen[key] = float(r)
        return (min(inside), max(inside)) if inside else None

    def table(self) -> str:
        """The points as a text table, in degrees and degrees per second."""
        kind = "reverse spiral" if self.reverse else "direct spiral"
        lines = [f"{kind}: rudder deg, steady rate of turn deg/s"]
        for d, r, ok in zip(self.rudder, self.rate, self.settled, strict=True):
            lines.append(f"  {math.degrees(d):7.2f}  {math.degrees(r):8.4f}{'' if ok else '  (not settled)'}")
        loop = self.loop
        if loop is not None:
            lines.append(f"  loop: {math.degrees(loop[0]):.2f} to {math.degrees(loop[1]):.2f} deg")
        return "\n".join(lines)


def _spiral_options(ship: Ship, dt: float, window: float | None, max_hold: float | None
                    ) -> tuple[float, float, float]:
    if not isinstance(ship, Ship):
        raise TypeError(f"ship must be a Ship, got {type(ship).__name__}")
    dt = real_scalar("dt", dt, positive=True)
    st = ship.steering
    slow = abs(st.T) if isinstance(st, NomotoFirstOrder) else max(abs(st.T1), abs(st.T2))
    window = 0.5 * slow if window is None else real_scalar("window", window, positive=True)
    max_hold = 40.0 * slow if max_hold is None else real_scalar("max_hold", max_hold, positive=True)
    _check_steps(max_hold, dt)
    return dt, max(window, dt), max_hold


def _settled(history: list[float], steps: int, tolerance: float) -> bool:
    """True when the last value differs from each of the values a quarter, half, three quarters and all
    of ``steps`` samples before by less than tolerance (not merely at the turning points of a slow
    oscillation)."""
    if len(history) <= steps:
        return False
    last = history[-1]
    return all(abs(last - history[-1 - (steps * k) // 4]) < tolerance for k in (1, 2, 3, 4))


def spiral(ship: Ship, rudders: np.ndarray | None = None, *, dt: float = 1.0, window: float | None = None,
           max_hold: float | None = None, tolerance: float = 1e-4) -> SpiralResult:
    """Direct spiral (Dieudonne; IMO MSC/Circ.1053, the notes to MSC.137(76)): each rudder angle held until
    the rate of turn is steady, in turn, from a steady turn at the first.

    Run down and back up (the default), a directionally unstable ship shows its hysteresis loop: in a
    range of small rudder angles it keeps turning the way it turned before (:attr:`SpiralResult.loop`).

    Parameters
    ----------
    ship : Ship
        The ship (its steering model and gear).
    rudders : (n,) array, optional
        The rudder angles in the order they are held, rad, within the gear's limit. Default:
        SPIRAL_RUDDERS_DEG (within the limit) down and back up.
    dt : float, optional
        Step, s (default 1).
    window : float, optional
        The rate is steady when it changed by less than ``tolerance`` times its size plus 1e-7
        rad/s over this time, s. Default half the slowest time constant.
    max_hold : float, optional
        Longest time each angle is held, s (then the point is marked not settled). Default 40 times
        the slowest time constant.
    tolerance : float, optional
        Relative change of the rate over ``window`` that counts as steady (default 1e-4).

    Returns
    -------
    SpiralResult
        The rudder angles as held (rad) and the steady rates they gave (rad/s).
    """
    dt, window, max_hold = _spiral_options(ship, dt, window, max_hold)
    tolerance = real_scalar("tolerance", tolerance, positive=True)
    if rudders is None:
        down = [math.radians(a) for a in SPIRAL_RUDDERS_DEG if math.radians(abs(a)) <= ship.gear.rudder_limit]
        rudders = np.array(down + down[-2::-1])
    rudders = np.asarray(rudders, dtype=np.float64)
    if rudders.ndim != 1 or rudders.size == 0 or not np.isfinite(rudders).all():
        raise ValueError(f"rudders must be a non-empty 1-d array of finite angles (rad), got {rudders!r}")
    if np.any(np.abs(rudders) > ship.gear.rudder_limit):
        raise ValueError(f"rudders must be within the gear's limit {ship.gear.rudder_limit!r} rad, "
                         f"got {rudders!r}")
    batch = ShipBatch.from_ship(ship, 1, dt)
    first = steady_rate_of_turn(ship, float(rudders[0]))
    state = initial_state(batch, yaw_rate=0.0 if math.isnan(first) else first, rudder=float(rudders[0]))
    rec = _Recorder(ship, state, float(rudders[0]))
    t, steps = 0.0, max(1, round(window / dt))
    rates, settled = [], []
    for delta in rudders:
        history = [float(state.yaw_rate[0])]
        ok = False
        for _ in range(max(1, round(max_hold / dt))):
            state = step(batch, state, float(delta), check=False)
            t += dt
            rec.add(t, state, float(delta))
            history.append(float(state.yaw_rate[0]))
            if float(state.rudder[0]) == delta and _settled(history, steps,
                                                            tolerance * abs(history[-1]) + 1e-7):
                ok = True
                break
        rates.append(history[-1])
        settled.append(ok)
    return SpiralResult(rudders.copy(), np.array(rates), np.array(settled), False, rec.trajectory())


def reverse_spiral(ship: Ship, rates: np.ndarray, *, dt: float = 1.0, window: float | None = None,
                   max_hold: float | None = None, tolerance: float = 1e-4) -> SpiralResult:
    """Reverse spiral (Bech; IMO MSC/Circ.1053): each rate of turn held by steering, the mean rudder
    that holds it measured.

    The helmsman is a proportional-integral rate controller, delta = k_p (r_c - r) + (k_p / T_i) integral
    of (r_c - r), with k_p = 10 / abs(K) rad per rad/s (the sign of the rudder's effect) and T_i the slowest
    time constant (or 30 s, if larger); it holds the unstable part of a directionally unstable ship's
    curve too, so the curve comes out single valued. The rudder of a point is the mean over the last
    ``window``.

    Parameters
    ----------
    ship : Ship
        The ship (its steering model and gear).
    rates : (n,) array
        The rates of turn to hold, rad/s, in order.
    dt, window, max_hold, tolerance : float, optional
        As for :func:`spiral`; the rudder angle's change over the window is what must settle.

    Returns
    -------
    SpiralResult
        The mean rudder angles (rad) and the ordered rates (rad/s).
    """
    dt, window, max_hold = _spiral_options(ship, dt, window, max_hold)
    tolerance = real_scalar("tolerance", tolerance, positive=True)
    rates = np.asarray(rates, dtype=np.float64)
    if rates.ndim != 1 or rates.size == 0 or not np.isfinite(rates).all():
        raise ValueError(f"rates must be a non-empty 1-d array of finite rates of turn (rad/s), "
                         f"got {rates!r}")
    st = ship.steering
    slow = abs(st.T) if isinstance(st, NomotoFirstOrder) else max(abs(st.T1), abs(st.T2))
    # the rudder's sign at high frequency (K / T, K T3 / (T1 T2)): a directionally unstable ship's
    # negative K is that of its unstable branch, not of the rudder's effect
    high = st.K / st.T if isinstance(st, NomotoFirstOrder) else st.K / (st.T1 * st.T2)
    kp = math.copysign(10.0 / abs(st.K), high)
    ki = kp / max(slow, 30.0)
    batch = ShipBatch.from_ship(ship, 1, dt)
    state = initial_state(batch, yaw_rate=float(rates[0]))
    rec = _Recorder(ship, state, 0.0)
    t, steps, integral = 0.0, max(1, round(window / dt)), 0.0
    rudders, settled = [], []
    limit = ship.gear.rudder_limit
    for target in rates:
        history = [float(state.rudder[0])]
        ok = False
        for _ in range(max(1, round(max_hold / dt))):
            error = float(target) - float(state.yaw_rate[0])
            command = kp * error + ki * integral
            if abs(command) < limit:  # no wind-up against the rudder limit
                integral += error * dt
            command = min(max(command, -limit), limit)
            state = step(batch, state, command, check=False)
            t += dt
            rec.add(t, state, command)
            history.append(float(state.rudder[0]))
            if (_settled(history, steps, tolerance * abs(history[-1]) + 1e-7)
                    and abs(error) < tolerance * abs(float(target)) + 1e-7):
                ok = True
                break
        rudders.append(float(np.mean(history[-steps:])))
        settled.append(ok)
    return SpiralResult(np.array(rudders), rates.copy(), np.array(settled), True, rec.trajectory())
