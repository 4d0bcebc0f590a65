"""Tests of autopilot.control.cost: the Lyapunov J against the closed form, a fine simulation and LQR.

The closed form: docs/theory/autopilot.md.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot import (
    FilterRatio,
    LinearPlant,
    PDAutopilot,
    batched_lyapunov,
    closed_loop,
    cost,
    cost_map,
)
from plant import NomotoFirstOrder, NomotoSecondOrder, SteeringGear

MARINER2 = NomotoSecondOrder(0.185, 118.0, 7.8, 18.5)
TANKER = NomotoSecondOrder(-0.019, -124.1, 16.4, 46.0)


def theory_cost(k: float, t: float, kp: float, td: float, lam: float, e: float) -> float:
    """docs/theory/autopilot.md, first-order Nomoto, ideal gear (n1 = 1)."""
    a0 = k * kp / t
    a1 = (1.0 + k * kp * td) / t
    ie = (a0 + a1**2) / (2.0 * a0 * a1)
    return e**2 * (ie + lam * kp**2 * (ie - td + td**2 * a0 / (2.0 * a1)))


def simulated_cost(model: object, ctrl: PDAutopilot, lam: float, e: float) -> tuple[float, float]:
    """Long, fine python-control initial response of the same loop; Simpson's rule on the samples."""
    loop = closed_loop(model, ctrl)
    sigma = float(np.min(-np.linalg.eigvals(loop.a).real))
    t = np.linspace(0.0, 30.0 / sigma, 40001)
    resp = control.initial_response(loop.state_space(), t, loop.x0 * e)
    err, rud = np.asarray(resp.outputs)
    return float(scipy.integrate.simpson(err**2, x=t)), float(scipy.integrate.simpson(rud**2, x=t))


@settings(max_examples=40, deadline=None)
@given(
    k=st.floats(0.01, 1.0),
    t=st.floats(5.0, 500.0),
    kp=st.floats(0.1, 20.0),
    td=st.floats(0.0, 100.0),
    lam=st.floats(0.0, 10.0),
    e=st.floats(0.01, 3.0),
)
def test_first_order_matches_theory_closed_form(k, t, kp, td, lam, e):
    got = cost(NomotoFirstOrder(k, t), PDAutopilot(kp, td), lam, e)
    assert got.stable and got.message == ""
    assert got.total == pytest.approx(theory_cost(k, t, kp, td, lam, e), rel=1e-9)
    assert got.total == pytest.approx(got.error_integral + lam * got.rudder_integral, rel=1e-14)


def test_cost_scales_with_step_squared_and_sign_free():
    ctrl = PDAutopilot(2.0, 20.0)
    j1 = cost(MARINER2, ctrl, 0.1, 0.1).total
    assert cost(MARINER2, ctrl, 0.1, 0.3).total == pytest.approx(9.0 * j1, rel=1e-12)
    assert cost(MARINER2, ctrl, 0.1, -0.1).total == pytest.approx(j1, rel=1e-12)


@pytest.mark.parametrize(
    ("gear", "kwargs"),
    [
        (SteeringGear(time_constant=2.5), {}),
        (SteeringGear(time_constant=2.5), {"derivative_filter": 4.0}),
        (SteeringGear(time_constant=1.0), {"derivative_filter": FilterRatio(5.0), "integral_time": 150.0}),
        (SteeringGear.ideal(), {"integral_time": 200.0}),
    ],
)
def test_second_order_with_gear_lag_matches_fine_simulation(gear, kwargs):
    model = LinearPlant(MARINER2, gear)
    ctrl = PDAutopilot(3.0, 15.0, **kwargs)
    lam, e = 0.1, math.radians(10.0)
    got = cost(model, ctrl, lam, e)
    je, jd = simulated_cost(model, ctrl, lam, e)
    assert got.error_integral == pytest.approx(je, rel=1e-6)
    assert got.rudder_integral == pytest.approx(jd, rel=1e-6)
    assert got.total == pytest.approx(je + lam * jd, rel=1e-6)


def test_unstable_ship_stabilised_matches_simulation():
    ctrl = PDAutopilot(4.0, 60.0)
    got = cost(TANKER, ctrl, 0.1, 0.2)
    je, jd = simulated_cost(TANKER, ctrl, 0.1, 0.2)
    assert got.stable
    assert got.total == pytest.approx(je + 0.1 * jd, rel=1e-6)


def test_first_order_lqr_bound():
    # PD on first-order Nomoto is full state feedback: the LQ regulator's cost is the optimum,
    # and every PD costs at least that much.
    m = NomotoFirstOrder(0.3, 40.0)
    a, b = m.linear_coefficients
    lam, e = 0.2, 0.3
    k, p, _ = control.lqr(a, b, np.diag([1.0, 0.0]), [[lam]])
    j_lqr = e**2 * p[0, 0]
    kp, td = k[0, 0], k[0, 1] / k[0, 0]
    assert cost(m, PDAutopilot(kp, td), lam, e).total == pytest.approx(j_lqr, rel=1e-9)
    for kp2, td2 in [(kp * 1.1, td), (kp, td * 0.9), (1.0, 5.0)]:
        assert cost(m, PDAutopilot(kp2, td2), lam, e).total > j_lqr


def test_unstable_loop_has_infinite_cost_and_says_why():
    # Directionally unstable ship with too little derivative action.
    got = cost(TANKER, PDAutopilot(1.0, 0.5), 0.1, 0.2)
    assert not got.stable
    assert math.isinf(got.total) and math.isinf(got.error_integral) and math.isinf(got.rudder_integral)
    assert "unstable" in got.message and "Re >= 0" in got.message
    assert np.max(got.poles.real) >= 0


def test_ship_gear_lag_enters_and_bare_model_is_ideal():
    ctrl = PDAutopilot(3.0, 15.0)
    bare = cost(MARINER2, ctrl, 0.1, 0.2).total
    assert cost(LinearPlant(MARINER2, SteeringGear()), ctrl, 0.1, 0.2).total == pytest.approx(bare, rel=1e-12)
    lagged = cost(LinearPlant(MARINER2, SteeringGear(time_constant=3.0)), ctrl, 0.1, 0.2).total
    assert lagged != pytest.approx(bare, rel=1e-3)


def test_batched_lyapunov_matches_scipy():
    rng = np.random.default_rng(5)
    for n in (2, 3, 5):
        a = rng.normal(size=(7, n, n)) - 3.0 * n * np.eye(n)
        q = rng.normal(size=(n, n))
        q = q + q.T
        x = batched_lyapunov(a, q)
        for i in range(7):
            ref = scipy.linalg.solve_continuous_lyapunov(a[i], -q)
            np.testing.assert_allclose(x[i], ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("kwargs", [{}, {"derivative_filter": 2.0}, {"integral_time": 300.0}])
def test_cost_map_matches_pointwise_cost(kwargs):
    model = LinearPlant(MARINER2, SteeringGear(time_constant=2.0))
    gains = np.array([0.5, 2.0, 6.0])
    tds = np.array([0.0, 8.0, 30.0, 90.0])
    cmap = cost_map(model, gains, tds, 0.2, 0.15, **kwargs)
    assert cmap.total.shape == (3, 4)
    for i, kp in enumerate(gains):
        for j, td in enumerate(tds):
            ref = cost(model, PDAutopilot(kp, td, **kwargs), 0.2, 0.15)
            assert cmap.stable[i, j] == ref.stable
            if ref.stable:
                assert cmap.total[i, j] == pytest.approx(ref.total, rel=1e-9)
                assert cmap.error_integral[i, j] == pytest.approx(ref.error_integral, rel=1e-9)
                assert cmap.rudder_integral[i, j] == pytest.approx(ref.rudder_integral, rel=1e-9)
            else:
                assert math.isinf(cmap.total[i, j])


def test_cost_map_marks_unstable_points_and_minimum():
    cmap = cost_map(TANKER, [0.5, 4.0], [0.5, 60.0], 0.1, 0.2)
    assert not cmap.stable[0, 0] and math.isinf(cmap.total[0, 0])
    assert cmap.stable[1, 1]
    kp, td, j = cmap.minimum()
    assert j == np.min(cmap.total) and kp in cmap.gains and td in cmap.derivative_times
    empty = cost_map(TANKER, [0.5], [0.5], 0.1, 0.2)
    with pytest.raises(ValueError, match="no stable point"):
        empty.minimum()


# ------------------------------------------------------------------ bad input
def test_bad_weight_and_step():
    ctrl = PDAutopilot(1.0, 10.0)
    with pytest.raises(ValueError, match="weight must be >= 0"):
        cost(MARINER2, ctrl, -0.1, 0.1)
    with pytest.raises(ValueError, match="step must be a non-zero"):
        cost(MARINER2, ctrl, 0.1, 0.0)
    with pytest.raises(ValueError, match="step must be a finite"):
        cost(MARINER2, ctrl, 0.1, math.nan)
    with pytest.raises(TypeError, match="weight must be a real number"):
        cost(MARINER2, ctrl, "0.1", 0.1)
    with pytest.raises(ValueError, match="weight must be >= 0"):
        cost_map(MARINER2, [1.0], [1.0], -1.0, 0.1)
    with pytest.raises(ValueError, match="step must be a non-zero"):
        cost_map(MARINER2, [1.0], [1.0], 0.1, 0.0)


def test_bad_model_and_controller():
    ctrl = PDAutopilot(1.0, 10.0)
    kinds = r"model must be a NomotoFirstOrder, a NomotoSecondOrder, a plant\.Ship, a preset name"
    with pytest.raises(TypeError, match=kinds):
        cost(3.0, ctrl)
    with pytest.raises(ValueError, match=r"a preset name .* or the path of a ship file"):
        cost("queen-mary", ctrl)  # a name is a preset or a ship file (plant.as_ship)
    with pytest.raises(ValueError, match="model has a pole at s = 0: that is rudder -> heading"):
        cost(control.tf([1], [1, 1, 0]), ctrl)  # a python-control system must be rudder -> yaw rate
    with pytest.raises(TypeError, match="controller must be a PDAutopilot"):
        cost(MARINER2, (1.0, 10.0))
    with pytest.raises(ValueError, match="cost\\(\\) takes one controller"):
        cost(MARINER2, PDAutopilot([1.0, 2.0], 10.0))


def test_bad_grids():
    with pytest.raises(ValueError, match="gains must be finite"):
        cost_map(MARINER2, [1.0, math.inf], [1.0])
    with pytest.raises(ValueError, match="gains must be > 0"):
        cost_map(MARINER2, [0.0, 1.0], [1.0])
    with pytest.raises(ValueError, match="derivative_times must be finite"):
        cost_map(MARINER2, [1.0], [math.nan])
    with pytest.raises(ValueError, match="derivative_times must have 1 dimension"):
        cost_map(MARINER2, [1.0], [[1.0]])
    with pytest.raises(ValueError, match="must not be empty"):
        cost_map(MARINER2, [], [1.0])


# ------------------------------------------------------------------ the tuning's fast objective (LoopCost)
LOOP_CONFIGS = [
    (MARINER2, {}),
    (TANKER, {}),
    (NomotoFirstOrder(0.3, 40.0), {"integral_time": 200.0}),
    (LinearPlant(MARINER2, SteeringGear(time_constant=2.5)), {}),
    (LinearPlant(MARINER2, SteeringGear(time_constant=2.5)), {"derivative_filter": 4.0}),
    (LinearPlant(MARINER2, SteeringGear(time_constant=1.0)),
     {"derivative_filter": FilterRatio(5.0), "integral_time": 150.0}),
    (LinearPlant(TANKER, SteeringGear(time_constant=1.0)), {"integral_time": 1e4}),
]


@settings(max_examples=30, deadline=None)
@given(
    config=st.sampled_from(LOOP_CONFIGS),
    log_kp=st.floats(-1.0, 2.0),
    log_td=st.floats(0.5, 4.0),
)
def test_loop_cost_fast_solve_matches_scipy_balanced(config, log_kp, log_td):
    # The balanced Kronecker solve of LoopCost against scipy's balanced Bartels-Stewart (cost()).
    from autopilot.control.cost import LoopCost, _balanced_gramian

    model, kwargs = config
    kp, td = math.exp(log_kp), math.exp(log_td)
    obj = LoopCost(model, 0.2, 0.15, kwargs.get("derivative_filter"), kwargs.get("integral_time"))
    got = obj.cost_result(kp, td)
    ref = cost(model, PDAutopilot(kp, td, **kwargs), 0.2, 0.15)
    assert got.stable == ref.stable
    # point() and closed_loop() build A in a different order of operations: equal to rounding.
    np.testing.assert_allclose(got.poles, ref.poles, rtol=1e-12)
    if not ref.stable:
        assert math.isinf(got.total) and got.message == ref.message
        return
    a, w_s, _, _ = obj._last[4]
    w = w_s * obj._outer_scale * (1.0 / 0.15**2)
    w_ref = _balanced_gramian(a, obj.family.x0)
    np.testing.assert_allclose(w, w_ref, rtol=1e-9, atol=1e-12 * np.abs(w_ref).max())
    assert got.total == pytest.approx(ref.total, rel=1e-11)
    assert got.error_integral == pytest.approx(ref.error_integral, rel=1e-11)
    assert got.rudder_integral == pytest.approx(ref.rudder_integral, rel=1e-11)
    assert obj(kp, td)[0] == pytest.approx(ref.total, rel=1e-11)


def test_loop_cost_falls_back_to_scipy_when_the_residual_is_not_small(monkeypatch):
    import sys

    from autopilot.control.cost import LoopCost

    cost_module = sys.modules["autopilot.control.cost"]
    model = LinearPlant(MARINER2, SteeringGear(time_constant=1.0))
    ctrl = PDAutopilot(2.0, 20.0, derivative_filter=FilterRatio(5.0), integral_time=150.0)
    calls = []
    original = cost_module._balanced_gramian

    def spy(a, x0):
        calls.append(1)
        return original(a, x0)

    monkeypatch.setattr(cost_module, "_balanced_gramian", spy)
    obj = LoopCost(model, 0.1, 0.2, ctrl.derivative_filter, ctrl.integral_time)
    fast = obj.cost_result(2.0, 20.0)
    assert calls == []  # a well-conditioned loop: the fast solve is accepted
    monkeypatch.setattr(cost_module, "_RESIDUAL_TOLERANCE", 0.0)  # nothing passes: scipy's solve
    slow = obj.cost_result(2.0, 20.0)
    assert calls == [1]
    ref = cost(model, ctrl, 0.1, 0.2)
    assert slow.total == ref.total and slow.error_integral == ref.error_integral
    assert fast.total == pytest.approx(ref.total, rel=1e-12)


def test_loop_cost_keeps_the_last_evaluation():
    from autopilot.control.cost import LoopCost

    obj = LoopCost(LinearPlant(MARINER2, SteeringGear(time_constant=2.0)), 0.1, 0.2)
    j, g, h = obj(2.0, 15.0)
    assert h is None and obj.evaluations == 1
    g[:] = 99.0  # the caller's copy: the kept result is unchanged
    j2, g2, _ = obj(2.0, 15.0)
    assert obj.evaluations == 1 and j2 == j and not np.any(g2 == 99.0)
    j3, g3, h3 = obj(2.0, 15.0, hessian=True)  # the Hessian was not computed: a new evaluation
    assert obj.evaluations == 2 and j3 == j and h3.shape == (2, 2)
    np.testing.assert_array_equal(g3, g2)
    obj(2.0, 15.0)
    obj.cost_result(2.0, 15.0)
    assert obj.evaluations == 2
    obj(2.5, 15.0)
    assert obj.evaluations == 3
    unstable = LoopCost(TANKER, 0.1, 0.2)
    j, g, h = unstable(1.0, 0.5, hessian=True)
    assert math.isinf(j) and np.all(np.isnan(g)) and np.all(np.isnan(h))
    res = unstable.cost_result(1.0, 0.5)
    assert not res.stable and "unstable" in res.message and unstable.evaluations == 1


@pytest.mark.parametrize(("model", "kwargs"), LOOP_CONFIGS)
def test_loop_family_point_matches_matrix_and_derivatives(model, kwargs):
    from autopilot.control.loop import LoopFamily, as_linear_plant

    fam = LoopFamily(as_linear_plant(model), kwargs.get("derivative_filter"), kwargs.get("integral_time"))
    for kp, td in [(0.7, 3.0), (2.0, 25.0)]:
        a, f, da, d2a, dc, d2c = fam.point(kp, td)
        a_ref, f_ref = fam.matrix(kp, td)
        np.testing.assert_allclose(a, a_ref, rtol=1e-15, atol=1e-18)
        np.testing.assert_allclose(f, f_ref, rtol=1e-15, atol=1e-18)
        for got, want in zip((da, d2a, dc, d2c), fam.derivatives(kp, td), strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-15, atol=1e-18)
