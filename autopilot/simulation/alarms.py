"""The alarms of a heading control system: off-heading alarm, rudder-limit indication, heading monitor.

IMO resolution A.342(IX) as amended by MSC.64(67), annex 3 (performance standards for heading
control systems) asks for an off-heading alarm (the heading deviates from the set heading beyond a
preset limit), an indication of when the rudder-angle limitation is commanded or reached (3.3),
and a heading monitor that compares the heading in use with a second, independent heading source
and alarms when they differ beyond a preset limit; MSC.74(69) annex 2 (track control) 5.3.3 asks
the same of the heading monitor in track mode. None of them, nor what is public of ISO 11674,
gives the limits or delays: those are the user's settings, and the defaults here say where their
numbers came from.

The signals are sampled; between samples they are taken as linear (the difference of two headings
along the shorter arc), so the time a limit is crossed is exact for a ramp whatever the step, and
the alarm times do not depend on dt for piecewise-linear signals. A difference "exceeds" the limit
when ``abs(wrap(difference)) > limit`` (strictly); the alarm is raised once it has exceeded the limit
continuously for ``delay`` s and cleared when it falls back to or below the limit; the time an
alarm is raised is the sum over its raisings. :func:`alarm_intervals` gives the raisings, the
``*_time`` functions their total, :class:`AlarmTimer` the same online (one step of many ships at
a time, for the rollout accumulators) with the same arithmetic.

Sources: IMO A.342(IX)/MSC.64(67) annex 3; IMO MSC.74(69) annex 2, 5.3.3; IMO A.424(XI) 4.1.2
(gyro-compass random error); the manufacturers' settings named at each default.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from numbers import Real
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from compass.frames import wrap_angle

FloatArray = NDArray[np.float64]

OFF_HEADING_LIMIT = math.radians(5.0)
"""Default off-heading limit, rad (5 deg). MSC.64(67) annex 3 leaves it to a preset; 5 deg is the
lowest setting of the off-heading limit of the Anschuetz NautoPilot 5000 (5 to 30 deg) and within
the 2 to 30 deg of the Alphatron AlphaSeaPilot MFC (their operator manuals): the tightest watch a
bridge sets in open water."""

OFF_HEADING_DELAY = 20.0
"""Default off-heading delay, s: the Raymarine ST6000/ST7000 off-course alarm sounds after the
heading has been off by more than the limit "for over 20 seconds"; the AlphaSeaPilot MFC's delay is
settable from 10 to 60 s (their manuals). The delay keeps the yaw in a seaway from raising it."""

MONITOR_LIMIT = math.radians(5.0)
"""Default heading-monitor limit, rad (5 deg): the lowest threshold of the NautoPilot 5000's heading
monitor (gyro against magnetic heading, settable 5 to 30 deg; its operator manual)."""

MONITOR_DELAY = 20.0
"""Default heading-monitor delay, s. No source found gives one: a choice, the off-heading delay's,
longer than a roll period (8 to 25 s), so that the heeling error's swing at the roll period alone
does not raise the alarm while a steady difference (deviation) does."""

GYRO_NOISE = math.radians(0.25)
"""Default noise of the second (true) heading source, rad (0.25 deg, standard deviation): IMO
A.424(XI) 4.1.2 bounds a gyro-compass's RMS difference of single heading readings from their mean
by 0.25 deg x sec(latitude); a gyro just meeting it at the equator. (A GNSS compass meeting
MSC.116(73) has a static error within 1.0 deg; give ``noise_std_rad`` for it.)"""

RUDDER_LIMIT_TOLERANCE = math.radians(0.1)
"""Default closeness to the rudder limit counted as "reached", rad (0.1 deg): a choice, far below the
resolution of a rudder angle indicator and above the round-off of the gear's clipping."""

MONITOR_STREAM = 0x6D6F6E
"""Second word of the seed of a heading monitor's noise (:func:`monitor_rng`), so that its stream is
not the environment's own for the same episode seed."""


# ----------------------------------------------------------------------------- checks
def _limit(name: str, value: object, *, upper: float = math.pi) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not 0.0 < float(value) < upper:
        raise ValueError(f"{name} must be a real number in (0, {upper:.6g}) rad, got {value!r}")
    return float(value)


def _delay(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not 0.0 <= float(value) < math.inf:
        raise ValueError(f"{name} must be a finite real number >= 0 (s), got {value!r}")
    return float(value)


def _series(name: str, value: ArrayLike, n: int | None = None) -> FloatArray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of real numbers, got {type(value).__name__}") from exc
    if n is not None and arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {arr.shape}")
    if n is not None and arr.size != n:
        raise ValueError(f"{name} must have the length of time_s ({n}), got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr[~np.isfinite(arr)][:3]!r}")
    return arr


def _time(time_s: ArrayLike) -> FloatArray:
    t = _series("time_s", time_s)
    if t.size and np.any(np.diff(t) <= 0.0):
        raise ValueError("time_s must increase strictly")
    return t


# ----------------------------------------------------------------------------- the segments
def _pieces(t0: FloatArray, t1: FloatArray, x0: FloatArray, x1: FloatArray, limit: float,
            wrap: bool) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Cut each segment [t0, t1] into pieces on which the limit is exceeded throughout or not at all.

    The signal is x0 + s (x1 - x0), s in [0, 1], with x1 - x0 the shorter arc when ``wrap``. Returns
    the pieces' start and end times and whether each exceeds (arrays of shape (..., P), in time
    order along the last axis; a piece may have zero length, and then says nothing).
    """
    if wrap:
        x0 = wrap_angle(x0)
    dx = wrap_angle(x1 - x0) if wrap else x1 - x0
    # where |x| (or |wrap(x)|) can equal the limit: x0 in [-pi, pi) and |dx| <= pi keep x in [-2pi, 2pi]
    levels = (limit, -limit, 2.0 * math.pi - limit, limit - 2.0 * math.pi) if wrap else (limit, -limit)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.stack([(c - x0) / dx for c in levels], axis=-1)
    s = np.where(np.isfinite(s) & (s > 0.0) & (s < 1.0), s, 1.0)
    s = np.sort(s, axis=-1)
    ends = (*s.shape[:-1], 1)
    edges = np.concatenate([np.zeros(ends), s, np.ones(ends)], axis=-1)
    lo, hi = edges[..., :-1], edges[..., 1:]
    mid = x0[..., None] + 0.5 * (lo + hi) * dx[..., None]
    over = np.abs(wrap_angle(mid) if wrap else mid) > limit
    span = (t1 - t0)[..., None]
    return t0[..., None] + lo * span, t0[..., None] + hi * span, over


def alarm_intervals(time_s: ArrayLike, difference_rad: ArrayLike, limit_rad: float, delay_s: float = 0.0,
                    *, wrap: bool = True) -> FloatArray:
    """When an alarm on ``|difference| > limit`` for longer than ``delay`` is raised and cleared.

    Parameters
    ----------
    time_s : array_like, shape (n,)
        Sample times, s, increasing.
    difference_rad : array_like, shape (n,)
        The monitored difference, rad (linear between samples; along the shorter arc when ``wrap``).
    limit_rad : float
        The limit, rad (> 0; below pi when ``wrap``).
    delay_s : float, optional
        How long the limit must be exceeded before the alarm is raised, s (>= 0). Default 0.
    wrap : bool, optional
        True (default): the difference is an angle, compared as ``|wrap(difference)|``; False: as
        ``|difference|`` (a rudder angle).

    Returns
    -------
    ndarray, shape (k, 2)
        Each raising: the time it is raised (the start of the exceedance plus the delay) and the
        time it is cleared (the difference back at the limit, or the last sample if it never is).
    """
    begin, end, delay = _exceedances(time_s, difference_rad, limit_rad, delay_s, wrap)
    raised = (end - begin) - delay > 0.0
    return np.stack([begin[raised] + delay, end[raised]], axis=-1).reshape(-1, 2)


def _exceedances(time_s: ArrayLike, difference_rad: ArrayLike, limit_rad: float, delay_s: float,
                 wrap: bool) -> tuple[FloatArray, FloatArray, float]:
    """The start and end times of every exceedance of the limit (maximal runs), and the delay."""
    t = _time(time_s)
    x = _series("difference_rad", difference_rad, t.size)
    limit = _limit("limit_rad", limit_rad, upper=math.pi if wrap else math.inf)
    delay = _delay("delay_s", delay_s)
    if t.size < 2:
        return np.zeros(0), np.zeros(0), delay
    start, end, over = (a.ravel() for a in _pieces(t[:-1], t[1:], x[:-1], x[1:], limit, wrap))
    keep = end > start
    start, end, over = start[keep], end[keep], over[keep]
    before = np.concatenate([[False], over[:-1]])
    after = np.concatenate([over[1:], [False]])
    return start[over & ~before], end[over & ~after], delay


def _alarm_seconds(time_s: ArrayLike, difference_rad: ArrayLike, limit_rad: float, delay_s: float,
                   wrap: bool = True) -> float:
    """Seconds of alarm: the sum over the exceedances of their length less the delay (the same
    arithmetic as :class:`AlarmTimer`)."""
    begin, end, delay = _exceedances(time_s, difference_rad, limit_rad, delay_s, wrap)
    return float(np.sum(np.maximum((end - begin) - delay, 0.0)))


def off_heading_time(time_s: ArrayLike, heading_rad: ArrayLike, set_heading_rad: ArrayLike | float,
                     limit_rad: float = OFF_HEADING_LIMIT, delay_s: float = OFF_HEADING_DELAY) -> float:
    """Seconds during which the off-heading alarm is raised.

    Raised when ``|wrap(heading - set heading)| > limit`` has held continuously for longer than
    ``delay_s`` (from the moment the delay has elapsed until the difference falls back to the limit).

    Parameters
    ----------
    time_s : array_like, shape (n,)
        Sample times, s, increasing.
    heading_rad : array_like, shape (n,)
        The heading the autopilot steers by (the compass heading), rad.
    set_heading_rad : float or array_like, shape (n,)
        The set heading, rad (an array for a moving set course).
    limit_rad : float, optional
        Off-heading limit, rad. Default :data:`OFF_HEADING_LIMIT`.
    delay_s : float, optional
        Delay, s. Default :data:`OFF_HEADING_DELAY`.

    Returns
    -------
    float
        s.
    """
    return _headings_apart(time_s, ("heading_rad", heading_rad), ("set_heading_rad", set_heading_rad),
                           limit_rad, delay_s)


def heading_monitor_time(time_s: ArrayLike, heading_a_rad: ArrayLike, heading_b_rad: ArrayLike,
                         limit_rad: float = MONITOR_LIMIT, delay_s: float = MONITOR_DELAY) -> float:
    """Seconds during which the heading monitor's alarm is raised: two heading sources compared.

    Parameters
    ----------
    time_s : array_like, shape (n,)
        Sample times, s, increasing.
    heading_a_rad, heading_b_rad : array_like, shape (n,)
        The heading in use (the magnetic compass, corrected for variation) and the second source
        (:func:`true_heading_source`), rad.
    limit_rad : float, optional
        Monitor limit, rad. Default :data:`MONITOR_LIMIT`.
    delay_s : float, optional
        Delay, s. Default :data:`MONITOR_DELAY`.

    Returns
    -------
    float
        s.
    """
    return _headings_apart(time_s, ("heading_a_rad", heading_a_rad), ("heading_b_rad", heading_b_rad),
                           limit_rad, delay_s)


def _headings_apart(time_s: ArrayLike, a: tuple[str, ArrayLike], b: tuple[str, ArrayLike], limit_rad: float,
                    delay_s: float) -> float:
    """Seconds of alarm on two headings (each with its argument's name) apart by more than the limit."""
    t = _time(time_s)
    return _alarm_seconds(t, wrap_angle(_series(*a, t.size) - _series(*b, t.size)), limit_rad, delay_s)


def rudder_limit_time(time_s: ArrayLike, rudder_rad: ArrayLike, limit_rad: float,
                      tolerance_rad: float = RUDDER_LIMIT_TOLERANCE) -> float:
    """Seconds during which the rudder-limit indication shows: the rudder within ``tolerance`` of its limit.

    Parameters
    ----------
    time_s : array_like, shape (n,)
        Sample times, s, increasing.
    rudder_rad : array_like, shape (n,)
        Rudder angle, rad (commanded or measured: MSC.64(67) annex 3, 3.3 asks for either).
    limit_rad : float
        The rudder-angle limitation, rad (> 0).
    tolerance_rad : float, optional
        How close to the limit counts as at it, rad (>= 0, below the limit). Default
        :data:`RUDDER_LIMIT_TOLERANCE`.

    Returns
    -------
    float
        s (no delay: an indication, not an alarm).
    """
    limit = _limit("limit_rad", limit_rad, upper=math.inf)
    if (isinstance(tolerance_rad, bool) or not isinstance(tolerance_rad, Real)
            or not 0.0 <= tolerance_rad < limit):
        raise ValueError(f"tolerance_rad must be a real number in [0, limit_rad) = [0, {limit:.6g}) rad, got "
                         f"{tolerance_rad!r}")
    level = math.nextafter(limit - float(tolerance_rad), 0.0)  # at the level itself counts as reached
    return _alarm_seconds(time_s, rudder_rad, level, 0.0, wrap=False)


def true_heading_source(true_heading_rad: ArrayLike, rng: np.random.Generator,
                        noise_std_rad: float = GYRO_NOISE) -> FloatArray:
    """The second heading source of the monitor: a gyro or GNSS compass, true heading plus its own noise.

    Parameters
    ----------
    true_heading_rad : array_like
        The ship's true heading, rad (wrapped or not: the noise is added as it is).
    rng : numpy.random.Generator
        The source's noise (white, Gaussian; :func:`monitor_rng` seeds one per episode).
    noise_std_rad : float, optional
        Its standard deviation, rad (>= 0). Default :data:`GYRO_NOISE`.

    Returns
    -------
    ndarray
        ``true_heading_rad + noise_std_rad * rng.standard_normal(shape)``, rad.
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    if (isinstance(noise_std_rad, bool) or not isinstance(noise_std_rad, Real)
            or not 0.0 <= noise_std_rad < math.pi):
        raise ValueError(f"noise_std_rad must be a real number in [0, pi) rad, got {noise_std_rad!r}")
    psi = np.asarray(true_heading_rad, dtype=np.float64)
    return psi + float(noise_std_rad) * rng.standard_normal(psi.shape)


def monitor_rng(seed: int) -> np.random.Generator:
    """The Generator of the second heading source's noise for the episode of ``seed``."""
    return np.random.default_rng([int(seed), MONITOR_STREAM])


# ----------------------------------------------------------------------------- online
class AlarmTimer:
    """The alarm of :func:`alarm_intervals` kept online for ``n`` ships, one sample at a time.

    Parameters
    ----------
    n : int
        Ships (the arrays of :meth:`update` have shape (n,)).
    limit_rad, delay_s : float
        As :func:`alarm_intervals`.
    wrap : bool, optional
        As :func:`alarm_intervals`. Default True.
    """

    def __init__(self, n: int, limit_rad: float, delay_s: float, *, wrap: bool = True) -> None:
        self.limit = _limit("limit_rad", limit_rad, upper=math.pi if wrap else math.inf)
        self.delay = _delay("delay_s", delay_s)
        self.wrap = wrap
        self.total = np.zeros(n)
        self.since = np.full(n, np.nan)  # start of the exceedance under way (nan: none)
        self.time: float | None = None
        self.x: FloatArray | None = None

    def update(self, time_s: float, difference_rad: ArrayLike) -> None:
        """Add the sample at ``time_s`` (after the previous one) of every ship's difference, rad."""
        x = np.array(difference_rad, dtype=np.float64)
        t = float(time_s)
        if self.time is not None:
            if not t > self.time:
                raise ValueError(f"time_s must increase, got {t!r} after {self.time!r}")
            n = x.shape
            start, end, over = _pieces(np.full(n, self.time), np.full(n, t), self.x, x, self.limit, self.wrap)
            for p in range(start.shape[-1]):
                s, e, o = start[:, p], end[:, p], over[:, p]
                real = e > s
                begin = real & o & np.isnan(self.since)
                self.since = np.where(begin, s, self.since)
                stop = real & ~o & ~np.isnan(self.since)
                self.total += np.where(stop, np.maximum((s - self.since) - self.delay, 0.0), 0.0)
                self.since = np.where(stop, np.nan, self.since)
        self.time, self.x = t, x

    def seconds(self) -> FloatArray:
        """Each ship's seconds of alarm so far (an alarm still raised counted to the last sample)."""
        if self.time is None:
            return self.total.copy()
        running = np.maximum((self.time - self.since) - self.delay, 0.0)
        return self.total + np.where(np.isnan(self.since), 0.0, running)


@dataclass(frozen=True)
class AlarmSettings:
    """The settings of the off-heading alarm and the heading monitor watched during a rollout.

    Parameters
    ----------
    off_heading_limit, off_heading_delay : float, optional
        rad and s. Defaults :data:`OFF_HEADING_LIMIT`, :data:`OFF_HEADING_DELAY`.
    monitor_limit, monitor_delay : float, optional
        rad and s. Defaults :data:`MONITOR_LIMIT`, :data:`MONITOR_DELAY`.
    gyro_noise : float, optional
        Noise of the monitor's true-heading source, rad. Default :data:`GYRO_NOISE`.
    """

    off_heading_limit: float = OFF_HEADING_LIMIT
    off_heading_delay: float = OFF_HEADING_DELAY
    monitor_limit: float = MONITOR_LIMIT
    monitor_delay: float = MONITOR_DELAY
    gyro_noise: float = GYRO_NOISE

    def __post_init__(self) -> None:
        for name in ("off_heading_limit", "monitor_limit"):
            object.__setattr__(self, name, _limit(name, getattr(self, name)))
        for name in ("off_heading_delay", "monitor_delay"):
            object.__setattr__(self, name, _delay(name, getattr(self, name)))
        g = self.gyro_noise
        if isinstance(g, bool) or not isinstance(g, Real) or not 0.0 <= g < math.pi:
            raise ValueError(f"gyro_noise must be a real number in [0, pi) rad, got {g!r}")
        object.__setattr__(self, "gyro_noise", float(g))


class RolloutAlarms:
    """The off-heading alarm and the heading monitor of a vector environment's ships, watched online.

    Ship i's second heading source draws its noise from :func:`monitor_rng` of its episode seed, one
    draw per step (so a recording of the same episode with :func:`true_heading_source` and the same
    Generator has the same noise, and the numbers depend only on the seed, not on the batch).

    Parameters
    ----------
    settings : AlarmSettings
    seeds : sequence of int
        Each ship's episode seed.
    steps : int
        Steps of the episode.
    """

    def __init__(self, settings: AlarmSettings, seeds: Sequence[int], steps: int) -> None:
        n = len(seeds)
        self.off_heading = AlarmTimer(n, settings.off_heading_limit, settings.off_heading_delay)
        self.monitor = AlarmTimer(n, settings.monitor_limit, settings.monitor_delay)
        draws = {s: true_heading_source(np.zeros(steps), monitor_rng(s), settings.gyro_noise)
                 for s in set(seeds)}
        self.noise = np.stack([draws[s] for s in seeds]) if n else np.zeros((0, steps))

    def update(self, step: int, info: Mapping[str, FloatArray]) -> None:
        """Watch the info of step ``step`` (1 for the first step after the reset)."""
        t = float(info["time"][0])
        self.off_heading.update(t, info["compass_error"])
        gyro = info["true_heading"] + self.noise[:, step - 1]
        self.monitor.update(t, wrap_angle(info["compass_heading"] - gyro))


# ----------------------------------------------------------------------------- a recorded run
def alarm_summary(info: Mapping[str, ArrayLike], rudder_limit_rad: float, rng: np.random.Generator, *,
                  start_s: float = 0.0, off_heading_limit_rad: float = OFF_HEADING_LIMIT,
                  off_heading_delay_s: float = OFF_HEADING_DELAY, monitor_limit_rad: float = MONITOR_LIMIT,
                  monitor_delay_s: float = MONITOR_DELAY,
                  gyro_noise_rad: float = GYRO_NOISE) -> dict[str, Any]:
    """The alarms of one recorded run (the info keys of envs.INFO_KEYS, one ship's series).

    Parameters
    ----------
    info : mapping
        ``time``, ``compass_heading``, ``compass_error`` (compass minus set heading, the off-heading
        difference), ``true_heading`` and ``rudder``, arrays of one length (rad, s).
    rudder_limit_rad : float
        The gear's rudder limit, rad.
    rng : numpy.random.Generator
        The second heading source's noise.
    start_s : float, optional
        Alarms are watched from this time on, s (a course change's turn left out). Default 0.
    off_heading_limit_rad, off_heading_delay_s, monitor_limit_rad, monitor_delay_s, gyro_noise_rad : float
        The settings (defaults: this module's constants).

    Returns
    -------
    dict
        ``off_heading_alarm_s``, ``heading_monitor_alarm_s``, ``rudder_limit_s`` (s).
    """
    t = _time(info["time"])
    keep = t >= float(start_s)
    gyro = true_heading_source(np.asarray(info["true_heading"], dtype=np.float64), rng, gyro_noise_rad)
    tk = t[keep]
    return {
        "off_heading_alarm_s": _alarm_seconds(
            tk, np.asarray(info["compass_error"], dtype=np.float64)[keep], off_heading_limit_rad,
            off_heading_delay_s),
        "heading_monitor_alarm_s": heading_monitor_time(
            tk, np.asarray(info["compass_heading"], dtype=np.float64)[keep], gyro[keep], monitor_limit_rad,
            monitor_delay_s),
        "rudder_limit_s": rudder_limit_time(tk, np.asarray(info["rudder"], dtype=np.float64)[keep],
                                            rudder_limit_rad),
    }
