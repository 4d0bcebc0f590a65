"""The autopilot as python-control systems: closed loop, PD, Nomoto models read from systems, wave filters."""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np
import pytest
import scipy.integrate

import autopilot
import plant
from autopilot import PDAutopilot
from plant import NomotoFirstOrder, NomotoSecondOrder

MARINER = plant.presets.get("mariner")
LAGGED = dataclasses.replace(
    MARINER, gear=plant.SteeringGear(MARINER.gear.rudder_limit, MARINER.gear.rate_limit, 2.5)
)
TANKER = plant.presets.get("tanker")
FIRST = NomotoFirstOrder(0.185, 107.3)
ROUGH = plant.SeaState(4.0, 10.0, direction=math.radians(150.0))
SETTINGS = (
    {},
    {"derivative_filter": 2.0},
    {"integral_time": 300.0},
    {"derivative_filter": autopilot.FilterRatio(8.0), "integral_time": 400.0},
)


def psi_from_ref(sys):
    return sys["psi", "psi_ref"]


@pytest.mark.parametrize("name", ["mariner", "mariner-first-order", "tanker", "zeefakkel"])
@pytest.mark.parametrize("settings", SETTINGS, ids=["pd", "filter", "integral", "ratio-integral"])
def test_step_info_of_the_closed_loop_is_the_projects_step_figures(name, settings):
    ship = plant.presets.get(name)
    result = autopilot.tune(ship, **settings)
    fig = result.step_response
    sys = autopilot.closed_loop_system(ship, result)
    assert isinstance(sys, control.StateSpace)
    # On the figures' time grid: the same response, hence the same figures.
    info = control.step_info(psi_from_ref(sys), T=fig.time)
    assert info["Overshoot"] / 100.0 == pytest.approx(fig.overshoot, abs=1e-9)
    assert info["RiseTime"] == pytest.approx(fig.rise_time, abs=1e-9)
    assert info["SettlingTime"] == pytest.approx(fig.settling_time, abs=1e-9)
    assert info["PeakTime"] == pytest.approx(fig.peak_time, abs=1e-9)
    # On a grid of the user's own, ten times finer: the same to the sampling.
    t = np.linspace(0.0, fig.time[-1], 10 * fig.time.size)
    fine = control.step_info(psi_from_ref(sys), T=t)
    assert fine["Overshoot"] / 100.0 == pytest.approx(fig.overshoot, abs=1e-4)
    step = fig.time[1]
    assert abs(fine["RiseTime"] - fig.rise_time) <= 2.0 * step
    assert abs(fine["SettlingTime"] - fig.settling_time) <= 2.0 * step


def test_the_closed_loop_is_a_time_simulation_of_the_pd_law_on_the_ship():
    """Independent truth: scipy integrates the Nomoto model steered by PDAutopilot.command itself."""
    pd = autopilot.tune(FIRST).controller
    pd = PDAutopilot(pd.gain, pd.derivative_time, rudder_limit=math.inf)
    sys = autopilot.closed_loop_system(FIRST, pd)
    step = math.radians(10.0)
    t = np.linspace(0.0, 300.0, 3001)

    def rhs(_, x):
        delta = pd.command(x[0] - step, x[1])
        return [x[1], (FIRST.K * delta - x[1]) / FIRST.T]

    ode = scipy.integrate.solve_ivp(rhs, (0.0, t[-1]), [0.0, 0.0], t_eval=t, rtol=1e-11, atol=1e-13)
    ref = np.zeros((4, t.size))
    ref[0] = step
    out = control.forced_response(sys, t, ref)
    np.testing.assert_allclose(out.outputs[0], ode.y[0], atol=1e-9)  # psi
    np.testing.assert_allclose(out.outputs[1], ode.y[1], atol=1e-11)  # r
    np.testing.assert_allclose(out.outputs[4], ode.y[0] - step, atol=1e-9)  # course error
    np.testing.assert_allclose(
        out.outputs[2], -pd.gain * (ode.y[0] - step + pd.derivative_time * ode.y[1]), atol=1e-9
    )  # ideal gear: delta = delta_c


def test_signals_states_and_the_loop_gain_seen_from_every_input():
    result = autopilot.tune(LAGGED, derivative_filter=3.0)
    sys = autopilot.closed_loop_system(LAGGED, result)
    assert sys.input_labels == ["psi_ref", "yaw_disturbance", "psi_noise", "rate_noise"]
    assert sys.output_labels == ["psi", "r", "delta", "delta_c", "course_error"]
    assert sys.state_labels == ["ship_psi", "ship_r", "ship_x3", "gear_delta", "pd_rate_filtered"]
    np.testing.assert_allclose(
        np.sort_complex(sys.poles()),
        np.sort_complex(np.linalg.eigvals(autopilot.closed_loop(LAGGED, result.controller).a)),
        rtol=1e-10,
    )
    lp = autopilot.as_linear_plant(LAGGED)
    loop = autopilot.loop_transfer_function(LAGGED, result.controller)
    plant_tf = lp.transfer_function()
    kp = result.gain
    for w in (1e-3, 0.02, 0.1, 1.0):
        s = 1j * w
        ell, g = complex(loop(s)), complex(plant_tf(s))
        # the set course through Kp only (the derivative acts on the measured rate)
        assert complex(psi_from_ref(sys)(s)) == pytest.approx(kp * g / (1.0 + ell), rel=1e-9)
        # a yaw disturbance as rudder, after the gear: G / (1 + L); compass noise as a set course, negated
        ship_only = complex(lp.steering.transfer_function()(s))
        assert complex(sys["psi", "yaw_disturbance"](s)) == pytest.approx(ship_only / (1.0 + ell), rel=1e-9)
        # gyro noise through the derivative only: -Kp Td / (Tf s + 1) Gear G / (1 + L)
        td_part = kp * result.derivative_time / (3.0 * s + 1.0)
        assert complex(sys["psi", "rate_noise"](s)) == pytest.approx(-td_part * g / (1.0 + ell), rel=1e-9)
        assert complex(sys["course_error", "psi_ref"](s)) == pytest.approx(
            kp * g / (1.0 + ell) - 1.0, rel=1e-9
        )
        assert complex(sys["psi", "psi_noise"](s)) == pytest.approx(-kp * g / (1.0 + ell), rel=1e-9)
    # the textbook feedback(L, 1) puts the derivative on the error: a zero the autopilot lacks
    textbook = control.feedback(loop, 1)
    assert abs(complex(textbook(0.05j)) - complex(psi_from_ref(sys)(0.05j))) > 0.05


def test_the_pd_as_a_system_both_ways():
    pd = PDAutopilot(2.0, 30.0, derivative_filter=3.0, integral_time=200.0)
    rate = pd.to_control()
    assert rate.input_labels == ["course_error", "rate_of_turn"] and rate.output_labels == ["delta_c"]
    assert rate.state_labels == ["rate_filtered", "integral"]
    c = pd.transfer_function()
    on_error = pd.to_control("error")
    for w in (1e-3, 0.05, 1.0):
        s = 1j * w
        assert complex(on_error(s)) == pytest.approx(-complex(c(s)), rel=1e-12)
        # with r = s e the rate form is the error form
        h = rate(s)
        assert complex(h[0, 0] + s * h[0, 1]) == pytest.approx(-complex(c(s)), rel=1e-12)
    plain = PDAutopilot(2.0, 30.0)
    assert plain.to_control().nstates == 0  # static and exact: the rate is measured
    np.testing.assert_array_equal(plain.to_control().D, [[-2.0, -60.0]])
    # the error form needs a filter: Tf = Td / DEFAULT_FILTER_RATIO
    proper = plain.to_control("error")
    filtered = PDAutopilot(
        2.0, 30.0, derivative_filter=30.0 / autopilot.control.controller.DEFAULT_FILTER_RATIO
    )
    assert complex(proper(0.2j)) == pytest.approx(-complex(filtered.transfer_function()(0.2j)), rel=1e-12)
    with pytest.raises(ValueError, match="derivative_on must be one of"):
        plain.to_control("rudder")
    with pytest.raises(ValueError, match="to_control\\(\\) needs scalar parameters"):
        PDAutopilot([1.0, 2.0], 1.0).to_control()


def test_closed_loop_state_space_has_the_set_course_as_input():
    loop = autopilot.closed_loop(MARINER, PDAutopilot(2.0, 10.0, integral_time=300.0))
    sys = loop.state_space()
    assert sys.input_labels == ["psi_ref"] and sys.output_labels == ["course_error", "delta"]
    assert np.any(sys.B != 0.0)
    full = autopilot.closed_loop_system(MARINER, PDAutopilot(2.0, 10.0, integral_time=300.0))
    for w in (1e-3, 0.05):
        assert complex(sys(1j * w)[0, 0]) == pytest.approx(
            complex(full["course_error", "psi_ref"](1j * w)), rel=1e-10
        )
        assert complex(sys(1j * w)[1, 0]) == pytest.approx(
            complex(full["delta", "psi_ref"](1j * w)), rel=1e-10
        )


@pytest.mark.parametrize(
    "system",
    [control.tf([0.185], [107.3, 1.0]), control.ss(control.tf([0.185], [107.3, 1.0]))],
    ids=["tf", "ss"],
)
def test_tune_of_a_python_control_first_order_ship_is_tune_of_the_nomoto_model(system):
    got, want = autopilot.tune(system), autopilot.tune(FIRST)
    assert got.gain == pytest.approx(want.gain, rel=1e-6)
    assert got.derivative_time == pytest.approx(want.derivative_time, rel=1e-6)
    assert got.cost.total == pytest.approx(want.cost.total, rel=1e-6)


def test_second_order_and_unstable_ships_round_trip():
    st = TANKER.steering
    rate_tf = control.tf([st.K * st.T3, st.K], np.polymul([st.T1, 1.0], [st.T2, 1.0]))
    for system in (rate_tf, control.ss(rate_tf)):
        got = autopilot.nomoto_model(system)
        assert isinstance(got, NomotoSecondOrder)
        np.testing.assert_allclose([got.K, got.T1, got.T2, got.T3], [st.K, st.T1, st.T2, st.T3], rtol=1e-10)
    unstable = autopilot.nomoto_model(control.tf([0.1], [-50.0, 1.0]))
    assert unstable.n1 == -1.0 and unstable.T == 50.0
    s = 0.03j
    assert complex(unstable.transfer_function()(s)) * s == pytest.approx(0.1 / (-50.0 * s + 1.0), rel=1e-14)
    tuned = autopilot.tune(rate_tf)
    assert tuned.gain == pytest.approx(autopilot.tune(st).gain, rel=1e-6)


@pytest.mark.parametrize(
    ("system", "message"),
    [
        (control.tf([1.0], [10.0, 1.0, 0.0]), "pole at s = 0: that is rudder -> heading"),
        (control.tf([1.0], [1.0, 1.0, 1.0]), "complex poles"),
        (control.tf([1.0, 1.0], [3.0, 1.0]), "1 poles and 1 zeros"),
        (control.tf([1.0, 0.0], [3.0, 4.0, 1.0]), "zero at the origin"),
        (control.tf([1.0], [1.0, 3.0, 3.0, 1.0]), "3 poles"),
        (control.tf([1.0], [10.0, 1.0], dt=0.5), "continuous system"),
        (control.tf([[[1.0]], [[2.0]]], [[[10.0, 1.0]], [[10.0, 1.0]]]), "one input"),
    ],
)
def test_systems_not_of_nomotos_form_are_refused(system, message):
    with pytest.raises(ValueError, match=message):
        autopilot.tune(system)
    with pytest.raises(ValueError, match="model "):
        autopilot.nomoto_model(system)


def test_closed_loop_system_bad_input():
    with pytest.raises(TypeError, match="controller must be a PDAutopilot or a TuningResult"):
        autopilot.closed_loop_system(MARINER, (1.0, 10.0))
    with pytest.raises(TypeError, match="model must be"):
        autopilot.closed_loop_system(3.0, PDAutopilot(1.0, 1.0))
    with pytest.raises(TypeError, match=r"must be a control\.TransferFunction"):
        autopilot.nomoto_model(FIRST)


def kalman_run(obs, measurements):
    """The observer's recursion from its model: predict with the ramped rudder, correct, read e and r."""
    mdl = obs.model
    x = obs.initial_state(measurements[0])[0, :-1]
    previous = measurements[0, 2]
    out = []
    for m in measurements:
        y = m[: mdl.c.shape[0]]
        predicted = mdl.phi @ x + mdl.gamma0 * previous + mdl.gamma1 * m[2]
        x = predicted + mdl.gain @ (y - mdl.c @ predicted)
        previous = m[2]
        out.append(mdl.output @ x)
    return np.array(out)


@pytest.mark.parametrize("rate_gyro", [True, False])
def test_heading_observer_as_a_system_runs_its_kalman_recursion(rate_gyro):
    obs = autopilot.HeadingObserver(
        MARINER, ROUGH, 1.0, course=0.5, rate_gyro=rate_gyro, heeling_error=math.radians(2.0)
    )
    sys = obs.to_control()
    assert sys.isdtime() and sys.dt == 1.0
    assert sys.input_labels == ["course_error", "rate_of_turn", "rudder"]
    assert sys.output_labels == ["course_error_filtered", "rate_of_turn_filtered"]
    assert sys.state_labels[:3] == ["e_hat", "r_hat", "x3_hat"] and sys.state_labels[-1] == "rudder_previous"
    rng = np.random.default_rng(3)
    k = np.arange(200)
    m = np.column_stack(
        [
            0.05 * np.sin(0.3 * k) + 0.01 * rng.standard_normal(k.size),
            0.002 * np.cos(0.1 * k),
            0.1 * np.sin(0.05 * k),
        ]
    )
    out = control.forced_response(sys, k * 1.0, m.T, X0=obs.initial_state(m[0])[0])
    np.testing.assert_allclose(out.outputs.T, kalman_run(obs, m), atol=1e-12)
    # the estimator's poles, and 0 for the previous rudder angle (a pure delay)
    eig = np.linalg.eigvals(sys.A)
    eig = np.delete(eig, np.argmin(np.abs(eig)))
    np.testing.assert_allclose(np.sort_complex(eig), np.sort_complex(obs.model.poles), atol=1e-9)


def test_notch_as_a_system_is_the_prewarped_tustin_notch():
    notch = autopilot.NotchFilter(MARINER, ROUGH, 1.0, course=0.5)
    sys = notch.to_control()
    w0 = notch.wave_frequency
    assert sys.dt == 1.0 and sys.state_labels[0] == "course_error_notch0"
    assert complex(notch.continuous(1j * w0)) == 0.0
    for w in (1e-3, 0.5 * w0, w0, 2.0 * w0, 2.5):
        h = sys(np.exp(1j * w))
        s = 1j * w0 * math.tan(0.5 * w) / math.tan(0.5 * w0)
        want = complex(notch.continuous(s))
        for i in (0, 1):
            assert abs(h[i, i] - want) < 1e-10
        assert abs(h[0, 1]) == abs(h[1, 0]) == abs(h[0, 2]) == 0.0
