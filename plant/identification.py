"""Identifying a ship's Nomoto steering model from a sea trial, by output-error least squares.

Method (output error). The model is simulated with the *measured* rudder angle, from each
run's own initial heading and rate of turn, and its heading (and rate of turn, when the trial
measured it) is compared with the measured record; scipy.optimize.least_squares minimises

    sum over runs and samples of  ((psi_model - psi_meas) / s_psi)^2 + ((r_model - r_meas) / s_r)^2

over the model's parameters, a constant rudder offset delta_0 (weather helm, propeller
asymmetry: the hull feels delta + delta_0) and the runs' initial heading and rate. The noise
levels s_psi, s_r weight the two signals; they start from a model-free estimate (the second
differences of each record) and are then re-estimated from the residuals and the fit repeated
(two passes), so neither signal's unit decides the fit. The parameter covariance is
``s^2 (J^T J)^-1`` at the optimum (J the Jacobian of the weighted residuals, s^2 their variance
per degree of freedom): the Gauss-Newton covariance, valid when the residuals are white
measurement noise (Ljung, System Identification: Theory for the User, 2nd ed. (1999), ch. 9;
Astrom & Kallstrom, "Identification of ship steering dynamics", Automatica 12 (1976) 9-22,
where this output-error fit of Nomoto models to ship trials is worked out). Coloured residuals
(waves, unmodelled dynamics) make it too small.

Simulation. Linear models (first and second order) are the exact discrete-time transfer
function of the model's own state space (``linear_coefficients``) for a rudder that varies
linearly between samples (a first-order hold: scipy.signal.cont2discrete, method "foh"),
filtered with scipy.signal.lfilter; on a plant.simulate record this reproduces plant.step to
rounding. The Norrbin model is stepped by plant.step itself (a batch of the candidate ships,
one per Jacobian column), whose hull also sees the rudder linear between samples. Samples must
lie on a uniform grid per run; missing samples (whole steps) are allowed.

Start values (equation error). Integrating the model along the record turns it into a linear
regression: for first order T (r - r_0) + n1 (psi - psi_0) + n3 int r^3 = K int delta + K delta_0 t,
for second order the same equation integrated twice. Least squares on these gives K, T (T1,
T2, T3), n3 and K delta_0 without any simulation; they are biased by noise in r (errors in the
regressors), which the output-error fit then removes.

Models: "first-order" (K, T), "second-order" (K, T1, T2, T3; T1 and T2 enter symmetrically,
T1 is named the one of larger magnitude), "norrbin" (K, T, n3 with n1
fixed: 1 for a directionally stable ship, -1 for an unstable one). A parameter the trial does
not excite (its relative standard error above 50 %, or a correlation with another above 0.995)
raises a :class:`PoorlyExcitedTrialWarning` and is listed in the result's ``warnings``, as
when a trial of a first-order-like ship cannot separate T2 from T3.
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.integrate
import scipy.optimize
from numpy.typing import NDArray

from ._checks import real_scalar
from .dynamics import Forcing, ShipBatch, initial_state, step
from .gear import SteeringGear
from .nomoto import NomotoFirstOrder, NomotoSecondOrder
from .ship import Ship
from .trial import Trial

# scipy.signal (about a second to import, scipy.stats with it) is imported inside the functions that
# use it: every environment worker imports plant, and none identifies a ship.

FloatArray = NDArray[np.float64]

MODELS = ("first-order", "second-order", "norrbin")
"""The model structures :func:`identify` fits."""

MODEL_PARAMETERS = {"first-order": ("K", "T"), "second-order": ("K", "T1", "T2", "T3"),
                    "norrbin": ("K", "T", "n3")}
"""Names of each model's steering parameters (K in 1/s, time constants in s, n3 in s^2)."""

RELATIVE_ERROR_LIMIT = 0.5
"""A parameter whose standard error exceeds this fraction of its value is reported as not excited."""

CORRELATION_LIMIT = 0.995
"""Two parameters more correlated than this are reported as not separated by the trial."""

GRID_TOLERANCE = 1e-3
"""Largest deviation of a sample time from the run's uniform grid, as a fraction of the step."""

MAX_GRID_FILL = 10
"""Largest ratio of a run's grid steps to its samples: a run mostly gap is not one manoeuvre (and a
lone sample far away, t = 1e9 s say, would make a grid of a billion steps)."""

MAX_SAMPLE_STEP = 60.0
"""Longest median sample step, s: a ship's steering (time constants of 5 to 300 s) is not seen by
samples further apart; a longer step is a time in ms or a record of something else."""

MAX_FIT_SIZE = 10_000_000
"""Largest residuals x parameters of a fit: the Jacobian, its copies in the solver and the outputs of
the perturbed simulations take some 150 bytes each at the peak (1.5 GB here); a longer record is
refused rather than exhausting the memory."""

RATE_UNIT_TOLERANCE = 3.0
"""A measured rate further than this factor from the heading's derivative is in the wrong unit (57.3
for deg/s given as rad/s, 60 for a rate per minute)."""

_PASSES = 2
_RESIDUAL_CAP = 1e8
"""Largest weighted residual (in weights, i.e. noise standard deviations): a wild candidate's larger or
non-finite errors count as this, so that the least-squares cost stays finite and comparable."""
_FOH_GEAR = SteeringGear(rudder_limit=math.inf, rate_limit=1e9, time_constant=0.0)
"""A gear that follows the measured rudder exactly, so that plant.step's hull sees it linear between
samples (a finite rate limit selects plant.step's first-order hold; 1e9 rad/s never binds)."""


class PoorlyExcitedTrialWarning(UserWarning):
    """The trial determines some model parameters only barely (or not at all)."""


# ============================================================================ the result
@dataclass(frozen=True, eq=False)
class IdentificationResult:
    """The identified steering model and how well the trial determined it.

    Parameters
    ----------
    model : NomotoFirstOrder or NomotoSecondOrder
        The identified model, usable wherever plant's models are (a plant.Ship's steering).
    structure : str
        "first-order", "second-order" or "norrbin".
    names : tuple of str
        Names of all fitted parameters: the model's, "rudder_offset" (if fitted), then per run
        "heading0[run]" and "rate0[run]".
    parameters : ndarray
        Their values (SI: 1/s, s, s^2, rad, rad/s).
    covariance : ndarray, shape (p, p)
        Their covariance.
    residuals : dict of str to ndarray
        "heading" (rad) and, when measured, "rate" (rad/s): model minus measurement per sample.
    fit_percent : dict of str to float
        Per signal, 100 (1 - norm(y - y_model) / norm(y - mean_run(y))): 100 % a perfect fit (the
        normalised-RMSE fit of Ljung's System Identification Toolbox, ``compare``).
    noise_std : dict of str to float
        The weights' noise levels s_psi (rad), s_r (rad/s) after the last pass: the residual RMS.
    start : dict of str to float
        The equation-error start values of the model parameters (and rudder offset).
    conditions : dict
        The trial's conditions (:meth:`Trial.conditions`).
    warnings : tuple of str
        Parameters the trial did not excite, and other cautions.
    cost : float
        Final sum of squared weighted residuals.
    dof : int
        Degrees of freedom: residuals minus parameters.
    n1 : float
        The Norrbin linear coefficient held fixed (1 unless an unstable Norrbin fit).
    fitted : dict of str to ndarray
        The model's simulated "heading" (rad) and "rate" (rad/s) at the trial's samples.
    trial : Trial
        The trial fitted.
    """

    model: NomotoFirstOrder | NomotoSecondOrder
    structure: str
    names: tuple[str, ...]
    parameters: FloatArray
    covariance: FloatArray
    residuals: dict[str, FloatArray]
    fit_percent: dict[str, float]
    noise_std: dict[str, float]
    start: dict[str, float]
    conditions: dict
    warnings: tuple[str, ...]
    cost: float
    dof: int
    n1: float
    fitted: dict[str, FloatArray] = field(repr=False)
    trial: Trial = field(repr=False)

    @property
    def standard_errors(self) -> FloatArray:
        """Standard error of each parameter (square roots of the covariance's diagonal)."""
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))

    def value(self, name: str) -> float:
        """A fitted parameter by name (SI units)."""
        return float(self.parameters[self._index(name)])

    def std(self, name: str) -> float:
        """The standard error of a fitted parameter by name (SI units)."""
        return float(self.standard_errors[self._index(name)])

    def _index(self, name: str) -> int:
        if name not in self.names:
            raise KeyError(f"no parameter {name!r}; fitted: {', '.join(self.names)}")
        return self.names.index(name)

    @property
    def model_names(self) -> tuple[str, ...]:
        """The steering model's parameter names (and "rudder_offset" when fitted)."""
        return tuple(n for n in self.names if not n.startswith(("heading0[", "rate0[")))

    def interval(self, name: str, level: float = 0.95) -> tuple[float, float]:
        """The normal-approximation confidence interval of a parameter at ``level`` (0 < level < 1)."""
        level = real_scalar("level", level, positive=True)
        if not level < 1.0:
            raise ValueError(f"level must lie in (0, 1), got {level!r}")
        import scipy.stats

        z = float(scipy.stats.norm.ppf(0.5 + level / 2.0))
        v, s = self.value(name), self.std(name)
        return v - z * s, v + z * s

    @property
    def rudder_offset(self) -> float:
        """The fitted rudder offset delta_0, rad (0 when not fitted)."""
        return self.value("rudder_offset") if "rudder_offset" in self.names else 0.0

    def correlation(self) -> FloatArray:
        """The parameters' correlation matrix."""
        s = self.standard_errors
        with np.errstate(invalid="ignore", divide="ignore"):
            c = self.covariance / np.outer(s, s)
        return np.where(np.isfinite(c), c, 0.0)

    def ship(self, like: Ship, *, speed: float | None = None, name: str | None = None,
             notes: str | None = None) -> Ship:
        """A plant.Ship with the identified steering, its other parts from ``like``.

        Parameters
        ----------
        like : plant.Ship
            Gear, roll model, hull and length come from it.
        speed : float, optional
            Speed U, m/s; default the trial's mean speed, else ``like``'s.
        name, notes : str, optional
            Default: ``like``'s name with " (identified)", and a note saying what was identified
            and what came from ``like``.

        Returns
        -------
        plant.Ship
        """
        if not isinstance(like, Ship):
            raise TypeError(f"like must be a plant.Ship, got {type(like).__name__}")
        u = self.conditions.get("mean_speed") if speed is None else real_scalar("speed", speed, positive=True)
        u = like.speed if u is None else u
        label = name if name is not None else f"{like.name or 'ship'} (identified)"
        if notes is None:
            parts = ", ".join(f"{n} = {self.value(n):.6g} +- {self.std(n):.2g}" for n in self.model_names)
            notes = (f"Steering identified ({self.structure}, output error) from the trial "
                     f"{self.conditions.get('name') or '(unnamed)'}: {parts} (SI units; rudder offset in "
                     f"rad); fit {', '.join(f'{k} {v:.1f} %' for k, v in self.fit_percent.items())}. "
                     f"Length, gear, roll model and hull taken from {like.name or 'a template ship'!r}, "
                     "not identified.")
        return replace(like, steering=self.model, speed=u, name=label, notes=notes)

    def summary(self) -> str:
        """The fit as a short text: parameters with standard errors, fit per signal, warnings."""
        units = {"K": "1/s", "T": "s", "T1": "s", "T2": "s", "T3": "s", "n3": "s^2", "rudder_offset": "deg"}
        lines = [f"{self.structure} Nomoto model, output-error fit to {self.conditions['samples']} "
                 "samples in "
                 f"{self.conditions['runs']} run(s) ({self.conditions['duration']:g} s)"]
        for n in self.model_names:
            v, s = self.value(n), self.std(n)
            if n == "rudder_offset":
                v, s = math.degrees(v), math.degrees(s)
            lines.append(f"  {n:<14} {v:+12.6g} +- {s:.3g} {units.get(n, '')}")
        lines.append("  fit: " + ", ".join(f"{k} {v:.2f} %" for k, v in self.fit_percent.items())
                     + "   residual RMS: heading "
                     + f"{math.degrees(self.noise_std['heading']):.3g} deg"
                     + (f", rate {math.degrees(self.noise_std['rate']):.3g} deg/s" if "rate" in self.noise_std
                        else ""))
        lines += [f"  warning: {w}" for w in self.warnings]
        return "\n".join(lines)


# ============================================================================ the grid
@dataclass(frozen=True)
class _Run:
    """One run on its uniform grid."""

    t: FloatArray  # sample times, s (from the run's start)
    index: NDArray[np.intp]  # grid index of each sample
    step: float  # grid step, s
    rudder: FloatArray  # measured rudder on the grid (linear between samples), rad
    heading: FloatArray  # measured, at the samples
    rate: FloatArray | None
    label: int


def _grid(trial: Trial) -> list[_Run]:
    runs = []
    for sl, label in zip(trial.run_slices(), trial.runs, strict=True):
        t = trial.time[sl] - trial.time[sl][0]
        h = float(np.median(np.diff(t)))
        k = t / h
        if k[-1] > MAX_GRID_FILL * t.size + 100:
            raise ValueError(f"run {label} spans {t[-1]:g} s, {k[-1]:.3g} steps of {h:g} s, for only "
                             f"{t.size} samples: more than {MAX_GRID_FILL} steps per sample is mostly gap "
                             "(a time far off, or a gap that should start a new run: "
                             "plant.trial.split_at_gaps)")
        index = np.round(k).astype(np.intp)
        if np.any(np.abs(k - index) > GRID_TOLERANCE):
            i = int(np.argmax(np.abs(k - index) > GRID_TOLERANCE))
            raise ValueError(f"trial.time must be sampled on a uniform grid in each run (gaps of whole steps "
                             f"allowed): run {label} has step {h:g} s but sample {i} lies at {t[i]:g} s "
                             f"from the run's start")
        grid_t = h * np.arange(index[-1] + 1)
        rudder = np.interp(grid_t, h * index, trial.rudder[sl])
        rate = None if trial.rate is None else trial.rate[sl]
        runs.append(_Run(h * index, index, h, rudder, trial.heading[sl], rate, label))
    return runs


# ============================================================================ simulation
def _steering(structure: str, theta: FloatArray, n1: float) -> NomotoFirstOrder | NomotoSecondOrder:
    if structure == "first-order":
        return NomotoFirstOrder(K=theta[0], T=theta[1])
    if structure == "second-order":
        return NomotoSecondOrder(K=theta[0], T1=theta[1], T2=theta[2], T3=theta[3])
    return NomotoFirstOrder(K=theta[0], T=theta[1], n1=n1, n3=theta[2])


@functools.lru_cache(maxsize=256)
def _discrete(model: NomotoFirstOrder | NomotoSecondOrder, h: float) -> tuple:
    """The model's first-order-hold discretisation for step h: (ad, dd column, num of rudder -> psi, r, den).

    scipy's foh realisation has the state w = x - M u, output y = w + M u; with C = I and D = 0 it
    returns M as dd. Cached: the Jacobian's columns for the offset and initial state share it.
    """
    import scipy.signal  # lazily: see the imports
    a, b = model.linear_coefficients
    n = a.shape[0]
    ad, bd, _, dd, _ = scipy.signal.cont2discrete((a, b, np.eye(n), np.zeros((n, 1))), h, method="foh")
    num_u, den = scipy.signal.ss2tf(ad, bd, np.eye(n)[:2], np.zeros((2, 1)))
    return ad, dd[:, 0], num_u, den


def _simulate_linear(model: NomotoFirstOrder | NomotoSecondOrder, run: _Run, offset: float, psi0: float,
                     r0: float) -> tuple[FloatArray, FloatArray]:
    """Heading and rate on the grid: the model's exact first-order-hold discrete transfer functions."""
    import scipy.signal  # lazily: see the imports
    ad, m, num_u, den = _discrete(model, run.step)
    n = ad.shape[0]
    u = run.rudder + offset
    x0 = np.zeros(n)
    x0[0], x0[1] = psi0, r0
    if isinstance(model, NomotoSecondOrder):  # start with r' = 0, as plant.initial_state does
        x0[2] = -model.K * model.T3 / (model.T1 * model.T2) * u[0]
    w0 = x0 - m * u[0]
    impulse = np.zeros(u.size + 1)
    impulse[0] = 1.0
    free = [scipy.signal.lfilter(num @ w0, den, impulse)[1:] for num in _free_numerators(model, run.step)]
    psi = scipy.signal.lfilter(num_u[0], den, u) + free[0] + m[0] * u
    r = scipy.signal.lfilter(num_u[1], den, u) + free[1] + m[1] * u
    return psi, r


@functools.lru_cache(maxsize=256)
def _free_numerators(model: NomotoFirstOrder | NomotoSecondOrder, h: float) -> FloatArray:
    """(2, n + 1, n): numerators of the heading and rate rows of ad^k w0 (the free response), per w0_j.

    The free response from w0 is the impulse response (delayed by one step) of the system (ad, w0,
    C), whose transfer function's numerator, det(zI - ad + w0 c) - det(zI - ad), is linear in w0:
    column j is the numerator for the unit state e_j. Small and cached; the response itself is
    filtered for each call (a cached response per model would hold a record's length for each of
    the fit's many candidate models).
    """
    ad, _, _, den = _discrete(model, h)
    n = ad.shape[0]
    out = np.empty((2, den.size, n))
    for j in range(n):
        for row in range(2):
            out[row, :, j] = np.poly(ad - np.outer(np.eye(n)[j], np.eye(n)[row])) - den
    out.setflags(write=False)
    return out


def _simulate_batch(models: list[NomotoFirstOrder], run: _Run, offsets: FloatArray, psi0: FloatArray,
                    r0: FloatArray, like: Ship) -> tuple[FloatArray, FloatArray]:
    """Heading and rate on the grid of N candidate (Norrbin) models at once, by plant.step."""
    ships = [replace(like, steering=m, gear=_FOH_GEAR) for m in models]
    batch = ShipBatch.from_ships(ships, run.step)
    n = len(models)
    state = initial_state(batch, heading=psi0, yaw_rate=r0, rudder=np.full(n, run.rudder[0]))
    forcing = Forcing(np.asarray(offsets, dtype=np.float64), np.zeros(n), np.zeros(n))
    psi = np.full((n, run.rudder.size), np.nan)
    r = np.full_like(psi, np.nan)
    psi[:, 0], r[:, 0] = state.heading, state.yaw_rate
    with np.errstate(all="ignore"):
        for k in range(1, run.rudder.size):
            state = step(batch, state, np.full(n, run.rudder[k]), forcing, check=False)
            if not np.all(np.isfinite(state.yaw_rate)):
                break  # a candidate that diverges: the rest stays NaN, and the fit steps back from it
            psi[:, k], r[:, k] = state.heading, state.yaw_rate
    return psi, r


# ============================================================================ equation error
def _cumulative(y: FloatArray, t: FloatArray) -> FloatArray:
    return scipy.integrate.cumulative_trapezoid(y, t, initial=0.0)


def _rate_estimate(run: _Run) -> FloatArray:
    if run.rate is not None:
        return run.rate
    return np.gradient(run.heading, run.t)


def _equation_error(structure: str, runs: list[_Run], n1: float, offset: bool) -> FloatArray:
    """Start values of the model parameters (and rudder offset) from the integrated model equation."""
    blocks, targets = [], []
    n_runs = len(runs)
    for i, run in enumerate(runs):
        t = run.t
        delta = run.rudder[run.index]
        psi = run.heading - run.heading[0]
        r = _rate_estimate(run)
        i_delta = _cumulative(delta, t)
        intercept = np.zeros((t.size, n_runs))
        intercept[:, i] = 1.0
        if structure == "second-order":
            # T1T2 (r - r0 - r0' t) + (T1 + T2)(psi - psi0 - r0 t) + int psi
            #     = K int int delta + K T3 (int delta - delta(0) t) + K delta0 t^2 / 2
            slope = np.zeros((t.size, n_runs))
            slope[:, i] = t
            cols = [-r, -psi, _cumulative(i_delta, t), i_delta - delta[0] * t]
            if offset:
                cols.append(0.5 * t**2)
            blocks.append(np.column_stack([*cols, slope, intercept]))
            targets.append(_cumulative(psi, t))
        else:
            # T (r - r0) + n1 (psi - psi0) + n3 int r^3 = K int delta + K delta0 t
            cols = [-r, i_delta]
            if structure == "norrbin":
                cols.append(-_cumulative(r**3, t))
            if offset:
                cols.append(t)
            blocks.append(np.column_stack([*cols, intercept]))
            targets.append(n1 * psi)
    design = np.vstack(blocks)
    target = np.concatenate(targets)
    scale = np.maximum(np.max(np.abs(design), axis=0), 1e-300)
    coef = np.linalg.lstsq(design / scale, target, rcond=None)[0] / scale
    if structure == "second-order":
        a1, a2, k, kt3 = coef[:4]
        k_off = coef[4] if offset else 0.0
        disc = a2 * a2 - 4.0 * a1
        if disc > 0.0 and k != 0.0:
            t1, t2 = (a2 + math.sqrt(disc)) / 2.0, (a2 - math.sqrt(disc)) / 2.0
        else:
            t1 = t2 = a2 / 2.0
        t3 = kt3 / k if k != 0.0 else 0.0
        theta = [k, t1, t2, t3]
    else:
        t_, k = coef[0], coef[1]
        theta = [k, t_]
        j = 2
        if structure == "norrbin":
            theta.append(max(coef[2], 0.0))
            j = 3
        k_off = coef[j] if offset else 0.0
    if offset:
        theta.append(k_off / theta[0] if theta[0] != 0.0 else 0.0)
    return np.array(theta, dtype=np.float64)


def _first_order_fallback(theta1: FloatArray, offset: bool) -> FloatArray:
    """A second-order start from a first-order fit (K, T[, offset]): T1 = T + T3 - T2, a lead T3 > T2."""
    k, t_ = theta1[0], theta1[1]
    t2, t3 = 0.05 * abs(t_), 0.1 * abs(t_)
    out = [k, t_ - t2 + t3, t2, t3]
    if offset:
        out.append(theta1[2])
    return np.array(out)


# ============================================================================ the fit
def _noise_floor(y: FloatArray) -> float:
    """A model-free noise level: the second differences of a smooth signal plus white noise have 6 s^2."""
    if y.size < 3:
        return 0.0
    return float(np.std(np.diff(y, 2)) / math.sqrt(6.0))


def _check_excited(structure: str, names: tuple[str, ...], theta: FloatArray, cov: FloatArray,
                   n_model: int) -> list[str]:
    notes = []
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    poor = []
    for i in range(n_model):
        if names[i] == "rudder_offset":
            continue
        if not np.isfinite(se[i]) or se[i] > RELATIVE_ERROR_LIMIT * abs(theta[i]):
            poor.append(f"{names[i]} (standard error {se[i]:.3g}, value {theta[i]:.4g})")
    if poor:
        notes.append(f"the trial does not determine {', '.join(poor)}: relative standard error above "
                     f"{100 * RELATIVE_ERROR_LIMIT:g} %; a richer trial (larger or faster rudder, a "
                     "20/20 zig-zag,"
                     " a pseudo-random rudder) or a simpler model is needed")
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    pairs = []
    for i in range(n_model):
        for j in range(i + 1, n_model):
            if np.isfinite(corr[i, j]) and abs(corr[i, j]) > CORRELATION_LIMIT:
                pairs.append(f"{names[i]} and {names[j]} (correlation {corr[i, j]:+.4f})")
    if pairs:
        notes.append(f"the trial does not separate {', '.join(pairs)}"
                     + (": T2 and T3 nearly cancel, the ship behaves as a first-order one"
                        if structure == "second-order" and any("T2 and T3" in p for p in pairs) else ""))
    return notes


def identify(
    trial: Trial,
    model: str = "first-order",
    *,
    rudder_offset: bool = True,
    n1: float = 1.0,
    like: Ship | None = None,
    start: dict[str, float] | None = None,
) -> IdentificationResult:
    """Fit a Nomoto steering model to a sea trial by output-error least squares.

    Parameters
    ----------
    trial : Trial
        The record (time s, heading rad, rudder rad, optionally rate rad/s and speed m/s).
    model : str, optional
        "first-order" (K 1/s, T s; default), "second-order" (K, T1, T2, T3) or "norrbin"
        (K, T, n3 s^2, with n1 held at ``n1``).
    rudder_offset : bool, optional
        Fit a constant rudder offset delta_0, rad (default True).
    n1 : float, optional
        The Norrbin model's linear coefficient, held fixed: 1 (default, a stable ship) or -1 (a
        directionally unstable ship with T > 0). Only for ``model="norrbin"``.
    like : plant.Ship, optional
        Only for "norrbin": the hull the simulation steps with (plant.step needs a Ship; roll
        does not act on yaw in plant's model, so it does not change the fit). Default: the
        Mariner preset's.
    start : dict, optional
        Start values by name (K, T, ..., rudder_offset) instead of the equation-error ones.

    Returns
    -------
    IdentificationResult
        The fitted model (K 1/s, T s, ...; SI), its parameters' covariance, the residuals (rad,
        rad/s), the fit per signal (%) and the cautions of a poorly excited trial.

    Raises
    ------
    ValueError
        An unknown model, a trial whose rudder never moves, a trial that fails
        :func:`plant.identification.check_trial` (units, excitation), too few samples for the
        number of parameters or too many for :data:`plant.identification.MAX_FIT_SIZE`, samples
        off a uniform grid or mostly gap, a fit that does not converge, or a fit that is not
        believable: standard errors zero or not
        finite, a fit below 0 %, or parameters outside the ranges of
        :func:`plant.ship.check_steering`.
    TypeError
        ``trial`` not a Trial.

    Warns
    -----
    PoorlyExcitedTrialWarning
        When the trial does not determine some parameters (they are also in ``warnings``).
    """
    if not isinstance(trial, Trial):
        raise TypeError(f"trial must be a plant.Trial, got {type(trial).__name__}")
    if not isinstance(model, str) or model not in MODELS:
        raise ValueError(f"model must be one of {list(MODELS)}, got {model!r}")
    if not isinstance(rudder_offset, bool):
        raise TypeError(f"rudder_offset must be a bool, got {rudder_offset!r}")
    n1 = real_scalar("n1", n1, nonzero=True)
    if model != "norrbin" and n1 != 1.0:
        raise ValueError(f"n1 is held fixed only in the norrbin model; got n1={n1!r} with model={model!r}")
    if like is None:
        from . import presets

        like = presets.get("mariner")
    elif not isinstance(like, Ship):
        raise TypeError(f"like must be a plant.Ship or None, got {type(like).__name__}")
    if np.ptp(trial.rudder) < 1e-9:
        raise ValueError(f"the trial's rudder is constant ({math.degrees(trial.rudder[0]):g} deg) "
                         "throughout: "
                         "it does not excite the steering; a zig-zag, turning or pseudo-random rudder "
                         "manoeuvre is needed")
    check_trial(trial)
    runs = _grid(trial)
    model_names = MODEL_PARAMETERS[model] + (("rudder_offset",) if rudder_offset else ())
    n_model = len(model_names)
    names = model_names + tuple(f"{kind}0[{run.label}]" for run in runs for kind in ("heading", "rate"))
    signals = ("heading", "rate") if trial.rate is not None else ("heading",)
    n_resid = trial.n * len(signals)
    if n_resid <= 2 * len(names):
        raise ValueError(f"the trial is too short: {trial.n} samples for {len(names)} parameters "
                         f"({', '.join(model_names)} and each run's initial heading and rate)")
    if n_resid * len(names) > MAX_FIT_SIZE:
        raise ValueError(f"the trial is too large to fit in bounded memory: {trial.n} samples in {len(runs)} "
                         f"run(s) give {n_resid} residuals x {len(names)} parameters, more than "
                         f"{MAX_FIT_SIZE:.3g}; fit a part of it, or every k-th sample")

    def split(theta: FloatArray) -> tuple[FloatArray, float, FloatArray, FloatArray]:
        off = theta[n_model - 1] if rudder_offset else 0.0
        init = theta[n_model:].reshape(-1, 2)
        return theta[: len(MODEL_PARAMETERS[model])], off, init[:, 0], init[:, 1]

    def outputs_many(thetas: list[FloatArray]) -> list[list[tuple[FloatArray, FloatArray]]]:
        """Model heading and rate at the samples, per run, for each parameter vector ([] if invalid).

        Norrbin candidates are stepped together, one plant.step batch per run (the Jacobian's
        columns in one pass); linear ones each by their own transfer functions.
        """
        models = []
        for theta in thetas:
            p, *_ = split(theta)
            try:
                models.append(_steering(model, p, n1))
            except ValueError:
                models.append(None)  # a parameter at zero: no model there
        out: list[list] = [[] for _ in thetas]
        valid = [i for i, m in enumerate(models) if m is not None]
        with np.errstate(all="ignore"):  # a wild candidate may overflow: its residuals are capped below
            for i_run, run in enumerate(runs):
                if model == "norrbin" and valid:
                    parts = [split(thetas[i]) for i in valid]
                    psi, r = _simulate_batch([models[i] for i in valid], run, np.array([q[1] for q in parts]),
                                             np.array([q[2][i_run] for q in parts]),
                                             np.array([q[3][i_run] for q in parts]), like)
                    for row, i in enumerate(valid):
                        out[i].append((psi[row, run.index], r[row, run.index]))
                elif model != "norrbin":
                    for i in valid:
                        _, off, psi0, r0 = split(thetas[i])
                        try:
                            psi, r = _simulate_linear(models[i], run, off, psi0[i_run], r0[i_run])
                        except (np.linalg.LinAlgError, ValueError):  # a candidate too wild to discretise
                            psi = r = np.full(run.rudder.size, np.nan)
                        out[i].append((psi[run.index], r[run.index]))
        return out

    def outputs(theta: FloatArray) -> list[tuple[FloatArray, FloatArray]]:
        return outputs_many([theta])[0]

    def weighted(out: list, weights: tuple[float, float]) -> FloatArray:
        if not out:
            return np.full(n_resid, _RESIDUAL_CAP)
        return np.concatenate(_weighted_errors(out, runs, weights))

    def residuals(theta: FloatArray, weights: tuple[float, float]) -> FloatArray:
        return weighted(outputs(theta), weights)

    def jacobian(theta: FloatArray, weights: tuple[float, float], central: bool = False) -> FloatArray:
        """Finite differences of the weighted residuals, every perturbed vector simulated in one pass
        (central differences for the covariance, one-sided where a step back would cross a bound)."""
        steps = (1e-6 if central else 1.5e-8) * np.maximum(np.abs(theta), 1e-3)
        plus = [theta + np.eye(theta.size)[i] * steps[i] for i in range(theta.size)]
        back = [central and theta[i] - steps[i] >= lower[i] for i in range(theta.size)]
        minus = [theta - np.eye(theta.size)[i] * steps[i] for i in range(theta.size) if back[i]]
        outs = outputs_many([theta, *plus, *minus])
        f0 = weighted(outs[0], weights)
        jac = np.empty((f0.size, theta.size))
        k = 1 + theta.size
        for i in range(theta.size):
            fp = weighted(outs[1 + i], weights)
            if back[i]:
                jac[:, i] = (fp - weighted(outs[k], weights)) / (2.0 * steps[i])
                k += 1
            else:
                jac[:, i] = (fp - f0) / steps[i]
        return jac

    # start values
    with np.errstate(all="ignore"):
        eq = _equation_error(model, runs, n1, rudder_offset)
    starts = [eq]
    if start is not None:
        if not isinstance(start, dict) or set(start) - set(model_names):
            raise ValueError(f"start must be a dict with keys from {list(model_names)}, got {start!r}")
        given = eq.copy()
        for k, v in start.items():
            given[model_names.index(k)] = real_scalar(f"start[{k!r}]", v)
        starts = [given]
    elif model == "second-order":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PoorlyExcitedTrialWarning)
            first = identify(trial, "first-order", rudder_offset=rudder_offset, like=like)
        starts.append(_first_order_fallback(first.parameters[: 2 + rudder_offset], rudder_offset))
    init = []
    for run in runs:
        r = _rate_estimate(run)
        init += [float(run.heading[0]), float(np.mean(r[: max(3, min(10, r.size // 10))]))]
    floor_h = max(_noise_floor(run.heading) for run in runs)
    floor_r = max(_noise_floor(run.rate) for run in runs) if trial.rate is not None else 1.0
    scale_h = max(float(np.ptp(trial.heading)), 1e-6)
    scale_r = max(float(np.ptp(trial.rate)), 1e-9) if trial.rate is not None else 1.0
    weights = (max(floor_h, 1e-9 * scale_h), max(floor_r, 1e-9 * scale_r))

    lower = np.full(len(names), -np.inf)
    if model == "norrbin":
        lower[2] = 0.0  # n3 >= 0: large rates damped
    best = None
    for s0 in starts:
        theta = np.concatenate([_valid_start(model, s0, n_model), init])
        w = weights
        sol = None
        for _ in range(_PASSES):
            sol = scipy.optimize.least_squares(residuals, theta, jac=jacobian, args=(w,), x_scale="jac",
                                               method="trf", bounds=(lower, np.inf),
                                               max_nfev=200 * len(theta))
            theta = sol.x
            w = _residual_weights(outputs(theta), runs, w, scale_h, scale_r)
        if best is None or _unweighted(outputs(sol.x), runs, w) < _unweighted(outputs(best[0].x), runs, w):
            best = (sol, w)
    sol, w = best
    if model == "second-order" and abs(sol.x[2]) > abs(sol.x[1]):
        # T1 and T2 enter symmetrically: name T1 the slow (dominant) one, as the presets do
        sol.x[[1, 2]] = sol.x[[2, 1]]
    out = outputs(sol.x)
    if not out or not np.all(np.isfinite(sol.fun)) or sol.status <= 0:
        raise ValueError(f"the output-error fit of the {model} model did not converge ({sol.message}); "
                         "try start values (start=...) or another model")
    # covariance at the optimum with the final weights
    r = residuals(sol.x, w)
    jac = jacobian(sol.x, w, central=True)
    dof = n_resid - sol.x.size
    s2 = float(r @ r) / dof
    try:
        cov = s2 * np.linalg.pinv(jac.T @ jac, rcond=1e-15, hermitian=True)
    except np.linalg.LinAlgError:
        cov = np.full((sol.x.size, sol.x.size), np.inf)
    fitted_psi = np.concatenate([o[0] for o in out])
    fitted_r = np.concatenate([o[1] for o in out])
    residual = {"heading": fitted_psi - trial.heading}
    fitted = {"heading": fitted_psi, "rate": fitted_r}
    if trial.rate is not None:
        residual["rate"] = fitted_r - trial.rate
    fit = {k: _fit_percent(trial, getattr(trial, "heading" if k == "heading" else "rate"), v)
           for k, v in residual.items()}
    noise = {"heading": float(np.sqrt(np.mean(residual["heading"] ** 2)))}
    if "rate" in residual:
        noise["rate"] = float(np.sqrt(np.mean(residual["rate"] ** 2)))
    notes = _check_excited(model, names, sol.x, cov, n_model)
    p, *_ = split(sol.x)
    steering = _steering(model, p, n1)
    _check_believable(model, model_names, sol.x, cov, s2, fit, steering)
    for note in notes:
        warnings.warn(note, PoorlyExcitedTrialWarning, stacklevel=2)
    for arr in (sol.x, cov):
        arr.setflags(write=False)
    return IdentificationResult(
        steering, model, names, sol.x, cov, residual, fit, noise,
        dict(zip(model_names, (float(v) for v in starts[0]), strict=True)), trial.conditions(), tuple(notes),
        float(r @ r), int(dof), n1, fitted, trial)


def check_trial(trial: Trial) -> None:
    """Refuse a trial whose units or excitation cannot give a model (called by :func:`plant.identify`).

    Checks, each a ValueError naming what is wrong and what was expected: the rudder within
    +-90 deg (a rudder angle in degrees given as radians is not), the median sample step at
    most :data:`MAX_SAMPLE_STEP` (a time in ms is not), a heading that changes beyond its noise
    (a constant one excites nothing), and a measured rate within :data:`RATE_UNIT_TOLERANCE`
    of the heading's derivative, of its sign (deg/s or a rate per minute are not rad/s).

    Parameters
    ----------
    trial : Trial
    """
    big = float(np.max(np.abs(trial.rudder)))
    if big > math.pi / 2.0:
        raise ValueError(f"trial.rudder reaches {big:.4g} rad ({math.degrees(big):.4g} deg): a rudder angle "
                         "lies within +-90 deg (pi/2 rad); degrees given as radians?")
    steps = np.concatenate([np.diff(trial.time[sl]) for sl in trial.run_slices()])
    step = float(np.median(steps))
    if step > MAX_SAMPLE_STEP:
        raise ValueError(f"trial.time has a median step of {step:g} s: a ship's steering needs samples at "
                         f"most {MAX_SAMPLE_STEP:g} s apart; time in ms?")
    spread = max(float(np.ptp(trial.heading[sl])) for sl in trial.run_slices())
    noise = max(_noise_floor(trial.heading[sl]) for sl in trial.run_slices())
    if spread <= 10.0 * noise:
        raise ValueError(f"trial.heading hardly changes (over {math.degrees(spread):.3g} deg at most, "
                         f"against a noise of {math.degrees(noise):.3g} deg): the rudder did not turn the "
                         "ship, the trial does not excite its steering")
    if trial.rate is None:
        return
    slopes = []
    for sl in trial.run_slices():
        d = np.gradient(trial.heading[sl], trial.time[sl])
        slopes.append((float(trial.rate[sl] @ d), float(d @ d), float(trial.rate[sl] @ trial.rate[sl])))
    rd, dd, rr = (sum(v) for v in zip(*slopes, strict=True))
    if dd > 0.0 and rr > 0.0 and abs(rd) > 0.5 * math.sqrt(dd * rr):  # rate and derivative correlated
        ratio = rd / dd
        if not 1.0 / RATE_UNIT_TOLERANCE <= ratio <= RATE_UNIT_TOLERANCE:
            raise ValueError(f"trial.rate is {ratio:.3g} times the heading's derivative (least squares): "
                             "the rate must be in rad/s with the heading's sign (57.3: deg/s given as "
                             "rad/s; 60: a rate per minute; negative: the opposite sign)")


def _check_believable(structure: str, model_names: tuple[str, ...], theta: FloatArray, cov: FloatArray,
                      s2: float, fit: dict[str, float],
                      steering: NomotoFirstOrder | NomotoSecondOrder) -> None:
    """Refuse a fit that is not a result: non-finite or (for an imperfect fit) zero standard errors, a
    fit below 0 % or not finite, or a model no ship has (plant.ship.check_steering; a parameter the
    trial did not determine, already warned of, is not held to its range)."""
    from .ship import check_steering

    what = f"the {structure} fit is not believable"
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))[: len(model_names)]
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov[: se.size, : se.size] / np.outer(se, se)
    undetermined = tuple(n for i, n in enumerate(model_names)
                         if se[i] > RELATIVE_ERROR_LIMIT * abs(theta[i])
                         or np.any(np.abs(np.delete(corr[i], i)) > CORRELATION_LIMIT))
    for name, v, e in zip(model_names, theta, se, strict=False):
        if not math.isfinite(e) or (e == 0.0 and s2 > 0.0):
            raise ValueError(f"{what}: {name} = {v:.6g} has a standard error of {e:g}: the trial does not "
                             "determine it (its outputs do not depend on it)")
    for signal, pct in fit.items():
        if not math.isfinite(pct) or pct < 0.0:
            raise ValueError(f"{what}: it fits the {signal} at {pct:.3g} % (worse than its mean): the model "
                             "does not describe this record (units, rudder sign, or a record of something "
                             "else?)")
    try:
        check_steering(steering, skip=undetermined)
    except ValueError as exc:
        raise ValueError(f"{what}: {exc}") from None


def _valid_start(structure: str, theta: FloatArray, n_model: int) -> FloatArray:
    """Move start values off the models' forbidden values (zero K or time constants, negative n3)."""
    out = np.array(theta[:n_model], dtype=np.float64)
    for i in range(len(MODEL_PARAMETERS[structure])):
        if not np.isfinite(out[i]) or abs(out[i]) < 1e-6:
            out[i] = 1e-3 if i == 0 else 10.0
    if structure == "norrbin":
        out[2] = max(out[2], 0.0)
    if structure == "second-order" and abs(out[2] - out[3]) < 1e-3 * max(abs(out[2]), 1.0):
        out[3] = out[2] * 1.5 + 1.0  # a lead equal to a lag cancels it: no gradient in T2 - T3
    return out


def _capped_ratio(error: FloatArray, weight: float) -> FloatArray:
    """``error / weight`` (``weight`` > 0), each capped at +-_RESIDUAL_CAP and a non-finite one set to it.

    The cap is applied to the error before the division (at _RESIDUAL_CAP * weight), so that the
    division cannot overflow: a wild candidate's model output may be near the largest float, and the
    weight of a noise-free trial is some 1e-9 of the signal.
    """
    bound = _RESIDUAL_CAP * weight
    finite = np.isfinite(error)
    return np.where(finite, np.clip(np.where(finite, error, 0.0), -bound, bound) / weight, _RESIDUAL_CAP)


def _weighted_errors(out: list, runs: list[_Run], w: tuple[float, float]) -> list[FloatArray]:
    """The weighted (capped) heading and rate errors of every run, in the residual vector's order."""
    parts = []
    for (psi, r), run in zip(out, runs, strict=True):
        parts.append(_capped_ratio(psi - run.heading, w[0]))
        if run.rate is not None:
            parts.append(_capped_ratio(r - run.rate, w[1]))
    return parts


def _rms(error: FloatArray) -> float:
    """Root mean square of ``error``, computed without overflow (inf if an error is not finite)."""
    scale = float(np.max(np.abs(error))) if error.size else 0.0
    if not math.isfinite(scale):
        return math.inf
    if scale == 0.0:
        return 0.0
    return scale * float(np.sqrt(np.mean((error / scale) ** 2)))


def _residual_weights(out: list, runs: list[_Run], w: tuple[float, float], scale_h: float,
                      scale_r: float) -> tuple[float, float]:
    """The next pass's weights: each signal's RMS error at this pass's optimum (the previous weights if
    that optimum's outputs are not finite)."""
    if not out:
        return w
    eh = _rms(np.concatenate([psi - run.heading for (psi, _), run in zip(out, runs, strict=True)]))
    wh = max(eh, 1e-12 * scale_h) if math.isfinite(eh) else w[0]
    if runs[0].rate is None:
        return (wh, w[1])
    er = _rms(np.concatenate([r - run.rate for (_, r), run in zip(out, runs, strict=True)]))
    return (wh, max(er, 1e-12 * scale_r) if math.isfinite(er) else w[1])


def _unweighted(out: list, runs: list[_Run], w: tuple[float, float]) -> float:
    """Sum of squared weighted errors under ``w`` (the capped ones, as the fit's cost counts them)."""
    if not out:
        return math.inf
    return float(sum(np.sum(part**2) for part in _weighted_errors(out, runs, w)))


def _fit_percent(trial: Trial, measured: FloatArray, residual: FloatArray) -> float:
    spread = np.concatenate([measured[sl] - np.mean(measured[sl]) for sl in trial.run_slices()])
    norm = float(np.linalg.norm(spread))
    if norm == 0.0:
        return math.nan
    return 100.0 * (1.0 - float(np.linalg.norm(residual)) / norm)
