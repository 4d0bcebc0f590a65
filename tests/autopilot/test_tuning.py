"""Tests of autopilot.tune: the closed-form optimum, stationarity, grid search, unstable ships, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import plant
from autopilot import (
    FilterRatio,
    LinearPlant,
    PDAutopilot,
    TuningError,
    TuningResult,
    cost,
    cost_map,
    first_order_optimum,
    methods,
    register_method,
    tune,
)
from autopilot.control.cost import LoopCost
from plant import NomotoFirstOrder, NomotoSecondOrder, SteeringGear

MARINER2 = NomotoSecondOrder(0.185, 118.0, 7.8, 18.5)
TANKER = NomotoSecondOrder(-0.019, -124.1, 16.4, 46.0)


def theory_cost(k, t, kp, td, lam, e):
    a0 = k * kp / t
    a1 = (1.0 + k * kp * td) / t
    ie = (a0 + a1**2) / (2.0 * a0 * a1)
    return e**2 * (ie + lam * kp**2 * (ie - td + td**2 * a0 / (2.0 * a1)))


@pytest.mark.parametrize(("k", "t"), [(0.185, 107.3), (0.5, 20.0), (0.03, 400.0)])
@pytest.mark.parametrize("lam", [0.01, 0.1, 1.0, 5.0])
def test_first_order_optimal_gain_is_one_over_sqrt_lambda(k, t, lam):
    # Start far from the optimum so that the optimiser, not the closed-form start, finds it.
    res = tune(NomotoFirstOrder(k, t), lam, 0.2, start=(1.0, 1.0))
    assert res.gain == pytest.approx(1.0 / math.sqrt(lam), rel=1e-6)
    kp, td = first_order_optimum(NomotoFirstOrder(k, t), lam)
    assert res.derivative_time == pytest.approx(td, rel=1e-6)
    # The optimum's J equals the closed form (docs/theory/autopilot.md) at the optimal gains.
    assert res.cost.total == pytest.approx(theory_cost(k, t, kp, td, lam, 0.2), rel=1e-9)
    at_result = theory_cost(k, t, res.gain, res.derivative_time, lam, 0.2)
    assert res.cost.total == pytest.approx(at_result, rel=1e-9)
    assert not any(res.at_bound)


@settings(max_examples=15, deadline=None)
@given(
    k=st.floats(0.003, 3.0),
    t=st.floats(3.0, 1000.0),
    lam=st.floats(1e-3, 30.0),
    kp0=st.floats(0.01, 100.0),
    td0=st.floats(0.1, 1000.0),
)
def test_first_order_optimum_from_any_start(k, t, lam, kp0, td0):
    res = tune(NomotoFirstOrder(k, t), lam, 0.1, start=(kp0, td0))
    kp, td = first_order_optimum(NomotoFirstOrder(k, t), lam)
    assert res.gain == pytest.approx(kp, rel=1e-6)
    assert res.derivative_time == pytest.approx(td, rel=1e-6)


@pytest.mark.parametrize("ship", [NomotoFirstOrder(0.05, 30.0, n1=-1.0), NomotoFirstOrder(-0.05, -30.0)])
def test_directionally_unstable_first_order_optimum(ship):
    # T < 0 (or n1 = -1, its Norrbin form): Kp = 1/sqrt(lambda) still holds (LQ argument), and the
    # start (1, 0.5) leaves the loop unstable, so the search must first find stabilising gains.
    assert not cost(ship, PDAutopilot(1.0, 0.5), 0.1, 0.2).stable
    res = tune(ship, 0.1, 0.2, start=(1.0, 0.5))
    assert res.gain == pytest.approx(1.0 / math.sqrt(0.1), rel=1e-6)
    assert res.derivative_time == pytest.approx(first_order_optimum(ship, 0.1)[1], rel=1e-6)


def relative_gradient(model, res, **kwargs):
    """Central differences of cost() in log(Kp), log(Td), divided by J."""
    h = 1e-4
    out = []
    for k in range(2):
        p = np.array([res.gain, res.derivative_time])
        up, dn = p.copy(), p.copy()
        up[k] *= math.exp(h)
        dn[k] *= math.exp(-h)
        jp = cost(model, PDAutopilot(*up, **kwargs), res.cost.weight, res.cost.step).total
        jm = cost(model, PDAutopilot(*dn, **kwargs), res.cost.weight, res.cost.step).total
        out.append((jp - jm) / (2 * h) / res.cost.total)
    return np.array(out)


CASES = [
    (MARINER2, {}),
    (LinearPlant(MARINER2, SteeringGear(time_constant=2.5)), {}),
    (LinearPlant(MARINER2, SteeringGear(time_constant=2.5)), {"derivative_filter": FilterRatio(10.0)}),
    (LinearPlant(MARINER2, SteeringGear(time_constant=1.0)),
     {"derivative_filter": 1.5, "integral_time": 400.0}),
    (TANKER, {}),
]


@pytest.mark.parametrize(("model", "kwargs"), CASES)
def test_gradient_vanishes_and_grid_finds_no_lower_point(model, kwargs):
    res = tune(model, 0.1, math.radians(10.0), **kwargs)
    assert res.cost.stable and not any(res.at_bound)
    # Independent check of stationarity: finite differences of cost(), not the optimiser's gradient.
    np.testing.assert_allclose(relative_gradient(model, res, **kwargs), 0.0, atol=1e-7)
    assert np.max(np.abs(res.gradient)) < 1e-9
    gains = res.gain * np.geomspace(0.5, 2.0, 41)
    tds = res.derivative_time * np.geomspace(0.5, 2.0, 41)
    cmap = cost_map(model, gains, tds, 0.1, math.radians(10.0), **kwargs)
    assert np.min(cmap.total) >= res.cost.total * (1.0 - 1e-12)
    # A wide coarse grid too: no other basin is lower.
    wide = cost_map(model, np.geomspace(0.05, 50.0, 30), np.geomspace(0.1, 1000.0, 30), 0.1,
                    math.radians(10.0), **kwargs)
    assert np.min(wide.total) >= res.cost.total * (1.0 - 1e-12)


def test_exact_gradient_and_hessian_agree_with_finite_differences():
    model = LinearPlant(MARINER2, SteeringGear(time_constant=2.0))
    for kwargs in ({}, {"derivative_filter": FilterRatio(6.0), "integral_time": 250.0}):
        obj = LoopCost(model, 0.3, 0.2, kwargs.get("derivative_filter"), kwargs.get("integral_time"))
        kp, td = 2.5, 12.0
        j, g, h = obj(kp, td, hessian=True)
        assert j == pytest.approx(cost(model, PDAutopilot(kp, td, **kwargs), 0.3, 0.2).total, rel=1e-12)
        eps = 1e-5
        fd_g = [(obj(kp * (1 + eps), td)[0] - obj(kp * (1 - eps), td)[0]) / (2 * eps * kp),
                (obj(kp, td * (1 + eps))[0] - obj(kp, td * (1 - eps))[0]) / (2 * eps * td)]
        np.testing.assert_allclose(g, fd_g, rtol=1e-7)
        fd_h = np.column_stack([(obj(kp * (1 + eps), td)[1] - obj(kp * (1 - eps), td)[1]) / (2 * eps * kp),
                                (obj(kp, td * (1 + eps))[1] - obj(kp, td * (1 - eps))[1]) / (2 * eps * td)])
        np.testing.assert_allclose(h, fd_h, rtol=1e-6, atol=1e-8 * np.abs(h).max())


def test_optimum_independent_of_step_and_start():
    a = tune(MARINER2, 0.1, 0.05)
    b = tune(MARINER2, 0.1, 0.5, start=(10.0, 3.0))
    assert a.gain == pytest.approx(b.gain, rel=1e-8)
    assert a.derivative_time == pytest.approx(b.derivative_time, rel=1e-8)
    assert b.cost.total == pytest.approx(a.cost.total * 100.0, rel=1e-8)


def test_unstable_ship_gets_stabilising_gains_from_a_bad_start():
    res = tune(TANKER, 0.1, 0.2, start=(1.0, 0.5))  # the start is unstable
    assert cost(TANKER, PDAutopilot(1.0, 0.5), 0.1, 0.2).stable is False
    assert res.cost.stable and np.all(res.analysis.poles.real < 0)


def test_no_stabilising_gains_in_bounds_is_said():
    with pytest.raises(TuningError, match="no stabilising gains within the bounds"):
        tune(TANKER, 0.1, 0.2, bounds=((0.01, 0.5), (0.01, 10.0)))


def test_optimum_outside_bounds_is_flagged():
    res = tune(MARINER2, 0.1, 0.2, bounds=((0.1, 2.0), (1.0, 100.0)))
    assert res.at_bound == (True, False)
    assert res.gain == pytest.approx(2.0, rel=1e-9)
    assert "outside the bounds" in res.message
    # The constrained optimum: Td is optimal for Kp = 2.
    fixed = tune(MARINER2, 0.1, 0.2, bounds=((1.999999999, 2.000000001), (1.0, 100.0)))
    assert res.derivative_time == pytest.approx(fixed.derivative_time, rel=1e-6)


def test_result_object_contents_for_a_ship():
    ship = plant.presets.get("mariner")
    res = tune(ship, 0.1, math.radians(10.0))
    assert isinstance(res, TuningResult) and res.method == "analytic"
    assert res.plant.gear is ship.gear and res.plant.name == "mariner"
    assert res.controller.rudder_limit == ship.gear.rudder_limit
    assert res.cost.total == pytest.approx(res.cost.error_integral + 0.1 * res.cost.rudder_integral)
    a = res.analysis
    assert a.stable and a.min_damping > 0 and a.resonance_peak >= 1.0
    s = res.step_response
    assert s.peak_rudder == pytest.approx(res.gain * math.radians(10.0), rel=1e-12)  # rudder jump at t = 0+
    assert s.saturates_rudder == (s.peak_rudder > ship.gear.rudder_limit)
    assert s.saturates_rate  # an ideal-lag gear would have to jump
    text = res.summary()
    assert "Kp =" in text and "deg" in text and "rate limit" in text


def test_norrbin_preset_is_tuned_on_its_linearisation():
    ship = plant.presets.get("frigate-9")
    res = tune(ship)
    lin = tune(LinearPlant(NomotoFirstOrder(ship.steering.K, ship.steering.T), ship.gear))
    assert res.gain == pytest.approx(lin.gain, rel=1e-9)
    assert res.plant.linearised and "linearised" in res.summary()


# ------------------------------------------------------------------ dispatch and errors
def test_method_dispatch_and_registration():
    assert "analytic" in methods()
    with pytest.raises(ValueError, match=r"method must be one of .*'analytic'.*got 'no-such-method'"):
        tune(MARINER2, method="no-such-method")
    with pytest.raises(ValueError, match="method must be one of"):
        tune(MARINER2, method=3)

    calls = []

    def fake(model, weight, step, bounds, **options):
        calls.append((weight, step, bounds, options))
        return tune(model, weight, step, bounds=bounds)

    register_method("test-fake", fake)
    try:
        tune(MARINER2, 0.2, 0.1, method="test-fake", horizon=5.0)
        assert calls[0][0] == 0.2 and calls[0][3] == {"horizon": 5.0}
    finally:
        from autopilot.control import tuning

        tuning._METHODS.pop("test-fake")
    with pytest.raises(TypeError, match="tuner must be callable"):
        register_method("x", 3)


def test_bad_input():
    with pytest.raises(ValueError, match="weight must be >= 0"):
        tune(MARINER2, -0.1)
    with pytest.raises(ValueError, match="step must be a non-zero"):
        tune(MARINER2, 0.1, 0.0)
    with pytest.raises(TypeError, match="model must be a NomotoFirstOrder"):
        tune(3.0)
    with pytest.raises(ValueError, match="a preset name"):
        tune("queen-mary")
    assert tune("mariner").gain == tune(plant.presets.get("mariner")).gain  # a preset name is a ship
    with pytest.raises(TypeError, match="model must be"):
        tune(SteeringGear())
    with pytest.raises(ValueError, match="bounds on gain must have lower < upper"):
        tune(MARINER2, bounds=((5.0, 1.0), (1.0, 10.0)))
    with pytest.raises(ValueError, match="bounds on derivative_time \\(upper\\) must be a finite"):
        tune(MARINER2, bounds=((1.0, 5.0), (1.0, math.inf)))
    with pytest.raises(TypeError, match="bounds must be"):
        tune(MARINER2, bounds=(1.0, 5.0))
    with pytest.raises(ValueError, match="start gain must be a finite"):
        tune(MARINER2, start=(math.nan, 1.0))
    with pytest.raises(TypeError, match="unexpected keyword"):
        tune(MARINER2, horizon=3.0)
    with pytest.raises(ValueError, match="weight must be > 0"):
        first_order_optimum(NomotoFirstOrder(0.1, 10.0), 0.0)
    with pytest.raises(ValueError, match="K / T must be > 0"):
        first_order_optimum(NomotoFirstOrder(-0.1, 10.0), 0.1)


@pytest.mark.parametrize(("model", "kwargs"), CASES)
def test_result_cost_agrees_with_cost(model, kwargs):
    # tune() reports J from its own last (balanced Kronecker) evaluation, not from cost().
    res = tune(model, 0.1, math.radians(10.0), **kwargs)
    ref = cost(model, res.controller, 0.1, math.radians(10.0))
    assert res.cost.total == pytest.approx(ref.total, rel=1e-12)
    assert res.cost.error_integral == pytest.approx(ref.error_integral, rel=1e-12)
    assert res.cost.rudder_integral == pytest.approx(ref.rudder_integral, rel=1e-12)
    np.testing.assert_allclose(res.cost.poles, ref.poles, rtol=1e-12)
