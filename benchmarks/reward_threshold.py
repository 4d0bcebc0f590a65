"""Benchmark: the registered ids' reward_threshold, from the tuned PD autopilot's mean episode return.

For each registered id (envs.ENV_ID, envs.ROUGH_ENV_ID) the PD autopilot tuned analytically for the
id's ship and lambda (``autopilot.tune``, the baseline of the environments' reward) sails the
episodes of seeds 0..999 (``envs.evaluate``: sub-environment i seeded with i, the single
environment's ``reset(seed=i)`` episode), and the script prints its mean return with the 95 %
Student-t interval, the threshold it gives (``FACTOR`` times the mean return, rounded to 0.01: a
policy whose mean cost J is within 10 % of the tuned PD's has learnt the environment) and the
registered one.

Run: ``python benchmarks/reward_threshold.py [--seeds N]`` (a few seconds once the step is compiled).
The figures are statistics of fixed seeds, not timings: the machine's load does not change them.
"""

from __future__ import annotations

import argparse

import gymnasium

import autopilot
import envs

FACTOR = 1.1
"""The threshold is FACTOR times the tuned PD's mean return (returns are negative: 10 % more cost)."""

SEEDS = 1000
"""Episodes (seeds 0..SEEDS - 1)."""


def pd_mean_return(env_id: str, seeds: int = SEEDS) -> tuple[float, float, float]:
    """Mean return of the analytically tuned PD over seeds 0..seeds-1 of ``env_id``, and its 95 % interval.

    Parameters
    ----------
    env_id : str
        A registered id.
    seeds : int, optional
        Number of episodes.

    Returns
    -------
    tuple of three floats
        The mean return and its interval's low and high ends, rad^2 s.
    """
    keywords = dict(gymnasium.spec(env_id).kwargs)
    config = envs.CourseKeepingConfig.from_keywords(**keywords)
    tuned = autopilot.tune(config.ship, weight=config.weight)
    ev = envs.evaluate(tuned.controller.policy(rudder_limit=config.rudder_limit), range(seeds), **keywords)
    return envs.mean_interval(ev.returns)


def threshold(mean_return: float) -> float:
    """The reward_threshold a mean return gives: FACTOR times it, rounded to 0.01."""
    return round(FACTOR * mean_return, 2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=SEEDS, help="episodes (seeds 0..N-1)")
    args = parser.parse_args()
    for env_id in (envs.ENV_ID, envs.ROUGH_ENV_ID):
        mean, low, high = pd_mean_return(env_id, args.seeds)
        registered = gymnasium.spec(env_id).reward_threshold
        print(f"{env_id}: tuned PD mean return {mean:.4f} rad^2 s [95% CI {low:.4f}, {high:.4f}] over "
              f"{args.seeds} seeds; threshold {FACTOR:g} x mean = {threshold(mean):.2f} (registered "
              f"{registered})")


if __name__ == "__main__":
    main()
