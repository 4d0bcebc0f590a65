"""``lubberline simulate``: one course change on the co-simulation.
"""

from __future__ import annotations

import argparse
import io
import math
import sys
from typing import Any

from ..simulation import demo
from ..simulation.recording import Recording, progress_units, record_course_change, steady_course_error
from . import route
from .common import (
    EXIT_OK,
    OUTPUT_NOTE,
    STDOUT,
    UserError,
    _add_alarms,
    _add_autopilot,
    _add_common,
    _add_field,
    _add_runs,
    _add_sim,
    _add_weight,
    _alarm_settings,
    _autopilot,
    _check_steps,
    _controller,
    _course_plot,
    _deg,
    _emit,
    _env_keywords,
    _field,
    _filter_line,
    _finite,
    _nmea_start,
    _nonnegative,
    _outputs,
    _png,
    _positive,
    _progress,
    _save_figure,
    _ship,
    _ship_spec,
    _steering_field,
)
from .turns import (
    add_set_course_log_argument,
    add_turn_arguments,
    following,
    logged_set_course,
    turn_data,
    turn_figures,
    turn_line,
    turn_reference,
)


def run(args: argparse.Namespace, out: io.TextIOBase) -> int:
    """``lubberline simulate``."""
    if args.route is not None:  # a route sailed (autopilot/cli/route.py)
        return route.run(args, out)
    piped = _outputs(args, {"--plot": args.plot, "--nmea": args.nmea}, {"SHIP": args.ship},
                     to_stdout=("--nmea",))
    ship = _ship(args.ship)
    change = math.radians(args.course_change_deg)
    if abs(args.course_change_deg) > 180.0:
        raise UserError(f"--course-change-deg must lie within +-180 deg, got {args.course_change_deg:g}")
    _check_steps(args.duration_s, args.dt_s)
    settle = args.settle_s if args.settle_s is not None else 0.5 * args.duration_s
    if not 0.0 <= settle < args.duration_s:
        raise UserError(f"--settle-s must lie in [0, --duration-s), got {settle:g}")
    field = _field(args, default_position=demo.DEMO_PORT[1:])
    _steering_field(field, args)
    step = change if change != 0.0 else math.radians(10.0)
    pd, tuned = _controller(args, ship, step)
    turn = turn_reference(args, ship)
    logged = logged_set_course(args)
    if logged is not None:  # the ship starts on the log's first set course; the log orders the rest
        args.initial_heading_deg, args.course_change_deg, change = math.degrees(logged[0]) % 360.0, 0.0, 0.0
    kw = _env_keywords(args, ship, field, math.radians(args.initial_heading_deg), change, args.duration_s)
    if logged is not None and logged[1]:
        kw["course_schedule"] = logged[1]
    if turn is not None:
        kw["turn"] = turn
    controller, filter_info = _autopilot(args, pd, kw, math.radians(args.initial_heading_deg) + change)
    controller = following(controller, turn, ship)
    progress = _progress(args, progress_units(round(args.duration_s / args.dt_s)), "simulating")
    try:
        run = record_course_change(controller, 1, args.seed, kw, progress)
    finally:
        progress.close()
    s = run.summary(0, settle)
    set_course = run.info.get("set_course", run.info["ordered_course"])  # (a turn starts on the heading)
    predicted = steady_course_error(run.config, float(set_course[0, -1]))  # the last set course
    turned = turn_figures(run, 0, predicted)
    kp, td = float(controller.gain), float(controller.derivative_time)
    sea = run.config.sea_state
    bridge = _alarms(args, run, settle)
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
        turn_line(turn, turned),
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
        f"  after {settle:g} s: off-heading alarm ({args.off_heading_deg:g} deg) raised "
        f"{bridge['off_heading_alarm_s']:g} s, heading monitor ({args.heading_monitor_deg:g} deg against a "
        f"gyro) {bridge['heading_monitor_alarm_s']:g} s",
    ]
    data: dict[str, Any] = {
        "ship": args.ship, "course_change_deg": args.course_change_deg,
        "initial_heading_deg": args.initial_heading_deg, "duration_s": args.duration_s,
        "heading_mode": args.heading_mode, "seed": args.seed,
        "sea": {"name": args.sea, "significant_height_m": sea.significant_height,
                "peak_period_s": sea.peak_period, "from_deg": args.waves_from_deg},
        "gain": kp, "derivative_time_s": td, **filter_info,
        "J_analytic": tuned.cost.total if tuned is not None and change else None,
        "steady_error_predicted_deg": _deg(predicted), "settle_s": settle, **s, **turned, **turn_data(turn),
        "off_heading_deg": args.off_heading_deg, "heading_monitor_deg": args.heading_monitor_deg,
        "off_heading_alarm_s": bridge["off_heading_alarm_s"],
        "heading_monitor_alarm_s": bridge["heading_monitor_alarm_s"],
    }
    if args.plot is not None:
        title = (f"{args.ship}: {args.course_change_deg:+g} deg course change, {args.sea} sea, "
                 f"{args.heading_mode} compass")
        data["plot"] = _save_figure(_course_plot(run, 0, title, predicted), args.plot)
        lines.append(f"figure: {data['plot']}")
    if args.nmea is not None:
        data["nmea"] = _write_nmea(args, run, field, ship, out)
        where = "standard output" if piped else data["nmea"]
        lines.append(f"NMEA 0183 log: {where} (RMC, HDT, HDG, ROT, RSA every {args.dt_s:g} s)")
    # with the log on stdout the summary goes to stderr, so that a pipe gets the log alone
    _emit(args, "\n".join(lines), data, sys.stderr if piped else out)
    return EXIT_OK


def _alarms(args: argparse.Namespace, run: Recording, settle: float) -> dict[str, float]:
    """The bridge's alarms on the run from ``settle`` s on (the turn left out, as an autopilot does)."""
    from ..simulation import alarms

    settings = _alarm_settings(args)
    return alarms.alarm_summary(
        {k: v[0] for k, v in run.info.items()}, run.config.rudder_limit, alarms.monitor_rng(args.seed),
        start_s=settle, off_heading_limit_rad=settings.off_heading_limit,
        off_heading_delay_s=settings.off_heading_delay, monitor_limit_rad=settings.monitor_limit,
        monitor_delay_s=settings.monitor_delay, gyro_noise_rad=settings.gyro_noise)


def _write_nmea(args: argparse.Namespace, run: Recording, field: Any, ship: Any, out: io.TextIOBase) -> str:
    """Write a simulated run as NMEA 0183 (``simulate --nmea``); the path written."""
    from ..io import nmea

    info = {k: v[0] for k, v in run.info.items()}
    start = _nmea_start(args)
    lat, lon = (args.latitude, args.longitude) if args.latitude is not None else demo.DEMO_PORT[1:]
    declination = field.declination
    try:
        target = out if args.nmea == STDOUT else args.nmea
        nmea.write_log(target, info["time"], info["true_heading"], info["compass_heading"] - declination,
                       info["deviation"], declination, run.rate[0], info["rudder"], start=start,
                       position=(lat, lon), speed=ship.speed)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    return args.nmea


DESCRIPTION = ("Steer a ship (a preset or a ship file) through a course change on the co-simulation and "
               "summarise it; optionally plot it and write it as an NMEA 0183 log.")
"""The subcommand's description in its --help."""

EPILOG = """examples:
  lubberline simulate mariner
  lubberline simulate mariner --course-change-deg 30 --sea rough --plot run.png
  lubberline simulate frigate-9 --kp 2 --td 10 --heading-mode strapdown --json
  lubberline simulate mariner --course-change-deg 30 --sea rough --wave-filter none
  lubberline simulate mariner --course-change-deg 90 --turn-rate-deg-min 30 --json
  lubberline simulate mariner --route examples/four_waypoints.gpx --current-knots 1 --mode heading

Headings are true, in degrees clockwise from north; the compass heading plotted is the
magnetic compass heading plus the variation, as the autopilot steers by it. In a sea the PD steers
behind the Kalman heading observer (--wave-filter kalman, designed for the ship, the sea, the
compass's noise and its heeling error on the new course); --wave-filter none is the plain PD.
--nmea - writes the log on standard output (the summary then goes to stderr).
""" + OUTPUT_NOTE
"""The subcommand's examples in its --help."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``lubberline simulate``."""
    p.add_argument("ship", type=_ship_spec, metavar="SHIP", help="ship preset name (e.g. mariner) or "
                                                                 "ship file (TOML)")
    p.add_argument("--course-change-deg", type=_finite, default=60.0, metavar="DEG",
                   help="ordered course change, + to starboard (default 60)")
    p.add_argument("--initial-heading-deg", type=_finite, default=0.0, metavar="DEG",
                   help="initial true heading (default 0)")
    p.add_argument("--settle-s", type=_nonnegative, metavar="S",
                   help="course-keeping figures from this time on (default half the duration)")
    _add_runs(p, episodes=None, seed=False)
    _add_weight(p)
    p.add_argument("--kp", type=_positive, help="gain Kp (default: the analytic optimum)")
    p.add_argument("--td", type=_nonnegative, metavar="S", help="derivative time Td, s (with --kp)")
    p.add_argument("--plot", type=_png, metavar="FILE",
                   help="write course, course error and rudder vs time (PNG; replaces an existing file)")
    p.add_argument("--nmea", metavar="FILE",
                   help="write the voyage as NMEA 0183 (RMC, HDT, HDG, ROT, RSA each control step; '-' for "
                        "standard output; replaces an existing file)")
    route.add_arguments(p)
    _add_sim(p)
    _add_alarms(p)
    _add_autopilot(p)
    add_turn_arguments(p)
    add_set_course_log_argument(p)
    _add_field(p, default_note="Default: WMM2025 at Southampton today.")
    _add_common(p, progress=True)
