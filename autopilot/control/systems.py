"""The steering loop as python-control systems with named signals: ship, gear, sensors and the PD.

:func:`autopilot.closed_loop_system` connects, with ``control.interconnect``, the subsystems of the linear
loop of autopilot/control/loop.py as the autopilot sees it::

    compass: e_measured = psi + psi_noise - psi_ref     gyro: r_measured = r + rate_noise
    pd: (e_measured, r_measured) -> delta_c             gear: delta_c -> delta
    ship: (delta, yaw_disturbance) -> (psi, r)          error: course_error = psi - psi_ref

The PD's derivative acts on the measured rate of turn (PDAutopilot.to_control), so a change of
the set course enters through the proportional (and integral) term only: the response from
``psi_ref`` to ``psi`` is ``Kp Gear G / (1 + L)`` (L the loop gain of
:func:`autopilot.loop_transfer_function`), not ``L / (1 + L)``. The gear's limits and the
rudder clip are nonlinear and left out, as in the loop analysis; its step response is that of
:func:`autopilot.step_figures`.

Source: the theory page 'The PD autopilot and its optimal tuning' (docs/theory/autopilot.md).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .controller import PDAutopilot
from .loop import LinearPlant, as_linear_plant

if TYPE_CHECKING:  # python-control is imported where a system is built
    import control

INPUTS = ("psi_ref", "yaw_disturbance", "psi_noise", "rate_noise")
"""Inputs of :func:`autopilot.closed_loop_system`: the set course (rad), a yaw moment as the rudder angle that
gives it (rad, added to the rudder), the compass's and the rate gyro's noise (rad, rad/s)."""

OUTPUTS = ("psi", "r", "delta", "delta_c", "course_error")
"""Outputs of :func:`autopilot.closed_loop_system`: heading (rad), rate of turn (rad/s), rudder angle and
command (rad), and the true course error psi - psi_ref (rad)."""


def steering_systems(model: object) -> tuple[control.StateSpace, control.StateSpace]:
    """The ship and its steering gear as python-control systems with named signals.

    Parameters
    ----------
    model : NomotoFirstOrder, NomotoSecondOrder, plant.Ship, LinearPlant, str or control.LTI
        The ship (autopilot.as_linear_plant; a Norrbin term is linearised away).

    Returns
    -------
    ship : control.StateSpace
        Name "ship"; inputs ``delta`` and ``yaw_disturbance`` (rad, both entering as rudder),
        outputs and states ``psi`` (rad), ``r`` (rad/s) (and the second-order model's ``x3``).
    gear : control.StateSpace
        Name "gear"; input ``delta_c``, output ``delta`` (rad): the lag ``Tg delta' + delta =
        delta_c`` with state ``delta``, or a unit gain for an ideal gear.
    """
    import control

    lp = as_linear_plant(model)
    a, b = lp.steering.linear_coefficients
    n = a.shape[0]
    states = ["psi", "r", "x3"][:n]
    ship = control.ss(
        a,
        np.hstack([b, b]),
        np.eye(n)[:2],
        np.zeros((2, 2)),
        inputs=["delta", "yaw_disturbance"],
        outputs=["psi", "r"],
        states=states,
        name="ship",
    )
    tg = lp.gear.time_constant
    if tg > 0.0:
        gear = control.ss(
            [[-1.0 / tg]],
            [[1.0 / tg]],
            [[1.0]],
            [[0.0]],
            inputs=["delta_c"],
            outputs=["delta"],
            states=["delta"],
            name="gear",
        )
    else:
        gear = control.ss(
            np.zeros((0, 0)),
            np.zeros((0, 1)),
            np.zeros((1, 0)),
            [[1.0]],
            inputs=["delta_c"],
            outputs=["delta"],
            name="gear",
        )
    return ship, gear


def _controller(controller: object) -> PDAutopilot:
    """The PDAutopilot of ``controller``: itself, or the ``controller`` of a tuning result."""
    if isinstance(controller, PDAutopilot):
        return controller
    from .tuning import TuningResult

    if isinstance(controller, TuningResult):
        return controller.controller
    raise TypeError(
        f"controller must be a PDAutopilot or a TuningResult (autopilot.tune), got "
        f"{type(controller).__name__}"
    )


def closed_loop_system(model: object, controller: object, name: str = "autopilot_loop") -> control.StateSpace:
    """The closed steering loop as a python-control state space built by ``control.interconnect``.

    Subsystems (module docstring): ``ship`` and ``gear`` (:func:`autopilot.steering_systems`), ``compass``
    (measured course error ``e_measured = psi + psi_noise - psi_ref``), ``gyro`` (``r_measured =
    r + rate_noise``), ``pd`` (:meth:`autopilot.PDAutopilot.to_control`, the derivative on the
    measured rate as the autopilot has it; its filter and integral action when it has them) and
    ``error`` (the true course error). The states are named after their subsystem, e.g.
    ``ship_psi``, ``gear_delta``, ``pd_rate_filtered``.

    ``control.step_info(sys, input="psi_ref", output="psi")`` gives the figures of
    :func:`autopilot.step_figures` (same definitions: overshoot above the final value as a
    percentage, rise time from 10 % to 90 %, settling into 2 %; python-control's own time grid,
    so rise and settling agree to its sampling).

    Parameters
    ----------
    model : NomotoFirstOrder, NomotoSecondOrder, plant.Ship, LinearPlant, str or control.LTI
        The ship (autopilot.as_linear_plant).
    controller : PDAutopilot or TuningResult
        One controller (scalar parameters), or a tuning result (its controller).
    name : str, optional
        The system's name. Default "autopilot_loop".

    Returns
    -------
    control.StateSpace
        Inputs :data:`autopilot.control.systems.INPUTS` (``psi_ref``, ``yaw_disturbance``,
        ``psi_noise``, ``rate_noise``), outputs :data:`autopilot.control.systems.OUTPUTS` (``psi``,
        ``r``, ``delta``, ``delta_c``, ``course_error``).

    Raises
    ------
    TypeError
        A model or controller of the wrong kind.
    ValueError
        A controller with array parameters.
    """
    import control

    pd = _controller(controller)
    lp: LinearPlant = as_linear_plant(model)
    ship, gear = steering_systems(lp)
    compass = control.summing_junction(
        inputs=["psi", "psi_noise", "-psi_ref"], output="e_measured", name="compass"
    )
    gyro = control.summing_junction(inputs=["r", "rate_noise"], output="r_measured", name="gyro")
    error = control.summing_junction(inputs=["psi", "-psi_ref"], output="course_error", name="error")
    law = pd.to_control("rate", name="pd")
    law.set_inputs(["e_measured", "r_measured"])
    return control.interconnect(
        [ship, gear, compass, gyro, law, error], inputs=list(INPUTS), outputs=list(OUTPUTS), name=name
    )
