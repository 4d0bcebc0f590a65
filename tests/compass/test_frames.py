"""Tests of compass.frames: the rotations against R_nb = Rz Ry Rx built as 3x3 matrices (rotations.py),
and the wrap."""

import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rotations import r_level, r_nb

from compass import body_to_level, level_to_body, ned_to_body, wrap_angle
from compass.frames import body_to_level_xyz, level_to_body_xyz, ned_to_body_xyz, wrap

ANGLES = st.floats(-7.0, 7.0)
VECTORS = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3)


@settings(max_examples=60, deadline=None)
@given(VECTORS, ANGLES, st.floats(-1.5, 1.5), st.floats(-1.5, 1.5))
def test_rotations_equal_the_stacked_matrices(v, psi, phi, theta):
    v = np.array(v)
    m = r_nb(psi, phi, theta)
    level = r_level(phi, theta)
    # the two sides sum products of three sines and cosines in other orders: a few ulps of the vector's size
    # apart (hypothesis found 2 ulps, 4.4e-16, at phi = 2e-6, theta = 1.125)
    tol = 8.0 * np.finfo(float).eps * max(1.0, np.abs(v).max())
    np.testing.assert_allclose(ned_to_body(v, psi, phi, theta), m.T @ v, rtol=0, atol=tol)
    np.testing.assert_allclose(level_to_body(v, phi, theta), level.T @ v, rtol=0, atol=tol)
    np.testing.assert_allclose(body_to_level(v, phi, theta), level @ v, rtol=0, atol=tol)
    np.testing.assert_allclose(body_to_level(level_to_body(v, phi, theta), phi, theta), v, rtol=0, atol=tol)


def test_batches_broadcast_and_the_component_forms_are_the_formulas():
    rng = np.random.default_rng(1)
    psi, phi, theta = rng.uniform(-4, 4, (4, 1)), rng.uniform(-1, 1, 5), rng.uniform(-0.5, 0.5, (4, 5))
    v = rng.normal(size=3)
    got = ned_to_body(v, psi, phi, theta)
    assert got.shape == (4, 5, 3)
    want = np.einsum("...ji,j->...i", r_nb(*np.broadcast_arrays(psi, phi, theta)), v)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
    # Each element is the formula called in plain Python on floats, bit for bit (math's cos and sin
    # and numba's are the same C library's); and the component forms take arrays elementwise.
    p, f, t = (np.broadcast_to(x, (4, 5)) for x in (psi, phi, theta))
    for i, j in ((0, 0), (3, 4), (2, 1)):
        c = (math.cos(p[i, j]), math.sin(p[i, j]), math.cos(f[i, j]), math.sin(f[i, j]), math.cos(t[i, j]),
             math.sin(t[i, j]))
        assert tuple(got[i, j]) == ned_to_body_xyz(*v.tolist(), *c)
        assert tuple(level_to_body(v, f[i, j], t[i, j])) == level_to_body_xyz(*v.tolist(), *c[2:])
        assert tuple(body_to_level(v, f[i, j], t[i, j])) == body_to_level_xyz(*v.tolist(), *c[2:])
    cs = [np.cos(f), np.sin(f), np.cos(t), np.sin(t)]
    arrays = body_to_level_xyz(*(np.full((4, 5), x) for x in v), *cs)
    np.testing.assert_array_equal(np.stack(arrays, -1), body_to_level(v, f, t))
    with pytest.raises(ValueError, match=r"vector_ned must have shape \(\.\.\., 3\), got shape \(2,\)"):
        ned_to_body([1.0, 2.0], 0.0, 0.0, 0.0)


@settings(max_examples=200, deadline=None)
@given(st.floats(-1e7, 1e7, allow_nan=False))
def test_wrap_lands_in_the_interval_by_whole_turns(a):
    w = wrap_angle(a)
    assert type(w) is float and -math.pi <= w < math.pi
    turns = (a - w) / (2.0 * math.pi)
    assert abs(turns - round(turns)) < 1e-9 * max(1.0, abs(a))
    if -math.pi <= a < math.pi:
        assert w == a  # exact inside the interval
    assert w == wrap(a)  # the formula in plain Python gives the compiled loop's bits


def test_wrap_arrays_ends_and_non_finite():
    a = np.array([[-math.pi, math.pi, 3 * math.pi], [-3 * math.pi, 1e300, -0.0]])
    w = wrap_angle(a)
    assert w.shape == a.shape and w.dtype == np.float64
    np.testing.assert_array_equal(w[0], [-math.pi, -math.pi, -math.pi])
    assert w[1, 0] == -math.pi and -math.pi <= w[1, 1] < math.pi
    assert wrap_angle(np.nextafter(math.pi, 0.0)) == np.nextafter(math.pi, 0.0)
    assert math.isnan(wrap_angle(math.inf)) and math.isnan(wrap_angle(-math.inf))
    assert np.isnan(wrap_angle([math.nan, math.inf])).all()
    assert wrap_angle(7) == wrap(7.0) and wrap_angle([7]).shape == (1,)


def test_import_compass_loads_no_numba():
    code = "import sys, compass; compass.EarthField.dipole(50.0, 18e-6); print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
