"""The closed steering loop as a linear state space: Nomoto plant + steering-gear lag + PD autopilot.

For the linear analysis (the theory page 'The PD autopilot and its optimal tuning',
docs/theory/autopilot.md) the ship is a linear Nomoto
model (first or second order, plant/nomoto.py) and the steering gear is its
first-order lag ``Tg delta' + delta = delta_c`` (plant/gear.py); the gear's
angle and rate limits are nonlinear and left out here (the tuning reports
whether the step response would reach them). With the ordered course
constant after a step, the course error e = psi - psi_ref obeys the same
equations as psi, so the closed loop is autonomous::

    x' = A x,    x = [e, r, (x3), (delta), (v), (z)]

e and r the course error (rad) and rate of turn (rad/s), x3 the second-order
model's internal state, delta the rudder angle when the gear lags (with an
ideal gear delta = delta_c is an output, not a state), v the derivative
filter's output, z the integral of e. The command is ``delta_c = F x`` with
``F = -Kp (e_e + Td e_v + e_z / Ti)`` (e_v the rate r itself without a
filter), so ``A = A_open + g F`` with g the column through which the command
enters (the plant's B for an ideal gear, 1/Tg on delta for a lagging one).
The rudder angle is ``delta = c_delta x`` with ``c_delta = F`` (ideal gear)
or the delta state's unit row (lagging gear). A course change of size E
starts from ``x0 = -E e_e`` (ship at rest on the old course).

Every function is batched: controller parameters may be arrays, and the
matrices then carry their broadcast shape in front, ``(..., n, n)``.

Source: the theory pages 'Nomoto models and the steering gear' (docs/theory/steering.md) and
'The PD autopilot and its optimal tuning' (docs/theory/autopilot.md); the realisation of the second-order
model is plant.NomotoSecondOrder.linear_coefficients.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from plant.gear import SteeringGear
from plant.nomoto import NomotoFirstOrder, NomotoSecondOrder
from plant.presets import as_ship
from plant.ship import Ship

from .controller import FilterRatio, PDAutopilot
from .nomoto_form import is_control_system, nomoto_model

if TYPE_CHECKING:  # python-control is imported where a transfer function is built
    import control


class LinearPlant(NamedTuple):
    """The linear part of a ship for the loop analysis.

    Parameters
    ----------
    steering : NomotoFirstOrder or NomotoSecondOrder
        Nomoto model; only its linear part (linear_coefficients) enters the loop.
    gear : SteeringGear
        The steering gear: its time constant enters the loop, its limits are
        used only to check the step response for saturation.
    name : str
        A name for tables ("" for a bare model).
    """

    steering: NomotoFirstOrder | NomotoSecondOrder
    gear: SteeringGear
    name: str = ""

    @property
    def linearised(self) -> bool:
        """True when the steering model is nonlinear (a characteristic) and enters by its linearisation."""
        return not self.steering.is_linear

    @property
    def order(self) -> int:
        """1 or 2: the order of the Nomoto model."""
        return 1 if isinstance(self.steering, NomotoFirstOrder) else 2

    def transfer_function(self) -> control.TransferFunction:
        """G(s) of the linear chain, commanded rudder (rad) -> heading (rad): gear lag x Nomoto."""
        return self.gear.transfer_function() * self.steering.transfer_function()


_MODEL_KINDS = ("a NomotoFirstOrder, a NomotoSecondOrder, a plant.Ship, a preset name, the path of a "
                "ship file or a python-control system from rudder to yaw rate")


def linearised(ship: Ship) -> Ship:
    """The ship with its characteristic's nonlinear terms dropped: steering linearised at straight running.

    Parameters
    ----------
    ship : plant.Ship
        Any ship; one with linear steering is returned as it is.

    Returns
    -------
    plant.Ship
        ``ship``, or a copy whose steering is its ``linear_part()`` (n2 = n3 = n5 = 0).
    """
    if not isinstance(ship, Ship):
        raise TypeError(f"ship must be a plant.Ship, got {type(ship).__name__}")
    if getattr(ship.steering, "is_linear", True):
        return ship
    return dataclasses.replace(ship, steering=ship.steering.linear_part())


def as_linear_plant(model: object, name: str = "model") -> LinearPlant:
    """Resolve a Nomoto model (ideal gear), a plant.Ship, a preset name or a ship file into a LinearPlant.

    A python-control system of the steering (rudder angle to yaw rate, first or second order:
    autopilot.control.nomoto_form.nomoto_model) is the Nomoto model it realises, with an ideal gear.
    A Norrbin model (n3 != 0) enters by its linearisation about straight
    running (the cubic term has zero slope at r = 0, as in
    NomotoFirstOrder.linear_coefficients); ``LinearPlant.linearised`` says so.

    Parameters
    ----------
    model : NomotoFirstOrder, NomotoSecondOrder, plant.Ship, LinearPlant, str, os.PathLike or control.LTI
        The ship (a bare Nomoto model or a python-control system has an ideal gear).
    name : str, optional
        The argument's name in error messages.

    Returns
    -------
    LinearPlant
        The linear steering model (K 1/s, time constants s) and the gear's lag (s).

    Raises
    ------
    TypeError
        If ``model`` is of another kind.
    ValueError
        A python-control system not of Nomoto's form (nomoto_model), an unknown preset or ship file.
    """
    if isinstance(model, LinearPlant):
        return model
    if is_control_system(model):
        model = nomoto_model(model, name)
    if isinstance(model, str | os.PathLike):
        model = as_ship(model, name)  # a preset name or a ship file (ValueError naming it otherwise)
    if isinstance(model, NomotoFirstOrder | NomotoSecondOrder):
        steering, gear, label = model, SteeringGear.ideal(), ""
    elif isinstance(model, Ship):  # Ship validates its own steering model and gear
        steering, gear, label = model.steering, model.gear, model.name
    else:
        raise TypeError(f"{name} must be {_MODEL_KINDS}, got {model!r} of type {type(model).__name__}")
    return LinearPlant(steering, gear, label)


@dataclass(frozen=True)
class ClosedLoop:
    """Closed-loop matrices ``x' = A x``, batched over the controller's parameter shape.

    Parameters
    ----------
    a : ndarray, shape (..., n, n)
        Closed-loop state matrix, 1/s.
    command : ndarray, shape (..., n)
        Row F with ``delta_c = F x``.
    rudder : ndarray, shape (..., n)
        Row with ``delta = rudder . x`` (rudder angle, rad).
    x0 : ndarray, shape (n,)
        Initial state for a unit course change (e(0) = -1 rad).
    labels : tuple of str
        State names, in order.
    gear_lag : bool
        True when the rudder is a state (gear time constant > 0).
    command_column : ndarray, shape (n,)
        g with ``A = A_open + g F``: where the command enters (the plant's B for an ideal gear,
        1/Tg on delta for a lagging one).
    """

    a: NDArray[np.float64]
    command: NDArray[np.float64]
    rudder: NDArray[np.float64]
    x0: NDArray[np.float64]
    labels: tuple[str, ...]
    gear_lag: bool
    command_column: NDArray[np.float64]

    @property
    def n_states(self) -> int:
        """Number of closed-loop states."""
        return len(self.labels)

    @property
    def rudder_rate(self) -> NDArray[np.float64] | None:
        """Row with ``delta' = row . x`` for a lagging gear (None for an ideal gear: the rudder jumps)."""
        if not self.gear_lag:
            return None
        i = self.labels.index("delta")
        tg = 1.0 / self.a[..., i, i] * -1.0
        unit = np.zeros(self.n_states)
        unit[i] = 1.0
        return (self.command - unit) / tg[..., np.newaxis]

    def state_space(self) -> control.StateSpace:
        """python-control model of the (scalar) loop from the set course to course error and rudder angle.

        The states are the loop's (``labels``) with the course error e replaced by the heading psi,
        so that the set course enters as an input: the command ``F x`` reads e = psi - psi_ref,
        hence ``B = -g F_e`` (and -1 on the integral). A is the autonomous loop's, so the free
        response from ``x0`` (psi(0) = -1 rad, psi_ref = 0) is the course change of
        :func:`autopilot.analyse`'s step figures. Input ``psi_ref`` (rad); outputs
        ``course_error`` = psi - psi_ref and ``delta`` (rad).

        Returns
        -------
        control.StateSpace
        """
        import control

        if self.a.ndim != 2:
            raise ValueError(f"state_space() needs a single loop, got batch shape {self.a.shape[:-2]}")
        n = self.n_states
        b = -self.command_column * self.command[0]
        if "z" in self.labels:
            b[self.labels.index("z")] -= 1.0
        c = np.vstack([np.eye(n)[0], self.rudder])
        d = np.array([[-1.0], [0.0 if self.gear_lag else -self.command[0]]])
        states = ["psi" if label == "e" else label for label in self.labels]
        return control.ss(self.a, b[:, np.newaxis], c, d, inputs=["psi_ref"],
                          outputs=["course_error", "delta"], states=states)


class LoopFamily:
    """The loops of one plant under PD controllers with a fixed filter and integral setting.

    Precomputes everything that does not depend on (Kp, Td), so that the
    tuning's many evaluations build ``A(Kp, Td)`` with a few array operations.
    ``A = A_const + A_ratio(Td) + g F(Kp, Td)``, where A_ratio is the filter's
    rows when Tf = Td / N (FilterRatio), else zero.

    Parameters
    ----------
    plant : LinearPlant
    derivative_filter : None, float or array, or FilterRatio
        As for PDAutopilot (validated there).
    integral_time : None, float or array
        As for PDAutopilot.
    """

    def __init__(self, plant: LinearPlant, derivative_filter: object = None, integral_time: object = None
                 ) -> None:
        a_p, b_p = plant.steering.linear_coefficients
        n_p = a_p.shape[0]
        labels = ["e", "r"] + (["x3"] if n_p == 3 else [])
        tg = plant.gear.time_constant
        self.gear_lag = tg > 0.0
        if self.gear_lag:
            self.i_delta = len(labels)
            labels.append("delta")
        self.ratio = derivative_filter.n if isinstance(derivative_filter, FilterRatio) else None
        self.i_v = None
        if derivative_filter is not None:
            self.i_v = len(labels)
            labels.append("v")
        self.integral_time = integral_time
        if integral_time is not None:
            self.i_z = len(labels)
            labels.append("z")
        n = self.n = len(labels)
        self.labels = tuple(labels)
        self.i_deriv = 1 if self.i_v is None else self.i_v  # the derivative acts on r or on v
        fixed_tf = derivative_filter is not None and self.ratio is None
        shape = np.shape(derivative_filter) if fixed_tf else ()
        a = np.zeros((*shape, n, n))
        a[..., :n_p, :n_p] = a_p
        g = np.zeros(n)
        if self.gear_lag:
            a[..., :n_p, self.i_delta] = b_p[:, 0]
            a[..., self.i_delta, self.i_delta] = -1.0 / tg
            g[self.i_delta] = 1.0 / tg
        else:
            g[:n_p] = b_p[:, 0]
        if fixed_tf:
            inv = 1.0 / np.asarray(derivative_filter, dtype=np.float64)
            a[..., self.i_v, 1] = inv
            a[..., self.i_v, self.i_v] = -inv
        if integral_time is not None:
            a[..., self.i_z, 0] = 1.0
        self.a_const = a
        self.g = g
        # Filter rows per unit of 1/Tf: v' = (r - v) / Tf.
        self.filter_rows = np.zeros((n, n))
        if self.i_v is not None:
            self.filter_rows[self.i_v, 1] = 1.0
            self.filter_rows[self.i_v, self.i_v] = -1.0
        self.e_z = np.zeros(n)
        if integral_time is not None:
            self.e_z[self.i_z] = 1.0
        self.e_deriv = np.eye(n)[self.i_deriv]
        self.x0 = -np.eye(n)[0]
        self.e_delta = np.eye(n)[self.i_delta] if self.gear_lag else None
        self._point_consts: tuple | None = None

    def point(self, kp: float, td: float) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray, NDArray]:
        """A, F and their derivatives in (Kp, Td) of one scalar gain pair in one pass (the tuning's hot path).

        Same values as :meth:`matrix` and :meth:`derivatives` (which stay the
        batched, general forms), with the gain-independent parts precomputed;
        needs a scalar filter and integral setting.

        Returns (A (n, n), F (n,), dA (2, n, n), d2A (2, 2, n, n), dc (2, n), d2c (2, 2, n)).
        """
        if self._point_consts is None:
            if self.a_const.ndim != 2 or np.ndim(self.integral_time) != 0:
                raise ValueError("LoopFamily.point needs a scalar derivative filter and integral time")
            n = self.n
            base0 = np.eye(n)[0]
            if self.integral_time is not None:
                base0 = base0 + self.e_z / float(self.integral_time)
            d2f = np.zeros((2, 2, n))
            d2f[0, 1] = d2f[1, 0] = -self.e_deriv
            d2a = self.g[:, np.newaxis] * d2f[:, :, np.newaxis, :]
            self._point_consts = (base0, d2f, d2a)
        base0, d2f, d2a = self._point_consts
        g, ed = self.g, self.e_deriv
        base = base0 + td * ed
        f = -kp * base
        df = np.stack([-base, -kp * ed])
        a = self.a_const + g[:, np.newaxis] * f
        da = g[:, np.newaxis] * df[:, np.newaxis, :]
        if self.ratio is not None:  # (N / Td) filter_rows
            a += self.ratio / td * self.filter_rows
            da[1] -= self.ratio / td**2 * self.filter_rows
            d2a = d2a.copy()
            d2a[1, 1] += 2.0 * self.ratio / td**3 * self.filter_rows
        if self.gear_lag:
            return a, f, da, d2a, np.zeros((2, self.n)), np.zeros((2, 2, self.n))
        return a, f, da, d2a, df, d2f

    def command_row(self, kp: NDArray | float, td: NDArray | float) -> NDArray[np.float64]:
        """F with delta_c = F x, shape (..., n)."""
        kp = np.asarray(kp, dtype=np.float64)[..., np.newaxis]
        td = np.asarray(td, dtype=np.float64)[..., np.newaxis]
        base = np.eye(self.n)[0] + td * self.e_deriv
        if self.integral_time is not None:
            base = base + self.e_z / np.asarray(self.integral_time, dtype=np.float64)[..., np.newaxis]
        return -kp * base

    def matrix(self, kp: NDArray | float, td: NDArray | float) -> tuple[NDArray, NDArray]:
        """(A, F) for gains (batched by broadcasting)."""
        f = self.command_row(kp, td)
        a = self.a_const + self.g[:, np.newaxis] * f[..., np.newaxis, :]
        if self.ratio is not None:
            tf = np.asarray(td, dtype=np.float64) / self.ratio
            a = a + self.filter_rows / tf[..., np.newaxis, np.newaxis]
        return a, f

    def rudder_row(self, f: NDArray) -> NDArray:
        """Row giving the rudder angle: F (ideal gear) or the delta state."""
        return f if not self.gear_lag else np.broadcast_to(self.e_delta, f.shape)

    def derivatives(self, kp: float, td: float) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """First and second derivatives of A and of the rudder row in (Kp, Td), one loop.

        Returns (dA (2, n, n), d2A (2, 2, n, n), dc (2, n), d2c (2, 2, n)).
        """
        n = self.n
        f = self.command_row(kp, td)
        df = np.stack([f / kp, -kp * self.e_deriv])
        d2f = np.zeros((2, 2, n))
        d2f[0, 1] = d2f[1, 0] = -self.e_deriv
        g = self.g[:, np.newaxis]
        da = g * df[:, np.newaxis, :]
        d2a = g * d2f[:, :, np.newaxis, :]
        if self.ratio is not None:  # (N / Td) filter_rows
            da[1] += -self.ratio / td**2 * self.filter_rows
            d2a[1, 1] += 2.0 * self.ratio / td**3 * self.filter_rows
        if self.gear_lag:
            return da, d2a, np.zeros((2, n)), np.zeros((2, 2, n))
        return da, d2a, df, d2f


def closed_loop(model: object, controller: PDAutopilot) -> ClosedLoop:
    """Build the closed-loop matrices of ``model`` steered by ``controller`` (module docstring).

    Parameters
    ----------
    model : NomotoFirstOrder, NomotoSecondOrder, plant.Ship or LinearPlant
        The ship (a bare Nomoto model has an ideal gear).
    controller : PDAutopilot
        Parameters may be arrays; the result is batched over their shape.

    Returns
    -------
    ClosedLoop
        The state matrix A (1/s), the command and rudder rows and the initial state of a unit
        course change, batched over the controller's shape.
    """
    lp = as_linear_plant(model)
    if not isinstance(controller, PDAutopilot):
        raise TypeError(f"controller must be a PDAutopilot, got {type(controller).__name__}")
    if isinstance(controller.derivative_filter, FilterRatio) and np.any(
        np.asarray(controller.derivative_time) <= 0.0
    ):
        raise ValueError(
            "derivative_time must be > 0 with a FilterRatio derivative filter (Tf = Td / N), "
            f"got {controller.derivative_time!r}"
        )
    fam = LoopFamily(lp, controller.derivative_filter, controller.integral_time)
    shape = controller.shape
    a, f = fam.matrix(controller.gain, controller.derivative_time)
    a = np.broadcast_to(a, (*shape, fam.n, fam.n)).copy()
    f = np.broadcast_to(f, (*shape, fam.n)).copy()
    rudder = fam.rudder_row(f).copy()
    return ClosedLoop(a=a, command=f, rudder=rudder, x0=fam.x0, labels=fam.labels, gear_lag=fam.gear_lag,
                      command_column=fam.g.copy())


def loop_transfer_function(model: object, controller: PDAutopilot) -> control.TransferFunction:
    """Loop gain L(s) = C(s) Gear(s) G(s) of a single controller.

    L is the loop broken at the rudder: its margins and ``1 / (1 + L)`` are the autopilot's. But
    ``control.feedback(L, 1)`` is *not* the autopilot's response to a set course: it puts the
    derivative on the course error, ``psi / psi_ref = C G / (1 + C G)``, with the zero of
    ``Kp (1 + Td s)`` (a derivative kick on every course change, hence more overshoot). The
    autopilot's derivative acts on the measured rate of turn, so its response is
    ``Kp (1 + 1 / (Ti s)) Gear G / (1 + L)`` (no derivative zero; the same poles); build it with
    :func:`autopilot.closed_loop_system`.

    Parameters
    ----------
    model : NomotoFirstOrder, NomotoSecondOrder, plant.Ship or LinearPlant
        The ship (a bare Nomoto model has an ideal gear).
    controller : PDAutopilot
        One PD law (scalar gains).

    Returns
    -------
    control.TransferFunction
        L(s), heading error to heading, rad/rad (s in rad/s); named "loop_gain", input
        ``course_error``, output ``psi``.
    """
    lp = as_linear_plant(model)
    if not isinstance(controller, PDAutopilot):
        raise TypeError(f"controller must be a PDAutopilot, got {type(controller).__name__}")
    import control

    return control.tf(controller.transfer_function() * lp.transfer_function(), inputs=["course_error"],
                      outputs=["psi"], name="loop_gain")
