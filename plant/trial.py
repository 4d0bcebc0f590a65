"""A sea trial's record: time, heading, rudder angle, and optionally rate of turn and speed.

A :class:`Trial` holds one or more manoeuvres (zig-zag 10/10 and 20/20, turning circle, spiral,
pseudo-random rudder), each a *run* with its own start, as measured by the ship's instruments:
the gyro or satellite compass (heading), the rudder angle indicator (rudder), a rate-of-turn
sensor (rate) and the log or GNSS (speed). It is the input of :func:`plant.identify`.

Everything is checked when the trial is made, so that a bad record fails at once with a message
naming the array and the sample: NaN or infinite values, time not increasing within a run, a run
too short to fit anything, arrays of different lengths, and heading jumps of more than 180 deg
between samples (a heading wrapped to [0, 360) deg that was not unwrapped, or a glitch). Units are
SI and radians; the heading is continuous (``numpy.unwrap`` turns a wrapped record into one).

:func:`sampled_zigzag` runs a zig-zag the way a trial on a sampled record does it: the rudder
order is reversed at the first sample at which the heading has passed the switching angle,
and every quantity is recorded on a uniform time grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import real_scalar
from .dynamics import Forcing, ShipBatch, initial_state, step
from .nomoto import NomotoSecondOrder
from .ship import Ship
from .simulate import Trajectory, track_increment

FloatArray = NDArray[np.float64]

MIN_RUN_SAMPLES = 10
"""Fewest samples a run may have: fewer cannot show a ship's response to its rudder."""

MAX_HEADING_JUMP = math.pi
"""Largest heading change between two samples, rad: more is a wrapped heading or a glitch."""

MAX_RUN_LABEL = 2**53
"""Largest magnitude of a run label: every whole number up to it is exact in float64 (beyond,
labels read from a file would round into each other or overflow int64)."""

GAP_FACTOR = 5.0
"""A step longer than this many median steps is a gap that starts a new run
(:func:`plant.trial.split_at_gaps`)."""


def split_at_gaps(time: ArrayLike, gap: float | None = None) -> NDArray[np.int64]:
    """Run labels 0, 1, 2, ... for a record: a break in ``time`` longer than ``gap`` starts a new run.

    The rule for every record without run labels (a trial CSV, an NMEA log): a manoeuvre is not
    simulated across a gap, whose rudder is unknown.

    Parameters
    ----------
    time : array_like, shape (n,)
        Sample times, s.
    gap : float, optional
        Longest step within a run, s (> 0). Default :data:`plant.trial.GAP_FACTOR` times the median step.

    Returns
    -------
    ndarray of int64, shape (n,)
    """
    t = _samples("time", time, None)
    if t.size < 2:
        return np.zeros(t.size, dtype=np.int64)
    steps = np.diff(t)
    if gap is None:
        forward = steps[steps > 0.0]
        limit = GAP_FACTOR * float(np.median(forward)) if forward.size else math.inf
    else:
        limit = real_scalar("gap", gap, positive=True)
    return np.concatenate([[0], np.cumsum(steps > limit)]).astype(np.int64)


def _samples(name: str, value: ArrayLike, n: int | None) -> FloatArray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a one-dimensional array of real numbers, got {value!r}") from exc
    if arr.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {arr.shape}")
    if n is not None and arr.size != n:
        raise ValueError(f"{name} must have one value per sample of time ({n}), got {arr.size}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise ValueError(f"{name} must be finite: sample {bad[0]} is {arr[bad[0]]!r} "
                         f"({bad.size} non-finite value(s) in all)")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Trial:
    """A record of one or more steering manoeuvres.

    Parameters
    ----------
    time : array_like, shape (n,)
        Sample times, s, increasing within each run.
    heading : array_like, shape (n,)
        True heading psi, rad, continuous (not wrapped; ``numpy.unwrap`` a wrapped record).
    rudder : array_like, shape (n,)
        Rudder angle delta, rad, positive turning the ship to starboard.
    rate : array_like, shape (n,), optional
        Measured rate of turn r, rad/s. None when not measured.
    speed : float or array_like, shape (n,), optional
        Speed through the water (or over ground), m/s (> 0). None when not measured.
    run : array_like of int, shape (n,), optional
        Which manoeuvre each sample belongs to; the samples of a run are contiguous. Default:
        all one run.
    name : str, optional
        A label (the file it came from, say).

    Raises
    ------
    ValueError
        Non-finite values, arrays of different lengths, time not increasing within a run, runs
        not contiguous, a run shorter than MIN_RUN_SAMPLES samples, a heading jump of more than
        180 deg between samples, or a speed that is not positive.
    """

    time: FloatArray
    heading: FloatArray
    rudder: FloatArray
    rate: FloatArray | None = None
    speed: FloatArray | float | None = None
    run: NDArray[np.int64] | None = None
    name: str = ""
    _bounds: tuple[tuple[int, int], ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        time = _samples("time", self.time, None)
        n = time.size
        object.__setattr__(self, "time", time)
        for name in ("heading", "rudder"):
            object.__setattr__(self, name, _samples(name, getattr(self, name), n))
        if self.rate is not None:
            object.__setattr__(self, "rate", _samples("rate", self.rate, n))
        if self.speed is not None:
            if np.ndim(self.speed) == 0:
                speed: FloatArray | float = real_scalar("speed", self.speed, positive=True)
            else:
                speed = _samples("speed", self.speed, n)
                if np.any(speed <= 0.0):
                    i = int(np.flatnonzero(speed <= 0.0)[0])
                    raise ValueError(f"speed must be > 0, got {speed[i]!r} at sample {i}")
            object.__setattr__(self, "speed", speed)
        if not isinstance(self.name, str):
            raise TypeError(f"name must be a str, got {self.name!r}")
        if self.run is None:
            labels = np.zeros(n, dtype=np.int64)
        else:
            raw = _samples("run", self.run, n)
            if np.any(raw != np.round(raw)):
                raise ValueError(f"run must hold whole numbers (run labels), got {self.run!r}")
            if np.any(np.abs(raw) > MAX_RUN_LABEL):
                i = int(np.argmax(np.abs(raw) > MAX_RUN_LABEL))
                raise ValueError(f"run labels must lie within +-2**53 (exact whole numbers), got {raw[i]:g} "
                                 f"at sample {i}")
            labels = raw.astype(np.int64)
        labels.setflags(write=False)
        object.__setattr__(self, "run", labels)
        if n == 0:
            raise ValueError("time must hold at least one sample, got an empty array")
        # contiguous runs
        starts = np.concatenate([[0], np.flatnonzero(np.diff(labels)) + 1])
        ends = np.concatenate([starts[1:], [n]])
        seen: set[int] = set()
        for s in starts:
            label = int(labels[s])
            if label in seen:
                raise ValueError(f"run {label} is not contiguous: its samples must follow each other "
                                 f"(it starts again at sample {s})")
            seen.add(label)
        bounds = tuple((int(s), int(e)) for s, e in zip(starts, ends, strict=True))
        for s, e in bounds:
            label = int(labels[s])
            if e - s < MIN_RUN_SAMPLES:
                raise ValueError(f"run {label} is too short: {e - s} sample(s) (t = {time[s]:g} s to "
                                 f"{time[e - 1]:g} s), at least {MIN_RUN_SAMPLES} are needed to show the "
                                 "ship's response to its rudder")
            dt = np.diff(time[s:e])
            if np.any(dt <= 0.0):
                i = s + int(np.flatnonzero(dt <= 0.0)[0])
                raise ValueError(f"time must increase within run {label}: sample {i + 1} "
                                 f"(t = {time[i + 1]!r} s) does not follow sample {i} (t = {time[i]!r} s)")
            jumps = np.abs(np.diff(self.heading[s:e]))
            if np.any(jumps > MAX_HEADING_JUMP):
                i = s + int(np.argmax(jumps > MAX_HEADING_JUMP))
                raise ValueError(
                    f"heading jumps by {math.degrees(self.heading[i + 1] - self.heading[i]):+.1f} deg "
                    "between "
                    f"samples {i} and {i + 1} (t = {time[i]:g} s to {time[i + 1]:g} s) in run {label}: a "
                    "wrapped heading must be unwrapped first (numpy.unwrap), heading must be continuous")
        object.__setattr__(self, "_bounds", bounds)

    # ------------------------------------------------------------------ structure
    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.time.size)

    @property
    def runs(self) -> tuple[int, ...]:
        """The run labels, in the order the runs appear."""
        return tuple(int(self.run[s]) for s, _ in self._bounds)

    def run_slices(self) -> list[slice]:
        """One slice of the sample arrays per run, in order."""
        return [slice(s, e) for s, e in self._bounds]

    @property
    def duration(self) -> float:
        """Total time covered by the runs, s."""
        return float(sum(self.time[e - 1] - self.time[s] for s, e in self._bounds))

    @property
    def mean_speed(self) -> float | None:
        """Mean measured speed, m/s, or None when the trial has no speed."""
        if self.speed is None:
            return None
        return float(np.mean(self.speed))

    def conditions(self) -> dict[str, float | int | str | None]:
        """The trial's conditions: runs, samples, duration (s), rudder and heading ranges (rad), speed.

        Returns
        -------
        dict
            ``runs``, ``samples``, ``duration`` (s), ``sample_step`` (median, s),
            ``max_rudder`` (rad), ``heading_range`` (rad, largest of the runs), ``mean_speed``
            (m/s or None), ``rate_measured`` (bool as int), ``name``.
        """
        steps = np.concatenate([np.diff(self.time[sl]) for sl in self.run_slices()])
        return {
            "name": self.name,
            "runs": len(self._bounds),
            "samples": self.n,
            "duration": self.duration,
            "sample_step": float(np.median(steps)),
            "max_rudder": float(np.max(np.abs(self.rudder))),
            "heading_range": float(max(np.ptp(self.heading[sl]) for sl in self.run_slices())),
            "mean_speed": self.mean_speed,
            "rate_measured": int(self.rate is not None),
        }

    # ------------------------------------------------------------------ building
    @classmethod
    def from_trajectory(cls, trajectory: Trajectory, *, speed: float | None = None, with_rate: bool = True,
                        run: int = 0, name: str = "") -> Trial:
        """The trial a perfect set of instruments records from a simulated run.

        Parameters
        ----------
        trajectory : plant.Trajectory
            The run (its actual rudder angle is the rudder recorded).
        speed : float, optional
            Ship speed, m/s.
        with_rate : bool, optional
            Record the rate of turn too (default True).
        run : int, optional
            Run label.
        name : str, optional
            Label.

        Returns
        -------
        Trial
        """
        if not isinstance(trajectory, Trajectory):
            raise TypeError(f"trajectory must be a plant.Trajectory, got {type(trajectory).__name__}")
        n = trajectory.t.size
        return cls(trajectory.t, trajectory.psi, trajectory.rudder, trajectory.r if with_rate else None,
                   speed, np.full(n, run), name)

    @classmethod
    def concatenate(cls, trials: list[Trial], name: str = "") -> Trial:
        """Join trials into one, each of their runs a run of the result (relabelled 0, 1, 2, ...).

        Parameters
        ----------
        trials : list of Trial
            All with a rate, or none; all with a speed, or none.
        name : str, optional
            Label of the result.

        Returns
        -------
        Trial
        """
        trials = list(trials)
        if not trials or not all(isinstance(t, Trial) for t in trials):
            raise TypeError("trials must be a non-empty list of Trial")
        if len({t.rate is None for t in trials}) != 1:
            raise ValueError("trials must all have a measured rate, or none of them")
        if len({t.speed is None for t in trials}) != 1:
            raise ValueError("trials must all have a speed, or none of them")
        labels, offset = [], 0
        for t in trials:
            order = {lab: i for i, lab in enumerate(t.runs)}
            labels.append(np.array([order[int(v)] for v in t.run]) + offset)
            offset += len(t.runs)
        speed = None
        if trials[0].speed is not None:
            speed = np.concatenate([np.broadcast_to(t.speed, (t.n,)) for t in trials])
        rate = None if trials[0].rate is None else np.concatenate([t.rate for t in trials])
        return cls(np.concatenate([t.time for t in trials]), np.concatenate([t.heading for t in trials]),
                   np.concatenate([t.rudder for t in trials]), rate, speed, np.concatenate(labels), name)

    def with_noise(self, rng: np.random.Generator, heading_std: float, rate_std: float = 0.0) -> Trial:
        """The trial as noisy instruments record it: white Gaussian noise on heading and rate.

        Parameters
        ----------
        rng : numpy.random.Generator
        heading_std : float
            Standard deviation of the heading noise, rad (>= 0).
        rate_std : float, optional
            Standard deviation of the rate noise, rad/s (>= 0).

        Returns
        -------
        Trial
        """
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        hs = real_scalar("heading_std", heading_std, nonnegative=True)
        rs = real_scalar("rate_std", rate_std, nonnegative=True)
        heading = self.heading + hs * rng.standard_normal(self.n)
        rate = None if self.rate is None else self.rate + rs * rng.standard_normal(self.n)
        return Trial(self.time, heading, self.rudder, rate, self.speed, self.run, self.name)


def sampled_zigzag(
    ship: Ship,
    rudder: float = math.radians(10.0),
    change: float | None = None,
    *,
    dt: float = 1.0,
    duration: float | None = None,
    reversals: int = 4,
    bias: float = 0.0,
) -> Trajectory:
    """A zig-zag recorded on a uniform time grid, the rudder reversed at the sample past the switch.

    The rudder is ordered to +rudder at t = 0; at the first sample at which the heading has
    passed +change the order becomes -rudder, at the first past -change +rudder again, and so on
    (as a trial run from a sampled heading does it; :func:`plant.zigzag` finds the exact
    crossing instead). After ``reversals`` reversals the rudder order stays until ``duration``.

    Parameters
    ----------
    ship : Ship
        The ship sailed (its steering, gear and speed U, m/s, set the record).
    rudder : float, optional
        Rudder angle, rad (> 0). Default 10 deg.
    change : float, optional
        Heading change at which the rudder is reversed, rad (> 0). Default: equal to rudder.
    dt : float, optional
        Sample step, s (> 0). Default 1.
    duration : float, optional
        Length of the record, s. Default: long enough for ``reversals`` reversals and their
        overshoots (stops one dt after the heading has turned back the last time), at most
        50 L/U.
    reversals : int, optional
        Number of rudder reversals (>= 1). Default 4.
    bias : float, optional
        A constant yaw moment as an equivalent rudder angle, rad (weather helm, propeller
        asymmetry): the hull feels rudder + bias, the record shows the rudder. The ship starts
        at rest on a straight course (r = 0, and r' = 0 for a second-order model).

    Returns
    -------
    Trajectory
        On the grid 0, dt, 2 dt, ...; ``rudder`` is the actual rudder angle (the gear's output)
        and ``command`` the order.
    """
    if not isinstance(ship, Ship):
        raise TypeError(f"ship must be a Ship, got {type(ship).__name__}")
    rudder = real_scalar("rudder", rudder, positive=True)
    change = rudder if change is None else real_scalar("change", change, positive=True)
    dt = real_scalar("dt", dt, positive=True)
    bias = real_scalar("bias", bias)
    if isinstance(reversals, bool) or not isinstance(reversals, int) or reversals < 1:
        raise ValueError(f"reversals must be an integer >= 1, got {reversals!r}")
    limit = 50.0 * ship.length_over_speed if duration is None else real_scalar("duration", duration,
                                                                                 positive=True)
    batch = ShipBatch.from_ship(ship, 1, dt)
    state = initial_state(batch)
    if isinstance(ship.steering, NomotoSecondOrder):  # r' = 0 at the start with the bias acting too
        st = ship.steering
        state = state._replace(yaw_aux=state.yaw_aux - st.K * st.T3 / (st.T1 * st.T2) * bias)
    forcing = Forcing(np.array([bias]), np.zeros(1), np.zeros(1))
    sign, done = 1.0, 0
    rows = [(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)]
    commands = []  # the order over the step that starts at each sample
    t = 0.0
    while t < limit - 1e-9:
        command = sign * rudder
        commands.append(command)
        state = step(batch, state, command, forcing)
        t += dt
        psi, r = float(state.heading[0]), float(state.yaw_rate[0])
        rows.append((t, psi, r, float(state.rudder[0]), float(state.roll[0]), float(state.pitch[0])))
        if done == reversals:
            if duration is None and sign * r > 0.0:  # turned back after the last reversal
                break
        elif sign * psi >= change:
            sign = -sign
            done += 1
    a = np.array(rows)
    command = np.array([*commands, commands[-1]])
    psi = a[:, 1]
    dx, dy = track_increment(ship.speed, dt, psi[:-1], psi[1:])
    return Trajectory(a[:, 0], psi, a[:, 2], a[:, 3], command, a[:, 4], a[:, 5],
                      np.concatenate([[0.0], np.cumsum(dx)]), np.concatenate([[0.0], np.cumsum(dy)]))
