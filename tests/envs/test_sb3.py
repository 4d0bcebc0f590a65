"""envs.sb3: SB3's VecEnv over the native vector env equals SB3's DummyVecEnv of single envs, bit for bit."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from gymnasium.vector import AutoresetMode, SyncVectorEnv
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecMonitor

import envs
from envs.sb3 import InfoRow, SB3VecEnv, StepInfos, info_row, infos_to_list, make_sb3_vec_env, sb3_policy

ID = "lubberline/CourseKeeping-v0"


def _dummy(n: int, env_id: str = ID, **keywords) -> DummyVecEnv:
    return DummyVecEnv([lambda: gym.make(env_id, **keywords) for _ in range(n)])


def _assert_infos_equal(ours: list[dict], theirs: list[dict]) -> None:
    assert len(ours) == len(theirs)
    for a, b in zip(ours, theirs, strict=True):
        assert a.keys() == b.keys()
        for key in a:
            if key == "terminal_observation":
                assert a[key].dtype == b[key].dtype
                np.testing.assert_array_equal(a[key], b[key])
            else:
                assert type(a[key]) is type(b[key]), key
                assert a[key] == b[key], key


def _run_both(ours: VecEnv, theirs: VecEnv, steps: int, seed: int, rng: np.random.Generator) -> int:
    """Step both with the same random actions; assert equal transitions; return the number of dones."""
    assert ours.seed(seed) == theirs.seed(seed)
    np.testing.assert_array_equal(ours.reset(), theirs.reset())
    _assert_infos_equal(ours.reset_infos, theirs.reset_infos)
    dones = 0
    for _ in range(steps):
        actions = rng.uniform(-1.0, 1.0, (ours.num_envs, 1)).astype(np.float32)
        o1, r1, d1, i1 = ours.step(actions)
        o2, r2, d2, i2 = theirs.step(actions)
        assert o1.dtype == o2.dtype and r1.dtype == r2.dtype and d1.dtype == d2.dtype
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        _assert_infos_equal(i1, i2)
        _assert_infos_equal(ours.reset_infos, theirs.reset_infos)
        dones += int(d1.sum())
    return dones


@pytest.mark.parametrize("keywords", [
    {"episode_steps": 7},
    {"episode_steps": 5, "randomise": True, "rate_source": "compass", "heading_mode": "strapdown"},
])
def test_equals_dummy_vec_env_over_episode_ends(keywords):
    n = 3
    ours, theirs = make_sb3_vec_env(n, **keywords), _dummy(n, **keywords)
    rng = np.random.default_rng(1)
    dones = _run_both(ours, theirs, 23, seed=11, rng=rng)
    assert dones == n * (23 // keywords["episode_steps"])  # every sub-env ended several episodes
    # A second seeded reset in the middle of an episode restarts both alike.
    assert _run_both(ours, theirs, 9, seed=5, rng=rng) > 0


def test_partial_resets_equal_dummy_vec_env_with_gymnasium_sync_vector_env():
    # CartPole's episodes end at different steps, so only some sub-environments are reset at once.
    n = 4
    ours = SB3VecEnv(SyncVectorEnv([lambda: gym.make("CartPole-v1") for _ in range(n)]))
    theirs = _dummy(n, "CartPole-v1")
    rng = np.random.default_rng(2)
    dones, partial = 0, False
    assert ours.seed(7) == theirs.seed(7) == [7, 8, 9, 10]
    np.testing.assert_array_equal(ours.reset(), theirs.reset())
    for _ in range(120):
        actions = rng.integers(0, 2, n)
        o1, r1, d1, i1 = ours.step(actions)
        o2, r2, d2, i2 = theirs.step(actions)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        _assert_infos_equal(i1, i2)
        dones += int(d1.sum())
        partial |= 0 < d1.sum() < n
    assert dones >= n and partial


def test_seed_applies_at_the_next_reset_as_single_envs():
    n = 3
    venv = make_sb3_vec_env(n, episode_steps=4)
    assert venv.seed(40) == [40, 41, 42]
    obs = venv.reset()
    for i in range(n):
        single = gym.make(ID, episode_steps=4)
        np.testing.assert_array_equal(obs[i], single.reset(seed=40 + i)[0])
    # Seeds are used once: the next reset continues the streams (a different start).
    assert not np.array_equal(venv.reset(), obs)


def test_truncation_flags_and_terminal_observation():
    venv = make_sb3_vec_env(2, episode_steps=3)
    venv.seed(0)
    venv.reset()
    zero = np.zeros((2, 1), dtype=np.float32)
    for k in range(1, 4):
        obs, rewards, dones, infos = venv.step(zero)
        assert dones.tolist() == [k == 3] * 2
        assert all(info["TimeLimit.truncated"] == (k == 3) for info in infos)
        assert all(("terminal_observation" in info) == (k == 3) for info in infos)
    # The returned observation is the new episode's first (time 0), the terminal one that of t = 3 dt.
    assert all(r["time"] == 0.0 for r in venv.reset_infos)
    assert all(info["time"] == 3.0 for info in infos)
    assert not np.array_equal(obs, np.stack([info["terminal_observation"] for info in infos]))
    # After the reset-on-done every sub-env steps normally (no pending NEXT_STEP autoreset left).
    _, rewards, dones, infos = venv.step(zero)
    assert (rewards < 0).all() and not dones.any() and all(info["time"] == 1.0 for info in infos)


def test_infos_to_list_masks_and_nesting():
    infos = {"a": np.array([1.5, 2.5]), "_a": np.array([True, False]),
             "b": {"c": np.array([3, 4]), "_c": np.array([True, True])}, "_b": np.array([False, True])}
    out = infos_to_list(infos, 2)
    assert out == [{"a": 1.5}, {"b": {"c": 4}}]
    assert type(out[0]["a"]) is float and type(out[1]["b"]["c"]) is int


def test_step_infos_are_rows_read_on_access_that_behave_as_dicts():
    infos = {"a": np.array([1.5, 2.5]), "_a": np.array([True, False]),
             "b": {"c": np.array([3, 4]), "_c": np.array([True, True])}, "_b": np.array([False, True]),
             "t": np.array([0.25, 0.5]), "_t": np.array([True, True])}
    lazy = StepInfos(infos, 2, {"flag": np.array([False, True])})
    assert len(lazy) == 2 and [dict(r) for r in lazy] == [{"a": 1.5, "t": 0.25, "flag": False},
                                                          {"b": {"c": 4}, "t": 0.5, "flag": True}]
    assert [dict(r) for r in lazy] == [{**info_row(infos, i), "flag": bool(i)} for i in range(2)]
    row = lazy[0]
    assert isinstance(row, InfoRow) and lazy[0] is row and lazy[-2] is row and lazy[:1] == [row]
    assert type(row["a"]) is float and type(row["flag"]) is bool and type(lazy[1]["b"]["c"]) is int
    assert row.get("episode") is None and row.get("b", "absent") == "absent" and "b" not in row
    with pytest.raises(KeyError):
        row["b"]
    with pytest.raises(IndexError):
        lazy[2]
    # Written entries are kept (VecNormalize rewrites terminal_observation in place), deleted ones gone.
    row["terminal_observation"] = np.ones(3)
    row["a"] = 7.0
    del row["t"]
    assert lazy[0]["a"] == 7.0 and "t" not in lazy[0] and row.get("t") is None and len(row) == 3
    assert set(row) == {"a", "flag", "terminal_observation"}
    copy = row.copy()
    assert type(copy) is dict and copy.keys() == {"a", "flag", "terminal_observation"}
    del row["terminal_observation"]
    with pytest.raises(KeyError):
        del row["terminal_observation"]
    assert row == {"a": 7.0, "flag": False}
    assert infos["a"][0] == 1.5  # the step's arrays are not written


def test_infos_of_a_step_stay_as_they_were_after_later_steps():
    # The rows read the step's own arrays, which the vector env never reuses: infos kept from every
    # step equal DummyVecEnv's (deep-copied) ones at the end.
    n = 2
    ours, theirs = make_sb3_vec_env(n, episode_steps=3), _dummy(n, episode_steps=3)
    ours.seed(3)
    theirs.seed(3)
    ours.reset()
    theirs.reset()
    kept_ours, kept_theirs = [], []
    for _ in range(7):
        actions = np.full((n, 1), 0.5, dtype=np.float32)
        kept_ours.append(ours.step(actions)[3])
        kept_theirs.append(theirs.step(actions)[3])
    for a, b in zip(kept_ours, kept_theirs, strict=True):
        _assert_infos_equal(list(a), b)


def test_attributes_and_methods_act_on_the_vector_env():
    venv = make_sb3_vec_env(3, episode_steps=4)
    assert venv.get_attr("render_mode") == [None] * 3
    config = venv.get_attr("config", indices=[1])
    assert len(config) == 1 and config[0].episode_steps == 4
    assert venv.env_is_wrapped(gym.Wrapper) == [False] * 3
    assert venv.has_attr("config") and not venv.has_attr("no_such_attribute")
    venv.set_attr("marker", 7)
    assert venv.venv.marker == 7 and venv.get_attr("marker", 2) == [7]
    venv.reset()
    out = venv.env_method("step", np.zeros((3, 1), dtype=np.float32))
    assert len(out) == 3 and out[0] is out[1]
    with pytest.raises(ValueError, match=r"set_attr acts on the whole vector environment.*got \[0\]"):
        venv.set_attr("marker", 1, indices=[0])
    with pytest.raises(ValueError, match=r"env_method acts on the whole vector environment"):
        venv.env_method("reset", indices=[0, 1])
    with pytest.raises(ValueError, match=r"indices must be sub-environment numbers in \[0, 3\), got \[5\]"):
        venv.get_attr("config", indices=[5])


def test_rgb_frames_equal_single_env_renders():
    n = 2
    ours = make_sb3_vec_env(n, render_mode="rgb_array", episode_steps=3)
    theirs = _dummy(n, render_mode="rgb_array", episode_steps=3)
    ours.seed(3), theirs.seed(3)
    ours.reset(), theirs.reset()
    for _ in range(3):  # through an episode end: the frames show the new episodes' first state
        a = np.full((n, 1), 0.5, dtype=np.float32)
        ours.step(a), theirs.step(a)
    frames, expected = ours.get_images(), theirs.get_images()
    assert len(frames) == n
    for f, g in zip(frames, expected, strict=True):
        assert f.shape == (320, 640, 3) and f.dtype == np.uint8
        np.testing.assert_array_equal(f, g)
    tiled = ours.render("rgb_array")
    assert tiled.shape == (2 * 320, 640, 3)
    ours.close()


def test_get_images_without_rgb_mode_warns():
    venv = make_sb3_vec_env(2, episode_steps=3)
    venv.reset()
    with pytest.warns(UserWarning, match="get_images needs 'rgb_array'"):
        assert venv.get_images() == [None, None]


def test_set_options_forwarded_when_equal_and_refused_when_different():
    venv = make_sb3_vec_env(2, episode_steps=3)
    venv.set_options({"anything": 1})
    venv.reset()  # the env ignores unknown options
    venv.set_options([{"a": 1}, {"a": 2}])
    with pytest.raises(ValueError, match="one options dict for all sub-environments"):
        venv.reset()


def test_bad_vector_envs_and_call_order():
    with pytest.raises(TypeError, match=r"venv must be a gymnasium\.vector\.VectorEnv, got CourseKeepingEnv"):
        SB3VecEnv(envs.CourseKeepingEnv())
    same_step = SyncVectorEnv([lambda: gym.make("CartPole-v1")], autoreset_mode=AutoresetMode.SAME_STEP)
    with pytest.raises(ValueError, match="venv must autoreset in NEXT_STEP mode"):
        SB3VecEnv(same_step)
    venv = make_sb3_vec_env(1, episode_steps=3)
    venv.reset()
    with pytest.raises(RuntimeError, match=r"call step_async\(actions\) before step_wait\(\)"):
        venv.step_wait()


def test_vec_monitor_reports_episodes():
    venv = VecMonitor(make_sb3_vec_env(2, episode_steps=4))
    venv.seed(0)
    venv.reset()
    for _ in range(4):
        _, _, _, infos = venv.step(np.zeros((2, 1), dtype=np.float32))
    assert [info["episode"]["l"] for info in infos] == [4, 4]
    assert all(info["episode"]["r"] < 0 for info in infos)


def test_sb3_policy_adapts_predict_and_checks_its_arguments():
    class Model:
        def predict(self, obs, deterministic=True):
            return np.full((obs.shape[0], 1), 0.25 if deterministic else -0.25), None

    policy = sb3_policy(Model())
    out = policy(np.zeros((3, 6), dtype=np.float32))
    assert out.shape == (3, 1) and out.dtype == np.float32 and (out == 0.25).all()
    assert (sb3_policy(Model(), deterministic=False)(np.zeros((2, 6))) == -0.25).all()
    with pytest.raises(TypeError, match="model must have a predict"):
        sb3_policy(object())
    with pytest.raises(TypeError, match="normalizer must be a VecNormalize"):
        sb3_policy(Model(), normalizer=object())


def test_envs_reaches_the_adapter_on_first_use():
    # (that ``import envs`` loads neither stable_baselines3 nor torch: tests/envs/test_compilation.py)
    assert envs.SB3VecEnv is SB3VecEnv and envs.sb3_policy is sb3_policy
    with pytest.raises(AttributeError, match="module 'envs' has no attribute 'no_such_name'"):
        _ = envs.no_such_name


def test_no_warnings_from_a_plain_run():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        venv = make_sb3_vec_env(2, episode_steps=2)
        venv.reset()
        for _ in range(3):
            venv.step(np.full((2, 1), math.sin(1.0), dtype=np.float32))


@pytest.mark.parametrize("seed", [11, np.int64(11)])
def test_seed_keyword_equals_sb3_make_vec_env(seed):
    # SB3's make_vec_env(seed=s): DummyVecEnv of gym.make envs in Monitors, sub-env i seeded s + i at the
    # first reset and its action space with s + i; ours seeds the same streams and the action space s.
    from stable_baselines3.common.env_util import make_vec_env

    n, keywords = 3, {"episode_steps": 6, "randomise": True}
    ours = make_sb3_vec_env(n, seed=seed, **keywords)
    theirs = make_vec_env(ID, n_envs=n, seed=int(seed), env_kwargs=keywords)
    np.testing.assert_array_equal(ours.reset(), theirs.reset())
    _assert_infos_equal(ours.reset_infos, theirs.reset_infos)
    dones = 0
    for _ in range(20):
        actions = np.stack([ours.action_space.sample() for _ in range(n)])
        np.testing.assert_array_equal(actions, np.stack([theirs.action_space.sample() for _ in range(n)]))
        o1, r1, d1, i1 = ours.step(actions)
        o2, r2, d2, i2 = theirs.step(actions)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        # (SB3's Monitor adds "episode", with wall-clock time, at an episode's end: VecMonitor's business.)
        _assert_infos_equal(list(i1), [{k: v for k, v in info.items() if k != "episode"} for info in i2])
        dones += int(d1.sum())
    assert dones == n * (20 // 6)
    # Unseeded, the first reset draws fresh entropy: the seeded episodes are not repeated.
    seeded = make_sb3_vec_env(n, seed=seed, **keywords).reset()
    assert not np.array_equal(make_sb3_vec_env(n, **keywords).reset(), seeded)


@pytest.mark.parametrize(("seed", "error", "message"), [
    (-1, ValueError, "seed must be"),
    (1.5, TypeError, "seed must be None or an integer, got float 1.5"),
    (2**128 - 2, ValueError, r"seed must be at most 2\*\*128 - num_envs \(3"),
])
def test_seed_keyword_refuses_bad_seeds(seed, error, message):
    with pytest.raises(error, match=message):
        make_sb3_vec_env(3, seed=seed, episode_steps=3)
