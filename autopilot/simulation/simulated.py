"""Simulated tuning: minimise J measured on the co-simulation, ``tune(..., method="simulation")``.

The analytic tuning (autopilot/control/tuning.py) minimises the exact J of the LINEAR loop. The real loop
has a rudder that saturates in angle and rate, a compass with deviation, heeling error and
noise, and waves: with rudder limits, compass error and waves the loop is nonlinear and J is
found by simulation (the theory page 'Simulated tuning and its statistics',
docs/theory/simulated-tuning.md). This module minimises the J that the co-simulation
(:class:`envs.CourseKeepingVectorEnv`) measures,

    J_hat(Kp, Td) = (1/E) sum_e integral over episode e of (e_true^2 + lambda delta^2) dt,

over E episodes with common random numbers (every candidate sails the same E seeds: the same
initial headings, course changes, waves and sensor noise; autopilot/simulation/rollout.py), so that J_hat
is a deterministic, continuous function of the gains and noise cannot move the optimum from
one candidate to the next.

The optimiser. J_hat is derivative-free (a simulation), piecewise smooth (saturation switches
on and off) and cheap per candidate only in batches (one vector environment steps many
candidates for the price of a few). A compass (pattern) search on a 3 x 3 stencil in
u = (log Kp, log Td) uses the batch fully and needs no gradient: each batch evaluates the
centre and its 8 neighbours at spacing h; the centre moves to the best of them; when the centre
is best, h halves. It starts at the analytic optimum with h = log 2 and stops when h is below
``tolerance`` (relative change of the gains). Compass search converges to a stationary point of
a continuously differentiable function (Kolda, Lewis and Torczon, SIAM Review 45 (2003) 385,
section 3) and, unlike Nelder-Mead, evaluates 9 points per iteration in one batch instead of 1
or 2 in sequence; unlike scipy's minimisers it needs no vectorised objective interface. The
points are cached, so a moved stencil costs only its new points.

The result reports the optimum beside the analytic one, J with a Student-t confidence interval
over the episodes and the paired interval of the change from the analytic gains (same seeds),
and measures WHY the optimum moved: the fraction of time the rudder sits at its angle or rate
limit, the rudder-rate RMS with and without sensor noise (a noise-free compass and gyro, same
seeds), the heeling-error amplitude at the roll period, for both gain pairs.

Sources: T. G. Kolda, R. M. Lewis, V. Torczon, "Optimization by direct
search: new perspectives on some classical and modern methods", SIAM Review 45 (2003) 385-482;
common random numbers: A. M. Law, Simulation Modeling and Analysis, 5th ed. (2015), 11.2.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping
from concurrent.futures import Executor
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any

import numpy as np
from numpy.typing import NDArray

import envs
import plant

from ..control.controller import PDAutopilot
from ..control.cost import cost
from ..control.loop import as_linear_plant
from ..control.tuning import Bounds, TuningResult, register_method, tune
from .rollout import (
    ProgressReporter,
    RolloutGroup,
    RolloutStats,
    check_env_kwargs,
    check_seeds,
    episode_seeds,
)
from .studies import sweep

DEFAULT_EPISODES = 8
"""Episodes per candidate by default (each a seed)."""

DEFAULT_TOLERANCE = 0.01
"""Stop when the stencil's spacing is below this relative change of the gains (1 %)."""

DEFAULT_MAX_BATCHES = 40
"""Largest number of batches (stencils) the search may evaluate."""

CONFIDENCE = 0.95
"""Confidence level of the intervals."""

SIGNIFICANT_COST_CHANGE = 0.005
"""A relative fall of J below this (0.5 %) is reported as no real improvement, whatever its interval."""

_STENCIL = np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1)], dtype=np.float64)


@dataclass(frozen=True)
class LoopDiagnostics:
    """What the co-simulation measured for one gain pair, averaged over the episodes.

    Angles in rad, rates in rad/s, J in rad^2 s. Computed by :func:`simulate_gains`.

    Parameters
    ----------
    gain, derivative_time : float
        The controller, Kp (rad/rad) and Td (s).
    cost, cost_low, cost_high : float
        Mean J over the episodes and its confidence interval.
    episode_costs : ndarray, shape (E,)
        J of each episode.
    cost_error, cost_rudder : float
        Mean integral of e_true^2 dt and of lambda delta^2 dt.
    rudder_saturation, rate_saturation : float
        Fraction of the time the rudder is at its angle limit, and moving at its rate limit.
    rudder_rms, rudder_rate_rms : float
        RMS rudder angle and rudder rate.
    rudder_rate_rms_noise_free : float
        RMS rudder rate in the same episodes with noise-free sensors (magnetometer,
        inclinometer and rate gyro), nan when not measured.
    rudder_rate_rms_compass_noise_free : float
        The same with a noise-free compass (magnetometer and inclinometer) but the rate gyro's
        noise kept, nan when not measured.
    rate_source : str
        Where the derivative term's rate came from ("gyro" or "compass": the differentiated
        compass heading, which feeds the compass noise through Kp Td / dt).
    heeling_error_amplitude : float
        sqrt(2) times the RMS of the (noise-free) heeling error in the second half of the
        episodes: the amplitude of the oscillation at the roll period that the heeling error is
        (it follows the roll).
    heeling_error_period : float
        The heeling error's mean period from its zero crossings, s.
    true_error_rms : float
        RMS true course error in the second half of the episodes.
    """

    gain: float
    derivative_time: float
    cost: float
    cost_low: float
    cost_high: float
    episode_costs: NDArray[np.float64]
    cost_error: float
    cost_rudder: float
    rudder_saturation: float
    rate_saturation: float
    rudder_rms: float
    rudder_rate_rms: float
    rudder_rate_rms_noise_free: float
    rudder_rate_rms_compass_noise_free: float
    rate_source: str
    heeling_error_amplitude: float
    heeling_error_period: float
    true_error_rms: float

    @property
    def noise_rudder_rate_rms(self) -> float:
        """The rudder-rate RMS attributable to sensor noise, rad/s.

        sqrt(max(rms^2 - rms_noise_free^2, 0)): the noise's share of the rudder-rate variance (the
        noise is independent of the waves, so the variances add to first order).
        """
        return math.sqrt(max(self.rudder_rate_rms ** 2 - self.rudder_rate_rms_noise_free ** 2, 0.0))

    @property
    def compass_noise_rudder_rate_rms(self) -> float:
        """The rudder-rate RMS attributable to the compass's noise (magnetometer and inclinometer), rad/s.

        sqrt(max(rms^2 - rms_compass_noise_free^2, 0)), as :attr:`noise_rudder_rate_rms`.
        """
        return math.sqrt(max(self.rudder_rate_rms ** 2 - self.rudder_rate_rms_compass_noise_free ** 2, 0.0))

    @classmethod
    def from_stats(cls, gain: float, derivative_time: float, stats: RolloutStats,
                   noise_free: RolloutStats | None = None, compass_noise_free: RolloutStats | None = None,
                   rate_source: str = "gyro") -> LoopDiagnostics:
        """Average the (1, E) statistics of one candidate (and its noise-free runs)."""

        def rms(st: RolloutStats | None) -> float:
            return math.nan if st is None else float(np.sqrt(np.mean(st.rudder_rate_rms ** 2)))

        j = stats.cost.ravel()
        mean, low, high = envs.mean_interval(j, CONFIDENCE)
        heel_period = stats.heeling_error_period.ravel()
        finite = heel_period[np.isfinite(heel_period)]
        return cls(
            gain=float(gain), derivative_time=float(derivative_time), cost=mean, cost_low=low,
            cost_high=high, episode_costs=j.copy(), cost_error=float(np.mean(stats.cost_error)),
            cost_rudder=float(np.mean(stats.cost_rudder)),
            rudder_saturation=float(np.mean(stats.rudder_saturation)),
            rate_saturation=float(np.mean(stats.rate_saturation)),
            rudder_rms=float(np.sqrt(np.mean(stats.rudder_rms ** 2))),
            rudder_rate_rms=float(np.sqrt(np.mean(stats.rudder_rate_rms ** 2))),
            rudder_rate_rms_noise_free=rms(noise_free),
            rudder_rate_rms_compass_noise_free=rms(compass_noise_free),
            rate_source=rate_source,
            heeling_error_amplitude=float(math.sqrt(2.0) * np.sqrt(np.mean(stats.heeling_error_rms ** 2))),
            heeling_error_period=float(np.mean(finite)) if finite.size else math.nan,
            true_error_rms=float(np.sqrt(np.mean(stats.true_error_rms ** 2))),
        )


def _interval(low: float, high: float, sep: str) -> str:
    """An interval's ends for people; "undefined" for one episode (envs.mean_interval's nan)."""
    if math.isnan(low) or math.isnan(high):
        return "undefined"
    return f"{low:.4g}{sep}{high:.4g}"


@dataclass(frozen=True)
class SimulatedTuningResult(TuningResult):
    """The simulated optimum, its confidence interval, the analytic optimum and why they differ.

    The inherited fields describe the simulated optimum (``controller``; ``cost`` is the LINEAR
    loop's exact J at these gains, for comparison with ``analytic.cost``; ``start`` the analytic
    gains; ``gradient`` the relative finite-difference slopes of the simulated J on the last
    stencil; ``evaluations`` the number of candidate gain pairs simulated).

    Parameters
    ----------
    method, plant, controller, cost, start, gradient, at_bound, bounds, evaluations, message
        The fields of :class:`TuningResult`, for the simulated optimum as said above.
    analytic : TuningResult
        The analytic optimum the search started from.
    simulated : LoopDiagnostics
        The co-simulation's measurements at the simulated optimum.
    analytic_simulated : LoopDiagnostics
        The same at the analytic optimum, same seeds.
    improvement, improvement_low, improvement_high : float
        J(analytic gains) - J(simulated gains) on the same episodes, and its paired confidence
        interval (rad^2 s): how much the simulated gains gain.
    seeds : tuple of int
        The search's episodes' seeds.
    validation_seeds : tuple of int or None
        The seeds of the final measurement when they differ from ``seeds``.
    env_kwargs : dict
        The environment keywords the co-simulation ran with (the ship and weight included).
    history : tuple of (float, float, float, float)
        (Kp, Td, J, h) at the centre of each stencil, h its spacing in log units.
    """

    analytic: TuningResult
    simulated: LoopDiagnostics
    analytic_simulated: LoopDiagnostics
    improvement: float
    improvement_low: float
    improvement_high: float
    seeds: tuple[int, ...]
    validation_seeds: tuple[int, ...] | None
    env_kwargs: dict
    history: tuple[tuple[float, float, float, float], ...]

    @property
    def episodes(self) -> int:
        """Number of episodes per candidate."""
        return len(self.seeds)

    @property
    def simulated_cost(self) -> float:
        """Mean J over the episodes at the simulated optimum, rad^2 s."""
        return self.simulated.cost

    @property
    def cost_interval(self) -> tuple[float, float]:
        """The confidence interval of ``simulated_cost`` (Student t over the episodes), rad^2 s."""
        return self.simulated.cost_low, self.simulated.cost_high

    @property
    def relative_change(self) -> dict[str, float]:
        """How far the optimum moved: (simulated - analytic) / analytic of Kp, Td and the simulated J."""
        a, s = self.analytic_simulated, self.simulated
        td = s.derivative_time / a.derivative_time - 1.0 if a.derivative_time else math.nan
        return {"gain": s.gain / a.gain - 1.0, "derivative_time": td,
                "cost": s.cost / a.cost - 1.0 if a.cost else math.nan}

    @property
    def explanation(self) -> str:
        """Why the optimum moved, in words, from the measured diagnostics."""
        return _explain(self)

    def summary(self) -> str:
        """A short table for people (angles in degrees)."""
        a, s, rc = self.analytic_simulated, self.simulated, self.relative_change
        deg = math.degrees
        lines = [
            f"PD autopilot tuned on the co-simulation ({self.episodes} episodes, common random numbers, "
            f"lambda = {self.cost.weight:g})"
            + ("" if self.validation_seeds is None else
               f"; measured on {len(self.validation_seeds)} other episodes"),
            f"  {'':22s} {'analytic':>12s} {'simulated':>12s} {'change':>9s}",
            f"  {'Kp':22s} {a.gain:12.5g} {s.gain:12.5g} {100 * rc['gain']:+8.2f}%",
            f"  {'Td (s)':22s} {a.derivative_time:12.5g} {s.derivative_time:12.5g} "
            f"{100 * rc['derivative_time']:+8.2f}%",
            f"  {'J simulated (rad^2 s)':22s} {a.cost:12.5g} {s.cost:12.5g} {100 * rc['cost']:+8.2f}%",
            f"  {'  95% interval':22s} {_interval(a.cost_low, a.cost_high, '..'):>12s} "
            f"{_interval(s.cost_low, s.cost_high, '..'):>12s}",
            f"  {'J linear (rad^2 s)':22s} {self.analytic.cost.total:12.5g} {self.cost.total:12.5g}",
            f"  {'rudder at limit':22s} {100 * a.rudder_saturation:11.2f}% "
            f"{100 * s.rudder_saturation:11.2f}%",
            f"  {'rudder at rate limit':22s} {100 * a.rate_saturation:11.2f}% "
            f"{100 * s.rate_saturation:11.2f}%",
            f"  {'rudder RMS (deg)':22s} {deg(a.rudder_rms):12.4g} {deg(s.rudder_rms):12.4g}",
            f"  {'rudder rate RMS (deg/s)':22s} {deg(a.rudder_rate_rms):12.4g} "
            f"{deg(s.rudder_rate_rms):12.4g}",
            f"  {'  of it sensor noise':22s} {deg(a.noise_rudder_rate_rms):12.4g} "
            f"{deg(s.noise_rudder_rate_rms):12.4g}",
            f"  {'  of it compass noise':22s} {deg(a.compass_noise_rudder_rate_rms):12.4g} "
            f"{deg(s.compass_noise_rudder_rate_rms):12.4g}",
            f"  {'heeling error ampl (deg)':22s} {deg(a.heeling_error_amplitude):12.4g} "
            f"{deg(s.heeling_error_amplitude):12.4g}",
            f"  J gained by the simulated gains: {self.improvement:.4g} rad^2 s "
            f"(95% interval {_interval(self.improvement_low, self.improvement_high, ' .. ')})",
            f"  why: {self.explanation}",
            f"  {self.message}",
        ]
        return "\n".join(lines)


def _explain(r: SimulatedTuningResult) -> str:
    a, s, rc = r.analytic_simulated, r.simulated, r.relative_change
    kp, td, dj = 100 * rc["gain"], 100 * rc["derivative_time"], 100 * rc["cost"]
    deg = math.degrees
    significant = r.improvement_low > 0.0 and -rc["cost"] > SIGNIFICANT_COST_CHANGE
    if not significant:
        head = (f"the simulated optimum (Kp {kp:+.1f} %, Td {td:+.1f} %) is not significantly better "
                f"than the analytic one (J {dj:+.2f} %, paired 95 % interval of the gain "
                f"{r.improvement_low:.3g} .. {r.improvement_high:.3g} rad^2 s): J is flat near its "
                "optimum and the gains move within that flatness")
    else:
        head = f"the simulated optimum moved Kp by {kp:+.1f} % and Td by {td:+.1f} %, lowering J {-dj:.1f} %"
    reasons = []
    if a.rudder_saturation > 0.005 or a.rate_saturation > 0.005:
        reasons.append(
            f"with the analytic gains the rudder sits at its angle limit {100 * a.rudder_saturation:.1f} % "
            f"and at its rate limit {100 * a.rate_saturation:.1f} % of the time (simulated gains: "
            f"{100 * s.rudder_saturation:.1f} %, {100 * s.rate_saturation:.1f} %): the linear loop's "
            "optimum assumes a rudder that never saturates")
    if math.isfinite(a.rudder_rate_rms_noise_free) and a.rudder_rate_rms > 0:
        share = a.noise_rudder_rate_rms / a.rudder_rate_rms
        if share > 0.1:
            path = ("through the derivative of the differentiated compass heading (Kp Td / dt)"
                    if a.rate_source == "compass" else
                    "the compass's through Kp, the rate gyro's through Kp Td")
            compass_part = deg(a.compass_noise_rudder_rate_rms)
            reasons.append(
                f"sensor noise makes {deg(a.noise_rudder_rate_rms):.3g} of the {deg(a.rudder_rate_rms):.3g} "
                f"deg/s rudder-rate RMS (the compass's noise alone {compass_part:.3g}; noise-free runs "
                f"on the same seeds), fed {path}")
    if a.heeling_error_amplitude > math.radians(0.1):
        reasons.append(
            f"the heeling error oscillates by {deg(a.heeling_error_amplitude):.2f} deg at the roll period "
            f"({a.heeling_error_period:.1f} s), a false course error the autopilot steers after")
    if not reasons:
        reasons.append("no rudder saturation, sensor noise or heeling error was measured: the loop is linear "
                       "up to the sampled control (dt) and the finite episode")
    return head + "; " + "; ".join(reasons) + "."


def _check_int(name: str, value: object, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise TypeError(f"{name} must be an int >= {low}, got {value!r}")
    if int(value) < low:
        raise ValueError(f"{name} must be >= {low}, got {value!r}")
    return int(value)


def _resolve_ship(model: object) -> plant.Ship:
    if isinstance(model, str | os.PathLike):
        return plant.as_ship(model, "model")  # a preset name or a ship file
    if isinstance(model, plant.Ship):
        return model
    raise TypeError('method="simulation" needs a plant.Ship, a preset name or a ship file (the co-simulation '
                    f"needs the ship's gear, roll model, length and speed, not only its Nomoto model), got "
                    f"{type(model).__name__}")


def simulation_env_kwargs(ship: plant.Ship, weight: float, step: float,
                          env_kwargs: Mapping[str, Any] | None) -> dict[str, Any]:
    """The environment keywords of a simulated tuning: ``env_kwargs`` with the ship and weight set.

    Default scenario: the course change ``step`` from a uniformly drawn initial heading
    (``envs.Scenario(course_change=(step, step), either_side=False)``): the analytic tuning's
    course change, seen by the compass on every heading.

    Parameters
    ----------
    ship : plant.Ship
        The ship being tuned.
    weight : float
        The rudder weight lambda (dimensionless).
    step : float
        The course change of the default scenario, rad.
    env_kwargs : mapping or None
        Further keywords of :class:`envs.CourseKeepingVectorEnv` (not ``ship``, ``num_envs`` or
        ``render_mode``).

    Returns
    -------
    dict
        The keywords, with ``ship``, ``weight`` and (unless given) ``scenario`` set.
    """
    if env_kwargs is None:
        env_kwargs = {}
    if not isinstance(env_kwargs, Mapping):
        raise TypeError(f"env_kwargs must be a mapping of envs.CourseKeepingVectorEnv keywords, "
                        f"got {env_kwargs!r}")
    kw = dict(env_kwargs)
    if "ship" in kw:
        raise ValueError("env_kwargs must not hold 'ship': the ship is the model being tuned; got "
                         f"ship={kw['ship']!r}")
    if "weight" in kw and kw["weight"] != weight:
        raise ValueError(f"env_kwargs['weight']={kw['weight']!r} differs from the tuning weight {weight!r}: "
                         "give the weight once, as tune(weight=...)")
    for bad in ("num_envs", "render_mode"):
        if bad in kw:
            raise ValueError(f"env_kwargs must not hold {bad!r} (the tuning sets it), got {kw[bad]!r}")
    kw["ship"] = ship
    kw["weight"] = weight
    kw.setdefault("scenario", envs.Scenario(course_change=(step, step), either_side=False))
    return kw


def noise_free_kwargs(env_kwargs: Mapping[str, Any], gyro: bool = True) -> dict[str, Any]:
    """The same environment with noise-free magnetometer and inclinometer (biases kept).

    Parameters
    ----------
    env_kwargs : mapping
        Keywords of :class:`envs.CourseKeepingVectorEnv`.
    gyro : bool, optional
        Make the rate gyro noise-free too (default True).

    Returns
    -------
    dict
        The keywords with the sensors' noise (T, rad, rad/s) set to zero.
    """
    cfg = envs.CourseKeepingConfig.from_keywords(**env_kwargs)
    kw = dict(env_kwargs)
    kw["magnetometer"] = dataclasses.replace(cfg.magnetometer, noise=0.0)
    kw["inclinometer"] = dataclasses.replace(cfg.inclinometer, roll_noise=0.0, pitch_noise=0.0)
    if gyro:
        kw["gyro"] = dataclasses.replace(cfg.gyro, noise=0.0)
    return kw


def simulate_gains(env_kwargs: Mapping[str, Any], gains: NDArray[np.float64] | list[float],
                   derivative_times: NDArray[np.float64] | list[float], seeds: tuple[int, ...], *,
                   controller_options: Mapping[str, Any] | None = None,
                   noise_free: bool = False, executor: Executor | None = None) -> list[LoopDiagnostics]:
    """Measure J and the diagnostics of PD gain pairs on the co-simulation, same seeds for each.

    Parameters
    ----------
    env_kwargs : mapping
        Keywords of :class:`envs.CourseKeepingVectorEnv` (ship, compass, sea, scenario, ...).
    gains, derivative_times : array_like, shape (M,)
        Kp (rad/rad) and Td (s) of the candidates.
    seeds : tuple of int
        One seed per episode (common random numbers across candidates).
    controller_options : mapping, optional
        ``derivative_filter`` and ``integral_time`` of the PD (see PDAutopilot).
    noise_free : bool
        Also run the candidates with noise-free sensors, and with a noise-free compass but a
        noisy gyro (same seeds), for ``LoopDiagnostics.rudder_rate_rms_noise_free`` and
        ``LoopDiagnostics.rudder_rate_rms_compass_noise_free``.
    executor : concurrent.futures.Executor, optional
        Run the candidates' episodes there, cut by candidates and episodes over its workers
        (autopilot.simulation.studies.sweep); the numbers are the same as in this process.

    Returns
    -------
    list of LoopDiagnostics
        One per candidate.
    """
    opts = dict(controller_options or {})
    groups = [RolloutGroup(env_kwargs, gains, derivative_times, opts)]
    if noise_free:
        groups.append(RolloutGroup(noise_free_kwargs(env_kwargs), gains, derivative_times, opts))
        groups.append(RolloutGroup(noise_free_kwargs(env_kwargs, gyro=False), gains, derivative_times, opts))
    out = sweep(groups, seeds, executor=executor)
    kp, td = groups[0].gains, groups[0].derivative_times
    source = envs.CourseKeepingConfig.from_keywords(**env_kwargs).rate_source
    return [LoopDiagnostics.from_stats(kp[m], td[m], out[0].candidate(m),
                                       out[1].candidate(m) if noise_free else None,
                                       out[2].candidate(m) if noise_free else None, source)
            for m in range(kp.size)]


def tune_by_simulation(
    model: object,
    weight: float,
    step: float,
    bounds: Bounds,
    episodes: int | None = None,
    seeds: object = None,
    seed: int = 0,
    env_kwargs: Mapping[str, Any] | None = None,
    derivative_filter: object = None,
    integral_time: object = None,
    tolerance: float = DEFAULT_TOLERANCE,
    max_batches: int = DEFAULT_MAX_BATCHES,
    progress: object = None,
    start: tuple[float, float] | None = None,
    validation_seeds: object = None,
    executor: Executor | None = None,
) -> SimulatedTuningResult:
    """Minimise J measured on the co-simulation; what ``tune(model, ..., method="simulation")`` calls.

    Call it through :func:`autopilot.tune` (which validates weight, step and bounds first)::

        result = autopilot.tune("mariner", method="simulation", episodes=8, seed=0,
                                env_kwargs={"sea_state": plant.SeaState(3.0, 9.0)}, progress=bar)
        print(result.summary())

    Parameters
    ----------
    model : plant.Ship or str
        The ship, or a plant preset name. (A bare Nomoto model is refused: the co-simulation
        needs the gear, roll model, length and speed.)
    weight : float
        lambda of J (also given to the environment).
    step : float
        Course change, rad: with the default scenario every episode changes course by ``step``
        from a random initial heading (``envs.Scenario(course_change=(step, step),
        either_side=False)``); pass ``env_kwargs["scenario"]`` for another.
    bounds : ((float, float), (float, float))
        Search box for (Kp, Td).
    episodes : int, optional
        Episodes per candidate (>= 1), seeds ``seed .. seed + episodes - 1``. Default 8.
    seeds : sequence of int, optional
        The episodes' seeds instead (distinct non-negative ints); every candidate sails
        every seed (common random numbers).
    seed : int, optional
        First seed when ``seeds`` is not given. Default 0.
    env_kwargs : mapping, optional
        Keywords of :class:`envs.CourseKeepingVectorEnv` (field or position and date,
        magnetism or deviation_card, magnetometer, inclinometer, heading_mode, calibration,
        sea_state, dt, episode_duration, scenario, rate_source, gyro, randomise,
        wave_components); not ``ship``, ``num_envs`` or a ``weight`` other than ``weight``.
        Default: the environments' defaults (Mariner-like moderate sea, default deviation card,
        WMM field in the Strait of Dover, 600 s episodes, dt = 1 s). With ``turn`` (an
        envs.TurnReference) the course change follows the turn's reference and the candidates
        follow it with the feed-forward (autopilot.TurningPD): J is then that of the error to the
        reference, and the analytic start (unchanged: the feed-forward adds no loop dynamics) is
        the PD that returns an initial course error to the reference at least cost.
    derivative_filter, integral_time : optional
        Fixed PD options (see PDAutopilot), as for the analytic tuning.
    tolerance : float, optional
        Stop when the search's stencil spacing falls below this relative change of Kp and Td
        (0 < tolerance < 0.5). Default 0.01.
    max_batches : int, optional
        Largest number of batches (stencils of 9 candidates). Default 40.
    progress : callable or tqdm-like, optional
        ``progress(done, total)`` after each batch (total may grow as the search moves), or an
        object with ``update(n)`` (and ``total``), e.g. ``tqdm.tqdm()``.
    start : (float, float), optional
        Start of the analytic tuning (see tune).
    validation_seeds : sequence of int, optional
        Seeds of other episodes (none of ``seeds``) on which both gain pairs are measured at the
        end: J, its interval, the paired improvement and the diagnostics then come from
        episodes the search never saw (no selection bias). Default: the search's episodes.
    executor : concurrent.futures.Executor, optional
        Run each stencil's candidates and episodes on it (a process pool, a Dask cluster's
        ``Client.get_executor()``, :class:`autopilot.simulation.ray_executor.RayExecutor`), cut over its
        workers by candidates and episodes; the result is the same as without it.

    Returns
    -------
    SimulatedTuningResult
        The simulated optimum (``controller``, ``gain``, ``derivative_time``), ``simulated_cost``
        with ``cost_interval`` (95 % Student t over the episodes), the ``analytic`` result and
        ``analytic_simulated`` (its J on the same seeds), ``improvement`` with its paired interval,
        ``relative_change``, the measured diagnostics (``simulated``, ``analytic_simulated``:
        saturation fractions, rudder-rate RMS with and without sensor noise, heeling-error
        amplitude) and ``explanation``; ``summary()`` prints it all.

    Raises
    ------
    TypeError, ValueError
        A model that is not a Ship or preset name; bad episodes, seeds, tolerance, max_batches,
        progress or env_kwargs (each named).
    TuningError
        The analytic start failed (see tune).

    Notes
    -----
    J at the optimum is measured on the same episodes the search minimised, so it is
    optimistic by the search's selection (small next to the interval's width when the
    episodes are many); pass ``validation_seeds`` for an independent estimate.
    """
    ship = _resolve_ship(model)
    seeds_ = episode_seeds(DEFAULT_EPISODES if episodes is None and seeds is None else episodes, seed, seeds)
    final_seeds = seeds_
    if validation_seeds is not None:
        final_seeds = check_seeds(validation_seeds, "validation_seeds")
        shared = sorted(set(final_seeds) & set(seeds_))
        if shared:
            raise ValueError(f"validation_seeds must not repeat the search's seeds {seeds_}, got shared "
                             f"{shared}: an independent estimate needs other episodes")
    if isinstance(tolerance, bool) or not isinstance(tolerance, Real) or not 0.0 < float(tolerance) < 0.5:
        raise ValueError(f"tolerance must be a number in (0, 0.5) (relative change of the gains), "
                         f"got {tolerance!r}")
    tol = float(tolerance)
    max_batches = _check_int("max_batches", max_batches, 1)
    kw = simulation_env_kwargs(ship, weight, step, env_kwargs)
    reporter = ProgressReporter(progress, 2 + math.ceil(math.log2(math.log(2.0) / math.log1p(tol))))
    check_env_kwargs(kw)  # validate the keywords before any work (errors name env_kwargs)
    if executor is not None and not isinstance(executor, Executor):
        raise TypeError(f"executor must be None or a concurrent.futures.Executor, "
                        f"got {type(executor).__name__}")
    ctrl_opts = {"derivative_filter": derivative_filter, "integral_time": integral_time}
    analytic = tune(ship, weight, step, method="analytic", bounds=bounds, start=start, **ctrl_opts)

    lo = np.log([bounds[0][0], bounds[1][0]])
    hi = np.log([bounds[0][1], bounds[1][1]])
    cache: dict[tuple[float, float], float] = {}

    def key(u: NDArray[np.float64]) -> tuple[float, float]:
        return (round(float(u[0]), 12), round(float(u[1]), 12))

    def evaluate(points: list[NDArray[np.float64]]) -> None:
        new = [p for p in points if key(p) not in cache]
        uniq = list({key(p): p for p in new}.values())
        if not uniq:
            return
        th = np.exp(np.array(uniq))
        diags = simulate_gains(kw, th[:, 0], th[:, 1], seeds_, controller_options=ctrl_opts,
                               executor=executor)
        for p, d in zip(uniq, diags, strict=True):
            cache[key(p)] = d.cost

    centre = np.log([analytic.gain, max(analytic.derivative_time, bounds[1][0])])
    centre = np.clip(centre, lo, hi)
    h = math.log(2.0)
    stop = math.log1p(tol)
    history = []
    batches = 0
    message = ""
    while True:
        points = [np.clip(centre + h * s, lo, hi) for s in _STENCIL]
        evaluate(points)
        batches += 1
        reporter.advance()
        values = np.array([cache[key(p)] for p in points])
        j_centre = cache[key(centre)]
        history.append((float(math.exp(centre[0])), float(math.exp(centre[1])), j_centre, h))
        best = int(np.argmin(values))
        if values[best] < j_centre:
            centre = points[best]
            reporter.grow(reporter.done + 1 + math.ceil(math.log2(h / stop)))
        else:
            if h <= stop:
                message = (f"converged: compass search on a 3x3 stencil, spacing {100 * math.expm1(h):.2g} % "
                           f"in Kp and Td, after {batches} batches of {len(_STENCIL)} candidates")
                break
            h *= 0.5
        if batches >= max_batches:
            message = (f"stopped after max_batches={max_batches} batches (spacing "
                       f"{100 * math.expm1(h):.2g} %): not converged; raise max_batches or tolerance")
            break
    # Relative slopes of J on the last stencil (central differences in log units).
    jc = cache[key(centre)]
    grad = np.zeros(2)
    for i in range(2):
        up, down = centre.copy(), centre.copy()
        up[i], down[i] = min(centre[i] + h, hi[i]), max(centre[i] - h, lo[i])
        if key(up) in cache and key(down) in cache and up[i] > down[i]:
            grad[i] = (cache[key(up)] - cache[key(down)]) / ((up[i] - down[i]) * jc)
    theta = np.exp(centre)
    at_lo = centre <= lo + 1e-12
    at_hi = centre >= hi - 1e-12
    at_bound = (bool(at_lo[0] or at_hi[0]), bool(at_lo[1] or at_hi[1]))
    if any(at_bound):
        which = [n for n, b in zip(("Kp", "Td"), at_bound, strict=True) if b]
        message += f"; optimum on the bound of {' and '.join(which)} {bounds}"

    # Final measurement: both gain pairs, with and without sensor noise, same seeds.
    kp = np.array([theta[0], analytic.gain])
    td = np.array([theta[1], analytic.derivative_time])
    sim_d, ana_d = simulate_gains(kw, kp, td, final_seeds, controller_options=ctrl_opts, noise_free=True,
                                  executor=executor)
    reporter.advance()
    diff = ana_d.episode_costs - sim_d.episode_costs
    imp, imp_lo, imp_hi = envs.mean_interval(diff, CONFIDENCE)
    lp = as_linear_plant(ship)
    tuned = PDAutopilot(float(theta[0]), float(theta[1]), rudder_limit=ship.gear.rudder_limit, **ctrl_opts)
    return SimulatedTuningResult(
        method="simulation", plant=lp, controller=tuned, cost=cost(lp, tuned, weight, step),
        start=(analytic.gain, analytic.derivative_time), gradient=grad, at_bound=at_bound, bounds=bounds,
        evaluations=len(cache) + 2, message=message, analytic=analytic, simulated=sim_d,
        analytic_simulated=ana_d, improvement=imp, improvement_low=imp_lo, improvement_high=imp_hi,
        seeds=seeds_, validation_seeds=None if final_seeds is seeds_ else final_seeds, env_kwargs=kw,
        history=tuple(history),
    )


register_method("simulation", tune_by_simulation)
