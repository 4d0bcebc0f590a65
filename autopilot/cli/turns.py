"""The command line's turns: ``--turn-rate-deg-min`` and ``--turn-radius-m``, and the figures of a turn.

A course change at a preset rate of turn or radius follows envs.TurnReference, and the autopilot
follows it with the rudder of the turn fed forward (autopilot.TurningPD). Without either option the
set course is ordered at once (a step). The figures of a run: the overshoot beyond the heading the
ship settles on (the set course plus the steady course error the compass's deviation gives there)
and the largest rate of turn (from the true heading over each control period: the wave-frequency
yaw of a sea included).
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from .common import UserError, _positive

DEG_PER_MIN = math.pi / 180.0 / 60.0
"""One degree per minute, rad/s."""


def add_turn_arguments(p: argparse.ArgumentParser, *, step_option: bool = False,
                       default_note: str = "") -> None:
    """--turn-rate-deg-min and --turn-radius-m (exclusive; and --no-turn with ``step_option``)."""
    g = p.add_argument_group("turn", "a course change at a preset rate of turn or radius, without "
                                     "overshoot; " + (default_note or "default: a step of the set course"))
    x = g.add_mutually_exclusive_group()
    x.add_argument("--turn-rate-deg-min", type=_positive, metavar="R",
                   help="turn at this rate of turn, deg/min (at most what the rudder allows)")
    x.add_argument("--turn-radius-m", type=_positive, metavar="M",
                   help="turn on this radius, m (at least the ship's steady turn at full rudder)")
    if step_option:
        x.add_argument("--no-turn", action="store_true",
                       help="order the set course at once (a step), the rudder at its limit")


def add_set_course_log_argument(p: argparse.ArgumentParser) -> None:
    """--set-course-log: the set course of an NMEA APB log drives the run."""
    p.add_argument("--set-course-log", metavar="FILE.nmea",
                   help="steer the set course of this NMEA 0183 log's APB sentences (the heading to steer, "
                        "timed by its RMC or ZDA): the ship starts on the first one and each later change "
                        "is ordered when the log made it (followed at the preset rate with "
                        "--turn-rate-deg-min or --turn-radius-m); replaces --initial-heading-deg and "
                        "--course-change-deg")


def logged_set_course(args: argparse.Namespace) -> tuple[float, tuple[tuple[float, float], ...]] | None:
    """The initial heading (rad) and the course schedule of ``--set-course-log``; None without it.

    The log's first set course is the initial heading (no course change at the start); every later
    change is an entry of the environments' ``course_schedule`` at its time from the first APB (s).
    A malformed log is a UserError naming the option, the file and the line.
    """
    path = getattr(args, "set_course_log", None)
    if path is None:
        return None
    import envs

    from ..io.nmea_route import read_apb

    try:
        time_s, course = read_apb(path)
    except OSError as exc:
        raise UserError(f"--set-course-log {path}: cannot read it ({exc.strerror or exc})") from None
    except ValueError as exc:
        raise UserError(f"--set-course-log {exc}") from None
    schedule = envs.course_schedule(time_s - time_s[0], course)
    return float(course[0]), schedule[1:]


def turn_reference(args: argparse.Namespace, ship: Any, default_rate_deg_min: float | None = None) -> Any:
    """The envs.TurnReference the options ask for, bound to ``ship``; None for a step.

    ``default_rate_deg_min`` (a command's default turn) is used when neither option is given, reduced
    to four fifths of the rate the rudder allows when that is lower. A rate above the rudder's or a
    radius below the ship's smallest is a UserError naming the option.
    """
    import envs

    rate, radius = args.turn_rate_deg_min, args.turn_radius_m
    if getattr(args, "no_turn", False) or (rate is None and radius is None and default_rate_deg_min is None):
        return None
    allowed = envs.achievable_rate(ship)
    if rate is None and radius is None:
        rate = min(default_rate_deg_min, 0.8 * allowed / DEG_PER_MIN)
    where = (f"{ship.name or 'the ship'}'s rudder limit {math.degrees(ship.gear.rudder_limit):g} deg allows "
             f"{allowed / DEG_PER_MIN:.4g} deg/min at most (the steady turn at full rudder, H(r) = K "
             "delta_max)")
    if rate is not None and rate * DEG_PER_MIN > allowed:
        raise UserError(f"--turn-rate-deg-min {rate:g} is above what the rudder allows: {where}")
    if radius is not None and ship.speed / radius > allowed:
        raise UserError(f"--turn-radius-m {radius:g} is below the ship's smallest turning radius "
                        f"{ship.speed / allowed:.4g} m at {ship.speed:g} m/s: {where}")
    if rate is not None:
        return envs.TurnReference(rate_of_turn=rate * DEG_PER_MIN).for_ship(ship)
    return envs.TurnReference(radius=radius).for_ship(ship)


def turn_figures(run: Any, row: int, steady_error: float) -> dict[str, float]:
    """The overshoot (deg) and the largest rate of turn (deg/min) of ship ``row`` of a Recording.

    Parameters
    ----------
    run : autopilot.simulation.recording.Recording
        The recorded run.
    row : int
        Its ship.
    steady_error : float
        The steady true course error on the set course (the deviation there), rad.

    Returns
    -------
    dict
        ``overshoot_deg``: how far the true heading went beyond the set course plus ``steady_error``
        (0 if it never did); ``max_rate_of_turn_deg_min``: the largest change of the true heading over
        a control period, per minute.
    """
    from compass.frames import wrap_angle

    info = {k: v[row] for k, v in run.info.items()}
    heading = info["true_heading"]
    set_course = info.get("set_course", info["ordered_course"])
    side = math.copysign(1.0, float(wrap_angle(set_course[0] - heading[0])))
    beyond = side * (np.asarray(wrap_angle(heading - set_course)) - steady_error)
    rate = np.abs(np.diff(np.unwrap(heading))) / np.diff(info["time"])
    return {"overshoot_deg": max(0.0, math.degrees(float(np.max(beyond)))),
            "max_rate_of_turn_deg_min": float(np.max(rate)) / DEG_PER_MIN if rate.size else 0.0}


def turn_line(turn: Any, figures: dict[str, float]) -> str:
    """One line of a run's turn: the preset (or the step) and its overshoot and largest rate."""
    measured = (f"overshoot {figures['overshoot_deg']:.2f} deg, largest rate of turn "
                f"{figures['max_rate_of_turn_deg_min']:.1f} deg/min")
    if turn is None:
        return f"  turn: a step of the set course; {measured}"
    preset = (f"radius {turn.radius:g} m ({turn.rate / DEG_PER_MIN:.3g} deg/min)" if turn.radius is not None
              else f"{turn.rate / DEG_PER_MIN:.3g} deg/min")
    import envs

    return (f"  turn at {preset} (the rudder allows {envs.achievable_rate(turn.ship) / DEG_PER_MIN:.3g} "
            f"deg/min), the rudder of the turn fed forward; {measured}")


def turn_data(turn: Any) -> dict[str, Any]:
    """The turn's preset for --json: rate (deg/min), radius (m) or None, acceleration (deg/min per s)."""
    if turn is None:
        return {"turn_rate_deg_min": None, "turn_radius_m": None}
    return {"turn_rate_deg_min": turn.rate / DEG_PER_MIN, "turn_radius_m": turn.radius,
            "turn_acceleration_deg_min_s": turn.angular_acceleration / DEG_PER_MIN}


def following(controller: Any, turn: Any, ship: Any) -> Any:
    """``controller`` (PDAutopilot or FilteredPD) following ``turn`` (autopilot.TurningPD), or itself."""
    if turn is None:
        return controller
    from ..control.turning import TurningPD

    return TurningPD(controller, ship.steering)
