"""Nomoto's K and T from a zig-zag test's summary figures (the classical zig-zag analysis).

A zig-zag trial is usually reported by its summary figures only: the rudder angle and heading
change (10/10, 20/20), the times of the rudder orders (executes), and the overshoot angles and
the times of the heading extremes (IMO MSC.137(76) 4.2.6 and MSC/Circ.1053 (2002), explanatory
notes, 3.4; the trial's conduct and record as in ITTC Recommended Procedure 7.5-04-02-01,
"Full Scale Manoeuvring Trials" (2017), section on the zig-zag test). Nomoto's analysis
(Nomoto, Taguchi, Honda & Hirano, "On the steering qualities of ships", International
Shipbuilding Progress 4 (1957)) reads K and T of the first-order model
T r' + r = K delta from them:

- K. At a heading extreme r = 0. Integrating the model between two successive extremes a and b,
  T (r_b - r_a) + psi_b - psi_a = K int_a^b delta dt, so

      K = (psi_b - psi_a) / int_a^b delta dt,

  the rudder's integral known from the execute times (a square wave, ramped at the gear's rate
  when that is given). Exact for a first-order ship; the mean over successive pairs of
  extremes is returned as ``K_direct``.
- T. The delay of each extreme after its rudder reversal grows with T. T (with K) is found by
  least squares so that the first-order model, sailing the same zig-zag (:func:`plant.zigzag`,
  the same rudder, change and gear rate), reproduces the recorded overshoot angles, the
  times of the extremes and the execute times.

A ship that is not first order (T2, T3 of the second-order model) gives the equivalent
first-order K and T of that zig-zag, as the trial's own analysis does; ``residual`` says how
far the first-order model is from the record. Directionally unstable ships (T < 0) are not
covered by this analysis: their zig-zag overshoots grow with each reversal.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from ._checks import real_scalar
from .gear import SteeringGear
from .manoeuvres import ZigZagResult, zigzag
from .nomoto import NomotoFirstOrder
from .ship import Ship


@dataclass(frozen=True)
class ZigZagSummary:
    """The summary figures of one zig-zag test (angles rad, times s from the first execute).

    Parameters
    ----------
    rudder : float
        Rudder angle, rad (> 0).
    change : float
        Heading change at which the rudder is reversed, rad (> 0).
    execute_times : sequence of float
        Times of the rudder orders: 0 (the first), then each reversal, increasing; at least three.
    overshoot_angles : sequence of float
        Overshoot angles beyond the change after each reversal, rad (>= 0); at least two.
    overshoot_times : sequence of float
        Times of the heading extremes, s, one per overshoot angle, each after its reversal.
    rudder_rate : float, optional
        Rudder rate of the gear, rad/s (> 0; +inf for an instant rudder). Default +inf.
    """

    rudder: float
    change: float
    execute_times: tuple[float, ...]
    overshoot_angles: tuple[float, ...]
    overshoot_times: tuple[float, ...]
    rudder_rate: float = math.inf

    def __post_init__(self) -> None:
        object.__setattr__(self, "rudder", real_scalar("rudder", self.rudder, positive=True))
        object.__setattr__(self, "change", real_scalar("change", self.change, positive=True))
        object.__setattr__(self, "rudder_rate", real_scalar("rudder_rate", self.rudder_rate, positive=True,
                                                            allow_inf=True))
        for name in ("execute_times", "overshoot_angles", "overshoot_times"):
            try:
                values = tuple(real_scalar(f"{name}[{i}]", v) for i, v in enumerate(getattr(self, name)))
            except TypeError:
                raise TypeError(f"{name} must be a sequence of real numbers, got "
                                f"{getattr(self, name)!r}") from None
            object.__setattr__(self, name, values)
        ex, ang, tim = self.execute_times, self.overshoot_angles, self.overshoot_times
        if len(ex) < 3 or ex[0] != 0.0 or any(b <= a for a, b in itertools.pairwise(ex)):
            raise ValueError("execute_times must start at 0 and increase, with at least three orders, "
                             f"got {ex!r}")
        if len(ang) < 2 or len(tim) != len(ang):
            raise ValueError(f"overshoot_angles and overshoot_times must have the same length >= 2, got "
                             f"{len(ang)} and {len(tim)}")
        if len(ex) < len(ang) + 1:
            raise ValueError(f"each overshoot needs its reversal: {len(ang)} overshoots but only "
                             f"{len(ex) - 1} reversals in execute_times")
        if any(a < 0.0 for a in ang):
            raise ValueError(f"overshoot_angles must be >= 0, got {ang!r}")
        for i, t in enumerate(tim):
            if not ex[i + 1] < t:
                raise ValueError(f"overshoot_times[{i}] = {t!r} s must come after its reversal at "
                                 f"execute_times[{i + 1}] = {ex[i + 1]!r} s")

    @classmethod
    def from_result(cls, result: ZigZagResult, rudder_rate: float = math.inf) -> ZigZagSummary:
        """The summary figures of a :func:`plant.zigzag` result (the overshoots it reached).

        Parameters
        ----------
        result : plant.ZigZagResult
        rudder_rate : float, optional
            The gear's rudder rate, rad/s (default +inf).

        Returns
        -------
        ZigZagSummary
        """
        if not isinstance(result, ZigZagResult):
            raise TypeError(f"result must be a plant.ZigZagResult, got {type(result).__name__}")
        ok = [i for i, a in enumerate(result.overshoots) if math.isfinite(a)]
        n = len(ok)
        return cls(result.rudder, result.change, tuple(result.execute_times[: n + 1]),
                   tuple(result.overshoots[:n]), tuple(result.overshoot_times[:n]), rudder_rate)

    def rudder_integral(self, t0: float, t1: float) -> float:
        """int_{t0}^{t1} delta dt, rad s, of the square-wave rudder (ramped at rudder_rate)."""
        t = np.linspace(t0, t1, 20001)
        return float(np.trapezoid(self._rudder(t), t))

    def _rudder(self, t: np.ndarray) -> np.ndarray:
        delta = np.zeros_like(t)
        level = 0.0
        for i, te in enumerate(self.execute_times):
            target = self.rudder if i % 2 == 0 else -self.rudder
            if math.isinf(self.rudder_rate):
                moved = np.where(t >= te, target, np.nan)
            else:
                ramp = level + np.sign(target - level) * self.rudder_rate * (t - te)
                reached = np.where(target > level, np.minimum(ramp, target), np.maximum(ramp, target))
                moved = np.where(t >= te, reached, np.nan)
            delta = np.where(np.isnan(moved), delta, moved)
            level = target
        return delta


@dataclass(frozen=True)
class ZigZagNomoto:
    """K and T from a zig-zag's summary figures.

    Parameters
    ----------
    model : NomotoFirstOrder
        The first-order model fitted to the summary (K 1/s, T s).
    K_direct : float
        Nomoto's K from successive heading extremes and the rudder integral between them, 1/s.
    residual : dict of str to float
        RMS misfit of the fitted model: "overshoot" (rad), "time" (s: extremes and executes).
    summary : ZigZagSummary
        The figures analysed.
    """

    model: NomotoFirstOrder
    K_direct: float
    residual: dict[str, float]
    summary: ZigZagSummary

    @property
    def K(self) -> float:
        """Rudder gain K, 1/s."""
        return self.model.K

    @property
    def T(self) -> float:
        """Time constant T, s."""
        return self.model.T


def _extreme_headings(s: ZigZagSummary) -> list[float]:
    """Headings at the extremes: +(change + os_1), -(change + os_2), ..."""
    return [(1.0 if i % 2 == 0 else -1.0) * (s.change + a) for i, a in enumerate(s.overshoot_angles)]


def nomoto_from_zigzag(summary: ZigZagSummary, like: Ship | None = None) -> ZigZagNomoto:
    """Nomoto's K and T from a zig-zag's summary figures (module docstring: the method).

    Parameters
    ----------
    summary : ZigZagSummary
        The test's figures.
    like : plant.Ship, optional
        The ship whose zig-zag is sailed to fit T (only its steering is replaced, and its gear by
        an unlimited one moving at the summary's rudder rate; L/U sets plant.zigzag's time
        limit). Default: the Mariner preset's hull.

    Returns
    -------
    ZigZagNomoto
        The fitted first-order model (K 1/s, T s), the direct estimate of K (1/s) and the RMS
        misfit of the fit (rad, s).

    Raises
    ------
    ValueError
        When the figures imply no positive K (the extremes do not follow the rudder) or the fit
        does not converge.
    """
    if not isinstance(summary, ZigZagSummary):
        raise TypeError(f"summary must be a plant.ZigZagSummary, got {type(summary).__name__}")
    if like is None:
        from . import presets

        like = presets.get("mariner")
    elif not isinstance(like, Ship):
        raise TypeError(f"like must be a plant.Ship or None, got {type(like).__name__}")
    psi = _extreme_headings(summary)
    ks = []
    for i in range(len(psi) - 1):
        ta, tb = summary.overshoot_times[i], summary.overshoot_times[i + 1]
        area = summary.rudder_integral(ta, tb)
        if area != 0.0:
            ks.append((psi[i + 1] - psi[i]) / area)
    k_direct = float(np.mean(ks)) if ks else math.nan
    if not k_direct > 0.0:
        raise ValueError(f"the zig-zag's figures give K = {k_direct!r}: the heading extremes must follow the "
                         "rudder (overshoot angles >= 0 at times after each reversal)")
    gear = SteeringGear(rudder_limit=math.inf, rate_limit=summary.rudder_rate, time_constant=0.0)
    n = len(summary.overshoot_angles)
    scale_t = summary.execute_times[2] - summary.execute_times[1]

    def misfit(x: np.ndarray) -> np.ndarray:
        steering = NomotoFirstOrder(K=float(np.exp(x[0])), T=float(np.exp(x[1])))
        ship = dataclasses.replace(like, steering=steering, gear=gear)
        z = zigzag(ship, summary.rudder, summary.change, dt=min(1.0, 0.01 * scale_t), overshoots=max(n, 3),
                   max_time=10.0 * summary.overshoot_times[-1])
        ang = np.array(z.overshoots[:n]) - np.array(summary.overshoot_angles)
        tim = np.array(z.overshoot_times[:n]) - np.array(summary.overshoot_times)
        ex = np.array(z.execute_times[1 : n + 1]) - np.array(summary.execute_times[1 : n + 1])
        out = np.concatenate([ang / summary.change, tim / scale_t, ex / scale_t])
        return np.where(np.isfinite(out), out, 10.0)

    t0 = max(summary.overshoot_times[0] - summary.execute_times[1], 1e-3) * 2.0
    best = None
    for t_start in (t0, 0.3 * t0, 3.0 * t0):  # further starts only if the first leaves a misfit
        sol = scipy.optimize.least_squares(misfit, np.log([k_direct, t_start]), method="lm", x_scale=1.0)
        if best is None or sol.cost < best.cost:
            best = sol
        if best.cost < 1e-6:
            break
    model = NomotoFirstOrder(K=float(np.exp(best.x[0])), T=float(np.exp(best.x[1])))
    f = misfit(best.x)
    resid = {"overshoot": float(np.sqrt(np.mean((f[:n] * summary.change) ** 2))),
             "time": float(np.sqrt(np.mean((f[n:] * scale_t) ** 2)))}
    return ZigZagNomoto(model, k_direct, resid, summary)
