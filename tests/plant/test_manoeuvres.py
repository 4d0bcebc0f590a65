"""Zig-zag, turning circle and the IMO criteria (plant/manoeuvres.py)."""

import dataclasses
import math

import numpy as np
import pytest
import scipy.integrate

import plant
from plant import presets


def _ideal(ship):
    """The ship linearised about straight running, with an ideal gear (the closed forms' model)."""
    return plant.Ship(ship.steering.linear_part(), plant.SteeringGear.ideal(), ship.motions, ship.length,
                      ship.speed)


@pytest.mark.parametrize("lv,first,second", [(5.0, 10.0, 25.0), (10.0, 10.0, 25.0), (20.0, 15.0, 32.5),
                                             (29.9, 19.95, 39.925), (30.0, 20.0, 40.0), (45.0, 20.0, 40.0)])
def test_imo_overshoot_limits(lv, first, second):
    assert math.degrees(plant.imo_first_overshoot_limit(lv)) == pytest.approx(first, rel=1e-12)
    assert math.degrees(plant.imo_second_overshoot_limit(lv)) == pytest.approx(second, rel=1e-12)


def _zigzag_reference(ship, rudder, change):
    """Independent solution: first-order Nomoto, ideal gear, solve_ivp with heading events."""
    k, t_ = ship.steering.K, ship.steering.T
    t0, x = 0.0, np.zeros(2)
    sign, peaks = 1.0, []
    for _ in range(3):
        def rhs(t, y, d=sign * rudder):
            return [y[1], (k * d - y[1]) / t_]

        def reach(t, y, s=sign):
            return y[0] - s * change

        reach.terminal, reach.direction = True, sign
        sol = scipy.integrate.solve_ivp(rhs, (t0, t0 + 5000), x, events=reach, rtol=1e-12, atol=1e-14,
                                        method="DOP853", dense_output=True)
        t0, x = sol.t_events[0][0], sol.y_events[0][0]
        sign = -sign

        def turn(t, y):
            return y[1]

        turn.terminal = True
        sol2 = scipy.integrate.solve_ivp(lambda t, y, d=sign * rudder: [y[1], (k * d - y[1]) / t_],
                                         (t0, t0 + 5000), x, events=turn, rtol=1e-12, atol=1e-14,
                                         method="DOP853")
        peaks.append(abs(sol2.y_events[0][0][0]) - change)
    return peaks


def test_zigzag_against_independent_event_integration():
    ship = _ideal(presets.get("mariner-first-order"))
    rudder = math.radians(10.0)
    got = plant.zigzag(ship, rudder, dt=0.5)
    ref = _zigzag_reference(ship, rudder, rudder)
    np.testing.assert_allclose(got.overshoots[:2], ref[:2], rtol=1e-7)


@pytest.mark.parametrize("angle", [10.0, 20.0])
def test_zigzag_converges_when_dt_is_halved(angle):
    # from 0.2 to 0.1 s (the default): the change is first order in dt, so the default's own error is
    # about the change measured here, far inside the bounds
    ship = presets.get("mariner")
    a = plant.zigzag(ship, math.radians(angle), dt=0.2)
    b = plant.zigzag(ship, math.radians(angle), dt=0.1)
    diff = np.degrees(np.abs(np.array(a.overshoots) - np.array(b.overshoots)))
    assert np.all(diff < 0.01)
    assert abs(a.period - b.period) < 0.05


def test_mariner_against_imo():
    ship = presets.get("mariner")
    z10 = plant.zigzag(ship, math.radians(10.0))
    z20 = plant.zigzag(ship, math.radians(20.0))
    lv = ship.length / ship.speed
    assert z10.first_limit == plant.imo_first_overshoot_limit(lv)
    assert z10.second_limit == plant.imo_second_overshoot_limit(lv)
    assert z20.first_limit == math.radians(25.0) and z20.second_limit is None
    expected = z10.first_overshoot <= z10.first_limit and z10.second_overshoot <= z10.second_limit
    assert z10.passes_imo is expected
    assert 0 < z10.first_overshoot and 0 < z10.second_overshoot
    # the rudder really alternates at the switching headings
    tr = z10.trajectory
    for te in z10.execute_times[1:3]:
        i = np.searchsorted(tr.t, te)
        assert abs(abs(tr.psi[i]) - math.radians(10.0)) < 1e-9
    other = plant.zigzag(ship, math.radians(15.0), dt=0.5)  # no IMO criterion for a 15/15 test, at any dt
    assert other.passes_imo is None


def test_unstable_tanker_zigzag():
    # the linearisation: a first overshoot of about 60 deg against the 20 deg limit, at 0.5 s as at the
    # default 0.1 s
    tanker = presets.get("tanker")
    linear = dataclasses.replace(tanker, steering=tanker.steering.linear_part())
    z = plant.zigzag(linear, math.radians(10.0), dt=0.5, max_time=2000.0)
    assert z.first_overshoot > z.first_limit
    assert z.passes_imo is False
    # with its characteristic the ship comes back, late: the second overshoot near three times the first
    # (12 and 32 deg), inside IMO's 20 and 40 deg for L / V = 43 s
    z = plant.zigzag(presets.get("tanker"), math.radians(10.0), dt=0.5, max_time=2000.0)
    assert z.second_overshoot > 2.5 * z.first_overshoot
    assert z.passes_imo is True


def test_turning_circle_against_quadrature():
    """First-order linear Nomoto, ideal gear: psi(t) closed form, track by adaptive quadrature."""
    ship = _ideal(presets.get("mariner-first-order"))
    k, t_, u = ship.steering.K, ship.steering.T, ship.speed
    delta = math.radians(20.0)
    res = plant.turning_circle(ship, delta, dt=0.05)

    def psi(t):
        return k * delta * (t - t_ * (1.0 - math.exp(-t / t_)))

    def t_at(angle):
        return scipy.optimize.brentq(lambda t: psi(t) - angle, 0.0, 1e4, xtol=1e-14)

    t90, t180 = t_at(math.pi / 2), t_at(math.pi)
    advance = scipy.integrate.quad(lambda t: u * math.cos(psi(t)), 0, t90, epsabs=1e-12)[0]
    transfer = scipy.integrate.quad(lambda t: u * math.sin(psi(t)), 0, t90, epsabs=1e-12)[0]
    tactical = scipy.integrate.quad(lambda t: u * math.sin(psi(t)), 0, t180, epsabs=1e-12)[0]
    assert res.time_90 == pytest.approx(t90, rel=1e-9)
    assert res.advance == pytest.approx(advance, rel=1e-6)
    assert res.transfer == pytest.approx(transfer, rel=1e-6)
    assert res.tactical_diameter == pytest.approx(tactical, rel=1e-6)
    assert res.steady_diameter == pytest.approx(2 * u / (k * delta), rel=1e-12)
    # port and starboard mirror each other at any step: compared at a coarse one
    starboard, port = (plant.turning_circle(ship, d, dt=0.5) for d in (delta, -delta))
    assert port.advance == pytest.approx(starboard.advance, rel=1e-12)
    assert port.tactical_diameter == pytest.approx(starboard.tactical_diameter, rel=1e-12)


@pytest.mark.parametrize("name", ["frigate-9", "mariner", "tanker"])
def test_steady_rate_of_turn_solves_the_characteristic(name):
    ship = presets.get(name)
    st = ship.steering
    r = plant.steady_rate_of_turn(ship, 0.3)
    assert st.n5 * r**5 + st.n3 * r**3 + st.n2 * abs(r) * r + st.n1 * r == pytest.approx(st.K * 0.3,
                                                                                   rel=1e-12)
    assert r > 0.0  # to starboard, as the rudder; the unstable tanker too, on its stable branch
    # the tanker's linearisation has no stable turn
    assert math.isnan(plant.steady_rate_of_turn(_ideal(presets.get("tanker")), 0.3))


def test_initial_turning():
    ship = _ideal(presets.get("mariner-first-order"))
    k, t_ = ship.steering.K, ship.steering.T
    d = math.radians(10.0)
    t10 = scipy.optimize.brentq(lambda t: k * d * (t - t_ * (1 - math.exp(-t / t_))) - d, 0, 1e4, xtol=1e-13)
    assert plant.initial_turning(ship) == pytest.approx(ship.speed * t10, rel=1e-9)


def test_bad_manoeuvre_input():
    ship = presets.get("mariner")
    with pytest.raises(ValueError, match="rudder"):
        plant.zigzag(ship, math.radians(40.0))
    with pytest.raises(ValueError, match="rudder"):
        plant.zigzag(ship, -0.1)
    with pytest.raises(ValueError, match="change"):
        plant.zigzag(ship, 0.1, 0.0)
    with pytest.raises(ValueError, match="dt"):
        plant.zigzag(ship, 0.1, dt=0.0)
    with pytest.raises(ValueError, match="overshoots"):
        plant.zigzag(ship, 0.1, overshoots=1)
    with pytest.raises(ValueError, match="rudder"):
        plant.turning_circle(ship, 0.0)
    with pytest.raises(ValueError, match="length_over_speed"):
        plant.imo_first_overshoot_limit(0.0)
    with pytest.raises(TypeError, match="ship"):
        plant.turning_circle("mariner")
