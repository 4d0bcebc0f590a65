"""Checks of a tuned loop: closed-loop poles, frequency-domain margins and step-response figures.

The optimum of J is checked in the frequency domain
(closed-loop resonance peak Mr, gain and phase margins) and by the step
response (overshoot, rise and settling time, peak rudder).

- Margins: python-control's ``stability_margins`` on the loop gain
  ``L(s) = C(s) Gear(s) G(s)`` (autopilot/control/loop.py), broken at the rudder.
- Mr: the peak over frequency of ``|T(j w)|``, ``T = L / (1 + L)`` the
  complementary sensitivity (python-control ``feedback(L, 1)``), found on a
  logarithmic grid spanning the loop's poles and refined by a bounded scalar
  search (python-control has no H-infinity norm without slycot).
- Step response: the linear closed loop from rest on the old course after a
  course change E (the free response of the loop of
  autopilot/control/loop.py; exact at the samples, computed as python-control's
  initial_response would, see _free_response), its figures from python-control
  ``step_info`` (rise 10-90 %, settling into 2 %), the peak rudder angle and
  rudder rate, and whether they exceed the ship's gear limits (the linear
  loop ignores the limits; a figure beyond them means the real gear would
  saturate and the linear tuning is optimistic for that course change).
  With an ideal gear (no lag) the rudder jumps at t = 0+ to Kp E, so its rate
  is infinite there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import NDArray

from .controller import PDAutopilot
from .cost import DEFAULT_STEP, check_weight_step
from .loop import as_linear_plant, closed_loop, loop_transfer_function

if TYPE_CHECKING:  # python-control is imported where a transfer function is built
    import control

_STEP_SAMPLES = 4001
_SETTLING_DECAYS = 12.0  # simulate for 12 slowest time constants: residue e^-12 ~ 6e-6


@dataclass(frozen=True)
class StepFigures:
    """Step-response figures of a course change (linear loop).

    Parameters
    ----------
    step : float
        Course change E, rad.
    overshoot : float
        Largest heading overshoot as a fraction of E (0.05 = 5 %).
    rise_time : float
        Time from 10 % to 90 % of the course change, s.
    settling_time : float
        Time after which the heading stays within 2 % of E of the new course, s.
    peak_time : float
        Time of the largest heading, s.
    peak_rudder : float
        Largest abs(rudder angle), rad.
    peak_rudder_rate : float
        Largest abs(rudder rate), rad/s (inf with an ideal gear: the rudder jumps at t = 0+).
    rudder_limit, rate_limit : float
        The ship's gear limits, rad and rad/s (inf for a bare Nomoto model).
    saturates_rudder, saturates_rate : bool
        Whether the peak rudder angle / rate exceeds the gear's limit.
    time, heading, rudder : ndarray
        The response itself, s, rad (heading from the old course) and rad.
    """

    step: float
    overshoot: float
    rise_time: float
    settling_time: float
    peak_time: float
    peak_rudder: float
    peak_rudder_rate: float
    rudder_limit: float
    rate_limit: float
    saturates_rudder: bool
    saturates_rate: bool
    time: NDArray[np.float64]
    heading: NDArray[np.float64]
    rudder: NDArray[np.float64]

    @property
    def saturates(self) -> bool:
        """True when the step would reach the gear's angle or rate limit."""
        return self.saturates_rudder or self.saturates_rate


@dataclass(frozen=True)
class LoopAnalysis:
    """Poles, margins, resonance peak and step figures of one closed loop.

    Parameters
    ----------
    stable : bool
        All closed-loop poles in the open left half plane.
    poles : ndarray, complex
        Closed-loop poles, 1/s.
    damping : ndarray
        Damping ratio of each pole, -Re(p) / abs(p).
    natural_frequency : ndarray
        abs(p), rad/s.
    gain_margin : float
        Gain margin of L (ratio; inf if the phase never crosses -180 deg). Below 1
        for a conditionally stable loop (a directionally unstable ship): then a
        gain *reduction* by this factor destabilises it.
    phase_margin : float
        Phase margin of L, rad.
    stability_margin : float
        Smallest distance of L(j w) from -1 (1 / peak sensitivity).
    phase_crossover_frequency, gain_crossover_frequency : float
        Where the gain margin and the phase margin are measured, rad/s (nan if none).
    resonance_peak : float
        Mr = max_w abs(T(j w)), T = L / (1 + L).
    resonance_frequency : float
        Frequency of Mr, rad/s (0 when abs(T) peaks at w = 0).
    step_response : StepFigures or None
        None for an unstable loop.
    """

    stable: bool
    poles: NDArray[np.complex128]
    damping: NDArray[np.float64]
    natural_frequency: NDArray[np.float64]
    gain_margin: float
    phase_margin: float
    stability_margin: float
    phase_crossover_frequency: float
    gain_crossover_frequency: float
    resonance_peak: float
    resonance_frequency: float
    step_response: StepFigures | None

    @property
    def min_damping(self) -> float:
        """Smallest damping ratio of the closed-loop poles."""
        return float(np.min(self.damping))

    @property
    def phase_margin_deg(self) -> float:
        """Phase margin in degrees (for tables)."""
        return math.degrees(self.phase_margin)


def resonance_peak(loop_gain: control.TransferFunction) -> tuple[float, float]:
    """(Mr, w_r): the peak of abs(L / (1 + L)) over w >= 0 and where it lies, rad/s.

    Grid of 2000 log-spaced frequencies spanning 1e-3 times the slowest to 1e3
    times the fastest pole or zero of L / (1 + L), then a bounded scalar
    refinement around the best grid point.

    Parameters
    ----------
    loop_gain : control.TransferFunction
        The loop gain L(s), rad/rad.

    Returns
    -------
    tuple of two floats
        Mr (dimensionless) and the frequency w_r where it lies, rad/s.
    """
    num = np.asarray(loop_gain.num[0][0], dtype=np.float64)
    den = np.asarray(loop_gain.den[0][0], dtype=np.float64)
    den_cl = np.polyadd(den, num)

    def mag(w: NDArray | float) -> NDArray | float:
        s = 1j * np.asarray(w)
        return np.abs(np.polyval(num, s) / np.polyval(den_cl, s))

    roots = np.concatenate([np.roots(den_cl), np.roots(num)]) if num.size > 1 else np.roots(den_cl)
    scale = np.abs(roots[np.abs(roots) > 0])
    lo, hi = (scale.min(), scale.max()) if scale.size else (1.0, 1.0)
    w = np.logspace(math.log10(lo) - 3.0, math.log10(hi) + 3.0, 2000)
    m = mag(w)
    k = int(np.argmax(m))
    m0 = float(mag(0.0)) if den_cl[-1] != 0 else math.inf
    if k == 0:
        return max(m0, float(m[0])), 0.0
    a, b = math.log(w[max(k - 1, 0)]), math.log(w[min(k + 1, w.size - 1)])
    res = scipy.optimize.minimize_scalar(lambda lw: -mag(math.exp(lw)), bounds=(a, b), method="bounded",
                                         options={"xatol": 1e-10})
    best_w, best = math.exp(res.x), float(-res.fun)
    if best < m[k]:
        best_w, best = float(w[k]), float(m[k])
    return best, best_w


def _free_response(a: NDArray[np.float64], x0: NDArray[np.float64], dt: float, n: int
                   ) -> NDArray[np.float64]:
    """States x(k dt), k = 0..n-1, of x' = A x, exact at the samples: x_k = expm(A dt)^k x0.

    Same samples as python-control's initial_response, which steps the
    discretised system sample by sample in Python (some 20 ms for 4000
    samples); here the block of known states is doubled by one matrix product
    with expm(A dt)^m per step, log2(n) products in all (well under 1 ms), so
    that tune() stays fast.
    """
    phi = scipy.linalg.expm(a * dt)
    x = x0[:, np.newaxis]
    power = phi
    while x.shape[1] < n:
        x = np.hstack([x, power @ x])
        power = power @ power
    return x[:, :n]


def step_figures(model: object, controller: PDAutopilot, step: float = DEFAULT_STEP) -> StepFigures:
    """Step-response figures of a course change ``step`` (rad) with the linear loop (module docstring).

    Parameters
    ----------
    model : NomotoFirstOrder, NomotoSecondOrder or plant.Ship
        The ship (a bare Nomoto model has an ideal gear).
    controller : PDAutopilot
        One controller (scalar parameters).
    step : float, optional
        Course change, rad. Default 10 deg.

    Returns
    -------
    StepFigures
        Overshoot, rise, peak and settling times (s), the largest rudder angle (rad) and rate
        (rad/s), and the sampled response.

    Raises
    ------
    ValueError
        If the closed loop is unstable (no step response settles).
    """
    import control

    _, step = check_weight_step(0.0, step)
    lp = as_linear_plant(model)
    loop = closed_loop(lp, controller)
    poles = np.linalg.eigvals(loop.a)
    if not np.all(poles.real < 0):
        raise ValueError(f"closed loop unstable (poles {poles}): no step response figures")
    t_end = _SETTLING_DECAYS / float(np.min(-poles.real))
    t = np.linspace(0.0, t_end, _STEP_SAMPLES)
    rows = [np.eye(loop.n_states)[0], loop.rudder]
    rate_row = loop.rudder_rate
    if rate_row is not None:
        rows.append(rate_row)
    y = np.vstack(rows) @ _free_response(loop.a, loop.x0 * step, t[1] - t[0], t.size)
    heading = step + y[0]
    info = control.step_info(heading / step, t, final_output=1.0)
    rudder = y[1]
    peak_rudder = float(np.max(np.abs(rudder)))
    peak_rate = float(np.max(np.abs(y[2]))) if rate_row is not None else math.inf
    gear = lp.gear
    return StepFigures(
        step=step,
        overshoot=float(info["Overshoot"]) / 100.0,
        rise_time=float(info["RiseTime"]),
        settling_time=float(info["SettlingTime"]),
        peak_time=float(info["PeakTime"]),
        peak_rudder=peak_rudder,
        peak_rudder_rate=peak_rate,
        rudder_limit=gear.rudder_limit,
        rate_limit=gear.rate_limit,
        saturates_rudder=bool(peak_rudder > gear.rudder_limit),
        saturates_rate=bool(peak_rate > gear.rate_limit),
        time=t,
        heading=heading,
        rudder=rudder,
    )


def analyse(model: object, controller: PDAutopilot, step: float = DEFAULT_STEP) -> LoopAnalysis:
    """Poles, margins, Mr and (for a stable loop) step figures of ``model`` under ``controller``.

    Parameters
    ----------
    model : NomotoFirstOrder, NomotoSecondOrder or plant.Ship
        The ship (a bare Nomoto model has an ideal gear).
    controller : PDAutopilot
        One controller (scalar parameters).
    step : float, optional
        Course change for the step figures, rad. Default 10 deg.

    Returns
    -------
    LoopAnalysis
        Poles (rad/s), damping, gain and phase margins (phase rad), Mr and its frequency (rad/s),
        and the step figures.
    """
    import control

    _, step = check_weight_step(0.0, step)
    lp = as_linear_plant(model)
    loop = closed_loop(lp, controller)
    if loop.a.ndim != 2:
        raise ValueError(f"analyse() takes one controller, got parameter shape {controller.shape}")
    poles = np.linalg.eigvals(loop.a)
    stable = bool(np.all(poles.real < 0))
    nat = np.abs(poles)
    damping = np.where(nat > 0, -poles.real / np.where(nat > 0, nat, 1.0), 1.0)
    lgain = loop_transfer_function(lp, controller)
    gm, pm, sm, wpc, wgc, _ = control.stability_margins(lgain)
    mr, wr = resonance_peak(lgain)
    return LoopAnalysis(
        stable=stable,
        poles=poles,
        damping=damping,
        natural_frequency=nat,
        gain_margin=float(gm),
        phase_margin=math.radians(float(pm)),
        stability_margin=float(sm),
        phase_crossover_frequency=float(wpc),
        gain_crossover_frequency=float(wgc),
        resonance_peak=mr,
        resonance_frequency=wr,
        step_response=step_figures(lp, controller, step) if stable else None,
    )
