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
log's first time. A line is used only when it is a whole sentence with a correct checksum, a
known talker, and fields that parse; every other line is counted by what was wrong with it
(bad checksum, no checksum or cut short, not NMEA at all, unknown sentence type or talker, bad
or invalid fields, no time yet) and reported by :meth:`NMEALog.report`: never fatal, never
dropped without a count.

Writing (:func:`write_log`). One RMC (or ZDA), HDT, HDG (magnetic sensor heading with the
deviation and variation fields), ROT and RSA per sample, built by pynmea2 with their
checksums, so that any NMEA tool or chart plotter can replay a simulated voyage.

Units: the API is SI and radians; degrees, knots and deg/min only in the sentences.
"""

from __future__ import annotations

import datetime as _dt
import functools
import io
import math
import os
import re
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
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

_CHECKSUM = re.compile(r"\*[0-9A-Fa-f]{2}\s*$")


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
        HDT: true heading, rad.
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

    def report(self) -> str:
        """One line on how the log was read: lines used, and every kind of line not used, counted."""
        c = self.counts
        parts = [f"{c['lines']} lines, {c['used']} sentences used"]
        for key, label in (("blank", "blank"), ("not_nmea", "not NMEA"),
                           ("no_checksum", "without checksum or cut short"), ("bad_checksum", "bad checksum"),
                           ("malformed", "malformed"), ("bad_field", "bad fields"),
                           ("invalid", "flagged invalid"), ("untimed", "before the first RMC/ZDA"),
                           ("time_backwards", "time marks going back")):
            if c.get(key):
                parts.append(f"{c[key]} {label}")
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
                    or c["invalid"] or c["untimed"] or c["time_backwards"] or c["unknown_talker"])

    # ------------------------------------------------------------------ identification trial
    def trial(self, *, gap: float | None = None, name: str | None = None) -> plant.Trial:
        """The identification trial: per time mark, the last HDT, RSA (and ROT, speed) at that time.

        Parameters
        ----------
        gap : float, optional
            A break longer than this between used time marks starts a new run, s (default five
            times the median step).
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
        steps = np.diff(t)
        limit = 5.0 * float(np.median(steps)) if gap is None else real_scalar("gap", gap, positive=True)
        run = np.concatenate([[0], np.cumsum(steps > limit)])
        heading = np.unwrap(psi[complete])
        return plant.Trial(t, heading, rudder[complete], None if rate is None else rate[complete], speed, run,
                           self.source if name is None else name)

    # ------------------------------------------------------------------ deviation
    def deviation_table(self, *, max_age: float = 1.0) -> tuple[FloatArray, FloatArray, dict[str, int]]:
        """Compass headings and their deviations, from HDG/HDM against HDT.

        Each compass sentence is paired with the latest HDT at most ``max_age`` s before it. The
        deviation is (true heading - variation) - compass heading, wrapped, east positive; the
        compass heading is HDG's magnetic sensor heading (or HDM's heading: a compass that sends
        HDM without correcting its deviation sends its compass heading; one that corrects it
        gives the residual deviation). The variation is HDG's own field, else the latest RMC's,
        else the World Magnetic Model (WMM2025) at the latest RMC position and date.

        Parameters
        ----------
        max_age : float, optional
            Largest age of the HDT paired with a compass sentence, s (>= 0). Default 1.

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

        # the latest HDT by line order before each compass sentence
        hdt_line, hdt_t, hdt_v = self.true_heading.line, self.true_heading.time, self.true_heading.value
        j = np.searchsorted(hdt_line, self.compass.line) - 1
        paired = (j >= 0) & (self.compass.time - hdt_t[np.maximum(j, 0)] <= max_age)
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
            true = hdt_v[j[i]]
            z_all.append(z)
            dev_all.append(float(compass.wrap_angle(true - var - z)))
        if not z_all:
            raise ValueError(f"{self.source}: no compass sentence has an HDT within {max_age:g} s before it")
        return np.array(z_all), np.array(dev_all), dict(sources)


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
            "unknown_talker": Counter(), "unknown_sentence": Counter(), "unused_sentence": Counter()}
        self.problems: list[str] = []
        self.rows: dict[str, list] = {k: [] for k in ("hdt", "compass", "rot", "rsa", "speed", "position")}
        self.marks: list[float] = []
        self.dates: list[_dt.date] = []
        self.start: _dt.datetime | None = None
        self.now: float | None = None  # time of the latest good mark, s
        self.last_mark: _dt.datetime | None = None
        self.date: _dt.date | None = None

    def problem(self, key: str, line_no: int, text: str) -> None:
        self.counts[key] += 1
        if len(self.problems) < 20:
            self.problems.append(f"line {line_no}: {text}")

    def mark(self, when: _dt.datetime, line_no: int) -> bool:
        if self.start is None:
            self.start = when
        if self.last_mark is not None and when < self.last_mark:
            self.problem("time_backwards", line_no, f"time {when.isoformat()} is before the previous mark "
                                                    f"{self.last_mark.isoformat()}")
            self.now = None  # sentences until the next good mark have no time
            return False
        self.last_mark = when
        self.now = (when - self.start).total_seconds()
        self.marks.append(self.now)
        return True


def _number(value: Any) -> float:
    """A sentence field as a finite float (pynmea2 gives the raw text for fields it does not convert,
    and for a field that does not parse)."""
    if value is None or value == "":
        raise ValueError("empty field")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"not a number: {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"not finite: {value!r}")
    return v


def _signed(value: Any, direction: Any, positive: str, negative: str) -> float:
    v = _number(value)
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
        if msg.timestamp is None or isinstance(msg.timestamp, str):
            raise ValueError(f"time {msg.data[0]!r}")
        if kind == "RMC":
            date = msg.datestamp if not isinstance(msg.datestamp, str) else None
        else:
            date = _dt.date(int(_number(msg.year)), int(_number(msg.month)), int(_number(msg.day)))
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
            lat, lon = float(msg.latitude), float(msg.longitude)
            if not (msg.lat and msg.lon and -90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
                raise ValueError("position")
            var = _optional_signed(msg.mag_variation or None, msg.mag_var_dir or None)
            rd.rows["position"].append((rd.now, line_no, lat, lon, var))
            rd.dates.append(date)
            if msg.spd_over_grnd not in (None, ""):
                rd.rows["speed"].append((rd.now, line_no, _number(msg.spd_over_grnd) * KNOTS))
        return
    if rd.now is None:
        rd.problem("untimed", line_no, f"{kind} before any valid RMC or ZDA: it has no time")
        return
    if kind == "HDT":
        if msg.hdg_true != "T":
            raise ValueError(f"HDT indicator {msg.hdg_true!r} is not T")
        rd.rows["hdt"].append((rd.now, line_no, math.radians(_number(msg.heading))))
    elif kind in ("HDG", "HDM"):
        heading = math.radians(_number(msg.heading))
        if kind == "HDM":
            if msg.magnetic != "M":
                raise ValueError(f"HDM indicator {msg.magnetic!r} is not M")
            rd.rows["compass"].append((rd.now, line_no, heading, math.nan, math.nan, 0.0))
        else:
            dev = _optional_signed(msg.deviation, msg.dev_dir)
            var = _optional_signed(msg.variation, msg.var_dir)
            rd.rows["compass"].append((rd.now, line_no, heading, dev, var, 1.0))
    elif kind == "ROT":
        if msg.status != "A":
            rd.problem("invalid", line_no, "ROT status is not A (valid)")
            return
        rd.rows["rot"].append((rd.now, line_no, math.radians(_number(msg.rate_of_turn)) / 60.0))
    elif kind == "RSA":
        if msg.rsa_starboard_status != "A":
            rd.problem("invalid", line_no, "RSA starboard (single) rudder status is not A (valid)")
            return
        rd.rows["rsa"].append((rd.now, line_no, math.radians(_number(msg.rsa_starboard))))
    elif kind == "VTG":
        if msg.spd_over_grnd_kts not in (None, ""):
            v = _number(msg.spd_over_grnd_kts) * KNOTS
        else:
            v = _number(msg.spd_over_grnd_kmph) / 3.6
        rd.rows["speed"].append((rd.now, line_no, v))


def read_log(source: str | os.PathLike[str] | Iterable[str]) -> NMEALog:
    """Read an NMEA 0183 log (module docstring: the sentences, the time, what is counted).

    Parameters
    ----------
    source : str, os.PathLike or iterable of str
        A file (UTF-8 or ASCII text, one sentence a line) or the lines themselves.

    Returns
    -------
    NMEALog

    Raises
    ------
    ValueError
        When the file cannot be read (nothing of it is used then). Bad lines are counted, not
        raised.
    """
    import pynmea2

    if isinstance(source, str | os.PathLike):
        label = str(source)
        try:
            text = Path(source).read_text(encoding="utf-8", errors="strict")
        except OSError as exc:
            raise ValueError(f"cannot read the NMEA log {label!r}: {exc.strerror or exc}") from None
        except UnicodeDecodeError as exc:
            raise ValueError(f"{label!r} is not a text (NMEA 0183) file: byte {exc.start} is not "
                             "UTF-8") from None
        lines: Iterable[str] = text.splitlines()
    else:
        label = "<lines>"
        lines = source
    rd = _Reader()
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
            before = sum(len(v) for v in rd.rows.values()) + len(rd.marks)
            _handle(msg, rd, line_no)
            if sum(len(v) for v in rd.rows.values()) + len(rd.marks) > before:
                rd.counts["used"] += 1
        except (ValueError, TypeError, AttributeError, OverflowError) as exc:
            rd.problem("bad_field", line_no, f"{kind}: a field does not parse ({exc})")
    counts = {k: (dict(v) if isinstance(v, Counter) else v) for k, v in rd.counts.items()}

    def series(key: str) -> Series:
        rows = rd.rows[key]
        if not rows:
            return Series(np.zeros(0), np.zeros(0) if key not in ("compass", "position") else
                          np.zeros((0, 4 if key == "compass" else 3)), np.zeros(0, dtype=np.int64))
        a = np.array(rows, dtype=np.float64)
        value = a[:, 2] if a.shape[1] == 3 else a[:, 2:]
        return Series(a[:, 0], value, a[:, 1].astype(np.int64))

    return NMEALog(label, rd.start, series("hdt"), series("compass"), series("rot"), series("rsa"),
                   series("speed"), series("position"), np.array(rd.marks), tuple(rd.dates), counts,
                   tuple(rd.problems))


def looks_like_nmea(text: str) -> bool:
    """True when the first non-blank line of ``text`` starts like an NMEA sentence ($ or !)."""
    for line in text.splitlines():
        if line.strip():
            return line.lstrip().startswith(("$", "!"))
    return False


# ============================================================================ writing
def _latitude(lat: float) -> tuple[str, str]:
    a = abs(lat)
    d = int(a)
    return f"{d:02d}{(a - d) * 60.0:07.4f}", "N" if lat >= 0 else "S"


def _longitude(lon: float) -> tuple[str, str]:
    lon = (lon + 180.0) % 360.0 - 180.0
    a = abs(lon)
    d = int(a)
    return f"{d:03d}{(a - d) * 60.0:07.4f}", "E" if lon >= 0 else "W"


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
    if position is not None:
        lat0, lon0 = (real_scalar(n_, p) for n_, p in zip(("latitude_deg", "longitude_deg"), position,
                                                                         strict=True))
        if speed is None:
            raise ValueError("speed must be given with position (the track is laid off from it)")
        v = real_array("speed", speed)
        v = np.broadcast_to(v, (n,)) if v.ndim == 0 else v
        psi = arrays["true_heading"]
        dt = np.diff(t)
        north = np.concatenate([[0.0], np.cumsum(v[:-1] * dt * np.cos(psi[:-1]))])
        east = np.concatenate([[0.0], np.cumsum(v[:-1] * dt * np.sin(psi[:-1]))])
        lat = lat0 + np.degrees(north / EARTH_RADIUS)
        lon = lon0 + np.degrees(east / (EARTH_RADIUS * math.cos(math.radians(lat0))))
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
    text = "".join(f"{s.render()}\r\n" for s in sentences)
    if isinstance(target, str | os.PathLike):
        try:
            with atomic_open(target, "w", encoding="ascii", newline="") as fh:  # whole or not at all
                fh.write(text)
        except OSError as exc:
            raise ValueError(f"cannot write the NMEA log {str(target)!r}: {exc.strerror or exc}") from None
    else:
        target.write(text)
    return len(sentences)

