"""What deviation and heeling error do to a ship's steering: the deviation-impact study.

    python examples/deviation_study.py [--workers N] [--csv FILE] [--plot FILE]

The Mariner with its analytically tuned PD autopilot holds each of eight ordered courses in a
moderate sea, steering by a compass with a realistic deviation card and heeling error at
Southampton, for each heading mode (gimballed, strapdown, tilt-compensated, and calibrated
after a simulated swing). autopilot.simulation.studies.deviation_impact returns a table: the steady true
course error beside the deviation at the heading steered, the cost J against a perfect compass,
the heeling-error amplitude at the roll period and the IMO heading-device limits.

The batches of the sweep run on any concurrent.futures Executor: here a process pool with
--workers N (on a cluster, pass e.g. a Dask client's executor: distributed.Client(...).get_executor()).

Set LUBBERLINE_EXAMPLE_SMALL=1 for a quick run, as the tests do.
"""

from __future__ import annotations

import argparse
import datetime
import math
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import compass
import plant
from autopilot import tune
from autopilot.io import plots
from autopilot.simulation import studies

SMALL = os.environ.get("LUBBERLINE_EXAMPLE_SMALL", "") not in ("", "0")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2, help="processes for the sweep (1: none)")
    parser.add_argument("--csv", help="write the table (angles in degrees) to this CSV file")
    parser.add_argument("--plot", help="write course error against ordered course to this PNG")
    args = parser.parse_args()

    ship = plant.presets.get("mariner")
    autopilot = tune(ship)  # analytic optimum, lambda = 0.1
    field = compass.EarthField.from_wmm(50.8998, -1.4044, datetime.date(2026, 6, 1))  # Southampton
    card = {"A": 0.5, "B": 3.0, "C": -2.0, "D": 1.5, "E": 0.5, "J": 1.0}  # degrees; J a ratio
    sea = plant.SeaState(significant_height=2.5, peak_period=8.0, direction=math.radians(150.0))
    courses = np.radians(np.arange(0.0, 360.0, 90.0 if SMALL else 45.0))
    episodes, duration = (1, 200.0) if SMALL else (8, 900.0)

    executor = ProcessPoolExecutor(args.workers) if args.workers > 1 else None
    try:
        table = studies.deviation_impact(
            ship, autopilot, courses=courses, deviation_card=card, field=field, sea_state=sea,
            episodes=episodes, seed=1, duration=duration, executor=executor,
            batch_size=64 if SMALL else 2048)
    finally:
        if executor is not None:
            executor.shutdown()

    print(table.metadata["title"])
    print(f"{'mode':>17} {'course':>7} {'deviation':>10} {'steady err':>11} {'J increase':>11} "
          f"{'heeling ampl':>13}  IMO")
    for row in table:
        course = math.degrees(row["course"]) % 360.0
        print(f"{row['mode']:>17} {course:7.0f} {math.degrees(row['deviation']):+10.2f} "
              f"{math.degrees(row['steady_error']):+11.2f} {row['cost_increase']:+11.3g} "
              f"{math.degrees(row['heeling_amplitude']):13.2f}  {'yes' if row['imo'] else 'NO'}")
    if args.csv:
        table.to_csv(args.csv)
        print(f"table: {args.csv}")
    if args.plot:
        modes = list(dict.fromkeys(table["mode"]))
        by_mode = {m: table.where(mode=m) for m in modes}
        fig = plots.study_figure(
            courses, {m: t["steady_error"] for m, t in by_mode.items()},
            predicted={m: t["deviation"] for m, t in by_mode.items()},
            scatter={m: t["steady_error_std"] for m, t in by_mode.items()},
            limits=(studies.IMO_STATIC_LIMIT,),
            dynamic={m: t["dynamic_heading_error"] for m, t in by_mode.items()},
            dynamic_limits={"IMO 1.5 deg": studies.IMO_DYNAMIC_LIMIT}, title=table.metadata["title"])
        print(f"figure: {plots.save(fig, args.plot)}")


if __name__ == "__main__":
    main()
