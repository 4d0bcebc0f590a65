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

Results (measured 2026-12-13 on the compiled step of envs/kernel.py, HEAD 6ff8a80; PPO seeds 0,
1, 2; 64 test seeds; J in rad^2 s with 95 % Student-t intervals; steady = the last 300 s; "slope"
= steady true error on deviation over the test seeds)

fixed card (mean |deviation| in the steady window 6.1 to 6.4 deg):

    policy               J                      PPO - PD (paired)          steady |e|   slope
    PD (trusts compass)  15.03 [12.77, 17.29]                               6.27 deg    1.00
    PD with the card      6.16 [ 4.81,  7.51]                               0.11 deg    0.01
    PPO seed 0            7.02 [ 5.64,  8.40]   -8.01 [ -9.60, -6.43]       1.62 deg    0.24
    PPO seed 1            6.21 [ 4.91,  7.51]   -8.82 [-10.73, -6.91]       1.26 deg    0.08
    PPO seed 2           10.39 [ 8.33, 12.46]   -4.64 [ -6.09, -3.18]       2.92 deg    0.41

randomised card, each coefficient +-6 deg per episode (mean |deviation| 6.6 to 6.8 deg):

    PD (trusts compass)  20.06 [15.69, 24.42]                               6.81 deg    1.00
    PD with nominal card 12.07 [10.11, 14.03]                               4.75 deg    0.38
    PPO seed 0           15.89 [12.68, 19.10]   -4.17 [ -7.99, -0.34]       5.91 deg    0.55
    PPO seed 1           12.20 [10.22, 14.17]   -7.86 [-11.65, -4.07]       4.97 deg    0.43
    PPO seed 2           16.32 [12.86, 19.78]   -3.74 [ -7.86, +0.38]       6.52 deg    0.55

Outcome: yes. With the magnetism fixed, PPO learns to steer the TRUE course better than the PD
that trusts the compass, in every seed: it removes 53 to 80 % of the steady error that the
deviation leaves the PD (1.3 to 2.9 deg against 6.3 deg), its J is 4.6 to 8.8 rad^2 s lower
(paired intervals well clear of 0), and it comes within 0.05 to 4.2 rad^2 s of the PD behind a
perfectly calibrated compass (6.16), with 15 to 46 % of its rudder effort. The control shows
where the gain comes from: when the coefficients move every episode, the heading tells only the
nominal card's part of the deviation; PPO still learns some of that fixed part (J 12.2 to 16.3
against 20.1 for the PD and 12.1 for the PD given the nominal card; one seed's paired interval
reaches 0) but its steady error stays at 5.0 to 6.5 deg and follows each episode's deviation
(slope 0.43 to 0.55, against 0.08 to 0.41 with the card fixed).

Reproducibility: a training is deterministic for a given seed and simulation code, but the
learning amplifies last-bit changes of the simulation: the same seeds on the numpy step (before
envs/kernel.py, whose noise streams differ after each ship's first episode and whose observed sin
and cos of the heading differ in the last bit; the PD's numbers are unchanged) gave PPO J 8.31,
6.90, 9.12 (fixed) and 14.44, 11.80, 14.87 (randomised); an hour before that, 6.68, 9.30, 7.10
and 16.22, 13.37, 13.31: the same picture, seed-to-seed spread of the same size. Not shown here:
whether longer training closes the remaining gap to the calibrated PD, and the heeling error's
share in heavier seas (J 1 in both cards; the default moderate sea).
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
