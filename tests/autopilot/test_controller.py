"""Tests of autopilot.control.controller: the PD law, its state, transfer function and policy."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot import FilterRatio, PDAutopilot, PDPolicy, PDState, cost
from plant import DEFAULT_RUDDER_LIMIT, NomotoFirstOrder


@settings(max_examples=50, deadline=None)
@given(
    kp=st.floats(0.01, 50.0),
    td=st.floats(0.0, 200.0),
    e=st.floats(-3.0, 3.0),
    r=st.floats(-0.05, 0.05),
    turns=st.integers(-3, 3),
)
def test_command_is_minus_kp_e_plus_td_r_with_wrapped_error(kp, td, e, r, turns):
    ctrl = PDAutopilot(kp, td, rudder_limit=math.inf)
    want = -kp * (e + td * r)
    # wrap_angle computes mod(e + pi, 2 pi) - pi: absolute round-off of a few ulp of pi in e.
    assert ctrl.command(e, r) == pytest.approx(want, rel=1e-12, abs=kp * 4.0 * np.spacing(np.pi))
    # The error is wrapped: whole turns do not change the command.
    assert ctrl.command(e + 2.0 * math.pi * turns, r) == pytest.approx(want, rel=1e-9, abs=1e-12)


def test_sign_and_clipping():
    ctrl = PDAutopilot(2.0, 10.0)
    assert ctrl.rudder_limit == DEFAULT_RUDDER_LIMIT
    assert ctrl.command(0.05, 0.0) < 0  # heading to starboard of the course: port rudder
    assert ctrl.command(1.0, 0.0) == -DEFAULT_RUDDER_LIMIT
    assert ctrl.command(-1.0, 0.0) == DEFAULT_RUDDER_LIMIT
    assert isinstance(ctrl.command(0.01, 0.0), float)


def test_batched_over_ships_and_gains():
    errors = np.array([0.1, -0.05, 0.2])
    rates = np.array([0.001, 0.0, -0.002])
    per_ship = PDAutopilot(np.array([1.0, 2.0, 3.0]), np.array([10.0, 20.0, 5.0]), rudder_limit=math.inf)
    got = per_ship.command(errors, rates)
    want = [PDAutopilot(k, t, rudder_limit=math.inf).command(e, r)
            for k, t, e, r in zip([1.0, 2.0, 3.0], [10.0, 20.0, 5.0], errors, rates, strict=True)]
    np.testing.assert_allclose(got, want, rtol=1e-14)
    # Candidate gains (M, 1) against ships (N,): an (M, N) batch in one call.
    grid = PDAutopilot(np.array([[1.0], [4.0]]), 8.0)
    out = grid.command(errors, rates)
    assert out.shape == (2, 3)
    np.testing.assert_allclose(out[1], PDAutopilot(4.0, 8.0).command(errors, rates))
    with pytest.raises(ValueError, match="must broadcast"):
        per_ship.command(np.zeros(4), np.zeros(4))


def test_filter_state_follows_exact_first_order_lag():
    tf, dt = 4.0, 0.5
    ctrl = PDAutopilot(2.0, 10.0, derivative_filter=tf, rudder_limit=math.inf)
    state = ctrl.initial_state(3)
    rate = np.array([0.01, -0.02, 0.0])
    for k in range(1, 21):
        before = state
        u, state = ctrl.step(state, 0.0, rate, dt)
        assert before.rate_filtered is not state.rate_filtered  # pure: new arrays
        np.testing.assert_allclose(state.rate_filtered, rate * (1.0 - math.exp(-k * dt / tf)), rtol=1e-12)
        np.testing.assert_allclose(u, -2.0 * 10.0 * state.rate_filtered, rtol=1e-12)
    assert ctrl.filter_time_constant == tf
    assert PDAutopilot(1.0, 12.0, derivative_filter=FilterRatio(4.0)).filter_time_constant == 3.0


def test_initial_state_starts_filter_on_the_rate():
    ctrl = PDAutopilot(1.0, 10.0, derivative_filter=2.0)
    state = ctrl.initial_state(2, rate=0.01)
    _, new = ctrl.step(state, 0.0, 0.01, 0.1)
    np.testing.assert_allclose(new.rate_filtered, 0.01, rtol=1e-14)


def test_integral_action_and_anti_windup():
    ctrl = PDAutopilot(1.0, 0.0, integral_time=50.0, rudder_limit=0.5)
    state = ctrl.initial_state()
    for k in range(10):
        u, state = ctrl.step(state, 0.1, 0.0, 1.0)
        assert u == pytest.approx(-(0.1 + k * 0.1 / 50.0), rel=1e-12)
    assert state.integral == pytest.approx(1.0)
    # Saturated by a large error: the integral stops growing in the saturating direction.
    z_before = float(state.integral)
    for _ in range(5):
        u, state = ctrl.step(state, 0.8, 0.0, 1.0)
        assert u == -0.5
    assert float(state.integral) == z_before
    # Saturated the other way and the error would wind it further: still frozen.
    u, state = ctrl.step(state, -0.8, 0.0, 1.0)
    assert u == 0.5 and float(state.integral) == z_before
    # Out of saturation: integration resumes at once.
    u, state = ctrl.step(state, -0.1, 0.0, 1.0)
    assert abs(u) < 0.5 and float(state.integral) == pytest.approx(z_before - 0.1)


def test_stateless_step_equals_command():
    ctrl = PDAutopilot(2.0, 10.0)
    state = ctrl.initial_state(2)
    u, _ = ctrl.step(state, np.array([0.1, -0.2]), np.array([0.0, 0.01]), 1.0)
    np.testing.assert_array_equal(u, ctrl.command(np.array([0.1, -0.2]), np.array([0.0, 0.01])))


def _sampled_cost(ship, ctrl, lam, e0, dt, horizon):
    a, b = ship.linear_coefficients
    big = scipy.linalg.expm(np.block([[a, b], [np.zeros((1, 3))]]) * dt)  # exact ZOH of the plant
    phi, gam = big[:2, :2], big[:2, 2]
    x = np.array([-e0, 0.0])
    state = ctrl.initial_state()
    j = 0.0
    for _ in range(int(horizon / dt)):
        u, state = ctrl.step(state, x[0], x[1], dt)
        j += (x[0] ** 2 + lam * float(u) ** 2) * dt
        x = phi @ x + gam * float(u)
    return j


def test_sampled_simulation_approaches_the_lyapunov_cost():
    # The time-domain step() law (filter and integral states) in a sampled loop against the exact
    # linear cost: the sampling error is O(dt) (here about 1 % at dt = 0.2 s), halving with the step,
    # so Richardson's 2 J(dt/2) - J(dt) is O(dt^2).
    ship = NomotoFirstOrder(0.2, 30.0)
    ctrl = PDAutopilot(2.0, 8.0, derivative_filter=1.0, integral_time=200.0, rudder_limit=math.inf)
    exact = cost(ship, ctrl, 0.1, 0.1).total
    coarse = _sampled_cost(ship, ctrl, 0.1, 0.1, 0.2, 1200.0)
    fine = _sampled_cost(ship, ctrl, 0.1, 0.1, 0.1, 1200.0)
    assert coarse == pytest.approx(exact, rel=2e-2)
    assert (coarse - exact) / (fine - exact) == pytest.approx(2.0, rel=1e-3)  # first order in dt
    assert 2.0 * fine - coarse == pytest.approx(exact, rel=1e-6)


@pytest.mark.parametrize(
    ("kwargs", "formula"),
    [
        ({}, lambda s: 2.0 * (1 + 10.0 * s)),
        ({"derivative_filter": 2.0}, lambda s: 2.0 * (1 + 10.0 * s / (2.0 * s + 1))),
        ({"derivative_filter": FilterRatio(5.0)}, lambda s: 2.0 * (1 + 10.0 * s / (2.0 * s + 1))),
        ({"integral_time": 80.0}, lambda s: 2.0 * (1 + 10.0 * s + 1 / (80.0 * s))),
        ({"derivative_filter": 3.0, "integral_time": 80.0},
         lambda s: 2.0 * (1 + 10.0 * s / (3.0 * s + 1) + 1 / (80.0 * s))),
    ],
)
def test_transfer_function(kwargs, formula):
    c = PDAutopilot(2.0, 10.0, **kwargs).transfer_function()
    for w in (1e-3, 0.05, 0.7, 20.0):
        s = 1j * w
        assert complex(c(s)) == pytest.approx(formula(s), rel=1e-12)


def test_policy_single_and_batch():
    ctrl = PDAutopilot(2.0, 10.0)
    pol = ctrl.policy()
    obs = np.array([0.1, 0.002, 0.0, 0.0, 1.0, 0.0], dtype=np.float32)
    act = pol(obs)
    assert act.shape == (1,) and act.dtype == np.float32
    want = ctrl.command(float(obs[0]), float(obs[1])) / DEFAULT_RUDDER_LIMIT
    assert act[0] == pytest.approx(want, rel=1e-6)
    batch = np.zeros((4, 6), dtype=np.float32)
    batch[:, 0] = [0.1, -0.1, 2.0, 0.0]
    batch[:, 1] = [0.0, 0.001, 0.0, -0.003]
    acts = pol(batch)
    assert acts.shape == (4, 1)
    assert acts[2, 0] == -1.0  # clipped
    # The ship's own rudder limit (per ship) normalises the action.
    limits = np.array([0.5, 0.25, 1.0, 1.0])
    pol2 = PDPolicy(PDAutopilot(1.0, 0.0, rudder_limit=math.inf), rudder_limit=limits)
    batch[:, 0] = [0.1, 0.1, 0.1, 0.1]
    batch[:, 1] = 0.0
    np.testing.assert_allclose(pol2(batch)[:, 0], [-0.2, -0.4, -0.1, -0.1], rtol=1e-6)


def test_stateful_policy_keeps_and_resets_state():
    ctrl = PDAutopilot(1.0, 0.0, integral_time=10.0, rudder_limit=1.0)
    pol = ctrl.policy(rudder_limit=1.0, dt=1.0)
    obs = np.zeros((2, 6))
    obs[:, 0] = 0.1
    a1 = pol(obs)
    a2 = pol(obs)
    np.testing.assert_allclose(a1[:, 0], -0.1, rtol=1e-6)
    np.testing.assert_allclose(a2[:, 0], -0.11, rtol=1e-6)  # integral of one step
    assert isinstance(pol.state, PDState)
    pol.reset(np.array([True, False]))
    a3 = pol(obs)
    np.testing.assert_allclose(a3[:, 0], [-0.1, -0.12], rtol=1e-6)
    with pytest.raises(ValueError, match="call reset\\(\\) first"):
        pol(np.zeros((3, 6)))
    pol.reset()
    assert pol.state is None
    assert pol(np.zeros((3, 6))).shape == (3, 1)
    with pytest.raises(ValueError, match="mask must have the batch shape"):
        pol.reset(np.array([True]))


def test_policy_errors():
    with pytest.raises(ValueError, match="dt must be given"):
        PDAutopilot(1.0, 1.0, integral_time=5.0).policy()
    with pytest.raises(TypeError, match="controller must be a PDAutopilot"):
        PDPolicy("pd")
    with pytest.raises(ValueError, match="rudder_limit must be finite"):
        PDAutopilot(1.0, 1.0, rudder_limit=math.inf).policy()
    pol = PDAutopilot(1.0, 1.0).policy()
    with pytest.raises(ValueError, match="observation must have shape"):
        pol(np.zeros(5))
    with pytest.raises(ValueError, match="observation must be finite"):
        pol(np.full(6, np.nan))


def test_bad_parameters():
    with pytest.raises(ValueError, match="gain must be a finite number"):
        PDAutopilot(math.nan, 1.0)
    with pytest.raises(ValueError, match="gain must be a finite number"):
        PDAutopilot(math.inf, 1.0)
    with pytest.raises(ValueError, match="gain must be > 0"):
        PDAutopilot(0.0, 1.0)
    with pytest.raises(ValueError, match="gain must be finite numbers"):
        PDAutopilot([1.0, math.nan], 1.0)
    with pytest.raises(ValueError, match="derivative_time must be >= 0"):
        PDAutopilot(1.0, -1.0)
    with pytest.raises(TypeError, match="gain must be a real number"):
        PDAutopilot("1", 1.0)
    with pytest.raises(TypeError, match="derivative_filter must be None"):
        PDAutopilot(1.0, 1.0, derivative_filter="N=5")
    with pytest.raises(ValueError, match="derivative_filter must be > 0"):
        PDAutopilot(1.0, 1.0, derivative_filter=0.0)
    with pytest.raises(ValueError, match=r"FilterRatio\.n must be > 0"):
        FilterRatio(0.0)
    with pytest.raises(ValueError, match="integral_time must be > 0"):
        PDAutopilot(1.0, 1.0, integral_time=0.0)
    with pytest.raises(ValueError, match="rudder_limit must be > 0"):
        PDAutopilot(1.0, 1.0, rudder_limit=0.0)
    with pytest.raises(ValueError, match="must broadcast together"):
        PDAutopilot([1.0, 2.0], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="this controller has state"):
        PDAutopilot(1.0, 1.0, integral_time=5.0).command(0.1, 0.0)
    with pytest.raises(ValueError, match="transfer_function\\(\\) needs scalar parameters"):
        PDAutopilot([1.0, 2.0], 1.0).transfer_function()
    ctrl = PDAutopilot(1.0, 1.0, derivative_filter=1.0)
    with pytest.raises(TypeError, match="state must be a PDState"):
        ctrl.step((0.0, 0.0), 0.1, 0.0, 1.0)
    with pytest.raises(ValueError, match="dt must be > 0"):
        ctrl.step(ctrl.initial_state(), 0.1, 0.0, 0.0)
    with pytest.raises(ValueError, match="error must be finite"):
        PDAutopilot(1.0, 1.0).command(math.nan, 0.0)


def test_equality_and_hash_compare_values():
    a = PDAutopilot(np.array([1.0, 2.0]), 3.0)
    b = PDAutopilot(np.array([1.0, 2.0]), 3.0)
    assert a == b and hash(a) == hash(b)
    assert a != PDAutopilot(np.array([1.0, 2.5]), 3.0)
    assert PDAutopilot(1.0, 2.0, derivative_filter=FilterRatio(5)) == PDAutopilot(1.0, 2.0,
                                                                                  derivative_filter=FilterRatio(5))
    assert a.gain.flags.writeable is False
