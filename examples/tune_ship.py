"""Tune the PD autopilot of a ship and check the tuning on the co-simulation.

    python examples/tune_ship.py [SHIP] [--plot FILE]

1. The analytic optimum (autopilot.tune): the gains that minimise
   J = int (e^2 + lambda delta^2) dt for a course change on the linear loop.
2. The same gains steering the ship on the co-simulation (rudder limits, a
   deviating compass, waves): J measured, against J predicted.
3. Optionally, the J contour over (Kp, Td) and the Bode plot (autopilot.io.plots).

Set LUBBERLINE_EXAMPLE_SMALL=1 for a quick run (fewer, shorter episodes), as the tests do.
"""

from __future__ import annotations

import argparse
import math
import os

import numpy as np

import envs
import plant
from autopilot import tune
from autopilot.io import plots

SMALL = os.environ.get("LUBBERLINE_EXAMPLE_SMALL", "") not in ("", "0")


def simulated_cost(ship: plant.Ship, controller, course_change: float, episodes: int, duration: float,
                   seed: int) -> np.ndarray:
    """J of each of ``episodes`` course changes on the co-simulation (vector env, one batch)."""
    env = envs.CourseKeepingVectorEnv(
        num_envs=episodes, ship=ship, episode_duration=duration,
        scenario=envs.Scenario.fixed(0.0, course_change))
    policy = controller.policy(rudder_limit=env.config.rudder_limit)
    obs, _ = env.reset(seed=seed)
    cost = np.zeros(episodes)
    for _ in range(env.max_episode_steps):
        obs, reward, _, _, _ = env.step(policy(obs))
        cost -= reward
    env.close()
    return cost


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ship", nargs="?", default="mariner", choices=plant.presets.names())
    parser.add_argument("--weight", type=float, default=0.1, help="rudder weight lambda")
    parser.add_argument("--step-deg", type=float, default=20.0, help="course change, deg")
    parser.add_argument("--plot", help="write the J contour and Bode plot to this PNG")
    args = parser.parse_args()

    ship = plant.presets.get(args.ship)
    # a nonlinear characteristic enters the analytic tuning by its linearisation about straight running
    step = math.radians(args.step_deg)  # degrees at the edge only
    result = tune(ship, weight=args.weight, step=step)
    print(result.summary())

    episodes, duration = (2, 200.0) if SMALL else (32, 600.0)
    cost = simulated_cost(plant.presets.get(args.ship), result.controller, step, episodes, duration, seed=7)
    half = 1.96 * cost.std(ddof=1) / math.sqrt(cost.size)
    print(f"\nOn the co-simulation ({episodes} episodes of {duration:g} s, default compass and sea):")
    print(f"  J = {cost.mean():.4g} +- {half:.2g} rad^2 s (95 %), against {result.cost.total:.4g} "
          "predicted for the linear loop with a perfect compass in calm water")

    if args.plot:
        path = plots.save(plots.tuning_figure(result, grid_points=21 if SMALL else 61), args.plot)
        print(f"figure: {path}")


if __name__ == "__main__":
    main()
