"""Direct and reverse spirals (plant/manoeuvres.py) and the characteristic's fit (plant/characteristic.py).

Truths: the steady turns of the characteristic's closed form (the stable roots of H(r) = K delta),
the loop a directionally unstable ship's characteristic implies (where H'(r) = 0), exact recovery
from noise-free points, coverage of the 95 % intervals over noise seeds.
"""

import math

import numpy as np
import pytest

import plant
from plant import presets


@pytest.fixture(scope="module")
def mariner_reverse():
    ship = presets.get("mariner")
    top = plant.steady_rate_of_turn(ship, ship.gear.rudder_limit)
    return ship, plant.reverse_spiral(ship, np.linspace(-0.95, 0.95, 15) * top)


@pytest.mark.parametrize("name", ["mariner", "frigate-9", "tanker"])
def test_direct_spiral_settles_on_the_stable_steady_turns(name):
    ship = presets.get(name)
    res = plant.spiral(ship)
    assert res.settled.all()
    assert res.rudder.size == 2 * len([a for a in plant.manoeuvres.SPIRAL_RUDDERS_DEG
                                       if math.radians(abs(a)) <= ship.gear.rudder_limit]) - 1
    st = ship.steering
    for d, r in zip(res.rudder, res.rate, strict=True):
        # a steady turn: H(r) = K delta, and a stable one (the closed form's stable roots)
        assert st.characteristic(r) == pytest.approx(st.K * d, abs=1e-3 * abs(st.K) * ship.gear.rudder_limit)
        stable = plant.manoeuvres._steady_rates(st, float(d), stable=True)
        assert min(abs(r - s) for s in stable) < 1e-3 * max(abs(r), 1e-3)


def test_unstable_ship_shows_its_hysteresis_loop():
    ship = presets.get("tanker")
    st = ship.steering
    res = plant.spiral(ship)
    low, high = res.loop
    # the loop's edge: the largest rudder angle on the unstable branch, where H'(r) = 0 (r|r| form:
    # 1 + 2 n2 r = 0, delta = H(r) / K)
    r_edge = -1.0 / (2.0 * st.n2)
    edge = abs(st.characteristic(r_edge) / st.K)
    assert math.radians(3.0) < edge < math.radians(5.0)
    # the loop holds every spiral angle inside the edge, none outside
    angles = np.abs(res.rudder)
    inside = angles[angles < edge - 1e-9]
    assert high == pytest.approx(inside.max()) and low == pytest.approx(-inside.max())
    # at 0 deg the ship turns on, to the side it came from: to port coming down, to starboard going up
    zero = np.flatnonzero(res.rudder == 0.0)
    assert res.rate[zero[0]] > 0.0 > res.rate[zero[1]] or res.rate[zero[0]] < 0.0 < res.rate[zero[1]]
    assert plant.spiral(presets.get("mariner")).loop is None  # a stable ship has none
    assert "loop" in res.table()


def test_reverse_spiral_holds_the_unstable_branch():
    ship = presets.get("tanker")
    st = ship.steering
    rates = np.radians(np.linspace(-0.5, 0.5, 11))
    res = plant.reverse_spiral(ship, rates)
    assert res.settled.all() and res.loop is None
    np.testing.assert_allclose(res.rudder, [st.characteristic(r) / st.K for r in rates],
                               atol=math.radians(0.02))
    # small rates need rudder against the turn: the unstable branch
    small = np.abs(rates) < -1.0 / (2.0 * st.n2)
    assert np.all(res.rudder[small] * rates[small] <= 0.0)


def test_noise_free_reverse_spiral_gives_the_characteristic_back(mariner_reverse):
    ship, res = mariner_reverse
    st = ship.steering
    fit = plant.identify_characteristic(res)
    assert fit["K"] == pytest.approx(st.K, rel=5e-3)  # the points settle to 1e-4 of their rudder
    assert fit["n3"] == pytest.approx(st.n3, rel=2e-2)
    assert fit["n5"] == pytest.approx(st.n5, rel=2e-2)
    assert abs(fit["rudder_offset"]) < math.radians(0.01)
    model = plant.NomotoSecondOrder(T1=st.T1, T2=st.T2, T3=st.T3, **fit.coefficients())
    for r in res.rate:
        assert model.characteristic(r) / model.K == pytest.approx(st.characteristic(r) / st.K,
                                                                  abs=math.radians(0.05))


@pytest.mark.parametrize("given_k", [True, False])
def test_intervals_cover_the_truth(mariner_reverse, given_k):
    """Rudder readings with 0.2 deg of noise: the 95 % intervals of n3 and n5 hold the truth in about
    95 % of 200 seeds (exact for the linear fit with K given; the delta method's with K estimated)."""
    ship, res = mariner_reverse
    st = ship.steering
    rng = np.random.default_rng(3)
    hits = {"n3": 0, "n5": 0}
    seeds = 200
    for _ in range(seeds):
        noisy = res.rudder + rng.normal(0.0, math.radians(0.2), res.rudder.size)
        fit = plant.identify_characteristic(noisy, res.rate, K=st.K if given_k else None)
        for name in hits:
            lo, hi = fit.interval(name)
            hits[name] += lo <= getattr(st, name) <= hi
    for name, n in hits.items():
        assert 0.89 <= n / seeds <= 0.99, (name, n)


def test_a_trial_short_of_the_rudder_it_needs_warns():
    ship = presets.get("mariner")
    turns = [plant.turning_circle(ship, math.radians(a), dt=0.5) for a in (-15, -10, -5, 5, 10, 15)]
    rudder, rate = plant.steady_points(turns)
    with pytest.warns(UserWarning, match="extrapolation"):
        fit = plant.identify_characteristic(rudder, rate, K=ship.steering.K, needed=math.radians(35.0))
    lo, hi = fit.interval("n3")
    assert fit.largest_rudder == pytest.approx(math.radians(15.0), abs=1e-6)
    assert lo < hi


def test_bad_input():
    res = plant.spiral(presets.get("frigate-9"), np.radians([20.0, 10.0, 0.0]))
    with pytest.raises(ValueError, match="terms"):
        plant.identify_characteristic(res, terms=("n4",))
    with pytest.raises(ValueError, match="at least"):
        plant.identify_characteristic(res)
    with pytest.raises(ValueError, match="rate must be given"):
        plant.identify_characteristic(np.zeros(5))
    with pytest.raises(ValueError, match="rudders must be within"):
        plant.spiral(presets.get("frigate-9"), np.radians([40.0]))
    with pytest.raises(ValueError, match="rates must be"):
        plant.reverse_spiral(presets.get("frigate-9"), [])
    with pytest.raises(TypeError, match="ship"):
        plant.spiral("mariner")
