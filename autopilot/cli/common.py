"""The command line's common part: the error policy's UserError, output, parsing helpers, and the
options every simulating command shares (the ship, the earth's field, the sea, the autopilot).

The defaults every command shares are here, once (:data:`DEFAULT_SEED`, :data:`DEFAULT_EPISODES`,
:data:`DEFAULT_DURATION_S`), as are the checks of the output files before the work (:func:`_outputs`)
and the ranges a number typed at this edge must lie in (:func:`_bounded`).
"""

from __future__ import annotations

import argparse
import array
import csv
import dataclasses
import datetime as _dt
import io
import json
import math
import re
import sys
import time
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ..simulation.recording import Recording

EXIT_OK = 0
"""Exit status of a command that ran."""

EXIT_USER_ERROR = 2
"""Exit status of a user's mistake (one line on stderr)."""

_MICRO = 1e-6

DEFAULT_SEED = 0
"""The first seed of every command that draws random numbers (demo, tune, simulate, study)."""

DEFAULT_EPISODES = 8
"""Episodes of the commands that average over episodes (demo; tune --method simulation and --sea).
The study's --episodes counts episodes per ordered course and heading mode, and defaults to
:data:`STUDY_EPISODES` (its 8 courses x 4 modes already make 128 runs)."""

STUDY_EPISODES = 4
"""Default --episodes of ``lubberline study``: per ordered course and heading mode."""

DEFAULT_DURATION_S = 900.0
"""Simulated time per episode, s, of every command that simulates (demo, tune, simulate, study)."""

MAX_FIELD_UT = 100.0
"""Largest intensity of the earth's field typed at this edge, uT (the field is below 70 uT everywhere)."""

MAX_PEAK_PERIOD_S = 30.0
"""Longest peak period of a sea, s (the longest ocean swell); the shortest is :data:`MIN_PEAK_PERIOD_S`."""

MIN_PEAK_PERIOD_S = 1.0
"""Shortest peak period of a sea, s (a ripple of 1.6 m wavelength)."""

MAX_WAVE_HEIGHT_M = 20.0
"""Largest significant wave height, m (beyond the highest seas measured)."""

MAX_DT_S = 60.0
"""Longest control period, s."""

WAVES_FROM_DEG = 150.0
"""Default direction the waves come from, deg true (on the starboard quarter of a ship heading north)."""


class Terminated(BaseException):
    """SIGTERM, turned into an exception so that a file being written is removed and the old one kept."""


class UserError(Exception):
    """A mistake of the user's: reported as one line on stderr and exit status 2, no traceback."""


class Progress:
    """A minimal progress bar on stderr (only when stderr is a terminal, so tests and pipes stay clean).

    Parameters
    ----------
    total : int
        Number of units of work.
    label : str
        What is being done.
    enabled : bool, optional
        Force on or off; default: on when stderr is a terminal.
    """

    def __init__(self, total: int, label: str, enabled: bool | None = None) -> None:
        self.total = max(int(total), 1)
        self.label = label
        self.done = 0
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self._start = time.monotonic()
        self._draw()

    def update(self, n: int = 1) -> None:
        """Count ``n`` more units done and redraw (the tqdm protocol the library's searches use)."""
        self.done = min(self.done + n, self.total)
        self._draw()

    def refresh(self) -> None:
        """Redraw (after a change of ``total``)."""
        self._draw()

    def _draw(self) -> None:
        if not self.enabled:
            return
        width = 30
        filled = int(width * self.done / self.total)
        elapsed = time.monotonic() - self._start
        sys.stderr.write(f"\r{self.label} [{'#' * filled}{'.' * (width - filled)}] "
                         f"{self.done}/{self.total} {elapsed:5.1f} s")
        sys.stderr.flush()

    def close(self) -> None:
        """End the bar's line."""
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


def jsonable(value: Any) -> Any:
    """``value`` as plain JSON types: numpy scalars and arrays to Python, inf and NaN to None."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.bool_ | bool):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, complex | np.complexfloating):
        return [jsonable(value.real), jsonable(value.imag)]
    return value


def _emit(args: argparse.Namespace, text: str, data: Mapping[str, Any], out: io.TextIOBase) -> None:
    if args.json:
        out.write(json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n")
    else:
        out.write(text.rstrip("\n") + "\n")


def _finite(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def _positive(text: str) -> float:
    v = _finite(text)
    if not v > 0.0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return v


def _nonnegative(text: str) -> float:
    v = _finite(text)
    if not v >= 0.0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return v


def _bounded(lo: float, hi: float, unit: str = "", *, low_open: bool = False) -> Callable[[str], float]:
    """A parser of a finite number in [lo, hi] (or (lo, hi] with ``low_open``), its range in the message."""

    def parse(text: str) -> float:
        v = _finite(text)
        inside = (lo < v if low_open else lo <= v) and v <= hi
        if not inside:
            left = "(" if low_open else "["
            unit_ = f" {unit}" if unit else ""
            raise argparse.ArgumentTypeError(f"expected a number in {left}{lo:g}, {hi:g}]{unit_}, got "
                                             f"{text!r}")
        return v

    parse.__name__ = "number"
    return parse


def _count(lo: int, hi: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"expected a whole number from {lo} to {hi}, got {text!r}")
        return v

    parse.__name__ = "count"
    return parse


def _preset_name(text: str) -> str | None:
    """The preset ``text`` names, whatever its letters' case (None if it names none)."""
    import plant

    by_lower = {n.lower(): n for n in plant.presets.names()}
    return by_lower.get(text.strip().lower())


def _ship_spec(text: str) -> str:
    """A SHIP argument: a preset name (any case) or the path of a ship file (read, and checked, when used)."""
    import plant

    names = plant.presets.names()
    if Path(text).is_file() or text.lower().endswith(".toml"):
        return text
    preset = _preset_name(text)
    if preset is not None:
        return preset
    raise argparse.ArgumentTypeError(f"unknown ship preset {text!r} and no such ship file; known presets: "
                                     f"{', '.join(names)}; or the path of a ship file (.toml: "
                                     "'lubberline ship export mariner > my.toml' makes one)")


DATE_YEARS = (1900, 2100)
"""The years a --date may lie in (WMM2025 itself covers 2025-2030; beyond, --allow-outside-wmm)."""


def _date(text: str) -> _dt.date | float:
    lo, hi = DATE_YEARS
    try:
        day = _dt.date.fromisoformat(text)
    except ValueError:
        day = None
    if day is not None:
        if not lo <= day.year <= hi:
            raise argparse.ArgumentTypeError(f"expected a date in the years {lo} to {hi}, got {text!r}")
        return day
    try:
        year = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a date YYYY-MM-DD or a decimal year such as 2027.5 (years {lo} to {hi}), got "
            f"{text!r}") from None
    if not lo <= year < hi + 1:  # false for nan
        raise argparse.ArgumentTypeError(f"expected a decimal year in [{lo}, {hi + 1}), got {text!r}")
    return year


def _card(text: str) -> dict[str, float]:
    parts = [p.strip() for p in text.split(",")]
    if len(parts) not in (5, 6):
        raise argparse.ArgumentTypeError(
            f"expected 5 or 6 comma-separated numbers A,B,C,D,E[,J] (A..E in deg, J a ratio), got {text!r}")
    values = [_finite(p) for p in parts]
    return dict(zip("ABCDEJ", values, strict=False))


def _png(text: str) -> Path:
    if text == "-":
        raise argparse.ArgumentTypeError("a figure (PNG) is not written to standard output ('-'): give a "
                                         "file name ending in .png")
    p = Path(text)
    if p.suffix.lower() != ".png":
        raise argparse.ArgumentTypeError(f"figure file must end in .png, got {text!r}")
    return p


def _ship(name: str) -> Any:
    """The ship of a SHIP argument: a preset, or a ship file read and checked (its errors name file and "
      "key)."""
    import plant

    return plant.as_ship(name, "SHIP")


def _linear_ship(ship: Any) -> tuple[Any, bool]:
    """The ship with a Norrbin term n3 dropped (linearised about straight running) for the analytic loop."""
    from ..control.loop import linearised

    linear = linearised(ship)
    return linear, linear is not ship


def _field(args: argparse.Namespace, default_position: tuple[float, float] | None = None) -> Any:
    """The earth's field from --latitude/--longitude/--date (WMM) or --horizontal-uT/--vertical-uT."""
    import compass

    explicit = args.horizontal_uT is not None or args.vertical_uT is not None
    by_place = args.latitude is not None or args.longitude is not None
    if explicit and by_place:
        raise UserError("give either --latitude/--longitude (WMM field) or --horizontal-uT/--vertical-uT, "
                        "not both")
    if explicit:
        if args.horizontal_uT is None or args.vertical_uT is None:
            raise UserError("--horizontal-uT and --vertical-uT must be given together")
        if args.date is not None:
            raise UserError("--date is used with --latitude/--longitude (WMM field), not with "
                            "--horizontal-uT")
        return compass.EarthField(args.horizontal_uT * _MICRO, args.vertical_uT * _MICRO,
                                  math.radians(args.declination_deg or 0.0))
    if args.declination_deg is not None:
        raise UserError("--declination-deg is used with --horizontal-uT/--vertical-uT; WMM gives the "
                        "declination at --latitude/--longitude")
    if not by_place:
        if default_position is None:
            raise UserError("give the earth's field: --latitude and --longitude (WMM2025, with --date), or "
                            "--horizontal-uT and --vertical-uT")
        lat, lon = default_position
    else:
        if args.latitude is None or args.longitude is None:
            raise UserError("--latitude and --longitude must be given together")
        lat, lon = args.latitude, args.longitude
    return _wmm(lat, lon, args.date, args.allow_outside_wmm)


def today() -> _dt.date:
    """Today's date: the default date of the WMM field."""
    return _dt.date.today()


_NUMPY_REPR = re.compile(r"(?<!['\"])np\.(?:float|int|uint|bool_?|complex|str_)\d*\(([^()]*)\)")


def one_line(message: str) -> str:
    """``message`` for people on one line: whitespace runs as one space, numpy scalars' reprs
    (``np.float64(2.5)``, which numpy 2 gives a value in ``!r``) as their plain value (not inside
    a quoted text: that is the user's own)."""
    return _NUMPY_REPR.sub(r"\1", " ".join(message.split()))


def warn(message: str) -> None:
    """One warning line on stderr (the command goes on)."""
    sys.stderr.write(f"lubberline: warning: {one_line(message)}\n")


def _as_date(when: _dt.date | float) -> str:
    """A date or decimal year as YYYY-MM-DD (a decimal year also as itself)."""
    if isinstance(when, _dt.date):
        return when.isoformat()
    year = math.floor(when)
    start = _dt.date(year, 1, 1) if 1 <= year <= 9999 else None
    if start is None:
        return f"{when:g}"
    days = (_dt.date(year + 1, 1, 1) - start).days if year < 9999 else 365
    return f"{(start + _dt.timedelta(days=(when - year) * days)).isoformat()} ({when:g})"


def _wmm(latitude_deg: float, longitude_deg: float, date: _dt.date | float | None,
         allow_outside: bool = False) -> Any:
    """WMM2025 at a place on ``date`` (None: today).

    Today beyond the model's life extrapolates it with one warning line (the default must never
    fail); an explicit date beyond it is refused unless ``allow_outside`` (--allow-outside-wmm).
    """
    import compass
    from compass.field import wmm_life_span

    when = today() if date is None else date
    start, end = wmm_life_span()
    inside = start <= compass.decimal_year(when) <= end
    life = f"{_as_date(float(start)).split(' ')[0]} to {_as_date(float(end)).split(' ')[0]}"
    if not inside:
        if date is None:
            warn(f"today ({_as_date(when)}) lies beyond the validity of the World Magnetic Model WMM2025 "
                 f"({life}): the field is extrapolated (its error grows with time); pass --date for a date "
                 "within it")
        elif not allow_outside:
            raise UserError(f"--date {_as_date(when)} lies outside the validity of the World Magnetic Model "
                            f"WMM2025 ({life}); pass --allow-outside-wmm to extrapolate the model anyway")
        else:
            warn(f"--date {_as_date(when)} lies outside WMM2025's validity ({life}): the field is "
                 "extrapolated (--allow-outside-wmm)")
    return compass.EarthField.from_wmm(latitude_deg, longitude_deg, when, allow_outside_model=not inside)


def _steering_field(field: Any, args: argparse.Namespace) -> None:
    """Refuse a field in the WMM's blackout zone (unless --allow-blackout), warn in its caution zone."""
    h = field.horizontal / _MICRO
    if field.in_blackout_zone and not args.allow_blackout:
        raise UserError(f"the horizontal field here is H = {h:.3g} uT, below 2 uT (the WMM's blackout zone "
                        "round the magnetic poles): a magnetic compass is unusable; pass --allow-blackout to "
                        "simulate it anyway")
    if field.in_blackout_zone or field.in_caution_zone:
        warn(f"the horizontal field here is H = {h:.3g} uT, below 6 uT (the WMM's caution zone near the "
             "magnetic poles): compass headings are degraded")


def _read_text(path: str) -> str:
    """The text of a file ('-' for stdin), or a UserError naming it."""
    try:
        if path == "-":
            return sys.stdin.read()
        return Path(path).read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise UserError(f"cannot read {path!r}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise UserError(f"{path!r} is not a UTF-8 text (CSV) file") from None


def _read_csv(path: str, columns: Sequence[str], optional: Sequence[str] = (),
              text: str | Iterable[str] | None = None,
              max_rows: int | None = None) -> dict[str, NDArray[np.float64]]:
    """Numeric columns of a CSV file ('-' for stdin); '#' lines are comments; extra columns are ignored.

    ``optional`` columns are read when the header names them (and absent from the result otherwise);
    ``text`` is the file's text (or its lines, read as they come) when the caller has it already; a
    file of more than ``max_rows`` data rows is refused as soon as the row after them is read.
    """
    text = _read_text(path) if text is None else text
    lines = ((i + 1, line) for i, line in enumerate(text.splitlines() if isinstance(text, str) else text)
             if line.strip() and not line.lstrip().startswith("#"))
    first = next(lines, None)
    if first is None:
        raise UserError(f"{path!r} is empty: expected a header line with columns {', '.join(columns)}")
    header_no, header = first
    names = [h.strip() for h in next(csv.reader([header]))]
    missing = [c for c in columns if c not in names]
    if missing:
        raise UserError(f"{path!r} line {header_no}: missing column(s) {', '.join(missing)}; the header must "
                        f"name {', '.join(columns)} (found {', '.join(names)})")
    columns = [*columns, *(c for c in optional if c in names)]
    index = [names.index(c) for c in columns]
    rows = array.array("d")  # 8 bytes a value: a long file in bounded memory
    current = [header_no]

    def body() -> Iterable[str]:
        for n, line in lines:
            current[0] = n
            yield line

    for row in csv.reader(body()):
        line_no = current[0]
        if max_rows is not None and len(rows) >= max_rows * len(columns):
            raise UserError(f"{path!r} has more than {max_rows} data rows, the most this command reads "
                            "(in bounded memory); give a part of it, or every k-th row")
        if len(row) < len(names):
            raise UserError(f"{path!r} line {line_no}: expected {len(names)} fields, got {len(row)}")
        values = []
        for c, i in zip(columns, index, strict=True):
            cell = row[i].strip()
            try:
                v = float(cell)
            except ValueError:
                raise UserError(f"{path!r} line {line_no}: {c} {cell!r} is not a number") from None
            if not math.isfinite(v):
                raise UserError(f"{path!r} line {line_no}: {c} {cell!r} is not a finite number")
            values.append(v)
        rows.extend(values)
    if not rows:
        raise UserError(f"{path!r} has a header but no data rows")
    table = np.frombuffer(rows, dtype=np.float64).reshape(-1, len(columns))
    return {c: table[:, j].copy() for j, c in enumerate(columns)}


def _save_figure(fig: Any, path: Path) -> str:
    from ..io import plots

    try:
        plots.save(fig, path)
    except OSError as exc:
        raise UserError(f"cannot write the figure {str(path)!r}: {exc.strerror or exc} (the old file, if "
                        "any, is unchanged)") from None
    return str(path)


STDOUT = "-"
"""The output (or input) name that means standard output (standard input)."""


def _outputs(args: argparse.Namespace, outputs: Mapping[str, Any], inputs: Mapping[str, Any],
             to_stdout: Sequence[str] = ()) -> bool:
    """Check the output files before any work; True when one of them is standard output.

    Refuses (UserError) an output that is the same file as an input or as another output, a
    folder, a folder that is missing or not writable (autopilot.io.outputs.check_outputs), and
    '-' for an output not in ``to_stdout`` or beside ``--json`` (both would write on stdout).

    Parameters
    ----------
    args : argparse.Namespace
        The command's arguments (``--json`` is read).
    outputs, inputs : mapping of str to path or None
        Each output and input by its option's name (None: not given).
    to_stdout : sequence of str
        The outputs that may be '-' (standard output).
    """
    from ..io.outputs import check_outputs

    piped = [name for name, path in outputs.items() if path is not None and str(path) == STDOUT]
    for name in piped:
        if name not in to_stdout:
            raise UserError(f"{name} cannot be '-' (standard output): give a file name")
    if len(piped) > 1:
        raise UserError(f"{' and '.join(piped)} cannot both be '-': only one output can go to standard "
                        "output")
    if piped and getattr(args, "json", False):
        raise UserError(f"{piped[0]} - and --json both write on standard output: give {piped[0]} a file name "
                        "or drop --json")
    try:
        check_outputs(outputs, inputs)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    return bool(piped)


def _write_output(name: str, path: str, text: str, out: io.TextIOBase, **open_keywords: Any) -> None:
    """Write ``text`` to the output ``name``: to ``out`` for '-', else atomically to the file ``path``."""
    from ..io.outputs import atomic_open

    if path == STDOUT:
        out.write(text)
        return
    try:
        with atomic_open(path, "w", **open_keywords) as fh:
            fh.write(text)
    except OSError as exc:
        raise UserError(f"cannot write {name} {path!r}: {exc.strerror or exc} (the old file, if any, is "
                        "unchanged)") from None


def _check_steps(duration: float, dt: float, episodes: int = 1, flag: str = "--duration-s") -> None:
    """Refuse, before it starts, a run longer than the plant simulates (plant.simulate.MAX_STEPS steps)."""
    from plant.simulate import MAX_STEPS

    steps = round(duration / dt)
    if steps * episodes > MAX_STEPS:
        longest = MAX_STEPS * dt / episodes
        raise UserError(f"{flag} {duration:g} s is {steps:,} steps of {dt:g} s"
                        + (f" x {episodes} episodes" if episodes > 1 else "")
                        + f": at most {MAX_STEPS:,} steps are simulated (at most {longest:g} s here)")


def _progress(args: argparse.Namespace, total: int, label: str) -> Progress:
    """A progress bar on stderr: on a terminal, or everywhere with --progress."""
    return Progress(total, label, enabled=True if getattr(args, "progress", False) else None)


def _deg(x: float) -> float:
    return math.degrees(x)


def nmea_text(text: str) -> bool:
    """True when a file's text is an NMEA 0183 log (its first non-blank line starts with $ or !)."""
    from ..io.nmea import looks_like_nmea

    return looks_like_nmea(text)


def _nmea_log(path: str, text: str) -> Any:
    """The log read from ``text`` (the file ``path``); a UserError when nothing of it is usable."""
    from ..io import nmea

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", nmea.LogWarning)
        log = nmea.read_log(text.splitlines())
    for w in caught:  # heading outliers dropped: one line each
        warn(str(w.message).replace("<lines>", path))
    log = dataclasses.replace(log, source=path)
    if log.counts["used"] == 0:
        raise UserError(f"{path!r}: no usable NMEA sentence ({log.report()})")
    return log


def _sea_state(args: argparse.Namespace) -> Any:
    import plant
    from plant.sea_states import SEA_STATES

    hs, tp = SEA_STATES["calm" if args.sea is None else args.sea]
    if args.wave_height_m is not None:
        hs = args.wave_height_m
    if args.peak_period_s is not None:
        tp = args.peak_period_s
    return plant.SeaState(significant_height=hs, peak_period=tp, direction=math.radians(args.waves_from_deg))


def _env_keywords(args: argparse.Namespace, ship: Any, field: Any, initial_heading: float,
                  course_change: float, duration: float) -> dict[str, Any]:
    import envs

    kw: dict[str, Any] = {
        "ship": ship,
        "field": field,
        "deviation_card": args.deviation_card,
        "heading_mode": args.heading_mode,
        "sea_state": _sea_state(args),
        "dt": args.dt_s,
        "episode_duration": duration,
        "scenario": envs.Scenario.fixed(initial_heading, course_change),
        "weight": args.weight,
        "allow_blackout": args.allow_blackout,
        "wave_components": args.wave_components,
    }
    return kw


def _controller(args: argparse.Namespace, ship: Any, step: float) -> tuple[Any, Any]:
    """The PD controller: --kp/--td if given, else the analytic optimum for --weight and this step."""
    from ..control import tuning
    from ..control.controller import PDAutopilot

    if (args.kp is None) != (args.td is None):
        raise UserError("--kp and --td must be given together (or neither, for the analytic optimum)")
    model, _ = _linear_ship(ship)
    options = _pd_options(args)
    if args.kp is not None:
        return PDAutopilot(args.kp, args.td, rudder_limit=ship.gear.rudder_limit, **options), None
    result = tuning.tune(model, weight=args.weight, step=step, **options)
    return result.controller, result


WAVE_FILTERS = ("none", "notch", "kalman")
"""Choices of --wave-filter: the plain PD, a notch at the encounter frequency, the Kalman heading observer."""


def _pd_options(args: argparse.Namespace) -> dict[str, Any]:
    """--derivative-filter (Tf, s) and --integral-time (Ti, s) as PDAutopilot keywords."""
    return {"derivative_filter": args.derivative_filter, "integral_time": args.integral_time}


def _wave_filter_kind(args: argparse.Namespace, sea: Any) -> str:
    """--wave-filter, or its default: the Kalman observer when the sea has waves, else none."""
    if args.wave_filter is None:
        return "kalman" if sea.significant_height > 0.0 else "none"
    if args.wave_filter != "none" and sea.significant_height == 0.0:
        raise UserError(f"--wave-filter {args.wave_filter} needs a sea with waves; this sea has none "
                        "(significant wave height 0): use --wave-filter none or a --sea with waves")
    return args.wave_filter


def _autopilot(args: argparse.Namespace, pd: Any, env_keywords: Mapping[str, Any], course: float
               ) -> tuple[Any, dict[str, Any]]:
    """The PD behind the --wave-filter chosen, designed for the environment's configuration and ``course``.

    Returns the controller (PDAutopilot or FilteredPD) and a description for the output.
    """
    import envs

    from ..seaway.filtered import FilteredPD
    from ..seaway.notch import NotchFilter
    from ..simulation.sensing import heading_observer

    config = envs.CourseKeepingConfig.from_keywords(**env_keywords)
    kind = _wave_filter_kind(args, config.sea_state)
    info: dict[str, Any] = {"wave_filter": kind}
    if kind == "none":
        return pd, info
    if kind == "notch":
        wf = NotchFilter(config.ship, config.sea_state, config.dt, course)
        info.update(wave_frequency_rad_s=wf.wave_frequency, notch_damping=wf.damping)
    else:
        wf = heading_observer(config, course)
        info.update(wave_frequency_rad_s=wf.wave_frequency, wave_damping=wf.wave_damping,
                    heading_noise_deg=_deg(wf.heading_noise), rate_gyro=wf.rate_gyro,
                    heeling_error_model_deg=_deg(wf.heeling_error))
    return FilteredPD(pd, wf), info


def _filter_line(info: Mapping[str, Any]) -> str:
    """One line saying which wave filter the autopilot steers behind."""
    kind = info["wave_filter"]
    if kind == "none":
        return "  wave filter: none (the PD acts on the measured course error and rate)"
    if kind == "notch":
        return (f"  wave filter: notch at the encounter frequency {info['wave_frequency_rad_s']:.3f} rad/s "
                f"(damping {info['notch_damping']:g})")
    gyro = "" if info["rate_gyro"] else ", no rate gyro"
    return (f"  wave filter: Kalman heading observer, wave model at {info['wave_frequency_rad_s']:.3f} "
            f"rad/s, compass noise {info['heading_noise_deg']:.2f} deg, heeling-error model "
            f"{info['heeling_error_model_deg']:.2f} deg RMS{gyro}")


def _course_plot(run: Recording, row: int, title: str, expected_error: float | None = None) -> Any:
    from ..io import plots

    i = {k: v[row] for k, v in run.info.items()}
    return plots.course_figure(i["time"], i["ordered_course"], i["true_heading"], i["compass_heading"],
                               i["rudder"], rudder_limit=run.config.rudder_limit,
                               expected_error=expected_error, title=title)


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (raised as UserError, printed by main)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UserError(f"{self.prog}: {message} (see '{self.prog} --help')")


FORMATTER = argparse.RawDescriptionHelpFormatter


def _add_common(p: argparse.ArgumentParser, progress: bool = False) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout (for scripts)")
    if progress:
        p.add_argument("--progress", action="store_true",
                       help="show the progress bar on stderr even when stderr is not a terminal")


OUTPUT_NOTE = ("Output files are written whole or not at all: to a temporary file beside the target, moved "
               "over it only when complete (an interrupt, an error or a full disk leaves the old file as it "
               "was); an existing file is replaced; an output that is one of the inputs is refused before "
               "any work.")
"""The sentence every command with output files has in its --help."""


def _add_field(p: argparse.ArgumentParser, *, default_note: str) -> None:
    g = p.add_argument_group("earth's field",
                             f"Either a place and date (WMM2025) or the intensities. {default_note}")
    g.add_argument("--latitude", type=_bounded(-90.0, 90.0, "deg"), metavar="DEG",
                   help="latitude, deg north")
    g.add_argument("--longitude", type=_bounded(-180.0, 360.0, "deg"), metavar="DEG",
                   help="longitude, deg east")
    g.add_argument("--date", type=_date, metavar="DATE",
                   help="date YYYY-MM-DD or decimal year (default today; WMM2025 covers 2025-2030)")
    g.add_argument("--horizontal-uT", dest="horizontal_uT", metavar="UT",
                   type=_bounded(0.0, MAX_FIELD_UT, "uT", low_open=True),
                   help=f"horizontal intensity H, uT, in (0, {MAX_FIELD_UT:g}]")
    g.add_argument("--vertical-uT", dest="vertical_uT", type=_bounded(-MAX_FIELD_UT, MAX_FIELD_UT, "uT"),
                   metavar="UT", help=f"vertical intensity Z, uT (down positive), in [-{MAX_FIELD_UT:g}, "
                                      f"{MAX_FIELD_UT:g}]")
    g.add_argument("--declination-deg", type=_bounded(-180.0, 180.0, "deg"), metavar="DEG",
                   help="declination (variation) with --horizontal-uT, deg east (default 0)")
    g.add_argument("--allow-outside-wmm", action="store_true",
                   help="extrapolate WMM2025 to a --date outside its validity (2025-2030)")


def _add_sea(g: Any, default: str | None, sea_help: str, given_only: bool = False) -> None:
    """The sea's options (--sea, its overrides, the waves' direction and --wave-components) in group ``g``.

    With ``given_only`` --waves-from-deg and --wave-components default to None (the command fills
    the defaults, and refuses them where there is no sea).
    """
    from plant.sea_states import SEA_STATES

    named = ", ".join(f"{k} {v[0]:g} m/{v[1]:g} s" for k, v in SEA_STATES.items())
    g.add_argument("--sea", choices=tuple(SEA_STATES), default=default, help=f"{sea_help}; {named}")
    g.add_argument("--wave-height-m", type=_bounded(0.0, MAX_WAVE_HEIGHT_M, "m"), metavar="M",
                   help=f"significant wave height, overrides --sea (0 to {MAX_WAVE_HEIGHT_M:g} m)")
    g.add_argument("--peak-period-s", type=_bounded(MIN_PEAK_PERIOD_S, MAX_PEAK_PERIOD_S, "s"), metavar="S",
                   help=f"peak period, overrides --sea ({MIN_PEAK_PERIOD_S:g} to {MAX_PEAK_PERIOD_S:g} s)")
    g.add_argument("--waves-from-deg", type=_finite, default=None if given_only else WAVES_FROM_DEG,
                   metavar="DEG",
                   help=f"direction the waves come from, deg true (default {WAVES_FROM_DEG:g})")
    from ..simulation.recording import WAVE_COMPONENTS

    g.add_argument("--wave-components", type=_count(1, 256), default=None if given_only else WAVE_COMPONENTS,
                   metavar="N",
                   help=f"sinusoids of the sea (default {WAVE_COMPONENTS}; the environments' own "
                        "default is 16)")


def _add_autopilot(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("autopilot")
    g.add_argument("--wave-filter", choices=WAVE_FILTERS, default=None,
                   help="what the PD steers behind: kalman (the heading observer, the default in a "
                        "sea), notch (at the encounter frequency) or none (the plain PD, the default in calm "
                        "water)")
    g.add_argument("--derivative-filter", type=_positive, metavar="S",
                   help="time constant Tf of the PD's derivative filter, s (default none)")
    g.add_argument("--integral-time", type=_positive, metavar="S",
                   help="integral time Ti of the PD, s (default: no integral action)")


def _add_sim(p: argparse.ArgumentParser, heading_mode: bool = True) -> None:
    import envs

    g = p.add_argument_group("co-simulation")
    g.add_argument("--allow-blackout", action="store_true",
                   help="sail where the horizontal field is below 2 uT (the WMM's blackout zone) anyway")
    _add_sea(g, "moderate", "named sea state (default moderate: Hs 2.5 m, Tp 8 s)")
    if heading_mode:
        g.add_argument("--heading-mode", choices=[m for m in envs.HEADING_MODES if m != "calibrated"],
                       default="tilt-compensated", help="how the compass computes its heading (default "
                                                        "tilt-compensated)")
    g.add_argument("--deviation-card", type=_card, default=dict(envs.DEFAULT_DEVIATION_CARD),
                   metavar="A,B,C,D,E[,J]",
                   help="deviation coefficients A..E in deg and heeling coefficient J "
                        "(default 0.5,3,-2,1.5,0.5,1)")
    g.add_argument("--dt-s", type=_dt_s, default=1.0, metavar="S", help=DT_HELP)
    g.add_argument("--seed", type=_count(0, 2**31 - 1), default=DEFAULT_SEED,
                   help=f"random seed (default {DEFAULT_SEED})")


def _alarm_limit(text: str) -> float:
    """An alarm limit in degrees, in (0, 180)."""
    v = _finite(text)
    if not 0.0 < v < 180.0:
        raise argparse.ArgumentTypeError(f"expected a limit in deg, > 0 and < 180, got {text!r}")
    return v


def _add_alarms(p: Any) -> None:
    """--off-heading-deg and --heading-monitor-deg: the limits of the bridge's alarms."""
    from ..simulation import alarms

    g = p.add_argument_group("alarms (the heading control system's, IMO MSC.64(67) annex 3)")
    g.add_argument("--off-heading-deg", type=_alarm_limit, default=math.degrees(alarms.OFF_HEADING_LIMIT),
                   metavar="L", help="off-heading alarm limit: compass heading off the set heading by more "
                                     f"than L deg for over {alarms.OFF_HEADING_DELAY:g} s (default "
                                     f"{math.degrees(alarms.OFF_HEADING_LIMIT):g})")
    g.add_argument("--heading-monitor-deg", type=_alarm_limit, default=math.degrees(alarms.MONITOR_LIMIT),
                   metavar="L", help="heading monitor limit: compass against a gyro (true heading with "
                                     f"{math.degrees(alarms.GYRO_NOISE):g} deg of noise) apart by more than "
                                     f"L deg for over {alarms.MONITOR_DELAY:g} s (default "
                                     f"{math.degrees(alarms.MONITOR_LIMIT):g})")


def _nmea_start(args: argparse.Namespace) -> Any:
    """The UTC time of a written NMEA log's first sample: noon of --date (today by default)."""
    import datetime as _dt

    date = args.date if args.date is not None else _dt.date.today()
    if not isinstance(date, _dt.date):  # a decimal year
        year = math.floor(date)
        date = _dt.date(year, 1, 1) + _dt.timedelta(days=(date - year) * 365.25)
    return _dt.datetime(date.year, date.month, date.day, 12, 0, 0, tzinfo=_dt.UTC)


def _alarm_settings(args: argparse.Namespace) -> Any:
    """The alarms' settings of --off-heading-deg and --heading-monitor-deg."""
    from ..simulation.alarms import AlarmSettings

    return AlarmSettings(off_heading_limit=math.radians(args.off_heading_deg),
                         monitor_limit=math.radians(args.heading_monitor_deg))


def _add_weight(p: Any) -> None:
    """--weight: the rudder weight lambda, in [0, envs.config.MAX_WEIGHT]."""
    from envs.config import MAX_WEIGHT

    from ..control.cost import DEFAULT_WEIGHT

    p.add_argument("--weight", type=_bounded(0.0, MAX_WEIGHT), default=DEFAULT_WEIGHT,
                   help=f"rudder weight lambda (default {DEFAULT_WEIGHT:g}; at most {MAX_WEIGHT:g})")


def _add_runs(p: Any, *, episodes: int | None = DEFAULT_EPISODES, seed: bool = True, what: str = "",
              default_none: bool = False) -> None:
    """--episodes (unless None), --seed (with ``seed``) and --duration-s, with the shared defaults.

    ``what`` is appended to each help (such as "simulation: "); with ``default_none`` the options
    default to None (the command then fills the defaults, and refuses them where they do not apply).
    """
    if episodes is not None:
        p.add_argument("--episodes", type=_count(1, 100000), default=None if default_none else episodes,
                       help=f"{what}episodes (default {episodes}; a 95 %% interval needs at least 2)")
    if seed:
        p.add_argument("--seed", type=_count(0, 2**31 - 1), default=None if default_none else DEFAULT_SEED,
                       help=f"{what}first seed (default {DEFAULT_SEED})")
    p.add_argument("--duration-s", type=_positive, default=None if default_none else DEFAULT_DURATION_S,
                   metavar="S", help=f"{what}simulated time per episode (default {DEFAULT_DURATION_S:g} s)")


def _dt_s(text: str) -> float:
    """A control period, s, from envs.config.MIN_DT to :data:`MAX_DT_S`."""
    from envs.config import MIN_DT

    return _bounded(MIN_DT, MAX_DT_S, "s")(text)


DT_HELP = f"control period, s (default 1; at most {MAX_DT_S:g})"
"""The help of every --dt-s."""


def plus_minus(half_width: float, spec: str) -> str:
    """The half-width of a confidence interval for people: undefined for one sample (nan), and why."""
    if math.isnan(half_width):
        return "undefined (one episode: an interval needs --episodes >= 2)"
    return format(half_width, spec)
