"""Where the compass's deviation puts the ship: a GPX route sailed in heading mode and in track mode.

    python examples/route_study.py [ROUTE.gpx] [--current-knots K] [--current-from-deg D]

The Mariner at its service speed (15 kn) with its analytically tuned PD sails the route
(default examples/four_waypoints.gpx: legs of 3, 2 and 3 nautical miles, turns of 70 deg) per
deviation card (none; B = 6 deg), sea (calm; moderate, waves from 045) and current (none; 1 kn from
the north, across the eastbound legs), in heading mode (each leg's bearing steered on the compass)
and in track mode (ILOS), turning on a 1000 m radius: autopilot.simulation.track_study. It prints
the cross-track error on the legs (RMS and max, m, from the end of each turn) and the waypoints
reached, as a Markdown table.

Set LUBBERLINE_EXAMPLE_SMALL=1 for a quick run (calm sea only), as the tests do.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

import envs
from autopilot.io.gpx import route_on_plane
from autopilot.simulation.track_study import track_study

SMALL = os.environ.get("LUBBERLINE_EXAMPLE_SMALL", "") not in ("", "0")
EXAMPLE = Path(__file__).resolve().parent / "four_waypoints.gpx"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("route", nargs="?", default=str(EXAMPLE), help="the GPX file (default %(default)s)")
    parser.add_argument("--current-knots", type=float, default=1.0,
                        help="the current's speed, kn (default 1)")
    parser.add_argument("--current-from-deg", type=float, default=0.0,
                        help="the direction it comes from, deg (default 0)")
    args = parser.parse_args()
    north, east, _, gpx = route_on_plane(args.route)
    route = envs.Route(north, east, gpx.names)
    rows = track_study(route, "mariner", current_knots=args.current_knots,
                       current_from=math.radians(args.current_from_deg),
                       seas=("calm",) if SMALL else ("calm", "moderate"))
    print("| card | sea | current (kn) | mode | cross-track RMS (m) | max (m) | waypoints reached |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r.card} | {r.sea} | {r.current_knots:g} | {r.mode} | {r.cross_track_rms_m:.1f} | "
              f"{r.cross_track_max_m:.1f} | {r.waypoints_reached} of {route.waypoints - 1} |")


if __name__ == "__main__":
    main()
