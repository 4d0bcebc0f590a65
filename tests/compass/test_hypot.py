"""compass.elementary.hypot: glibc's algorithm in arithmetic and selects, against libm's hypot (math)."""

import math
import platform

import numba
import numpy as np
import pytest

from compass import compiled, elementary

_hypot = compiled.jit(elementary.hypot, numba.njit(error_model="numpy", inline="always"))
_LIBC, _VERSION = platform.libc_ver()
_GLIBC = _LIBC == "glibc" and tuple(int(v) for v in _VERSION.split(".")[:2]) >= (2, 35)


@numba.njit(error_model="numpy")
def _hypots(x, y, out):
    for i in range(x.shape[0]):
        out[i] = _hypot(x[i], y[i])


def _legs(seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Legs of every size and ratio: a magnetometer's horizontal components (T), nearly equal legs, both
    scaled across the whole exponent range (subnormals, the scaling bounds 2**-459 and 2**511, ratios
    around 2**54) with either sign."""
    rng = np.random.default_rng(seed)
    x, y = rng.normal(size=n) * 2e-5, rng.normal(size=n) * 2e-5
    q = n // 3
    y[q:2 * q] = x[q:2 * q] * (1.0 + rng.normal(size=q) * 1e-3)
    exponent = rng.integers(-1074, 1024, n - 2 * q)
    x[2 * q:] = np.ldexp(rng.random(n - 2 * q) + 0.5, exponent)
    y[2 * q:] = np.ldexp(rng.random(n - 2 * q) + 0.5, np.clip(exponent + rng.integers(-60, 60, n - 2 * q),
                                                               -1074, 1023))
    y[::2] *= -1.0
    edges = np.array([2.0 ** -459, 2.0 ** 511, 2.0 ** -1022, 5e-324])
    around = np.concatenate([np.nextafter(edges, 0.0), edges, np.nextafter(edges, np.inf)])
    ratios = np.array([2.0 ** -54, 2.0 ** -53, 2.0 ** -55]) * np.array([[1.0], [1e-300], [1e300]])
    x = np.concatenate([x, around, around, np.ones(9), np.ones(9) * 1e-300])
    y = np.concatenate([y, around, around[::-1], ratios.ravel(), ratios.ravel()])
    return x, y


def test_hypot_is_within_one_ulp_of_the_true_value():
    x, y = _legs(0, 300_000)
    got = np.empty_like(x)
    with np.errstate(over="ignore"):
        _hypots(x, y, got)
        exact = np.hypot(x.astype(np.longdouble), y.astype(np.longdouble))
        spacing = np.spacing(np.abs(exact.astype(np.float64)))
    finite = np.isfinite(exact.astype(np.float64))
    assert np.all(np.abs(got[finite] - exact[finite]) <= spacing[finite])
    assert np.all(np.isinf(got[~finite]))


@pytest.mark.skipif(not _GLIBC, reason="glibc's bits: the platform's libm is not glibc >= 2.35")
def test_hypot_is_glibcs_bit_for_bit():
    for seed in range(4):
        x, y = _legs(seed, 1_000_000)
        got = np.empty_like(x)
        _hypots(x, y, got)
        with np.errstate(over="ignore"):
            np.testing.assert_array_equal(got.view(np.int64), np.hypot(x, y).view(np.int64))


@pytest.mark.parametrize("x, y", [(0.0, 0.0), (-0.0, 0.0), (0.0, -3.0), (5e-324, 0.0), (1.7e308, 1.7e308),
                                  (math.inf, 1.0), (1.0, -math.inf), (math.nan, math.inf), (math.nan, 1.0)])
def test_zeros_overflow_infinities_and_nan_are_libms(x, y):
    got = np.empty(1)
    _hypots(np.array([x]), np.array([y]), got)
    with np.errstate(over="ignore"):
        want = float(np.hypot(x, y))  # (libm's: inf beside nan, inf where it overflows)
    assert (math.isnan(got[0]) and math.isnan(want)) or got[0] == want


def test_the_python_formula_is_the_compiled_one():
    """numba compiles hypot without reassociation or contraction: the Python source's bits."""
    x, y = _legs(5, 2000)
    got = np.empty_like(x)
    _hypots(x, y, got)
    np.testing.assert_array_equal(got, [elementary.hypot(a, b) for a, b in zip(x.tolist(), y.tolist(),
                                                                              strict=True)])
