"""envs.layout.row_width: rows of the compiled step's matrices an odd number of cache lines long."""

import numpy as np
import pytest

import envs
from envs.layout import row_width


@pytest.mark.parametrize("n", [0, 1, 7])
def test_fewer_than_a_line_of_ships_keep_their_width(n):
    assert row_width(n) == n


@pytest.mark.parametrize("n", [8, 9, 63, 64, 100, 512, 1000, 1024, 4096, 65536])
def test_a_row_is_an_odd_number_of_lines_and_at_most_two_lines_longer(n):
    width = row_width(n)
    lines = width * 8 // 64
    assert width % 8 == 0 and lines % 2 == 1
    assert n <= width <= n + 15
    # ship i of the first eight rows falls into eight different sets of a 4 kB-periodic cache
    assert len({(k * width * 8 // 64) % 64 for k in range(8)}) == 8


def test_the_simulations_views_are_its_matrices_columns_and_survive_a_copy():
    """The state and the memory the compiled step advances are views of longer rows: a step moves them,
    and a pickled or copied environment steps on its own arrays to the same numbers."""
    import copy
    import pickle

    env = envs.CourseKeepingVectorEnv(num_envs=16)
    env.reset(seed=3)
    sim = env._sim
    assert sim._state.base is sim._state_rows and sim._state_rows.shape[1] == row_width(16) == 24
    before = sim._state.copy()
    env.step(np.full((16, 1), 0.5, dtype=np.float32))
    assert not np.array_equal(before, sim._state)
    twins = (copy.deepcopy(env), pickle.loads(pickle.dumps(env)))
    a = np.full((16, 1), -0.25, dtype=np.float32)
    want = env.step(a)
    for twin in twins:
        assert twin._sim._state.base is twin._sim._state_rows
        assert twin._sim._memory.base is twin._sim._memory_rows
        got = twin.step(a)
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])
