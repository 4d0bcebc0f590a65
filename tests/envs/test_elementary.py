"""envs.elementary: the logarithm, sine and cosine in plain arithmetic against libm's (math), in ulps."""

import math

import numba
import numpy as np

from envs import elementary


@numba.njit(error_model="numpy")
def _logs(x, out):
    for i in range(x.shape[0]):
        out[i] = elementary.log(x[i])


@numba.njit(error_model="numpy")
def _sin_cos(x, s, c):
    for i in range(x.shape[0]):
        s[i], c[i] = elementary.sin_cos(x[i])


def _ulps(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    """abs(got - want) in units in the last place of want (0 where both are 0)."""
    err = np.abs(got - want)
    return np.where(err == 0.0, 0.0, err / np.spacing(np.abs(want)))


def _libm(f, x: np.ndarray) -> np.ndarray:
    return np.array([f(v) for v in x.tolist()])


def test_log_is_libm_within_one_ulp():
    rng = np.random.default_rng(0)
    # Box-Muller's arguments 1 - u (u a multiple of 2**-53 in [0, 1)), the edges, and numbers of any size
    x = np.concatenate((1.0 - rng.integers(0, 2**53, 200_000) * 2.0**-53,
                        [1.0, 2.0**-53, 0.5, 2.0, math.sqrt(2.0), math.sqrt(0.5), np.nextafter(1.0, 0.0),
                         np.nextafter(math.sqrt(2.0), 3.0), np.nextafter(1.0, 2.0), 1e300,
                         2.2250738585072014e-308],
                        np.exp(rng.uniform(-700, 700, 50_000))))
    got = np.empty_like(x)
    _logs(x, got)
    assert _ulps(got, _libm(math.log, x)).max() <= 1.0
    assert got[x == 1.0][0] == 0.0  # exactly
    assert np.array_equal(got[x == 2.0], [math.log(2.0)])


def test_sin_cos_is_libm_within_one_ulp():
    rng = np.random.default_rng(1)
    x = np.concatenate((rng.uniform(0.0, 2.0 * math.pi, 200_000), rng.uniform(-1000.0, 1000.0, 100_000),
                        np.arange(-40, 41) * (math.pi / 4.0), [0.0, 5e-324, 1e-300, -1e-8, math.pi / 4.0]))
    s, c = np.empty_like(x), np.empty_like(x)
    _sin_cos(x, s, c)
    assert _ulps(s, _libm(math.sin, x)).max() <= 1.0
    assert _ulps(c, _libm(math.cos, x)).max() <= 1.0
    far = rng.uniform(-elementary.SIN_COS_LIMIT, elementary.SIN_COS_LIMIT, 100_000)
    s, c = np.empty_like(far), np.empty_like(far)
    _sin_cos(far, s, c)
    assert _ulps(s, _libm(math.sin, far)).max() <= 2.0
    assert _ulps(c, _libm(math.cos, far)).max() <= 2.0


def test_zero_and_the_quadrants():
    s, c = np.empty(1), np.empty(1)
    _sin_cos(np.array([0.0]), s, c)
    assert s.tolist() == [0.0] and c.tolist() == [1.0]
    # one angle in each quadrant, in both directions: the signs and the swap of sin and cos
    x = np.array([0.3, 1.9, 3.5, 5.1, -0.3, -1.9, -3.5, -5.1, 6.6, -6.6])
    s, c = np.empty_like(x), np.empty_like(x)
    _sin_cos(x, s, c)
    np.testing.assert_array_equal(np.sign(s), np.sign(np.sin(x)))
    np.testing.assert_array_equal(np.sign(c), np.sign(np.cos(x)))


def test_the_compiled_functions_are_their_arithmetic():
    """numba compiles them without reassociation or contraction: the same bits as the Python source's
    arithmetic on floats (sin_cos has no bit operation, so Python runs it as it is)."""
    rng = np.random.default_rng(2)
    x = rng.uniform(-50.0, 50.0, 2000)
    s, c = np.empty_like(x), np.empty_like(x)
    _sin_cos(x, s, c)
    want = [elementary.sin_cos.py_func(v) for v in x.tolist()]
    np.testing.assert_array_equal(np.column_stack((s, c)), np.array(want))
