"""Figures of lubberline: PNG files drawn with matplotlib.

Each ``*_figure`` function takes the library's results (SI units and radians, as
everywhere in the API) and returns a :class:`matplotlib.figure.Figure`;
:func:`save` writes it as a PNG. Degrees appear only here, on the axes: this is
the user's edge (SI and radians everywhere else).

The figures are built with matplotlib's object-oriented API on a bare
``Figure`` (no pyplot, so no global figure state and no GUI backend: saving
renders through the Agg canvas whatever backend is configured).

Figures:

- :func:`course_figure`: heading, course error and rudder against time, with
  the compass and true headings (a simulated course change);
- :func:`tuning_figure`: J over (Kp, Td) as a contour with the optimum, and the
  Bode plot of the loop gain with its gain and phase margins;
- :func:`deviation_figure`: a deviation table, its fitted curve and the
  curve's harmonics against compass heading;
- :func:`study_figure`: course error against ordered course (deviation-impact
  study), one line per heading mode.

Every legend stands to the right of its axes, off the data; a dense deviation table (a swing's
log) is drawn with small light markers under the fitted curve.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import control
import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
from numpy.typing import ArrayLike, NDArray

from compass.deviation import DeviationAnalysis

from ..control.cost import CostMap
from ..control.loop import loop_transfer_function
from ..control.tuning import TuningResult
from .outputs import atomic_open

__all__ = [
    "course_figure",
    "deviation_figure",
    "save",
    "study_figure",
    "tuning_figure",
]

_DPI = 110
# Contour levels of J / J_min: tight near the optimum (where the tuning is decided), coarse beyond.
_J_LEVELS = (1.01, 1.02, 1.05, 1.1, 1.2, 1.5, 2.0, 3.0, 5.0)


# A table denser than this is drawn with small, light markers, so that the fitted curve shows through.
_DENSE_POINTS = 100


def _deg(x: ArrayLike) -> NDArray[np.float64]:
    return np.degrees(np.asarray(x, dtype=np.float64))


def _legend_beside(ax, ncol: int = 1) -> None:
    """The axes' legend to the right of its frame, top-aligned: never over the data.

    The constrained layout of every figure here makes room for it (and keeps the axes of a
    column aligned).
    """
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize="small", ncol=ncol)


def save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as a PNG to ``path`` and return the path.

    Raises
    ------
    ValueError
        If ``path`` does not end in ``.png`` (the only format the figures are checked in).
    OSError
        If the file cannot be written (missing directory, no permission).
    """
    p = Path(path)
    if p.suffix.lower() != ".png":
        raise ValueError(f"figure file must end in .png, got {str(path)!r}")
    with atomic_open(p, "wb") as fh:  # a full disk or an interrupt leaves the old figure whole
        fig.savefig(fh, dpi=_DPI, format="png")
    return p


# ----------------------------------------------------------------------------- course change
def course_figure(
    time: ArrayLike,
    ordered_course: ArrayLike,
    true_heading: ArrayLike,
    compass_heading: ArrayLike,
    rudder: ArrayLike,
    *,
    rudder_limit: float | None = None,
    expected_error: float | None = None,
    title: str = "",
) -> Figure:
    """Heading, course error and rudder of one simulated run against time.

    Parameters
    ----------
    time : array_like, shape (n,)
        Time, s.
    ordered_course, true_heading, compass_heading : array_like, shape (n,)
        The ordered course, the ship's true heading and the true heading the
        compass indicates (compass heading plus declination), rad. Headings may
        be continuous (unwrapped) or wrapped; the errors are wrapped here.
    rudder : array_like, shape (n,)
        Rudder angle, rad.
    rudder_limit : float, optional
        The gear's limit, rad, drawn as dashed lines.
    expected_error : float, optional
        A predicted steady true course error, rad (e.g. the deviation at the ordered course),
        drawn as a dashed line on the course-error panel.
    title : str, optional
        Figure title.
    """
    t = np.asarray(time, dtype=np.float64)
    ref, psi, comp = (np.asarray(v, dtype=np.float64)
                      for v in (ordered_course, true_heading, compass_heading))
    # Keep the three headings on one continuous branch near the ordered course, so that a course
    # through north does not jump by 360 deg on the plot.
    ref_c = np.unwrap(ref)
    psi_c = ref_c + _wrap(psi - ref_c)
    comp_c = ref_c + _wrap(comp - ref_c)
    fig = Figure(figsize=(11.5, 8.0), layout="constrained")
    ax_h, ax_e, ax_r = fig.subplots(3, 1, sharex=True, height_ratios=(1.3, 1.0, 1.0))
    # Shift the continuous branch by whole turns so that it reads as a compass does (0 to 360 deg)
    # whenever it stays within one turn.
    lo = float(np.min(_deg(np.concatenate([ref_c, psi_c, comp_c]))))
    hi = float(np.max(_deg(np.concatenate([ref_c, psi_c, comp_c]))))
    shift = 360.0 * math.floor(lo / 360.0)
    if hi - shift >= 360.0:
        shift = 0.0
    ax_h.plot(t, _deg(ref_c) - shift, "k--", lw=1.2, label="ordered course")
    ax_h.plot(t, _deg(psi_c) - shift, color="tab:blue", lw=1.6, label="true heading")
    ax_h.plot(t, _deg(comp_c) - shift, color="tab:orange", lw=1.0, alpha=0.85,
              label="compass heading\n(+ variation)")
    ax_h.set_ylabel("heading (deg)")
    _legend_beside(ax_h)
    ax_h.grid(True, alpha=0.3)

    e_true, e_comp = _deg(_wrap(psi - ref)), _deg(_wrap(comp - ref))
    ax_e.plot(t, e_true, color="tab:blue", lw=1.4, label="true course error")
    ax_e.plot(t, e_comp, color="tab:orange", lw=1.0, alpha=0.85, label="course error the compass shows")
    ax_e.axhline(0.0, color="k", lw=0.8)
    if expected_error is not None:
        ax_e.axhline(math.degrees(expected_error), color="tab:purple", ls="--", lw=1.2,
                     label=f"predicted steady error {math.degrees(expected_error):+.2f} deg\n(deviation)")
    ax_e.set_ylabel("course error (deg)")
    # Zoom on the course keeping: the course change itself would flatten the interesting part.
    settled = t >= t[0] + 0.4 * (t[-1] - t[0]) if t.size > 1 else np.ones_like(t, dtype=bool)
    span = max(np.max(np.abs(e_true[settled])), np.max(np.abs(e_comp[settled])), 0.5) * 1.6
    ax_e.set_ylim(-span, span)
    _legend_beside(ax_e)
    ax_e.grid(True, alpha=0.3)

    ax_r.plot(t, _deg(rudder), color="tab:green", lw=1.3, label="rudder angle")
    if rudder_limit is not None and math.isfinite(rudder_limit):
        lim = math.degrees(rudder_limit)
        ax_r.axhline(lim, color="tab:red", ls="--", lw=1.0, label=f"gear limit +-{lim:.0f} deg")
        ax_r.axhline(-lim, color="tab:red", ls="--", lw=1.0)
    ax_r.axhline(0.0, color="k", lw=0.8)
    ax_r.set_ylabel("rudder (deg, + to starboard)")
    ax_r.set_xlabel("time (s)")
    _legend_beside(ax_r)
    ax_r.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    return fig


def _wrap(x: NDArray[np.float64]) -> NDArray[np.float64]:
    # The project's one angle wrap (compass.frames.wrap_angle), imported late to keep plots importable alone.
    from compass.frames import wrap_angle

    return np.asarray(wrap_angle(x), dtype=np.float64)


# ----------------------------------------------------------------------------- tuning
def _cost_grid(result: TuningResult, n: int, span: float) -> CostMap:
    from ..control.cost import cost_map

    kp, td = result.gain, result.derivative_time
    gains = np.geomspace(kp / span, kp * span, n)
    tds = np.geomspace(td / span, td * span, n)
    c = result.controller
    return cost_map(result.plant, gains, tds, weight=result.cost.weight, step=result.cost.step,
                    derivative_filter=c.derivative_filter, integral_time=c.integral_time)


def tuning_figure(
    result: TuningResult,
    *,
    cost_map: CostMap | None = None,
    analytic: TuningResult | None = None,
    search_path: Sequence[tuple[float, float]] = (),
    grid_points: int = 61,
    span: float = 6.0,
) -> Figure:
    """J over (Kp, Td) with the optimum, and the Bode plot of the loop gain with its margins.

    Parameters
    ----------
    result : TuningResult
        The tuning to show (its plant, weight and step define J).
    cost_map : CostMap, optional
        The analytic J map to draw; by default one is computed on a log grid of
        ``grid_points`` x ``grid_points`` spanning the optimum divided and
        multiplied by ``span``.
    analytic : TuningResult, optional
        For a simulated tuning: the analytic optimum, marked beside it.
    search_path : sequence of (Kp, Td), optional
        The points a search visited (e.g. the simulated tuning's stencil centres), drawn as a path.
    grid_points : int, optional
        Grid size per axis of the default map.
    span : float, optional
        Factor either side of the optimum covered by the default map (> 1).
    """
    if cost_map is None:
        cost_map = _cost_grid(result, grid_points, span)
    fig = Figure(figsize=(15.0, 5.6), layout="constrained")
    left, right = fig.subfigures(1, 2, width_ratios=(1.0, 1.05))
    ax = left.subplots()
    _contour(ax, cost_map, result, analytic)
    if len(search_path):
        kp_td = np.asarray(search_path, dtype=np.float64)
        ax.plot(kp_td[:, 1], kp_td[:, 0], "-", color="tab:red", lw=1.0, marker=".", ms=4, alpha=0.8,
                label="search path")
        _legend_beside(ax)
    ax_m, ax_p = right.subplots(2, 1, sharex=True)
    _bode(ax_m, ax_p, result)
    name = result.plant.name or type(result.plant.steering).__name__
    fig.suptitle(
        f"PD autopilot for {name}: lambda = {result.cost.weight:g}, course change "
        f"{math.degrees(result.cost.step):g} deg ({result.method} tuning)"
    )
    return fig


def _contour(ax, cmap: CostMap, result: TuningResult, analytic: TuningResult | None) -> None:
    j = np.where(cmap.stable, cmap.total, np.nan)
    jmin = float(np.nanmin(j)) if np.any(cmap.stable) else math.nan
    ref = analytic.cost.total if analytic is not None else result.cost.total
    # Relative to the analytic optimum's J when it is on this map's scale (the map is analytic).
    j0 = ref if result.method == "analytic" or analytic is not None else jmin
    j0 = min(j0, jmin) if math.isfinite(jmin) else j0
    rel = j / j0
    td, kp = cmap.derivative_times, cmap.gains
    cs = ax.contour(td, kp, rel, levels=_J_LEVELS, cmap="viridis", linewidths=1.2)
    ax.clabel(cs, fmt=lambda v: f"{v:g}", fontsize="x-small")
    top = max(float(np.nanmax(rel)) if np.any(np.isfinite(rel)) else 0.0, _J_LEVELS[-1]) * 1.01
    ax.contourf(td, kp, rel, levels=(1.0, *_J_LEVELS, top), cmap="viridis", alpha=0.15)
    if not np.all(cmap.stable):
        ax.contourf(td, kp, (~cmap.stable).astype(float), levels=(0.5, 1.5), colors="none", hatches=["//"])
        ax.plot([], [], color="grey", lw=0, marker="s", mfc="none", label="unstable (hatched)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis in (ax.xaxis, ax.yaxis):
        # Plain numbers at 1, 2, 5 x 10^n: the default's minor labels overlap on a one-decade span.
        axis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_formatter(NullFormatter())
    if analytic is not None:
        ax.plot(analytic.derivative_time, analytic.gain, "k*", ms=13, mfc="gold",
                label=f"analytic optimum\nKp={analytic.gain:.3g}, Td={analytic.derivative_time:.3g} s")
        ax.plot(result.derivative_time, result.gain, "D", color="tab:red", ms=8,
                label=f"{result.method} optimum\nKp={result.gain:.3g}, Td={result.derivative_time:.3g} s")
    else:
        ax.plot(result.derivative_time, result.gain, "k*", ms=13, mfc="gold",
                label=f"optimum Kp={result.gain:.3g},\nTd={result.derivative_time:.3g} s, "
                      f"J={result.cost.total:.3g}")
    ax.set_xlabel("derivative time Td (s)")
    ax.set_ylabel("gain Kp (rad/rad)")
    ax.set_title("J / J_opt (analytic, linear loop): contours", fontsize="medium")
    _legend_beside(ax)
    ax.grid(True, which="both", alpha=0.2)


def _bode(ax_m, ax_p, result: TuningResult) -> None:
    loop = loop_transfer_function(result.plant, result.controller)
    a = result.analysis
    freqs = [f for f in (a.gain_crossover_frequency, a.phase_crossover_frequency) if math.isfinite(f)]
    poles = np.abs(np.concatenate([np.asarray(loop.poles()), np.asarray(loop.zeros())]))
    poles = poles[poles > 0]
    lo = min([*poles, *freqs], default=1e-3) / 30.0
    hi = max([*poles, *freqs], default=1.0) * 30.0
    w = np.geomspace(lo, hi, 600)
    fr = control.frequency_response(loop, w)
    mag_db = 20.0 * np.log10(np.abs(np.asarray(fr.magnitude).ravel()))
    phase = np.degrees(np.unwrap(np.asarray(fr.phase).ravel()))
    ax_m.semilogx(w, mag_db, color="tab:blue", lw=1.5, label="|L(jw)|, L = C G")
    ax_m.axhline(0.0, color="k", lw=0.8)
    ax_p.semilogx(w, phase, color="tab:blue", lw=1.5, label="arg L(jw)")
    # The stability reference -180 deg on every branch the plotted phase visits (an open-loop
    # unstable or negative-gain ship puts the phase on another branch than -180 itself).
    k_lo = math.ceil((np.min(phase) - 30.0 - 180.0) / 360.0)
    k_hi = math.floor((np.max(phase) + 30.0 - 180.0) / 360.0)
    for k in range(k_lo, k_hi + 1):
        ax_p.axhline(180.0 + 360.0 * k, color="k", lw=0.8)
    wc = a.gain_crossover_frequency
    if math.isfinite(wc):
        # The exact phase at the crossover, on the plotted (unwrapped) branch.
        ph_c = math.degrees(np.angle(complex(loop(1j * wc))))
        ph_c += 360.0 * round((float(np.interp(np.log(wc), np.log(w), phase)) - ph_c) / 360.0)
        ax_m.axvline(wc, color="tab:green", ls=":", lw=1.0)
        ax_p.axvline(wc, color="tab:green", ls=":", lw=1.0)
        ref = ph_c - a.phase_margin_deg  # -180 deg on this branch
        ax_p.axhline(ref, color="k", lw=0.8)
        lo_p, hi_p = min(float(np.min(phase)), ref), max(float(np.max(phase)), ref)
        ax_p.set_ylim(lo_p - 0.08 * (hi_p - lo_p), hi_p + 0.08 * (hi_p - lo_p))
        ax_p.annotate("", xy=(wc, ph_c), xytext=(wc, ref),
                      arrowprops={"arrowstyle": "<->", "color": "tab:green", "lw": 1.5})
        ax_p.plot([], [], color="tab:green", lw=1.5,
                  label=f"phase margin {a.phase_margin_deg:.1f} deg\nat {wc:.3g} rad/s")
    wp = a.phase_crossover_frequency
    if math.isfinite(wp) and math.isfinite(a.gain_margin):
        m_p = 20.0 * math.log10(abs(complex(loop(1j * wp))))
        ax_m.axvline(wp, color="tab:red", ls=":", lw=1.0)
        ax_p.axvline(wp, color="tab:red", ls=":", lw=1.0)
        ax_m.annotate("", xy=(wp, m_p), xytext=(wp, 0.0),
                      arrowprops={"arrowstyle": "<->", "color": "tab:red", "lw": 1.5})
        db = 20 * math.log10(a.gain_margin)
        text = (f"gain margin {db:.1f} dB" if a.gain_margin >= 1.0 else
                f"lower gain margin {db:.1f} dB\n(unstable below {a.gain_margin:.2g} x Kp)")
        ax_m.plot([], [], color="tab:red", lw=1.5, label=f"{text}\nat {wp:.3g} rad/s")
    else:
        ax_m.plot([], [], lw=0, label="gain margin infinite\n(phase never reaches -180 deg)")
    ax_m.set_ylabel("magnitude (dB)")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("frequency w (rad/s)")
    ax_m.set_title(f"Loop gain, Mr = {a.resonance_peak:.3g} (closed loop)", fontsize="medium")
    for axis in (ax_m, ax_p):
        axis.grid(True, which="both", alpha=0.25)
        _legend_beside(axis)


# ----------------------------------------------------------------------------- deviation
def deviation_figure(analysis: DeviationAnalysis, *, title: str = "") -> Figure:
    """A deviation table, its Fourier fit and the fit's harmonics against compass heading.

    Parameters
    ----------
    analysis : compass.DeviationAnalysis
        The fit (:func:`compass.analyse_deviation`) with the table it was fitted to (rad).
    title : str, optional
    """
    z = np.asarray(analysis.headings, dtype=np.float64)
    dev = np.asarray(analysis.deviations, dtype=np.float64)
    zz = np.linspace(0.0, 2.0 * math.pi, 721)
    coef = np.asarray(analysis.coefficients, dtype=np.float64)
    fig = Figure(figsize=(11.5, 5.5), layout="constrained")
    ax = fig.subplots()
    names = {1: "semicircular B sin z + C cos z", 2: "quadrantal D sin 2z + E cos 2z"}
    styles = ("--", ":", "-.", (0, (3, 1, 1, 1)), (0, (5, 2)))
    ax.axhline(math.degrees(coef[0]), color="tab:grey", ls="-.", lw=1.2,
               label=f"constant A = {math.degrees(coef[0]):+.2f} deg")
    for k in range(1, analysis.harmonics + 1):
        part = coef[2 * k - 1] * np.sin(k * zz) + coef[2 * k] * np.cos(k * zz)
        amp = math.degrees(math.hypot(coef[2 * k - 1], coef[2 * k]))
        ax.plot(np.degrees(zz), np.degrees(part), ls=styles[(k - 1) % len(styles)], lw=1.3,
                label=f"{names.get(k, f'harmonic {k}: sin {k}z, cos {k}z')},\namplitude {amp:.2f} deg")
    ax.plot(np.degrees(zz), np.degrees(analysis(zz)), color="k", lw=2.0, zorder=3,
            label="fitted deviation curve")
    # A table, large markers; a swing's log of many headings, small light dots under the curve.
    dense = z.size > _DENSE_POINTS
    ax.plot(np.degrees(np.mod(z, 2.0 * math.pi)), np.degrees(dev), "o", color="tab:red",
            ms=2.5 if dense else 6, alpha=0.35 if dense else 1.0, mew=0.0 if dense else 1.0,
            zorder=2 if dense else 4, label=f"deviation table ({z.size} headings)")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlim(0.0, 360.0)
    ax.set_xticks(np.arange(0.0, 361.0, 45.0))
    ax.set_xlabel("compass heading (deg)")
    ax.set_ylabel("deviation (deg, east +)")
    ax.grid(True, alpha=0.3)
    _legend_beside(ax)
    ax.set_title(title or "Deviation curve and its harmonics")
    return fig


# ----------------------------------------------------------------------------- study
def study_figure(
    ordered_courses: ArrayLike,
    series: Mapping[str, ArrayLike],
    *,
    predicted: Mapping[str, ArrayLike] | None = None,
    scatter: Mapping[str, ArrayLike] | None = None,
    limits: Sequence[float] = (),
    dynamic: Mapping[str, ArrayLike] | None = None,
    dynamic_limits: Mapping[str, float] | None = None,
    title: str = "",
    ylabel: str = "steady true course error (deg)",
    dynamic_ylabel: str = "dynamic heading error amplitude (deg)",
) -> Figure:
    """Course error against ordered course, one line per series (e.g. per heading mode).

    The curves are periodic in the course: the first course is repeated at +360 deg.

    Parameters
    ----------
    ordered_courses : array_like, shape (n,)
        Ordered courses, rad.
    series : mapping of str to array_like, shape (n,)
        Course error per ordered course for each label (measured), rad: markers and a line.
    predicted : mapping of str to array_like, optional
        Per label, the predicted value (e.g. the compass deviation at the heading steered), rad:
        a dashed line in the label's colour.
    scatter : mapping of str to array_like, optional
        Per label, an uncertainty of each measured point (e.g. the standard deviation of the
        episodes' means), rad: error bars.
    limits : sequence of float, optional
        Horizontal limit lines at +-each value, rad (e.g. IMO's 1.0 deg static limit).
    dynamic : mapping of str to array_like, optional
        A second panel below: per label, e.g. the compass's dynamic error amplitude, rad.
    dynamic_limits : mapping of str to float, optional
        Limit lines on the second panel: label -> value, rad.
    title, ylabel, dynamic_ylabel : str, optional
    """
    psi = np.degrees(np.mod(np.asarray(ordered_courses, dtype=np.float64), 2.0 * math.pi))
    order = np.argsort(psi)
    x = np.append(psi[order], psi[order][0] + 360.0)

    def periodic(values: ArrayLike) -> NDArray[np.float64]:
        v = np.degrees(np.asarray(values, dtype=np.float64))[order]
        return np.append(v, v[0])

    fig = Figure(figsize=(12.0, 7.5 if dynamic is not None else 5.8), layout="constrained")
    if dynamic is not None:
        ax, ax_d = fig.subplots(2, 1, sharex=True, height_ratios=(1.6, 1.0))
    else:
        ax, ax_d = fig.subplots(), None
    markers = "osD^v<>"
    colours: dict[str, str] = {}
    for (label, values), mk in zip(series.items(), markers * 4, strict=False):
        y = periodic(values)
        err = periodic(scatter[label]) if scatter is not None and label in scatter else None
        (line,) = ax.plot(x, y, marker=mk, ms=6, lw=1.4, label=label)
        colours[label] = line.get_color()
        if err is not None:
            ax.errorbar(x, y, yerr=err, fmt="none", ecolor=colours[label], capsize=3, lw=1.0)
        if predicted is not None and label in predicted:
            ax.plot(x, periodic(predicted[label]), ls="--", lw=1.1, color=colours[label])
    if predicted:
        ax.plot([], [], "k--", lw=1.1, label="predicted (deviation at the heading steered)")
    for lim in limits:
        d = math.degrees(lim)
        ax.axhline(d, color="tab:red", ls=":", lw=1.2, label=f"limit +-{d:g} deg")
        ax.axhline(-d, color="tab:red", ls=":", lw=1.2)
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    _legend_beside(ax)
    bottom = ax
    if ax_d is not None and dynamic is not None:
        for (label, values), mk in zip(dynamic.items(), markers * 4, strict=False):
            ax_d.plot(x, periodic(values), marker=mk, ms=5, lw=1.2, color=colours.get(label), label=label)
        for (name, lim), ls in zip((dynamic_limits or {}).items(), (":", "-.", "--") * 4, strict=False):
            ax_d.axhline(math.degrees(lim), color="tab:red", ls=ls, lw=1.2, label=name)
        ax_d.set_ylim(bottom=0.0)
        ax_d.set_ylabel(dynamic_ylabel)
        ax_d.grid(True, alpha=0.3)
        _legend_beside(ax_d)
        bottom = ax_d
    bottom.set_xlim(-5.0, 365.0)
    bottom.set_xticks(np.arange(0.0, 361.0, 45.0))
    bottom.set_xlabel("ordered course (deg)")
    if title:
        fig.suptitle(title, fontsize="medium")
    return fig
