"""What a sweep's driver costs before any work is sent: per group, checking the configuration from its
keywords (autopilot.simulation.rollout.check_env_kwargs, what autopilot.simulation.studies.sweep
does) beside building a
one-ship environment to check it (the former way, the reference timed in the same run), and planning
the work (autopilot.simulation.studies.plan_sweep).

The groups are a study's: every (heading mode, ordered course) of the deviation-impact study, each a
distinct configuration. Usage: ``python benchmarks/sweep_driver.py [--groups 200] [--repeats 3]``.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import envs
from autopilot.simulation.rollout import RolloutGroup, check_env_kwargs, make_env
from autopilot.simulation.studies import plan_sweep


def groups(n: int) -> list[RolloutGroup]:
    """``n`` distinct configurations: heading modes x ordered courses, the Mariner with 9 candidates."""
    modes = ("gimballed", "strapdown", "tilt-compensated")
    kp, td = np.linspace(0.5, 2.0, 9), np.linspace(10.0, 40.0, 9)
    return [RolloutGroup({"ship": "mariner", "heading_mode": modes[i % 3],
                          "scenario": envs.Scenario.fixed(2.0 * math.pi * i / n, 0.2)}, kp, td)
            for i in range(n)]


def seconds_per_group(check, gs: list[RolloutGroup], repeats: int) -> float:
    """Median over ``repeats`` of the seconds per group of ``check(group)``."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for g in gs:
            check(g)
        times.append((time.perf_counter() - start) / len(gs))
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--groups", type=int, default=200, help="configurations (default 200)")
    parser.add_argument("--repeats", type=int, default=3, help="measurements; medians are printed")
    args = parser.parse_args()
    if args.groups < 1 or args.repeats < 1:
        parser.error("--groups and --repeats must be >= 1")
    gs = groups(args.groups)
    check_env_kwargs(gs[0].env_kwargs)
    make_env(gs[0].env_kwargs, 1).close()
    built = seconds_per_group(lambda g: make_env(g.env_kwargs, 1).close(), gs, args.repeats)
    checked = seconds_per_group(lambda g: check_env_kwargs(g.env_kwargs), gs, args.repeats)
    start = time.perf_counter()
    batches, _ = plan_sweep(gs, 8, None, 64)
    planned = (time.perf_counter() - start) / len(gs)
    print(f"{args.groups} groups: building a one-ship environment {1e3 * built:.2f} ms per group; checking "
          f"the keywords {1e3 * checked:.2f} ms per group ({built / checked:.1f} x less); planning "
          f"{1e6 * planned:.1f} us per group ({len(batches)} batches for 64 workers)")
    print(f"for 10,000 groups: {1e4 * built / 60:.1f} min against {1e4 * (checked + planned):.0f} s")


if __name__ == "__main__":
    main()
