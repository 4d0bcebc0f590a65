"""The course-keeping cost of one step: the integral of e^2 + lambda delta^2 over the step.

The true course error e is integrated exactly for its cubic Hermite interpolant through its values
e0, e1 and rates r0, r1 at the step's ends (the ship's yaw rate is the error's rate: the ordered
course is held over the step); the rudder term for a rudder that ramps linearly from d0 to d1 over
the step, or one that jumps to d1 at its start and holds. The integral of the squared Hermite
cubic, with h = dt:

    int_0^h e^2 dt = h (13/35 (e0^2 + e1^2) + 9/35 e0 e1 + 11/105 h (e0 r0 - e1 r1)
                        + 13/210 h (e1 r0 - e0 r1) + h^2/105 (r0^2 + r1^2) - h^2/70 r0 r1)

(the Gram matrix of the cubic Hermite basis). :func:`step_cost` is a scalar formula that numba
compiles into the environments' step (envs/kernel.py) and Python can call.
"""

from __future__ import annotations


def hermite_coefficients(dt: float) -> tuple[float, float, float, float]:
    """The coefficients (22 h, 13 h, 2 h dt, 3 h dt), h = dt / 210, of :func:`step_cost` for a step dt (s)."""
    h = dt / 210.0
    return 22.0 * h, 13.0 * h, 2.0 * h * dt, 3.0 * h * dt


def step_cost(e0: float, e1: float, r0: float, r1: float, d0: float, d1: float, dt: float, weight: float,
              hermite: tuple, jumps: bool) -> tuple[float, float]:
    """The error's and the rudder's cost over one step.

    Parameters
    ----------
    e0, e1 : float
        The true course error at the step's start and end, rad (continuous: not wrapped apart).
    r0, r1 : float
        Its rates there (the yaw rate), rad/s.
    d0, d1 : float
        The rudder angle at the start and end, rad.
    dt : float
        The step, s.
    weight : float
        lambda, the rudder's weight (dimensionless).
    hermite : tuple of 4 floats
        :func:`hermite_coefficients` of ``dt``.
    jumps : bool
        The rudder jumps to d1 and holds (no rate limit, no lag), else it ramps from d0 to d1.

    Returns
    -------
    cost_error, cost_rudder : float
        int e^2 dt (rad^2 s) and lambda int delta^2 dt (rad^2 s).
    """
    h22, h13, k2, k3 = hermite
    cost_e = dt * (e0 * ((13.0 / 35.0) * e0 + (9.0 / 35.0) * e1 + (h22 * r0 - h13 * r1))
                   + e1 * ((13.0 / 35.0) * e1 + (h13 * r0 - h22 * r1))
                   + (r0 * (k2 * r0 - k3 * r1) + k2 * (r1 * r1)))
    if jumps:
        cost_d = (weight * dt) * (d1 * d1)
    else:
        cost_d = (weight * dt / 3.0) * (d0 * d0 + d0 * d1 + d1 * d1)
    return cost_e, cost_d
