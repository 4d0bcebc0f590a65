"""The quadratic steering cost J of a course change, exact by a Lyapunov equation.

The autopilot is tuned to minimise (the theory page 'The PD autopilot and its optimal tuning',
docs/theory/autopilot.md)

    J = int_0^inf (e^2 + lambda delta^2) dt

for a step course change of size E (rad), e the course error and delta the
rudder angle (rad), lambda the dimensionless rudder weight. For the linear
closed loop ``x' = A x`` of autopilot/control/loop.py, starting from ``x0 = -E e_e``,
the integral of the state's outer product

    W = int_0^inf x x^T dt    solves    A W + W A^T + x0 x0^T = 0

(a Lyapunov equation; A stable), and both parts of J are quadratic forms of
W: ``int e^2 = W_ee`` and ``int delta^2 = c_delta W c_delta^T``. One
Lyapunov solve gives the cost and its parts; a second one, the adjoint
``A^T P + P A + Q = 0`` with ``Q = e_e e_e^T + lambda c_delta^T c_delta``,
gives the exact gradient ``dJ/dtheta = tr(dQ W) + 2 tr(P dA W)`` used by the
tuning.

An unstable (or marginally stable) closed loop never returns to the ordered
course: its cost is infinite, reported with ``stable = False`` and a message
naming the offending poles.

With an ideal gear the PD's rudder jumps to Kp E at t = 0+ (delta is an
output of the state, not a state); the integrand is still a quadratic form of
x, so J stays finite, as the closed form of the first-order loop shows.

Sources: the theory page 'The PD autopilot and its optimal tuning' (docs/theory/autopilot.md); the
Lyapunov form of quadratic integrals is
standard (e.g. K. J. Astrom, Introduction to Stochastic Control Theory (1970),
or any LQ text).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .._checks import real_array, real_scalar
from .controller import FilterRatio, PDAutopilot
from .loop import LoopFamily, as_linear_plant, closed_loop

DEFAULT_STEP = math.radians(10.0)
"""Default course change for the cost and the tuning: 10 deg, in rad."""

DEFAULT_WEIGHT = 0.1
"""Default rudder weight lambda (dimensionless)."""


def check_weight_step(weight: object, step: object) -> tuple[float, float]:
    """Validate the rudder weight (>= 0) and the course change (non-zero, abs(step) <= pi)."""
    w = real_scalar("weight", weight, nonnegative=True)
    e = real_scalar("step", step)
    if e == 0.0 or abs(e) > math.pi:
        raise ValueError(f"step must be a non-zero course change in rad with |step| <= pi, got {step!r}")
    return w, e


@dataclass(frozen=True)
class CostResult:
    """J of one course change and its parts.

    Parameters
    ----------
    total : float
        J = error_integral + weight * rudder_integral, rad^2 s (inf if unstable).
    error_integral : float
        int e^2 dt, rad^2 s.
    rudder_integral : float
        int delta^2 dt, rad^2 s.
    weight : float
        lambda.
    step : float
        Course change E, rad.
    stable : bool
        Whether the closed loop is asymptotically stable (otherwise the cost is infinite).
    poles : ndarray
        Closed-loop poles, 1/s (complex).
    message : str
        "" when stable, otherwise why the cost is infinite.
    """

    total: float
    error_integral: float
    rudder_integral: float
    weight: float
    step: float
    stable: bool
    poles: NDArray[np.complex128]
    message: str


def _poles_message(poles: NDArray) -> str:
    bad = poles[poles.real >= 0.0]
    listed = ", ".join(f"{p.real:.4g}{p.imag:+.4g}j" for p in bad)
    return f"closed loop unstable (poles with Re >= 0: {listed}): the course error never vanishes, J = inf"


def _balanced_gramian(a: NDArray[np.float64], x0: NDArray[np.float64]) -> NDArray[np.float64]:
    """W with A W + W A^T + x0 x0^T = 0, one loop (scipy's Bartels-Stewart solver, balanced).

    The loop's states differ in scale by orders of magnitude (an integral of
    the error in rad s beside rates in rad/s), which costs Bartels-Stewart up
    to 1e-7 relative accuracy (found against a 40-digit solution); a diagonal
    similarity S from scipy.linalg.matrix_balance first, A_b = S^-1 A S,
    restores 1e-14: W = S W_b S with W_b solving the balanced equation.
    """
    _, (scale, _) = scipy.linalg.matrix_balance(a, permute=False, separate=True)
    a_b = a * scale[np.newaxis, :] / scale[:, np.newaxis]
    x0_b = x0 / scale
    w_b = scipy.linalg.solve_continuous_lyapunov(a_b, -np.outer(x0_b, x0_b))
    return w_b * scale[:, np.newaxis] * scale[np.newaxis, :]


_RESIDUAL_TOLERANCE = 1e-12
"""Largest normwise backward error accepted from the fast Kronecker solve (LoopCost.cost_result)."""


def cost(
    model: object,
    controller: PDAutopilot,
    weight: float = DEFAULT_WEIGHT,
    step: float = DEFAULT_STEP,
) -> CostResult:
    """J = int (e^2 + lambda delta^2) dt of a step course change, exact by a Lyapunov equation.

    Parameters
    ----------
    model : NomotoFirstOrder, NomotoSecondOrder or plant.Ship
        The ship; a bare Nomoto model has an ideal gear, a Ship brings its
        gear's lag (its limits are ignored: the loop is linear).
    controller : PDAutopilot
        A single controller (scalar parameters); for many, see :func:`cost_map`.
    weight : float, optional
        lambda, dimensionless (>= 0). Default 0.1.
    step : float, optional
        Course change E, rad (non-zero). Default 10 deg. J scales as E^2.

    Returns
    -------
    CostResult
        ``stable = False`` and infinite J for an unstable closed loop.
    """
    weight, step = check_weight_step(weight, step)
    if not isinstance(controller, PDAutopilot):
        raise TypeError(f"controller must be a PDAutopilot, got {type(controller).__name__}")
    if controller.shape != ():
        raise ValueError(f"cost() takes one controller, got parameter shape {controller.shape}: "
                         "use cost_map() for many")
    loop = closed_loop(model, controller)
    poles = np.linalg.eigvals(loop.a)
    if not np.all(poles.real < 0.0):
        return CostResult(math.inf, math.inf, math.inf, weight, step, False, poles, _poles_message(poles))
    w = _balanced_gramian(loop.a, loop.x0) * step**2
    je = float(w[0, 0])
    jd = float(loop.rudder @ w @ loop.rudder)
    return CostResult(je + weight * jd, je, jd, weight, step, True, poles, "")


class LoopCost:
    """J of one plant as a function of (Kp, Td), with its exact gradient and Hessian: the tuning's objective.

    Everything that does not depend on the gains is precomputed
    (autopilot.control.loop.LoopFamily, the reduced Kronecker scatter, a balancing
    similarity, the constant weight Q of a lagging gear). In the reduced
    (symmetric) Kronecker form the Lyapunov equation of the module docstring
    is ``M(A) w + b0 = 0`` on w = vech(W), with M linear in its argument, and
    ``J = q . w``. The sensitivities ``W_a`` solve the same operator:
    ``M(A) w_a + M(A_a) w = 0`` and ``M(A) w_ab + M(A_a) w_b + M(A_b) w_a + M(A_ab) w = 0``;
    with the adjoint ``y = -M(A)^-T q`` (the vech form of P above)::

        J_a  = q_a . w + y . M(A_a) w
        J_ab = q_ab . w + q_a . w_b + q_b . w_a + y . (M(A_a) w_b + M(A_b) w_a + M(A_ab) w)

    so one evaluation builds M(A), M(A_a), M(A_ab) in one matrix product and
    inverts one small matrix (10 x 10 for four states, at most 21 x 21): far
    cheaper, for these loops, than a scipy Bartels-Stewart call per equation.
    The solve works in balanced coordinates (see ``__init__``); the J that
    tune() reports (:meth:`cost_result`) is checked by its residual and falls
    back on cost()'s scipy solve when that is not at round-off.

    The last evaluation is kept: asking again at the same point (the
    optimiser's start check and final point, :meth:`cost_result`) costs
    nothing, and ``evaluations`` counts only real ones.

    Parameters
    ----------
    model : LinearPlant (or anything as_linear_plant accepts)
    weight, step : float
        lambda and the course change E, rad (assumed validated).
    derivative_filter, integral_time : optional
        As for PDAutopilot, fixed.
    """

    def __init__(self, model: object, weight: float, step: float, derivative_filter: object = None,
                 integral_time: object = None) -> None:
        fam = self.family = LoopFamily(as_linear_plant(model), derivative_filter, integral_time)
        self.weight = weight
        self.step = step
        n = fam.n
        scatter, self._sym, self._upper = _lyapunov_scatter(n)
        self._m = self._upper.size
        iu, ju, pairs = _vech_pairs(n)
        self._iu, self._ju = iu, ju
        # The states differ in scale by orders of magnitude (an integral of the error in rad s
        # beside rates in rad/s), which costs the unbalanced solve digits (up to 1e-12 relative
        # against a 40-digit solution): every solve is done on W_s = S^-1 W S^-1 of the balanced
        # loop A_s = S^-1 A S, S = diag(s) from scipy.linalg.matrix_balance of A(Kp=1, Td=1) (the
        # scales are the states' units, set by the plant, not by the gains). The similarity is
        # folded into the constants: vec(A_s) = vec(A) s_j / s_i, and vech(W) = vech(W_s) s_i s_j.
        _, (scale, _) = scipy.linalg.matrix_balance(fam.point(1.0, 1.0)[0], permute=False, separate=True)
        self._ratio = scale[np.newaxis, :] / scale[:, np.newaxis]
        self._outer_scale = np.outer(scale, scale)
        self._scatter = self._ratio.reshape(-1, 1) * scatter
        self._sv = sv = scale[iu] * scale[ju]
        # J = sum_ij Q_ij W_ij over the upper triangle (off-diagonal entries twice), in W_s.
        self._mult = pairs * sv
        self._e00v = np.zeros(self._m)
        self._e00v[0] = sv[0]
        self._x0x0 = np.outer(fam.x0, fam.x0) * step**2
        self._b0 = -self._x0x0[iu, ju] / sv
        self._x0x0_s = self._x0x0 / self._outer_scale
        self._x0x0_s_max = float(np.max(np.abs(self._x0x0_s)))
        # With a lagging gear the rudder is a state: Q = e_e e_e^T + lambda e_d e_d^T is constant.
        self._ideal = not fam.gear_lag
        if not self._ideal:
            self._c = fam.e_delta
            self._q = weight * np.outer(self._c, self._c)
            self._q[0, 0] += 1.0
            self._qv = self._mult * self._q[self._iu, self._ju]
        self._last: tuple | None = None
        self.evaluations = 0

    def __call__(self, kp: float, td: float, hessian: bool = False
                 ) -> tuple[float, NDArray[np.float64], NDArray[np.float64] | None]:
        """(J, dJ/d(Kp, Td), d2J/d(Kp, Td)^2 or None); (inf, nan, nan) for an unstable loop."""
        last = self._last
        if last is None or last[0] != kp or last[1] != td or (hessian and not last[2]):
            self.evaluations += 1
            out, state = self._evaluate(kp, td, hessian)
            last = self._last = (kp, td, hessian or out[2] is not None, out, state)
        j, g, h = last[3]
        return j, g.copy(), (h.copy() if hessian else None)

    def cost_result(self, kp: float, td: float) -> CostResult:
        """The :class:`CostResult` at (kp, td), from the evaluation's W (free at the last point evaluated).

        The fast (balanced Kronecker) solution is accepted only if its residual
        in the balanced coordinates, ``R_s = A_s W_s + W_s A_s^T + x0_s x0_s^T``,
        is at round-off against the sizes of the terms (a normwise backward
        error below 1e-12, which scipy's Bartels-Stewart solver also only
        guarantees); otherwise W comes from the balanced Bartels-Stewart solve
        of :func:`cost`.
        """
        self(kp, td)
        a, w_s, poles, c = self._last[4]
        lam, e = self.weight, self.step
        if w_s is None:
            return CostResult(math.inf, math.inf, math.inf, lam, e, False, poles, _poles_message(poles))
        a_s = a * self._ratio
        resid = a_s @ w_s + w_s @ a_s.T + self._x0x0_s
        size = 2.0 * np.max(np.sum(np.abs(a_s), axis=1)) * np.max(np.abs(w_s)) + self._x0x0_s_max
        if np.max(np.abs(resid)) <= _RESIDUAL_TOLERANCE * size:
            w = w_s * self._outer_scale
        else:
            w = _balanced_gramian(a, self.family.x0) * e**2
        je = float(w[0, 0])
        jd = float(c @ w @ c)
        return CostResult(je + lam * jd, je, jd, lam, e, True, poles, "")

    def _evaluate(self, kp: float, td: float, hessian: bool) -> tuple[tuple, tuple]:
        # Direct sensitivities in vech space, one operator: with M(X) the reduced Kronecker operator
        # (linear in X), M(A) w = b0, J = q . w; the adjoint y = -M(A)^-T q turns every
        # sensitivity solve into a dot product: dJ = q_a . w + y . (M(A_a) w), and
        # J_ab = q_ab . w + q_a . w_b + q_b . w_a + y . (M(A_a) w_b + M(A_b) w_a + M(A_ab) w)
        # with w_a = -M(A)^-1 M(A_a) w. One 10 x 10 inverse (n = 4) serves all right-hand sides.
        fam, lam, m = self.family, self.weight, self._m
        a, f, da, d2a, dc, d2c = fam.point(kp, td)
        poles = np.linalg.eigvals(a)
        if not (poles.real < 0.0).all():
            return (math.inf, np.full(2, np.nan), np.full((2, 2), np.nan)), (a, None, poles, None)
        iu, ju, mult = self._iu, self._ju, self._mult
        if self._ideal:
            c = f
            qv = self._e00v + lam * mult * c[iu] * c[ju]
            qa = lam * mult * (dc[:, iu] * c[ju] + c[iu] * dc[:, ju])  # (2, m)
        else:
            c, qv = self._c, self._qv
        mats = np.concatenate([a.reshape(1, -1), da.reshape(2, -1), d2a.reshape(4, -1)]) @ self._scatter
        mats = mats.reshape(7, m, m)  # M(A), M(A_a), M(A_ab)
        minv = np.linalg.inv(mats[0])
        wv = minv @ self._b0
        y = -(qv @ minv)
        j = float(qv @ wv)
        mw = mats[1:3] @ wv  # (2, m): vech(A_a W + W A_a^T)
        grad = mw @ y
        if self._ideal:
            grad += qa @ wv
        state = (a, wv[self._sym], poles, c)  # W_s, the balanced Gramian
        if not hessian:
            return (j, grad, None), state
        wa = -(mw @ minv.T)  # (2, m): w_a
        t = (y @ mats[1:3]) @ wa.T  # t[a, b] = y . M(A_a) w_b
        hess = t + t.T + ((mats[3:] @ wv) @ y).reshape(2, 2)
        if self._ideal:
            qab = lam * mult * (
                d2c[:, :, iu] * c[ju] + c[iu] * d2c[:, :, ju]
                + dc[:, np.newaxis, iu] * dc[np.newaxis, :, ju]
                + dc[np.newaxis, :, iu] * dc[:, np.newaxis, ju]
            )
            qw = qa @ wa.T
            hess += qab @ wv + qw + qw.T
        return (j, grad, 0.5 * (hess + hess.T)), state


@functools.lru_cache(maxsize=8)
def _vech_pairs(n: int) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64]]:
    """Row and column indices of the upper triangle, and how often each entry occurs (1 or 2)."""
    iu, ju = np.triu_indices(n)
    return iu, ju, np.where(iu == ju, 1.0, 2.0)


@functools.lru_cache(maxsize=8)
def _lyapunov_scatter(n: int) -> tuple[NDArray[np.float64], NDArray[np.intp], NDArray[np.intp]]:
    """0/1 matrix S with vec(A) @ S = the reduced Lyapunov operator on vech(X), and vech indices.

    Rows (i, j), i <= j, of ``A X + X A^T`` are ``sum_k A_ik X_kj + sum_l A_jl X_il``; X is
    symmetric, so only its n (n + 1) / 2 entries X_kl, k <= l, are unknowns.
    """
    iu, ju = np.triu_indices(n)
    m = iu.size
    sym = np.empty((n, n), dtype=np.intp)
    sym[iu, ju] = np.arange(m)
    sym[ju, iu] = np.arange(m)
    s = np.zeros((n * n, m * m))
    for r, (i, j) in enumerate(zip(iu, ju, strict=True)):
        for k in range(n):
            s[i * n + k, r * m + sym[k, j]] += 1.0
            s[j * n + k, r * m + sym[i, k]] += 1.0
    return s, sym, np.ravel_multi_index((iu, ju), (n, n))


def batched_lyapunov(a: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Solve ``A X + X A^T + Q = 0`` (Q symmetric) for a stack of small systems at once.

    scipy.linalg.solve_continuous_lyapunov (and control.lyap, which calls it
    or slycot) solve one equation per call; for a cost map of 10,000 loops of
    2 to 6 states the Python overhead of 10,000 calls dominates. In vectorised
    form the equation is linear in the n (n + 1) / 2 distinct entries of the
    symmetric X (the Kronecker-sum form ``(A (x) I + I (x) A) vec(X) = -vec(Q)``
    reduced by symmetry): at most a 21 x 21 system per loop here, all built
    by one matrix product and solved by one batched numpy.linalg.solve (LAPACK
    gesv on the stack). Fine for small n only (the system grows as n^4 / 4),
    which is the case of every steering loop.

    Parameters
    ----------
    a : ndarray, shape (..., n, n)
        State matrices, stable (no two eigenvalues summing to zero).
    q : ndarray, shape (..., n, n) or (n, n)
        Symmetric right-hand sides.

    Returns
    -------
    ndarray, shape (..., n, n)
        The symmetric solutions X (for J: the integral of x x^T over time, in the state's unit
        squared times s).
    """
    n = a.shape[-1]
    batch = a.shape[:-2]
    s, sym, upper = _lyapunov_scatter(n)
    m = upper.size
    op = (a.reshape(-1, n * n) @ s).reshape(*batch, m, m)
    rhs = -np.broadcast_to(q, a.shape).reshape(*batch, n * n)[..., upper]
    vech = np.linalg.solve(op, rhs[..., np.newaxis])[..., 0]
    return vech[..., sym]


@dataclass(frozen=True)
class CostMap:
    """J over a grid of gains and derivative times.

    ``total[i, j]`` belongs to ``gains[i]`` and ``derivative_times[j]``, so
    ``matplotlib.pyplot.contour(derivative_times, gains, total)`` draws it.
    Unstable points have ``stable[i, j] = False`` and infinite cost.

    Parameters
    ----------
    gains : ndarray, shape (m,)
        Kp values.
    derivative_times : ndarray, shape (k,)
        Td values, s.
    total, error_integral, rudder_integral : ndarray, shape (m, k)
        J and its parts, rad^2 s.
    stable : ndarray of bool, shape (m, k)
        Whether each closed loop is asymptotically stable.
    weight, step : float
        lambda and the course change E, rad.
    """

    gains: NDArray[np.float64]
    derivative_times: NDArray[np.float64]
    total: NDArray[np.float64]
    error_integral: NDArray[np.float64]
    rudder_integral: NDArray[np.float64]
    stable: NDArray[np.bool_]
    weight: float
    step: float

    def minimum(self) -> tuple[float, float, float]:
        """(Kp, Td, J) of the lowest grid point.

        Raises
        ------
        ValueError
            If no grid point is stable.
        """
        if not np.any(self.stable):
            raise ValueError("no stable point in the cost map: every gain pair leaves the loop unstable")
        i, j = np.unravel_index(int(np.argmin(self.total)), self.total.shape)
        return float(self.gains[i]), float(self.derivative_times[j]), float(self.total[i, j])


def cost_map(
    model: object,
    gains: ArrayLike,
    derivative_times: ArrayLike,
    weight: float = DEFAULT_WEIGHT,
    step: float = DEFAULT_STEP,
    derivative_filter: float | FilterRatio | None = None,
    integral_time: float | None = None,
) -> CostMap:
    """J over the grid ``gains x derivative_times`` in one vectorised call.

    All m k closed loops are built at once (batched matrices), their
    stability checked by one batched eigenvalue call and their Lyapunov
    equations solved by one batched linear solve (:func:`batched_lyapunov`).

    Parameters
    ----------
    model : NomotoFirstOrder, NomotoSecondOrder or plant.Ship
        The ship (a bare Nomoto model has an ideal gear).
    gains : array_like, shape (m,)
        Kp values (> 0, finite).
    derivative_times : array_like, shape (k,)
        Td values, s (>= 0, finite).
    weight : float, optional
        lambda (>= 0). Default 0.1.
    step : float, optional
        Course change, rad (non-zero). Default 10 deg.
    derivative_filter, integral_time : optional
        As for :class:`PDAutopilot`, the same for every grid point.

    Returns
    -------
    CostMap
        J and its parts over the grid (rad^2 s; inf where the loop is unstable), shape (m, k).
    """
    weight, step = check_weight_step(weight, step)
    kp = real_array("gains", gains, positive=True, ndim=1)
    td = real_array("derivative_times", derivative_times, nonnegative=True, ndim=1)
    if kp.size == 0 or td.size == 0:
        raise ValueError(f"gains and derivative_times must not be empty, got sizes {kp.size}, {td.size}")
    lp = as_linear_plant(model)
    ctrl = PDAutopilot(kp[:, np.newaxis], td[np.newaxis, :], derivative_filter=derivative_filter,
                       integral_time=integral_time)
    loop = closed_loop(lp, ctrl)
    a = np.broadcast_to(loop.a, (kp.size, td.size, loop.n_states, loop.n_states))
    stable = np.all(np.linalg.eigvals(a).real < 0.0, axis=-1)
    # Unstable loops get a harmless stand-in (-I) so the batched solve never meets a singular system.
    a_safe = np.where(stable[..., np.newaxis, np.newaxis], a, -np.eye(loop.n_states))
    w = batched_lyapunov(a_safe, np.outer(loop.x0, loop.x0)) * step**2
    rudder = np.broadcast_to(loop.rudder, (kp.size, td.size, loop.n_states))
    je = np.where(stable, w[..., 0, 0], np.inf)
    jd = np.where(stable, np.einsum("...i,...ij,...j->...", rudder, w, rudder), np.inf)
    return CostMap(kp, td, je + weight * jd, je, jd, stable, weight, step)
