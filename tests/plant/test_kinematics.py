"""plant.kinematics against the closed form of a circle, at several step lengths, and the current's sign."""

import math

import numpy as np
import pytest

from plant.kinematics import chord, current_velocity, position_increment


@pytest.mark.parametrize("dt", [0.1, 1.0, 7.0, 60.0])
def test_steps_of_a_constant_turn_land_on_the_circle_whatever_dt(dt):
    """A ship at U turning at r from heading psi0 sails the circle of radius U / r:
    north(t) = (U / r)(sin(psi0 + r t) - sin psi0), east(t) = (U / r)(cos psi0 - cos(psi0 + r t))."""
    speed, rate, psi0 = 7.7, math.radians(0.5), 0.3
    steps = round(1800.0 / dt)
    psi = psi0 + rate * dt * np.arange(steps + 1)
    dn, de = position_increment(psi[:-1], psi[1:], dt, speed)
    north, east = np.cumsum(dn), np.cumsum(de)
    t = dt * np.arange(1, steps + 1)
    radius = speed / rate
    np.testing.assert_allclose(north, radius * (np.sin(psi0 + rate * t) - math.sin(psi0)), atol=1e-8 * radius)
    np.testing.assert_allclose(east, radius * (math.cos(psi0) - np.cos(psi0 + rate * t)), atol=1e-8 * radius)


def test_straight_steps_and_the_scalar_form_agree():
    dn, de = position_increment(1.0, 1.0, 10.0, 5.0)
    assert (float(dn), float(de)) == pytest.approx((50.0 * math.cos(1.0), 50.0 * math.sin(1.0)))
    rng = np.random.default_rng(0)
    for _ in range(20):
        a, b = rng.uniform(-4, 4, 2)
        dt, u = rng.uniform(0.1, 20.0), rng.uniform(0.0, 12.0)
        n, e = position_increment(a, b, dt, u)
        assert chord(a, b, dt, u) == pytest.approx((float(n), float(e)), rel=1e-13, abs=1e-12)


def test_a_current_from_a_direction_sets_the_other_way():
    vn, ve = current_velocity(0.5, math.radians(90.0))  # from the east: sets west
    assert float(vn) == pytest.approx(0.0, abs=1e-15) and float(ve) == pytest.approx(-0.5)
    vn, ve = current_velocity(1.0, 0.0)  # from the north: sets south
    assert (float(vn), float(ve)) == pytest.approx((-1.0, 0.0))


def test_bad_input_names_the_argument():
    with pytest.raises(ValueError, match="speed"):
        position_increment(0.0, 0.1, 1.0, -1.0)
    with pytest.raises(ValueError, match="dt"):
        position_increment(0.0, 0.1, 0.0, 1.0)
    with pytest.raises(ValueError, match="psi1"):
        position_increment(0.0, math.nan, 1.0, 1.0)
    with pytest.raises(ValueError, match="speed_m_s"):
        current_velocity(-0.1, 0.0)
