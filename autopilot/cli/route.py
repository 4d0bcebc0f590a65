"""``lubberline simulate SHIP --route FILE.gpx``: a route sailed in heading or track mode.

The route's waypoints are read from the GPX file (autopilot.io.gpx) and put on the tangent plane at
its first waypoint (autopilot.io.geodesy); the ship sails them on lubberline/TrackKeeping-v0 from the
first waypoint (autopilot.simulation.track_study.sail), steered by the PD autopilot (``--kp``/``--td``
or the analytic optimum; no wave filter) in heading mode (each leg's bearing set from the chart and
steered on the compass) or track mode (ILOS on the position), turning at the preset radius from
each wheel-over point. The earth's field is WMM2025 at the route's first waypoint unless
``--latitude``/``--longitude`` (or ``--horizontal-uT``) give another.
"""

from __future__ import annotations

import argparse
import io
import math
import sys
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .common import (
    EXIT_OK,
    STDOUT,
    UserError,
    _alarm_settings,
    _check_steps,
    _controller,
    _emit,
    _field,
    _finite,
    _nmea_start,
    _nonnegative,
    _outputs,
    _sea_state,
    _ship,
    _steering_field,
)

KNOT = 1852.0 / 3600.0
"""One knot, m/s."""

DEFAULT_TURN_RADIUS_M = 1000.0
"""The turn radius of a route when none is given (envs.track_sim.DEFAULT_TURN_RADIUS), m."""

ARRIVAL_RADIUS_M = 185.2
"""The arrival circle of the route record's ``arrived`` (0.1 nautical mile), m."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The route options of ``lubberline simulate``."""
    g = p.add_argument_group("route (with --route the course-change options do not apply)")
    g.add_argument("--route", metavar="FILE.gpx",
                   help="sail the route of this GPX file (its first <rte>, else its first <trk>, else its "
                        "<wpt>s) from its first waypoint")
    g.add_argument("--current-knots", type=_nonnegative, default=0.0, metavar="K",
                   help="with --route: the current's speed, kn (default 0; below the ship's speed)")
    g.add_argument("--current-from-deg", type=_finite, default=0.0, metavar="D",
                   help="with --route: the direction the current comes FROM, deg true (default 0: it sets "
                        "south)")
    g.add_argument("--mode", choices=("heading", "track"), default="track",
                   help="with --route: heading mode (each leg's bearing steered on the compass) or track "
                        "mode (ILOS on the position; the default)")


def _route(args: argparse.Namespace) -> tuple[Any, Any, Any]:
    """The GPX file's route: (the GpxRoute, its tangent plane, the envs.Route on it)."""
    import envs

    from ..io.gpx import route_on_plane

    try:
        north, east, plane, gpx = route_on_plane(args.route)
    except ValueError as exc:
        raise UserError(f"--route {exc}") from None
    return gpx, plane, envs.Route(north, east, gpx.names)


def velocity_over_ground(info: dict[str, NDArray[np.float64]]) -> tuple[NDArray, NDArray]:
    """The ship's velocity north and east over ground per step, m/s: each step's displacement over its
    duration (the first sample takes the first step's)."""
    dt = np.diff(info["time"])
    if not dt.size:
        return np.zeros(1), np.zeros(1)
    v_n, v_e = np.diff(info["north"]) / dt, np.diff(info["east"]) / dt
    return np.concatenate((v_n[:1], v_n)), np.concatenate((v_e[:1], v_e))


def route_record(run: Any, plane: Any, speed_m_s: NDArray[np.float64] | None = None,
                 arrival_radius: float = ARRIVAL_RADIUS_M) -> dict[str, NDArray]:
    """The per-step record of a sailed route that the NMEA route writer takes (XTE, APB, RMB).

    Bearings and headings are true on the route's tangent plane (referred to the meridian of its
    first waypoint, as the simulation's headings are: autopilot.io.geodesy), in rad in [0, 2 pi).

    Parameters
    ----------
    run : autopilot.simulation.track_study.RouteRun
        The route sailed.
    plane : autopilot.io.geodesy.LocalTangentPlane
        The route's tangent plane (for the destination's latitude and longitude).
    speed_m_s : ndarray, optional
        The velocity made good towards the destination per step (RMB's closing velocity), m/s;
        default the velocity over ground from the positions projected on the line to the destination.
    arrival_radius : float, optional
        The arrival circle's radius, m (default 0.1 nautical mile).

    Returns
    -------
    dict of str to ndarray
        Equal-length arrays: ``time_s``, ``cross_track_m`` (positive: the ship to starboard of the
        track), ``origin_id``, ``destination_id`` (str), ``destination_latitude_deg``,
        ``destination_longitude_deg``, ``bearing_origin_to_destination_rad``,
        ``bearing_to_destination_rad`` (from the ship), ``heading_to_steer_rad`` (the mode's ordered
        heading), ``distance_to_destination_m``, ``speed_m_s``, ``arrived`` (inside the arrival circle)
        and ``passed`` (past the perpendicular at the destination).
    """
    info, route = run.info, run.route
    leg = info["leg"].astype(int)
    north, east = info["north"], info["east"]
    names = np.array(route.names, dtype=object)
    dest_n, dest_e = route.north_m[leg + 1], route.east_m[leg + 1]
    lat, lon = plane.to_latitude_longitude(route.north_m, route.east_m)
    lat, lon = np.atleast_1d(lat), np.atleast_1d(lon)
    two_pi = 2.0 * math.pi
    bearing = route.bearings[leg]
    distance = np.hypot(dest_n - north, dest_e - east)
    if speed_m_s is None:
        v_n, v_e = velocity_over_ground(info)
        towards = np.maximum(distance, 1e-9)
        speed_m_s = (v_n * (dest_n - north) + v_e * (dest_e - east)) / towards
    return {
        "time_s": info["time"].copy(),
        "cross_track_m": info["cross_track"].copy(),
        "origin_id": names[leg].astype(str),
        "destination_id": names[leg + 1].astype(str),
        "destination_latitude_deg": lat[leg + 1],
        "destination_longitude_deg": lon[leg + 1],
        "bearing_origin_to_destination_rad": np.mod(bearing, two_pi),
        "bearing_to_destination_rad": np.mod(np.arctan2(dest_e - east, dest_n - north), two_pi),
        "heading_to_steer_rad": np.mod(bearing + run.desired_offset, two_pi),
        "distance_to_destination_m": distance,
        "speed_m_s": np.asarray(speed_m_s, dtype=np.float64),
        "arrived": distance <= arrival_radius,
        "passed": info["along_track"] >= route.lengths[leg],
    }


def run(args: argparse.Namespace, out: io.TextIOBase) -> int:
    """``lubberline simulate SHIP --route FILE.gpx``."""
    from ..control.guidance import ILOS, track_policy
    from ..simulation import track_study

    if args.plot is not None:
        raise UserError("--plot is not drawn for a route (--route); --json gives the track's figures")
    piped = _outputs(args, {"--nmea": args.nmea}, {"SHIP": args.ship, "--route": args.route},
                     to_stdout=("--nmea",))
    if args.wave_filter not in (None, "none"):
        raise UserError(f"--wave-filter {args.wave_filter} does not apply with --route: the route is steered "
                        "by the plain PD (give --wave-filter none or leave it out)")
    ship = _ship(args.ship)
    gpx, plane, route = _route(args)
    current = args.current_knots * KNOT
    if current >= ship.speed:
        raise UserError(f"--current-knots {args.current_knots:g} is not below the ship's speed "
                        f"({ship.speed / KNOT:.3g} kn): the ship could not make way against it")
    radius = getattr(args, "turn_radius_m", None) or DEFAULT_TURN_RADIUS_M
    field = _field(args, default_position=(float(gpx.latitude_deg[0]), float(gpx.longitude_deg[0])))
    _steering_field(field, args)
    pd, tuned = _controller(args, ship, math.radians(10.0))
    kw = track_study.route_keywords(
        route, ship, pd, turn_radius=radius, current_speed=current,
        current_from=math.radians(args.current_from_deg), field=field, deviation_card=args.deviation_card,
        heading_mode=args.heading_mode, sea_state=_sea_state(args), dt=args.dt_s, weight=args.weight,
        allow_blackout=args.allow_blackout, wave_components=args.wave_components)
    _check_steps(kw["episode_duration"], args.dt_s, flag="--route (its length at the ship's speed)")
    policy = track_policy(ship, pd, args.mode, radius, ship.length, args.dt_s)
    sailed = track_study.sail(policy, kw, args.seed, args.mode)
    record = route_record(sailed, plane)
    lines, data = _report(args, route, sailed, record, pd, tuned, radius, current)
    if args.mode == "track":
        data["lookahead_m"] = ILOS.for_ship(ship, pd).lookahead
    bridge = route_alarms(args, sailed, ship.gear.rudder_limit)
    data.update(bridge)
    lines.append(f"  off-heading alarm ({args.off_heading_deg:g} deg, on the legs) "
                 f"{bridge['off_heading_alarm_s']:.0f} s; heading monitor ({args.heading_monitor_deg:g} deg "
                 f"against the gyro) {bridge['heading_monitor_alarm_s']:.0f} s")
    if args.nmea is not None:
        data["nmea"] = _write_route_nmea(args, sailed, record, plane, field, out)
        where = "standard output" if piped else data["nmea"]
        lines.append(f"NMEA 0183 log: {where} (RMC, HDT, HDG, ROT, RSA, XTE, APB, RMB every "
                     f"{args.dt_s:g} s)")
    # with the log on stdout the summary goes to stderr, so that a pipe gets the log alone
    _emit(args, "\n".join(lines), data, sys.stderr if piped else (out if out is not None else sys.stdout))
    return EXIT_OK


def route_alarms(args: argparse.Namespace, sailed: Any, rudder_limit: float) -> dict[str, float]:
    """The bridge's alarms on a sailed route (autopilot.simulation.alarms), s.

    The off-heading alarm compares the compass heading with the heading the mode orders (each leg's
    bearing, or ILOS's course in track mode) and is watched on the legs only, from the end of each turn
    as the cross-track figures are (a turn's own heading error left out); the heading monitor compares
    the compass with a gyro (the true heading and its noise) over the whole voyage.
    """
    from compass.frames import wrap_angle

    from ..simulation import alarms

    settings = _alarm_settings(args)
    info = sailed.info
    t = info["time"]
    off = np.where(sailed.on_legs, wrap_angle(info["compass_error"] - sailed.desired_offset), 0.0)
    gyro = alarms.true_heading_source(info["true_heading"], alarms.monitor_rng(args.seed),
                                      settings.gyro_noise)
    return {
        "off_heading_deg": args.off_heading_deg, "heading_monitor_deg": args.heading_monitor_deg,
        "off_heading_alarm_s": alarms.off_heading_time(t, off, 0.0, settings.off_heading_limit,
                                                       settings.off_heading_delay),
        "heading_monitor_alarm_s": alarms.heading_monitor_time(
            t, info["compass_heading"], gyro, settings.monitor_limit, settings.monitor_delay),
        "rudder_limit_s": alarms.rudder_limit_time(t, info["rudder"], rudder_limit),
    }


def _write_route_nmea(args: argparse.Namespace, sailed: Any, record: dict[str, NDArray], plane: Any,
                      field: Any, out: io.TextIOBase) -> str:
    """Write a sailed route as NMEA 0183: the voyage (RMC at the ship's position, HDT, HDG, ROT, RSA)
    and after each sample the route's XTE, APB and RMB; the path written (``--nmea``)."""
    from ..io import nmea
    from ..io.nmea_route import write_route_log

    info = sailed.info
    start = _nmea_start(args)
    lat, lon = plane.to_latitude_longitude(info["north"], info["east"])
    declination = field.declination
    voyage = io.StringIO()
    rate = np.gradient(np.unwrap(info["true_heading"]), info["time"])
    try:
        nmea.write_log(voyage, info["time"], info["true_heading"], info["compass_heading"] - declination,
                       info["deviation"], declination, rate, info["rudder"], start=start,
                       track=(lat, lon), speed=np.hypot(*velocity_over_ground(info)))
        write_route_log(out if args.nmea == STDOUT else args.nmea, record,
                        voyage=voyage.getvalue().splitlines())
    except ValueError as exc:
        raise UserError(str(exc)) from None
    return args.nmea


def _report(args: argparse.Namespace, route: Any, sailed: Any, record: dict[str, NDArray], pd: Any,
            tuned: Any, radius: float, current: float) -> tuple[list[str], dict[str, Any]]:
    """The printed lines and the JSON object of a sailed route (per leg also how close the ship passed
    its end waypoint: a turn of radius R through dchi passes R (1 / cos(dchi / 2) - 1) off it)."""
    legs = []
    on = sailed.on_legs
    leg = sailed.info["leg"].astype(int)
    north, east = sailed.info["north"], sailed.info["east"]
    for k in range(route.legs):
        e = sailed.info["cross_track"][on & (leg == k)]
        approach = float(np.min(np.hypot(north - route.north_m[k + 1], east - route.east_m[k + 1])))
        legs.append({"from": route.names[k], "to": route.names[k + 1], "closest_approach_m": approach,
                     "bearing_deg": math.degrees(route.bearing(k)) % 360.0, "length_m": route.length(k),
                     "cross_track_error_rms_m": float(np.sqrt(np.mean(e * e))) if e.size else None,
                     "cross_track_error_max_m": float(np.max(np.abs(e))) if e.size else None})
    rms, worst, reached = sailed.cross_track_rms, sailed.cross_track_max, sailed.waypoints_reached
    kp, td = float(pd.gain), float(pd.derivative_time)
    lines = [
        f"{args.ship}: route {args.route} ({route.waypoints} waypoints, "
        f"{np.sum(route.lengths) / 1852.0:.2f} nm) in {args.mode} mode, current {args.current_knots:g} kn "
        f"from {args.current_from_deg:g} deg, turn radius {radius:g} m, {args.sea} sea, "
        f"{args.heading_mode} compass",
        f"  autopilot Kp = {kp:.4g}, Td = {td:.4g} s" + ("  (analytic optimum)" if tuned is not None else ""),
        f"  cross-track error on the legs (from the end of each turn): RMS {rms:.1f} m, max {worst:.1f} m",
        f"  waypoints reached {reached} of {route.waypoints - 1}",
    ]
    for item in legs:
        if item["cross_track_error_rms_m"] is not None:
            lines.append(f"    {item['from']} -> {item['to']} ({item['bearing_deg']:05.1f} deg, "
                         f"{item['length_m']:.0f} m): RMS {item['cross_track_error_rms_m']:.1f} m, "
                         f"max {item['cross_track_error_max_m']:.1f} m; passed {item['to']} at "
                         f"{item['closest_approach_m']:.0f} m")
    data: dict[str, Any] = {
        "ship": args.ship, "route": args.route, "mode": args.mode, "waypoints": list(route.names),
        "current_knots": args.current_knots, "current_from_deg": args.current_from_deg,
        "current_m_s": current, "turn_radius_m": radius, "heading_mode": args.heading_mode,
        "seed": args.seed, "gain": kp, "derivative_time_s": td, "duration_s": float(sailed.info["time"][-1]),
        "cross_track_error_rms_m": rms, "cross_track_error_max_m": worst, "waypoints_reached": reached,
        "legs": legs, "final_distance_to_destination_m": float(record["distance_to_destination_m"][-1]),
    }
    return lines, data
