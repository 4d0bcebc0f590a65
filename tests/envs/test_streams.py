"""envs.streams: the compiled Philox4x64-10 against numpy's, the uniforms and normals, the seeds' keys."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from envs import streams

U64 = 2**64


def _numpy_block(counter: tuple[int, int, int, int], key: int) -> list[int]:
    """numpy's Philox block at ``counter`` (numpy advances its counter before it draws)."""
    value = sum(word << (64 * k) for k, word in enumerate(counter))
    return np.random.Philox(counter=(value - 1) % 2**256, key=key).random_raw(4).tolist()


@pytest.mark.parametrize("philox", [streams.philox, streams.philox_lanes], ids=["128-bit", "32-bit halves"])
@pytest.mark.parametrize("seed", [0, 1, 12345, U64 - 1, U64, 2**127 + 99, 2**128 - 1])
def test_philox_is_numpys_word_for_word(seed, philox):
    """Both builds of the formula (the 128-bit products, and the products of 32-bit halves that a loop
    over ships vectorises) give numpy's blocks."""
    rng = np.random.default_rng(seed % 1000)
    counters = [(0, 0, 0, 0), (1, 0, 0, 0), (U64 - 1, 0, 0, 0), (U64 - 1, U64 - 1, U64 - 1, U64 - 1)]
    counters += [tuple(int(w) for w in rng.integers(0, U64, 4, dtype=np.uint64)) for _ in range(20)]
    k0, k1 = (np.uint64(w) for w in streams.consecutive_keys(seed, np.zeros(1, dtype=np.int64))[:, 0])
    for c in counters:
        got = philox(*(np.uint64(w) for w in c), k0, k1)
        assert [int(w) for w in got] == _numpy_block(c, seed), c


def test_the_uniforms_are_numpys_doubles():
    words = np.random.Philox(key=5).random_raw(1000)
    got = np.array([streams.uniform(w) for w in words])
    want = np.random.Generator(np.random.Philox(key=5)).random(1000)
    np.testing.assert_array_equal(got, want)
    assert got.min() >= 0.0 and got.max() < 1.0
    # the conversion through the float's bits at its edges: the top 53 bits with bit 52 set or not,
    # all ones, zero, the low 11 bits (dropped) set
    edges = [0, 2**11 - 1, 2**11, 2**63 - 1, 2**63, 2**63 + 2**11, 2**64 - 2**11, 2**64 - 1,
             2**62 + 2**11 + 5]
    got = [streams.uniform(np.uint64(w)) for w in edges]
    assert got == [(w >> 11) * 2.0**-53 for w in edges]


def test_an_episodes_uniforms_are_its_counters_blocks():
    """Block b of episode e of seed s is the counter (b, e, EPISODE, 0): numpy's Philox started there."""
    seeds = [3, 4, 2**70 + 1]
    keys = np.concatenate([streams.consecutive_keys(s, np.zeros(1, dtype=np.int64)) for s in seeds], axis=1)
    episodes = np.array([0, 7, 2**40], dtype=np.uint64)
    rows = np.array([2, 0], dtype=np.int64)
    count = 11 + 2 * 16 + 1  # not a multiple of 4: the last block partly used
    out = np.empty((2, count))
    streams.episode_uniforms(keys, episodes, rows, out)
    for j, i in enumerate(rows):
        start = (int(episodes[i]) << 64) + (streams.EPISODE << 128)
        want = np.random.Generator(np.random.Philox(counter=(start - 1) % 2**256, key=seeds[i])).random(count)
        np.testing.assert_array_equal(out[j], want)


@pytest.mark.parametrize("chunks", [1, 3, 7])
def test_episode_uniforms_in_spans_and_on_threads_are_the_serial_draws(chunks):
    """The drivers that cut the resetting ships into spans (one after the other, or on numba's threads) give
    each ship its own numbers, the same as the plain loop, whatever the cut."""
    keys = streams.consecutive_keys(2**65 + 3, np.arange(40))
    episodes = np.arange(40, dtype=np.uint64)
    rows = np.array([0, 1, 5, 6, 7, 11, 20, 21, 39], dtype=np.int64)
    want = np.empty((len(rows), 43))
    streams.episode_uniforms(keys, episodes, rows, want)
    for driver in (streams.episode_uniforms_chunks, streams.episode_uniforms_parallel):
        got = np.full_like(want, np.nan)
        driver(chunks, keys, episodes, rows, got)
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("chunks", [1, 2, 5])
def test_the_readings_normals_are_box_muller_of_numpys_uniforms(chunks):
    """Ship rows[j]'s normals of a reading are envs.streams.normal_pair of the uniforms of numpy's Philox
    at its counters (reading, episode, READING, 0 and 1), bit for bit, in the span loop that vectorises
    (its remainder included: spans of 17 ships and fewer) and one after the other; only those ships'
    readings are counted."""
    n = 40
    keys = streams.consecutive_keys(2**64 - 20, np.arange(n))
    episodes = (np.arange(n, dtype=np.uint64) * np.uint64(2**61 + 3))
    readings = np.arange(n, dtype=np.uint64) * np.uint64(2**58 + 1)
    rows = np.array([39, 0, 1, 2, 3, 5, 6, 8, 13, 20, 21, 22, 23, 24, 25, 30, 31, 33, 34], dtype=np.int64)
    before = readings.copy()
    from envs import kernel

    for driver in (kernel.draw, kernel.draw_parallel):
        readings[:] = before
        got = np.full((len(rows), 6), np.nan)
        driver(chunks, rows, keys, episodes, readings, got)
        for j, i in enumerate(rows):
            seed = int(keys[0, i]) + (int(keys[1, i]) << 64)
            start = int(before[i]) + (int(episodes[i]) << 64) + (streams.READING << 128)
            u = [np.random.Generator(np.random.Philox(counter=(start + (part << 192) - 1) % 2**256, key=seed))
                 .random(4) for part in (0, 1)]
            u = [*u[0], *u[1][:2]]
            want = [z for p in range(3) for z in streams.normal_pair(u[2 * p], u[2 * p + 1])]
            assert got[j].tolist() == want, (j, i)
        counted = before.copy()
        counted[rows] += np.uint64(1)
        np.testing.assert_array_equal(readings, counted)


def test_the_readings_normals_are_standard_normal_and_independent():
    """Box-Muller of the stream's uniforms: mean 0, variance 1, normal by Kolmogorov-Smirnov, no correlation
    between the six channels, between readings or between ships seeded s and s + 1."""
    n_ships, n_readings = 64, 400
    keys = streams.consecutive_keys(1000, np.arange(n_ships))
    episodes = np.zeros(n_ships, dtype=np.uint64)
    readings = np.zeros(n_ships, dtype=np.uint64)
    rows = np.arange(n_ships, dtype=np.int64)
    from envs import kernel

    z = np.empty((n_readings, n_ships, 6))
    for k in range(n_readings):
        kernel.draw(1, rows, keys, episodes, readings, z[k])
    assert (readings == n_readings).all()
    flat = z.ravel()
    size = flat.size  # 153,600
    assert abs(flat.mean()) < 4.0 / math.sqrt(size)
    assert abs(flat.var() - 1.0) < 4.0 * math.sqrt(2.0 / size)
    assert stats.kstest(flat, "norm").pvalue > 1e-3
    bound = 4.0 / math.sqrt(n_readings * n_ships)  # 4 sigma of a correlation of independent samples
    channels = np.corrcoef(z.reshape(-1, 6).T)
    assert np.abs(channels - np.eye(6)).max() < bound
    lagged = np.corrcoef(z[1:].ravel(), z[:-1].ravel())[0, 1]
    neighbours = np.corrcoef(z[:, 1:].ravel(), z[:, :-1].ravel())[0, 1]
    assert abs(lagged) < bound and abs(neighbours) < bound


def test_consecutive_keys_carry_into_the_high_word_and_wrap():
    keys = streams.consecutive_keys(U64 - 2, np.arange(4))
    values = [int(lo) + (int(hi) << 64) for lo, hi in keys.T]
    assert values == [U64 - 2, U64 - 1, U64, U64 + 1]
    top = streams.consecutive_keys(2**128 - 1, np.arange(2))
    assert [int(lo) + (int(hi) << 64) for lo, hi in top.T] == [2**128 - 1, 0]


@pytest.mark.parametrize(("seed", "error"), [(-1, ValueError), (2**128, ValueError), (1.5, TypeError),
                                             (True, TypeError), ("3", TypeError)])
def test_bad_seeds_are_refused_by_name(seed, error):
    with pytest.raises(error, match="seed"):
        streams.check_seed("seed", seed)


def test_a_fresh_seed_is_a_valid_128_bit_seed_and_fresh():
    a, b = streams.fresh_seed(), streams.fresh_seed()
    assert streams.check_seed("seed", a) == a and a != b
