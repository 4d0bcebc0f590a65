"""The ``lubberline`` command line.

Commands (``lubberline COMMAND --help`` shows each with examples):

- ``demo``: the Mariner, its analytically tuned PD autopilot and a deviating,
  heeling compass at Southampton today, through a 60 deg course change in a
  moderate sea; prints the gains, J (analytic and simulated), the steady course
  error the deviation causes and the heeling error, and writes a figure;
- ``tune``: optimal PD gains of a preset ship (analytic or simulated), with the
  J contour and the Bode plot;
- ``simulate``: one course change on the co-simulation, with a time plot;
- ``deviation``: the Fourier coefficients of a deviation table (CSV);
- ``swing``: Poisson's parameters and their uncertainty from magnetometer
  readings with attitude (CSV);
- ``study``: the deviation-impact study over ordered courses and heading modes.

Degrees at this edge only: every angle a user types or reads here is in
degrees (options ending in ``-deg``), converted once to radians before the
library is called. Field strengths are in microtesla (``-uT``).

Errors a user can make (an unknown preset, a bad number, a malformed CSV, a
file that cannot be read or written) end the command with ONE line on stderr
and exit status 2; set the environment variable ``LUBBERLINE_DEBUG=1`` to get
the full traceback instead. ``--json`` on every command prints one JSON object
on stdout for scripts (infinities and NaN as null). Long runs show a progress
bar on stderr when stderr is a terminal (a few lines of code here rather than
a dependency on tqdm).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import datetime as _dt
import io
import json
import math
import os
import sys
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

EXIT_OK = 0
EXIT_USER_ERROR = 2

DEMO_PORT = ("Southampton", 50.8998, -1.4044)
"""The demo's port: Southampton, UK (latitude_deg, longitude_deg): a busy port with a steep dip (66 deg)."""

DEMO_FIGURE = "lubberline-demo.png"
"""Default file name of the demo's figure (in the current directory)."""

DEMO_DEVIATION_CARD = {"A": 0.5, "B": 3.0, "C": -2.0, "D": 1.5, "E": 0.5, "J": 1.0}
"""The demo compass's deviation card: A..E in degrees and the heeling coefficient J (ratio).

A compensated steel ship's residual deviation of a few degrees and a moderate heeling error
(the envs default card)."""

SEA_STATES: dict[str, tuple[float, float]] = {
    "calm": (0.0, 8.0),
    "slight": (1.0, 5.5),
    "moderate": (2.5, 8.0),
    "rough": (4.0, 10.0),
    "very-rough": (6.0, 12.0),
}
"""Named sea states: (significant wave height m, peak period s), WMO sea state code 0, 3, 4, 5, 6
(upper end of the code's wave-height band, a typical peak period)."""

SEAWAY_SETTLE = 200.0
"""Seconds left out at the start of each episode when ``tune --sea`` measures the seaway cost."""

DEFAULT_WAVE_COMPONENTS = 64
"""Sinusoids of the command line's seas (the environments' default is 16). One run of the command line
is one seed, and a sea of few sinusoids scatters between seeds: in stern-quartering seas the 99th
percentile over seeds of a PD-steered ship's course-error variance is 2.3 times the continuous sea's
with 16 components and 1.4 times with 64 (benchmarks/sparse_sea.py; plant.waves's sampling bins)."""

SWING_COLUMNS = ("heading_deg", "roll_deg", "pitch_deg", "bx_uT", "by_uT", "bz_uT")
"""Columns of the swing CSV (see ``lubberline swing --help``)."""

SWING_MIN_SINGULAR_VALUE = 0.1
"""Smallest singular value of a swing's fitted I + S that ``lubberline swing`` accepts: a ship's soft
iron scales the field at the compass by some 0.5 to 1.5 (lambda and mu), so a value below 0.1 means
readings that do not follow the earth's field (a fit that is, for the compass, singular)."""

DEVIATION_COLUMNS = ("heading_deg", "deviation_deg")
"""Columns of the deviation CSV (see ``lubberline deviation --help``)."""

_MICRO = 1e-6


class UserError(Exception):
    """A mistake of the user's: reported as one line on stderr and exit status 2, no traceback."""


# ============================================================================ small tools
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


def _preset(text: str) -> str:
    import plant

    names = plant.presets.names()
    if text not in names:
        raise argparse.ArgumentTypeError(f"unknown ship preset {text!r}; known presets: {', '.join(names)}")
    return text


def _ship_spec(text: str) -> str:
    """A SHIP argument: a preset name or the path of a ship file (read, and checked, when used)."""
    import plant

    names = plant.presets.names()
    if text in names or Path(text).is_file() or text.lower().endswith(".toml"):
        return text
    raise argparse.ArgumentTypeError(f"unknown ship preset {text!r} and no such ship file; known presets: "
                                     f"{', '.join(names)}; or the path of a ship file (.toml: "
                                     "'lubberline ship export mariner > my.toml' makes one)")


def _date(text: str) -> _dt.date | float:
    try:
        return _dt.date.fromisoformat(text)
    except ValueError:
        pass
    try:
        year = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a date YYYY-MM-DD or a decimal year such as 2027.5, got {text!r}") from None
    if not math.isfinite(year):
        raise argparse.ArgumentTypeError(f"expected a finite decimal year, got {text!r}")
    return year


def _card(text: str) -> dict[str, float]:
    parts = [p.strip() for p in text.split(",")]
    if len(parts) not in (5, 6):
        raise argparse.ArgumentTypeError(
            f"expected 5 or 6 comma-separated numbers A,B,C,D,E[,J] (A..E in deg, J a ratio), got {text!r}")
    values = [_finite(p) for p in parts]
    return dict(zip("ABCDEJ", values, strict=False))


def _png(text: str) -> Path:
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
    if getattr(ship.steering, "is_linear", True):
        return ship, False
    return dataclasses.replace(ship, steering=dataclasses.replace(ship.steering, n3=0.0)), True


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


def warn(message: str) -> None:
    """One warning line on stderr (the command goes on)."""
    sys.stderr.write(f"lubberline: warning: {' '.join(message.split())}\n")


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
              text: str | None = None) -> dict[str, NDArray[np.float64]]:
    """Numeric columns of a CSV file ('-' for stdin); '#' lines are comments; extra columns are ignored.

    ``optional`` columns are read when the header names them (and absent from the result otherwise);
    ``text`` is the file's text when the caller has read it already.
    """
    text = _read_text(path) if text is None else text
    lines = [(i + 1, line) for i, line in enumerate(text.splitlines())
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise UserError(f"{path!r} is empty: expected a header line with columns {', '.join(columns)}")
    header_no, header = lines[0]
    names = [h.strip() for h in next(csv.reader([header]))]
    missing = [c for c in columns if c not in names]
    if missing:
        raise UserError(f"{path!r} line {header_no}: missing column(s) {', '.join(missing)}; the header must "
                        f"name {', '.join(columns)} (found {', '.join(names)})")
    columns = [*columns, *(c for c in optional if c in names)]
    index = [names.index(c) for c in columns]
    rows: list[list[float]] = []
    numbers = (n for n, _ in lines[1:])
    for line_no, row in zip(numbers, csv.reader(line for _, line in lines[1:]), strict=True):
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
        rows.append(values)
    if not rows:
        raise UserError(f"{path!r} has a header but no data rows")
    table = np.array(rows, dtype=np.float64)
    return {c: table[:, j] for j, c in enumerate(columns)}


def _save_figure(fig: Any, path: Path) -> str:
    from ..io import plots

    try:
        plots.save(fig, path)
    except OSError as exc:
        raise UserError(f"cannot write the figure {str(path)!r}: {exc.strerror or exc}") from None
    return str(path)


def _deg(x: float) -> float:
    return math.degrees(x)


# ============================================================================ co-simulation runs
@dataclasses.dataclass(frozen=True)
class Run:
    """Recorded course changes of a batch of ships on the co-simulation (rad, s; rows = ships).

    ``info[key]`` has shape (n_ships, steps + 1): the reset values, then one column per step (the
    keys of envs.INFO_KEYS); ``cost[i]`` is J = sum of the step costs of ship i, rad^2 s.
    """

    info: dict[str, NDArray[np.float64]]
    cost: NDArray[np.float64]
    config: Any
    rate: NDArray[np.float64] | None = None
    """The measured rate of turn the autopilot saw (observation 1), rad/s, (n_ships, steps + 1)."""

    @property
    def time(self) -> NDArray[np.float64]:
        """Time of each column, s."""
        return self.info["time"][0]


def run_course_change(controller: Any, episodes: int, seed: int, env_keywords: Mapping[str, Any],
                      progress: Progress | None = None) -> Run:
    """Steer ``episodes`` ships through the course change of ``env_keywords`` with ``controller``.

    One batched vector environment (envs.CourseKeepingVectorEnv), sub-environment i seeded with
    seed + i, stepped for exactly one episode; every info quantity recorded.
    """
    import envs

    env = envs.CourseKeepingVectorEnv(num_envs=episodes, **env_keywords)
    try:
        policy = controller.policy(rudder_limit=env.config.rudder_limit, dt=env.config.dt)
        obs, info = env.reset(seed=seed)
        steps = env.max_episode_steps
        record = {k: np.empty((episodes, steps + 1)) for k in envs.INFO_KEYS}
        for k in envs.INFO_KEYS:
            record[k][:, 0] = info[k]
        rate = np.empty((episodes, steps + 1))
        rate[:, 0] = obs[:, 1]
        cost = np.zeros(episodes)
        chunk = max(steps // 50, 1)
        for i in range(steps):
            obs, reward, _, _, info = env.step(policy(obs))
            cost -= reward
            for k in envs.INFO_KEYS:
                record[k][:, i + 1] = info[k]
            rate[:, i + 1] = obs[:, 1]
            if progress is not None and (i + 1) % chunk == 0:
                progress.update(chunk)
        return Run(record, cost, env.config, rate)
    finally:
        env.close()


def _progress_total(steps: int) -> int:
    """Units of progress :func:`run_course_change` reports for an episode of ``steps`` steps."""
    chunk = max(steps // 50, 1)
    return (steps // chunk) * chunk


def _mean_ci(x: NDArray[np.float64]) -> tuple[float, float]:
    """Mean and the half-width of its 95 % confidence interval (Student t; 0 for one sample)."""
    import scipy.stats

    n = x.size
    mean = float(np.mean(x))
    if n < 2:
        return mean, math.nan
    half = float(scipy.stats.t.ppf(0.975, n - 1) * np.std(x, ddof=1) / math.sqrt(n))
    return mean, half


def steady_course_error(config: Any, ordered_course: float) -> float:
    """True course error, rad, of a ship whose autopilot holds the compass on ``ordered_course``.

    The autopilot steers compass heading + declination onto the ordered course, so the magnetic
    compass heading is z = ordered - D and the ship's true heading is ordered + dev(z): the
    steady true course error is the deviation at that compass heading, from the exact relation
    of the theory page 'Deviation coefficients' (docs/theory/deviation.md) (compass.exact_deviation) for the
    config's magnetism and field.
    """
    import compass

    co = config.magnetism.coefficients(config.field)
    z = compass.wrap_angle(ordered_course - config.field.declination)
    return float(compass.exact_deviation(co, z, reference="compass"))


# ============================================================================ commands
def cmd_tune(args: argparse.Namespace, out: io.TextIOBase) -> int:
    """``lubberline tune``."""
    from ..control import tuning

    ship, linearised = _ship(args.ship), False
    step = math.radians(args.step_deg)
    if args.step_deg == 0.0 or abs(args.step_deg) > 180.0:
        raise UserError(f"--step-deg must be a non-zero course change within +-180 deg, got "
                        f"{args.step_deg:g}")
    analytic = None
    extra: dict[str, Any] = {}
    if args.sea is not None or args.wave_height_m is not None or args.peak_period_s is not None:
        if args.method != "analytic":
            raise UserError("--sea tunes for the seaway on the linear loop (analytic); --method simulation "
                            "is the calm-water course change's tuning on the co-simulation: give one of them")
        return _tune_seaway(args, ship, step, out)
    if args.method == "analytic":
        model, linearised = _linear_ship(ship)
        result = tuning.tune(model, weight=args.weight, step=step, **_pd_options(args))
        text = result.summary()
    else:
        _load_simulated()
        if "simulation" not in tuning.methods():
            raise UserError("the simulated tuning (autopilot.simulation.simulated) is not available in this "
                            "installation")
        if not getattr(ship.steering, "is_linear", True):
            raise UserError(f"--method simulation starts from the analytic optimum, which needs a linear "
                            f"steering model; {args.ship} has a Norrbin term (n3 = {ship.steering.n3:g} s^2)")
        options: dict[str, Any] = {"episodes": args.episodes, "seed": args.seed,
                                   "env_kwargs": {"episode_duration": args.duration_s}}
        progress = Progress(1, "tuning on the co-simulation")
        try:
            result = tuning.tune(ship, weight=args.weight, step=step, method="simulation", progress=progress,
                                 **options)
        finally:
            progress.close()
        analytic = result.analytic
        text = result.summary()
        extra = _simulated_data(result)
    if linearised:
        text += (f"\n  note: {args.ship} has a Norrbin term n3 = {ship.steering.n3:g} s^2; the analytic "
                 "loop is its linearisation about straight running (n3 dropped)")
    data = _tuning_data(result, args.ship, linearised)
    if analytic is not None:
        data["analytic"] = _tuning_data(analytic, args.ship, linearised)
        data["simulation"] = extra
    if args.plot is not None:
        from ..io import plots

        path = [(kp, td) for kp, td, *_ in getattr(result, "history", ())]
        fig = plots.tuning_figure(result, analytic=analytic, search_path=path)
        data["plot"] = _save_figure(fig, args.plot)
        text += f"\nfigure: {data['plot']}"
    _emit(args, text, data, out)
    return EXIT_OK


def _tune_seaway(args: argparse.Namespace, ship: Any, step: float, out: io.TextIOBase) -> int:
    """``lubberline tune SHIP --sea ...``: the gains for the sea, the seaway cost predicted and simulated."""
    import compass
    import envs

    from ..control import tuning
    from ..seaway.notch import NotchFilter
    from ..simulation.sensing import heading_observer, sensor_noise

    sea = _sea_state(args)
    course = math.radians(args.course_deg)
    # The seaway cost's loop: sensor noise, no deviation or heeling error (a compass without ship magnetism).
    kw: dict[str, Any] = {"ship": ship, "sea_state": sea, "dt": args.dt_s, "weight": args.weight,
                          "magnetism": compass.ShipMagnetism.none(),
                          "scenario": envs.Scenario.fixed(course, 0.0),
                          "episode_duration": args.duration_s, "wave_components": args.wave_components}
    config = envs.CourseKeepingConfig.from_keywords(**kw)
    noise = sensor_noise(config, course)
    kind = _wave_filter_kind(args, sea)
    if kind == "kalman":  # without ship magnetism the compass has no heeling error to model
        wave_filter = heading_observer(config, course, heeling_error=0.0)
    elif kind == "notch":
        wave_filter = NotchFilter(ship, sea, args.dt_s, course)
    else:
        wave_filter = None
    result = tuning.tune(ship, weight=args.weight, step=step, sea_state=sea, objective=args.objective,
                         wave_filter=wave_filter, keeping_time=args.keeping_time_s, course=course,
                         dt=args.dt_s,
                         noise=noise, **_pd_options(args))
    settle = min(SEAWAY_SETTLE, 0.5 * args.duration_s)
    progress = Progress(_progress_total(round(args.duration_s / args.dt_s)), "measuring the seaway cost")
    try:
        run = run_course_change(result.autopilot, args.episodes, args.seed, kw, progress)
    finally:
        progress.close()
    keep = run.time > settle
    per_episode = (run.info["cost_error"][:, keep] + run.info["cost_rudder"][:, keep]).sum(axis=1) / (
        np.sum(keep) * args.dt_s)
    sim_mean, sim_half = _mean_ci(per_episode)
    limit = config.rudder_limit
    at_limit = float(np.mean(np.abs(run.info["rudder"][:, keep]) >= limit * (1 - 1e-3)))
    s = result.seaway
    deg = _deg
    text = result.summary() + "\n" + "\n".join([
        f"  seaway cost predicted {s.total:.4g} rad^2 (J per second: RMS course error "
        f"{deg(s.error_rms):.2f} deg, "
        f"rudder {deg(s.rudder_rms):.2f} deg, rudder rate {deg(s.rudder_rate_rms):.3f} deg/s)",
        f"  seaway cost simulated {sim_mean:.4g} +- {0.0 if math.isnan(sim_half) else sim_half:.2g} rad^2 "
        f"(95 %, {args.episodes} episodes of {args.duration_s:g} s keeping {args.course_deg:g} deg after "
        f"{settle:g} s, "
        f"a compass without ship magnetism, {args.wave_components} wave components; rudder at its limit "
        f"{100 * at_limit:.2f} % of the time)",
    ])
    data = _tuning_data(result, args.ship, not ship.steering.is_linear)
    data.update({
        "objective": result.objective, "objective_value": result.objective_value,
        "keeping_time_s": result.keeping_time, "course_deg": args.course_deg, "wave_filter": kind,
        "sea": {"name": args.sea, "significant_height_m": sea.significant_height,
                "peak_period_s": sea.peak_period,
                "from_deg": args.waves_from_deg},
        "seaway_cost_predicted": s.total, "seaway_cost_simulated": sim_mean,
        "seaway_cost_simulated_ci95": ([sim_mean - sim_half, sim_mean + sim_half] if math.isfinite(sim_half)
                                       else None),
        "seaway_cost_simulated_per_episode": per_episode,
        "seaway_error_rms_deg": deg(s.error_rms), "seaway_rudder_rms_deg": deg(s.rudder_rms),
        "seaway_rudder_rate_rms_deg_s": deg(s.rudder_rate_rms),
        "simulated_time_at_rudder_limit_fraction": at_limit,
        "shaping_filter": {"states": s.shaping.order, "relative_error": s.shaping.relative_error,
                           "weighted_error": s.shaping.weighted_error,
                           "variance_error": s.shaping.variance_error},
        "calm_optimum": {"gain": result.analytic.gain, "derivative_time_s": result.analytic.derivative_time,
                         "seaway_cost_predicted": result.analytic_seaway.total},
        "episodes": args.episodes, "seed": args.seed, "duration_s": args.duration_s,
    })
    if args.plot is not None:
        from ..io import plots

        fig = plots.tuning_figure(result)
        data["plot"] = _save_figure(fig, args.plot)
        text += f"\nfigure: {data['plot']}"
    _emit(args, text, data, out)
    return EXIT_OK


def _load_simulated() -> None:
    """Import the simulated tuning, which registers method "simulation" (absent in older trees)."""
    try:
        import autopilot.simulation.simulated  # noqa: F401
    except ImportError:
        pass


def _simulated_data(result: Any) -> dict[str, Any]:
    """The simulated tuning's measurements for --json (angles in degrees)."""

    def diagnostics(d: Any) -> dict[str, Any]:
        return {"gain": d.gain, "derivative_time_s": d.derivative_time, "J": d.cost, "J_low": d.cost_low,
                "J_high": d.cost_high, "rudder_saturation": d.rudder_saturation,
                "rate_saturation": d.rate_saturation, "rudder_rms_deg": _deg(d.rudder_rms),
                "rudder_rate_rms_deg_s": _deg(d.rudder_rate_rms),
                "heeling_error_amplitude_deg": _deg(d.heeling_error_amplitude)}

    return {"episodes": result.episodes, "seeds": list(result.seeds),
            "J": result.simulated_cost, "J_interval": list(result.cost_interval),
            "improvement": result.improvement,
            "improvement_interval": [result.improvement_low, result.improvement_high],
            "relative_change": result.relative_change, "explanation": result.explanation,
            "at_simulated_optimum": diagnostics(result.simulated),
            "at_analytic_optimum": diagnostics(result.analytic_simulated),
            "evaluations": result.evaluations}


def _tuning_data(result: Any, ship: str, linearised: bool) -> dict[str, Any]:
    a, s, c = result.analysis, result.step_response, result.cost
    data: dict[str, Any] = {
        "ship": ship,
        "method": result.method,
        "weight": c.weight,
        "step_deg": _deg(c.step),
        "linearised": linearised,
        "gain": result.gain,
        "derivative_time_s": result.derivative_time,
        "J": c.total,
        "error_integral": c.error_integral,
        "rudder_integral": c.rudder_integral,
        "poles": [[p.real, p.imag] for p in a.poles],
        "min_damping": a.min_damping,
        "gain_margin": a.gain_margin,
        "phase_margin_deg": a.phase_margin_deg,
        "gain_crossover_rad_s": a.gain_crossover_frequency,
        "resonance_peak": a.resonance_peak,
        "at_bound": list(result.at_bound),
        "message": result.message,
    }
    if s is not None:
        data.update(overshoot=s.overshoot, rise_time_s=s.rise_time, settling_time_s=s.settling_time,
                    peak_rudder_deg=_deg(s.peak_rudder), saturates=s.saturates)
    return data


def cmd_deviation(args: argparse.Namespace, out: io.TextIOBase) -> int:
    """``lubberline deviation``."""
    import compass

    text = _read_text(args.csv)
    source: dict[str, Any] = {}
    if nmea_text(text):
        log = _nmea_log(args.csv, text)
        z, dev, sources = log.deviation_table(max_age=args.max_age_s)
        source = {"nmea": {"report": log.report(), "counts": log.counts, "variation_sources": sources}}
        what = f"NMEA log {args.csv} ({log.report()}); variation from " + ", ".join(
            f"{k} {v}" for k, v in sources.items() if v and k != "unpaired") + (
            f"; {sources['unpaired']} compass sentences without an HDT" if sources["unpaired"] else "")
        measured_deg = np.degrees(dev)
    else:
        table = _read_csv(args.csv, DEVIATION_COLUMNS, text=text)
        z = np.radians(table["heading_deg"])
        dev = np.radians(table["deviation_deg"])
        what = f"Deviation table {args.csv}"
        measured_deg = table["deviation_deg"]
    analysis = compass.analyse_deviation(z, dev, harmonics=args.harmonics)
    coef = analysis.degrees()
    lines = [f"{what}: {z.size} headings, {analysis.method} fit, "
             f"{analysis.harmonics} harmonic pair(s)",
             "  coefficient    deg"]
    gap = _largest_heading_gap(z)
    if gap > math.radians(90.0):
        lines.insert(1, f"  warning: no heading within a sector of {_deg(gap):.0f} deg: the coefficients are "
                        "poorly determined (swing the ship through all headings)")
        source["warning"] = lines[1].strip()
    meaning = {"A": "constant", "B": "sin z", "C": "cos z", "D": "sin 2z", "E": "cos 2z", "F": "sin 3z",
               "G": "cos 3z", "H": "sin 4z", "I": "cos 4z"}
    for name, v in coef.items():
        lines.append(f"  {name:<4} {meaning.get(name, name):<8} {v:+8.3f}")
    lines.append("  residual standard deviation after keeping the first n coefficients:")
    resid = np.degrees(analysis.residual_std)
    for n, (name, r) in enumerate(zip(analysis.names, resid, strict=True), start=1):
        kept = "A" if n == 1 else f"A..{name}"
        lines.append(f"    n = {n} ({kept}): {r:.3f} deg"
                     + ("  (no degrees of freedom left)" if n == z.size else ""))
    fitted = np.degrees(analysis(z))
    data = {
        "file": args.csv,
        "headings": z.size,
        "method": analysis.method,
        "harmonics": analysis.harmonics,
        "coefficients_deg": coef,
        "residual_std": [{"kept": n, "last": name, "residual_std_deg": float(r)}
                         for n, (name, r) in enumerate(zip(analysis.names, resid, strict=True), start=1)],
        "max_abs_residual_deg": float(np.max(np.abs(fitted - measured_deg))),
        **source,
    }
    if args.plot is not None:
        from ..io import plots

        fig = plots.deviation_figure(analysis, title=f"Deviation curve of {Path(args.csv).name}")
        data["plot"] = _save_figure(fig, args.plot)
        lines.append(f"figure: {data['plot']}")
    _emit(args, "\n".join(lines), data, out)
    return EXIT_OK


def _largest_heading_gap(z: NDArray[np.float64]) -> float:
    """The widest sector of compass headings (rad) with no sample in it."""
    ordered = np.sort(np.mod(z, 2.0 * math.pi))
    return float(np.max(np.diff(np.concatenate([ordered, ordered[:1] + 2.0 * math.pi]))))


def cmd_swing(args: argparse.Namespace, out: io.TextIOBase) -> int:
    """``lubberline swing``."""
    from compass import swing

    table = _read_csv(args.csv, SWING_COLUMNS)
    field = _field(args)
    psi, roll, pitch = (np.radians(table[c]) for c in ("heading_deg", "roll_deg", "pitch_deg"))
    earth = field.body(psi, roll, pitch)
    measured = np.column_stack([table[c] for c in ("bx_uT", "by_uT", "bz_uT")]) * _MICRO
    _check_swing_units(table["heading_deg"], measured, field)
    notes: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", swing.PoorlyConditionedSwingWarning)
        try:
            fit = swing.least_squares(earth, measured, lumped=args.lumped)
        except swing.UnidentifiableSwingError as exc:
            raise UserError(str(exc).replace("pass lumped=True", "pass --lumped")) from None
        except ValueError as exc:
            if "singular" not in str(exc):
                raise
            raise UserError(f"the swing's fit is singular (I + S, the soft iron, has no inverse: {exc}); "
                            "the readings bx_uT, by_uT, bz_uT do not follow the earth's field as the ship "
                            "turns") from None
    smallest = float(np.linalg.svd(np.eye(3) + fit.magnetism.soft, compute_uv=False).min())
    if smallest < SWING_MIN_SINGULAR_VALUE:
        raise UserError(f"the swing's fit is singular: I + S (the soft iron) has a singular value of "
                        f"{smallest:.3g} (a ship's is of order 1; below {SWING_MIN_SINGULAR_VALUE:g} the "
                        "compass would not see the earth's field); the readings bx_uT, by_uT, bz_uT do not "
                        "follow the earth's field as the ship turns")
    for w in caught:
        if issubclass(w.category, swing.PoorlyConditionedSwingWarning):
            notes.append(str(w.message).replace("lumped=True", "--lumped"))
    names = swing.PARAMETER_NAMES
    values, errors = fit.parameters, fit.standard_errors
    units = [1.0] * 9 + [_MICRO] * 3
    lines = [f"Swing {args.csv}: {earth.shape[0]} readings; earth's field "
             f"H = {field.horizontal / _MICRO:.3f} uT, "
             f"Z = {field.vertical / _MICRO:.3f} uT, dip {_deg(field.inclination):.2f} deg, "
             f"declination {_deg(field.declination):+.2f} deg",
             "  Poisson's parameters (a..k dimensionless; P, Q, R in uT), estimate +- standard error:"]
    for i, name in enumerate(names):
        unit = " uT" if units[i] != 1.0 else ""
        lines.append(f"    {name} = {values[i] / units[i]:+.6f} +- {errors[i] / units[i]:.6f}{unit}")
    if fit.lumped:
        lines.append(f"  lumped (a level swing): {'; '.join(fit.lumped)}")
    resid = fit.residual_std / _MICRO
    lines.append(f"  residual std (x, y, z): {resid[0]:.4f}, {resid[1]:.4f}, {resid[2]:.4f} uT   "
                 f"condition number {fit.condition_number:.3g}   degrees of freedom {fit.dof}")
    coef, coef_se = _coefficients_with_errors(fit, field)
    lines.append("  deviation coefficients at this field (A..E in deg, J and lambda ratios), "
                 "+- standard error:")
    lines.append("    " + "   ".join(f"{k} = {coef[k]:+.3f} +- {coef_se[k]:.3f}" for k in "ABCDE"))
    lines.append(f"    lambda = {coef['lambda']:.4f} +- {coef_se['lambda']:.4f}   "
                 f"J = {coef['J']:+.4f} +- {coef_se['J']:.4f}")
    for note in notes:
        lines.append(f"  warning: {note}")
    data = {
        "file": args.csv,
        "readings": earth.shape[0],
        "field": {"horizontal_uT": field.horizontal / _MICRO, "vertical_uT": field.vertical / _MICRO,
                  "declination_deg": _deg(field.declination), "dip_deg": _deg(field.inclination)},
        "parameters": {n: values[i] / units[i] for i, n in enumerate(names)},
        "standard_errors": {n: errors[i] / units[i] for i, n in enumerate(names)},
        "units": {n: ("uT" if units[i] != 1.0 else "1") for i, n in enumerate(names)},
        "residual_std_uT": resid,
        "condition_number": fit.condition_number,
        "dof": fit.dof,
        "lumped": list(fit.lumped),
        "coefficients": coef,
        "coefficient_standard_errors": coef_se,
        "warnings": notes,
    }
    _emit(args, "\n".join(lines), data, out)
    return EXIT_OK


def _check_swing_units(heading_deg: NDArray[np.float64], measured: NDArray[np.float64], field: Any) -> None:
    """Refuse a swing log whose magnitudes do not fit the field at its place and date, or whose
    headings look like radians."""
    from compass.swing import MAGNITUDE_RATIO_LIMIT

    total = field.total
    ratio = np.linalg.norm(measured, axis=1) / total
    bad = np.flatnonzero(~((ratio >= 1.0 / MAGNITUDE_RATIO_LIMIT) & (ratio <= MAGNITUDE_RATIO_LIMIT)))
    if bad.size:
        i = int(bad[0])
        raise UserError(
            f"reading {i + 1} (bx_uT, by_uT, bz_uT) has magnitude {ratio[i] * total / _MICRO:.4g} uT against "
            f"the earth's field of {total / _MICRO:.4g} uT at this place and date ({bad.size} readings off "
            f"by more than {MAGNITUDE_RATIO_LIMIT:g} times): the columns must be in microtesla")
    if heading_deg.size >= 4 and float(np.max(np.abs(heading_deg))) <= 2.0 * math.pi:
        raise UserError(f"heading_deg spans only {np.min(heading_deg):.3g} to {np.max(heading_deg):.3g}: a "
                        "swing turns the ship through all headings; give the headings in degrees, not "
                        "radians")


def _coefficients_with_errors(fit: Any, field: Any) -> tuple[dict[str, float], dict[str, float]]:
    """Deviation coefficients of the estimated magnetism and their standard errors.

    The errors propagate the fit's covariance linearly, through the Jacobian of the
    coefficients with respect to the twelve parameters (central differences: the coefficients
    are smooth rational functions of the parameters).
    """
    import compass

    def coefficients(theta: NDArray[np.float64]) -> NDArray[np.float64]:
        m = compass.ShipMagnetism(theta[:9].reshape(3, 3), theta[9:])
        co = m.coefficients(field)
        return np.array([*np.degrees(co.exact), co.lambda_, co.J])

    theta = fit.parameters
    scale = np.where(np.arange(12) < 9, 1.0, field.horizontal)
    jac = np.empty((7, 12))
    for i in range(12):
        h = 1e-6 * scale[i]
        e = np.zeros(12)
        e[i] = h
        jac[:, i] = (coefficients(theta + e) - coefficients(theta - e)) / (2.0 * h)
    cov = jac @ fit.covariance @ jac.T
    names = ("A", "B", "C", "D", "E", "lambda", "J")
    value = coefficients(theta)
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    return ({n: float(v) for n, v in zip(names, value, strict=True)},
            {n: float(v) for n, v in zip(names, se, strict=True)})


def _sea_state(args: argparse.Namespace) -> Any:
    import plant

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


def _run_summary(run: Run, row: int, settle_from: float) -> dict[str, float]:
    """Figures of ship ``row`` of a run: J and the course keeping after ``settle_from`` s."""
    info = {k: v[row] for k, v in run.info.items()}
    t = info["time"]
    keep = t >= settle_from
    e = info["true_error"][keep]
    ce = info["compass_error"][keep]
    rud = info["rudder"]
    rate = np.diff(rud) / np.diff(t)
    change = info["ordered_course"][0] - info["true_heading"][0]
    e_all = info["true_error"]
    # Overshoot beyond the new course, as a fraction of the course change (0 if it never crosses).
    over = max(0.0, float(np.max(np.sign(change) * e_all))) / abs(change) if change else 0.0
    limit = run.config.rudder_limit
    return {
        "J": float(run.cost[row]),
        "J_error": float(np.sum(run.info["cost_error"][row])),
        "J_rudder": float(np.sum(run.info["cost_rudder"][row])),
        "overshoot": over,
        "mean_true_error_deg": _deg(float(np.mean(e))),
        "rms_true_error_deg": _deg(float(np.sqrt(np.mean(e**2)))),
        "mean_compass_error_deg": _deg(float(np.mean(ce))),
        "rms_compass_error_deg": _deg(float(np.sqrt(np.mean(ce**2)))),
        "deviation_deg": _deg(float(np.mean(info["deviation"][keep]))),
        "heeling_error_rms_deg": _deg(float(np.sqrt(np.mean(info["heeling_error"][keep] ** 2)))),
        "heeling_error_max_deg": _deg(float(np.max(np.abs(info["heeling_error"][keep])))),
        "roll_rms_deg": _deg(float(np.sqrt(np.mean(info["roll"][keep] ** 2)))),
        "rudder_rms_deg": _deg(float(np.sqrt(np.mean(rud[keep] ** 2)))),
        "rudder_max_deg": _deg(float(np.max(np.abs(rud)))),
        "rudder_rate_rms_deg_s": _deg(float(np.sqrt(np.mean(rate[keep[1:]] ** 2)))),
        "time_at_rudder_limit_s": float(np.sum(np.abs(rud[1:]) >= limit * (1 - 1e-3)) * run.config.dt),
        "time_at_rudder_limit_after_60s_s": float(
            np.sum((np.abs(rud[1:]) >= limit * (1 - 1e-3)) & (t[1:] > 60.0)) * run.config.dt),
    }


def cmd_simulate(args: argparse.Namespace, out: io.TextIOBase) -> int:
    """``lubberline simulate``."""
    ship = _ship(args.ship)
    change = math.radians(args.course_change_deg)
    if abs(args.course_change_deg) > 180.0:
        raise UserError(f"--course-change-deg must lie within +-180 deg, got {args.course_change_deg:g}")
    field = _field(args, default_position=DEMO_PORT[1:])
    _steering_field(field, args)
    step = change if change != 0.0 else math.radians(10.0)
    pd, tuned = _controller(args, ship, step)
    kw = _env_keywords(args, ship, field, math.radians(args.initial_heading_deg), change, args.duration_s)
    controller, filter_info = _autopilot(args, pd, kw, math.radians(args.initial_heading_deg) + change)
    progress = Progress(_progress_total(round(args.duration_s / args.dt_s)), "simulating")
    try:
        run = run_course_change(controller, 1, args.seed, kw, progress)
    finally:
        progress.close()
    settle = args.settle_s if args.settle_s is not None else 0.5 * args.duration_s
    if not 0.0 <= settle < args.duration_s:
        raise UserError(f"--settle-s must lie in [0, --duration-s), got {settle:g}")
    s = _run_summary(run, 0, settle)
    predicted = steady_course_error(run.config, float(run.info["ordered_course"][0, 0]))
    kp, td = float(controller.gain), float(controller.derivative_time)
    sea = run.config.sea_state
    lines = [
        f"{args.ship}: course change {args.course_change_deg:+g} deg from {args.initial_heading_deg:g} deg, "
        f"{args.duration_s:g} s, {args.sea} sea (Hs {sea.significant_height:g} m, Tp {sea.peak_period:g} s, "
        f"from {args.waves_from_deg:g} deg), {args.heading_mode} compass",
        f"  autopilot Kp = {kp:.4g}, Td = {td:.4g} s" + ("  (analytic optimum)" if tuned is not None else ""),
        _filter_line(filter_info),
        f"  J = {s['J']:.4g} rad^2 s  (int e^2 = {s['J_error']:.4g}, "
        f"lambda int delta^2 = {s['J_rudder']:.4g})"
        + (f";  analytic J of the linear loop {tuned.cost.total:.4g}"
           if tuned is not None and change else ""),
        f"  overshoot {100 * s['overshoot']:.1f} %   peak rudder {s['rudder_max_deg']:.1f} deg   "
        f"{s['time_at_rudder_limit_s']:g} s at the gear limit "
        f"({s['time_at_rudder_limit_after_60s_s']:g} s after the first 60 s)",
        f"  after {settle:g} s: mean true course error {s['mean_true_error_deg']:+.2f} deg "
        f"(deviation there {_deg(predicted):+.2f} deg), RMS {s['rms_true_error_deg']:.2f} deg; "
        f"compass course error mean {s['mean_compass_error_deg']:+.2f}, "
        f"RMS {s['rms_compass_error_deg']:.2f} deg",
        f"  roll RMS {s['roll_rms_deg']:.2f} deg   heeling error RMS {s['heeling_error_rms_deg']:.2f} deg "
        f"(max {s['heeling_error_max_deg']:.2f})   rudder RMS {s['rudder_rms_deg']:.2f} deg, "
        f"rate RMS {s['rudder_rate_rms_deg_s']:.3f} deg/s",
    ]
    data: dict[str, Any] = {
        "ship": args.ship, "course_change_deg": args.course_change_deg,
        "initial_heading_deg": args.initial_heading_deg, "duration_s": args.duration_s,
        "heading_mode": args.heading_mode, "seed": args.seed,
        "sea": {"name": args.sea, "significant_height_m": sea.significant_height,
                "peak_period_s": sea.peak_period, "from_deg": args.waves_from_deg},
        "gain": kp, "derivative_time_s": td, **filter_info,
        "J_analytic": tuned.cost.total if tuned is not None and change else None,
        "steady_error_predicted_deg": _deg(predicted), "settle_s": settle, **s,
    }
    if args.plot is not None:
        title = (f"{args.ship}: {args.course_change_deg:+g} deg course change, {args.sea} sea, "
                 f"{args.heading_mode} compass")
        data["plot"] = _save_figure(_course_plot(run, 0, title, predicted), args.plot)
        lines.append(f"figure: {data['plot']}")
    if args.nmea is not None:
        data["nmea"] = _write_nmea(args, run, field, ship)
        lines.append(f"NMEA 0183 log: {data['nmea']} (RMC, HDT, HDG, ROT, RSA every {args.dt_s:g} s)")
    _emit(args, "\n".join(lines), data, out)
    return EXIT_OK


def _course_plot(run: Run, row: int, title: str, expected_error: float | None = None) -> Any:
    from ..io import plots

    i = {k: v[row] for k, v in run.info.items()}
    return plots.course_figure(i["time"], i["ordered_course"], i["true_heading"], i["compass_heading"],
                               i["rudder"], rudder_limit=run.config.rudder_limit,
                               expected_error=expected_error, title=title)


def cmd_demo(args: argparse.Namespace, out: io.TextIOBase) -> int:
    """``lubberline demo``."""
    import compass
    import envs
    import plant

    from ..control import tuning

    ship = _ship(args.ship)
    linear, _ = _linear_ship(ship)
    label = ("the Mariner (Chislett & Stroem-Tejsen 1965)" if args.ship == "mariner"
             else f"{ship.name or args.ship} ({args.ship})")
    title = "Mariner" if args.ship == "mariner" else (ship.name or args.ship)
    change = math.radians(60.0)
    initial = 0.0
    lat, lon = (DEMO_PORT[1], DEMO_PORT[2]) if args.latitude is None else (args.latitude, args.longitude)
    if (args.latitude is None) != (args.longitude is None):
        raise UserError("--latitude and --longitude must be given together")
    place = DEMO_PORT[0] if args.latitude is None else f"{lat:g} N, {lon:g} E"
    when = today() if args.date is None else args.date
    field = _wmm(lat, lon, args.date, args.allow_outside_wmm)
    _steering_field(field, args)
    sea = plant.SeaState(significant_height=SEA_STATES["moderate"][0], peak_period=SEA_STATES["moderate"][1],
                         direction=math.radians(150.0))
    result = tuning.tune(linear, weight=args.weight, step=change, **_pd_options(args))
    kw = {"ship": ship, "field": field, "deviation_card": DEMO_DEVIATION_CARD, "sea_state": sea,
          "dt": 1.0, "episode_duration": args.duration_s, "weight": args.weight,
          "scenario": envs.Scenario.fixed(initial, change), "wave_components": DEFAULT_WAVE_COMPONENTS,
          "allow_blackout": args.allow_blackout}
    controller, filter_info = _autopilot(args, result.controller, kw, initial + change)
    progress = Progress(2 * _progress_total(round(args.duration_s)), "demo: simulating")
    try:
        run = run_course_change(controller, args.episodes, args.seed, kw, progress)
        # The same course change in calm water with a perfect compass: what the gear limits alone do.
        calm = run_course_change(controller, 1, args.seed,
                                 {**kw, "sea_state": plant.SeaState.calm(), "deviation_card": None,
                                  "magnetism": compass.ShipMagnetism.none(),
                                  "magnetometer": compass.Magnetometer.perfect(),
                                  "inclinometer": compass.Inclinometer(), "gyro": envs.RateGyro.perfect()},
                                 progress)
    finally:
        progress.close()
    settle = 0.5 * args.duration_s
    keep = run.time >= settle
    j_mean, j_ci = _mean_ci(run.cost)
    predicted = steady_course_error(run.config, initial + change)
    e_steady = run.info["true_error"][:, keep]
    steady_mean, steady_ci = _mean_ci(np.mean(e_steady, axis=1))
    co = run.config.magnetism.coefficients(run.config.field)
    heel = run.info["heeling_error"][:, keep]
    heel_rms = float(np.sqrt(np.mean(heel**2)))
    roll_rms = float(np.sqrt(np.mean(run.info["roll"][:, keep] ** 2)))
    pitch = run.info["pitch"][:, keep]
    z = initial + change - field.declination
    # Heeling error ~ J phi cos z - I theta sin z for the compass heading z (the theory page
    # 'Heeling error', docs/theory/heeling-error.md).
    heel_pred = co.J * run.info["roll"][:, keep] * math.cos(z) - co.I * pitch * math.sin(z)
    heel_pred_rms = float(np.sqrt(np.mean(heel_pred**2)))
    s = result.step_response
    lines = [
        f"lubberline demo: {label} changes course 000 -> 060 deg off "
        f"{place} on {when}",
        f"  earth's field (WMM2025): H = {field.horizontal / _MICRO:.2f} uT, "
        f"Z = {field.vertical / _MICRO:.2f} uT, "
        f"dip {_deg(field.inclination):.1f} deg, variation {_deg(field.declination):+.2f} deg",
        "  compass: tilt-compensated, deviation card "
        + ", ".join(f"{k} {DEMO_DEVIATION_CARD[k]:g}" for k in "ABCDE")
        + f" deg, heeling coefficient J {co.J:.2f}",
        f"  sea: moderate, Hs {sea.significant_height:g} m, Tp {sea.peak_period:g} s, waves from 150 deg "
        f"(on the starboard beam of the new course)",
        "",
        f"  PD autopilot, analytic optimum for lambda = {args.weight:g}:  Kp = {result.gain:.3f}   "
        f"Td = {result.derivative_time:.2f} s",
        _filter_line(filter_info),
        f"    phase margin {result.analysis.phase_margin_deg:.1f} deg, "
        f"Mr {result.analysis.resonance_peak:.3f}"
        + (f"; the linear 60 deg step: overshoot {100 * s.overshoot:.1f} %, would need "
           f"{_deg(s.peak_rudder):.0f} deg of rudder (gear limit {_deg(ship.gear.rudder_limit):.0f} deg)"
           if s is not None else ""),
        f"  J analytic (linear loop, no limits, perfect compass):  {result.cost.total:.2f} rad^2 s",
        f"  J simulated, calm sea and perfect compass (gear limits): {calm.cost[0]:.2f} rad^2 s",
        f"  J simulated, moderate sea and this compass ({args.duration_s:g} s, {args.episodes} seeds): "
        f"{j_mean:.2f} +- {j_ci:.2f} rad^2 s (95 %)",
        "",
        f"  steady true course error the deviation causes: {_deg(predicted):+.2f} deg predicted "
        f"(the deviation at the ordered course),",
        f"    {_deg(steady_mean):+.2f} +- {_deg(steady_ci):.2f} deg simulated (mean after {settle:g} s)",
        f"  heeling error: RMS {_deg(heel_rms):.2f} deg "
        f"(amplitude ~ {_deg(math.sqrt(2) * heel_rms):.2f} deg) at roll RMS {_deg(roll_rms):.2f} deg;",
        f"    J phi cos z - I theta sin z (docs/theory/heeling-error.md) predicts RMS "
        f"{_deg(heel_pred_rms):.2f} deg",
    ]
    data: dict[str, Any] = {
        "ship": args.ship, "place": place, "latitude_deg": lat, "longitude_deg": lon, "date": str(when),
        "field": {"horizontal_uT": field.horizontal / _MICRO, "vertical_uT": field.vertical / _MICRO,
                  "dip_deg": _deg(field.inclination), "declination_deg": _deg(field.declination)},
        "deviation_card": DEMO_DEVIATION_CARD, "heeling_coefficient_J": co.J,
        "course_change_deg": 60.0, "initial_heading_deg": 0.0, "weight": args.weight,
        "sea": {"significant_height_m": sea.significant_height, "peak_period_s": sea.peak_period,
                "from_deg": 150.0},
        "gain": result.gain, "derivative_time_s": result.derivative_time, **filter_info,
        "phase_margin_deg": result.analysis.phase_margin_deg,
        "J_analytic": result.cost.total, "J_simulated_calm_perfect_compass": float(calm.cost[0]),
        "J_simulated": j_mean, "J_simulated_ci95": j_ci, "J_simulated_per_seed": run.cost,
        "episodes": args.episodes, "seed": args.seed, "duration_s": args.duration_s,
        "steady_error_predicted_deg": _deg(predicted), "steady_error_simulated_deg": _deg(steady_mean),
        "steady_error_simulated_ci95_deg": _deg(steady_ci),
        "heeling_error_rms_deg": _deg(heel_rms), "heeling_error_amplitude_deg": _deg(math.sqrt(2) * heel_rms),
        "heeling_error_predicted_rms_deg": _deg(heel_pred_rms), "roll_rms_deg": _deg(roll_rms),
    }
    if not args.no_plot:
        data["plot"] = _save_figure(
            _course_plot(run, 0, f"{title}, 000 -> 060 deg off {place}, moderate sea, deviating heeling "
                         "compass", predicted), args.plot)
        lines.append(f"\n  figure: {data['plot']}")
    else:
        data["plot"] = None
    _emit(args, "\n".join(lines), data, out)
    return EXIT_OK


def _courses(args: argparse.Namespace) -> list[float]:
    if args.courses_deg is not None:
        if args.courses is not None:
            raise UserError("give either --courses N or --courses-deg LIST, not both")
        return args.courses_deg
    n = 8 if args.courses is None else args.courses
    return [360.0 * i / n for i in range(n)]


def _degree_list(text: str) -> list[float]:
    parts = [p.strip() for p in text.split(",") if p.strip()]
    if not parts:
        raise argparse.ArgumentTypeError(f"expected comma-separated degrees such as 0,90,180, got {text!r}")
    return [_finite(p) for p in parts]


def _mode_list(text: str) -> list[str]:
    import envs

    modes = [p.strip() for p in text.split(",") if p.strip()]
    bad = [m for m in modes if m not in envs.HEADING_MODES]
    if bad or not modes:
        raise argparse.ArgumentTypeError(f"expected heading modes from {', '.join(envs.HEADING_MODES)} "
                                         f"separated by commas, got {text!r}")
    if len(set(modes)) != len(modes):
        raise argparse.ArgumentTypeError(f"heading modes must not repeat, got {text!r}")
    return modes


def _edge_rows(table: Any) -> list[dict[str, Any]]:
    """The study table's rows with angles in degrees (columns renamed _deg, _deg_s), as its CSV has them."""
    rows = []
    for row in table.to_rows():
        out_row: dict[str, Any] = {}
        for name, value in row.items():
            unit = table.units[name]
            if unit == "rad":
                out_row[f"{name}_deg"] = _deg(value)
            elif unit == "rad/s":
                out_row[f"{name}_deg_s"] = _deg(value)
            else:
                out_row[name] = value
        rows.append(out_row)
    return rows


_STUDY_TEXT_COLUMNS = (
    ("mode", "mode", "", "{}"), ("course", "course", "deg", "{:03.0f}"),
    ("deviation", "deviation", "deg", "{:+.2f}"), ("steady_error", "steady err", "deg", "{:+.2f}"),
    ("rms_error", "RMS err", "deg", "{:.2f}"), ("rudder_rms", "rudder RMS", "deg", "{:.2f}"),
    ("cost", "J", "rad^2 s", "{:.3g}"), ("cost_increase", "J - J perfect", "rad^2 s", "{:+.3g}"),
    ("heeling_amplitude", "heeling ampl", "deg", "{:.2f}"),
    ("static_heading_error", "static", "deg", "{:+.2f}"),
    ("dynamic_heading_error", "dynamic", "deg", "{:.2f}"), ("imo", "IMO", "", "{}"),
    ("rudder_from_compass", "rudder from compass", "deg", "{:.2f}"),
)


def _study_text(table: Any) -> str:
    """The study's main columns as a table in degrees (the full table goes to --csv and --json)."""
    head = [f"{label} ({unit})" if unit else label for _, label, unit, _ in _STUDY_TEXT_COLUMNS]
    cells = []
    for row in table.to_rows():
        line = []
        for name, _, unit, fmt in _STUDY_TEXT_COLUMNS:
            v = row[name]
            if name == "course":
                v = _deg(v) % 360.0
            elif unit == "deg":
                v = _deg(v)
            elif name == "imo":
                v = "yes" if v else "NO"
            line.append(fmt.format(v))
        cells.append(line)
    widths = [max(len(h), *(len(c[i]) for c in cells)) for i, h in enumerate(head)]
    rows = ["  ".join(h.rjust(w) for h, w in zip(head, widths, strict=True))]
    rows.append("-" * len(rows[0]))
    rows += ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in cells]
    return "\n".join(rows)


def cmd_study(args: argparse.Namespace, out: io.TextIOBase) -> int:
    """``lubberline study``."""
    try:
        from ..simulation import studies
    except ImportError:
        raise UserError("the deviation-impact study (autopilot.simulation.studies) is not available in this "
                        "installation") from None
    from concurrent.futures import ProcessPoolExecutor

    ship = _ship(args.ship)
    courses = _courses(args)
    field = _field(args, default_position=DEMO_PORT[1:])
    _steering_field(field, args)
    controller, _ = _controller(args, ship, math.radians(10.0))
    sea = _sea_state(args)
    kind = _wave_filter_kind(args, sea)
    executor = ProcessPoolExecutor(args.workers) if args.workers > 1 else None
    progress = Progress(1, "deviation-impact study")
    try:
        table = studies.deviation_impact(
            ship, controller, courses=[math.radians(c) for c in courses], modes=args.modes,
            deviation_card=args.deviation_card, field=field, sea_state=sea,
            episodes=args.episodes, seed=args.seed, duration=args.duration_s, dt=args.dt_s,
            weight=args.weight, batch_size=args.batch_size, executor=executor, progress=progress,
            wave_filter=None if kind == "none" else kind,
            env_kwargs={"wave_components": args.wave_components,
                        "allow_blackout": args.allow_blackout})
    finally:
        progress.close()
        if executor is not None:
            executor.shutdown()
    lines = [table.metadata.get("title", "Deviation impact"), _study_text(table), ""]
    per_mode: dict[str, Any] = {}
    for mode in args.modes:
        sub = table.where(mode=mode)
        gap = np.abs(sub["steady_error"] - sub["deviation"])
        per_mode[mode] = {
            "max_abs_steady_error_deg": _deg(float(np.max(np.abs(sub["steady_error"])))),
            "max_abs_steady_error_minus_deviation_deg": _deg(float(np.max(gap))),
            "mean_cost_increase": float(np.mean(sub["cost_increase"])),
            "imo_pass": int(np.sum(sub["imo"])), "courses": len(sub),
        }
        m = per_mode[mode]
        # over the courses: the RMS rudder motion the compass adds, per RMS heeling error
        # (where the heeling error exceeds the sensor noise: below it the ratio measures the noise)
        added = float(np.sqrt(np.mean(sub["rudder_from_compass"] ** 2)))
        heel = float(np.sqrt(np.mean((sub["heeling_amplitude"] / math.sqrt(2.0)) ** 2)))
        noise = float(np.sqrt(np.mean(sub["heading_noise"] ** 2)))
        m["rudder_from_compass_deg"] = _deg(added)
        m["heeling_to_rudder"] = added / heel if heel > noise else None
        lines.append(f"  {mode:<17} steady error up to {m['max_abs_steady_error_deg']:.2f} deg (measured - "
                     f"deviation within {m['max_abs_steady_error_minus_deviation_deg']:.2f} deg), J up "
                     f"{m['mean_cost_increase']:+.3g} rad^2 s on average, IMO heading limits met on "
                     f"{m['imo_pass']} of {m['courses']} courses; the compass adds "
                     f"{m['rudder_from_compass_deg']:.2f} deg RMS of rudder motion"
                     + ("" if m["heeling_to_rudder"] is None else
                        f" ({m['heeling_to_rudder']:.2f} deg of rudder per deg of heeling error)"))
    data: dict[str, Any] = {"ship": args.ship, "gain": float(controller.gain),
                            "derivative_time_s": float(controller.derivative_time), "wave_filter": kind,
                            "courses_deg": courses, "modes": args.modes, "episodes": args.episodes,
                            "seed": args.seed, "duration_s": args.duration_s, "summary": per_mode,
                            "rows": _edge_rows(table)}
    if args.csv is not None:
        try:
            table.to_csv(args.csv)
        except OSError as exc:
            raise UserError(f"cannot write {args.csv!r}: {exc.strerror or exc}") from None
        data["csv"] = args.csv
        lines.append(f"table: {args.csv}")
    if args.plot is not None:
        from ..io import plots

        by_mode = {m: table.where(mode=m) for m in args.modes}
        sea = table.metadata["sea_state"]
        fig = plots.study_figure(
            np.radians(courses), {m: t["steady_error"] for m, t in by_mode.items()},
            predicted={m: t["deviation"] for m, t in by_mode.items()},
            scatter={m: t["steady_error_std"] for m, t in by_mode.items()},
            limits=(studies.IMO_STATIC_LIMIT,),
            dynamic={m: t["dynamic_heading_error"] for m, t in by_mode.items()},
            dynamic_limits={
                f"IMO {_deg(studies.IMO_DYNAMIC_LIMIT):g} deg": studies.IMO_DYNAMIC_LIMIT,
                f"IMO {_deg(studies.IMO_DYNAMIC_SLOW_LIMIT):g} deg at periods < "
                f"{studies.IMO_DYNAMIC_MIN_PERIOD:g} s": studies.IMO_DYNAMIC_SLOW_LIMIT},
            title=f"{args.ship}: Kp {float(controller.gain):.3g}, "
                  f"Td {float(controller.derivative_time):.3g} s, "
                  f"Hs {sea.significant_height:g} m, {args.episodes} episodes of {args.duration_s:g} s "
                  "(bars: scatter of the episodes); IMO MSC.116(73) limits dotted")
        data["plot"] = _save_figure(fig, args.plot)
        lines.append(f"figure: {data['plot']}")
    _emit(args, "\n".join(lines), data, out)
    return EXIT_OK


# ============================================================================ your own ship
TRIAL_COLUMNS = ("time_s", "heading_deg", "rudder_deg")
"""Required columns of the trial CSV (see ``lubberline identify --help``)."""

TRIAL_OPTIONAL_COLUMNS = ("rate_deg_s", "speed_m_s", "run")
"""Optional columns of the trial CSV."""


def nmea_text(text: str) -> bool:
    """True when a file's text is an NMEA 0183 log (its first non-blank line starts with $ or !)."""
    from ..io.nmea import looks_like_nmea

    return looks_like_nmea(text)


def _nmea_log(path: str, text: str) -> Any:
    """The log read from ``text`` (the file ``path``); a UserError when nothing of it is usable."""
    from ..io import nmea

    log = nmea.read_log(text.splitlines())
    log = dataclasses.replace(log, source=path)
    if log.counts["used"] == 0:
        raise UserError(f"{path!r}: no usable NMEA sentence ({log.report()})")
    return log


def _read_trial(path: str) -> tuple[Any, dict[str, Any]]:
    """The plant.Trial of a trial CSV or NMEA log, and how the file was read."""
    import plant

    text = _read_text(path)
    if nmea_text(text):
        log = _nmea_log(path, text)
        return log.trial(name=path), {"format": "nmea", "report": log.report(), "counts": log.counts}
    table = _read_csv(path, TRIAL_COLUMNS, TRIAL_OPTIONAL_COLUMNS, text=text)
    heading = np.radians(np.unwrap(table["heading_deg"], period=360.0))
    run = table.get("run")
    if run is not None and np.any(run != np.round(run)):
        raise UserError(f"{path!r}: column run must hold whole numbers (one label per manoeuvre)")
    rate = np.radians(table["rate_deg_s"]) if "rate_deg_s" in table else None
    try:
        trial = plant.Trial(table["time_s"], heading, np.radians(table["rudder_deg"]), rate,
                            table.get("speed_m_s"), run, name=path)
    except ValueError as exc:
        raise UserError(f"{path!r}: {exc}") from None
    return trial, {"format": "csv", "columns": list(table)}


def cmd_identify(args: argparse.Namespace, out: io.TextIOBase) -> int:
    """``lubberline identify``."""
    import plant

    trial, how = _read_trial(args.trial)
    if args.like is not None and args.ship_file is None:
        raise UserError("--like says where the rest of the ship comes from: it needs --ship-file")
    like = _ship(args.like or "mariner")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", plant.PoorlyExcitedTrialWarning)
        result = plant.identify(trial, args.model, rudder_offset=not args.no_offset, n1=args.n1, like=like)
    del caught  # the same cautions are in result.warnings
    names = [n for n in result.model_names if n != "rudder_offset"]
    data: dict[str, Any] = {"file": args.trial, "model": args.model, "read": how}
    for n in names:
        data[n] = result.value(n)
        data[f"std_{n}"] = result.std(n)
    data["units"] = {n: {"K": "1/s", "n3": "s^2"}.get(n, "s") for n in names}
    if args.model == "norrbin":
        data["n1"] = result.n1
    data["rudder_offset_deg"] = _deg(result.rudder_offset)
    data["std_rudder_offset_deg"] = _deg(result.std("rudder_offset")) if not args.no_offset else 0.0
    data["fit_percent"] = result.fit_percent
    data["residual_rms"] = {"heading_deg": _deg(result.noise_std["heading"]),
                            **({"rate_deg_s": _deg(result.noise_std["rate"])} if "rate" in result.noise_std
                               else {})}
    cond = result.conditions
    data["conditions"] = {"runs": cond["runs"], "samples": cond["samples"], "duration_s": cond["duration"],
                          "sample_step_s": cond["sample_step"], "max_rudder_deg": _deg(cond["max_rudder"]),
                          "heading_range_deg": _deg(cond["heading_range"]),
                          "mean_speed_m_s": cond["mean_speed"],
                          "rate_measured": bool(cond["rate_measured"])}
    data["warnings"] = list(result.warnings)
    lines = [f"Trial {args.trial}" + (f" ({how['report']})" if how["format"] == "nmea" else "") + ":",
             result.summary()]
    speed = cond["mean_speed"] if cond["mean_speed"] is not None else (like.speed if args.like else None)
    length = like.length if args.like else None
    if speed is not None and length is not None:
        nd = plant.nondimensional(result.model, length, speed)
        data["nondimensional"] = nd
        lines.append(f"  non-dimensional at L = {length:g} m, U = {speed:.3g} m/s: "
                     + ", ".join(f"{k} = {v:.4g}" for k, v in nd.items()))
    if args.ship_file is not None:
        ship = result.ship(like, name=args.name)
        try:
            ship.to_toml(args.ship_file)
        except ValueError as exc:
            raise UserError(str(exc)) from None
        data["ship_file"] = args.ship_file
        template = args.like or "mariner"
        speed_from = "the trial" if cond["mean_speed"] is not None else template
        lines.append(f"ship file: {args.ship_file} (steering identified; length, gear, roll model and hull "
                     f"from {template}{'' if args.like else ', the default template'}; speed from "
                     f"{speed_from})")
    _emit(args, "\n".join(lines), data, out)
    return EXIT_OK


def cmd_ship(args: argparse.Namespace, out: io.TextIOBase) -> int:
    """``lubberline ship show|export``."""
    import plant
    from plant import shipfile

    ship = _ship(args.ship)
    if args.action == "export":
        if args.ship in plant.presets.names() and not ship.notes:
            ship = dataclasses.replace(ship, notes=f"The lubberline preset {args.ship!r}: its sources, "
                                                   "and which "
                                                   "numbers are estimates, are in the module plant.presets.")
        out.write(ship.to_toml())
        return EXIT_OK
    doc = shipfile.ship_document(ship)
    st = ship.steering
    lines = [f"{ship.name or args.ship}: L = {ship.length:g} m, U = {ship.speed:g} m/s (L/U = "
             f"{ship.length_over_speed:.1f} s)",
             f"  steering ({doc['steering']['model']}): "
             + ", ".join(f"{k} = {v:g}" for k, v in doc["steering"].items() if k != "model"),
             "  gear: " + ", ".join(f"{k} = {v:g}" for k, v in doc["gear"].items()),
             "  motions: " + ", ".join(f"{k} = {v:.4g}" for k, v in doc["motions"].items()),
             "  non-dimensional: " + ", ".join(f"{k} = {v:.4g}" for k, v in
                                               plant.nondimensional(st, ship.length, ship.speed).items()),
             f"  directionally stable: {st.directionally_stable}"]
    if ship.notes:
        lines.append(f"  notes: {ship.notes}")
    data = {"source": args.ship, **doc, "directionally_stable": st.directionally_stable,
            "nondimensional": plant.nondimensional(st, ship.length, ship.speed)}
    _emit(args, "\n".join(lines), data, out)
    return EXIT_OK


def _write_nmea(args: argparse.Namespace, run: Run, field: Any, ship: Any) -> str:
    """Write a simulated run as NMEA 0183 (``simulate --nmea``); the path written."""
    from ..io import nmea

    info = {k: v[0] for k, v in run.info.items()}
    date = args.date if args.date is not None else _dt.date.today()
    if not isinstance(date, _dt.date):  # a decimal year
        year = math.floor(date)
        date = _dt.date(year, 1, 1) + _dt.timedelta(days=(date - year) * 365.25)
    start = _dt.datetime(date.year, date.month, date.day, 12, 0, 0, tzinfo=_dt.UTC)
    lat, lon = (args.latitude, args.longitude) if args.latitude is not None else DEMO_PORT[1:]
    declination = field.declination
    try:
        nmea.write_log(args.nmea, info["time"], info["true_heading"], info["compass_heading"] - declination,
                       info["deviation"], declination, run.rate[0], info["rudder"], start=start,
                       position=(lat, lon), speed=ship.speed)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    return args.nmea


def _add_own_ship_commands(sub: Any) -> None:
    """The ``identify`` and ``ship`` subcommands."""
    import plant

    p = sub.add_parser("identify", help="identify a ship's Nomoto model from a trial (CSV or NMEA)",
                       description="Fit a Nomoto steering model to a sea trial by output-error least squares "
                                   "(plant.identify), with the parameters' standard errors.",
                       epilog=_EPILOGS["identify"], formatter_class=_FORMATTER)
    p.add_argument("trial", metavar="TRIAL", help="trial CSV or NMEA 0183 log, '-' for stdin")
    p.add_argument("--model", choices=plant.identification.MODELS, default="first-order",
                   help="model structure (default first-order)")
    p.add_argument("--no-offset", action="store_true", help="do not fit a rudder offset")
    p.add_argument("--n1", type=_finite, default=1.0, help="norrbin: n1, held fixed (1 stable, -1 unstable)")
    p.add_argument("--ship-file", metavar="FILE", help="write a ship file (TOML) with the identified "
                                                       "steering")
    p.add_argument("--like", type=_ship_spec, metavar="SHIP",
                   help="with --ship-file: the preset or ship file the rest of the ship comes from "
                        "(default mariner)")
    p.add_argument("--name", metavar="NAME", help="with --ship-file: the ship's name")
    _add_common(p)
    p.set_defaults(func=cmd_identify)

    p = sub.add_parser("ship", help="show a ship, or export a preset as a ship file",
                       description="Show a ship (a preset or a ship file), or print it as a ship file "
                                   "(TOML).",
                       epilog=_EPILOGS["ship"], formatter_class=_FORMATTER)
    p.add_argument("action", choices=("show", "export"), help="show: a summary; export: the TOML on stdout")
    p.add_argument("ship", type=_ship_spec, metavar="SHIP", help="preset name or ship file")
    _add_common(p)
    p.set_defaults(func=cmd_ship)


# ============================================================================ parser
class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (raised as UserError, printed by main)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UserError(f"{self.prog}: {message} (see '{self.prog} --help')")


_FORMATTER = argparse.RawDescriptionHelpFormatter


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout (for scripts)")


def _add_field(p: argparse.ArgumentParser, *, default_note: str) -> None:
    g = p.add_argument_group("earth's field",
                             f"Either a place and date (WMM2025) or the intensities. {default_note}")
    g.add_argument("--latitude", type=_finite, metavar="DEG", help="latitude, deg north")
    g.add_argument("--longitude", type=_finite, metavar="DEG", help="longitude, deg east")
    g.add_argument("--date", type=_date, metavar="DATE",
                   help="date YYYY-MM-DD or decimal year (default today; WMM2025 covers 2025-2030)")
    g.add_argument("--horizontal-uT", dest="horizontal_uT", type=_positive, metavar="UT",
                   help="horizontal intensity H, uT")
    g.add_argument("--vertical-uT", dest="vertical_uT", type=_finite, metavar="UT",
                   help="vertical intensity Z, uT (down positive)")
    g.add_argument("--declination-deg", type=_finite, metavar="DEG",
                   help="declination (variation) with --horizontal-uT, deg east (default 0)")
    g.add_argument("--allow-outside-wmm", action="store_true",
                   help="extrapolate WMM2025 to a --date outside its validity (2025-2030)")


def _add_sea(g: Any, default: str | None, sea_help: str) -> None:
    """The sea's options (--sea, its overrides, the waves' direction and --wave-components) in group ``g``."""
    named = ", ".join(f"{k} {v[0]:g} m/{v[1]:g} s" for k, v in SEA_STATES.items())
    g.add_argument("--sea", choices=tuple(SEA_STATES), default=default, help=f"{sea_help}; {named}")
    g.add_argument("--wave-height-m", type=_nonnegative, metavar="M",
                   help="significant wave height, overrides --sea")
    g.add_argument("--peak-period-s", type=_positive, metavar="S", help="peak period, overrides --sea")
    g.add_argument("--waves-from-deg", type=_finite, default=150.0, metavar="DEG",
                   help="direction the waves come from, deg true (default 150)")
    g.add_argument("--wave-components", type=_count(1, 256), default=DEFAULT_WAVE_COMPONENTS, metavar="N",
                   help=f"sinusoids of the sea (default {DEFAULT_WAVE_COMPONENTS}; the environments' own "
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
    g.add_argument("--deviation-card", type=_card, default=dict(DEMO_DEVIATION_CARD), metavar="A,B,C,D,E[,J]",
                   help="deviation coefficients A..E in deg and heeling coefficient J "
                        "(default 0.5,3,-2,1.5,0.5,1)")
    g.add_argument("--dt-s", type=_positive, default=1.0, metavar="S", help="control period (default 1 s)")
    g.add_argument("--seed", type=_count(0, 2**31 - 1), default=0, help="random seed (default 0)")


_EPILOGS = {
    "demo": """examples:
  lubberline demo
  lubberline demo --plot mariner.png --episodes 32
  lubberline demo --latitude 53.54 --longitude 9.97 --date 2027-06-01 --json

The demo sails the Mariner (plant preset "mariner") with the PD autopilot tuned analytically
for a 60 deg course change (000 -> 060 deg) off Southampton (50.90 N, 1.40 W) on today's date
(WMM2025 field), in a moderate sea (Hs 2.5 m, Tp 8 s, waves from 150 deg), reading a
tilt-compensated compass with the deviation card A 0.5, B 3, C -2, D 1.5, E 0.5 deg and a
heeling coefficient J = 1.""",
    "tune": """examples:
  lubberline tune mariner
  lubberline tune mariner --weight 0.5 --step-deg 20 --plot tune.png
  lubberline tune tanker --json
  lubberline tune mariner --method simulation --episodes 16 --seed 1
  lubberline tune mariner --sea rough --json
  lubberline tune mariner --sea rough --course-deg 60 --objective seaway --wave-filter notch

J = integral (e^2 + lambda delta^2) dt of a course change (the theory page 'The PD autopilot
and its optimal tuning', docs/theory/autopilot.md). The analytic
method solves a Lyapunov equation on the linear loop (Nomoto + gear lag); a preset with a
Norrbin term (frigates, zeefakkel) is linearised about straight running. The simulation
method minimises J on the co-simulation (rudder limits, compass errors, waves). With --sea the
gains are tuned for that sea on the sampled loop behind the wave filter (the Kalman heading
observer by default): --objective both minimises J + T_k x the seaway cost (E[e^2] + lambda
E[delta^2], rad^2, J per second of course keeping); the seaway cost is then measured on the
co-simulation (a compass without ship magnetism, as the linear loop assumes).""",
    "simulate": """examples:
  lubberline simulate mariner
  lubberline simulate mariner --course-change-deg 30 --sea rough --plot run.png
  lubberline simulate frigate-9 --kp 2 --td 10 --heading-mode strapdown --json
  lubberline simulate mariner --course-change-deg 30 --sea rough --wave-filter none

Headings are true, in degrees clockwise from north; the compass heading plotted is the
magnetic compass heading plus the variation, as the autopilot steers by it. In a sea the PD steers
behind the Kalman heading observer (--wave-filter kalman, designed for the ship, the sea, the
compass's noise and its heeling error on the new course); --wave-filter none is the plain PD.""",
    "deviation": """examples:
  lubberline deviation card.csv
  lubberline deviation card.csv --harmonics 4 --plot card.png --json

CSV columns (header line required, '#' lines are comments, other columns ignored):
  heading_deg     compass heading, deg
  deviation_deg   deviation at that heading, deg, east positive (magnetic = compass + deviation)
e.g.
  heading_deg,deviation_deg
  0,1.5
  45,3.2
  ...
An NMEA 0183 log (first line starting with $) instead: each HDG (magnetic sensor heading) or
HDM sentence is paired with the latest HDT (true heading) before it; deviation = (true heading -
variation) - compass heading, the variation from the HDG sentence, else from the latest RMC,
else WMM2025 at the latest RMC position and date. Lines not used are counted and reported.""",
    "swing": """examples:
  lubberline swing swing.csv --latitude 50.9 --longitude -1.4 --date 2026-06-01
  lubberline swing swing.csv --horizontal-uT 19.5 --vertical-uT 44.8 --json

CSV columns (header line required, '#' lines are comments, other columns ignored):
  heading_deg     true heading of the reference (gyro or satellite compass), deg
                  (with --horizontal-uT and no --declination-deg: the magnetic heading)
  roll_deg        roll, deg, starboard side down positive
  pitch_deg       pitch, deg, bow up positive
  bx_uT, by_uT, bz_uT
                  measured field in ship axes (x forward, y starboard, z down), uT
Poisson's model b' = (I + S) b + p is fitted by least squares (compass.least_squares); the
readings must not all be level at one place (then only c Z + P, f Z + Q, k Z + R are
determined: pass --lumped to fit that lumped model).""",
    "identify": """examples:
  lubberline identify trial.csv
  lubberline identify trial.nmea --model second-order --json
  lubberline identify trial.csv --ship-file my_ship.toml --like mariner --name "My ship"

CSV columns (header line required, '#' lines are comments, other columns ignored):
  time_s        time, s (a uniform step in each run; missing samples allowed)
  heading_deg   true heading, deg (wrapped 0-360 or continuous; jumps are unwrapped)
  rudder_deg    rudder angle, deg, positive to starboard
  rate_deg_s    (optional) measured rate of turn, deg/s
  speed_m_s     (optional) speed, m/s
  run           (optional) manoeuvre label, a whole number: several manoeuvres in one file
An NMEA 0183 log instead (first line starting with $): HDT for the heading, RSA for the rudder,
ROT for the rate, VTG/RMC for the speed, each sample at the time of the latest RMC or ZDA.
The model is simulated with the measured rudder and fitted to heading (and rate); a rudder
offset (weather helm) and each run's initial heading and rate are fitted too. See the theory
page 'Identifying a ship from sea trials; ship files; NMEA' (docs/theory/identification.md).""",
    "ship": """examples:
  lubberline ship show mariner
  lubberline ship export mariner > my_ship.toml     # edit it, then:
  lubberline ship show my_ship.toml
  lubberline tune my_ship.toml

A ship file holds one plant.Ship: name, length_m, speed_m_s, notes, and the tables
[steering] (model and its parameters), [gear] and [motions]; units in the key names, angles
in degrees. Unknown keys are refused.""",
    "study": """examples:
  lubberline study
  lubberline study --courses 12 --csv study.csv --plot study.png
  lubberline study mariner --sea rough --modes gimballed,calibrated --episodes 8 --workers 2 --json

For each ordered course and heading mode the ship sails --episodes episodes on the course
through the sea, steered by its analytically tuned PD autopilot (or --kp/--td); a perfect
compass sails the same seeds. Per (mode, course): the steady true course error against the
deviation at the heading steered, RMS error, rudder and rudder rate, J and its increase over
the perfect compass, the heeling-error amplitude at the roll period, and whether the heading
meets IMO MSC.116(73) (static error <= 1.0 deg, dynamic <= 1.5 deg). The calibrated mode
removes the magnetism estimated from a simulated swing.""",
}


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of the ``lubberline`` command."""
    from ..control.cost import DEFAULT_WEIGHT

    parser = _Parser(
        prog="lubberline",
        description=(
            "Simulate a ship steered by a PD autopilot that reads a deviating, heeling "
            "three-axis electronic compass. Start with 'lubberline demo'."
        ),
        epilog=("Run 'lubberline COMMAND --help' for a command's options and examples. Angles in degrees. "
                "Documentation (theory, guides, API): docs/ in the source tree, as docs/theory/NAME.md; "
                "built with 'sphinx-build -b html docs docs/_build/html', at "
                "docs/_build/html/theory/NAME.html."),
    )
    parser.add_argument("--version", action="version", version="%(prog)s 0.1.0")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser("demo", help="the built-in demonstration (no arguments needed)",
                       description="The main job on a built-in default: tune, simulate and report.",
                       epilog=_EPILOGS["demo"], formatter_class=_FORMATTER)
    p.add_argument("--plot", type=_png, default=Path(DEMO_FIGURE), metavar="FILE",
                   help=f"figure file (default {DEMO_FIGURE})")
    p.add_argument("--no-plot", action="store_true", help="write no figure")
    p.add_argument("--episodes", type=_count(1, 4096), default=16,
                   help="number of simulated seeds (default 16)")
    p.add_argument("--seed", type=_count(0, 2**31 - 1), default=2026, help="first seed (default 2026)")
    p.add_argument("--duration-s", type=_positive, default=900.0, metavar="S",
                   help="simulated time per seed (default 900 s)")
    p.add_argument("--weight", type=_nonnegative, default=DEFAULT_WEIGHT,
                   help="rudder weight lambda (default 0.1)")
    p.add_argument("--latitude", type=_finite, metavar="DEG",
                   help="another place than Southampton, deg north")
    p.add_argument("--longitude", type=_finite, metavar="DEG", help="with --latitude, deg east")
    p.add_argument("--date", type=_date, metavar="DATE",
                   help="date YYYY-MM-DD (default today; beyond WMM2025's validity the field is "
                        "extrapolated)")
    p.add_argument("--allow-outside-wmm", action="store_true",
                   help="extrapolate WMM2025 to a --date outside its validity (2025-2030)")
    p.add_argument("--allow-blackout", action="store_true",
                   help="sail where the horizontal field is below 2 uT (the WMM's blackout zone) anyway")
    p.add_argument("--ship", type=_ship_spec, default="mariner", metavar="SHIP",
                   help="another ship: a preset name or a ship file (TOML; default mariner)")
    _add_autopilot(p)
    _add_common(p)
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("tune", help="optimal PD gains of a ship", description="Tune the PD autopilot of a "
                       "preset ship: minimise J = int (e^2 + lambda delta^2) dt for a course change.",
                       epilog=_EPILOGS["tune"], formatter_class=_FORMATTER)
    p.add_argument("ship", type=_ship_spec, metavar="SHIP", help="ship preset name (e.g. mariner) or "
                                                                 "ship file (TOML)")
    p.add_argument("--weight", type=_nonnegative, default=DEFAULT_WEIGHT,
                   help="rudder weight lambda (default 0.1)")
    p.add_argument("--step-deg", type=_finite, default=10.0, metavar="DEG",
                   help="course change (default 10 deg)")
    p.add_argument("--method", choices=("analytic", "simulation"), default="analytic",
                   help="analytic (linear loop, default) or simulation (co-simulation)")
    p.add_argument("--episodes", type=_count(1, 100000), default=8,
                   help="simulation: episodes per candidate (default 8)")
    p.add_argument("--seed", type=_count(0, 2**31 - 1), default=0, help="simulation: first seed (default 0)")
    p.add_argument("--duration-s", type=_positive, default=600.0, metavar="S",
                   help="simulation: episode length (default 600 s)")
    p.add_argument("--plot", type=_png, metavar="FILE", help="write the J contour and the Bode plot (PNG)")
    g = p.add_argument_group("seaway", "With --sea the gains are tuned for that sea (the linear loop sampled "
                             "at --dt-s, with its wave filter), and the seaway cost is measured on "
                             "--episodes episodes of --duration-s of course keeping.")
    _add_sea(g, None, "named sea state to tune for (default: none, the calm course change)")
    g.add_argument("--course-deg", type=_finite, default=30.0, metavar="DEG",
                   help="the course kept, deg true (default 30: the waves from 120 deg off the bow)")
    g.add_argument("--objective", choices=("course-change", "seaway", "both"), default="both",
                   help="minimise the course change's J, the seaway cost, or J + T_k x seaway cost "
                        "(default both)")
    g.add_argument("--keeping-time-s", type=_positive, default=600.0, metavar="S",
                   help="T_k of --objective both: course keeping per course change (default 600 s)")
    g.add_argument("--dt-s", type=_positive, default=1.0, metavar="S", help="control period (default 1 s)")
    _add_autopilot(p)
    _add_common(p)
    p.set_defaults(func=cmd_tune)

    p = sub.add_parser("simulate", help="one course change on the co-simulation",
                       description="Steer a preset ship through a course change on the co-simulation and "
                                   "summarise it.", epilog=_EPILOGS["simulate"], formatter_class=_FORMATTER)
    p.add_argument("ship", type=_ship_spec, metavar="SHIP", help="ship preset name (e.g. mariner) or "
                                                                 "ship file (TOML)")
    p.add_argument("--course-change-deg", type=_finite, default=60.0, metavar="DEG",
                   help="ordered course change, + to starboard (default 60)")
    p.add_argument("--initial-heading-deg", type=_finite, default=0.0, metavar="DEG",
                   help="initial true heading (default 0)")
    p.add_argument("--duration-s", type=_positive, default=900.0, metavar="S",
                   help="simulated time (default 900)")
    p.add_argument("--settle-s", type=_nonnegative, metavar="S",
                   help="course-keeping figures from this time on (default half the duration)")
    p.add_argument("--weight", type=_nonnegative, default=DEFAULT_WEIGHT,
                   help="rudder weight lambda (default 0.1)")
    p.add_argument("--kp", type=_positive, help="gain Kp (default: the analytic optimum)")
    p.add_argument("--td", type=_nonnegative, metavar="S", help="derivative time Td, s (with --kp)")
    p.add_argument("--plot", type=_png, metavar="FILE",
                   help="write course, course error and rudder vs time (PNG)")
    p.add_argument("--nmea", metavar="FILE",
                   help="write the voyage as NMEA 0183 (RMC, HDT, HDG, ROT, RSA each control step)")
    _add_sim(p)
    _add_autopilot(p)
    _add_field(p, default_note="Default: WMM2025 at Southampton today.")
    _add_common(p)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("deviation", help="analyse a deviation table (CSV) or an NMEA log",
                       description="Fourier coefficients A, B, C, ... of a deviation table and the residual "
                                   "after each.", epilog=_EPILOGS["deviation"], formatter_class=_FORMATTER)
    p.add_argument("csv", metavar="CSV|NMEA", help="the table or an NMEA 0183 log (HDG/HDM and HDT), "
                                                   "'-' for stdin")
    p.add_argument("--max-age-s", type=_nonnegative, default=1.0, metavar="S",
                   help="NMEA: largest age of the HDT paired with a compass sentence (default 1 s)")
    p.add_argument("--harmonics", type=_count(0, 16), default=2,
                   help="harmonic pairs to fit (default 2: A..E; 4: A..I)")
    p.add_argument("--plot", type=_png, metavar="FILE",
                   help="write the deviation curve and its harmonics (PNG)")
    _add_common(p)
    p.set_defaults(func=cmd_deviation)

    p = sub.add_parser("swing", help="estimate Poisson's parameters from a swing (CSV)",
                       description="Poisson's parameters of the ship's magnetism and their standard errors "
                                   "from magnetometer readings with known heading and attitude.",
                       epilog=_EPILOGS["swing"], formatter_class=_FORMATTER)
    p.add_argument("csv", metavar="CSV", help="the readings, '-' for stdin")
    p.add_argument("--lumped", action="store_true",
                   help="accept a level swing at one place and fit the lumped model")
    _add_field(p, default_note="Required.")
    _add_common(p)
    p.set_defaults(func=cmd_swing)

    p = sub.add_parser("study", help="the deviation-impact study",
                       description="What deviation and heeling error do to the steering, over ordered "
                                   "courses and heading modes.", epilog=_EPILOGS["study"],
                       formatter_class=_FORMATTER)
    p.add_argument("ship", type=_ship_spec, nargs="?", default="mariner", metavar="SHIP",
                   help="ship preset name or ship file (TOML; default mariner)")
    p.add_argument("--courses", type=_count(1, 360), metavar="N",
                   help="N ordered courses equally spaced from 000 (default 8: every 45 deg)")
    p.add_argument("--courses-deg", type=_degree_list, metavar="LIST",
                   help="ordered courses, e.g. 0,90,180,270")
    p.add_argument("--modes", type=_mode_list, metavar="LIST",
                   default=["gimballed", "strapdown", "tilt-compensated", "calibrated"],
                   help="heading modes, comma-separated (default all four: "
                        "gimballed,strapdown,tilt-compensated,calibrated)")
    p.add_argument("--episodes", type=_count(1, 100000), default=4,
                   help="episodes per course and mode (default 4)")
    p.add_argument("--duration-s", type=_positive, default=900.0, metavar="S",
                   help="episode length (default 900 s; the second half is the steady state)")
    p.add_argument("--weight", type=_nonnegative, default=DEFAULT_WEIGHT,
                   help="rudder weight lambda (default 0.1)")
    p.add_argument("--kp", type=_positive, help="gain Kp (default: the analytic optimum)")
    p.add_argument("--td", type=_nonnegative, metavar="S", help="derivative time Td, s (with --kp)")
    p.add_argument("--workers", type=_count(1, 256), default=1,
                   help="processes to spread the batches over (default 1: this process)")
    p.add_argument("--batch-size", type=_count(1, 1 << 20), default=2048,
                   help="largest number of ships stepped together (default 2048)")
    p.add_argument("--csv", metavar="FILE", help="write the result table as CSV (angles in deg)")
    p.add_argument("--plot", type=_png, metavar="FILE",
                   help="write course error against ordered course (PNG)")
    _add_sim(p, heading_mode=False)
    _add_autopilot(p)
    _add_field(p, default_note="Default: WMM2025 at Southampton today.")
    _add_common(p)
    p.set_defaults(func=cmd_study)
    _add_own_ship_commands(sub)
    return parser


def _pole_warning() -> type[Warning]:
    from compass import MagneticPoleWarning

    return MagneticPoleWarning


def main(argv: Sequence[str] | None = None, stdout: io.TextIOBase | None = None) -> int:
    """Run the command line; return the process exit status (0 done, 2 a user's mistake).

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default ``sys.argv[1:]``).
    stdout : text stream, optional
        Where results go (default sys.stdout); errors always go to sys.stderr.
    """
    out = sys.stdout if stdout is None else stdout
    debug = os.environ.get("LUBBERLINE_DEBUG", "") not in ("", "0")
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # --help and --version
            return int(exc.code or 0) if not isinstance(exc.code, str) else EXIT_USER_ERROR
        if args.command is None:  # a command is required: the help, as for any usage error
            parser.print_help(sys.stderr)
            return EXIT_USER_ERROR
        with warnings.catch_warnings():
            # The commands print their own one-line warning where the compass is near a magnetic pole.
            warnings.filterwarnings("ignore", category=_pole_warning())
            return args.func(args, out)
    except UserError as exc:
        if debug:
            raise
        sys.stderr.write(f"lubberline: error: {exc}\n")
        return EXIT_USER_ERROR
    except (ValueError, TypeError, OSError, RuntimeError) as exc:
        # The library validates every argument and names it in a ValueError/TypeError (and a failed
        # tuning is a TuningError, a RuntimeError); at this edge such an error comes from what the
        # user asked for.
        if debug:
            raise
        msg = " ".join(str(exc).split())
        sys.stderr.write(f"lubberline: error: {msg}\n")
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        sys.stderr.write("lubberline: interrupted\n")
        return 130


if __name__ == "__main__":
    sys.exit(main())
