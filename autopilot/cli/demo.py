"""``lubberline demo``: the built-in demonstration.
"""

from __future__ import annotations

import argparse
import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from compass.heeling import predicted_heeling_error
from envs.evaluation import mean_half_width
from plant.sea_states import named_sea_state

from ..simulation import demo
from ..simulation.recording import WAVE_COMPONENTS, progress_units, record_course_change, steady_course_error
from . import common
from .common import (
    _MICRO,
    EXIT_OK,
    OUTPUT_NOTE,
    UserError,
    _add_autopilot,
    _add_common,
    _add_runs,
    _add_weight,
    _autopilot,
    _bounded,
    _check_steps,
    _course_plot,
    _date,
    _deg,
    _emit,
    _filter_line,
    _linear_ship,
    _outputs,
    _pd_options,
    _png,
    _progress,
    _save_figure,
    _ship,
    _ship_spec,
    _steering_field,
    _wmm,
    plus_minus,
)
from .turns import add_turn_arguments, following, turn_data, turn_figures, turn_line, turn_reference

DEMO_FIGURE = "lubberline-demo.png"
"""Default file name of the demo's figure (in the current directory)."""

DEMO_SHIP = "mariner"
"""The demo's ship when SHIP is not given."""


def run(args: argparse.Namespace, out: io.TextIOBase) -> int:
    """``lubberline demo``."""
    import compass
    import envs
    import plant

    from ..control import tuning

    if args.ship_option is not None:  # the old --ship SHIP
        if args.ship is not None:
            raise UserError(f"give SHIP once: positional {args.ship!r} and --ship {args.ship_option!r}")
        args.ship = args.ship_option
    args.ship = args.ship or DEMO_SHIP
    if args.no_plot and args.plot is not None:
        raise UserError("--plot and --no-plot contradict each other: give one")
    plot = None if args.no_plot else (args.plot or Path(DEMO_FIGURE))
    _outputs(args, {"--plot": plot}, {"SHIP": args.ship})
    _check_steps(args.duration_s, demo.DEMO_DT, args.episodes)
    ship = _ship(args.ship)
    linear, _ = _linear_ship(ship)
    label = ("the Mariner (Chislett & Stroem-Tejsen 1965)" if args.ship == "mariner"
             else f"{ship.name or args.ship} ({args.ship})")
    title = "Mariner" if args.ship == "mariner" else (ship.name or args.ship)
    change, initial = demo.DEMO_COURSE_CHANGE, 0.0
    # the demo's angles in degrees as they are set (60, 150), not as radians converted back
    change_deg, waves_deg = (round(math.degrees(a), 9) for a in (change, demo.DEMO_WAVES_FROM))
    lat, lon = demo.DEMO_PORT[1:] if args.latitude is None else (args.latitude, args.longitude)
    if (args.latitude is None) != (args.longitude is None):
        raise UserError("--latitude and --longitude must be given together")
    place = demo.DEMO_PORT[0] if args.latitude is None else f"{lat:g} N, {lon:g} E"
    when = common.today() if args.date is None else args.date
    field = _wmm(lat, lon, args.date, args.allow_outside_wmm)
    _steering_field(field, args)
    sea = named_sea_state(demo.DEMO_SEA, demo.DEMO_WAVES_FROM)
    result = tuning.tune(linear, weight=args.weight, step=change, **_pd_options(args))
    turn = turn_reference(args, ship, demo.DEMO_TURN_RATE_DEG_MIN)
    kw = {"ship": ship, "field": field, "deviation_card": envs.DEFAULT_DEVIATION_CARD, "sea_state": sea,
          "dt": demo.DEMO_DT, "episode_duration": args.duration_s, "weight": args.weight,
          "scenario": envs.Scenario.fixed(initial, change), "wave_components": WAVE_COMPONENTS,
          "allow_blackout": args.allow_blackout, **({} if turn is None else {"turn": turn})}
    controller, filter_info = _autopilot(args, result.controller, kw, initial + change)
    controller = following(controller, turn, ship)
    progress = _progress(args, 2 * progress_units(round(args.duration_s)), "demo: simulating")
    try:
        run = record_course_change(controller, args.episodes, args.seed, kw, progress)
        # The same course change in calm water with a perfect compass: what the gear limits alone do.
        calm = record_course_change(controller, 1, args.seed,
                                 {**kw, "sea_state": plant.SeaState.calm(), "deviation_card": None,
                                  "magnetism": compass.ShipMagnetism.none(),
                                  "magnetometer": compass.Magnetometer.perfect(),
                                  "inclinometer": compass.Inclinometer(), "gyro": envs.RateGyro.perfect()},
                                 progress)
    finally:
        progress.close()
    settle = 0.5 * args.duration_s
    keep = run.time >= settle
    j_mean, j_ci = mean_half_width(run.cost)
    predicted = steady_course_error(run.config, initial + change)
    e_steady = run.info["true_error"][:, keep]
    steady_mean, steady_ci = mean_half_width(np.mean(e_steady, axis=1))
    co = run.config.magnetism.coefficients(run.config.field)
    heel = run.info["heeling_error"][:, keep]
    heel_rms = float(np.sqrt(np.mean(heel**2)))
    roll_rms = float(np.sqrt(np.mean(run.info["roll"][:, keep] ** 2)))
    pitch = run.info["pitch"][:, keep]
    z = initial + change - field.declination
    heel_pred = predicted_heeling_error(co, run.info["roll"][:, keep], pitch, z)
    heel_pred_rms = float(np.sqrt(np.mean(heel_pred**2)))
    s = result.step_response
    turned = turn_figures(run, 0, predicted)
    lines = [
        f"lubberline demo: {label} changes course 000 -> {change_deg:03.0f} deg off "
        f"{place} on {when}",
        f"  earth's field (WMM2025): H = {field.horizontal / _MICRO:.2f} uT, "
        f"Z = {field.vertical / _MICRO:.2f} uT, "
        f"dip {_deg(field.inclination):.1f} deg, variation {_deg(field.declination):+.2f} deg",
        "  compass: tilt-compensated, deviation card "
        + ", ".join(f"{k} {envs.DEFAULT_DEVIATION_CARD[k]:g}" for k in "ABCDE")
        + f" deg, heeling coefficient J {co.J:.2f}",
        f"  sea: {demo.DEMO_SEA}, Hs {sea.significant_height:g} m, Tp {sea.peak_period:g} s, "
        f"waves from {waves_deg:g} deg "
        f"(on the starboard beam of the new course)",
        "",
        f"  PD autopilot, analytic optimum for lambda = {args.weight:g}:  Kp = {result.gain:.3f}   "
        f"Td = {result.derivative_time:.2f} s",
        _filter_line(filter_info),
        turn_line(turn, turned) + f" (seed {args.seed})",
        f"    phase margin {result.analysis.phase_margin_deg:.1f} deg, "
        f"Mr {result.analysis.resonance_peak:.3f}"
        + (f"; the linear {change_deg:g} deg step: overshoot {100 * s.overshoot:.1f} %, would need "
           f"{_deg(s.peak_rudder):.0f} deg of rudder (gear limit {_deg(ship.gear.rudder_limit):.0f} deg)"
           if s is not None else ""),
        f"  J analytic (linear loop, no limits, perfect compass):  {result.cost.total:.2f} rad^2 s",
        f"  J simulated, calm sea and perfect compass (gear limits): {calm.cost[0]:.2f} rad^2 s",
        f"  J simulated, {demo.DEMO_SEA} sea and this compass "
        f"({args.duration_s:g} s, {args.episodes} seeds): "
        f"{j_mean:.2f} +- {plus_minus(j_ci, '.2f')} rad^2 s (95 %)",
        *(["    (the simulated J of a turn is that of the error to its reference; the analytic J a step's)"]
          if turn is not None else []),
        "",
        f"  steady true course error the deviation causes: {_deg(predicted):+.2f} deg predicted "
        f"(the deviation at the ordered course),",
        f"    {_deg(steady_mean):+.2f} +- {plus_minus(_deg(steady_ci), '.2f')} deg simulated "
        f"(mean after {settle:g} s)",
        f"  heeling error: RMS {_deg(heel_rms):.2f} deg "
        f"(amplitude ~ {_deg(math.sqrt(2) * heel_rms):.2f} deg) at roll RMS {_deg(roll_rms):.2f} deg;",
        f"    J phi cos z - I theta sin z (docs/theory/heeling-error.md) predicts RMS "
        f"{_deg(heel_pred_rms):.2f} deg",
    ]
    data: dict[str, Any] = {
        "ship": args.ship, "place": place, "latitude_deg": lat, "longitude_deg": lon, "date": str(when),
        "field": {"horizontal_uT": field.horizontal / _MICRO, "vertical_uT": field.vertical / _MICRO,
                  "dip_deg": _deg(field.inclination), "declination_deg": _deg(field.declination)},
        "deviation_card": envs.DEFAULT_DEVIATION_CARD, "heeling_coefficient_J": co.J,
        "course_change_deg": change_deg, "initial_heading_deg": initial, "weight": args.weight,
        "sea": {"significant_height_m": sea.significant_height, "peak_period_s": sea.peak_period,
                "from_deg": waves_deg},
        "gain": result.gain, "derivative_time_s": result.derivative_time, **filter_info,
        "phase_margin_deg": result.analysis.phase_margin_deg,
        "J_analytic": result.cost.total, "J_simulated_calm_perfect_compass": float(calm.cost[0]),
        "J_simulated": j_mean, "J_simulated_ci95": j_ci, "J_simulated_per_seed": run.cost,
        "episodes": args.episodes, "seed": args.seed, "duration_s": args.duration_s,
        "steady_error_predicted_deg": _deg(predicted), "steady_error_simulated_deg": _deg(steady_mean),
        "steady_error_simulated_ci95_deg": _deg(steady_ci),
        "heeling_error_rms_deg": _deg(heel_rms), "heeling_error_amplitude_deg": _deg(math.sqrt(2) * heel_rms),
        "heeling_error_predicted_rms_deg": _deg(heel_pred_rms), "roll_rms_deg": _deg(roll_rms),
        **turned, **turn_data(turn),
    }
    if plot is not None:
        data["plot"] = _save_figure(
            _course_plot(run, 0, f"{title}, 000 -> {change_deg:03.0f} deg off {place}, {demo.DEMO_SEA} sea, "
                         "deviating heeling compass", predicted), plot)
        lines.append(f"\n  figure: {data['plot']}")
    else:
        data["plot"] = None
    _emit(args, "\n".join(lines), data, out)
    return EXIT_OK


DESCRIPTION = ("The main job on built-in defaults: tune the PD autopilot of a ship (the Mariner), sail it "
               "through a 60 deg course change in a moderate sea on a deviating, heeling compass, and report "
               "the gains, J, the steady course error and the heeling error, with a figure.")
"""The subcommand's description in its --help."""

EPILOG = """examples:
  lubberline demo
  lubberline demo --plot mariner.png --episodes 32
  lubberline demo tanker --no-plot
  lubberline demo --latitude 53.54 --longitude 9.97 --date 2027-06-01 --json
  lubberline demo --no-turn

The demo sails the Mariner (plant preset "mariner") with the PD autopilot tuned analytically
for a 60 deg course change (000 -> 060 deg), turning at 30 deg/min (--turn-rate-deg-min, or
--turn-radius-m; --no-turn orders the new course at once), off Southampton (50.90 N, 1.40 W)
on today's date (WMM2025 field), in a moderate sea (Hs 2.5 m, Tp 8 s, waves from 150 deg),
reading a tilt-compensated compass with the deviation card A 0.5, B 3, C -2, D 1.5, E 0.5 deg and a
heeling coefficient J = 1. SHIP is positional, as in every command (--ship SHIP is its old
spelling). A --date outside WMM2025's validity (2025-2030) is refused unless
--allow-outside-wmm; today beyond it is extrapolated with a warning.
""" + OUTPUT_NOTE
"""The subcommand's examples in its --help."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``lubberline demo``."""
    p.add_argument("ship", type=_ship_spec, nargs="?", default=None, metavar="SHIP",
                   help=f"a preset name or a ship file (TOML; default {DEMO_SHIP})")
    p.add_argument("--plot", type=_png, metavar="FILE",
                   help=f"figure file (default {DEMO_FIGURE}; an existing file is replaced)")
    p.add_argument("--no-plot", action="store_true", help="write no figure")
    _add_runs(p)
    _add_weight(p)
    p.add_argument("--latitude", type=_bounded(-90.0, 90.0, "deg"), metavar="DEG",
                   help="another place than Southampton, deg north")
    p.add_argument("--longitude", type=_bounded(-180.0, 360.0, "deg"), metavar="DEG",
                   help="with --latitude, deg east")
    p.add_argument("--date", type=_date, metavar="DATE",
                   help="date YYYY-MM-DD or decimal year (default today; outside WMM2025's validity, "
                        "2025-2030, refused unless --allow-outside-wmm)")
    p.add_argument("--allow-outside-wmm", action="store_true",
                   help="extrapolate WMM2025 to a --date outside its validity (2025-2030)")
    p.add_argument("--allow-blackout", action="store_true",
                   help="sail where the horizontal field is below 2 uT (the WMM's blackout zone) anyway")
    p.add_argument("--ship", dest="ship_option", type=_ship_spec, metavar="SHIP",
                   help=argparse.SUPPRESS)  # the old spelling of the positional SHIP, kept
    _add_autopilot(p)
    add_turn_arguments(p, step_option=True, default_note=f"default: {demo.DEMO_TURN_RATE_DEG_MIN:g} deg/min")
    _add_common(p, progress=True)
