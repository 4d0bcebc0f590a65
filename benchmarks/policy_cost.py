"""Cost of the observer-PD policy per ship-step beside the plain PD's, measured in one run.

Prints microseconds per ship-step (one policy call on an (N, 6) observation batch divided by N) of

- the plain PD policy (autopilot.PDPolicy, memoryless);
- the PD behind the Kalman heading observer (autopilot.FilteredPDPolicy) with all ships on one
  course (one filter design: two matrix products for the batch);
- the same with every ship on its own course (a design per course, the filters' matrices stacked
  per ship: batched matrix-vector products);
- the PD behind the notch on one course;

and their ratios to the plain PD, and, for scale, the ratio to one step of the vector environment
(envs.CourseKeepingVectorEnv, timed in the same run), at N = 1, 64 and 1024. The observations are
ones the environment produced (a recorded episode), replayed; the filter designs are made before
timing (a policy makes them once per course and keeps them).

Usage: ``python benchmarks/policy_cost.py [--seconds 0.5] [--repeats 3]`` (the median of the repeats).
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

import autopilot
import envs
import plant

SIZES = (1, 64, 1024)


def _time(call: object, arg: object, seconds: float) -> float:
    """Seconds per call of ``call(arg[k])`` over the recorded observations, cycling."""
    n = len(arg)
    k = 0
    start = time.perf_counter()
    stop = start + seconds
    while True:
        for _ in range(20):
            call(arg[k % n])
            k += 1
        if time.perf_counter() >= stop:
            break
    return (time.perf_counter() - start) / k


def _observations(size: int, same_course: bool, steps: int = 50) -> tuple[list, envs.CourseKeepingVectorEnv]:
    sea = plant.SeaState(4.0, 10.0, direction=math.radians(150.0))
    scenario = envs.Scenario.fixed(math.radians(30.0), 0.0) if same_course else None
    env = envs.CourseKeepingVectorEnv(num_envs=size, sea_state=sea, scenario=scenario)
    obs, _ = env.reset(seed=0)
    out = [obs]
    zero = np.zeros((size, 1))
    for _ in range(steps - 1):
        obs, *_ = env.step(zero)
        out.append(obs)
    return out, env


def main() -> None:
    """Measure and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=0.5, help="time per measurement (default 0.5 s)")
    parser.add_argument("--repeats", type=int, default=3, help="measurements per entry, median printed")
    args = parser.parse_args()
    ship = plant.presets.get("mariner")
    sea = plant.SeaState(4.0, 10.0, direction=math.radians(150.0))
    pd = autopilot.tune(ship).controller
    observer = autopilot.HeadingObserver(
        ship, sea, 1.0, course=math.radians(30.0), heeling_error=math.radians(3.0)
    )
    notch = autopilot.NotchFilter(ship, sea, 1.0, course=math.radians(30.0))
    print("us per ship-step (median of repeats); ratio to the plain PD, and to one env step per ship")
    print(f"{'N':>5s} {'policy':28s} {'us':>8s} {'x plain PD':>11s} {'x env step':>11s}")
    for size in SIZES:
        same, env_same = _observations(size, True)
        mixed, env_mixed = _observations(size, False)
        action = np.zeros((size, 1))
        env_same.reset(seed=1)

        def env_step(_: object, env: envs.CourseKeepingVectorEnv = env_same, a: np.ndarray = action) -> None:
            env.step(a)

        cases = {
            "plain PD": (pd.policy(), same),
            "Kalman, one course": (autopilot.FilteredPD(pd, observer).policy(), same),
            "Kalman, a course per ship": (autopilot.FilteredPD(pd, observer).policy(), mixed),
            "notch, one course": (autopilot.FilteredPD(pd, notch).policy(), same),
        }
        for policy, obs in cases.values():  # designs made, state allocated
            policy(obs[0])
        timings = {name: [] for name in cases}
        env_times = []
        for _ in range(args.repeats):
            env_times.append(_time(env_step, [None], args.seconds))
            for name, (policy, obs) in cases.items():
                timings[name].append(_time(policy, obs, args.seconds))
        env_us = statistics.median(env_times) / size * 1e6
        plain_us = statistics.median(timings["plain PD"]) / size * 1e6
        for name in cases:
            us = statistics.median(timings[name]) / size * 1e6
            print(f"{size:5d} {name:28s} {us:8.3f} {us / plain_us:11.2f} {us / env_us:11.2f}")
        env_same.close()
        env_mixed.close()


if __name__ == "__main__":
    main()
