"""The native vector env's autoreset modes equal gymnasium's SyncVectorEnv of single envs, bit for bit.

For each mode m, ``make_vec(id, n, vectorization_mode="vector_entry_point", autoreset_mode=m)``
and ``make_vec(id, n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": m})`` are stepped
with the same random actions over 2,000 steps of short episodes, with partial resets
(``reset_mask``, seeded and unseeded) that put the sub-environments out of step; every output
(observations, rewards, terminations, truncations, the infos' arrays and masks, and in SAME_STEP
``final_obs`` / ``final_info``) must be equal, dtype included.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import envs
from envs.vector import CourseKeepingVectorEnv, check_autoreset_mode

ID = envs.ENV_ID
STEPS = 2000
N = 3


def _assert_same(a: object, b: object, where: str = "") -> None:
    """Equal values, recursively: tuples, dicts (same keys), arrays (dtype, shape, values; object arrays
    elementwise), scalars (same type)."""
    if isinstance(a, tuple) or isinstance(b, tuple):
        assert type(a) is type(b) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same(x, y, f"{where}[{i}]")
    elif isinstance(a, dict) or isinstance(b, dict):
        assert isinstance(a, dict) and isinstance(b, dict), where
        assert a.keys() == b.keys(), (where, sorted(a), sorted(b))
        for key in a:
            _assert_same(a[key], b[key], f"{where}[{key!r}]")
    elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        assert isinstance(a, np.ndarray) and isinstance(b, np.ndarray), where
        assert a.dtype == b.dtype and a.shape == b.shape, (where, a.dtype, b.dtype, a.shape, b.shape)
        if a.dtype == object:
            for i, (x, y) in enumerate(zip(a, b, strict=True)):
                _assert_same(x, y, f"{where}[{i}]")
        else:
            np.testing.assert_array_equal(a, b, err_msg=where)
    else:
        assert type(a) is type(b) and a == b, (where, a, b)


def _pair(mode: AutoresetMode, **keywords) -> tuple[gym.vector.VectorEnv, gym.vector.VectorEnv]:
    native = gym.make_vec(ID, N, vectorization_mode="vector_entry_point", autoreset_mode=mode, **keywords)
    sync = gym.make_vec(ID, N, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode}, **keywords)
    return native, sync


@pytest.mark.parametrize("mode", list(AutoresetMode), ids=lambda m: m.name)
def test_native_vector_env_equals_sync_vector_env_in_every_autoreset_mode(mode):
    native, sync = _pair(mode, episode_steps=7, randomise=True)
    assert isinstance(native.unwrapped, CourseKeepingVectorEnv)
    assert native.metadata["autoreset_mode"] is mode is sync.metadata["autoreset_mode"]
    rng = np.random.default_rng(25)
    _assert_same(native.reset(seed=11), sync.reset(seed=11))
    ends = np.zeros(N, dtype=np.int64)
    partial_resets = partial_ends = finals = 0
    pending = np.zeros(N, dtype=np.bool_)  # DISABLED: what must be reset before the next step
    for k in range(STEPS):
        if pending.any() or rng.random() < 0.02:
            mask = pending | (rng.random(N) < 0.4)
            if not mask.any():
                mask[rng.integers(N)] = True
            seed = int(rng.integers(1000)) if rng.random() < 0.5 else None
            out = [env.reset(seed=seed, options={"reset_mask": mask.copy()}) for env in (native, sync)]
            _assert_same(*out, where=f"reset before step {k}")
            partial_resets += int(not mask.all())
            pending[:] = False
        actions = rng.uniform(-1.2, 1.2, (N, 1)).astype(np.float32)
        a, b = native.step(actions), sync.step(actions)
        _assert_same(a, b, where=f"step {k}")
        obs, _, terminated, truncated, infos = a
        assert not terminated.any()
        ends += truncated
        partial_ends += int(0 < truncated.sum() < N)
        if mode is AutoresetMode.SAME_STEP and truncated.any():
            finals += 1
            assert infos["_final_obs"].tolist() == truncated.tolist()
            for i in np.flatnonzero(truncated):
                # The new episode's first observation is returned; the last one is in final_obs.
                assert infos["time"][i] == 0.0 and infos["final_info"]["time"][i] > 0.0
                assert not np.array_equal(obs[i], infos["final_obs"][i])
        if mode is AutoresetMode.DISABLED:
            pending = truncated.copy()
    # Many episodes ended in each sub-environment, out of step with the others.
    assert (ends >= STEPS // 7 // 2).all() and partial_resets > 10 and partial_ends > 10
    assert (finals > 0) == (mode is AutoresetMode.SAME_STEP)
    native.close()
    sync.close()


def test_next_step_is_the_default_and_resets_at_the_step_after_the_truncation():
    env = CourseKeepingVectorEnv(num_envs=2, episode_steps=3)
    assert env.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP is env.autoreset_mode
    assert CourseKeepingVectorEnv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    env.reset(seed=0)
    zero = np.zeros((2, 1), dtype=np.float32)
    for _ in range(3):
        _, _, _, truncated, infos = env.step(zero)
    assert truncated.all() and "final_obs" not in infos
    _, reward, _, truncated, infos = env.step(zero)
    assert (reward == 0.0).all() and not truncated.any() and (infos["time"] == 0.0).all()


def test_same_step_resets_in_the_truncating_step():
    env = CourseKeepingVectorEnv(num_envs=2, episode_steps=3, autoreset_mode="SameStep")
    assert env.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    env.reset(seed=0)
    zero = np.zeros((2, 1), dtype=np.float32)
    for k in range(1, 4):
        _, reward, _, truncated, infos = env.step(zero)
        assert truncated.tolist() == [k == 3] * 2 and (reward < 0.0).all()
    assert (infos["time"] == 0.0).all() and (infos["final_info"]["time"] == 3.0).all()
    assert infos["final_obs"].dtype == object and infos["final_obs"][0].shape == (6,)
    # The next step is the new episode's first: no reset pending.
    _, reward, _, truncated, infos = env.step(zero)
    assert (reward < 0.0).all() and not truncated.any() and (infos["time"] == 1.0).all()
    assert "final_obs" not in infos


def test_disabled_refuses_a_step_of_an_ended_sub_environment_until_it_is_reset():
    env = CourseKeepingVectorEnv(num_envs=2, episode_steps=2, autoreset_mode=AutoresetMode.DISABLED)
    env.reset(seed=0)
    zero = np.zeros((2, 1), dtype=np.float32)
    env.step(zero)
    _, _, _, truncated, infos = env.step(zero)
    assert truncated.all() and (infos["time"] == 2.0).all()
    with pytest.raises(RuntimeError, match=r"sub-environments \[0, 1\] ended at the last step; with "
                                           r"autoreset_mode DISABLED reset them"):
        env.step(zero)
    env.reset(options={"reset_mask": np.array([True, False])})
    with pytest.raises(RuntimeError, match=r"sub-environments \[1\] ended"):
        env.step(zero)
    env.reset(options={"reset_mask": np.array([False, True])})
    _, _, _, truncated, infos = env.step(zero)
    assert not truncated.any() and (infos["time"] == 1.0).all()


@pytest.mark.parametrize("bad", ["same_step", 3, None])
def test_a_bad_autoreset_mode_is_refused_naming_it(bad):
    with pytest.raises(ValueError, match=r"autoreset_mode must be one of AutoresetMode.NEXT_STEP "
                                         r"\('NextStep'\), .*got"):
        CourseKeepingVectorEnv(num_envs=1, autoreset_mode=bad)
    assert check_autoreset_mode("Disabled") is AutoresetMode.DISABLED
