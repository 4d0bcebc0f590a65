"""Evaluating any policy on the course-keeping co-simulation: the cost J, its parts, the true course error.

A policy is any callable from an observation batch (N, 6) float32 (the layout of
:class:`envs.CourseKeepingEnv`) to an action batch (N, 1) (rudder command as a fraction of the
rudder limit): the PD autopilot's ``PDAutopilot.policy()``, a trained SB3 model through
:func:`envs.sb3.sb3_policy`, or a plain function. :func:`evaluate` runs one episode per seed,
all seeds at once in one :class:`envs.CourseKeepingVectorEnv` (sub-environment i seeded with
``seeds[i]``, so the episode of a seed is the single environment's ``reset(seed=seeds[i])``
episode), and gathers per seed:

- the return (sum of the rewards) and the cost J = int_0^T (e^2 + lambda delta^2) dt split into
  its parts int e^2 dt and int lambda delta^2 dt (the environment's exact per-step integrals,
  the theory page 'The environments' step and reward' (docs/theory/environment.md)), so that J = -return;
- the TRUE course error e = wrap(psi - psi_ref): its RMS over the episode, sqrt(int e^2 dt / T)
  (exact, from the cost integral), its largest magnitude over the samples t = 0, dt, ..., T,
  and in the steady window (the last ``steady_fraction`` of the episode, after the course change)
  its mean (a bias: what a compass-trusting autopilot leaves at the deviation) and RMS;
- the mean deviation over the same window (magnetic minus compass heading of the level
  compass), to set beside the steady error: a PD that holds the compass course has
  steady e = deviation.

:meth:`Evaluation.cost_interval` gives a Student-t confidence interval on the mean J over the
seeds (episodes independent: each seed its own scenario, waves and noise), and
:func:`paired_difference` the interval on the mean difference of two policies evaluated on the
same seeds (paired, so the scenario's share of the spread cancels).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from numbers import Integral
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .vector import CourseKeepingVectorEnv

Policy = Callable[[NDArray[np.float32]], ArrayLike]
"""Observation batch (N, 6) float32 -> action batch (N, 1) (or (N,)), fractions of the rudder limit."""

__all__ = ["PANDAS_COLUMNS", "Evaluation", "Policy", "evaluate", "mean_half_width", "mean_interval",
           "paired_difference"]

PANDAS_COLUMNS = ("seed", "return_rad2_s", "cost_rad2_s", "cost_error_rad2_s", "cost_rudder_rad2_s",
                  "true_error_rms_rad", "true_error_max_rad", "steady_error_mean_rad", "steady_error_rms_rad",
                  "steady_deviation_mean_rad")
"""Columns of :meth:`Evaluation.to_pandas`, each named for its quantity and unit (rad2_s: rad^2 s)."""


def import_pandas(user: str) -> Any:
    """pandas, imported for ``user`` (a ``to_pandas`` method), or an ImportError naming the extra.

    Parameters
    ----------
    user : str
        What needs pandas, e.g. "Evaluation.to_pandas", for the message.

    Returns
    -------
    module
        The pandas module.

    Raises
    ------
    ImportError
        When pandas is not installed (it is optional: ``pip install "lubberline[pandas]"``).
    """
    try:
        import pandas
    except ImportError as exc:
        raise ImportError(f'{user} needs pandas, an optional dependency: pip install "lubberline[pandas]" '
                          "(or pip install pandas)") from exc
    return pandas


def _fits_int64(seeds: Sequence[int]) -> bool:
    """True when every seed fits an int64 column (seeds go up to 2**128; larger ones stay Python ints)."""
    return all(0 <= s < 2**63 for s in seeds)


def mean_interval(values: ArrayLike, confidence: float = 0.95) -> tuple[float, float, float]:
    """The mean of ``values`` and its Student-t confidence interval (mean, low, high).

    ``mean +- t_{(1 + confidence)/2, n - 1} s / sqrt(n)`` with s the sample standard deviation
    (ddof 1): the interval for the mean of independent, roughly normal samples. One sample has a
    mean but no spread to estimate: its interval is undefined, (nan, nan), and a caller prints it
    as "undefined" (never as an interval of zero width).

    Parameters
    ----------
    values : array_like, shape (n,)
        At least one finite sample.
    confidence : float, optional
        Coverage, in (0, 1). Default 0.95.

    Returns
    -------
    tuple of three floats
        The mean, and the interval's low and high ends, in the unit of ``values``; the ends are
        nan for one sample.

    Raises
    ------
    ValueError
        No sample, a value that is not finite, or a confidence outside (0, 1).
    """
    mean, half = mean_half_width(values, confidence)
    if math.isnan(half):  # one sample
        return mean, math.nan, math.nan
    return mean, mean - half, mean + half


def mean_half_width(values: ArrayLike, confidence: float = 0.95) -> tuple[float, float]:
    """The mean of ``values`` and the half-width of its Student-t interval (:func:`mean_interval`).

    Parameters
    ----------
    values : array_like, shape (n,)
        At least one finite sample.
    confidence : float, optional
        Coverage, in (0, 1). Default 0.95.

    Returns
    -------
    tuple of two floats
        The mean and ``t_{(1 + confidence)/2, n - 1} s / sqrt(n)``, in the unit of ``values``; the
        half-width is nan for one sample.

    Raises
    ------
    ValueError
        No sample, a value that is not finite, or a confidence outside (0, 1).
    """
    x = np.asarray(values, dtype=np.float64)
    if x.ndim != 1 or x.size < 1:
        raise ValueError(f"values must be a 1-d array of at least 1 sample, got shape {x.shape}")
    if not np.isfinite(x).all():
        raise ValueError("values must be finite, got non-finite entries")
    if isinstance(confidence, bool) or not isinstance(confidence, float | int) or not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be a number in (0, 1), got {confidence!r}")
    import scipy.stats  # here, not at import: environment workers never need it (0.7 s)

    mean = float(x.mean())
    if x.size == 1:
        return mean, math.nan
    t = scipy.stats.t.ppf(0.5 * (1.0 + confidence), x.size - 1)
    return mean, float(t * x.std(ddof=1) / math.sqrt(x.size))


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Per-seed results of :func:`evaluate` (arrays of shape (n,), in the order of ``seeds``).

    Parameters
    ----------
    seeds : tuple of int
        The episodes' seeds, in order.
    returns : ndarray
        Sum of the rewards of each episode (rad^2 s, negative).
    cost_error : ndarray
        int e^2 dt over the episode, rad^2 s (e the TRUE course error).
    cost_rudder : ndarray
        int lambda delta^2 dt, rad^2 s.
    rms_error : ndarray
        RMS true course error over the episode, sqrt(cost_error / duration), rad.
    max_error : ndarray
        Largest abs(e) over the samples t = 0, dt, ..., T, rad.
    steady_error : ndarray
        Mean true course error over the steady window (signed), rad.
    steady_rms : ndarray
        RMS true course error over the steady window's samples, rad.
    steady_deviation : ndarray
        Mean deviation over the steady window, rad (east positive).
    duration : float
        Episode length T, s.
    steady_start : float
        Start of the steady window, s.
    weight : float
        lambda of the cost.
    trajectories : dict
        With ``record=True``: arrays (steps + 1, n) ``time``, ``true_error``, ``compass_error``,
        ``deviation``, ``rudder`` at the samples (rad, s); else empty.
    """

    seeds: tuple[int, ...]
    returns: NDArray[np.float64]
    cost_error: NDArray[np.float64]
    cost_rudder: NDArray[np.float64]
    rms_error: NDArray[np.float64]
    max_error: NDArray[np.float64]
    steady_error: NDArray[np.float64]
    steady_rms: NDArray[np.float64]
    steady_deviation: NDArray[np.float64]
    duration: float
    steady_start: float
    weight: float
    trajectories: dict[str, NDArray[np.float64]] = field(default_factory=dict, repr=False)

    @property
    def cost(self) -> NDArray[np.float64]:
        """J of each episode, cost_error + cost_rudder, rad^2 s (equals -returns up to rounding)."""
        return self.cost_error + self.cost_rudder

    @property
    def mean_cost(self) -> float:
        """Mean J over the seeds, rad^2 s."""
        return float(self.cost.mean())

    @property
    def mean_return(self) -> float:
        """Mean return over the seeds."""
        return float(self.returns.mean())

    def cost_interval(self, confidence: float = 0.95) -> tuple[float, float]:
        """Student-t confidence interval (low, high) on the mean J; (nan, nan) for one seed."""
        _, low, high = mean_interval(self.cost, confidence)
        return low, high

    def to_pandas(self) -> Any:
        """The per-seed results as a pandas DataFrame: one row per episode, units in the column names.

        Columns (in the order of ``envs.evaluation.PANDAS_COLUMNS``): ``seed``, ``return_rad2_s``,
        ``cost_rad2_s`` (J), ``cost_error_rad2_s``, ``cost_rudder_rad2_s``, ``true_error_rms_rad``,
        ``true_error_max_rad``, ``steady_error_mean_rad``, ``steady_error_rms_rad``,
        ``steady_deviation_mean_rad``. The evaluation's constants are in ``DataFrame.attrs``:
        ``duration_s``, ``steady_start_s`` and ``weight`` (lambda, dimensionless).

        Returns
        -------
        pandas.DataFrame
            One row per seed, in the order of ``seeds``.

        Raises
        ------
        ImportError
            When pandas is not installed (it is optional: ``pip install "lubberline[pandas]"``).
        """
        pd = import_pandas("Evaluation.to_pandas")
        values = (np.asarray(self.seeds, dtype=np.int64) if _fits_int64(self.seeds) else list(self.seeds),
                  self.returns, self.cost, self.cost_error, self.cost_rudder, self.rms_error, self.max_error,
                  self.steady_error, self.steady_rms, self.steady_deviation)
        frame = pd.DataFrame(dict(zip(PANDAS_COLUMNS, values, strict=True)))
        frame.attrs.update(duration_s=self.duration, steady_start_s=self.steady_start, weight=self.weight)
        return frame

    def summary(self, name: str = "policy", confidence: float = 0.95) -> str:
        """One line for people: mean J with its interval, its parts, the true-error statistics (deg)."""
        j = self.mean_cost
        if len(self.seeds) >= 2:
            low, high = self.cost_interval(confidence)
            ci = f" [{100 * confidence:g}% CI {low:.4g}, {high:.4g}]"
        else:
            ci = ""
        d = np.degrees
        return (f"{name}: J = {j:.4g}{ci} rad^2 s (int e^2 {self.cost_error.mean():.4g}, int lambda delta^2 "
                f"{self.cost_rudder.mean():.4g}); true error RMS {d(self.rms_error).mean():.3f} deg, max "
                f"{d(self.max_error).mean():.2f} deg, steady mean |e| "
                f"{d(np.abs(self.steady_error)).mean():.3f} deg beside mean |deviation| "
                f"{d(np.abs(self.steady_deviation)).mean():.3f} deg "
                f"({len(self.seeds)} seeds)")


def paired_difference(a: Evaluation, b: Evaluation, confidence: float = 0.95) -> tuple[float, float, float]:
    """Mean of J_a - J_b over the common seeds and its paired Student-t interval (mean, low, high).

    Both evaluations must have the same seeds in the same order (so episode i of each had the
    same scenario, waves and sensor noise draws at its reset).

    Parameters
    ----------
    a, b : Evaluation
        Two policies' evaluations on the same seeds.
    confidence : float, optional
        Coverage, in (0, 1). Default 0.95.

    Returns
    -------
    tuple of three floats
        Mean of J_a - J_b and its interval's low and high ends, rad^2 s.
    """
    if not isinstance(a, Evaluation) or not isinstance(b, Evaluation):
        raise TypeError(f"a and b must be Evaluations, got {type(a).__name__} and {type(b).__name__}")
    if a.seeds != b.seeds:
        raise ValueError("a and b must be evaluated on the same seeds in the same order, got "
                         f"{a.seeds[:5]}... and {b.seeds[:5]}...")
    return mean_interval(a.cost - b.cost, confidence)


def _seeds(seeds: object) -> tuple[int, ...]:
    if isinstance(seeds, str | bytes) or not isinstance(seeds, Sequence | np.ndarray):
        raise TypeError(f"seeds must be a sequence of non-negative ints, got {seeds!r}")
    out = []
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, Integral) or s < 0:
            raise ValueError(f"seeds must be non-negative ints, got {s!r} in {seeds!r}")
        out.append(int(s))
    if not out:
        raise ValueError("seeds must hold at least one seed, got an empty sequence")
    return tuple(out)


def evaluate(policy: Policy, seeds: Sequence[int], *, steady_fraction: float = 0.5, record: bool = False,
             vector_env: type | None = None, **keywords: Any) -> Evaluation:
    """Run ``policy`` for one episode per seed, all seeds batched in one vector environment.

    Parameters
    ----------
    policy : callable
        Observation batch (N, 6) float32 -> actions (N, 1) or (N,). If it has a ``reset()``
        method (a stateful PD policy), that is called first; if its ``reads_info`` is True (a policy
        that follows a turn's reference, autopilot.TurningPolicy) it is called ``policy(obs, info)``.
    seeds : sequence of int
        One episode per seed (non-negative); sub-environment i is seeded with ``seeds[i]``.
    steady_fraction : float, optional
        The steady window is the last ``steady_fraction`` of the episode, in (0, 1]. Default 0.5
        (the last 300 s of the default 600 s: a course change of up to 45 deg has settled).
    record : bool, optional
        Keep the sampled trajectories (see Evaluation.trajectories).
    vector_env : type, optional
        The native vector environment to run (default :class:`envs.CourseKeepingVectorEnv`; e.g.
        envs.TrackKeepingVectorEnv, whose observations are wider and whose returns also hold the
        cross-track cost: its whole J is ``-Evaluation.returns``).
    **keywords
        The environment's configuration (see envs.CourseKeepingEnv), e.g. ``episode_steps``.

    Returns
    -------
    Evaluation
        Per seed: J and its parts (rad^2 s), the true course error's RMS, maximum and steady values
        (rad), and the recorded trajectories if ``record``.

    Raises
    ------
    TypeError, ValueError
        Bad seeds, steady_fraction or keywords; a policy whose output has the wrong size or is
        not finite.
    """
    if not callable(policy):
        raise TypeError(f"policy must be callable (observations (N, 6) -> actions (N, 1)), got {policy!r}")
    seeds_ = _seeds(seeds)
    if isinstance(steady_fraction, bool) or not isinstance(steady_fraction, float | int) \
            or not 0.0 < steady_fraction <= 1.0:
        raise ValueError(f"steady_fraction must be a number in (0, 1], got {steady_fraction!r}")
    n = len(seeds_)
    env = (CourseKeepingVectorEnv if vector_env is None else vector_env)(num_envs=n, **keywords)
    try:
        return _run(env, policy, seeds_, float(steady_fraction), bool(record))
    finally:
        env.close()


def _run(env: CourseKeepingVectorEnv, policy: Policy, seeds: tuple[int, ...], steady_fraction: float,
         record: bool) -> Evaluation:
    n = env.num_envs
    steps = env.max_episode_steps
    dt = env.config.dt
    duration = steps * dt
    # Samples k = 0..steps at t = k dt; the steady window holds those with k >= first.
    first = min(steps, math.ceil((1.0 - steady_fraction) * steps - 1e-9))
    if callable(getattr(policy, "reset", None)):
        policy.reset()
    obs, info = env.reset(seed=list(seeds))
    returns = np.zeros(n)
    cost_e = np.zeros(n)
    cost_d = np.zeros(n)
    max_e = np.abs(info["true_error"])
    window = 0 >= first
    sum_e = np.where(window, info["true_error"], 0.0)
    sum_e2 = np.where(window, info["true_error"] ** 2, 0.0)
    sum_dev = np.where(window, info["deviation"], 0.0)
    count = np.full(n, 1.0 if window else 0.0)
    keys = ("time", "true_error", "compass_error", "deviation", "rudder")
    traj = {k: [info[k].copy()] for k in keys} if record else {}
    alive = np.ones(n, dtype=np.bool_)
    reads_info = getattr(policy, "reads_info", False) is True
    for k in range(1, steps + 1):
        action = np.asarray(policy(obs, info) if reads_info else policy(obs), dtype=np.float64)
        if action.size != n:
            raise ValueError(f"policy must return {n} actions (shape ({n}, 1)) for observations of shape "
                             f"{obs.shape}, got shape {action.shape}")
        if not np.isfinite(action).all():
            raise ValueError(f"policy returned non-finite actions at step {k}: {action.ravel()[:8]!r}")
        obs, reward, terminated, truncated, info = env.step(action.reshape(n, 1))
        e = info["true_error"]
        cost_e += np.where(alive, info["cost_error"], 0.0)
        cost_d += np.where(alive, info["cost_rudder"], 0.0)
        returns += np.where(alive, reward, 0.0)
        max_e = np.where(alive, np.maximum(max_e, np.abs(e)), max_e)
        if k >= first:
            sum_e += np.where(alive, e, 0.0)
            sum_e2 += np.where(alive, e * e, 0.0)
            sum_dev += np.where(alive, info["deviation"], 0.0)
            count += alive
        if record:
            for key in keys:
                traj[key].append(info[key].copy())
        alive &= ~(np.asarray(terminated) | np.asarray(truncated))
    if alive.any():  # cannot happen: the env truncates at max_episode_steps
        raise RuntimeError(f"episodes of seeds {np.asarray(seeds)[alive][:5]} did not end after {steps} "
                           "steps")
    count = np.maximum(count, 1.0)
    return Evaluation(
        seeds=seeds, returns=returns, cost_error=cost_e, cost_rudder=cost_d,
        rms_error=np.sqrt(cost_e / duration), max_error=max_e, steady_error=sum_e / count,
        steady_rms=np.sqrt(sum_e2 / count), steady_deviation=sum_dev / count, duration=duration,
        steady_start=first * dt, weight=env.config.weight,
        trajectories={k: np.array(v) for k, v in traj.items()},
    )
