"""The presets' steering characteristics against the nonlinear ships of their sources (plant/presets.py).

Truths: the nonlinear Mariner of MSS mariner.m (tests/plant/mariner_reference.py, its spiral and its
turning circle integrated by DOP853), the linearisation at straight running (K and the time constants
unchanged), the turning figures the presets' docstrings state.
"""

import math

import mariner_reference
import numpy as np
import pytest

import plant
from plant import presets

ANGLES_DEG = (2.0, 5.0, 10.0, 20.0, 35.0)


@pytest.fixture(scope="module")
def reference_rates():
    """The nonlinear Mariner's steady rates (rad/s) at ANGLES_DEG off its straight-running rudder, mean of
    both sides."""
    d0 = mariner_reference.straight_running_rudder()
    out = []
    for a in ANGLES_DEG:
        port = mariner_reference.steady_turn(d0 - math.radians(a))[2]
        starboard = mariner_reference.steady_turn(d0 + math.radians(a))[2]
        out.append(0.5 * (starboard - port))
    return np.array(out)


def test_the_reference_reproduces_the_published_spiral(reference_rates):
    # the table of the nonlinear Mariner (deg/s, rudder from the straight-running angle), to its
    # two digits
    np.testing.assert_allclose(np.degrees(reference_rates), [0.25, 0.39, 0.49, 0.58, 0.61], atol=0.006)


@pytest.mark.parametrize("name", ["mariner", "mariner-first-order"])
def test_mariner_steady_rates_within_a_quarter_of_the_nonlinear_ship(name, reference_rates):
    ship = presets.get(name)
    got = np.array([plant.steady_rate_of_turn(ship, math.radians(a)) for a in ANGLES_DEG])
    ratio = got / reference_rates
    assert np.all(np.abs(ratio - 1.0) < 0.25), ratio
    # and the fit is closer than that where the speed loss in the turn is small
    assert np.all(np.abs(ratio[:3] - 1.0) < 0.05), ratio


def test_mariner_turning_circle_within_a_quarter_of_the_nonlinear_ship():
    sides = [mariner_reference.turning_circle(s * math.radians(35.0)) for s in (1.0, -1.0)]
    ref = {k: 0.5 * (sides[0][k] + sides[1][k]) for k in ("tactical_diameter", "steady_diameter", "advance")}
    tc = plant.turning_circle(presets.get("mariner"), math.radians(35.0))
    for key, value in ref.items():
        assert abs(getattr(tc, key) / value - 1.0) < 0.25, (key, getattr(tc, key), value)


# The tactical diameter at the largest rudder, in ship lengths: between 2 and 5 L, or what the source
# says (plant/presets.py): the Mariner 6.5 L by mariner.m (the preset within 25 % of it), the frigates
# 5.1 to 5.7 L by van Amerongen's model.
TACTICAL = {"mariner": (6.5 * 0.75, 6.5 * 1.25), "mariner-first-order": (6.5 * 0.75, 6.5 * 1.25),
            "frigate-6": (5.0, 5.8), "frigate-9": (5.0, 5.8), "frigate-12": (5.0, 5.8)}


@pytest.mark.parametrize("name", presets.names())
def test_tactical_diameter_at_full_rudder(name):
    ship = presets.get(name)
    tc = plant.turning_circle(ship, ship.gear.rudder_limit, dt=0.5)
    low, high = TACTICAL.get(name, (2.0, 5.0))
    assert low <= tc.tactical_diameter / ship.length <= high


@pytest.mark.parametrize("name", presets.names())
def test_the_linearisation_at_straight_running_is_the_published_one(name):
    st = presets.get(name).steering
    lin = st.linear_part()
    assert lin.is_linear and lin.K == st.K
    a, b = st.linear_coefficients
    a_lin, b_lin = lin.linear_coefficients
    np.testing.assert_array_equal(a, a_lin)
    np.testing.assert_array_equal(b, b_lin)
    # H'(0) = n1: the slope of the characteristic at r = 0, by a central difference
    h = 1e-9
    assert (st.characteristic(h) - st.characteristic(-h)) / (2 * h) == pytest.approx(st.n1, rel=1e-6)
    assert st.characteristic(-0.01) == -st.characteristic(0.01)  # odd


def test_the_characteristic_is_checked():
    with pytest.raises(ValueError, match="n5"):
        plant.NomotoFirstOrder(K=0.1, T=10.0, n5=-1.0)
    with pytest.raises(ValueError, match="n3 must be zero or have the sign of T1 T2"):
        plant.NomotoSecondOrder(K=-0.02, T1=-100.0, T2=10.0, T3=20.0, n3=5.0)
    with pytest.raises(ValueError, match="n5"):
        plant.NomotoSecondOrder(K=0.2, T1=100.0, T2=10.0, T3=20.0, n5=-5.0)


@pytest.mark.parametrize("name", presets.names())
def test_linear_range_is_where_the_linear_gain_departs_by_ten_per_cent(name):
    ship = presets.get(name)
    st = ship.steering
    rate, rudder = plant.linear_range(st)
    assert abs(st.characteristic(rate) / (st.n1 * rate) - 1.0) == pytest.approx(0.1, rel=1e-9)
    inside = np.linspace(0.0, rate, 50)[1:-1]
    assert np.all(np.abs(np.array([st.characteristic(r) for r in inside]) / (st.n1 * inside) - 1.0) < 0.1)
    if st.directionally_stable:
        # the linear model's steady rate K delta against the nonlinear ship's at that rudder
        assert st.K * rudder / plant.steady_rate_of_turn(ship, rudder) == pytest.approx(1.1, rel=1e-9)
    assert plant.linear_range(st.linear_part()) == (math.inf, math.inf)


@pytest.mark.parametrize("name", presets.names())
def test_characteristic_slope_is_the_derivative_of_the_characteristic(name):
    """plant.ship's stiffness check reads the slope: it must be dH/dr (central differences, O(h^2))."""
    steering = presets.get(name).steering
    h = 1e-6
    for r in np.linspace(-0.03, 0.03, 12):  # 12 points miss r = 0, where abs(r) r has no second derivative
        numeric = (steering.characteristic(r + h) - steering.characteristic(r - h)) / (2.0 * h)
        assert steering.characteristic_slope(r) == pytest.approx(numeric, rel=1e-6, abs=1e-9)
