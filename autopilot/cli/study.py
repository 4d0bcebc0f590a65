"""``lubberline study``: the deviation-impact study over ordered courses and heading modes.
"""

from __future__ import annotations

import argparse
import io
import math
import sys
from typing import Any

import numpy as np

from ..simulation import demo
from .common import (
    EXIT_OK,
    OUTPUT_NOTE,
    STUDY_EPISODES,
    UserError,
    _add_alarms,
    _add_autopilot,
    _add_common,
    _add_field,
    _add_runs,
    _add_sim,
    _add_weight,
    _alarm_settings,
    _check_steps,
    _controller,
    _count,
    _deg,
    _emit,
    _field,
    _finite,
    _nonnegative,
    _outputs,
    _png,
    _positive,
    _progress,
    _save_figure,
    _sea_state,
    _ship,
    _ship_spec,
    _steering_field,
    _wave_filter_kind,
)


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
    """The study table's rows with angles in degrees and units in the names, as its CSV has them."""
    return table.to_edge_rows()


_STUDY_TEXT_COLUMNS = (
    ("mode", "mode", "", "{}"), ("course", "course", "deg", "{:03.0f}"),
    ("deviation", "deviation", "deg", "{:+.2f}"), ("steady_error", "steady err", "deg", "{:+.2f}"),
    ("rms_error", "RMS err", "deg", "{:.2f}"), ("rudder_rms", "rudder RMS", "deg", "{:.2f}"),
    ("cost", "J", "rad^2 s", "{:.3g}"), ("cost_increase", "J - J perfect", "rad^2 s", "{:+.3g}"),
    ("heeling_amplitude", "heeling ampl", "deg", "{:.2f}"),
    ("static_heading_error", "static", "deg", "{:+.2f}"),
    ("dynamic_heading_error", "dynamic", "deg", "{:.2f}"), ("imo", "IMO", "", "{}"),
    ("rudder_from_compass", "rudder from compass", "deg", "{:.2f}"),
    ("off_heading_alarm", "off-heading alarm", "s", "{:.0f}"),
    ("heading_monitor_alarm", "monitor alarm", "s", "{:.0f}"),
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


def run(args: argparse.Namespace, out: io.TextIOBase) -> int:
    """``lubberline study``."""
    try:
        from ..simulation import studies
    except ImportError:
        raise UserError("the deviation-impact study (autopilot.simulation.studies) is not available in this "
                        "installation") from None
    from concurrent.futures import ProcessPoolExecutor

    piped = _outputs(args, {"--csv": args.csv, "--plot": args.plot}, {"SHIP": args.ship},
                     to_stdout=("--csv",))
    _check_steps(args.duration_s, args.dt_s)
    ship = _ship(args.ship)
    courses = _courses(args)
    field = _field(args, default_position=demo.DEMO_PORT[1:])
    _steering_field(field, args)
    controller, _ = _controller(args, ship, math.radians(10.0))
    sea = _sea_state(args)
    kind = _wave_filter_kind(args, sea)
    executor = ProcessPoolExecutor(args.workers) if args.workers > 1 else None
    progress = _progress(args, 1, "deviation-impact study")
    try:
        table = studies.deviation_impact(
            ship, controller, courses=[math.radians(c) for c in courses], modes=args.modes,
            deviation_card=args.deviation_card, field=field, sea_state=sea,
            episodes=args.episodes, seed=args.seed, duration=args.duration_s, dt=args.dt_s,
            weight=args.weight, batch_size=args.batch_size, executor=executor, progress=progress,
            wave_filter=None if kind == "none" else kind, alarms=_alarm_settings(args),
            env_kwargs={"wave_components": args.wave_components,
                        "allow_blackout": args.allow_blackout})
    finally:
        progress.close()
        if executor is not None:
            executor.shutdown()
    lines = [table.metadata.get("title", "Deviation impact"), _study_text(table), ""]
    per_mode: dict[str, Any] = {}
    for mode in args.modes:
        figures = table.mode_summary(mode)
        per_mode[mode] = m = {
            "max_abs_steady_error_deg": _deg(figures["max_abs_steady_error"]),
            "max_abs_steady_error_minus_deviation_deg": _deg(figures["max_abs_steady_error_minus_deviation"]),
            "mean_cost_increase": figures["mean_cost_increase"],
            "imo_pass": figures["imo_pass"], "courses": figures["courses"],
            "rudder_from_compass_deg": _deg(figures["rudder_from_compass"]),
            "heeling_to_rudder": figures["heeling_to_rudder"],
        }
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
            table.to_csv(out if piped else args.csv)
        except OSError as exc:
            raise UserError(f"cannot write --csv {args.csv!r}: {exc.strerror or exc} (the old file, if any, "
                            "is unchanged)") from None
        data["csv"] = args.csv
        lines.append(f"table: {'standard output' if piped else args.csv}")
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
    # with the table on stdout the summary goes to stderr, so that a pipe gets the CSV alone
    _emit(args, "\n".join(lines), data, sys.stderr if piped else out)
    return EXIT_OK


DESCRIPTION = "What deviation and heeling error do to the steering, over ordered courses and heading modes."
"""The subcommand's description in its --help."""

EPILOG = """examples:
  lubberline study
  lubberline study --courses 12 --csv study.csv --plot study.png
  lubberline study mariner --sea rough --modes gimballed,calibrated --episodes 8 --workers 2 --json

For each ordered course and heading mode the ship sails --episodes episodes on the course
through the sea, steered by its analytically tuned PD autopilot (or --kp/--td); a perfect
compass sails the same seeds. Per (mode, course): the steady true course error against the
deviation at the heading steered, RMS error, rudder and rudder rate, J and its increase over
the perfect compass, the heeling-error amplitude at the roll period, and whether the heading
meets IMO MSC.116(73) (static error <= 1.0 deg, dynamic <= 1.5 deg), and the seconds per
episode the off-heading alarm and the heading monitor are raised after the first half of it
(--off-heading-deg, --heading-monitor-deg). The calibrated mode
removes the magnetism estimated from a simulated swing. --episodes counts per course and mode
(default 4, where demo and tune average 8: 8 courses x 4 modes x 4 episodes already make 128
runs); --csv - writes the table on standard output (the summary then goes to stderr).
""" + OUTPUT_NOTE
"""The subcommand's examples in its --help."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``lubberline study``."""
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
    p.add_argument("--episodes", type=_count(1, 100000), default=STUDY_EPISODES,
                   help=f"episodes per course and mode (default {STUDY_EPISODES}; the scatter needs at least "
                        "2)")
    _add_runs(p, episodes=None, seed=False)
    _add_weight(p)
    p.add_argument("--kp", type=_positive, help="gain Kp (default: the analytic optimum)")
    p.add_argument("--td", type=_nonnegative, metavar="S", help="derivative time Td, s (with --kp)")
    p.add_argument("--workers", type=_count(1, 256), default=1,
                   help="processes to spread the batches over (default 1: this process)")
    p.add_argument("--batch-size", type=_count(1, 1 << 20), default=2048,
                   help="largest number of ships stepped together (default 2048)")
    p.add_argument("--csv", metavar="FILE",
                   help="write the result table as CSV (angles in deg; '-' for standard output)")
    p.add_argument("--plot", type=_png, metavar="FILE",
                   help="write course error against ordered course (PNG)")
    _add_sim(p, heading_mode=False)
    _add_alarms(p)
    _add_autopilot(p)
    _add_field(p, default_note="Default: WMM2025 at Southampton today.")
    _add_common(p, progress=True)
