"""Tuning the PD autopilot for a seaway: the course change's J, the seaway cost, or both.

``autopilot.tune(ship, sea_state=..., objective=...)`` minimises over (Kp, Td), with the derivative
filter, integral time and wave filter held fixed, one of (OBJECTIVES):

- ``"course-change"``: J = int (e^2 + lambda delta^2) dt of a course change of ``step`` rad on the
  sampled loop with its wave filter, in calm water (SeawayProblem.course_change; with no wave
  filter this is the plain analytic tuning's J, sampled at dt);
- ``"seaway"``: the stationary cost rate s = E[e^2] + lambda E[delta^2] of keeping the course in
  the sea (autopilot.seaway_cost), rad^2 (J per second);
- ``"both"`` (the default when a sea is given): J + T_k s, T_k = ``keeping_time`` (s): the cost of
  a voyage leg made of one course change and T_k seconds of course keeping in the sea (600 s by
  default, the environments' episode), so both terms are rad^2 s of the same J.

The search is scipy.optimize.minimize's Nelder-Mead in (log Kp, log Td) within the bounds, from the
analytic course-change optimum (autopilot.tune's analytic method, the continuous loop without
waves), every evaluation one discrete Lyapunov solve of the sampled loop (autopilot/seaway/cost.py,
SeawayProblem: the gain-independent parts built once). An unstable loop has infinite cost. The
result reports the relative slopes of the objective at the optimum (central differences) and
says when the optimum sits on a bound.

The equations, their sources and the tests that check them: the theory page 'The heading observer and
the seaway cost' (docs/theory/observer.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize
from numpy.typing import NDArray

import plant

from .._checks import real_scalar
from ..control.controller import PDAutopilot
from ..control.cost import DEFAULT_STEP, DEFAULT_WEIGHT, check_weight_step, cost
from ..control.loop import as_linear_plant, linearised
from ..control.tuning import DEFAULT_BOUNDS, Bounds, TuningError, TuningResult, check_bounds
from ..control.tuning import tune as _tune_calm
from .cost import SeawayCost, SeawayProblem, cost_of_loop
from .filtered import FilteredPD
from .forcing import DEFAULT_RESONANCES
from .noise import SensorNoise
from .notch import NotchFilter
from .observer import HeadingObserver

OBJECTIVES = ("course-change", "seaway", "both")
"""What tune(..., objective=...) minimises (module docstring)."""

DEFAULT_KEEPING_TIME = 600.0
"""T_k of the "both" objective, s: course keeping per course change (the environments' episode)."""

_RELATIVE_STEP = 1e-3


@dataclass(frozen=True)
class SeawayTuningResult(TuningResult):
    """The PD tuned for a seaway; the inherited fields as for the analytic tuning.

    ``cost`` is the continuous loop's course-change J at the tuned gains (autopilot.control.cost, comparable
    with the analytic tuning's); the sampled figures are below.

    Attributes
    ----------
    objective : str
        One of OBJECTIVES.
    objective_value : float
        Its value at the optimum (rad^2 s for "course-change" and "both", rad^2 for "seaway").
    keeping_time : float
        T_k of "both", s.
    sea_state : plant.SeaState
    course : float
        The course kept, rad.
    dt : float
        The control period, s.
    noise : SensorNoise
        The sensor noise the cost assumed.
    autopilot : PDAutopilot or FilteredPD
        The tuned controller with its wave filter (what the environments sail).
    seaway : SeawayCost
        The seaway cost at the optimum.
    course_change : tuple of float
        The sampled loop's course-change (J, int e^2 dt, lambda int delta^2 dt) at the optimum, rad^2 s.
    analytic : TuningResult
        The calm-water analytic optimum the search started from.
    analytic_seaway : SeawayCost
        The seaway cost of the analytic optimum's gains with the same wave filter.
    """

    objective: str
    objective_value: float
    keeping_time: float
    sea_state: plant.SeaState
    course: float
    dt: float
    noise: SensorNoise
    autopilot: PDAutopilot | FilteredPD
    seaway: SeawayCost
    course_change: tuple[float, float, float]
    analytic: TuningResult
    analytic_seaway: SeawayCost

    def summary(self) -> str:
        """A short table for people (angles in degrees)."""
        deg = math.degrees
        sea = self.sea_state
        filt = (
            "no wave filter"
            if isinstance(self.autopilot, PDAutopilot)
            else type(self.autopilot.wave_filter).__name__
        )
        s, a = self.seaway, self.analytic_seaway
        lines = [
            f"PD autopilot tuned for a seaway ({self.objective}"
            + (f", T_k = {self.keeping_time:g} s" if self.objective == "both" else "")
            + f", lambda = {self.cost.weight:g}; {filt}; course {deg(self.course):.0f} deg, Hs "
            f"{sea.significant_height:g} m, Tp {sea.peak_period:g} s, waves from "
            f"{deg(sea.direction):.0f} deg)",
            f"  {'':26s} {'calm optimum':>13s} {'sea optimum':>13s}",
            f"  {'Kp':26s} {self.analytic.gain:13.5g} {self.gain:13.5g}",
            f"  {'Td (s)':26s} {self.analytic.derivative_time:13.5g} {self.derivative_time:13.5g}",
            f"  {'seaway cost (rad^2)':26s} {a.total:13.5g} {s.total:13.5g}",
            f"  {'  RMS course error (deg)':26s} {deg(a.error_rms):13.4g} {deg(s.error_rms):13.4g}",
            f"  {'  RMS rudder (deg)':26s} {deg(a.rudder_rms):13.4g} {deg(s.rudder_rms):13.4g}",
            f"  {'  RMS rudder rate (deg/s)':26s} {deg(a.rudder_rate_rms):13.4g} "
            f"{deg(s.rudder_rate_rms):13.4g}",
            f"  {'course-change J (rad^2 s)':26s} {self.analytic.cost.total:13.5g} {self.cost.total:13.5g}"
            "  (continuous loop)",
            f"  shaping filter: {s.shaping.order} states, spectrum fit error "
            f"{100 * s.shaping.relative_error:.1f} % "
            f"(L2; {100 * s.shaping.weighted_error:.1f} % weighted by a steering loop's gain), variance "
            f"{100 * s.shaping.variance_error:+.1f} %",
            f"  {self.message}",
        ]
        return "\n".join(lines)


def _check_wave_filter(wave_filter: object, ship: plant.Ship, dt: float, sea_state: plant.SeaState) -> None:
    if wave_filter is None:
        return
    FilteredPD(PDAutopilot(1.0, 1.0), wave_filter).check_ship(ship, dt)  # type, ship and dt
    if wave_filter.sea_state != sea_state:
        raise ValueError(
            f"wave_filter was designed for {wave_filter.sea_state!r}, not for the sea_state tuned for "
            f"{sea_state!r}"
        )


SEAWAY_OPTIONS = ("objective", "wave_filter", "keeping_time", "course", "dt", "noise", "resonances")
"""Options of ``tune`` that tune for a seaway (they need ``sea_state``)."""


def tune(
    model: object,
    weight: float = DEFAULT_WEIGHT,
    step: float = DEFAULT_STEP,
    method: str = "analytic",
    bounds: Bounds = DEFAULT_BOUNDS,
    *,
    sea_state: plant.SeaState | None = None,
    **options: object,
) -> TuningResult:
    """Optimal PD gains, for a seaway when ``sea_state`` is given (:func:`tune_for_seaway`).

    Without ``sea_state`` and the seaway options (``SEAWAY_OPTIONS``), or for another
    method than "analytic", this is autopilot.control.tune; the parameters are autopilot.tune's.

    Parameters
    ----------
    model, weight, step, method, bounds
        As for autopilot.control.tune.
    sea_state : plant.SeaState, optional
        The sea to tune for (analytic method only).
    **options
        The method's options; with ``sea_state``: those of :func:`tune_for_seaway`.

    Returns
    -------
    TuningResult
        A :class:`SeawayTuningResult` when tuned for a seaway.

    Raises
    ------
    ValueError
        Seaway options without ``sea_state``, and the errors of autopilot.control.tune.
    """
    if method != "analytic":
        if sea_state is not None:
            options["sea_state"] = sea_state
        return _tune_calm(model, weight, step, method, bounds, **options)
    seaway = {k: options.pop(k) for k in SEAWAY_OPTIONS if k in options}
    seaway = {k: v for k, v in seaway.items() if v is not None}
    if sea_state is None and not seaway:
        return _tune_calm(model, weight, step, method, bounds, **options)
    weight, step = check_weight_step(weight, step)
    bounds = check_bounds(bounds)
    if sea_state is None:
        raise ValueError(f"{sorted(seaway)} tune for a seaway and need sea_state=<plant.SeaState>")
    return tune_for_seaway(model, weight, step, bounds, sea_state=sea_state, **seaway, **options)


def tune_for_seaway(
    model: object,
    weight: float,
    step: float,
    bounds: Bounds,
    *,
    sea_state: plant.SeaState,
    objective: str | None = None,
    wave_filter: object = None,
    keeping_time: float = DEFAULT_KEEPING_TIME,
    course: float = 0.0,
    dt: float | None = None,
    noise: SensorNoise | None = None,
    resonances: int = DEFAULT_RESONANCES,
    derivative_filter: object = None,
    integral_time: object = None,
    start: tuple[float, float] | None = None,
) -> SeawayTuningResult:
    """Tune the PD for a sea state; what ``tune(..., sea_state=...)`` calls (module docstring).

    Parameters
    ----------
    model : plant.Ship
        The ship (its hull, speed and gear enter the seaway; a Norrbin term is linearised away).
    weight, step, bounds
        As for autopilot.tune (validated there).
    sea_state : plant.SeaState
    objective : {"course-change", "seaway", "both"}, optional
        Default "both".
    wave_filter : HeadingObserver or NotchFilter, optional
        The PD acts on its output (held fixed); None: the plain PD.
    keeping_time : float, optional
        T_k of "both", s (> 0). Default 600.
    course : float, optional
        The course kept, rad. Default 0.
    dt : float, optional
        Control period, s. Default: the wave filter's, else 1.
    noise : SensorNoise, optional
        Sensor noise (default: autopilot.seaway_cost's).
    resonances : int, optional
        Of the shaping filter. Default 4.
    derivative_filter, integral_time : optional
        Fixed PD options (see PDAutopilot).
    start : (float, float), optional
        Start of the analytic tuning.

    Returns
    -------
    SeawayTuningResult

    Raises
    ------
    ValueError, TypeError
        Bad objective, keeping_time, wave filter (another ship, dt or sea) or model.
    TuningError
        No stable loop at the start, or the search ended on an unstable loop.
    """
    if objective is None:
        objective = "both"
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {list(OBJECTIVES)}, got {objective!r}")
    if not isinstance(model, plant.Ship):
        raise TypeError(
            f"tuning for a seaway needs a plant.Ship (its hull and speed meet the waves), got "
            f"{type(model).__name__}"
        )
    if not isinstance(sea_state, plant.SeaState):
        raise TypeError(f"sea_state must be a plant.SeaState, got {type(sea_state).__name__}")
    keeping_time = real_scalar("keeping_time", keeping_time, positive=True)
    course = real_scalar("course", course)
    if wave_filter is not None and not isinstance(wave_filter, HeadingObserver | NotchFilter):
        raise ValueError(f"wave_filter must be None, a HeadingObserver (autopilot.heading_observer) or a "
                         f"NotchFilter designed for this ship and sea, got {wave_filter!r}")
    if dt is None:
        dt = 1.0 if wave_filter is None else wave_filter.dt
    dt = real_scalar("dt", dt, positive=True)
    _check_wave_filter(wave_filter, model, dt, sea_state)
    ship = model
    linear = linearised(ship)
    ctrl_kwargs = {"derivative_filter": derivative_filter, "integral_time": integral_time}
    analytic = _tune_calm(linear, weight, step, bounds=bounds, start=start, **ctrl_kwargs)
    problem = SeawayProblem(
        ship,
        sea_state,
        weight,
        course=course,
        dt=dt,
        noise=noise,
        resonances=resonances,
        wave_filter=wave_filter,
    )
    limit = ship.gear.rudder_limit

    def controller(theta: NDArray[np.float64]) -> PDAutopilot:
        return PDAutopilot(float(theta[0]), float(theta[1]), rudder_limit=limit, **ctrl_kwargs)

    evaluations = 0

    def value(u: NDArray[np.float64]) -> float:
        nonlocal evaluations
        evaluations += 1
        pd = controller(np.exp(u))
        loop = problem.loop(pd)
        out = 0.0
        if objective in ("seaway", "both"):
            rate = cost_of_loop(loop, sea_state.weather_helm).total
            out += rate if objective == "seaway" else keeping_time * rate
        if objective in ("course-change", "both"):
            out += problem.course_change(pd, step, loop)[0]
        return out if math.isfinite(out) else math.inf

    lo = np.log([bounds[0][0], bounds[1][0]])
    hi = np.log([bounds[0][1], bounds[1][1]])
    u0 = np.clip(np.log([analytic.gain, max(analytic.derivative_time, bounds[1][0])]), lo, hi)
    f0 = value(u0)
    if not math.isfinite(f0):
        raise TuningError(
            f"the sampled loop is unstable at the calm-water optimum Kp={analytic.gain:.4g}, "
            f"Td={analytic.derivative_time:.4g} s (dt={dt:g} s): no start for the seaway tuning"
        )
    res = scipy.optimize.minimize(
        value,
        u0,
        method="Nelder-Mead",
        bounds=list(zip(lo, hi, strict=True)),
        options={
            "xatol": 1e-5,
            "fatol": 1e-10 * f0,
            "maxiter": 2000,
            "initial_simplex": np.array([u0, u0 + np.array([0.2, 0.0]), u0 + np.array([0.0, 0.2])]),
        },
    )
    u = np.clip(res.x, lo, hi)
    best = value(u)
    if not math.isfinite(best):
        raise TuningError(
            f"the seaway tuning ended on an unstable loop at Kp={math.exp(u[0])!r}, Td={math.exp(u[1])!r}"
        )
    grad = np.zeros(2)
    for i in range(2):
        up, down = u.copy(), u.copy()
        up[i] = min(u[i] + _RELATIVE_STEP, hi[i])
        down[i] = max(u[i] - _RELATIVE_STEP, lo[i])
        fu, fd = value(up), value(down)
        if math.isfinite(fu) and math.isfinite(fd) and up[i] > down[i]:
            grad[i] = (fu - fd) / ((up[i] - down[i]) * best)
    width = hi - lo
    at_bound = (
        bool(u[0] - lo[0] <= 1e-6 * width[0] or hi[0] - u[0] <= 1e-6 * width[0]),
        bool(u[1] - lo[1] <= 1e-6 * width[1] or hi[1] - u[1] <= 1e-6 * width[1]),
    )
    theta = np.exp(u)
    message = (
        f"{'converged' if res.success else 'stopped'}: Nelder-Mead in log(Kp, Td), {evaluations} "
        f"evaluations, relative slopes {grad[0]:+.1e}, {grad[1]:+.1e} ({res.message})"
    )
    if any(at_bound):
        which = [n for n, b in zip(("Kp", "Td"), at_bound, strict=True) if b]
        message += f"; optimum on the bound of {' and '.join(which)} {bounds}"
    pd = controller(theta)
    tuned = pd if wave_filter is None else FilteredPD(pd, wave_filter)
    loop = problem.loop(pd)
    seaway = problem.cost(pd)
    lp = as_linear_plant(linear)
    return SeawayTuningResult(
        method="analytic",
        plant=lp,
        controller=pd,
        cost=cost(lp, pd, weight, step),
        start=(analytic.gain, analytic.derivative_time),
        gradient=grad,
        at_bound=at_bound,
        bounds=bounds,
        evaluations=evaluations,
        message=message,
        objective=objective,
        objective_value=best,
        keeping_time=keeping_time,
        sea_state=sea_state,
        course=course,
        dt=dt,
        noise=problem.noise,
        autopilot=tuned,
        seaway=seaway,
        course_change=problem.course_change(pd, step, loop),
        analytic=analytic,
        analytic_seaway=problem.cost(analytic.controller),
    )

