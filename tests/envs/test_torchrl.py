"""TorchRL on the environments: GymWrapper of the single and of the native vector env, GymEnv's workers.

TorchRL's GymWrapper takes a gymnasium vector env that autoresets in SAME_STEP or DISABLED mode
(it refuses NEXT_STEP): the native vector env in either mode gives TorchRL the rollouts that
gymnasium's SyncVectorEnv of single envs gives it. ``GymEnv(id, num_envs=...)`` makes the envs in
spawned worker processes, which know the id only through the ``envs:`` prefix (gymnasium imports
envs there first). Skipped when torchrl is not installed (it is no dependency of lubberline).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

torchrl = pytest.importorskip("torchrl")

from gymnasium.vector import AutoresetMode  # noqa: E402
from torchrl.envs import GymEnv, GymWrapper  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

import envs  # noqa: E402

ID = envs.ENV_ID


def _steer(td):
    """A deterministic policy: rudder against the compass course error."""
    td["action"] = (-0.8 * td["observation"][..., :1]).clamp(-1.0, 1.0)
    return td


def test_gym_wrapper_of_the_single_env():
    env = GymWrapper(gym.make(ID, episode_steps=5))
    check_env_specs(env)
    env.set_seed(3)  # (resets with seed 3; the rollout's own reset starts that stream's next episode)
    rollout = env.rollout(20, _steer)  # stops at the episode's end
    assert rollout.batch_size == (5,)
    truncated = rollout["next", "truncated"].squeeze(-1).tolist()
    assert truncated == [False] * 4 + [True] and not rollout["next", "terminated"].any()
    # The same episode stepped with gymnasium directly: TorchRL's tensors are the env's numbers.
    direct = gym.make(ID, episode_steps=5)
    direct.reset(seed=3)
    obs, _ = direct.reset()
    np.testing.assert_array_equal(rollout["observation"][0].numpy(), obs)
    for k in range(5):
        obs, reward, _, _, _ = direct.step(rollout["action"][k].numpy())
        np.testing.assert_array_equal(rollout["next", "observation"][k].numpy(), obs)
        assert rollout["next", "reward"][k, 0].item() == np.float32(reward)


@pytest.mark.parametrize("mode", [AutoresetMode.SAME_STEP, AutoresetMode.DISABLED], ids=lambda m: m.name)
def test_gym_wrapper_of_the_native_vector_env_equals_it_of_sync_vector_env(mode):
    keywords = {"episode_steps": 4, "randomise": True}
    native = GymWrapper(gym.make_vec(ID, 3, vectorization_mode="vector_entry_point", autoreset_mode=mode,
                                     **keywords))
    sync = GymWrapper(gym.make_vec(ID, 3, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode},
                                   **keywords))
    check_env_specs(native)
    rollouts = []
    for env in (native, sync):
        env.set_seed(5)
        rollouts.append(env.rollout(11, _steer, break_when_any_done=False))
    ours, theirs = rollouts
    assert ours.batch_size == theirs.batch_size == (3, 11)
    assert set(ours.keys(True, True)) == set(theirs.keys(True, True))
    for key in ours.keys(True, True):
        assert ours[key].dtype == theirs[key].dtype, key
        assert (ours[key] == theirs[key]).all(), key
    # Each sub-env's episodes end every 4 steps, and TorchRL resets them: the next episode starts with the
    # rudder amidships (observation 2).
    done = ours["next", "done"].squeeze(-1)
    assert done.sum(dim=1).tolist() == [2, 2, 2] and done[:, 3].all() and done[:, 7].all()
    rudder = ours["observation"][..., 2]
    assert (rudder[:, [0, 4, 8]] == 0.0).all() and (rudder[:, [1, 2, 3, 5, 6, 7]] != 0.0).all()


def test_gym_env_in_spawned_workers_with_the_envs_prefix():
    # The workers are fresh interpreters that import neither envs nor the test: "envs:" imports it there.
    env = GymEnv("envs:lubberline/CourseKeeping-v0", num_envs=4, episode_steps=3)
    try:
        assert env.batch_size == (4,)
        rollout = env.rollout(6, _steer, break_when_any_done=False)
        assert rollout.batch_size == (4, 6)
        done = rollout["next", "done"].squeeze(-1)
        assert done.tolist() == [[False, False, True] * 2] * 4
    finally:
        env.close()
