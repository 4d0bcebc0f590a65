"""NMEA 0183 sentences of a route: XTE, APB and RMB written during a voyage, the set course read from APB.

What an autopilot exchanges with a chart plotter in track mode (NMEA 0183 v4.11; OpenCPN's
autopilot output and pypilot's GPS mode use the same three):

- XTE, cross-track error: status (A valid), cycle-lock status (A), the cross-track error's
  magnitude, the direction to steer (L or R), units N (nautical miles), mode indicator;
- APB, heading/track controller sentence B: the two statuses, the cross-track error's magnitude,
  direction to steer and units, arrival-circle status (A entered), perpendicular-passed status (A
  passed the perpendicular at the destination), the bearing origin to destination and its flag (T
  true, M magnetic), the destination waypoint's id, the bearing from the present position to the
  destination and its flag, the heading to steer to the destination and its flag, mode indicator;
- RMB, recommended minimum navigation information: status, the cross-track error (nautical miles)
  and direction to steer, origin and destination ids, the destination's latitude and longitude, the
  range (nautical miles) and true bearing to it, the closing velocity (knots), the arrival status,
  mode indicator.

Bearings are written true (T). The mode indicator is S (simulator): the sentences come from a
simulated voyage. Signs: a ship to starboard of its track (positive cross-track error, as
envs.Route measures it) must steer to port, L. Each sentence is built by pynmea2 with its checksum.

:func:`read_apb` reads the set course from an APB log (the heading to steer, or the bearing origin
to destination when that field is empty) with the time of the latest RMC or ZDA before each, as
:mod:`autopilot.io.nmea` reads a log's time; a malformed line is one error naming the file and line.
"""

from __future__ import annotations

import datetime as _dt
import io
import math
import os
from collections.abc import Iterable, Iterator, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .nmea import _CHECKSUM, KNOTS, _angle360, _file_lines, _latitude, _longitude, write_text

FloatArray = NDArray[np.float64]

NAUTICAL_MILE = 1852.0
"""One nautical mile, m."""

MODE = "S"
"""The mode indicator of the sentences written: S, simulator (NMEA 0183 v2.3 and later)."""

RECORD_KEYS = ("time_s", "cross_track_m", "origin_id", "destination_id", "destination_latitude_deg",
               "destination_longitude_deg", "bearing_origin_to_destination_rad", "bearing_to_destination_rad",
               "heading_to_steer_rad", "distance_to_destination_m", "speed_m_s", "arrived", "passed")
"""The keys of a route record (see :func:`route_sentences`)."""

_TEXT_KEYS = ("origin_id", "destination_id")
_FLAG_KEYS = ("arrived", "passed")


def _record(record: Mapping[str, Any]) -> tuple[int, dict[str, Any]]:
    """The record checked: every key, equal lengths, finite numbers, ids free of NMEA's reserved marks."""
    if not isinstance(record, Mapping):
        raise TypeError(f"record must be a mapping of equal-length arrays (keys {', '.join(RECORD_KEYS)}), "
                        f"got {type(record).__name__}")
    missing = [k for k in RECORD_KEYS if k not in record]
    if missing:
        raise ValueError(f"record must hold {', '.join(missing)} (a route record has "
                         f"{', '.join(RECORD_KEYS)})")
    out: dict[str, Any] = {}
    for k in RECORD_KEYS:
        if k in _TEXT_KEYS:
            values = [record[k]] if isinstance(record[k], str) else list(record[k])
            for v in values:
                if not isinstance(v, str) or any(c in v for c in ",*$!\r\n") or not v.isascii():
                    raise ValueError(f"record[{k!r}] must hold ASCII waypoint ids without , * $ ! or line "
                                     f"breaks, got {v!r}")
            out[k] = values
        elif k in _FLAG_KEYS:
            out[k] = np.asarray(record[k], dtype=bool).ravel()
        else:
            try:
                arr = np.asarray(record[k], dtype=np.float64).ravel()
            except (TypeError, ValueError) as exc:
                raise TypeError(f"record[{k!r}] must be an array of numbers, got {record[k]!r}") from exc
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"record[{k!r}] must be finite, got {arr[~np.isfinite(arr)][:3]!r}")
            out[k] = arr
    n = out["time_s"].size
    for k in RECORD_KEYS:
        if k in _TEXT_KEYS and len(out[k]) == 1:
            out[k] = out[k] * n
        if len(out[k]) != n:
            raise ValueError(f"record[{k!r}] must have the length of record['time_s'] ({n}), got "
                             f"{len(out[k])}")
    if n and np.any(np.diff(out["time_s"]) <= 0.0):
        raise ValueError("record['time_s'] must increase")
    lat = out["destination_latitude_deg"]
    if np.any(np.abs(lat) > 90.0):
        raise ValueError(f"record['destination_latitude_deg'] must lie in [-90, 90], got "
                         f"{lat[np.abs(lat) > 90][:3]!r}")
    # a closing velocity may be negative (the ship opening the distance); a distance may not
    if np.any(out["distance_to_destination_m"] < 0.0):
        raise ValueError("record['distance_to_destination_m'] must be >= 0")
    return n, out


def _miles(metres: float) -> str:
    return f"{abs(metres) / NAUTICAL_MILE:.3f}"


def route_sentences(record: Mapping[str, Any], talker: str = "GP") -> Iterator[str]:
    """XTE, APB and RMB for each row of a route record, with their checksums (module docstring).

    Parameters
    ----------
    record : mapping of str to array_like
        Equal-length arrays: ``time_s`` (s, increasing), ``cross_track_m`` (m, positive: the ship to
        starboard of the track), ``origin_id`` and ``destination_id`` (str, or one str for all rows),
        ``destination_latitude_deg``, ``destination_longitude_deg`` (deg),
        ``bearing_origin_to_destination_rad``, ``bearing_to_destination_rad`` (from the ship),
        ``heading_to_steer_rad`` (rad, true),
        ``distance_to_destination_m`` (m, >= 0), ``speed_m_s`` (the velocity made good towards the
        destination, m/s: RMB's closing velocity), ``arrived`` (inside the arrival circle) and ``passed``
        (past the perpendicular at the destination), bools.
    talker : str, optional
        Two upper-case letters (default "GP").

    Yields
    ------
    str
        One sentence at a time (no line ending): XTE, APB, RMB for row 0, then row 1, ...
    """
    import pynmea2

    if not (isinstance(talker, str) and len(talker) == 2 and talker.isascii() and talker.isupper()):
        raise ValueError(f"talker must be two upper-case letters such as 'GP', got {talker!r}")
    n, r = _record(record)
    for k in range(n):
        xte = _miles(r["cross_track_m"][k])
        steer = "L" if r["cross_track_m"][k] > 0.0 else "R"
        arrived = "A" if r["arrived"][k] else "V"
        passed = "A" if r["passed"][k] else "V"
        yield pynmea2.XTE(talker, "XTE", ("A", "A", xte, steer, "N", MODE)).render()
        yield pynmea2.APB(talker, "APB", (
            "A", "A", xte, steer, "N", arrived, passed,
            _angle360(r["bearing_origin_to_destination_rad"][k]), "T", r["destination_id"][k],
            _angle360(r["bearing_to_destination_rad"][k]), "T",
            _angle360(r["heading_to_steer_rad"][k]), "T", MODE)).render()
        la, la_d = _latitude(float(r["destination_latitude_deg"][k]))
        lo, lo_d = _longitude(float(r["destination_longitude_deg"][k]))
        yield pynmea2.RMB(talker, "RMB", (
            "A", xte, steer, r["origin_id"][k], r["destination_id"][k], la, la_d, lo, lo_d,
            _miles(r["distance_to_destination_m"][k]), _angle360(r["bearing_to_destination_rad"][k]),
            f"{r['speed_m_s'][k] / KNOTS:.2f}", arrived, MODE)).render()


def write_route_log(target: str | os.PathLike[str] | io.TextIOBase, record: Mapping[str, Any], *,
                    talker: str = "GP", voyage: Iterable[str] | None = None) -> int:
    """Write a route's XTE, APB and RMB (:func:`route_sentences`), after each sample of a voyage's log.

    Parameters
    ----------
    target : str, os.PathLike or text stream
        Where to write (a file is written whole or not at all: plant.atomic).
    record : mapping
        The route record (:func:`route_sentences`).
    talker : str, optional
        Talker of the route sentences (default "GP").
    voyage : iterable of str, optional
        The lines of the same voyage's log (:func:`autopilot.io.nmea.write_log` into a text stream),
        one group per sample each starting with its RMC or ZDA: row k's sentences go after group k, so
        that each takes that group's time. Default None: the route sentences alone.

    Returns
    -------
    int
        Sentences written.
    """
    route = list(route_sentences(record, talker))
    per_row = 3
    lines: list[str] = []
    if voyage is None:
        lines = route
    else:
        groups: list[list[str]] = []
        for line in voyage:
            text = line.strip()
            if not text:
                continue
            if text[3:6] in ("RMC", "ZDA"):
                groups.append([])
            if not groups:
                raise ValueError(f"voyage must start each sample's group with an RMC or ZDA, got "
                                 f"{text[:40]!r}")
            groups[-1].append(text)
        rows = len(route) // per_row
        if len(groups) != rows:
            raise ValueError(f"voyage has {len(groups)} samples (RMC/ZDA groups), the record {rows} rows: "
                             "they must be the same voyage")
        for k, group in enumerate(groups):
            lines += group + route[per_row * k: per_row * (k + 1)]
    write_text(target, "".join(f"{s}\r\n" for s in lines))
    return len(lines)


def _bearing(text: str, flag: str, variation: float | None, where: str) -> float:
    """A bearing field (deg) with its T/M flag as a true bearing, rad."""
    value = float(text)
    if not 0.0 <= value <= 360.0:
        raise ValueError(f"{where}: a bearing of {text!r} deg is outside 0-360")
    if flag == "T":
        return math.radians(value)
    if flag == "M":
        if variation is None:
            raise ValueError(f"{where}: a magnetic (M) bearing and no RMC variation before it to make it "
                             "true")
        return math.radians(value) + variation
    raise ValueError(f"{where}: the bearing's flag must be T or M, got {flag!r}")


def read_apb(path: str | os.PathLike[str] | Iterable[str]) -> tuple[FloatArray, FloatArray]:
    """The set course of an APB log: the heading to steer (or the bearing origin to destination), timed.

    Every line must be a whole NMEA sentence with a correct checksum (blank lines are skipped);
    sentences other than APB, RMC and ZDA are skipped. Each APB takes the time of the latest RMC or
    ZDA before it, s from the first one. A magnetic bearing (M) is made true with the latest RMC's
    variation.

    Parameters
    ----------
    path : str, os.PathLike or iterable of str
        The log (or its lines).

    Returns
    -------
    time_s : ndarray
        s, non-decreasing.
    set_course_rad : ndarray
        The set course, true, rad in [0, 2 pi).

    Raises
    ------
    ValueError
        The first malformed line (not NMEA, no or a wrong checksum, a field that does not parse, an
        APB before any time mark, time going back), named with the file and line; no APB at all.
    """
    import pynmea2

    label = str(path) if isinstance(path, str | os.PathLike) else "<lines>"
    lines = _file_lines(path) if isinstance(path, str | os.PathLike) else path
    first: _dt.datetime | None = None
    now: float | None = None
    variation: float | None = None
    times: list[float] = []
    courses: list[float] = []
    for line_no, raw in enumerate(lines, start=1):
        where = f"{label}, line {line_no}"
        text = raw.strip()
        if not text:
            continue
        if not text.startswith("$") or not _CHECKSUM.search(text):
            raise ValueError(f"{where}: not a whole NMEA sentence with a checksum: {text[:40]!r}")
        try:
            msg = pynmea2.parse(text, check=True)
        except pynmea2.ChecksumError:
            raise ValueError(f"{where}: the checksum does not match: {text[:40]!r}") from None
        except pynmea2.SentenceTypeError:
            continue  # a sentence pynmea2 does not know is not one of ours
        except pynmea2.ParseError:
            raise ValueError(f"{where}: not a well-formed sentence: {text[:40]!r}") from None
        kind = getattr(msg, "sentence_type", None)
        try:
            if kind in ("RMC", "ZDA"):
                when = msg.datetime if kind == "RMC" else _zda_time(msg)
                if when is None:
                    raise ValueError("no time")
                when = when if when.tzinfo is not None else when.replace(tzinfo=_dt.UTC)
                first = when if first is None else first
                t = (when - first).total_seconds()
                if now is not None and t < now:
                    raise ValueError(f"{where}: the time goes back ({when:%Y-%m-%d %H:%M:%S})")
                now = t
                if kind == "RMC" and msg.mag_variation:
                    sign = {"E": 1.0, "W": -1.0}[msg.mag_var_dir]
                    variation = sign * math.radians(float(msg.mag_variation))
            elif kind == "APB":
                if now is None:
                    raise ValueError(f"{where}: an APB before any RMC or ZDA: its time is not known")
                if msg.heading_to_dest:
                    course = _bearing(msg.heading_to_dest, msg.heading_to_dest_type, variation, where)
                else:
                    course = _bearing(msg.bearing_to_dest, msg.bearing_type, variation, where)
                times.append(now)
                courses.append(course % (2.0 * math.pi))
        except ValueError as exc:
            if str(exc).startswith(where):
                raise
            raise ValueError(f"{where}: a field of the {kind} does not parse ({exc}): "
                             f"{text[:60]!r}") from None
        except (TypeError, KeyError, AttributeError, OverflowError) as exc:
            raise ValueError(f"{where}: a field of the {kind} does not parse ({exc}): "
                             f"{text[:60]!r}") from None
    if not times:
        raise ValueError(f"{label}: no APB sentence: the log sets no course")
    return np.array(times), np.array(courses)


def _zda_time(msg: Any) -> _dt.datetime:
    """The UTC time of a ZDA sentence."""
    t = msg.timestamp
    return _dt.datetime(int(msg.year), int(msg.month), int(msg.day), t.hour, t.minute, t.second,
                        t.microsecond, tzinfo=_dt.UTC)

