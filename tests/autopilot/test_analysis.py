"""Tests of autopilot.control.analysis against python-control's own functions on the same loop."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from autopilot import (
    FilterRatio,
    LinearPlant,
    PDAutopilot,
    analyse,
    closed_loop,
    loop_transfer_function,
    resonance_peak,
    step_figures,
    tune,
)
from plant import NomotoFirstOrder, NomotoSecondOrder, SteeringGear

MARINER2 = NomotoSecondOrder(0.185, 118.0, 7.8, 18.5)
TANKER = NomotoSecondOrder(-0.019, -124.1, 16.4, 46.0)
STEP = math.radians(10.0)

LOOPS = [
    (MARINER2, {"gain": 3.58, "derivative_time": 11.8}),
    (LinearPlant(MARINER2, SteeringGear(time_constant=2.5)), {"gain": 4.0, "derivative_time": 14.0}),
    (LinearPlant(NomotoFirstOrder(0.185, 107.3), SteeringGear(time_constant=1.0)),
     {"gain": 3.0, "derivative_time": 20.0, "derivative_filter": FilterRatio(8.0), "integral_time": 300.0}),
    (TANKER, {"gain": 4.4, "derivative_time": 53.5}),
]


def independent_loop(steering, gear_tc, kp, td, tf=None, ti=None):
    """L(s) built here from the formulas, not from the library's transfer functions."""
    s = control.tf("s")
    if isinstance(steering, NomotoFirstOrder):
        g = steering.K / (s * (steering.T * s + steering.n1))
    else:
        g = steering.K * (1 + steering.T3 * s) / (s * (1 + steering.T1 * s) * (1 + steering.T2 * s))
    gear = 1 / (gear_tc * s + 1) if gear_tc > 0 else 1
    deriv = td * s if tf is None else td * s / (tf * s + 1)
    c = kp * (1 + deriv + (0 if ti is None else 1 / (ti * s)))
    return c * gear * g, kp * (1 + (0 if ti is None else 1 / (ti * s))), gear, g


def unpack(model, params):
    lp = model if isinstance(model, LinearPlant) else LinearPlant(model, SteeringGear.ideal())
    ctrl = PDAutopilot(**params)
    return lp, ctrl


@pytest.mark.parametrize(("model", "params"), LOOPS)
def test_margins_and_poles_agree_with_python_control(model, params):
    lp, ctrl = unpack(model, params)
    a = analyse(lp, ctrl, STEP)
    lg, *_ = independent_loop(lp.steering, lp.gear.time_constant, ctrl.gain, ctrl.derivative_time,
                              ctrl.filter_time_constant, ctrl.integral_time)
    gm, pm, sm, wpc, wgc, _ = control.stability_margins(lg)
    assert a.gain_margin == pytest.approx(gm, rel=1e-6)
    assert a.phase_margin == pytest.approx(math.radians(pm), rel=1e-6)
    assert a.stability_margin == pytest.approx(sm, rel=1e-6)
    assert a.gain_crossover_frequency == pytest.approx(wgc, rel=1e-6)
    if math.isfinite(gm):
        assert a.phase_crossover_frequency == pytest.approx(wpc, rel=1e-6)
    _, pm2, _, _ = control.margin(lg)
    assert a.phase_margin == pytest.approx(math.radians(pm2), rel=1e-6)
    # Closed-loop poles: the state space's eigenvalues are the roots of 1 + L.
    poles_tf = np.sort_complex(control.poles(control.feedback(lg, 1)))
    np.testing.assert_allclose(np.sort_complex(a.poles), poles_tf, rtol=1e-6)
    np.testing.assert_allclose(a.damping, -a.poles.real / np.abs(a.poles), rtol=1e-14)
    np.testing.assert_allclose(a.natural_frequency, np.abs(a.poles), rtol=1e-14)
    assert a.stable


@pytest.mark.parametrize(("model", "params"), LOOPS)
def test_resonance_peak_agrees_with_dense_frequency_response(model, params):
    lp, ctrl = unpack(model, params)
    a = analyse(lp, ctrl, STEP)
    lg, *_ = independent_loop(lp.steering, lp.gear.time_constant, ctrl.gain, ctrl.derivative_time,
                              ctrl.filter_time_constant, ctrl.integral_time)
    t_cl = control.feedback(lg, 1)
    w = np.geomspace(1e-5, 10.0, 200001)
    mag = np.abs(control.frequency_response(t_cl, w).complex).ravel()
    assert a.resonance_peak >= mag.max() * (1 - 1e-12)
    assert a.resonance_peak == pytest.approx(mag.max(), rel=1e-7)
    if a.resonance_frequency > 0:
        k = int(np.argmax(mag))
        assert a.resonance_frequency == pytest.approx(w[k], rel=1e-3)
        assert abs(complex(t_cl(1j * a.resonance_frequency))) == pytest.approx(a.resonance_peak, rel=1e-12)


def test_resonance_peak_without_resonance_is_one_at_zero_frequency():
    # A heavily damped loop: |T| falls monotonically from 1.
    lg = control.tf([1.0], [1.0, 0.0])  # L = 1/s, T = 1/(s + 1)
    mr, wr = resonance_peak(lg)
    assert mr == pytest.approx(1.0, rel=1e-12) and wr == 0.0


@pytest.mark.parametrize(("model", "params"), LOOPS)
def test_step_figures_agree_with_python_control_step_info(model, params):
    lp, ctrl = unpack(model, params)
    fig = step_figures(lp, ctrl, STEP)
    lg, ref_gain, gear, g = independent_loop(lp.steering, lp.gear.time_constant, ctrl.gain,
                                             ctrl.derivative_time, ctrl.filter_time_constant,
                                             ctrl.integral_time)
    # Derivative on the measured rate: the ordered course enters through Kp (1 + 1/(Ti s)) only.
    to_heading = control.minreal(ref_gain * gear * g / (1 + lg), verbose=False)
    resp = control.step_response(to_heading, fig.time)
    np.testing.assert_allclose(fig.heading, STEP * np.asarray(resp.outputs), rtol=1e-6, atol=1e-9 * STEP)
    info = control.step_info(to_heading, fig.time)
    assert fig.overshoot == pytest.approx(info["Overshoot"] / 100.0, rel=1e-4, abs=1e-8)
    assert fig.rise_time == pytest.approx(info["RiseTime"], rel=1e-6)
    assert fig.settling_time == pytest.approx(info["SettlingTime"], rel=1e-6)
    assert fig.peak_time == pytest.approx(info["PeakTime"], rel=1e-6)
    to_rudder = control.minreal(ref_gain * gear / (1 + lg), verbose=False)
    rudder = STEP * np.asarray(control.step_response(to_rudder, fig.time).outputs)
    np.testing.assert_allclose(fig.rudder, rudder, rtol=1e-6, atol=1e-9 * STEP)
    assert fig.peak_rudder == pytest.approx(np.max(np.abs(rudder)), rel=1e-6)
    if lp.gear.time_constant == 0:
        assert fig.peak_rudder == pytest.approx(ctrl.gain * STEP, rel=1e-12)
        assert math.isinf(fig.peak_rudder_rate)
    else:
        assert math.isfinite(fig.peak_rudder_rate)
        # The gear's rate at t = 0+: (Kp E - 0) / Tg, its largest.
        assert fig.peak_rudder_rate == pytest.approx(ctrl.gain * STEP / lp.gear.time_constant, rel=1e-9)


def test_saturation_flags_use_the_ship_gear_limits():
    ctrl = PDAutopilot(2.0, 15.0)
    roomy = LinearPlant(MARINER2, SteeringGear(rudder_limit=math.radians(35), rate_limit=1.0,
                                               time_constant=2.0))
    f = step_figures(roomy, ctrl, STEP)
    assert not f.saturates_rudder and not f.saturates_rate and not f.saturates
    tight = LinearPlant(MARINER2, SteeringGear(rudder_limit=math.radians(15), rate_limit=math.radians(2.3),
                                               time_constant=2.0))
    f = step_figures(tight, ctrl, STEP)
    assert f.saturates_rudder and f.saturates_rate and f.saturates
    assert f.rudder_limit == math.radians(15)
    bare = step_figures(MARINER2, ctrl, STEP)
    assert not bare.saturates  # a bare Nomoto model has an ideal gear without limits


def test_unstable_loop_analysis():
    a = analyse(TANKER, PDAutopilot(1.0, 0.5), STEP)
    assert not a.stable and a.step_response is None
    with pytest.raises(ValueError, match="closed loop unstable"):
        step_figures(TANKER, PDAutopilot(1.0, 0.5), STEP)


def test_tuned_result_analysis_matches_analyse():
    res = tune(MARINER2)
    direct = analyse(MARINER2, res.controller, res.cost.step)
    assert res.analysis.resonance_peak == direct.resonance_peak
    assert res.analysis.phase_margin_deg == pytest.approx(math.degrees(direct.phase_margin))


def test_loop_transfer_function_is_c_times_gear_times_g():
    lp = LinearPlant(MARINER2, SteeringGear(time_constant=2.0))
    ctrl = PDAutopilot(3.0, 12.0, derivative_filter=2.0)
    lg = loop_transfer_function(lp, ctrl)
    ref, *_ = independent_loop(MARINER2, 2.0, 3.0, 12.0, 2.0)
    for w in (1e-3, 0.02, 0.3, 4.0):
        assert complex(lg(1j * w)) == pytest.approx(complex(ref(1j * w)), rel=1e-10)
    loop = closed_loop(lp, ctrl)
    assert loop.labels == ("e", "r", "x3", "delta", "v")
    with pytest.raises(ValueError, match="analyse\\(\\) takes one controller"):
        analyse(lp, PDAutopilot([1.0, 2.0], 1.0))
