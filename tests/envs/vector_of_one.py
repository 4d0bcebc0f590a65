"""What both environments' tests share: a rollout, bit-identity of its results, and the check that a
native vector env of one ship steps as the single env, bit for bit, through an episode's end (the vector
env resets itself on the next step, the single env is reset by hand)."""

from __future__ import annotations

import numpy as np


def assert_vector_of_one_equals_single(vec, single, keys, seed: int = 5, steps: int = 40) -> None:
    """Step ``vec`` (num_envs=1) and ``single`` with the same random actions; observations, rewards,
    truncations and the infos' ``keys`` must be equal at every step."""
    actions = np.random.default_rng(2).uniform(-1, 1, (steps, 1)).astype(np.float32)
    obs_v, info_v = vec.reset(seed=seed)
    obs_s, info_s = single.reset(seed=seed)
    assert np.array_equal(obs_v[0], obs_s) and all(info_v[k][0] == info_s[k] for k in keys)
    single_done = False
    for a in actions:
        obs_v, r_v, _, tr_v, info_v = vec.step(a[None, :])
        if single_done:
            obs_s, info_s = single.reset()
            r_s, tr_s = 0.0, False
        else:
            obs_s, r_s, _, tr_s, info_s = single.step(a)
        single_done = tr_s
        assert np.array_equal(obs_v[0], obs_s) and r_v[0] == r_s and tr_v[0] == tr_s
        assert all(info_v[k][0] == info_s[k] for k in keys)


def rollout(env, seed, actions):
    out = [env.reset(seed=seed)]
    for a in actions:
        out.append(env.step(a))
    return out


def equal(a, b):
    """Bit-identical, recursively (arrays, dicts of arrays or floats, tuples)."""
    if isinstance(a, dict):
        return set(a) == set(b) and all(equal(a[k], b[k]) for k in a)
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(equal(x, y) for x, y in zip(a, b, strict=True))
    return np.array_equal(np.asarray(a), np.asarray(b))
