"""One episode length: episode_duration, episode_steps, max_episode_steps and dt agree, or a ValueError.

The single environment made by ``gymnasium.make`` (with its TimeLimit), the native vector
environment made by ``make_vec`` and SyncVectorEnv of single environments all end their episodes
at the same step; the registered reward_threshold is re-measured from the tuned PD autopilot.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import envs
from envs import ENV_ID, CourseKeepingConfig, CourseKeepingEnv, CourseKeepingVectorEnv

ZERO = np.zeros(1, dtype=np.float32)


def _episode(env: gym.Env, seed: int = 0) -> tuple[int, float]:
    """Steps until the episode ends, and the simulated time then (s)."""
    env.reset(seed=seed)
    for k in range(1, 100_000):
        _, _, terminated, truncated, info = env.step(ZERO)
        assert not terminated
        if truncated:
            return k, info["time"]
    raise AssertionError("the episode did not end")


@pytest.mark.parametrize(("keywords", "steps", "seconds"), [
    ({}, 600, 600.0),
    ({"max_episode_steps": 1200}, 1200, 1200.0),  # gymnasium's TimeLimit and the env agree
    ({"dt": 0.5}, 1200, 600.0),  # 600 s whatever dt (no registered TimeLimit of 600 steps)
    ({"dt": 2.0}, 300, 600.0),
    ({"dt": 0.5, "max_episode_steps": 400}, 400, 200.0),
    ({"episode_duration": 90.0, "dt": 0.5}, 180, 90.0),
    ({"episode_steps": 50, "max_episode_steps": 50}, 50, 50.0),  # given twice, agreeing
    ({"episode_duration": 40.0, "max_episode_steps": 40}, 40, 40.0),
    ({"max_episode_steps": -1, "episode_steps": 30}, 30, 30.0),  # make adds no TimeLimit
])
def test_make_ends_the_episode_where_the_keywords_say(keywords, steps, seconds):
    env = gym.make(ENV_ID, **keywords)
    assert _episode(env) == (steps, seconds)
    assert env.unwrapped.config.episode_steps == steps
    assert env.unwrapped.config.episode_duration == pytest.approx(seconds)
    assert env.spec.max_episode_steps == steps
    again = gym.make(env.spec)  # the spec makes the same environment
    assert again.unwrapped.config.episode_steps == steps and _episode(again) == (steps, seconds)
    # The vector env (make_vec passes max_episode_steps to it) and SyncVectorEnv end alike.
    kw = {k: v for k, v in keywords.items() if not (k == "max_episode_steps" and v == -1)}
    native = gym.make_vec(ENV_ID, 2, vectorization_mode="vector_entry_point", **kw)
    sync = gym.make_vec(ENV_ID, 2, vectorization_mode="sync", **kw)
    assert native.unwrapped.max_episode_steps == steps
    for vec in (native, sync):
        vec.reset(seed=0)
        for k in range(1, steps + 1):
            _, _, _, truncated, info = vec.step(np.zeros((2, 1), dtype=np.float32))
            assert truncated.tolist() == [k == steps] * 2, (vec, k)
        assert info["time"].tolist() == [seconds] * 2


@pytest.mark.parametrize(("keywords", "message"), [
    ({"episode_duration": 300.0, "max_episode_steps": 600},
     r"max_episode_steps=600 \(gymnasium's TimeLimit\) and episode_duration=300.0 \(an episode of 300 steps "
     r"of dt = 1 s\) disagree"),
    ({"episode_steps": 100, "dt": 0.5, "max_episode_steps": 99},
     r"max_episode_steps=99 \(gymnasium's TimeLimit\) and episode_steps=100 \(an episode of 100 steps of "
     r"dt = 0.5 s\) disagree"),
])
def test_make_refuses_a_time_limit_that_disagrees_with_the_keywords(keywords, message):
    with pytest.raises(ValueError, match=message):
        gym.make(ENV_ID, **keywords)


@pytest.mark.parametrize(("keywords", "message"), [
    ({"episode_duration": 300.0, "max_episode_steps": 600},
     r"max_episode_steps=600 and episode_duration=300.0 s \(300 steps of dt = 1 s\) disagree"),
    ({"episode_steps": 10, "max_episode_steps": 12}, r"max_episode_steps=12 and episode_steps=10 disagree"),
    ({"max_episode_steps": 0}, r"max_episode_steps must be None or an int >= 1, got 0"),
    ({"max_episode_steps": 2.5}, r"max_episode_steps must be None or an int >= 1, got 2.5"),
    ({"episode_steps": 3, "episode_duration": 3.0}, r"give either episode_duration \(s\) or episode_steps"),
])
def test_the_environments_refuse_lengths_that_disagree(keywords, message):
    with pytest.raises(ValueError, match=message):
        CourseKeepingConfig.from_keywords(**keywords)
    with pytest.raises(ValueError, match=message):
        CourseKeepingEnv(**keywords)
    with pytest.raises(ValueError, match=message):
        CourseKeepingVectorEnv(num_envs=2, **keywords)
    with pytest.raises(ValueError, match=message):
        gym.make_vec(ENV_ID, 2, vectorization_mode="vector_entry_point", **keywords)


def test_direct_construction_takes_max_episode_steps_as_the_length():
    assert CourseKeepingEnv(max_episode_steps=7, dt=0.25).config.episode_duration == 1.75
    assert CourseKeepingVectorEnv(num_envs=3, max_episode_steps=7).max_episode_steps == 7
    assert _episode(CourseKeepingEnv(max_episode_steps=7)) == (7, 7.0)
    # A TimeLimit wrapped by hand (not by make) is the user's: it only ends episodes earlier.
    assert _episode(gym.wrappers.TimeLimit(CourseKeepingEnv(episode_steps=9), 4)) == (4, 4.0)


@pytest.mark.parametrize("seed", [np.int32(7), np.int64(7), np.uint8(7), 7])
def test_numpy_integer_seeds_are_taken_everywhere(seed):
    single = gym.make(ENV_ID)
    obs, _ = single.reset(seed=seed)
    reference = gym.make(ENV_ID).reset(seed=7)[0]
    np.testing.assert_array_equal(obs, reference)
    assert single.unwrapped.np_random_seed == 7
    vec = CourseKeepingVectorEnv(num_envs=2)
    np.testing.assert_array_equal(vec.reset(seed=seed)[0][0], reference)
    np.testing.assert_array_equal(vec.reset(seed=[seed, np.int16(8)])[0][0], reference)


@pytest.mark.parametrize(("seed", "error", "message"), [
    (-1, ValueError, "seed must be"),
    (np.int64(-3), ValueError, "seed must be"),
    (1.5, TypeError, "seed must be None or an integer, got float 1.5"),
    (np.float64(2.0), TypeError, "seed must be None or an integer"),
    (True, TypeError, "seed must be None or an integer, got bool True"),
    ("7", TypeError, "seed must be None or an integer, got str '7'"),
])
def test_bad_seeds_are_refused_naming_seed(seed, error, message):
    with pytest.raises(error, match=message):
        CourseKeepingEnv().reset(seed=seed)
    with pytest.raises((ValueError, TypeError), match="seed"):
        CourseKeepingVectorEnv(num_envs=2).reset(seed=seed)
    with pytest.raises((ValueError, TypeError), match=r"seed\[1\]"):
        CourseKeepingVectorEnv(num_envs=2).reset(seed=[0, seed])


def test_reward_threshold_is_the_tuned_pd_mean_return_plus_ten_percent():
    # The registered threshold re-measured as benchmarks/reward_threshold.py measures it: 1.1 times the
    # mean return of the analytically tuned PD over seeds 0..999 (to 1 %: the figure is rounded to 0.01).
    import autopilot

    ids = ((envs.ENV_ID, envs.REWARD_THRESHOLD), (envs.ROUGH_ENV_ID, envs.ROUGH_REWARD_THRESHOLD))
    for env_id, registered in ids:
        spec = gym.spec(env_id)
        assert spec.reward_threshold == registered and spec.max_episode_steps is None
        keywords = dict(spec.kwargs)
        config = CourseKeepingConfig.from_keywords(**keywords)
        tuned = autopilot.tune(config.ship, weight=config.weight)
        ev = envs.evaluate(tuned.controller.policy(rudder_limit=config.rudder_limit), range(1000), **keywords)
        assert 1.1 * ev.mean_return == pytest.approx(registered, rel=0.01)
    # The tuned PD clears its threshold; a policy that holds the rudder amidships does not.
    assert ev.mean_return > registered
    idle = envs.evaluate(lambda obs: np.zeros((obs.shape[0], 1)), range(50), **keywords)
    assert idle.mean_return < registered
