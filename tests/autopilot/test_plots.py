"""Tests of autopilot.io.plots: each figure draws the library's numbers in degrees, labelled, saves a PNG."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

import compass
import plant
from autopilot import tune
from autopilot.io import plots

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def legend_texts(ax) -> list[str]:
    legend = ax.get_legend()
    assert legend is not None
    return [t.get_text() for t in legend.get_texts()]


def line_by_label(ax, label: str):
    for line in ax.get_lines():
        if line.get_label() == label:
            return line
    raise AssertionError(f"no line labelled {label!r} among {[ln.get_label() for ln in ax.get_lines()]}")


def assert_labelled(ax, x: bool = True) -> None:
    """Axis labels with a unit in parentheses (the x label only on the bottom axes of a shared column)."""
    for text in (ax.get_xlabel(), ax.get_ylabel()) if x else (ax.get_ylabel(),):
        assert "(" in text and ")" in text, f"axis label without unit: {text!r}"


# ----------------------------------------------------------------------------- save
def test_save_writes_png(tmp_path: Path) -> None:
    fig = Figure()
    fig.subplots().plot([0, 1], [0, 1])
    path = plots.save(fig, tmp_path / "f.png")
    assert path.read_bytes()[:8] == PNG_MAGIC


def test_save_refuses_other_formats(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"figure file must end in \.png, got '.*f\.pdf'"):
        plots.save(Figure(), tmp_path / "f.pdf")
    assert not (tmp_path / "f.pdf").exists()


# ----------------------------------------------------------------------------- course
def test_course_figure_draws_headings_in_degrees_across_north(tmp_path: Path) -> None:
    t = np.linspace(0.0, 300.0, 301)
    ordered = np.full_like(t, math.radians(10.0))
    # From 350 deg (wrapped: -10 deg) to the ordered 010 deg through north.
    true = compass.wrap_angle(math.radians(-10.0) + math.radians(20.0) * (1.0 - np.exp(-t / 40.0)))
    comp = compass.wrap_angle(true - math.radians(2.0))
    rudder = math.radians(20.0) * np.exp(-t / 30.0)
    fig = plots.course_figure(t, ordered, true, comp, rudder, rudder_limit=math.radians(35.0),
                              expected_error=math.radians(2.0), title="test")
    ax_h, ax_e, ax_r = fig.axes
    for ax in fig.axes:
        assert_labelled(ax, x=ax is ax_r)
        assert legend_texts(ax)
    y = line_by_label(ax_h, "true heading").get_ydata()
    # Continuous through north (no 360 deg jump): from -10 deg (350) to the ordered 10 deg.
    assert np.all(np.diff(y) > 0.0)
    assert y[0] == pytest.approx(-10.0) and y[-1] == pytest.approx(10.0, abs=0.02)
    assert line_by_label(ax_h, "ordered course").get_ydata()[0] == pytest.approx(10.0)
    e = line_by_label(ax_e, "true course error").get_ydata()
    np.testing.assert_allclose(e, np.degrees(compass.wrap_angle(true - ordered)), atol=1e-12)
    e_c = line_by_label(ax_e, "course error the compass shows").get_ydata()
    np.testing.assert_allclose(e - e_c, 2.0, atol=1e-9)
    assert any("predicted steady error +2.00 deg" in s for s in legend_texts(ax_e))
    np.testing.assert_allclose(line_by_label(ax_r, "rudder angle").get_ydata(), np.degrees(rudder))
    assert any("gear limit +-35 deg" in s for s in legend_texts(ax_r))
    assert plots.save(fig, tmp_path / "c.png").read_bytes()[:8] == PNG_MAGIC


def test_course_figure_reads_as_a_compass_within_one_turn() -> None:
    t = np.linspace(0.0, 100.0, 101)
    ordered = np.full_like(t, math.radians(-60.0))  # 300 deg, wrapped
    fig = plots.course_figure(t, ordered, ordered, ordered, np.zeros_like(t))
    np.testing.assert_allclose(line_by_label(fig.axes[0], "true heading").get_ydata(), 300.0)


def test_course_figure_stays_continuous_over_a_full_turn() -> None:
    t = np.linspace(0.0, 100.0, 101)
    psi = np.linspace(0.0, 3.0 * math.pi, t.size)  # one and a half turns: not shiftable into 0..360
    fig = plots.course_figure(t, psi, psi, psi, np.zeros_like(t))
    y = line_by_label(fig.axes[0], "true heading").get_ydata()
    np.testing.assert_allclose(y, np.degrees(psi), atol=1e-9)


# ----------------------------------------------------------------------------- tuning
def test_tuning_figure_marks_the_optimum_and_margins(tmp_path: Path) -> None:
    result = tune(plant.presets.get("mariner"))
    fig = plots.tuning_figure(result, grid_points=21)
    ax_c, ax_m, ax_p = fig.axes[0], fig.axes[-2], fig.axes[-1]
    for ax in (ax_c, ax_m, ax_p):
        assert_labelled(ax, x=ax is not ax_m)
    star = [ln for ln in ax_c.get_lines() if ln.get_label().startswith("optimum")]
    assert len(star) == 1
    assert star[0].get_xdata()[0] == result.derivative_time and star[0].get_ydata()[0] == result.gain
    assert ax_c.get_xscale() == "log" and ax_c.get_yscale() == "log"
    # The phase-margin arrow spans exactly the phase margin at the gain crossover.
    arrows = [a for a in ax_p.texts if hasattr(a, "xy") and a.arrow_patch is not None]
    assert len(arrows) == 1
    (x0, y0), (x1, y1) = arrows[0].xy, arrows[0].xyann
    assert x0 == x1 == pytest.approx(result.analysis.gain_crossover_frequency)
    assert y0 - y1 == pytest.approx(result.analysis.phase_margin_deg, rel=1e-9)
    assert any("phase margin 84.0 deg" in s for s in legend_texts(ax_p))
    assert any("gain margin infinite" in s for s in legend_texts(ax_m))
    assert plots.save(fig, tmp_path / "t.png").read_bytes()[:8] == PNG_MAGIC


def test_tuning_figure_of_an_unstable_ship_uses_its_phase_branch() -> None:
    result = tune(plant.presets.get("tanker"))
    fig = plots.tuning_figure(result, grid_points=21)
    ax_m, ax_p = fig.axes[-2], fig.axes[-1]
    phase = ax_p.get_lines()[0].get_ydata()
    refs = [ln.get_ydata()[0] for ln in ax_p.get_lines()[1:]
            if len(ln.get_ydata()) and np.ptp(ln.get_ydata()) == 0]
    # The tanker (K < 0, T1 < 0) starts near +90 deg: its stability reference is +180 deg.
    assert phase[0] == pytest.approx(90.0, abs=10.0)
    assert 180.0 in refs
    (_, _), (_, y1) = ax_p.texts[0].xy, ax_p.texts[0].xyann
    assert y1 == pytest.approx(180.0, abs=1e-6)
    assert any("lower gain margin" in s for s in legend_texts(ax_m))
    # The unstable corner of the map is hatched and named.
    assert any("unstable" in s for s in legend_texts(fig.axes[0]))


# ----------------------------------------------------------------------------- deviation
def test_deviation_figure_draws_the_fit_and_its_harmonics(tmp_path: Path) -> None:
    z = np.radians(np.arange(0.0, 360.0, 45.0))
    dev = np.radians(0.5 + 3.0 * np.sin(z) - 2.0 * np.cos(z) + 1.5 * np.sin(2 * z))
    analysis = compass.analyse_deviation(z, dev)
    fig = plots.deviation_figure(analysis)
    (ax,) = fig.axes
    assert_labelled(ax)
    fit = line_by_label(ax, "fitted deviation curve")
    x = np.radians(fit.get_xdata())
    np.testing.assert_allclose(fit.get_ydata(), np.degrees(analysis(x)), atol=1e-12)
    table = line_by_label(ax, "deviation table (8 headings)")
    np.testing.assert_allclose(table.get_ydata(), np.degrees(dev))
    texts = legend_texts(ax)
    assert any(s.startswith("constant A = +0.50 deg") for s in texts)
    assert any("semicircular" in s and f"amplitude {math.hypot(3.0, 2.0):.2f} deg" in s for s in texts)
    assert any("quadrantal" in s and "amplitude 1.50 deg" in s for s in texts)
    assert plots.save(fig, tmp_path / "d.png").read_bytes()[:8] == PNG_MAGIC


# ----------------------------------------------------------------------------- study
def test_study_figure_orders_courses_and_draws_each_series(tmp_path: Path) -> None:
    courses = np.radians([90.0, 0.0, 270.0, 180.0])
    errors = {"gimballed": np.radians([3.0, 1.0, -3.0, -1.0]),
              "calibrated": np.radians([0.1, 0.0, -0.1, 0.0])}
    fig = plots.study_figure(courses, errors, predicted={"gimballed": np.radians([3.0, 1.0, -3.0, -1.0])},
                             scatter={"gimballed": np.radians([0.5] * 4)}, limits=(math.radians(1.0),),
                             dynamic={"gimballed": np.radians([0.2, 0.4, 0.2, 0.4])},
                             dynamic_limits={"limit 1.5 deg": math.radians(1.5)})
    ax, ax_d = fig.axes
    assert_labelled(ax, x=False)
    assert_labelled(ax_d)
    g = line_by_label(ax, "gimballed")
    # Sorted by course and closed at 360 deg (the curve is periodic).
    np.testing.assert_allclose(g.get_xdata(), [0.0, 90.0, 180.0, 270.0, 360.0])
    np.testing.assert_allclose(g.get_ydata(), [1.0, 3.0, -1.0, -3.0, 1.0])
    dashed = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--" and len(ln.get_xdata())]
    assert len(dashed) == 1 and dashed[0].get_color() == g.get_color()
    np.testing.assert_allclose(dashed[0].get_ydata(), [1.0, 3.0, -1.0, -3.0, 1.0])
    texts = legend_texts(ax)
    assert "limit +-1 deg" in texts and "predicted (deviation at the heading steered)" in texts
    np.testing.assert_allclose(line_by_label(ax_d, "gimballed").get_ydata(), [0.4, 0.2, 0.4, 0.2, 0.4])
    assert "limit 1.5 deg" in legend_texts(ax_d)
    assert plots.save(fig, tmp_path / "s.png").read_bytes()[:8] == PNG_MAGIC


# ----------------------------------------------------------------------------- legends off the data
def drawn_points(artist, ax, renderer) -> np.ndarray:
    """Display coordinates of what ``artist`` draws inside ``ax``: its vertices and 40 points per segment."""
    if hasattr(artist, "get_xydata"):
        paths = [(artist.get_transform(), np.asarray(artist.get_xydata(), dtype=np.float64))]
    else:  # a collection (contour lines, error bars)
        transform = artist.get_transform()
        paths = [(transform, np.asarray(p.vertices, dtype=np.float64)) for p in artist.get_paths()]
    box = ax.get_window_extent(renderer)
    out = []
    for transform, xy in paths:
        if xy.size == 0:
            continue
        d = transform.transform(xy)
        d = d[np.all(np.isfinite(d), axis=1)]
        if len(d) > 1:  # the straight segments between vertices, as drawn on the display
            f = np.linspace(0.0, 1.0, 40)[:, None, None]
            d = np.concatenate([d, (d[:-1] + f * (d[1:] - d[:-1])).reshape(-1, 2)])
        inside = (d[:, 0] >= box.x0) & (d[:, 0] <= box.x1) & (d[:, 1] >= box.y0) & (d[:, 1] <= box.y1)
        out.append(d[inside])  # clipped to the axes: only these are drawn
    return np.concatenate(out) if out else np.zeros((0, 2))


def assert_legends_off_the_data(fig: Figure, path: Path) -> None:
    """Render ``fig`` to a PNG; no legend's box holds a drawn point of any line or collection."""
    plots.save(fig, path)
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    assert legends, "the figure has no legend"
    boxes = [lg.get_window_extent(renderer) for lg in legends]
    for ax in fig.axes:
        for artist in [*ax.get_lines(), *ax.collections]:
            pts = drawn_points(artist, ax, renderer)
            for box in boxes:
                x, y = pts[:, 0], pts[:, 1]
                hit = (x > box.x0) & (x < box.x1) & (y > box.y0) & (y < box.y1)
                assert not np.any(hit), f"legend at {box} covers {artist.get_label()!r} at {pts[hit][:3]}"


def test_every_figures_legend_is_off_the_data(tmp_path: Path) -> None:
    t = np.linspace(0.0, 600.0, 601)
    ordered = np.full_like(t, math.radians(10.0))
    true = math.radians(-10.0) + math.radians(20.0) * (1.0 - np.exp(-t / 40.0))
    rudder = math.radians(36.0) * np.exp(-t / 30.0) * np.cos(t / 20.0)  # touches the gear limit
    assert_legends_off_the_data(
        plots.course_figure(t, ordered, true, true - math.radians(2.0), rudder,
                            rudder_limit=math.radians(35.0), expected_error=math.radians(2.0)),
        tmp_path / "c.png")
    assert_legends_off_the_data(plots.tuning_figure(tune(plant.presets.get("tanker")), grid_points=21),
                                tmp_path / "t.png")
    courses = np.radians(np.arange(0.0, 360.0, 30.0))
    assert_legends_off_the_data(
        plots.study_figure(courses, {"gimballed": np.radians(3.0 * np.sin(courses))},
                           limits=(math.radians(1.0),),
                           dynamic={"gimballed": np.radians(0.4 + 0.1 * np.cos(courses))}),
        tmp_path / "s.png")
    rng = np.random.default_rng(1)
    z = rng.uniform(0.0, 2.0 * math.pi, 1467)  # a swing's log
    dev = np.radians(3.0 * np.sin(z) + 1.5 * np.sin(2.0 * z) + 0.8 * rng.standard_normal(z.size))
    fig = plots.deviation_figure(compass.analyse_deviation(z, dev))
    assert_legends_off_the_data(fig, tmp_path / "d.png")
    # dense data small and light, under the fitted curve
    (ax,) = fig.axes
    table = line_by_label(ax, "deviation table (1467 headings)")
    fit = line_by_label(ax, "fitted deviation curve")
    assert table.get_markersize() <= 3.0 and table.get_alpha() <= 0.5
    assert table.get_zorder() < fit.get_zorder()


def test_the_legend_check_sees_a_legend_over_the_data(tmp_path: Path) -> None:
    fig = Figure(layout="constrained")
    ax = fig.subplots()
    ax.plot([0.0, 1.0], [0.0, 1.0], label="diagonal")
    ax.legend(loc="center")
    with pytest.raises(AssertionError, match="covers 'diagonal'"):
        assert_legends_off_the_data(fig, tmp_path / "bad.png")
