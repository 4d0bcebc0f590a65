"""Optimal tuning of the PD autopilot: minimise J over gain and derivative time.

Choose Kp and Td to minimise (the theory page 'The PD autopilot and its optimal tuning',
docs/theory/autopilot.md)
``J = int (e^2 + lambda delta^2) dt`` for a course change. ``tune`` dispatches
on a method name; every method returns a :class:`TuningResult`.

``method="analytic"`` (this module) uses the exact Lyapunov cost with its
exact gradient and Hessian (autopilot/control/cost.py, LoopCost) on the linear loop
(Nomoto + gear lag):

1. Start from the closed-form optimum of the first-order equivalent loop
   (K, T = T1 + T2 - T3 + Tg): for first-order Nomoto with an ideal gear the
   PD law is full state feedback, so the optimum is the LQ regulator of
   ``e' = r, r' = -(n1/T) r + (K/T) delta`` with weights (1, lambda), whose
   Riccati equation solves in closed form::

       Kp = 1 / sqrt(lambda),   Td = (-c + sqrt(c^2 + 2 b Kp)) / (b Kp),   b = K/T, c = n1/T

   (Kp = 1/sqrt(lambda) whatever K and T). If that start leaves
   the loop unstable (directionally unstable ships, long gear lags), a
   coarse and then a fine log-spaced cost map over the bounds (one batched
   call each) supply the best stable grid point; if none is stable, a
   TuningError says that no stabilising gains exist in the bounds.
2. Minimise by projected Newton's method in log(Kp), log(Td) within the
   bounds (positive, scale-free), saddle-free where J is not convex, with an
   Armijo line search that rejects unstable trial points (infinite cost).
   Each iteration costs one LoopCost evaluation (one small inverse of the
   reduced Kronecker operator serves J, its gradient and Hessian); a handful
   of iterations reach round-off. If Newton fails,
   scipy's SLSQP (exact gradient) takes over and Newton finishes.
3. Check convergence: stable, the relative gradient below 1e-9 at the
   interior coordinates, and of the right sign at a bound (the optimum lies
   outside the bounds then: ``at_bound`` says which and the message says so).
   Anything else is a TuningError.

The figures of the result (margins, Mr, step response) are computed when
first asked for (``TuningResult.analysis``), so that tune() stays fast inside
studies and other optimisers.

Other methods (``method="simulation"`` on the nonlinear co-simulation, added
by the studies) register with :func:`autopilot.register_method`; an unknown method is
a ValueError.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.optimize
from numpy.typing import NDArray

from plant.characteristic import linear_range
from plant.gear import DEFAULT_RUDDER_LIMIT
from plant.nomoto import NomotoFirstOrder

from .._checks import real_scalar
from .analysis import LoopAnalysis, StepFigures, analyse
from .controller import FilterRatio, HoldsPD, PDAutopilot
from .cost import (
    DEFAULT_STEP,
    DEFAULT_WEIGHT,
    CostResult,
    LoopCost,
    check_weight_step,
    cost_map,
)
from .loop import LinearPlant, as_linear_plant

Bounds = tuple[tuple[float, float], tuple[float, float]]

DEFAULT_BOUNDS: Bounds = ((1e-3, 1e3), (1e-2, 1e4))
"""Default search box ((Kp_min, Kp_max), (Td_min, Td_max)): Kp dimensionless, Td in s."""

GRADIENT_TOLERANCE = 1e-9
"""Largest |dJ/dlog(theta)| / J accepted at an interior optimum."""

_COARSE_GRID = 24
_FINE_GRID = 200


class TuningError(RuntimeError):
    """The tuning failed: no stabilising gains in the bounds, or the optimiser did not converge."""


@dataclass(frozen=True)
class TuningResult(HoldsPD):
    """The tuned autopilot and the figures to judge it.

    Parameters
    ----------
    method : str
        The tuning method ("analytic", ...).
    plant : LinearPlant
        The ship's linear part (Nomoto model and gear) the tuning used.
    controller : PDAutopilot
        The tuned controller (its rudder_limit is the ship's gear limit, or
        35 deg for a bare Nomoto model).
    cost : CostResult
        J at the optimum and its parts.
    start : tuple of float
        (Kp, Td) the optimiser started from.
    gradient : ndarray, shape (2,)
        Relative gradient (dJ/dlog Kp, dJ/dlog Td) / J at the optimum.
    at_bound : tuple of bool
        Whether Kp and Td ended on a bound of the search box.
    bounds : tuple
        The search box.
    evaluations : int
        Number of cost evaluations (analytic: cost + gradient) of the optimiser.
    message : str
        How the search ended.
    """

    method: str
    plant: LinearPlant
    controller: PDAutopilot
    cost: CostResult
    start: tuple[float, float]
    gradient: NDArray[np.float64]
    at_bound: tuple[bool, bool]
    bounds: Bounds
    evaluations: int
    message: str

    @functools.cached_property
    def analysis(self) -> LoopAnalysis:
        """Closed-loop poles and damping, margins, Mr and step figures (:func:`autopilot.analyse`).

        Computed on first access (a few ms of python-control and a step
        response), so that tune() itself, used inside studies and optimisers,
        stays fast.
        """
        return analyse(self.plant, self.controller, self.cost.step)

    @property
    def step_response(self) -> StepFigures | None:
        """The step-response figures (see :class:`StepFigures`)."""
        return self.analysis.step_response

    @property
    def beyond_linear_range(self) -> bool:
        """True when the course change's peak rudder passes the rudder angle up to which the ship's linear
        gain is within 10 % of its nonlinear characteristic's (plant.linear_range): the linear loop's
        figures are then optimistic, and the simulated tuning on the nonlinear ship is the one to trust."""
        s = self.step_response
        return s is not None and s.peak_rudder > linear_range(self.plant.steering)[1]

    def summary(self) -> str:
        """A short table for people (angles in degrees)."""
        a, s, c = self.analysis, self.analysis.step_response, self.cost
        name = self.plant.name or type(self.plant.steering).__name__
        lines = [
            f"PD autopilot tuned for {name} ({self.method}, lambda = {c.weight:g}, "
            f"step = {math.degrees(c.step):g} deg)",
            f"  Kp = {self.gain:.6g}   Td = {self.derivative_time:.6g} s",
            f"  J = {c.total:.6g} rad^2 s   (int e^2 = {c.error_integral:.6g}, "
            f"int delta^2 = {c.rudder_integral:.6g})",
            f"  poles: {', '.join(f'{p.real:.4g}{p.imag:+.4g}j' for p in a.poles)}",
            f"  min damping {a.min_damping:.3f}   Mr = {a.resonance_peak:.4g}   "
            f"GM = {a.gain_margin:.4g}   PM = {a.phase_margin_deg:.1f} deg",
        ]
        if s is not None:
            lines.append(
                f"  overshoot {100 * s.overshoot:.2f} %   rise {s.rise_time:.1f} s   settling "
                f"{s.settling_time:.1f} s   peak rudder {math.degrees(s.peak_rudder):.2f} deg"
            )
            hits = (("angle", s.saturates_rudder), ("rate", s.saturates_rate))
            limits = [name for name, hit in hits if hit]
            if limits:
                lines.append(f"  the step would reach the gear's {' and '.join(limits)} limit "
                             "(the linear figures are then optimistic)")
        if any(self.at_bound):
            lines.append(f"  note: {self.message}")
        if self.plant.linearised:
            lines.append("  note: steering characteristic linearised about straight running (its nonlinear "
                         "terms left out)")
        if self.beyond_linear_range:
            bound = math.degrees(linear_range(self.plant.steering)[1])
            lines.append(f"  warning: the step's peak rudder passes the {bound:.2g} deg up to which the "
                         "linear gain is within 10 % of the ship's; tune by simulation "
                         "(method=\"simulation\") on the nonlinear ship")
        return "\n".join(lines)


Tuner = Callable[..., TuningResult]
_METHODS: dict[str, Tuner] = {}


def register_method(name: str, tuner: Tuner) -> None:
    """Make ``tune(..., method=name)`` call ``tuner(model, weight, step, bounds, **options)``.

    Parameters
    ----------
    name : str
        Method name.
    tuner : callable
        ``tuner(model, weight, step, bounds, **options) -> TuningResult``;
        arguments arrive validated (weight >= 0, step non-zero, bounds checked).
    """
    if not isinstance(name, str) or not name:
        raise TypeError(f"name must be a non-empty str, got {name!r}")
    if not callable(tuner):
        raise TypeError(f"tuner must be callable, got {tuner!r}")
    _METHODS[name] = tuner


def methods() -> tuple[str, ...]:
    """Names of the registered tuning methods.

    Returns
    -------
    tuple of str
        The names ``tune(method=...)`` accepts, e.g. ("analytic", "simulation").
    """
    return tuple(_METHODS)


def check_bounds(bounds: object) -> Bounds:
    """Validate ((Kp_min, Kp_max), (Td_min, Td_max)): finite, 0 < min < max."""
    try:
        (k0, k1), (t0, t1) = bounds  # type: ignore[misc]
    except (TypeError, ValueError) as exc:
        raise TypeError(f"bounds must be ((Kp_min, Kp_max), (Td_min, Td_max)), got {bounds!r}") from exc
    out = []
    for label, lo, hi in (("gain", k0, k1), ("derivative_time", t0, t1)):
        lo = real_scalar(f"bounds on {label} (lower)", lo, positive=True)
        hi = real_scalar(f"bounds on {label} (upper)", hi, positive=True)
        if not lo < hi:
            raise ValueError(f"bounds on {label} must have lower < upper, got ({lo!r}, {hi!r})")
        out.append((lo, hi))
    return (out[0], out[1])


def tune(
    model: object,
    weight: float = DEFAULT_WEIGHT,
    step: float = DEFAULT_STEP,
    method: str = "analytic",
    bounds: Bounds = DEFAULT_BOUNDS,
    **options: object,
) -> TuningResult:
    """Optimal gain and derivative time of the PD autopilot for ``model``, by a registered method.

    The calm-water layer of autopilot.tune: it knows the analytic method and the methods registered
    with :func:`register_method` ("simulation" registers itself when autopilot.simulation is
    imported). autopilot.tune documents the parameters and every method's options.

    Parameters
    ----------
    model, weight, step, method, bounds, **options
        As for autopilot.tune.

    Returns
    -------
    TuningResult
        The optimal controller (Kp, Td s), J and its parts (rad^2 s), and the loop's figures.

    Raises
    ------
    ValueError
        Unknown method, or bad weight, step or bounds, or a python-control system not of Nomoto's form.
    TypeError
        A model of the wrong kind.
    TuningError
        No stabilising gains within the bounds, or no convergence.
    """
    if not isinstance(method, str) or method not in _METHODS:
        raise ValueError(f"method must be one of {sorted(_METHODS)}, got {method!r}")
    weight, step = check_weight_step(weight, step)
    bounds = check_bounds(bounds)
    return _METHODS[method](model, weight, step, bounds, **options)


def first_order_optimum(steering: NomotoFirstOrder, weight: float) -> tuple[float, float]:
    """Closed-form optimal (Kp, Td) for a linear first-order Nomoto model with an ideal gear.

    The LQ regulator's Riccati solution (module docstring); for weight = 0 the
    optimum is Kp -> inf, so weight must be > 0 here.

    Parameters
    ----------
    steering : NomotoFirstOrder
        The linear first-order model (K 1/s, T s, n1).
    weight : float
        The rudder weight lambda (> 0, dimensionless).

    Returns
    -------
    tuple of two floats
        Kp = 1 / sqrt(lambda) (rad of rudder per rad of course error) and Td, s.

    Raises
    ------
    ValueError
        If weight <= 0, or K / T <= 0 (no positive PD gain stabilises the model).
    """
    weight = real_scalar("weight", weight, positive=True)
    kp = 1.0 / math.sqrt(weight)
    td = _first_order_td(steering.K / steering.T, steering.n1 / steering.T, kp)
    if not math.isfinite(td):
        raise ValueError(f"K / T must be > 0 for a stabilising PD, got K={steering.K!r}, T={steering.T!r}")
    return kp, td


def _first_order_td(b: float, c: float, kp: float) -> float:
    if b <= 0.0:
        return math.nan
    return (-c + math.sqrt(c * c + 2.0 * b * kp)) / (b * kp)


def _equivalent_start(lp: LinearPlant, weight: float, bounds: Bounds) -> tuple[float, float]:
    """Closed-form start of the first-order equivalent (K, T1 + T2 - T3 + Tg), clipped to the bounds."""
    st = lp.steering
    if isinstance(st, NomotoFirstOrder):
        k, t, n1 = st.K, st.T, st.n1
    else:
        k, t, n1 = st.K, st.equivalent_time_constant, 1.0
    t = t + lp.gear.time_constant
    (k0, k1), (t0, t1) = bounds
    kp = 1.0 / math.sqrt(weight) if weight > 0 else k1
    kp = min(max(kp, k0), k1)
    td = _first_order_td(k / t, n1 / t, kp) if t != 0 else math.nan
    td = min(max(td, t0), t1) if math.isfinite(td) else math.sqrt(t0 * t1)
    return kp, td


def _grid_start(lp: LinearPlant, weight: float, step: float, bounds: Bounds, n: int,
                ctrl_kwargs: dict) -> tuple[float, float, float] | None:
    (k0, k1), (t0, t1) = bounds
    cmap = cost_map(lp, np.geomspace(k0, k1, n), np.geomspace(t0, t1, n), weight, step, **ctrl_kwargs)
    if not np.any(cmap.stable):
        return None
    return cmap.minimum()


def _newton(objective: LoopCost, u: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64],
            max_iter: int = 100) -> tuple[NDArray[np.float64], bool, str]:
    """Projected Newton's method in u = log(Kp, Td) with the exact gradient and Hessian.

    Coordinates on a bound whose gradient pushes outwards are held there;
    the Newton step on the others is made a descent step (absolute values of
    the Hessian's eigenvalues), capped at a factor e per iteration, and
    backtracked (Armijo) so that every accepted point is stable and lowers J.
    Converged when the Hessian is positive definite and the Newton step is
    below 1e-10 in log units (the parameters known to 1e-10 relative), or the
    gradient is at round-off. Returns (u, converged, message).

    The problem is two-dimensional, so the step is worked out on Python
    floats (a positive definite 2 x 2 Hessian solved by Cramer's rule, where
    |eigenvalues| change nothing); numpy's eigh only for an indefinite one.
    """

    def evaluate(v: NDArray) -> tuple[float, list[float], list[list[float]]]:
        th = np.exp(v)
        j, g, h = objective(th[0], th[1], hessian=True)
        if not math.isfinite(j):
            return j, [], []
        t0, t1 = float(th[0]), float(th[1])
        g0, g1 = t0 * float(g[0]), t1 * float(g[1])
        h01 = t0 * t1 * float(h[0, 1])
        return j, [g0, g1], [[t0 * t0 * float(h[0, 0]) + g0, h01], [h01, t1 * t1 * float(h[1, 1]) + g1]]

    j, g, h = evaluate(u)
    if not math.isfinite(j):
        return u, False, "start point unstable"
    lo_l, hi_l = [float(x) for x in lo], [float(x) for x in hi]
    width = [b - a for a, b in zip(lo_l, hi_l, strict=True)]
    for it in range(max_iter):
        uu = [float(x) for x in u]
        idx = [
            k for k in range(2)
            if not ((uu[k] - lo_l[k] <= 1e-12 * width[k] and g[k] > 0)
                    or (hi_l[k] - uu[k] <= 1e-12 * width[k] and g[k] < 0))
        ]
        if all(abs(g[k]) <= 1e-15 * j for k in idx):  # round-off level
            return u, True, f"Newton converged in {it} iterations"
        d = [0.0, 0.0]
        if len(idx) == 2:
            a, b, c = h[0][0], h[0][1], h[1][1]
            mean, rad = 0.5 * (a + c), math.hypot(0.5 * (a - c), b)
            big = mean + rad if mean >= 0.0 else mean - rad  # the eigenvalue of largest modulus
            det = a * c - b * b
            small = det / big if big != 0.0 else 0.0  # the other, without cancellation
            lam = (min(big, small), max(big, small))
        else:
            k = idx[0]
            lam = (h[k][k],)
        # Saddle-free Newton (Dauphin et al. 2014): |eigenvalues|, so that a direction of negative
        # or nil curvature (J can be very flat in Td when the rudder acts weakly) still gets a long
        # descent step rather than a crawl.
        floor = 1e-14 * max(max(abs(x) for x in lam), j)
        definite = all(x > floor for x in lam)
        if len(idx) == 1:
            d[idx[0]] = -g[idx[0]] / max(abs(lam[0]), floor)
        elif definite:  # H^-1 g: |eigenvalues| are the eigenvalues
            d = [-(c * g[0] - b * g[1]) / det, -(a * g[1] - b * g[0]) / det]
        else:
            ev, vec = np.linalg.eigh(np.array(h))
            d = [float(x) for x in -vec @ ((vec.T @ np.array(g)) / np.maximum(np.abs(ev), floor))]
        norm = max(abs(d[0]), abs(d[1]))
        if definite and norm <= 1e-10:
            return u, True, f"Newton converged in {it} iterations"
        if norm > 1.0:
            d = [d[0] / norm, d[1] / norm]
        alpha, slope = 1.0, g[0] * d[0] + g[1] * d[1]
        for _ in range(40):
            trial = np.array([min(max(uu[k] + alpha * d[k], lo_l[k]), hi_l[k]) for k in range(2)])
            jt, gt, ht = evaluate(trial)
            if math.isfinite(jt) and jt <= j + 1e-4 * alpha * slope + 1e-15 * j:
                break
            alpha *= 0.5
        else:
            return u, False, "Newton line search failed"
        u, j, g, h = trial, jt, gt, ht
    return u, False, f"Newton did not converge in {max_iter} iterations"


def _tune_analytic(
    model: object,
    weight: float,
    step: float,
    bounds: Bounds,
    derivative_filter: float | FilterRatio | None = None,
    integral_time: float | None = None,
    start: tuple[float, float] | None = None,
) -> TuningResult:
    lp = as_linear_plant(model)
    ctrl_kwargs = {"derivative_filter": derivative_filter, "integral_time": integral_time}
    probe = PDAutopilot(1.0, 1.0, **ctrl_kwargs)  # validates the fixed settings before any work
    if probe.shape != ():
        raise ValueError(
            f"derivative_filter and integral_time must be scalars for tune(), got shape {probe.shape}"
        )
    objective = LoopCost(lp, weight, step, derivative_filter, integral_time)

    if start is None:
        kp0, td0 = _equivalent_start(lp, weight, bounds)
    else:
        try:
            kp0, td0 = start
        except (TypeError, ValueError) as exc:
            raise TypeError(f"start must be None or (Kp, Td), got {start!r}") from exc
        kp0 = min(max(real_scalar("start gain", kp0, positive=True), bounds[0][0]), bounds[0][1])
        td0 = min(max(real_scalar("start derivative_time", td0, positive=True), bounds[1][0]), bounds[1][1])
    lo = np.log([bounds[0][0], bounds[1][0]])
    hi = np.log([bounds[0][1], bounds[1][1]])
    u0 = np.clip(np.log([kp0, td0]), lo, hi)
    th0 = np.exp(u0)
    # With the Hessian: Newton's first evaluation, at exactly these bits, is then the cached one.
    j0 = objective(th0[0], th0[1], hessian=True)[0]
    if not math.isfinite(j0):
        # Directionally unstable ships, long gear lags: find a stabilising start on the grid.
        grid = _grid_start(lp, weight, step, bounds, _COARSE_GRID, ctrl_kwargs)
        if grid is None:
            grid = _grid_start(lp, weight, step, bounds, _FINE_GRID, ctrl_kwargs)
        if grid is None:
            raise TuningError(
                f"no stabilising gains within the bounds {bounds}: every (Kp, Td) tried "
                f"({_COARSE_GRID} x {_COARSE_GRID} and {_FINE_GRID} x {_FINE_GRID} log grids and the "
                "first-order-equivalent start) leaves the closed loop unstable"
            )
        kp0, td0, j0 = grid
        u0 = np.clip(np.log([kp0, td0]), lo, hi)
    u, converged, how = _newton(objective, u0, lo, hi)
    if not converged:
        # Fall back on scipy's SLSQP with the exact gradient, then let Newton finish.
        def fun(v: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
            th = np.exp(v)
            jj, gg, _ = objective(th[0], th[1])
            return (jj / j0, th * gg / j0) if math.isfinite(jj) else (math.inf, np.zeros(2))

        res = scipy.optimize.minimize(fun, u, jac=True, method="SLSQP", bounds=list(zip(lo, hi, strict=True)),
                                      options={"ftol": 1e-14, "maxiter": 500})
        u, converged, how2 = _newton(objective, np.clip(res.x, lo, hi), lo, hi)
        how = f"{how}; SLSQP: {res.message}; then {how2}"
    theta = np.exp(u)
    j, g, _ = objective(theta[0], theta[1])
    if not math.isfinite(j):
        raise TuningError(
            f"the optimiser ended on an unstable loop at Kp={theta[0]!r}, Td={theta[1]!r}: {how}"
        )
    rel = g * theta / j
    width = hi - lo
    at_lo = (u - lo) <= 1e-9 * width
    at_hi = (hi - u) <= 1e-9 * width
    interior_ok = np.abs(rel) <= GRADIENT_TOLERANCE
    # At a bound the gradient must push outwards (KKT): J would fall beyond the box.
    ok = interior_ok | (at_lo & (rel > 0)) | (at_hi & (rel < 0))
    if not np.all(ok):
        raise TuningError(
            f"the optimiser did not converge ({how}): relative gradient {rel} at "
            f"Kp={theta[0]!r}, Td={theta[1]!r} exceeds {GRADIENT_TOLERANCE:g}"
        )
    at_bound = (bool(at_lo[0] or at_hi[0]), bool(at_lo[1] or at_hi[1]))
    if any(at_bound):
        which = [name for name, b in zip(("Kp", "Td"), at_bound, strict=True) if b]
        message = (f"optimum on the bound of {' and '.join(which)}: the unconstrained optimum lies "
                   f"outside the bounds {bounds}")
    else:
        message = (f"converged: relative gradient {np.max(np.abs(rel)):.1e} after "
                   f"{objective.evaluations} evaluations ({how})")
    limit = lp.gear.rudder_limit if math.isfinite(lp.gear.rudder_limit) else DEFAULT_RUDDER_LIMIT
    tuned = PDAutopilot(float(theta[0]), float(theta[1]), rudder_limit=limit, **ctrl_kwargs)
    return TuningResult(
        method="analytic",
        plant=lp,
        controller=tuned,
        # The optimum was the last point evaluated: its W gives J (residual-checked, see cost_result).
        cost=objective.cost_result(float(theta[0]), float(theta[1])),
        start=(float(kp0), float(td0)),
        gradient=rel,
        at_bound=at_bound,
        bounds=bounds,
        evaluations=objective.evaluations,
        message=message,
    )


register_method("analytic", _tune_analytic)
