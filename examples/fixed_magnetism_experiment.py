"""The experiment the PD cannot win: can PPO learn a fixed compass deviation and steer the TRUE course?

The PD autopilot trusts the compass: it holds the compass heading on the ordered course, so it
leaves a steady TRUE course error equal to the deviation at that heading. Deviation is a function
of the compass heading, and the observation holds sin and cos of the compass heading; when the
ship's magnetism is the same in every episode, that function is the same too, and an agent
rewarded on the TRUE error could learn to offset it. Does it, in a few minutes of PPO?

Two conditions, each trained and evaluated by ``train_ppo.run`` (same budget, seeds, PPO settings):

- ``fixed``: an uncompensated-compass card, A 1, B 8, C -6, D 3, E 1 deg (J 1), the same in every
  episode (deviation from -12.3 to +8.7 deg over the compass card);
- ``randomised`` (the control): the same card with every coefficient A..E moved by U(-6, 6) deg at
  each episode (``envs.Randomisation(deviation=6 deg)``), so the heading no longer tells the
  deviation.

Beside PPO and the tuned PD, a third policy shows the room there is: the same PD fed the compass
course error corrected by the nominal card's exact deviation (``compass.exact_deviation`` at the
compass heading), i.e. a PD behind a perfectly calibrated compass in ``fixed`` (and behind the
nominal card only in ``randomised``). Reported per condition (64 test seeds, 95 % Student-t
intervals): mean J of each, the paired difference PPO - PD, the mean steady |true error| (last
300 s of each 600 s episode) beside the mean |deviation| there, and the least-squares slope of the
steady true error on the deviation over the seeds (1 for a compass-trusting PD; 0 for a policy
that removes the deviation).

Run (2 cores; about 3 to 5 minutes for both conditions at the default 500k steps each)::

    python examples/fixed_magnetism_experiment.py [--timesteps 500000] [--seed 0] [--only fixed]

What it measured, per PPO seed, beside the three PDs: docs/results/reinforcement-learning.md.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # train_ppo beside this file

from train_ppo import DEFAULT_TIMESTEPS, SMALL, SMALL_DEFAULTS, pd_policy, run

import compass
import envs
from compass.frames import wrap_angle

CARD = (1.0, 8.0, -6.0, 3.0, 1.0, 1.0)
"""The fixed deviation card: A, B, C, D, E in degrees, J (heeling coefficient) ratio."""

RANDOMISE_DEG = 6.0
"""Half-width of the per-episode change of each coefficient in the control condition, deg."""

class CardCorrectedPD:
    """The PD autopilot steering the compass course corrected by a known deviation card.

    The true course error is e = psi - psi_ref = obs[0] + deviation(z), z the magnetic compass
    heading (from obs[3], obs[4] minus the declination), up to the heeling error and noise.
    """

    def __init__(self, pd: Any, coefficients: tuple[float, ...], declination: float) -> None:
        self.pd = pd
        self.coefficients = coefficients
        self.declination = declination

    def reset(self) -> None:
        if callable(getattr(self.pd, "reset", None)):
            self.pd.reset()

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.array(obs, dtype=np.float64)
        z = wrap_angle(np.arctan2(obs[:, 3], obs[:, 4]) - self.declination)
        obs[:, 0] = wrap_angle(obs[:, 0] + compass.exact_deviation(self.coefficients, z, reference="compass"))
        return self.pd(obs)


def conditions() -> dict[str, dict[str, Any]]:
    """The env keywords of the two conditions."""
    return {
        "fixed": {"deviation_card": CARD},
        "randomised": {"deviation_card": CARD,
                       "randomise": envs.Randomisation(deviation=math.radians(RANDOMISE_DEG))},
    }


def table(results: dict[str, Any]) -> str:
    """The write-up's table for one condition: J, PPO - PD, steady |true error| and slope per policy."""
    rows = [("PD (trusts compass)", results["pd"], None)]
    if "observer_pd" in results:
        rows.append(("observer-PD", results["observer_pd"], None))
    rows += [(name, r, None) for name, r in results.get("baselines", {}).items()]
    rows.append((f"PPO seed {results['seed']}", results["ppo"], results["ppo_minus_pd"]))
    lines = [f"    {'policy':<21}{'J':<23}{'PPO - PD (paired)':<27}{'steady |e|':<13}slope"]
    for name, r, diff in rows:
        j = f"{r['mean_J']:5.2f} [{r['J_low']:5.2f}, {r['J_high']:5.2f}]"
        d = "" if diff is None else f"{diff['mean']:+5.2f} [{diff['low']:+5.2f}, {diff['high']:+5.2f}]"
        lines.append(f"    {name:<21}{j:<23}{d:<27}{r['steady_abs_error_deg']:4.2f} deg    "
                     f"{r['steady_error_on_deviation_slope']:4.2f}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    small = SMALL_DEFAULTS if SMALL else {}
    parser.add_argument("--timesteps", type=int, default=small.get("timesteps", DEFAULT_TIMESTEPS),
                        help="training budget per condition")
    parser.add_argument("--eval-seeds", type=int, default=small.get("eval_seeds", 64))
    parser.add_argument("--eval-every", type=int, default=small.get("eval_every", 50_000))
    parser.add_argument("--episode-steps", type=int, default=small.get("episode_steps"),
                        help="episode length (default 600)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--only", choices=("fixed", "randomised"), default=None, help="run one condition")
    parser.add_argument("--out", type=Path, default=Path("fixed_magnetism_output"))
    args = parser.parse_args(argv)
    summary = {}
    for name, keywords in conditions().items():
        if args.only is not None and name != args.only:
            continue
        if args.episode_steps is not None:
            keywords["episode_steps"] = args.episode_steps
        print(f"--- condition {name}: {keywords}")
        config = envs.CourseKeepingConfig.from_keywords(**keywords)
        pd, _ = pd_policy(keywords)
        corrected = CardCorrectedPD(pd, config.nominal_coefficients, config.field.declination)
        summary[name] = run(timesteps=args.timesteps, seed=args.seed, eval_seeds=args.eval_seeds,
                            eval_every=args.eval_every, out=args.out / name, env_keywords=keywords,
                            title=f"PPO, deviation card {CARD} deg, {name}",
                            baselines={"PD with the card": corrected})
        print(f"condition {name} (mean |deviation| in the steady window "
              f"{summary[name]['pd']['steady_abs_deviation_deg']:.2f} deg):")
        print(table(summary[name]))
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


if __name__ == "__main__":
    main()
