"""The autopilot at sea side by side: plain PD, PD + derivative filter, PD + notch, PD + Kalman (+ PPO).

    python examples/seaway_comparison.py                 # moderate, rough and very rough seas, 32 seeds each
    python examples/seaway_comparison.py --quick         # 4 seeds of 200 s (what the tests run)
    python examples/seaway_comparison.py --ppo out/ppo_course_keeping.zip --normalizer out/vecnormalize.pkl
    python examples/seaway_comparison.py --json table.json

Every policy sails the same episodes (the same seeds: initial heading, course change of 5 to 45 deg
to either side, waves, sensor noise) of the course-keeping environment with the sea of each column
(``SEAS``: the command line's named seas, waves from 150 deg, 64 wave components; these keywords
are the rough-sea variants of ``lubberline/CourseKeeping-v0``), the default Mariner, compass and
deviation card. The PD's gains are the calm-water analytic optimum for lambda = 0.1 in every row,
so the rows differ by what the PD steers on:

- plain PD: the measured course error and rate of turn;
- PD + derivative filter: the rate through the PD's first-order filter, Tf = 2 / omega_p (its
  corner at half the sea's peak frequency);
- PD + notch: autopilot.NotchFilter at each ship's encounter frequency (course of its episode);
- PD + Kalman: autopilot.heading_observer (each ship's course; the compass's measured
  noise; the heeling error measured on four courses, its RMS used for all);
- PPO: a trained Stable-Baselines3 model (``--ppo``, with its ``--normalizer``), when given.

Per policy and sea: J = int (e^2 + lambda delta^2) dt per episode (mean and 95 % Student-t
interval over the seeds), the RMS true course error over the second half of each episode, the RMS
rudder rate and the fraction of the time at the rudder's angle limit after the first 60 s.
The numbers depend on the seaway physics (roll, the wave forcing's integration): re-run after a
change of plant/.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from typing import Any

import numpy as np

import envs
import plant
from autopilot import FilteredPD, NotchFilter, PDAutopilot, expected_heeling_error, heading_observer, tune
from plant.sea_states import SEA_STATES

SMALL = os.environ.get("LUBBERLINE_EXAMPLE_SMALL", "") not in ("", "0")

WAVES_FROM = math.radians(150.0)
SEAS = {
    name: {"sea_state": plant.SeaState(*SEA_STATES[name], direction=WAVES_FROM), "wave_components": 64}
    for name in ("moderate", "rough", "very-rough")
}
"""The seas of the table as environment keywords (rough-sea variants of the default environment)."""

POLICIES = ("plain PD", "PD + derivative filter", "PD + notch", "PD + Kalman")


def autopilots(sea_name: str, duration: float) -> dict[str, Any]:
    """The table's autopilots for one sea (see the module docstring)."""
    kw = SEAS[sea_name]
    config = envs.CourseKeepingConfig.from_keywords(**kw)
    ship = config.ship
    pd = tune(ship).controller
    sea = config.sea_state
    filtered_rate = PDAutopilot(
        pd.gain, pd.derivative_time, derivative_filter=2.0 / sea.peak_frequency, rudder_limit=pd.rudder_limit
    )
    heel = math.sqrt(
        np.mean(
            [
                expected_heeling_error(config, c, episodes=1, duration=min(duration, 600.0)) ** 2
                for c in np.radians([0.0, 90.0, 180.0, 270.0])
            ]
        )
    )
    observer = heading_observer(config, 0.0, heeling_error=heel)
    return {
        "plain PD": pd,
        "PD + derivative filter": filtered_rate,
        "PD + notch": FilteredPD(pd, NotchFilter(ship, sea, config.dt)),
        "PD + Kalman": FilteredPD(pd, observer),
    }


def measure(policy: Any, seeds: list[int], duration: float, keywords: dict[str, Any]) -> dict[str, Any]:
    """One policy on the seeds: J with its interval, RMS error, rudder rate, time at the limit."""
    ev = envs.evaluate(policy, seeds, record=True, episode_duration=duration, **keywords)
    low, high = ev.cost_interval()
    rudder = ev.trajectories["rudder"]
    t = ev.trajectories["time"][:, 0]
    rate = np.diff(rudder, axis=0) / np.diff(t)[:, None]
    limit = envs.CourseKeepingConfig.from_keywords(**keywords).rudder_limit
    late = t[1:] > 60.0
    return {
        "J": ev.mean_cost,
        "J_low": low,
        "J_high": high,
        "rms_error_deg": float(np.degrees(np.sqrt(np.mean(ev.steady_rms**2)))),
        "rudder_rate_rms_deg_s": float(np.degrees(np.sqrt(np.mean(rate**2)))),
        "at_limit": float(np.mean(np.abs(rudder[1:][late]) >= limit * (1.0 - 1e-3))),
    }


def main(argv: list[str] | None = None) -> dict[str, dict[str, dict[str, Any]]]:
    """Run the comparison and print the table; return {sea: {policy: figures}}."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="4 seeds of 200 s (a smoke run)")
    parser.add_argument("--seeds", type=int, default=32, help="episodes per policy and sea (default 32)")
    parser.add_argument("--duration-s", type=float, default=600.0, help="episode length (default 600 s)")
    parser.add_argument("--first-seed", type=int, default=1000, help="first seed (default 1000)")
    parser.add_argument("--ppo", help="a trained SB3 PPO model (.zip) to add as a row")
    parser.add_argument("--normalizer", help="its VecNormalize statistics (.pkl)")
    parser.add_argument("--json", help="write the table as JSON")
    args = parser.parse_args(argv)
    quick = args.quick or SMALL
    n = 4 if quick else args.seeds
    duration = 200.0 if quick else args.duration_s
    seeds = list(range(args.first_seed, args.first_seed + n))
    extra: dict[str, Any] = {}
    if args.ppo:
        from stable_baselines3 import PPO
        from stable_baselines3.common.vec_env import VecNormalize

        model = PPO.load(args.ppo, device="cpu")
        normalizer = None
        if args.normalizer:
            normalizer = VecNormalize.load(args.normalizer, envs.make_sb3_vec_env(1))
            normalizer.training = False
        extra["PPO"] = envs.sb3_policy(model, normalizer=normalizer)
    table: dict[str, dict[str, dict[str, Any]]] = {}
    for sea_name, keywords in SEAS.items():
        table[sea_name] = {}
        rows = {**autopilots(sea_name, duration), **extra}
        for name, ctrl in rows.items():
            policy = (
                ctrl
                if name in extra
                else ctrl.policy(
                    rudder_limit=envs.CourseKeepingConfig.from_keywords(**keywords).rudder_limit, dt=1.0
                )
            )
            table[sea_name][name] = measure(policy, seeds, duration, keywords)
    print(
        f"Mariner, {n} seeds of {duration:g} s per cell (seeds {seeds[0]}..{seeds[-1]}), waves from 150 deg; "
        "J in rad^2 s with its 95 % interval"
    )
    print("| policy | " + " | ".join(SEAS) + " |")
    print("|---|" + "---|" * len(SEAS))
    for name in table["moderate"]:
        cells = []
        for sea_name in SEAS:
            r = table[sea_name][name]
            cells.append(
                f"J {r['J']:.3g} [{r['J_low']:.3g}, {r['J_high']:.3g}], RMS {r['rms_error_deg']:.2f} deg, "
                f"rudder rate {r['rudder_rate_rms_deg_s']:.2f} deg/s, at limit {100 * r['at_limit']:.1f} %"
            )
        print(f"| {name} | " + " | ".join(cells) + " |")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"seeds": seeds, "duration_s": duration, "table": table}, fh, indent=2)
    return table


if __name__ == "__main__":
    main()
