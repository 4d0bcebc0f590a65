"""Tests of compass.sensors: the magnetometer's error model and the inclinometer."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from compass import Inclinometer, Magnetometer, accelerometer_attitude, inclinometer_reading, magnetometer_xyz
from compass.sensors import magnetometer_errors, sensor_tuple


def test_perfect_and_default_magnetometer():
    b = np.array([[18e-6, -3e-6, 45e-6], [-1e-6, 2e-6, 150e-6]])
    np.testing.assert_array_equal(Magnetometer.perfect().measure(b), b)
    clipped = Magnetometer().measure(b)  # +-100 uT range by default
    np.testing.assert_array_equal(clipped[0], b[0])
    assert clipped[1, 2] == 100e-6


def test_error_model_order_and_values():
    matrix = np.array([[1.02, 0.01, 0.0], [-0.01, 0.98, 0.005], [0.0, 0.0, 1.0]])
    sensor = Magnetometer(bias=(1e-7, -2e-7, 3e-7), matrix=matrix, limit=50e-6, resolution=1e-8)
    b = np.array([[20e-6, 5e-6, 40e-6], [10e-6, -60e-6, -70e-6]])
    expected = np.round(np.clip(b @ matrix.T + sensor.bias, -50e-6, 50e-6) / 1e-8) * 1e-8
    np.testing.assert_allclose(sensor.measure(b), expected, rtol=0, atol=1e-20)
    # The component form agrees for Python floats (one ship) and arrays.
    one = magnetometer_xyz(sensor, float(b[1, 0]), float(b[1, 1]), float(b[1, 2]), None)
    np.testing.assert_allclose(one, expected[1], rtol=0, atol=1e-20)
    assert sensor.matrix_terms is not None and Magnetometer().matrix_terms is None
    assert Magnetometer().bias_terms is None


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-2e-4, 2e-4), min_size=3, max_size=3), st.floats(1e-6, 1e-4),
       st.sampled_from([0.0, 1e-9, 3e-8, 1e-6]))
def test_range_and_resolution_closed_forms(b, limit, step):
    """sat: the axis is limit * sign(b) beyond the range, itself inside; Q: the nearest multiple of the
    step, halves to even (numpy's round), so the error is at most half a step."""
    sensor = Magnetometer(limit=limit, resolution=step)
    got = sensor.measure(np.array(b))
    clipped = np.clip(b, -limit, limit)
    want = clipped if step == 0.0 else np.round(clipped / step) * step
    np.testing.assert_array_equal(got, want)
    for g, c, v in zip(got, clipped, b, strict=True):
        assert abs(g - c) <= 0.5 * step * (1 + 1e-12)
        if abs(v) >= limit and step == 0.0:
            assert g == math.copysign(limit, v)
    # Each element is the formula of one field called in plain Python, bit for bit.
    assert tuple(got) == magnetometer_errors(*b, 0.0, 0.0, 0.0, sensor_tuple(sensor.terms))


def test_noise_statistics_and_reproducibility():
    sensor = Magnetometer(noise=0.2e-6, limit=math.inf)
    b = np.zeros((20000, 3))
    m = sensor.measure(b, np.random.default_rng(1))
    assert np.std(m) == pytest.approx(0.2e-6, rel=0.02)
    assert abs(np.mean(m)) < 0.01e-6
    np.testing.assert_array_equal(m, sensor.measure(b, np.random.default_rng(1)))
    # One draw of shape (3, n): axis 0 is x, y, z.
    w = np.random.default_rng(1).normal(0.0, 0.2e-6, (3, 20000))
    np.testing.assert_array_equal(m, w.T)
    # The single-ship float path draws the same numbers.
    x, y, z = magnetometer_xyz(sensor, 0.0, 0.0, 0.0, np.random.default_rng(1))
    np.testing.assert_array_equal([x, y, z], np.random.default_rng(1).normal(0.0, 0.2e-6, 3))
    with pytest.raises(TypeError, match="rng must be"):
        sensor.measure(b)


@pytest.mark.parametrize(("kwargs", "exc", "match"), [
    (dict(noise=-1e-9), ValueError, "noise must be >= 0"),
    (dict(noise=float("nan")), ValueError, "noise must be a finite"),
    (dict(bias=(0.0, 0.0)), ValueError, r"bias must have shape \(3,\)"),
    (dict(matrix=np.eye(2)), ValueError, r"matrix must have shape \(3, 3\)"),
    (dict(matrix=np.zeros((3, 3))), ValueError, "matrix must be invertible"),
    (dict(limit=0.0), ValueError, "limit must be > 0"),
    (dict(resolution=-1.0), ValueError, "resolution must be >= 0"),
    (dict(limit="big"), TypeError, "limit must be a real number"),
])
def test_bad_magnetometer(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        Magnetometer(**kwargs)


def test_bad_readings():
    with pytest.raises(ValueError, match=r"b must have shape \(\.\.\., 3\)"):
        Magnetometer().measure(np.zeros(4))
    with pytest.raises(ValueError, match="b must be finite"):
        Magnetometer().measure([0.0, np.nan, 0.0])
    with pytest.raises(TypeError, match="rng must be a numpy"):
        Magnetometer().measure([0.0, 0.0, 0.0], rng=np.random.RandomState(0))


def test_inclinometer_bias_noise():
    incl = Inclinometer(roll_noise=0.01, pitch_noise=0.002, roll_bias=0.02, pitch_bias=-0.01)
    roll, pitch = np.full(20000, 0.1), np.full(20000, 0.05)
    m_roll, m_pitch = incl.measure(roll, pitch, np.random.default_rng(2))
    assert np.mean(m_roll) == pytest.approx(0.12, abs=3e-4)
    assert np.std(m_roll) == pytest.approx(0.01, rel=0.03)
    assert np.mean(m_pitch) == pytest.approx(0.04, abs=1e-4)
    assert np.std(m_pitch) == pytest.approx(0.002, rel=0.03)
    exact = Inclinometer().measure(roll, pitch)
    np.testing.assert_array_equal(exact[0], roll)
    with pytest.raises(TypeError, match="rng must be"):
        incl.measure(roll, pitch)
    with pytest.raises(ValueError, match="roll_noise must be >= 0"):
        Inclinometer(roll_noise=-0.1)
    with pytest.raises(ValueError, match=r"lever_arm must have shape \(3,\)"):
        Inclinometer(lever_arm=(1.0, 2.0))
    with pytest.raises(ValueError, match="gravity must be > 0"):
        Inclinometer(gravity=0.0)
    with pytest.raises(ValueError, match="pitch must be finite"):
        Inclinometer().measure(0.0, float("nan"))


def test_accelerometer_inclinometer_at_rest_is_exact():
    roll = np.linspace(-0.5, 0.5, 11)
    pitch = np.linspace(-0.2, 0.2, 11)
    m_roll, m_pitch = accelerometer_attitude(roll, pitch, (10.0, 2.0, -15.0))
    np.testing.assert_allclose(m_roll, roll, atol=1e-15)
    np.testing.assert_allclose(m_pitch, pitch, atol=1e-15)


def test_accelerometer_inclinometer_in_a_turn_and_rolling():
    g = 9.80665
    # Steady starboard turn, upright: the centripetal acceleration U r points to starboard, the apparent
    # vertical swings outward (to port) and the sensor reads a port heel of atan(U r / g).
    u, r = 7.7, 0.01
    m_roll, m_pitch = accelerometer_attitude(0.0, 0.0, (0.0, 0.0, 0.0), speed=u, yaw_rate=r)
    assert m_roll == pytest.approx(-math.atan(u * r / g), rel=1e-12) and m_pitch == pytest.approx(0.0)
    # A sensor 15 m above the roll axis (z = -15) under roll acceleration p' feels 15 p' to starboard.
    m_roll, _ = accelerometer_attitude(0.0, 0.0, (0.0, 0.0, -15.0), roll_acceleration=0.02)
    assert m_roll == pytest.approx(-math.atan(15 * 0.02 / g), rel=1e-12)
    # 40 m forward of the centre, yaw acceleration r' pushes it to starboard, yaw rate pulls it aft.
    m_roll, m_pitch = accelerometer_attitude(0.0, 0.0, (40.0, 0.0, 0.0), yaw_rate=0.02,
                                             yaw_acceleration=0.001)
    f = np.array([-0.02**2 * 40.0, 0.001 * 40.0, -g])
    assert m_roll == pytest.approx(math.atan2(-f[1], -f[2]), rel=1e-12)
    assert m_pitch == pytest.approx(math.atan2(f[0], math.hypot(f[1], f[2])), rel=1e-12)
    assert m_pitch < 0  # the centripetal pull aft reads as bow down
    # Through the Inclinometer with a lever arm, plus bias.
    incl = Inclinometer(roll_bias=0.001, lever_arm=(0.0, 0.0, 0.0))
    got_roll, _ = incl.measure(0.0, 0.0, speed=u, yaw_rate=r)
    assert got_roll == pytest.approx(-math.atan(u * r / g) + 0.001, rel=1e-12)
    # Batched.
    rolls, _ = inclinometer_reading(incl, np.zeros(5), np.zeros(5), None, speed=np.full(5, u),
                                    yaw_rate=np.linspace(-r, r, 5))
    assert rolls.shape == (5,) and rolls[0] > 0 > rolls[-1]
    with pytest.raises(ValueError, match="speed must be finite"):
        incl.measure(0.0, 0.0, speed=np.inf)
