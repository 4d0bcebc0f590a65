"""Tests of autopilot.control.loop: the closed-loop state space and the model resolution."""

from __future__ import annotations

import math

import numpy as np
import pytest

import plant
from autopilot import FilterRatio, LinearPlant, PDAutopilot, as_linear_plant, closed_loop
from plant import NomotoFirstOrder, NomotoSecondOrder, SteeringGear

MARINER2 = NomotoSecondOrder(0.185, 118.0, 7.8, 18.5)


def test_first_order_ideal_gear_matrix_is_theorys_characteristic_polynomial():
    k, t, kp, td = 0.2, 50.0, 3.0, 12.0
    loop = closed_loop(NomotoFirstOrder(k, t), PDAutopilot(kp, td))
    a0, a1 = k * kp / t, (1 + k * kp * td) / t
    np.testing.assert_allclose(loop.a, [[0.0, 1.0], [-a0, -a1]], rtol=1e-15)
    np.testing.assert_allclose(loop.rudder, [-kp, -kp * td])
    np.testing.assert_array_equal(loop.x0, [-1.0, 0.0])
    assert loop.labels == ("e", "r") and not loop.gear_lag and loop.rudder_rate is None


def test_states_for_every_configuration():
    lag = LinearPlant(MARINER2, SteeringGear(time_constant=2.0))
    loop = closed_loop(lag, PDAutopilot(1.0, 10.0, derivative_filter=FilterRatio(5.0), integral_time=100.0))
    assert loop.labels == ("e", "r", "x3", "delta", "v", "z")
    assert loop.gear_lag
    np.testing.assert_array_equal(loop.rudder, np.eye(6)[3])
    # The gear: delta' = (delta_c - delta) / Tg, its rate row.
    np.testing.assert_allclose(loop.a[3], (loop.command - np.eye(6)[3]) / 2.0, rtol=1e-14)
    np.testing.assert_allclose(loop.rudder_rate, loop.a[3], rtol=1e-14)
    # The filter (Tf = Td / N = 2 s) and the integrator rows.
    np.testing.assert_allclose(loop.a[4], [0, 0.5, 0, 0, -0.5, 0])
    np.testing.assert_allclose(loop.a[5], [1, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(loop.command, [-1.0, 0, 0, 0, -10.0, -0.01])


def test_batched_loops_match_single_ones():
    ctrl = PDAutopilot(np.array([[1.0], [2.0]]), np.array([5.0, 10.0, 20.0]))
    loops = closed_loop(MARINER2, ctrl)
    assert loops.a.shape == (2, 3, 3, 3)
    one = closed_loop(MARINER2, PDAutopilot(2.0, 10.0))
    np.testing.assert_array_equal(loops.a[1, 1], one.a)
    np.testing.assert_array_equal(loops.rudder[1, 1], one.rudder)


def test_ship_brings_its_gear_and_name():
    ship = plant.presets.get("frigate-9")
    lp = as_linear_plant(ship)
    assert lp.gear is ship.gear and lp.steering is ship.steering and lp.name == "frigate-9"
    assert lp.linearised  # Norrbin n3 > 0: the loop uses the linear part
    assert closed_loop(ship, PDAutopilot(1.0, 5.0)).labels == ("e", "r", "delta")
    bare = as_linear_plant(MARINER2)
    assert bare.gear.is_ideal and bare.name == "" and not bare.linearised and bare.order == 2
    # The plant's transfer function of the linear chain.
    g = bare.transfer_function()
    s = 0.05j
    assert complex(g(s)) == pytest.approx(complex(MARINER2.transfer_function()(s)), rel=1e-14)


def test_wrong_kinds_of_model():
    ctrl = PDAutopilot(1.0, 1.0)
    for bad in (3.0, SteeringGear(), None):
        with pytest.raises(TypeError, match="model must be a NomotoFirstOrder, a NomotoSecondOrder"):
            closed_loop(bad, ctrl)

    class Lookalike:  # has the attributes of a Ship but is not one
        steering = MARINER2
        gear = SteeringGear()

    with pytest.raises(TypeError, match="model must be"):
        as_linear_plant(Lookalike())
    with pytest.raises(TypeError, match="controller must be a PDAutopilot"):
        closed_loop(MARINER2, "pd")
    with pytest.raises(ValueError, match="derivative_time must be > 0 with a FilterRatio"):
        closed_loop(MARINER2, PDAutopilot(1.0, 0.0, derivative_filter=FilterRatio(5.0)))
    with pytest.raises(ValueError, match="needs a single loop"):
        closed_loop(MARINER2, PDAutopilot([1.0, 2.0], 1.0)).state_space()


def test_state_space_outputs_error_and_rudder():
    loop = closed_loop(MARINER2, PDAutopilot(2.0, 10.0))
    sys = loop.state_space()
    assert sys.noutputs == 2 and sys.nstates == 3
    np.testing.assert_allclose(sys.C[1], loop.rudder)
    assert math.isclose(float(sys.C[1] @ loop.x0), 2.0)  # rudder jumps to Kp E at t = 0+
