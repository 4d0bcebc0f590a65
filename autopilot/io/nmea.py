"""NMEA 0183 logs: read a ship's heading, rudder and rate of turn; write a simulated voyage.

Reading (:func:`read_log`). Each line is parsed by pynmea2 (Tim Horton et al., the pynmea2
package) and the sentences used are (sentence, usual talkers, what it gives)

- HDT (talkers HE, HN, GP, IN): true heading (gyro or satellite compass), deg
- HDG (talkers HC): magnetic sensor (compass) heading, and the deviation and variation fields, deg
- HDM (talkers HC): magnetic heading, deg (taken as the compass heading: see
  :meth:`NMEALog.deviation_table`)
- ROT (talkers TI, HE): rate of turn, deg/min, negative: bow turns to port; status A = valid
- RSA (talkers II, AG, RC): rudder sensor angle (starboard or single rudder), deg, negative: bow turns
  to port
- VTG (talkers GP, GN): speed over ground, knots (or km/h)
- RMC (talkers GP, GN): time and date, position, speed and course over ground, magnetic variation
- ZDA (talkers GP, GN, ZA): time and date

(NMEA 0183 standard, version 4.11 (2018), National Marine Electronics Association; the
fields as pynmea2 names them.) Time comes from the sentences: every sentence takes the time of
the latest RMC or ZDA before it (their fractions of a second honoured), as seconds from the
log's first time. A lost or corrupt time mark is recognised by its consequence, a sentence
(type and talker) arriving more often since the last mark than in any of the recent seconds:
from it to the next mark the sentences have no known time and are counted, not used, so that
no second's data takes the time of the second before. A time of day that starts again at 00:00
with a date that did not advance is taken as the next day (counted). A line is used only when
it is a whole sentence with a correct checksum, a known talker, and fields that parse and lie
in their ranges (headings 0-360 deg, rudder within +-90 deg, speeds below 60 kn, variation and
deviation within +-180 deg, latitude within +-90 deg; numbers as NMEA writes them, digits with
one optional point and sign); every other line is counted by what was wrong with it (bad
checksum, no checksum or cut short, not NMEA at all, unknown sentence type or talker, bad or
invalid fields, no time yet) and reported by :meth:`NMEALog.report`: never fatal, never dropped
without a count.

Several true-heading sources (HDT from a gyro, HE, and a satellite compass, GP or GN, say) are
kept apart: one is used, the one asked for, else the one with the most sentences (the first in
the log on a tie), and the others are reported. A heading that jumps from its neighbours by
more than a ship can turn (``max_rate``, default :data:`MAX_TURN_RATE`, over the time between
them plus one second, the resolution of the time marks) is an outlier: dropped, counted, and
warned of (:class:`LogWarning`). Compass sentences (HDG, HDM) are paired with the true heading
of the same time mark, whatever their order within it, else with the true heading interpolated
between the time marks around them.

Writing (:func:`write_log`). One RMC (or ZDA), HDT, HDG (magnetic sensor heading with the
deviation and variation fields), ROT and RSA per sample, built by pynmea2 with their
checksums, so that any NMEA tool or chart plotter can replay a simulated voyage. A track laid
off across a pole is folded back over it (the latitude stays within +-90 deg, the longitude
goes over to the other side).

Units: the API is SI and radians; degrees, knots and deg/min only in the sentences.
"""

from __future__ import annotations

import datetime as _dt
import functools
import io
import math
import os
import re
import warnings
from collections import Counter, deque
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

import plant

from .._checks import real_array, real_scalar
from .outputs import atomic_open

FloatArray = NDArray[np.float64]

USED_SENTENCES = ("HDT", "HDG", "HDM", "ROT", "RSA", "VTG", "RMC", "ZDA")
"""The sentence types read."""

KNOWN_TALKERS = frozenset({
    "AG", "AP", "BD", "CD", "CR", "CS", "CT", "CV", "CX", "DE", "DF", "EC", "EI", "EP", "ER", "GA",
    "GB", "GI", "GL", "GN", "GP", "GQ", "HC", "HE", "HN", "II", "IN", "LC", "NL", "RA", "RC", "SD",
    "SN", "SS", "TI", "UP", "VD", "VM", "VR", "VW", "WI", "YX", "ZA", "ZC", "ZQ", "ZV",
})
"""Talker identifiers of NMEA 0183 (v4.11): navigation receivers (GP, GL, GA, GB, GN, GQ, BD), heading
sensors (HC magnetic compass, HE north-seeking gyro, HN non-north-seeking gyro), TI turn-rate indicator,
AG/AP autopilots, II/IN integrated instruments and navigation, RC propulsion/rudder control, and the
other assigned identifiers; a sentence from any other talker is counted and not used."""

KNOTS = 1852.0 / 3600.0
"""One knot in m/s."""

EARTH_RADIUS = 6371000.0
"""Mean earth radius, m: the written positions are the track laid off from the start on a sphere."""

MAX_TURN_RATE = math.radians(20.0)
"""Largest rate of turn a heading may show between samples, rad/s (20 deg/s): displacement ships
turn at a few deg/s at most, a planing craft's hardest turn at some 20 deg/s; more is a glitch of
the sensor or the link."""

MAX_SPEED_KNOTS = 60.0
"""Largest speed accepted from RMC or VTG, knots: faster than any ship the Nomoto models describe."""

_CHECKSUM = re.compile(r"\*[0-9A-Fa-f]{2}\s*$")
_DECIMAL = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)")
"""A number as NMEA 0183 writes it (Python's float() also takes '1_0.5', '1e3', 'inf', 'nan')."""
_HISTORY = 8
"""Seconds (time marks) over which the usual number of each sentence per second is taken."""


class LogWarning(UserWarning):
    """Something in a log was dropped that a user should know of (heading outliers)."""


# ============================================================================ reading
@dataclass(frozen=True, eq=False)
class Series:
    """Timed samples of one quantity from a log.

    Attributes
    ----------
    time : ndarray
        Time of each sample, s from the log's first time mark.
    value : ndarray
        The samples (SI: rad, rad/s, m/s), one row per sample (columns for several values).
    line : ndarray of int
        The line number of each sample.
    """

    time: FloatArray
    value: FloatArray
    line: NDArray[np.int64]

    def __len__(self) -> int:
        return int(self.time.size)


@dataclass(frozen=True, eq=False)
class NMEALog:
    """What a log held: timed series of headings, rudder, rate and speed, and the counts of its lines.

    Attributes
    ----------
    source : str
        The file read (or "<lines>").
    start : datetime.datetime or None
        UTC time of the first time mark (RMC or ZDA); None when there was none.
    true_heading : Series
        HDT: true heading, rad, of the one source used (``heading_source``), outliers dropped.
    compass : Series
        HDG and HDM: columns compass heading (rad), deviation field (rad, NaN if empty),
        variation field (rad, NaN if empty), 1 for HDG or 0 for HDM.
    rate : Series
        ROT: rate of turn, rad/s.
    rudder : Series
        RSA: rudder angle (starboard or single rudder sensor), rad.
    speed : Series
        VTG and RMC: speed over ground, m/s.
    position : Series
        RMC: columns latitude (deg), longitude (deg), variation (rad, NaN if empty).
    marks : ndarray
        Times of the time marks, s.
    dates : tuple of datetime.date
        The UTC date of each RMC position (for the WMM field).
    counts : dict
        Lines read, used, and each kind of problem (see :meth:`report`).
    problems : tuple of str
        The first few problems, each with its line number.
    heading_source : str or None
        The talker whose HDT sentences give ``true_heading`` (None when the log has none).
    heading_sources : dict of str to int
        Every HDT talker and its number of usable sentences.
    """

    source: str
    start: _dt.datetime | None
    true_heading: Series
    compass: Series
    rate: Series
    rudder: Series
    speed: Series
    position: Series
    marks: FloatArray
    dates: tuple[_dt.date, ...]
    counts: dict[str, Any]
    problems: tuple[str, ...] = field(repr=False)
    heading_source: str | None = None
    heading_sources: dict[str, int] = field(default_factory=dict)

    def report(self) -> str:
        """One line on how the log was read: lines used, and every kind of line not used, counted."""
        c = self.counts
        parts = [f"{c['lines']} lines, {c['used']} sentences used"]
        for key, label in (("blank", "blank"), ("not_nmea", "not NMEA"),
                           ("no_checksum", "without checksum or cut short"), ("bad_checksum", "bad checksum"),
                           ("malformed", "malformed"), ("bad_field", "bad fields"),
                           ("invalid", "flagged invalid"), ("untimed", "before the first RMC/ZDA"),
                           ("time_backwards", "time marks going back"),
                           ("mark_lost", "after a lost or corrupt RMC/ZDA (no time known)"),
                           ("date_not_advanced", "time marks past midnight with the date not advanced "
                                                 "(taken as the next day)"),
                           ("outliers", "headings dropped as outliers (jumps beyond the rate a ship "
                                        "can turn)")):
            if c.get(key):
                parts.append(f"{c[key]} {label}")
        if len(self.heading_sources) > 1:
            others = ", ".join(f"{k} {v}" for k, v in sorted(self.heading_sources.items())
                               if k != self.heading_source)
            parts.append(f"true heading (HDT) from {self.heading_source} "
                         f"({self.heading_sources[self.heading_source]}); not used: {others}")
        for key, label in (("unknown_talker", "unknown talker"), ("unknown_sentence", "unknown sentence"),
                           ("unused_sentence", "not used")):
            if c.get(key):
                detail = ", ".join(f"{k} {v}" for k, v in sorted(c[key].items()))
                parts.append(f"{sum(c[key].values())} {label} ({detail})")
        return "; ".join(parts)

    @property
    def has_problems(self) -> bool:
        """True when some line was not used for a reason other than being blank or of a type not needed."""
        c = self.counts
        return bool(c["not_nmea"] or c["no_checksum"] or c["bad_checksum"] or c["malformed"] or c["bad_field"]
                    or c["invalid"] or c["untimed"] or c["time_backwards"] or c["unknown_talker"]
                    or c["mark_lost"] or c["outliers"])

    # ------------------------------------------------------------------ identification trial
    def trial(self, *, gap: float | None = None, name: str | None = None) -> plant.Trial:
        """The identification trial: per time mark, the last HDT, RSA (and ROT, speed) at that time.

        Parameters
        ----------
        gap : float, optional
            A break longer than this between used time marks starts a new run, s (default
            :func:`plant.trial.split_at_gaps`'s: five times the median step).
        name : str, optional
            The trial's label (default the source).

        Returns
        -------
        plant.Trial
            Heading unwrapped; rate when the log has ROT; speed when it has VTG or RMC speeds.

        Raises
        ------
        ValueError
            When the log has no time marks, no HDT or no RSA, or too few complete samples.
        """
        if self.marks.size == 0:
            raise ValueError(f"{self.source}: no RMC or ZDA sentence: the log has no time, so no trial")
        for series, what in ((self.true_heading, "HDT (true heading)"), (self.rudder, "RSA (rudder angle)")):
            if len(series) == 0:
                raise ValueError(f"{self.source}: no usable {what} sentence: a trial needs heading and "
                                 "rudder")
        epochs = np.unique(self.marks)
        use_rate = len(self.rate) > 0

        def last(series: Series) -> FloatArray:
            # the last sample at each epoch time (NaN where none)
            out = np.full(epochs.size, np.nan)
            idx = np.searchsorted(epochs, series.time)
            ok = (idx < epochs.size) & (epochs[np.minimum(idx, epochs.size - 1)] == series.time)
            out[idx[ok]] = series.value[ok] if series.value.ndim == 1 else series.value[ok, 0]
            return out

        psi, rudder = last(self.true_heading), last(self.rudder)
        rate = last(self.rate) if use_rate else None
        complete = np.isfinite(psi) & np.isfinite(rudder)
        if rate is not None:
            complete &= np.isfinite(rate)
        t = epochs[complete]
        if t.size < plant.trial.MIN_RUN_SAMPLES:
            raise ValueError(f"{self.source}: only {t.size} time marks have heading, rudder"
                             + (" and rate" if use_rate else "") + " together; a trial needs at least "
                             f"{plant.trial.MIN_RUN_SAMPLES}")
        speed = None
        if len(self.speed):
            idx = np.searchsorted(self.speed.time, t, side="right") - 1
            speed = self.speed.value[np.maximum(idx, 0)]  # the latest speed (or the first, before it)
            if np.any(speed <= 0.0):
                speed = None  # a ship lying still or a log without speed through the water
        run = plant.trial.split_at_gaps(t, gap)
        heading = np.unwrap(psi[complete])
        return plant.Trial(t, heading, rudder[complete], None if rate is None else rate[complete], speed, run,
                           self.source if name is None else name)

    # ------------------------------------------------------------------ deviation
    def deviation_table(self, *, max_age: float = 1.0) -> tuple[FloatArray, FloatArray, dict[str, int]]:
        """Compass headings and their deviations, from HDG/HDM against HDT.

        Each compass sentence is paired with the true heading (HDT) of the same time mark (the
        one nearest to it in the log when there are several, before or after it), else with the
        true heading interpolated (along the shorter arc) between the HDT before and after it when
        both are at most ``max_age`` s away; a compass sentence with neither is unpaired. The
        deviation is (true heading - variation) - compass heading, wrapped, east positive; the
        compass heading is HDG's magnetic sensor heading (or HDM's heading: a compass that sends
        HDM without correcting its deviation sends its compass heading; one that corrects it
        gives the residual deviation). The variation is HDG's own field, else the latest RMC's,
        else the World Magnetic Model (WMM2025) at the latest RMC position and date.

        Parameters
        ----------
        max_age : float, optional
            Largest time between a compass sentence and each of the two HDT its true heading is
            interpolated between, s (>= 0). Default 1.

        Returns
        -------
        headings : ndarray
            Compass headings z, rad.
        deviations : ndarray
            Deviations, rad.
        sources : dict of str to int
            How many samples took their variation from "HDG", "RMC" and "WMM", and how many
            compass sentences had no HDT to pair with ("unpaired").

        Raises
        ------
        ValueError
            No HDG/HDM or no HDT sentences, or no variation for some sample (no HDG field, no
            RMC variation and no RMC position).
        """
        max_age = real_scalar("max_age", max_age, nonnegative=True)
        if len(self.compass) == 0:
            raise ValueError(f"{self.source}: no usable HDG or HDM sentence: no compass heading to analyse")
        if len(self.true_heading) == 0:
            raise ValueError(f"{self.source}: no usable HDT sentence: no true heading to compare the "
                             "compass with")
        import compass

        true_at = _true_heading_at(self.true_heading, self.compass.time, self.compass.line, max_age)
        paired = np.isfinite(true_at)
        sources = Counter({"HDG": 0, "RMC": 0, "WMM": 0, "unpaired": int(np.sum(~paired))})
        z_all, dev_all = [], []
        pos = self.position
        for i in np.flatnonzero(paired):
            z, _, var, _ = self.compass.value[i]
            line = self.compass.line[i]
            if not math.isfinite(var):
                k = int(np.searchsorted(pos.line, line)) - 1
                if k < 0:
                    raise ValueError(f"{self.source} line {line}: no variation: the compass sentence "
                                     "has none and "
                                     "no RMC (variation or position for the WMM) comes before it")
                var = pos.value[k, 2]
                if math.isfinite(var):
                    sources["RMC"] += 1
                else:
                    lat, lon = round(pos.value[k, 0], 2), round(pos.value[k, 1], 2)
                    var = _wmm_declination(lat, lon, self.dates[k])
                    sources["WMM"] += 1
            else:
                sources["HDG"] += 1
            true = true_at[i]
            z_all.append(z)
            dev_all.append(float(compass.wrap_angle(true - var - z)))
        if not z_all:
            raise ValueError(f"{self.source}: no compass sentence has an HDT at its time mark or HDT "
                             f"within {max_age:g} s on both sides of it")
        return np.array(z_all), np.array(dev_all), dict(sources)


def _true_heading_at(hdt: Series, time: FloatArray, line: NDArray[np.int64], max_age: float) -> FloatArray:
    """The true heading at each (time, line) of another sentence: the HDT of the same time mark nearest
    in line order, else interpolated between the HDT around it within ``max_age`` s (NaN: none)."""
    out = np.full(time.size, np.nan)
    ht, hv, hl = hdt.time, hdt.value, hdt.line
    if ht.size == 0:
        return out
    lo = np.searchsorted(ht, time, side="left")
    hi = np.searchsorted(ht, time, side="right")
    for i in range(time.size):
        a, b = int(lo[i]), int(hi[i])
        if b > a:  # HDT at the same time mark: the one nearest in the log
            out[i] = hv[a + int(np.argmin(np.abs(hl[a:b] - line[i])))]
        elif 0 < a < ht.size and time[i] - ht[a - 1] <= max_age and ht[a] - time[i] <= max_age:
            f = (time[i] - ht[a - 1]) / (ht[a] - ht[a - 1])
            step = math.remainder(hv[a] - hv[a - 1], 2.0 * math.pi)
            out[i] = (hv[a - 1] + f * step) % (2.0 * math.pi)
    return out


@functools.lru_cache(maxsize=1024)
def _wmm_declination(latitude_deg: float, longitude_deg: float, date: _dt.date) -> float:
    import compass

    return compass.EarthField.from_wmm(latitude_deg, longitude_deg, date).declination


class _Reader:
    """The state of one pass over a log's lines."""

    def __init__(self) -> None:
        self.counts: dict[str, Any] = {
            "lines": 0, "used": 0, "blank": 0, "not_nmea": 0, "no_checksum": 0, "bad_checksum": 0,
            "malformed": 0, "bad_field": 0, "invalid": 0, "untimed": 0, "time_backwards": 0,
            "mark_lost": 0, "date_not_advanced": 0, "outliers": 0,
            "unknown_talker": Counter(), "unknown_sentence": Counter(), "unused_sentence": Counter()}
        self.problems: list[str] = []
        self.rows: dict[str, list] = {k: [] for k in ("compass", "rot", "rsa", "speed", "position")}
        self.marks: list[float] = []
        self.dates: list[_dt.date] = []
        self.start: _dt.datetime | None = None
        self.now: float | None = None  # time of the latest good mark, s
        self.last_mark: _dt.datetime | None = None
        self.date: _dt.date | None = None
        self.stale_date: tuple[_dt.date, _dt.date] | None = None  # (date sent, date meant) past midnight
        self.group: Counter = Counter()  # (sentence, talker) since the latest mark
        self.history: deque[Counter] = deque(maxlen=_HISTORY)  # the groups of the recent marks
        self.lost = False  # a mark was lost: no time until the next one
        self.hdt: dict[str, list] = {}  # true-heading rows per talker
        self.max_rate = MAX_TURN_RATE

    def size(self) -> int:
        """Rows and marks stored so far (a sentence is used when it adds one)."""
        return sum(len(v) for v in self.rows.values()) + sum(len(v) for v in self.hdt.values()) + len(
            self.marks)

    def timed(self, kind: str, talker: str, line_no: int) -> bool:
        """Whether a data sentence has a time: False before the first mark and after a lost one."""
        if self.now is None:
            if self.lost:
                self.counts["mark_lost"] += 1
            else:
                self.problem("untimed", line_no, f"{kind} before any valid RMC or ZDA: it has no time")
            return False
        key = (kind, talker)
        self.group[key] += 1
        if len(self.history) >= 2:
            usual = max(h[key] for h in self.history)
            if usual and self.group[key] > usual:  # more than in any recent second: a mark was lost
                self.problem("mark_lost", line_no, f"{kind} from {talker} once more than in any of the "
                                                   "recent seconds: the RMC/ZDA before it was lost or "
                                                   "corrupt; no time until the next one")
                self.now, self.lost, self.group = None, True, Counter()
                return False
        return True

    def problem(self, key: str, line_no: int, text: str) -> None:
        self.counts[key] += 1
        if len(self.problems) < 20:
            self.problems.append(f"line {line_no}: {text}")

    def mark(self, when: _dt.datetime, line_no: int) -> bool:
        if self.start is None:
            self.start = when
        if self.stale_date is not None and when.date() == self.stale_date[0]:
            when = _dt.datetime.combine(self.stale_date[1], when.timetz())
            self.counts["date_not_advanced"] += 1
        elif (self.last_mark is not None and when < self.last_mark and _dt.timedelta(0)
              <= when + _dt.timedelta(days=1) - self.last_mark <= _dt.timedelta(hours=1)):
            # 00:00 again on the same date: a receiver that did not advance its date at midnight
            self.stale_date = (when.date(), when.date() + _dt.timedelta(days=1))
            when += _dt.timedelta(days=1)
            self.counts["date_not_advanced"] += 1
        if self.last_mark is not None and when < self.last_mark:
            self.problem("time_backwards", line_no, f"time {when.isoformat()} is before the previous mark "
                                                    f"{self.last_mark.isoformat()}")
            self.now = None  # sentences until the next good mark have no time
            return False
        self.last_mark = when
        self.now = (when - self.start).total_seconds()
        self.marks.append(self.now)
        if not self.lost:
            self.history.append(self.group)
        self.group, self.lost = Counter(), False
        return True


def _raw(msg: Any, name: str) -> str:
    """A field's text as the sentence has it (pynmea2's attributes have passed it through float() or
    Decimal(), which take '1_0.5')."""
    i = msg.name_to_idx[name]
    return msg.data[i] if i < len(msg.data) else ""


def _number(value: Any, low: float = -math.inf, high: float = math.inf) -> float:
    """A sentence field's text as a float: an NMEA decimal number within [low, high]."""
    if value is None or value == "":
        raise ValueError("empty field")
    if not isinstance(value, str) or not _DECIMAL.fullmatch(value.strip()):
        raise ValueError(f"not a number: {value!r}")
    v = float(value)
    if not low <= v <= high:
        raise ValueError(f"{value!r} is outside [{low:g}, {high:g}]")
    return v


def _coordinate(text: str, direction: str, degree_digits: int, limit: float, hemispheres: str) -> float:
    """A latitude (ddmm.mm, N/S) or longitude (dddmm.mm, E/W) field as signed degrees."""
    if not re.fullmatch(rf"\d{{{degree_digits}}}\d\d(\.\d*)?", text or ""):
        raise ValueError(f"position {text!r} is not {'d' * degree_digits}mm.mm")
    minutes = float(text[degree_digits:])
    value = int(text[:degree_digits]) + minutes / 60.0
    if minutes >= 60.0 or value > limit or direction not in hemispheres:
        raise ValueError(f"position {text!r} {direction!r} is outside +-{limit:g} deg")
    return value if direction == hemispheres[0] else -value


def _signed(value: Any, direction: Any, positive: str, negative: str) -> float:
    v = _number(value, 0.0, 180.0)
    if direction == positive:
        return v
    if direction == negative:
        return -v
    raise ValueError(f"direction {direction!r} is neither {positive} nor {negative}")


def _optional_signed(value: Any, direction: Any) -> float:
    """An E/W angle field in rad, NaN when empty."""
    if value in (None, "") and direction in (None, ""):
        return math.nan
    return math.radians(_signed(value, direction, "E", "W"))


def _handle(msg: Any, rd: _Reader, line_no: int) -> None:
    """One parsed sentence of a used type into the reader's rows (ValueError for a bad field)."""
    kind = msg.sentence_type
    if kind in ("RMC", "ZDA"):
        if not re.fullmatch(r"\d{6}(\.\d*)?", _raw(msg, "timestamp")) or not isinstance(msg.timestamp,
                                                                                          _dt.time):
            raise ValueError(f"time {_raw(msg, 'timestamp')!r}")
        if kind == "RMC":
            text = _raw(msg, "datestamp")
            if text and not re.fullmatch(r"\d{6}", text):
                raise ValueError(f"date {text!r}")
            date = msg.datestamp if text else None
        else:
            date = _dt.date(int(_number(_raw(msg, "year"), 1, 9999)), int(_number(_raw(msg, "month"), 1, 12)),
                            int(_number(_raw(msg, "day"), 1, 31)))
        date = date or rd.date
        if date is None:
            raise ValueError("no date (and no earlier one to carry)")
        rd.date = date
        when = _dt.datetime.combine(date, msg.timestamp.replace(tzinfo=None), tzinfo=_dt.UTC)
        if not rd.mark(when, line_no):
            return
        if kind == "RMC":
            if msg.status != "A":
                rd.problem("invalid", line_no, "RMC status is not A (valid): its time is used, its "
                                               "position and "
                                               "speed are not")
                return
            lat = _coordinate(_raw(msg, "lat"), _raw(msg, "lat_dir"), 2, 90.0, "NS")
            lon = _coordinate(_raw(msg, "lon"), _raw(msg, "lon_dir"), 3, 180.0, "EW")
            var = _optional_signed(_raw(msg, "mag_variation") or None, _raw(msg, "mag_var_dir") or None)
            speed = _raw(msg, "spd_over_grnd")
            speed = _number(speed, 0.0, MAX_SPEED_KNOTS) * KNOTS if speed else None
            rd.rows["position"].append((rd.now, line_no, lat, lon, var))
            rd.dates.append(rd.last_mark.date())
            if speed is not None:
                rd.rows["speed"].append((rd.now, line_no, speed))
        return
    if not rd.timed(kind, msg.talker, line_no):
        return
    if kind == "HDT":
        if msg.hdg_true != "T":
            raise ValueError(f"HDT indicator {msg.hdg_true!r} is not T")
        rd.hdt.setdefault(msg.talker, []).append((rd.now, line_no,
                                                  math.radians(_number(_raw(msg, "heading"), 0.0, 360.0))))
    elif kind in ("HDG", "HDM"):
        heading = math.radians(_number(_raw(msg, "heading"), 0.0, 360.0))
        if kind == "HDM":
            if msg.magnetic != "M":
                raise ValueError(f"HDM indicator {msg.magnetic!r} is not M")
            rd.rows["compass"].append((rd.now, line_no, heading, math.nan, math.nan, 0.0))
        else:
            dev = _optional_signed(_raw(msg, "deviation"), _raw(msg, "dev_dir"))
            var = _optional_signed(_raw(msg, "variation"), _raw(msg, "var_dir"))
            rd.rows["compass"].append((rd.now, line_no, heading, dev, var, 1.0))
    elif kind == "ROT":
        if msg.status != "A":
            rd.problem("invalid", line_no, "ROT status is not A (valid)")
            return
        limit = 60.0 * math.degrees(rd.max_rate)  # deg/min
        rd.rows["rot"].append((rd.now, line_no, math.radians(_number(_raw(msg, "rate_of_turn"), -limit,
                                                                     limit)) / 60.0))
    elif kind == "RSA":
        if msg.rsa_starboard_status != "A":
            rd.problem("invalid", line_no, "RSA starboard (single) rudder status is not A (valid)")
            return
        rd.rows["rsa"].append((rd.now, line_no, math.radians(_number(_raw(msg, "rsa_starboard"), -90.0,
                                                                     90.0))))
    elif kind == "VTG":
        if _raw(msg, "spd_over_grnd_kts"):
            v = _number(_raw(msg, "spd_over_grnd_kts"), 0.0, MAX_SPEED_KNOTS) * KNOTS
        else:
            v = _number(_raw(msg, "spd_over_grnd_kmph"), 0.0, MAX_SPEED_KNOTS * 1.852) / 3.6
        rd.rows["speed"].append((rd.now, line_no, v))


def _file_lines(path: str | os.PathLike[str]) -> Iterable[str]:
    """The lines of a text file, read as they are used (a long log is never held whole)."""
    label = str(path)
    try:
        with open(path, encoding="utf-8", errors="strict", newline=None) as fh:
            yield from fh
    except OSError as exc:
        raise ValueError(f"cannot read the NMEA log {label!r}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"{label!r} is not a text (NMEA 0183) file: a byte is not UTF-8 "
                         f"({exc.reason})") from None


def read_log(source: str | os.PathLike[str] | Iterable[str], *, heading_source: str | None = None,
             max_rate: float = MAX_TURN_RATE) -> NMEALog:
    """Read an NMEA 0183 log (module docstring: the sentences, the time, what is counted).

    Parameters
    ----------
    source : str, os.PathLike or iterable of str
        A file (UTF-8 or ASCII text, one sentence a line) or the lines themselves.
    heading_source : str, optional
        The talker whose HDT sentences are the true heading ("HE" a gyro, "GP" or "GN" a
        satellite compass, ...). Default: the talker with the most HDT sentences (the first in
        the log on a tie). Several sources are never merged.
    max_rate : float, optional
        Largest rate of turn a heading may show between samples, rad/s (> 0): a heading (HDT,
        HDG, HDM) jumping further is an outlier, dropped with a count and a :class:`LogWarning`;
        a ROT beyond it is a bad field. Default :data:`MAX_TURN_RATE`.

    Returns
    -------
    NMEALog

    Raises
    ------
    ValueError
        When the file cannot be read (nothing of it is used then), or ``heading_source`` is not
        a talker of the log's HDT sentences. Bad lines are counted, not raised.

    Warns
    -----
    LogWarning
        When heading outliers were dropped.
    """
    import pynmea2

    if heading_source is not None and (not isinstance(heading_source, str) or heading_source not in
                                       KNOWN_TALKERS):
        raise ValueError(f"heading_source must be an NMEA talker identifier such as 'HE' or 'GP', got "
                         f"{heading_source!r}")
    max_rate = real_scalar("max_rate", max_rate, positive=True)
    if isinstance(source, str | os.PathLike):
        label = str(source)
        lines: Iterable[str] = _file_lines(source)
    else:
        label = "<lines>"
        lines = source
    rd = _Reader()
    rd.max_rate = max_rate
    for line_no, raw in enumerate(lines, start=1):
        rd.counts["lines"] += 1
        if not isinstance(raw, str):
            raise TypeError(f"source must yield str lines, got {type(raw).__name__} at line {line_no}")
        text = raw.strip()
        if not text:
            rd.counts["blank"] += 1
            continue
        if not text.startswith(("$", "!")):
            rd.problem("not_nmea", line_no, f"not an NMEA sentence (no leading $): {text[:40]!r}")
            continue
        if not _CHECKSUM.search(text):
            rd.problem("no_checksum", line_no, "no checksum (*hh): cut short or from a source without "
                                               "checksums: "
                                               f"{text[:40]!r}")
            continue
        try:
            msg = pynmea2.parse(text, check=True)
        except pynmea2.ChecksumError:
            rd.problem("bad_checksum", line_no, f"checksum does not match: {text[:40]!r}")
            continue
        except pynmea2.SentenceTypeError:
            head = text[1:6].upper()
            rd.counts["unknown_sentence"][head[2:] if not head.startswith("P") else head] += 1
            continue
        except pynmea2.ParseError:
            rd.problem("malformed", line_no, f"not a well-formed sentence: {text[:40]!r}")
            continue
        kind = getattr(msg, "sentence_type", None)
        talker = getattr(msg, "talker", None)
        if kind is None or talker is None:  # proprietary or query sentences
            rd.counts["unknown_sentence"][text[1:6].upper()] += 1
            continue
        if kind not in USED_SENTENCES:
            rd.counts["unused_sentence"][kind] += 1
            continue
        if talker not in KNOWN_TALKERS:
            rd.counts["unknown_talker"][talker] += 1
            if len(rd.problems) < 20:
                rd.problems.append(f"line {line_no}: unknown talker {talker!r}")
            continue
        try:
            before = rd.size()
            _handle(msg, rd, line_no)
            if rd.size() > before:
                rd.counts["used"] += 1
        except (ValueError, TypeError, AttributeError, OverflowError) as exc:
            rd.problem("bad_field", line_no, f"{kind}: a field does not parse ({exc})")

    def series(rows: list, width: int = 1) -> Series:
        if not rows:
            return Series(np.zeros(0), np.zeros(0) if width == 1 else np.zeros((0, width)),
                          np.zeros(0, dtype=np.int64))
        a = np.array(rows, dtype=np.float64)
        value = a[:, 2] if a.shape[1] == 3 else a[:, 2:]
        return Series(a[:, 0], value, a[:, 1].astype(np.int64))

    sources = {k: len(v) for k, v in rd.hdt.items()}
    if heading_source is not None and sources and heading_source not in sources:
        found = ", ".join(f"{k} ({v})" for k, v in sorted(sources.items()))
        raise ValueError(f"{label}: no HDT sentence from heading_source {heading_source!r}; the log's "
                         f"true-heading talkers: {found}")
    chosen = heading_source if heading_source is not None else (max(sources, key=sources.get) if sources
                                                                else None)
    true_heading, dropped_t = _drop_outliers(series(rd.hdt.get(chosen, [])), max_rate)
    compass_rows, dropped_c = _drop_outliers(series(rd.rows["compass"], 4), max_rate)
    rd.counts["outliers"] = dropped_t.size + dropped_c.size
    if rd.counts["outliers"]:
        lines_dropped = np.sort(np.concatenate([dropped_t, dropped_c]))
        warnings.warn(f"{label}: {rd.counts['outliers']} heading(s) dropped as outliers, jumping from their "
                      f"neighbours faster than {math.degrees(max_rate):g} deg/s (first at line "
                      f"{lines_dropped[0]})", LogWarning, stacklevel=2)
    counts = {k: (dict(v) if isinstance(v, Counter) else v) for k, v in rd.counts.items()}
    return NMEALog(label, rd.start, true_heading, compass_rows, series(rd.rows["rot"]),
                   series(rd.rows["rsa"]), series(rd.rows["speed"]), series(rd.rows["position"], 3),
                   np.array(rd.marks), tuple(rd.dates), counts, tuple(rd.problems), chosen, sources)


def _drop_outliers(series: Series, max_rate: float) -> tuple[Series, NDArray[np.int64]]:
    """The series without its heading outliers (column 0, rad), and the lines of those dropped.

    A sample is kept when its heading lies within ``max_rate`` (dt + 1 s) of the last kept one; a
    run of three or more that agree among themselves but not with it is kept too (the heading
    really went there: a restart of the sensor, not a glitch), and then a lone first sample before
    it is dropped.
    """
    n = len(series)
    if n < 2:
        return series, np.zeros(0, dtype=np.int64)
    heading = series.value if series.value.ndim == 1 else series.value[:, 0]
    t = series.time
    two_pi = 2.0 * math.pi

    def close(i: int, j: int) -> bool:
        jump = abs((heading[j] - heading[i] + math.pi) % two_pi - math.pi)
        return jump <= max_rate * (abs(t[j] - t[i]) + 1.0)

    keep = np.zeros(n, dtype=bool)
    keep[0] = True
    last, pending = 0, []
    for i in range(1, n):
        if close(last, i):
            keep[i], last, pending = True, i, []
            continue
        if pending and not close(pending[-1], i):
            pending = []
        pending.append(i)
        if len(pending) >= 3:
            keep[pending] = True
            if np.count_nonzero(keep[: pending[0]]) == 1:
                keep[: pending[0]] = False  # the lone first sample was the glitch
            last, pending = i, []
    if keep.all():
        return series, np.zeros(0, dtype=np.int64)
    value = series.value[keep]
    return Series(series.time[keep], value, series.line[keep]), series.line[~keep]


def looks_like_nmea(text: str) -> bool:
    """True when the first non-blank line of ``text`` starts like an NMEA sentence ($ or !)."""
    for line in text.splitlines():
        if line.strip():
            return line.lstrip().startswith(("$", "!"))
    return False


# ============================================================================ writing
def _degrees_minutes(a: float, digits: int) -> str:
    """``a`` >= 0 deg as d..dmm.mmmm, the minutes rounded first (59.99996 min carries to the next degree)."""
    minutes = round(a * 60.0, 4)
    d = int(minutes // 60.0)
    return f"{d:0{digits}d}{minutes - 60.0 * d:07.4f}"


def _latitude(lat: float) -> tuple[str, str]:
    return _degrees_minutes(abs(lat), 2), "N" if lat >= 0 else "S"


def _longitude(lon: float) -> tuple[str, str]:
    lon = (lon + 180.0) % 360.0 - 180.0
    return _degrees_minutes(abs(lon), 3), "E" if lon >= 0 else "W"


def _angle360(rad: float) -> str:
    deg = round(math.degrees(rad) % 360.0, 2) % 360.0
    return f"{deg:.2f}"


def _east_west(rad: float) -> tuple[str, str]:
    deg = math.degrees(rad)
    return f"{abs(deg):.2f}", "E" if deg >= 0 else "W"


def write_log(
    target: str | os.PathLike[str] | io.TextIOBase,
    time: ArrayLike,
    true_heading: ArrayLike,
    compass_heading: ArrayLike,
    deviation: ArrayLike,
    variation: float | ArrayLike,
    rate: ArrayLike,
    rudder: ArrayLike,
    *,
    start: _dt.datetime,
    position: tuple[float, float] | None = None,
    speed: float | ArrayLike | None = None,
    talkers: dict[str, str] | None = None,
    track: tuple[ArrayLike, ArrayLike] | None = None,
) -> int:
    """Write a voyage as NMEA 0183 sentences (with checksums, by pynmea2), one group per sample.

    Each sample gives RMC (with ``position``; else ZDA) for the time, then HDT, HDG, ROT and RSA.

    Parameters
    ----------
    target : str, os.PathLike or text stream
        Where to write.
    time : array_like, shape (n,)
        Seconds from ``start``, increasing.
    true_heading : array_like, shape (n,)
        True heading, rad (HDT).
    compass_heading : array_like, shape (n,)
        Magnetic sensor (compass) heading, rad (HDG's heading).
    deviation : array_like, shape (n,)
        The compass's deviation, rad, east positive (HDG's deviation field).
    variation : float or array_like
        Magnetic variation, rad, east positive (HDG's and RMC's variation fields).
    rate : array_like, shape (n,)
        Rate of turn, rad/s (ROT, written in deg/min).
    rudder : array_like, shape (n,)
        Rudder angle, rad, positive to starboard (RSA).
    start : datetime.datetime
        UTC time of t = 0 (naive datetimes are taken as UTC).
    position : (latitude_deg, longitude_deg), optional
        The start position; the track is laid off from it with ``speed`` along the true heading
        (RMC). Without it ZDA gives the time and no position is written.
    speed : float or array_like, optional
        Speed, m/s (RMC's speed over ground; needed with ``position``).
    talkers : dict, optional
        Talker per sentence, default {"RMC": "GP", "ZDA": "GP", "HDT": "HE", "HDG": "HC",
        "ROT": "TI", "RSA": "II"}.
    track : (array_like, array_like), optional
        The ship's latitude and longitude at each sample, deg (RMC), instead of a track laid off from
        ``position`` (a simulated route's, current included); needs ``speed`` (over ground).

    Returns
    -------
    int
        Number of sentences written.
    """
    import pynmea2

    t = real_array("time", time, ndim=1)
    n = t.size
    arrays = {}
    for name, value in (("true_heading", true_heading), ("compass_heading", compass_heading),
                        ("deviation", deviation), ("variation", variation), ("rate", rate),
                        ("rudder", rudder)):
        arr = real_array(name, value)
        arr = np.broadcast_to(arr, (n,)) if arr.ndim == 0 else arr
        if arr.shape != (n,):
            raise ValueError(f"{name} must have the shape of time ({n},), got {arr.shape}")
        arrays[name] = arr
    if n and np.any(np.diff(t) <= 0):
        raise ValueError("time must increase")
    if not isinstance(start, _dt.datetime):
        raise TypeError(f"start must be a datetime.datetime, got {type(start).__name__}")
    start = start if start.tzinfo is not None else start.replace(tzinfo=_dt.UTC)
    tk = {"RMC": "GP", "ZDA": "GP", "HDT": "HE", "HDG": "HC", "ROT": "TI", "RSA": "II", **(talkers or {})}
    lat = lon = None
    v = None
    if track is not None:
        if position is not None:
            raise ValueError("give position (a track laid off from it) or track (the positions), not both")
        lat, lon = (real_array(f"track[{i}]", p, ndim=1) for i, p in enumerate(track))
        if lat.shape != (n,) or lon.shape != (n,) or np.any(np.abs(lat) > 90.0):
            raise ValueError(f"track must be latitudes in [-90, 90] and longitudes, deg, of the shape of "
                             f"time ({n},), got {lat.shape} and {lon.shape}")
        if speed is None:
            raise ValueError("speed must be given with track (RMC's speed over ground)")
        v = real_array("speed", speed)
        v = np.broadcast_to(v, (n,)) if v.ndim == 0 else v
    if position is not None:
        lat0, lon0 = (real_scalar(n_, p) for n_, p in zip(("latitude_deg", "longitude_deg"), position,
                                                                         strict=True))
        if not -90.0 <= lat0 <= 90.0:
            raise ValueError(f"latitude_deg must lie in [-90, 90], got {lat0!r}")
        if speed is None:
            raise ValueError("speed must be given with position (the track is laid off from it)")
        v = real_array("speed", speed)
        v = np.broadcast_to(v, (n,)) if v.ndim == 0 else v
        psi = arrays["true_heading"]
        dt = np.diff(t)
        north = np.concatenate([[0.0], np.cumsum(v[:-1] * dt * np.cos(psi[:-1]))])
        east = np.concatenate([[0.0], np.cumsum(v[:-1] * dt * np.sin(psi[:-1]))])
        lat = lat0 + np.degrees(north / EARTH_RADIUS)
        lon = lon0 + np.degrees(east / (EARTH_RADIUS * max(math.cos(math.radians(lat0)), 1e-9)))
        # across a pole the track comes down the other side: latitude folded, longitude + 180 deg
        folded = np.mod(lat + 90.0, 360.0)
        over = folded > 180.0
        lat = np.where(over, 270.0 - folded, folded - 90.0)
        lon = np.where(over, lon + 180.0, lon)
    sentences = []
    for k in range(n):
        when = start + _dt.timedelta(seconds=float(t[k]))
        hms = when.strftime("%H%M%S") + f".{when.microsecond // 10000:02d}"
        var_v, var_d = _east_west(arrays["variation"][k])
        if lat is not None:
            la, la_d = _latitude(lat[k])
            lo, lo_d = _longitude(lon[k])
            sentences.append(pynmea2.RMC(tk["RMC"], "RMC", (
                hms, "A", la, la_d, lo, lo_d, f"{v[k] / KNOTS:.2f}", _angle360(arrays["true_heading"][k]),
                when.strftime("%d%m%y"), var_v, var_d, "A")))
        else:
            sentences.append(pynmea2.ZDA(tk["ZDA"], "ZDA", (hms, f"{when.day:02d}", f"{when.month:02d}",
                                                            f"{when.year:04d}", "00", "00")))
        dev_v, dev_d = _east_west(arrays["deviation"][k])
        sentences.append(pynmea2.HDT(tk["HDT"], "HDT", (_angle360(arrays["true_heading"][k]), "T")))
        sentences.append(pynmea2.HDG(tk["HDG"], "HDG", (_angle360(arrays["compass_heading"][k]), dev_v, dev_d,
                                                        var_v, var_d)))
        rot = f"{math.degrees(arrays['rate'][k]) * 60.0:.3f}"  # deg/min
        sentences.append(pynmea2.ROT(tk["ROT"], "ROT", (rot, "A")))
        rsa = f"{math.degrees(arrays['rudder'][k]):.2f}"
        sentences.append(pynmea2.RSA(tk["RSA"], "RSA", (rsa, "A", "", "")))
    write_text(target, "".join(f"{s.render()}\r\n" for s in sentences))
    return len(sentences)


def write_text(target: str | os.PathLike[str] | io.TextIOBase, text: str) -> None:
    """Write a log's text to a file (whole or not at all: plant.atomic) or a text stream.

    Raises
    ------
    ValueError
        When the file cannot be written (naming it; the old file, if any, is left as it was).
    """
    if isinstance(target, str | os.PathLike):
        try:
            with atomic_open(target, "w", encoding="ascii", newline="") as fh:
                fh.write(text)
        except OSError as exc:
            raise ValueError(f"cannot write the NMEA log {str(target)!r}: {exc.strerror or exc}") from None
    else:
        target.write(text)

