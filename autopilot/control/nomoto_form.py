"""A python-control system of a ship's steering read as a Nomoto model.

A control engineer often has the ship's steering as a transfer function from rudder angle (rad)
to yaw rate (rad/s), first order ``K / (T s + 1)`` or second order
``K (1 + T3 s) / ((1 + T1 s)(1 + T2 s))``, as a python-control ``TransferFunction`` or
``StateSpace``. :func:`autopilot.nomoto_model` reads its coefficients as the project's
plant.NomotoFirstOrder or plant.NomotoSecondOrder (the heading integrator psi' = r is the
model's own, so the system must not contain it). The realisation is exact: the model's rate
transfer function has the system's coefficients.

Source: the theory page 'Nomoto models and the steering gear' (docs/theory/steering.md).
"""

from __future__ import annotations

import math
import sys

import numpy as np
from numpy.typing import NDArray

from plant.nomoto import NomotoFirstOrder, NomotoSecondOrder

RELATIVE_ZERO = 1e-12
"""A polynomial coefficient below this times the polynomial's largest is a rounding zero (a
StateSpace's transfer function carries such leading coefficients)."""

_FORMS = "K/(T s + 1) or K (1 + T3 s)/((1 + T1 s)(1 + T2 s)) from rudder (rad) to yaw rate (rad/s)"


def is_control_system(obj: object) -> bool:
    """True for a python-control linear system (``control.LTI``), without importing python-control."""
    control = sys.modules.get("control")
    return control is not None and isinstance(obj, control.LTI)


def _trimmed(coefficients: NDArray[np.float64]) -> NDArray[np.float64]:
    """The polynomial without its leading rounding zeros (RELATIVE_ZERO)."""
    c = np.asarray(coefficients, dtype=np.float64).ravel()
    scale = float(np.max(np.abs(c))) if c.size else 0.0
    keep = np.flatnonzero(np.abs(c) > RELATIVE_ZERO * scale)
    return c[keep[0] :] if keep.size else np.zeros(1)


def nomoto_model(system: object, name: str = "model") -> NomotoFirstOrder | NomotoSecondOrder:
    """The Nomoto model whose rudder-to-yaw-rate transfer function is ``system``.

    First order ``b0 / (a1 s + a0)``: ``T r' + n1 r = K delta`` with n1 = 1, T = a1 / a0 and
    K = b0 / a0 when a1 / a0 > 0; a directionally unstable ship (a1 / a0 < 0) has n1 = -1 and
    T = -a1 / a0 > 0, K = -b0 / a0. Second order ``(b1 s + b0) / (a2 s^2 + a1 s + a0)``:
    K = b0 / a0, T3 = b1 / b0 and T1, T2 the roots of x^2 - (a1 / a0) x + a2 / a0 (T1 the
    negative one of an unstable ship, else the larger).

    Parameters
    ----------
    system : control.TransferFunction or control.StateSpace
        Continuous, one input (rudder angle, rad) and one output (yaw rate, rad/s).
    name : str, optional
        The argument's name in error messages.

    Returns
    -------
    plant.NomotoFirstOrder or plant.NomotoSecondOrder
        The linear model (K 1/s, time constants s) whose r / delta is ``system``.

    Raises
    ------
    TypeError
        If ``system`` is not a python-control system.
    ValueError
        A discrete or multivariable system, or one not of Nomoto's form: a pole at s = 0 (rudder to
        heading rather than to rate), complex poles, more zeros than the form has, a zero gain or
        a zero at s = 0.
    """
    if not is_control_system(system):
        raise TypeError(
            f"{name} must be a control.TransferFunction or control.StateSpace, got {type(system).__name__}"
        )
    import control

    if system.ninputs != 1 or system.noutputs != 1:
        raise ValueError(
            f"{name} must have one input (rudder, rad) and one output (yaw rate, rad/s), got "
            f"{system.ninputs} inputs and {system.noutputs} outputs"
        )
    if system.isdtime(strict=True):
        raise ValueError(f"{name} must be a continuous system (dt = 0), got dt = {system.dt!r}")
    tf = control.tf(system) if not isinstance(system, control.TransferFunction) else system
    num, den = _trimmed(tf.num[0][0]), _trimmed(tf.den[0][0])
    order, zeros = den.size - 1, num.size - 1
    if not np.all(np.isfinite(np.concatenate([num, den]))):
        raise ValueError(f"{name} has non-finite coefficients: {tf}")
    if order not in (1, 2) or zeros >= order:
        raise ValueError(
            f"{name} must be {_FORMS}; got a transfer function with {order} poles and "
            f"{zeros} zeros: {num.tolist()} / {den.tolist()}"
        )
    if den[-1] == 0.0:
        raise ValueError(
            f"{name} has a pole at s = 0: that is rudder -> heading; give rudder -> yaw rate "
            f"({_FORMS}), e.g. the heading transfer function times s"
        )
    if num[-1] == 0.0:
        raise ValueError(f"{name} has a zero gain at s = 0 (a zero at the origin), not {_FORMS}")
    num, den = num / den[-1], den / den[-1]
    gain = float(num[-1])
    if order == 1:
        t = float(den[0])
        return NomotoFirstOrder(gain, t) if t > 0.0 else NomotoFirstOrder(-gain, -t, n1=-1.0)
    product, total = float(den[0]), float(den[1])
    disc = total * total - 4.0 * product
    if disc < 0.0:
        raise ValueError(
            f"{name} has complex poles {np.roots(den).tolist()}: Nomoto's second-order model "
            f"has real time constants ({_FORMS})"
        )
    root = math.sqrt(disc)
    # The larger root without cancellation, the other from the product T1 T2.
    big = 0.5 * (total + math.copysign(root, total)) if total != 0.0 else 0.5 * root
    small = product / big
    lo, hi = min(big, small), max(big, small)
    t1, t2 = (lo, hi) if lo < 0.0 else (hi, lo)  # T1: the unstable one, else the slower
    t3 = float(num[0]) / gain if zeros == 1 else 0.0
    return NomotoSecondOrder(gain, t1, t2, t3)
