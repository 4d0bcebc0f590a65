"""compass.elementary.atan2: plain arithmetic against libm's atan2 (math), in ulps; the heading's formulas."""

import math

import numba
import numpy as np
import pytest

from compass import compiled, elementary
from compass.heading import heading_gimballed, heading_of, heading_of_finite

_atan2 = compiled.jit(elementary.atan2, numba.njit(error_model="numpy", inline="always"))
_atan2_finite = compiled.jit(elementary.atan2_finite, numba.njit(error_model="numpy", inline="always"))


@numba.njit(error_model="numpy")
def _atan2s(y, x, out):
    for i in range(x.shape[0]):
        out[i] = _atan2(y[i], x[i])


@numba.njit(error_model="numpy")
def _atan2s_finite(y, x, out):
    for i in range(x.shape[0]):
        out[i] = _atan2_finite(y[i], x[i])


def _ulps(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    err = np.abs(got - want)
    return np.where(err == 0.0, 0.0, err / np.spacing(np.abs(want)))


def _points(seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Points of every direction and size: normal components, fields in tesla, axes nearly on an axis,
    the five reduction intervals' edges (ratios 7/16, 11/16, 19/16, 39/16) and their neighbours."""
    rng = np.random.default_rng(seed)
    y, x = rng.normal(size=n), rng.normal(size=n)
    y[: n // 4] *= 5e-5  # a magnetometer's components, T
    x[: n // 4] *= 5e-5
    x[n // 4: n // 4 + 2000] *= 1e-12  # close to the y axis
    y[n // 4 + 2000: n // 4 + 4000] *= 1e-12  # close to the x axis
    edges = np.array([7 / 16, 11 / 16, 19 / 16, 39 / 16, 1.0])
    ratio = np.concatenate([np.nextafter(edges, 0.0), edges, np.nextafter(edges, 3.0)])
    sy = np.concatenate([ratio, -ratio, ratio, -ratio])
    one = np.ones_like(ratio)
    sx = np.concatenate([one, one, -one, -one])
    return np.concatenate([y, sy, 10.0 ** rng.uniform(-300, 300, 5000)]), \
        np.concatenate([x, sx, -(10.0 ** rng.uniform(-300, 300, 5000))])


def test_atan2_is_libm_within_one_ulp():
    y, x = _points(0, 400_000)
    got = np.empty_like(x)
    _atan2s(y, x, got)
    want = np.array([math.atan2(a, b) for a, b in zip(y.tolist(), x.tolist(), strict=True)])
    assert _ulps(got, want).max() <= 1.0
    assert np.all(np.abs(got) <= math.pi)


def test_signed_zeros_axes_and_the_quadrants_as_libm():
    cases = [(0.0, 0.0), (-0.0, 0.0), (0.0, -0.0), (-0.0, -0.0), (1.0, 0.0), (-1.0, 0.0), (0.0, -1.0),
             (-0.0, -1.0), (0.0, 1.0), (1.0, 1.0), (-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1e-300, 1e300),
             (1e300, 1e-300), (-5e-324, -1.0), (5e-324, 5e-324), (1.0, -0.0), (-2.0, -0.0)]
    y, x = np.array([c[0] for c in cases]), np.array([c[1] for c in cases])
    got = np.empty_like(x)
    _atan2s_finite(y, x, got)
    for value, (a, b) in zip(got.tolist(), cases, strict=True):
        want = math.atan2(a, b)
        assert value == want and math.copysign(1.0, value) == math.copysign(1.0, want), (a, b)


@pytest.mark.parametrize("y, x", [(math.inf, 1.0), (1.0, -math.inf), (math.inf, math.inf),
                                  (-math.inf, -math.inf), (math.nan, 1.0), (1.0, math.nan)])
def test_infinities_and_nan_are_libm(y, x):
    got = np.empty(1)
    _atan2s(np.array([y]), np.array([x]), got)
    want = math.atan2(y, x)
    assert (math.isnan(got[0]) and math.isnan(want)) or got[0] == want


def test_the_compiled_function_is_its_arithmetic_and_the_heading_formulas_agree():
    """numba compiles atan2 without reassociation or contraction (the Python source's bits), and the
    heading's vectorisable formula is heading_of for finite components."""
    y, x = _points(1, 3000)
    got = np.empty_like(x)
    _atan2s(y, x, got)
    pairs = list(zip(y.tolist(), x.tolist(), strict=True))
    np.testing.assert_array_equal(got, [elementary.atan2(a, b) for a, b in pairs])
    for a, b in zip(y[:500].tolist(), x[:500].tolist(), strict=True):
        assert heading_of_finite(b, a) == heading_of(b, a) == -elementary.atan2(a, b)


def test_the_numpy_api_raises_no_floating_point_flags():
    """Both sides of each select run (compiled loops vectorise them): no division by zero, no overflow,
    so numpy's ufuncs of the heading warn of nothing (the suite turns warnings into errors)."""
    mx = np.array([0.0, 0.0, 1e-300, 1e300, -0.0, 5e-324, 1.7e308, -1.7e308])
    my = np.array([1.0, 0.0, 1e300, 1e-300, -2.0, 1.7e308, 5e-324, 1.7e308])
    with np.errstate(divide="raise", over="raise", invalid="raise"):  # (underflow: numpy ignores it)
        got = heading_gimballed(mx, my)
    want = [-math.atan2(b, a) for a, b in zip(mx.tolist(), my.tolist(), strict=True)]
    np.testing.assert_array_equal(got, want)
