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

Results (measured 2026-12-17 on lubberline c63e405: the exact wave forcing and nonlinear roll, the
counter-based random streams, the sampling bins' ratio limit; PPO seeds 0, 1, 2 of 500k steps each;
64 test seeds; J in rad^2 s with 95 % Student-t intervals; steady = the last 300 s; "slope" = steady
true error on deviation over the test seeds; the observer-PD is the PD behind
``autopilot.HeadingObserver``, tuned for the sea)

fixed card (mean |deviation| in the steady window 6.7 deg):

    policy               J                      PPO - PD (paired)          steady |e|   slope
    PD (trusts compass)  16.08 [13.76, 18.41]                              6.68 deg    1.00
    observer-PD          15.24 [13.13, 17.34]                              6.69 deg    1.00
    PD with the card      6.25 [ 4.99,  7.51]                              0.05 deg   -0.00
    PPO seed 0           13.42 [10.84, 16.00]   -2.67 [ -5.15, -0.18]       3.15 deg    0.19
    PPO seed 1           11.93 [ 9.03, 14.84]   -4.15 [ -6.08, -2.22]       2.37 deg    0.31
    PPO seed 2            7.47 [ 6.10,  8.84]   -8.61 [-10.31, -6.91]       1.62 deg    0.26

randomised card, each coefficient +-6 deg per episode (mean |deviation| 7.5 deg):

    PD (trusts compass)  22.10 [16.30, 27.90]                              7.45 deg    1.00
    observer-PD          20.92 [15.73, 26.10]                              7.46 deg    1.00
    PD with nominal card 12.86 [10.43, 15.29]                              4.88 deg    0.40
    PPO seed 0           16.02 [12.77, 19.28]   -6.07 [-10.41, -1.73]      5.49 deg    0.47
    PPO seed 1           15.66 [12.15, 19.17]   -6.44 [-10.17, -2.71]      5.48 deg    0.54
    PPO seed 2           16.53 [13.13, 19.92]   -5.57 [ -9.30, -1.84]      5.47 deg    0.59

Outcome: yes. With the magnetism fixed, PPO learns to steer the TRUE course better than the PD
that trusts the compass, in every seed: it removes 53 to 76 % of the steady error that the
deviation leaves the PD (1.6 to 3.2 deg against 6.7 deg), its J is 2.7 to 8.6 rad^2 s lower
(paired intervals clear of 0; against the observer-PD 1.8 to 7.8 lower, seed 0's interval reaching
0), and the best seed comes within 1.2 rad^2 s of the PD behind a perfectly calibrated compass
(6.25). The observer-PD removes the wave-frequency rudder (0.82 against 1.99 deg/s RMS rudder rate),
not the deviation: its steady error is the PD's. The control shows where the gain comes from: when
the coefficients move every episode, the heading tells only the nominal card's part of the
deviation; PPO learns some of that fixed part (J 15.7 to 16.5 against 22.1 for the PD and 12.9 for
the PD given the nominal card) but its steady error stays at 5.5 deg and follows each episode's
deviation (slope 0.47 to 0.59, against 0.19 to 0.31 with the card fixed).

Reproducibility: a training is deterministic for a given seed and simulation code, but the
learning amplifies last-bit changes of the simulation. Earlier physics (the wave forcing held at
mid-step and aliased at dt = 1 s, linear roll damping, the per-ship numpy Generators; lubberline
6ff8a80) gave the PD 15.03 and 20.06, PPO 7.02, 6.21, 10.39 (fixed) and 15.89, 12.20, 16.32
(randomised), the calibrated PD 6.16: the same picture, a seed-to-seed spread of the same size.
Not shown here: whether longer training closes the remaining gap to the calibrated PD, and the
heeling error's share in heavier seas (J 1 in both cards; the default moderate sea).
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
