"""PPO from Ray RLlib on the native vector environment (the recipe: its config and env id).

RLlib's env runners build their environments themselves, each in its own process, so they name
the environment by a string. The id is ``"envs:lubberline/CourseKeeping-v0"``: gymnasium imports
the module before the colon (``envs``, whose import registers ``lubberline/CourseKeeping-v0``)
and then makes the registered id, so a remote runner that never imported lubberline finds it.
``gym_env_vectorize_mode="vector_entry_point"`` makes each runner build ONE batched
:class:`envs.CourseKeepingVectorEnv` of ``num_envs_per_env_runner`` ships (gymnasium.make_vec with
the registered vector entry point) instead of a SyncVectorEnv of single environments; the keys
of ``env_config`` are the environment's keywords (see envs.CourseKeepingEnv).

Install: ``pip install torch==2.13.0 && pip install -e ".[ray]"`` (Ray RLlib pins gymnasium
1.2.x, which lubberline supports). Run: ``python examples/rllib_ppo.py --iterations 20``; set
LUBBERLINE_EXAMPLE_SMALL=1 for a quick run, as the tests do.

Sources: Ray RLlib documentation (Ray 2.x), "Environments" (gymnasium vector environments,
``gym_env_vectorize_mode``) and "PPO" (``PPOConfig``).
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Mapping, Sequence
from typing import Any

ENV_ID = "envs:lubberline/CourseKeeping-v0"
"""The id RLlib's runners make: the module to import (envs), a colon, the registered id."""

SMALL = os.environ.get("LUBBERLINE_EXAMPLE_SMALL", "") not in ("", "0")
"""A quick run (2 iterations of 8 ships, 40-step episodes), as the tests do."""


def ppo_config(num_envs: int = 64, episode_steps: int = 600, env_config: Mapping[str, Any] | None = None,
               train_batch: int | None = None, minibatch: int = 512, epochs: int = 6,
               env_runners: int = 0) -> Any:
    """The PPOConfig of the recipe: RLlib PPO on ``num_envs`` ships of one native vector env per runner.

    Parameters
    ----------
    num_envs : int
        Ships of each env runner's vector environment.
    episode_steps : int
        Steps per episode (the environment's ``episode_steps`` keyword; dt = 1 s by default).
    env_config : mapping, optional
        Further environment keywords (sea_state, deviation_card, ...).
    train_batch : int, optional
        Environment steps per training iteration (all runners); default one episode of every ship.
    minibatch : int
        SGD minibatch size.
    epochs : int
        Passes over each batch.
    env_runners : int
        Remote env runner processes (0: sample in the learner's process).

    Returns
    -------
    ray.rllib.algorithms.ppo.PPOConfig
        Call ``.build_algo()`` and ``.train()``.
    """
    from ray.rllib.algorithms.ppo import PPOConfig

    keywords = {"episode_steps": int(episode_steps), **dict(env_config or {})}
    batch = train_batch if train_batch is not None else num_envs * max(1, env_runners) * int(episode_steps)
    return (
        PPOConfig()
        .environment(ENV_ID, env_config=keywords)
        .env_runners(num_env_runners=env_runners, num_envs_per_env_runner=num_envs,
                     gym_env_vectorize_mode="vector_entry_point")
        .training(train_batch_size_per_learner=batch, minibatch_size=minibatch, num_epochs=epochs,
                  lr=3e-4, gamma=0.99)
    )


def main(argv: Sequence[str] | None = None) -> list[float]:
    """Train for ``--iterations`` and print the mean episode return after each; return those means.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments (default sys.argv[1:]).

    Returns
    -------
    list of float
        Mean episode return (minus J, rad^2 s) after each iteration (nan before an episode ends).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=20, help="training iterations (default 20)")
    parser.add_argument("--envs", type=int, default=64, help="ships per env runner (default 64)")
    parser.add_argument("--episode-steps", type=int, default=600, help="steps per episode (default 600)")
    parser.add_argument("--minibatch", type=int, default=512, help="SGD minibatch (default 512)")
    parser.add_argument("--epochs", type=int, default=6, help="passes over each batch (default 6)")
    parser.add_argument("--cpus", type=int, default=2, help="CPUs of the local Ray instance (default 2)")
    if SMALL:
        parser.set_defaults(iterations=2, envs=8, episode_steps=40, minibatch=80, epochs=2)
    args = parser.parse_args(argv)
    for name in ("iterations", "envs", "episode_steps", "minibatch", "epochs", "cpus"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")

    import ray

    started = not ray.is_initialized()
    if started:  # a local instance on the loopback interface, without the dashboard
        ray.init(num_cpus=args.cpus, include_dashboard=False, _node_ip_address="127.0.0.1",
                 log_to_driver=False)
    try:
        config = ppo_config(args.envs, args.episode_steps, minibatch=args.minibatch, epochs=args.epochs)
        algo = config.build_algo()
        returns = []
        for k in range(args.iterations):
            result = algo.train()
            mean = float(result.get("env_runners", {}).get("episode_return_mean", float("nan")))
            returns.append(mean)
            print(f"iteration {k + 1}: mean episode return {mean:.3f} (J = {-mean:.3f} rad^2 s)")
        algo.stop()
        return returns
    finally:
        if started:
            ray.shutdown()


if __name__ == "__main__":
    main()
