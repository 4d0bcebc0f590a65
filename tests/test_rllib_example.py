"""The RLlib recipe (examples/rllib_ppo.py): PPO trains on the native vector env for a few iterations.

Skipped, with the reason, where ray[rllib] is not installed (the optional extra [ray]). The Ray
instance is local, on the loopback interface, without the dashboard.
"""

from __future__ import annotations

import importlib
import math
import sys
from pathlib import Path

import pytest

pytest.importorskip("ray.rllib", reason='Ray RLlib is in the optional extra [ray]: '
                    'pip install "lubberline[ray]"')

import ray

import envs

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
if not EXAMPLES.is_dir():  # the examples lie beside tests/ in a checkout and in the sdist
    pytest.skip(f"no examples/ beside the tests ({EXAMPLES} is absent)", allow_module_level=True)


def _recipe():
    if str(EXAMPLES) not in sys.path:
        sys.path.insert(0, str(EXAMPLES))
    return importlib.import_module("rllib_ppo")


def test_ppo_trains_a_few_iterations_on_one_native_vector_env():
    recipe = _recipe()
    assert recipe.ENV_ID == "envs:lubberline/CourseKeeping-v0"
    ray.init(num_cpus=2, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False)
    try:
        algo = recipe.ppo_config(num_envs=8, episode_steps=40, minibatch=80, epochs=2).build_algo()
        # The runner holds ONE batched CourseKeepingVectorEnv of 8 ships, made from the id.
        vec = algo.env_runner.env.unwrapped
        assert isinstance(vec, envs.CourseKeepingVectorEnv) and vec.num_envs == 8
        assert vec.config.episode_steps == 40
        returns = []
        for _ in range(2):
            result = algo.train()
            returns.append(result["env_runners"]["episode_return_mean"])
            assert result["env_runners"]["num_env_steps_sampled"] >= 8 * 40
        algo.stop()
    finally:
        ray.shutdown()
    # Each iteration samples one episode of every ship: finished episodes, returns = -J < 0.
    assert all(math.isfinite(r) and r < 0.0 for r in returns)


def test_recipe_refuses_bad_arguments(capsys):
    with pytest.raises(SystemExit) as exc:
        _recipe().main(["--iterations", "0"])
    assert exc.value.code == 2 and "--iterations must be >= 1" in capsys.readouterr().err
