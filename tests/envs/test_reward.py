"""envs.reward.step_cost against the integrals it stands for, by Gauss-Legendre quadrature."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from envs.reward import hermite_coefficients, step_cost

NODES, WEIGHTS = np.polynomial.legendre.leggauss(5)  # exact for polynomials of degree 9
S = 0.5 * (NODES + 1.0)


def integral(values, dt):
    """int_0^dt f dt for f given at the nodes dt * S."""
    return 0.5 * dt * float(WEIGHTS @ values)


@settings(max_examples=200, deadline=None)
@given(st.floats(-3.5, 3.5), st.floats(-3.5, 3.5), st.floats(-0.05, 0.05), st.floats(-0.05, 0.05),
       st.floats(-0.7, 0.7), st.floats(-0.7, 0.7), st.floats(0.05, 5.0), st.floats(0.0, 10.0))
def test_the_cost_is_the_integral_of_the_hermite_error_and_of_the_rudder(e0, e1, r0, r1, d0, d1, dt, weight):
    h00, h10 = 2 * S**3 - 3 * S**2 + 1, S**3 - 2 * S**2 + S
    h01, h11 = -2 * S**3 + 3 * S**2, S**3 - S**2
    e = h00 * e0 + h10 * dt * r0 + h01 * e1 + h11 * dt * r1  # the cubic through (e0, r0), (e1, r1)
    cost_e, ramp = step_cost(e0, e1, r0, r1, d0, d1, dt, weight, hermite_coefficients(dt), False)
    _, held = step_cost(e0, e1, r0, r1, d0, d1, dt, weight, hermite_coefficients(dt), True)
    scale = dt * (e0 * e0 + e1 * e1 + (dt * r0) ** 2 + (dt * r1) ** 2)
    assert math.isclose(cost_e, integral(e * e, dt), rel_tol=0, abs_tol=1e-14 * scale + 1e-300)
    rudder = d0 + (d1 - d0) * S
    assert math.isclose(ramp, weight * integral(rudder * rudder, dt), rel_tol=1e-13, abs_tol=1e-300)
    assert held == (weight * dt) * (d1 * d1)
    assert cost_e >= -1e-15 * scale  # a square's integral


def test_a_constant_error_costs_e_squared_dt():
    cost_e, cost_d = step_cost(0.3, 0.3, 0.0, 0.0, 0.2, 0.2, 2.0, 0.5, hermite_coefficients(2.0), False)
    assert math.isclose(cost_e, 0.09 * 2.0, rel_tol=1e-15)
    assert math.isclose(cost_d, 0.5 * 0.04 * 2.0, rel_tol=1e-15)
