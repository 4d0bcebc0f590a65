"""PPO on ``lubberline/TrackKeeping-v0`` against the track controller (ILOS + PD) on the same cost.

The agent is trained as examples/train_ppo.py trains it on CourseKeeping (its :func:`train_ppo.train`:
SB3's PPO through :class:`envs.sb3.SB3VecEnv`, behind VecMonitor and VecNormalize, the same PPO
settings), on the registered track-keeping env (a straight track per episode, the ship started up to
two ship lengths off it, a current of up to 0.5 m/s from any side, the moderate sea). Every policy
is scored on the same test seeds by :func:`envs.evaluate` on envs.TrackKeepingVectorEnv, so each
seed is the same episode (the same track, offset, current, waves and sensor noise) for every
policy: paired differences. J is the env's whole cost, ``-return``: the course error from the
leg's bearing and the rudder (rad^2 s, CourseKeeping's) plus the cross-track term
``track_weight * integral (e / L)^2 dt``; the cross-track RMS is solved from that term.

Policies compared:

- PPO, one training per ``--seed``;
- the track controller: ILOS guidance (the track helper's, in autopilot) feeding the PD tuned
  analytically for the ship (``autopilot.tune``);
- the heading-mode PD: the same PD holding the leg's bearing (no position feedback), to show what
  the position is worth.

The budget is small (``--timesteps``, default 300 000 steps per seed, 31 episodes of each of the 16
ships: minutes on 2 cores; CourseKeeping's trainings take 500 000); the comparison says so beside its
table (docs/results/reinforcement-learning.md).

Usage::

    python examples/track_ppo.py --seeds 0 1 2 --out track_ppo
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))  # train_ppo beside this file

from train_ppo import SMALL, LearningCurve, registered_keywords, train

import autopilot
import envs
from envs.evaluation import Evaluation, evaluate, mean_interval

ENV_ID = "lubberline/TrackKeeping-v0"
DEFAULT_TIMESTEPS = 300_000
VALIDATION_SEED0 = 100_000
TEST_SEED0 = 200_000


def track_evaluate(policy: Any, seeds: list[int], **keywords: Any) -> Evaluation:
    """:func:`envs.evaluate` on the track-keeping vector env."""
    return evaluate(policy, seeds, vector_env=envs.TrackKeepingVectorEnv, **keywords)


class TrackCurve(LearningCurve):
    """The learning curve on the track-keeping env: J = -return (the cross-track term included)."""

    def _evaluate(self) -> None:
        normalizer = self.model.get_env()
        agent = envs.sb3_policy(self.model, normalizer=normalizer)
        ev = track_evaluate(agent, self.seeds, **self.env_keywords)
        j = -ev.returns
        mean, low, high = mean_interval(j) if len(j) > 1 else (float(j[0]),) * 3
        self.points.append({"timesteps": int(self.num_timesteps), "mean_J": mean, "low": low, "high": high,
                            "steady_abs_error_deg": float(np.degrees(np.abs(ev.steady_error)).mean())})


class CourseKeepingColumns:
    """A CourseKeeping policy (observations (N, 6)) on the track env: it reads the first six columns."""

    def __init__(self, policy: Any) -> None:
        self.policy = policy

    def reset(self) -> None:
        """Reset the policy's state (the PD's derivative filter), if it has one."""
        if callable(getattr(self.policy, "reset", None)):
            self.policy.reset()

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.policy(obs[:, :envs.cosim.OBS_SIZE])


def figures(ev: Evaluation, config: envs.CourseKeepingConfig, track: Any) -> dict[str, Any]:
    """J (whole, with its interval), its parts and the cross-track RMS solved from the track term."""
    j = -ev.returns
    mean, low, high = mean_interval(j)
    track_cost = j - ev.cost
    duration = ev.duration
    rms = track.track_scale * np.sqrt(np.maximum(track_cost, 0.0) / (track.track_weight * duration))
    return {"J": j, "mean_J": mean, "J_low": low, "J_high": high,
            "course_and_rudder": float(ev.cost.mean()), "cross_track_term": float(track_cost.mean()),
            "cross_track_rms_m": float(np.sqrt(np.mean(rms ** 2)))}


def paired(a: dict[str, Any], b: dict[str, Any]) -> tuple[float, float, float]:
    """Mean of J_a - J_b over the common seeds with its paired 95 % interval."""
    return mean_interval(a["J"] - b["J"])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="PPO training seeds")
    p.add_argument("--timesteps", type=int, default=1024 if SMALL else DEFAULT_TIMESTEPS)
    p.add_argument("--eval-seeds", type=int, default=3 if SMALL else 32)
    p.add_argument("--eval-every", type=int, default=1024 if SMALL else 25_000)
    p.add_argument("--episode-steps", type=int, default=48 if SMALL else None,
                   help="steps per episode (default the env's: 600 s)")
    p.add_argument("--out", type=Path, default=Path("track_ppo"))
    p.add_argument("--evaluate-only", action="store_true", help="load the saved agents, do not train")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    keywords = registered_keywords(ENV_ID)
    if args.episode_steps is not None:
        keywords["episode_steps"] = args.episode_steps
    args.out.mkdir(parents=True, exist_ok=True)
    validation = list(range(VALIDATION_SEED0, VALIDATION_SEED0 + args.eval_seeds))
    test = list(range(TEST_SEED0, TEST_SEED0 + args.eval_seeds))
    probe = envs.TrackKeepingVectorEnv(num_envs=1, **keywords)
    config, track = probe.config, probe.track
    probe.close()

    agents: dict[int, Any] = {}
    log: dict[str, Any] = {"env_id": ENV_ID, "budget": args.timesteps, "test_seeds": [test[0], test[-1]],
                           "trainings": {}}
    for seed in args.seeds:
        where = args.out / f"seed{seed}"
        where.mkdir(exist_ok=True)
        if args.evaluate_only:
            from stable_baselines3 import PPO
            from stable_baselines3.common.vec_env import VecNormalize

            model = PPO.load(where / "ppo_track_keeping.zip", device="cpu")
            normalizer = VecNormalize.load(str(where / "vecnormalize.pkl"),
                                           envs.make_sb3_vec_env(1, env_id=ENV_ID, **keywords))
            normalizer.training = False
            agents[seed] = envs.sb3_policy(model, normalizer=normalizer)
            continue
        start = time.perf_counter()
        trained = train(args.timesteps, 16, seed, validation, args.eval_every, keywords, ENV_ID, TrackCurve)
        trained.model.save(where / "ppo_track_keeping.zip")
        trained.normalizer.save(str(where / "vecnormalize.pkl"))
        log["trainings"][seed] = {"seconds": time.perf_counter() - start, "curve": trained.curve}
        (where / "curve.json").write_text(json.dumps(trained.curve, indent=2))
        agents[seed] = trained.policy()
        print(f"seed {seed}: trained {trained.model.num_timesteps} steps in {trained.seconds:.0f} s",
              flush=True)

    tuned = autopilot.tune(config.ship, weight=config.weight)
    pd = tuned.controller.policy(rudder_limit=config.rudder_limit)
    baselines = {"heading-mode PD": CourseKeepingColumns(pd)}
    try:
        from autopilot.control.guidance import track_policy
    except ImportError:  # an installation without the track controller: the heading-mode PD alone
        print("autopilot.control.guidance is not available: the ILOS + PD baseline is left out")
    else:
        baselines["ILOS + PD"] = track_policy(config.ship, tuned.controller, "track", track.turn_radius,
                                              track.track_scale, config.dt)
    results = {name: figures(track_evaluate(pol, test, **keywords), config, track)
               for name, pol in baselines.items()}
    rows = []
    reference = "ILOS + PD" if "ILOS + PD" in results else "heading-mode PD"
    for name, r in results.items():
        rows.append(f"| {name} | {r['mean_J']:.3g} [{r['J_low']:.3g}, {r['J_high']:.3g}] | "
                    f"{r['cross_track_rms_m']:.0f} | |")
    for seed, pol in agents.items():
        r = figures(track_evaluate(pol, test, **keywords), config, track)
        d, lo, hi = paired(r, results[reference])
        results[f"PPO seed {seed}"] = r | {"minus_reference": (d, lo, hi)}
        rows.append(f"| PPO seed {seed} | {r['mean_J']:.3g} [{r['J_low']:.3g}, {r['J_high']:.3g}] | "
                    f"{r['cross_track_rms_m']:.0f} | {d:+.3g} [{lo:+.3g}, {hi:+.3g}] |")
    head = (f"| policy ({len(test)} test seeds {test[0]}-{test[-1]}) | J = -return, rad^2 s [95 % CI] | "
            f"cross-track RMS, m | J - J({reference}), paired |\n|---|---|---|---|")
    table = "\n".join([head, *rows])
    print(table)
    log["results"] = {k: {kk: (vv.tolist() if isinstance(vv, np.ndarray) else vv) for kk, vv in v.items()}
                      for k, v in results.items()}
    log["table"] = table
    (args.out / "results.json").write_text(json.dumps(log, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
