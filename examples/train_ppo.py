"""Train PPO (Stable-Baselines3, CPU) to steer the Mariner and compare it with the tuned PD autopilot.

The agent trains on ``lubberline/CourseKeeping-v0`` through :class:`envs.sb3.SB3VecEnv` (SB3's
VecEnv over the native, batched numpy vector env: all ships stepped in one call), behind SB3's
VecNormalize (observations and rewards scaled by running statistics: the rate of turn is
~1e-3 rad/s, the course error ~0.1-0.5 rad) and VecMonitor (episode returns). Every
``--eval-every`` steps the current deterministic policy is evaluated on fixed validation seeds
(the learning curve); at the end the policy and the normalisation statistics are saved, and the
agent and the PD autopilot tuned by ``autopilot.tune`` for the same ship and lambda (run as a
policy, trusting the compass) are evaluated on the same test seeds with
:func:`envs.evaluation.evaluate`: mean J with a 95 % Student-t interval each, and the paired
difference.

Usage (2 CPU cores)::

    python examples/train_ppo.py                     # the default budget: 500k steps, 1.5 to 2.5 min
    python examples/train_ppo.py --timesteps 20000 --eval-seeds 8 --out /tmp/ppo     # a quick look
    python examples/train_ppo.py --card 1,8,-6,3,1,1 --randomise-deviation 6  # other deviation cards;
        # examples/fixed_magnetism_experiment.py is the experiment built on these options

Budget. ``--timesteps`` 500 000 environment steps (16 ships x 52 episodes of 600 s at dt = 1 s),
PPO rollouts of 16 x 256 steps, 10 epochs of minibatches of 256, an MLP of 64 x 64, torch on one
thread: 84 to 86 s of training measured on the 2-core machine (two trainings side by side),
up to 9 minutes when the cores were shared with other heavy work. A training is deterministic
for a given ``--seed`` and simulation code; results differ between seeds (and after last-bit
changes of the simulation, by as much).

Measured (default env, 64 test seeds, 95 % Student-t intervals; 2026-12-17, on the seaway physics of
plant.seaway: the waves integrated exactly, roll damped linearly and quadratically; the PD is Kp 3.58,
Td 11.8 s, J = 6.80 [5.51, 8.09]; training 543 to 773 s on the machine shared with other work):

    seed 0: PPO J = 5.74 [4.48, 6.99]; PPO - PD = -1.06 [-1.40, -0.72] (paired)
    seed 1: PPO J = 5.63 [4.43, 6.84]; PPO - PD = -1.17 [-1.49, -0.85]
    seed 2: PPO J = 8.89 [7.12, 10.67]; PPO - PD = +2.09 [+1.39, +2.80]

So PPO steers better than the analytically tuned PD on J in two seeds of three, with 23 to 45 % of
the PD's rudder effort (int lambda delta^2 0.20 to 0.40 against 0.89 rad^2 s) and a smaller steady
true error in those two (1.1 to 1.2 deg against 2.4 deg: the default env's deviation card (A 0.5,
B 3, C -2, D 1.5, E 0.5 deg) is the same in every episode, and the agent learns part of it: its
slope of the steady true error on the deviation is 0.09 and 0.36, the PD's 1.0); the third seed
learned little of the card (slope 0.87) and loses on the turn. On the earlier physics (held
mid-step wave forcing, linear roll damping) the same seeds gave 7.72, 5.96 and 6.10 against the PD's
7.27: the spread between seeds is the spread between such runs.
examples/fixed_magnetism_experiment.py makes the point with a larger deviation.

Outputs in ``--out``: ``ppo_course_keeping.zip`` (the SB3 model), ``vecnormalize.pkl`` (its
observation statistics: load with ``VecNormalize.load`` and pass to ``envs.sb3.sb3_policy``),
``learning_curve.png`` and ``results.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # headless: the figure goes to a PNG
import matplotlib.pyplot as plt
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

import autopilot
import envs
from envs.evaluation import Evaluation, evaluate, paired_difference
from envs.sb3 import make_sb3_vec_env, sb3_policy

DEFAULT_TIMESTEPS = 500_000
SMALL = os.environ.get("LUBBERLINE_EXAMPLE_SMALL") == "1"
"""LUBBERLINE_EXAMPLE_SMALL=1 (the examples' smoke test): a tiny budget, short episodes, few seeds."""
SMALL_DEFAULTS = {"timesteps": 1024, "eval_seeds": 3, "eval_every": 1024, "episode_steps": 48}
VALIDATION_SEED0 = 100_000  # learning-curve episodes
TEST_SEED0 = 200_000  # final comparison episodes (never seen during training or validation)


def pd_policy(env_keywords: dict[str, Any]) -> tuple[Any, autopilot.TuningResult]:
    """The PD autopilot tuned analytically for the env's ship and lambda, as a policy."""
    config = envs.CourseKeepingConfig.from_keywords(**env_keywords)
    tuned = autopilot.tune(config.ship, weight=config.weight)
    return tuned.controller.policy(rudder_limit=config.rudder_limit), tuned


class LearningCurve(BaseCallback):
    """Evaluate the deterministic policy on fixed seeds every ``every`` steps (mean J and interval)."""

    def __init__(self, every: int, seeds: list[int], env_keywords: dict[str, Any]) -> None:
        super().__init__()
        self.every = every
        self.seeds = seeds
        self.env_keywords = env_keywords
        self.points: list[dict[str, float]] = []
        self._next = 0

    def _evaluate(self) -> None:
        normalizer = self.model.get_env()
        ev = evaluate(sb3_policy(self.model, normalizer=normalizer), self.seeds, **self.env_keywords)
        low, high = ev.cost_interval() if len(self.seeds) > 1 else (ev.mean_cost, ev.mean_cost)
        steady = float(np.degrees(np.abs(ev.steady_error)).mean())
        self.points.append({"timesteps": int(self.num_timesteps), "mean_J": ev.mean_cost, "low": low,
                            "high": high, "steady_abs_error_deg": steady})

    def _on_training_start(self) -> None:
        self._evaluate()
        self._next = self.every

    def _on_rollout_end(self) -> None:
        if self.num_timesteps >= self._next:
            self._evaluate()
            self._next += self.every

    def _on_step(self) -> bool:
        return True


class EpisodeReturns(BaseCallback):
    """Collect the training episodes' returns from VecMonitor's ``info["episode"]``."""

    def __init__(self) -> None:
        super().__init__()
        self.points: list[tuple[int, float]] = []

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if "episode" in info:
                self.points.append((int(self.num_timesteps), float(info["episode"]["r"])))
        return True


def deviation_slope(ev: Evaluation) -> float:
    """Least-squares slope of the steady true error on the deviation over the seeds (PD: about 1)."""
    d = ev.steady_deviation - ev.steady_deviation.mean()
    return float(d @ (ev.steady_error - ev.steady_error.mean()) / (d @ d))


def describe(ev: Evaluation) -> dict[str, float]:
    """The numbers results.json keeps for one evaluation."""
    low, high = ev.cost_interval()
    return {
        "mean_J": ev.mean_cost, "J_low": low, "J_high": high, "mean_return": ev.mean_return,
        "int_e2": float(ev.cost_error.mean()), "int_lambda_delta2": float(ev.cost_rudder.mean()),
        "rms_error_deg": float(np.degrees(ev.rms_error).mean()),
        "max_error_deg": float(np.degrees(ev.max_error).mean()),
        "steady_abs_error_deg": float(np.degrees(np.abs(ev.steady_error)).mean()),
        "steady_rms_deg": float(np.degrees(ev.steady_rms).mean()),
        "steady_abs_deviation_deg": float(np.degrees(np.abs(ev.steady_deviation)).mean()),
        "steady_error_on_deviation_slope": deviation_slope(ev),
    }


def plot(curve: list[dict[str, float]], episodes: list[tuple[int, float]], pd_j: float, title: str,
         path: Path) -> None:
    """Learning curve: validation mean J (with its interval) and training episodes' J, PD's J as a line."""
    fig, ax = plt.subplots(figsize=(7.0, 4.0), layout="constrained")
    if episodes:
        t, r = np.array(episodes).T
        ax.plot(t, -r, ".", ms=2, color="0.7", label="training episodes (J = -return)")
    steps = [p["timesteps"] for p in curve]
    ax.fill_between(steps, [p["low"] for p in curve], [p["high"] for p in curve], color="tab:blue", alpha=0.2)
    ax.plot(steps, [p["mean_J"] for p in curve], "o-", color="tab:blue", ms=3,
            label="PPO, validation seeds (mean J, 95 % CI)")
    ax.axhline(pd_j, color="tab:red", ls="--", label=f"tuned PD on the same seeds (J = {pd_j:.3g})")
    ax.set_yscale("log")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("J = int (e_true^2 + lambda delta^2) dt  [rad^2 s]")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=120)
    plt.close(fig)


@dataclass
class Trained:
    """A trained agent: the SB3 model, its frozen observation normaliser, the curves, the training time."""

    model: PPO
    normalizer: VecNormalize
    curve: list[dict[str, float]]
    episodes: list[tuple[int, float]]
    seconds: float

    def policy(self) -> Any:
        """The deterministic agent as a policy for envs.evaluation."""
        return sb3_policy(self.model, normalizer=self.normalizer)


def train(timesteps: int, n_envs: int, seed: int, validation: list[int], eval_every: int,
          env_keywords: dict[str, Any]) -> Trained:
    """PPO on the env through the SB3 adapter, behind VecMonitor and VecNormalize."""
    # Rollout length per ship: 256, or less for a small budget (a multiple of 16, so that the rollout
    # of 16 ships divides into minibatches of 256 and small budgets still make updates).
    n_steps = 256 if timesteps >= 256 * n_envs else max(16, (timesteps // n_envs) // 16 * 16)
    venv = VecNormalize(VecMonitor(make_sb3_vec_env(n_envs, **env_keywords)), norm_obs=True, norm_reward=True,
                        gamma=0.99)
    model = PPO("MlpPolicy", venv, n_steps=n_steps, batch_size=min(256, n_steps * n_envs), n_epochs=10,
                gamma=0.99, gae_lambda=0.95, learning_rate=3e-4, clip_range=0.2, ent_coef=0.0,
                policy_kwargs={"net_arch": [64, 64], "log_std_init": -1.0}, seed=seed, device="cpu",
                verbose=0)
    curve = LearningCurve(eval_every, validation, env_keywords)
    episodes = EpisodeReturns()
    start = time.perf_counter()
    model.learn(total_timesteps=timesteps, callback=[curve, episodes])
    seconds = time.perf_counter() - start
    curve._evaluate()  # the final point
    venv.training = False  # freeze the statistics for evaluation
    return Trained(model, venv, curve.points, episodes.points, seconds)


def run(timesteps: int = DEFAULT_TIMESTEPS, n_envs: int = 16, seed: int = 0, eval_seeds: int = 64,
        eval_every: int = 25_000, out: Path | str = "ppo_output", env_keywords: dict[str, Any] | None = None,
        title: str = "PPO on lubberline/CourseKeeping-v0", threads: int = 1, verbose: bool = True,
        baselines: dict[str, Any] | None = None) -> dict[str, Any]:
    """Train, save, evaluate against the tuned PD (and any other ``baselines``); return the results.

    Parameters
    ----------
    timesteps : int
        Training budget in environment steps (all ships together).
    n_envs : int
        Ships in the training vector env.
    seed : int
        Seed of PPO (torch) and of the training env (sub-environment i: seed + i).
    eval_seeds : int
        Number of validation seeds (learning curve) and of test seeds (final comparison).
    eval_every : int
        Steps between validation evaluations.
    out : path
        Output directory (created); results.json, the model, the normaliser and the figure go there.
    env_keywords : dict, optional
        Configuration of the env (see envs.CourseKeepingEnv); the same for training and evaluation.
    title : str
        Title of the figure.
    threads : int
        torch threads.
    baselines : dict of name -> policy, optional
        More policies to evaluate on the test seeds beside PPO and the PD.
    """
    torch.set_num_threads(threads)
    env_keywords = dict(env_keywords or {})
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    validation = list(range(VALIDATION_SEED0, VALIDATION_SEED0 + eval_seeds))
    test = list(range(TEST_SEED0, TEST_SEED0 + eval_seeds))
    trained = train(timesteps, n_envs, seed, validation, eval_every, env_keywords)
    trained.model.save(out / "ppo_course_keeping.zip")
    trained.normalizer.save(str(out / "vecnormalize.pkl"))

    agent = evaluate(trained.policy(), test, **env_keywords)
    pd, tuned = pd_policy(env_keywords)
    baseline = evaluate(pd, test, **env_keywords)
    diff, diff_low, diff_high = paired_difference(agent, baseline)
    pd_validation = evaluate(pd, validation, **env_keywords)
    plot(trained.curve, trained.episodes, pd_validation.mean_cost, title, out / "learning_curve.png")
    results: dict[str, Any] = {
        "timesteps": int(trained.model.num_timesteps), "budget": timesteps, "n_envs": n_envs, "seed": seed,
        "train_seconds": trained.seconds, "env_keywords": {k: repr(v) for k, v in env_keywords.items()},
        "pd": {"gain": tuned.gain, "derivative_time": tuned.derivative_time, **describe(baseline)},
        "ppo": describe(agent), "ppo_minus_pd": {"mean": diff, "low": diff_low, "high": diff_high},
        "test_seeds": [test[0], test[-1]], "learning_curve": trained.curve,
    }
    others = {}
    for name, policy in (baselines or {}).items():
        ev = evaluate(policy, test, **env_keywords)
        others[name] = ev
        d, lo, hi = paired_difference(agent, ev)
        results.setdefault("baselines", {})[name] = {**describe(ev), "ppo_minus_this": {"mean": d, "low": lo,
                                                                                        "high": hi}}
    (out / "results.json").write_text(json.dumps(results, indent=2))
    if verbose:
        print(f"trained {trained.model.num_timesteps} steps in {trained.seconds:.0f} s ({n_envs} ships); "
              f"saved to {out}")
        print(agent.summary("PPO"))
        print(baseline.summary(f"PD (Kp {tuned.gain:.3g}, Td {tuned.derivative_time:.3g} s)"))
        for name, ev in others.items():
            print(ev.summary(name))
        print(f"PPO - PD: mean J difference {diff:+.4g} [95% CI {diff_low:+.4g}, {diff_high:+.4g}] rad^2 s "
              f"(paired, {len(test)} test seeds)")
        slopes = ", ".join(f"{name} {deviation_slope(ev):.3f}" for name, ev in others.items())
        print(f"slope of the steady true error on the deviation: PPO {deviation_slope(agent):.3f}, PD "
              f"{deviation_slope(baseline):.3f}" + (f", {slopes}" if slopes else ""))
    return results


def parse_card(text: str) -> tuple[float, ...]:
    """"A,B,C,D,E[,J]" (deg, J ratio) -> a tuple for the env's deviation_card."""
    values = tuple(float(v) for v in text.split(","))
    if len(values) not in (5, 6):
        raise argparse.ArgumentTypeError(f"--card needs 5 or 6 comma-separated numbers, got {text!r}")
    return values


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    small = SMALL_DEFAULTS if SMALL else {}
    parser.add_argument("--timesteps", type=int, default=small.get("timesteps", DEFAULT_TIMESTEPS),
                        help="training budget, env steps")
    parser.add_argument("--envs", type=int, default=16, help="ships in the training vector env")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--eval-seeds", type=int, default=small.get("eval_seeds", 64),
                        help="validation and test episodes each")
    parser.add_argument("--eval-every", type=int, default=small.get("eval_every", 25_000),
                        help="steps between learning-curve points")
    parser.add_argument("--episode-steps", type=int, default=small.get("episode_steps"),
                        help="episode length (default 600)")
    parser.add_argument("--card", type=parse_card, default=None,
                        help="deviation card A,B,C,D,E[,J] in deg (default: the env's)")
    parser.add_argument("--randomise-deviation", type=float, default=0.0, metavar="DEG",
                        help="move each coefficient A..E by U(-DEG, DEG) every episode (0: fixed magnetism)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--out", type=Path, default=Path("ppo_output"))
    args = parser.parse_args(argv)
    keywords: dict[str, Any] = {}
    if args.episode_steps is not None:
        keywords["episode_steps"] = args.episode_steps
    if args.card is not None:
        keywords["deviation_card"] = args.card
    if args.randomise_deviation:
        keywords["randomise"] = envs.Randomisation(deviation=math.radians(args.randomise_deviation))
    return run(timesteps=args.timesteps, n_envs=args.envs, seed=args.seed, eval_seeds=args.eval_seeds,
               eval_every=args.eval_every, out=args.out, env_keywords=keywords, threads=args.threads)


if __name__ == "__main__":
    main()
