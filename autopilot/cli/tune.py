"""``lubberline tune``: optimal PD gains of a ship, analytic, simulated or for a sea.
"""

from __future__ import annotations

import argparse
import io
import math
from typing import Any

import numpy as np

from ..simulation.recording import WAVE_COMPONENTS
from .common import (
    DEFAULT_DURATION_S,
    DEFAULT_EPISODES,
    DEFAULT_SEED,
    DT_HELP,
    EXIT_OK,
    OUTPUT_NOTE,
    WAVES_FROM_DEG,
    UserError,
    _add_autopilot,
    _add_common,
    _add_runs,
    _add_sea,
    _add_weight,
    _check_steps,
    _deg,
    _dt_s,
    _emit,
    _finite,
    _linear_ship,
    _outputs,
    _pd_options,
    _png,
    _positive,
    _progress,
    _save_figure,
    _sea_state,
    _ship,
    _ship_spec,
    _wave_filter_kind,
    plus_minus,
)


def run(args: argparse.Namespace, out: io.TextIOBase) -> int:
    """``lubberline tune``."""
    from ..simulation import tuning

    _outputs(args, {"--plot": args.plot}, {"SHIP": args.ship})
    step = math.radians(args.course_change_deg)
    if args.course_change_deg == 0.0 or abs(args.course_change_deg) > 180.0:
        raise UserError(f"--course-change-deg must be a non-zero course change within +-180 deg, got "
                        f"{args.course_change_deg:g}")
    seaway = args.sea is not None or args.wave_height_m is not None or args.peak_period_s is not None
    if seaway and args.method != "analytic":
        raise UserError("--sea tunes for the seaway on the linear loop (analytic); --method simulation "
                        "is the calm-water course change's tuning on the co-simulation: give one of them")
    _check_options(args, seaway)
    ship = _ship(args.ship)
    linearised = _linear_ship(ship)[1]  # a nonlinear characteristic: tune() linearises it and says so
    analytic = None
    extra: dict[str, Any] = {}
    if seaway:
        return _tune_seaway(args, ship, step, out)
    if args.method == "analytic":
        result = tuning.tune(ship, weight=args.weight, step=step, **_pd_options(args))
        text = result.summary()
    else:
        _load_simulated()
        if "simulation" not in tuning.methods():
            raise UserError("the simulated tuning (autopilot.simulation.simulated) is not available in this "
                            "installation")
        options: dict[str, Any] = {"episodes": args.episodes, "seed": args.seed,
                                   "env_kwargs": {"episode_duration": args.duration_s}, **_pd_options(args)}
        progress = _progress(args, 1, "tuning on the co-simulation")
        try:
            result = tuning.tune(ship, weight=args.weight, step=step, method="simulation", progress=progress,
                                 **options)
        finally:
            progress.close()
        analytic = result.analytic
        text = result.summary()
        extra = _simulated_data(result)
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


SIMULATION_OPTIONS = ("episodes", "seed", "duration_s")
"""The options (dests) of the simulations: --method simulation's, and the seaway cost's measurement."""

SEAWAY_OPTIONS = ("course_deg", "objective", "keeping_time_s", "dt_s", "waves_from_deg", "wave_components",
                  "wave_filter")
"""The options (dests) that only a tuning for a sea (--sea, --wave-height-m, --peak-period-s) uses."""

SEAWAY_DEFAULTS = {"course_deg": 30.0, "objective": "both", "keeping_time_s": 600.0, "dt_s": 1.0,
                   "waves_from_deg": WAVES_FROM_DEG, "wave_components": WAVE_COMPONENTS}
"""The defaults of :data:`SEAWAY_OPTIONS` (the options themselves default to None: not given)."""


def _flag(dest: str) -> str:
    return "--" + dest.replace("_", "-")


def _check_options(args: argparse.Namespace, seaway: bool) -> None:
    """Refuse an option the tuning asked for does not use (none is ignored silently); fill the defaults."""
    if not seaway:
        given = [_flag(d) for d in SEAWAY_OPTIONS if getattr(args, d) is not None]
        if given:
            verb = "applies" if len(given) == 1 else "apply"
            raise UserError(f"{', '.join(given)} {verb} to a tuning for a sea: give --sea (or "
                            "--wave-height-m, --peak-period-s) too")
        if args.method == "analytic":
            given = [_flag(d) for d in SIMULATION_OPTIONS if getattr(args, d) is not None]
            if given:
                verb = "sets" if len(given) == 1 else "set"
                raise UserError(f"{', '.join(given)} {verb} the simulations of --method simulation or of a "
                                "tuning for a sea (--sea); the analytic tuning of the course change "
                                "simulates nothing")
    for dest, default in {"episodes": DEFAULT_EPISODES, "seed": DEFAULT_SEED,
                          "duration_s": DEFAULT_DURATION_S, **SEAWAY_DEFAULTS}.items():
        if getattr(args, dest) is None:
            setattr(args, dest, default)
    if args.method == "simulation" and args.episodes < 2:
        raise UserError(f"--method simulation compares the candidates' J by its 95 % interval over the "
                        f"episodes: give --episodes >= 2, got {args.episodes}")
    dt = args.dt_s if seaway else 1.0
    _check_steps(args.duration_s, dt, args.episodes if seaway else 1)


def _tune_seaway(args: argparse.Namespace, ship: Any, step: float, out: io.TextIOBase) -> int:
    """``lubberline tune SHIP --sea ...``: the gains for the sea, the seaway cost predicted and simulated."""
    import compass
    import envs
    from envs.evaluation import mean_half_width

    from ..seaway.notch import NotchFilter
    from ..simulation import tuning
    from ..simulation.recording import SEAWAY_SETTLE, progress_units, record_course_change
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
    steps = round(args.duration_s / args.dt_s)
    progress = _progress(args, progress_units(steps), "measuring the seaway cost")
    try:
        run = record_course_change(result.autopilot, args.episodes, args.seed, kw, progress)
    finally:
        progress.close()
    keep = run.time > settle
    per_episode = (run.info["cost_error"][:, keep] + run.info["cost_rudder"][:, keep]).sum(axis=1) / (
        np.sum(keep) * args.dt_s)
    sim_mean, sim_half = mean_half_width(per_episode)
    limit = config.rudder_limit
    at_limit = float(np.mean(np.abs(run.info["rudder"][:, keep]) >= limit * (1 - 1e-3)))
    s = result.seaway
    deg = _deg
    text = result.summary() + "\n" + "\n".join([
        f"  seaway cost predicted {s.total:.4g} rad^2 (J per second: RMS course error "
        f"{deg(s.error_rms):.2f} deg, "
        f"rudder {deg(s.rudder_rms):.2f} deg, rudder rate {deg(s.rudder_rate_rms):.3f} deg/s)",
        f"  seaway cost simulated {sim_mean:.4g} +- {plus_minus(sim_half, '.2g')} rad^2 "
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


DESCRIPTION = ("Tune the PD autopilot of a ship (a preset or a ship file): minimise J = int (e^2 + lambda "
               "delta^2) dt for a course change, analytically, on the co-simulation, or for a sea.")
"""The subcommand's description in its --help."""

EPILOG = """examples:
  lubberline tune mariner
  lubberline tune mariner --weight 0.5 --course-change-deg 20 --plot tune.png
  lubberline tune tanker --json
  lubberline tune mariner --method simulation --episodes 16 --seed 1
  lubberline tune mariner --sea rough --json
  lubberline tune mariner --sea rough --course-deg 60 --objective seaway --wave-filter notch

J = integral (e^2 + lambda delta^2) dt of a course change (the theory page 'The PD autopilot
and its optimal tuning', docs/theory/autopilot.md). The analytic
method solves a Lyapunov equation on the linear loop (Nomoto + gear lag); a ship's nonlinear
steering characteristic (every preset's) is linearised about straight running. The simulation
method minimises J on the co-simulation (the characteristic, rudder limits, compass errors,
waves). With --sea the
gains are tuned for that sea on the sampled loop behind the wave filter (the Kalman heading
observer by default): --objective both minimises J + T_k x the seaway cost (E[e^2] + lambda
E[delta^2], rad^2, J per second of course keeping); the seaway cost is then measured on the
co-simulation (a compass without ship magnetism, as the linear loop assumes).
--episodes, --seed and --duration-s set the simulations (--method simulation, or --sea); the
options of the seaway group need --sea; an option that does not apply is refused.
--step-deg is the old name of --course-change-deg.
""" + OUTPUT_NOTE
"""The subcommand's examples in its --help."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``lubberline tune``."""
    p.add_argument("ship", type=_ship_spec, metavar="SHIP", help="ship preset name (e.g. mariner) or "
                                                                 "ship file (TOML)")
    _add_weight(p)
    p.add_argument("--course-change-deg", type=_finite, default=10.0, metavar="DEG",
                   help="the course change tuned for, + to starboard (default 10 deg)")
    p.add_argument("--step-deg", dest="course_change_deg", type=_finite, default=argparse.SUPPRESS,
                   help=argparse.SUPPRESS)  # the old name, kept
    p.add_argument("--method", choices=("analytic", "simulation"), default="analytic",
                   help="analytic (linear loop, default) or simulation (co-simulation)")
    _add_runs(p, what="simulation or --sea: ", default_none=True)
    p.add_argument("--plot", type=_png, metavar="FILE", help="write the J contour and the Bode plot (PNG)")
    g = p.add_argument_group("seaway", "With --sea the gains are tuned for that sea (the linear loop sampled "
                             "at --dt-s, with its wave filter), and the seaway cost is measured on "
                             "--episodes episodes of --duration-s of course keeping.")
    _add_sea(g, None, "named sea state to tune for (default: none, the calm course change)", given_only=True)
    g.add_argument("--course-deg", type=_finite, metavar="DEG",
                   help="the course kept, deg true (default 30: the waves from 120 deg off the bow)")
    g.add_argument("--objective", choices=("course-change", "seaway", "both"),
                   help="minimise the course change's J, the seaway cost, or J + T_k x seaway cost "
                        "(default both)")
    g.add_argument("--keeping-time-s", type=_positive, metavar="S",
                   help="T_k of --objective both: course keeping per course change (default 600 s)")
    g.add_argument("--dt-s", type=_dt_s, metavar="S", help=DT_HELP)
    _add_autopilot(p)
    _add_common(p, progress=True)
