"""Drawing the co-simulation: a plan view of the ship and a compass card, with matplotlib.

The frame (H, W, 3 uint8) is drawn on matplotlib's Agg canvas, so ``rgb_array`` works on a
machine without a display and without pygame. The left panel is a plan view, north up: the
hull outline turned to the true heading psi, the ordered course as a dashed line through the
ship, and the rudder at the stern turned by the rudder angle (positive to starboard turns the
ship to starboard). The right panel is a compass card: the true heading (blue), the heading
the compass shows after the declination is added (red: it differs from the true heading by
the deviation, the heeling error and the sensor noise) and the ordered course (grey). Under
both, two status lines give the numbers (time, headings, course, rudder; deviation, heeling
error, roll), inside the frame whatever their values.

``human`` mode shows the same figure in a matplotlib window (pyplot, ``plt.pause``). When the
active backend cannot open a window (a headless machine: Agg, or any non-interactive backend)
the figure is still drawn but not shown; no warning is raised (gymnasium's checker calls
render in both modes and must stay silent).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import gymnasium as gym
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

WIDTH_IN, HEIGHT_IN, DPI = 6.4, 3.2, 100
"""Frame size: 640 x 320 pixels."""

STATUS_HEIGHT = 0.13
"""Fraction of the frame's height under the panels, where the two status lines are written."""

_HULL = np.array([[0.0, 1.0], [0.16, 0.55], [0.16, -0.85], [0.1, -1.0], [-0.1, -1.0], [-0.16, -0.85],
                  [-0.16, 0.55], [0.0, 1.0]])
"""Hull outline in ship axes (x starboard, y forward), in half-lengths."""


def status_text(s: Mapping[str, float]) -> str:
    """The two status lines: time, headings, course and rudder; deviation, heeling error and roll (deg)."""
    d = math.degrees
    return (f"t = {s['time']:.0f} s    true {d(s['true_heading']) % 360:05.1f}°    compass "
            f"{d(s['compass_heading']) % 360:05.1f}°    course {d(s['ordered_course']) % 360:05.1f}°    "
            f"rudder {d(s['rudder']):+5.1f}°\n"
            f"deviation {d(s['deviation']):+4.1f}°    heeling error {d(s['heeling_error']):+4.1f}°    "
            f"roll {d(s['roll']):+4.1f}°")


def _rotate(points: NDArray[np.float64], heading: float) -> NDArray[np.float64]:
    """Turn ship-axis points (x starboard, y forward) to a heading (rad, clockwise from north);
    the result is in plot axes (x east, y north)."""
    c, s = math.cos(heading), math.sin(heading)
    x, y = points[:, 0], points[:, 1]
    return np.column_stack([c * x + s * y, -s * x + c * y])


def _bearing_xy(angle: float, radius: float) -> tuple[float, float]:
    """Plot coordinates (east, north) of a point at ``radius`` on a bearing ``angle`` (rad)."""
    return radius * math.sin(angle), radius * math.cos(angle)


class Renderer:
    """A reusable figure for one ship; :meth:`draw` makes a frame from the ship's numbers.

    Parameters
    ----------
    human : bool
        Show the figure in a window (pyplot) when the backend allows it.
    """

    def __init__(self, human: bool = False) -> None:
        self.human = human
        self._window = False
        if human:
            import matplotlib
            import matplotlib.pyplot as plt
            from matplotlib.backends import BackendFilter, backend_registry

            interactive = backend_registry.list_builtin(BackendFilter.INTERACTIVE)
            self._window = matplotlib.get_backend().lower() in [b.lower() for b in interactive]
            if self._window:
                self.figure = plt.figure(figsize=(WIDTH_IN, HEIGHT_IN), dpi=DPI)
                self._plt = plt
        if not self._window:
            self.figure = Figure(figsize=(WIDTH_IN, HEIGHT_IN), dpi=DPI)
            FigureCanvasAgg(self.figure)
        self._build()

    def _build(self) -> None:
        fig = self.figure
        # The panels leave the bottom STATUS_HEIGHT of the frame to the two status lines, and room above
        # them for their titles.
        self.plan = fig.add_axes((0.02, STATUS_HEIGHT, 0.46, 0.9 - STATUS_HEIGHT))
        self.card = fig.add_axes((0.52, STATUS_HEIGHT, 0.46, 0.9 - STATUS_HEIGHT))
        for ax in (self.plan, self.card):
            ax.set_xlim(-1.25, 1.25)
            ax.set_ylim(-1.25, 1.25)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
        self.plan.set_title("plan view (north up)", fontsize=9)
        self.card.set_title("compass card", fontsize=9)
        (self._course_line,) = self.plan.plot([], [], "--", color="0.5", lw=1, label="ordered course")
        (self._hull,) = self.plan.plot([], [], "-", color="navy", lw=1.5, label="ship")
        (self._rudder,) = self.plan.plot([], [], "-", color="darkorange", lw=3, label="rudder")
        self.plan.annotate("N", (0.0, 1.12), ha="center", va="center", fontsize=8)
        self.plan.legend(loc="lower left", fontsize=6, frameon=False)
        t = np.linspace(0.0, 2.0 * math.pi, 181)
        self.card.plot(np.sin(t), np.cos(t), color="k", lw=1)
        for deg in range(0, 360, 10):
            a = math.radians(deg)
            r0 = 0.88 if deg % 30 else 0.8
            self.card.plot(*zip(_bearing_xy(a, r0), _bearing_xy(a, 1.0), strict=True), color="k", lw=0.6)
        for deg, label in ((0, "N"), (90, "E"), (180, "S"), (270, "W")):
            x, y = _bearing_xy(math.radians(deg), 0.66)
            self.card.annotate(label, (x, y), ha="center", va="center", fontsize=9)
        (self._true_needle,) = self.card.plot([], [], "-", color="tab:blue", lw=2, label="true heading")
        (self._compass_needle,) = self.card.plot([], [], "-", color="tab:red", lw=2, label="compass + decl.")
        (self._course_needle,) = self.card.plot([], [], ":", color="0.4", lw=1.5, label="ordered course")
        self.card.legend(loc="lower left", fontsize=6, frameon=False)
        self.status = self.figure.text(0.5, 0.5 * STATUS_HEIGHT, "", ha="center", va="center", fontsize=8,
                                       linespacing=1.3)

    def draw(self, s: Mapping[str, float]) -> NDArray[np.uint8]:
        """Draw the ship's numbers (the environment's info: true_heading, ordered_course, rudder,
        compass_heading, deviation, heeling_error, roll, time; rad and s) and return the frame."""
        psi, course, rudder = s["true_heading"], s["ordered_course"], s["rudder"]
        hull = _rotate(_HULL * 0.9, psi)
        self._hull.set_data(hull[:, 0], hull[:, 1])
        # The rudder hangs from the stern; rudder positive (to starboard) swings its trailing edge
        # to port (the stern is pushed to port, the bow turns to starboard).
        stern = np.array([[0.0, -0.9], [-0.3 * math.sin(rudder), -0.9 - 0.3 * math.cos(rudder)]])
        r = _rotate(stern, psi)
        self._rudder.set_data(r[:, 0], r[:, 1])
        cx, cy = _bearing_xy(course, 1.2)
        self._course_line.set_data([-cx, cx], [-cy, cy])
        for needle, angle in ((self._true_needle, psi), (self._compass_needle, s["compass_heading"]),
                              (self._course_needle, course)):
            x, y = _bearing_xy(angle, 0.95)
            needle.set_data([0.0, x], [0.0, y])
        self.status.set_text(status_text(s))
        canvas = self.figure.canvas
        canvas.draw()
        frame = np.asarray(canvas.buffer_rgba())[:, :, :3].copy()
        if self._window:
            self._plt.pause(0.001)
        return frame

    def close(self) -> None:
        """Close the window (if any); the renderer must not be used afterwards."""
        if self._window:
            self._plt.close(self.figure)
            self._window = False


def prepare_renderer(render_mode: str | None, renderer: Renderer | None,
                     last_info: Mapping[str, object] | None) -> Renderer | None:
    """The checks both environments make before drawing, and the renderer they draw with.

    Returns None (with gymnasium's warning) when there is no render mode; raises RuntimeError
    before the first reset; otherwise returns ``renderer``, made on first use.
    """
    if render_mode is None:
        gym.logger.warn("render() called without a render_mode: pass render_mode='rgb_array' or "
                        "'human' at construction")
        return None
    if last_info is None:
        raise RuntimeError("call reset() before render()")
    return renderer if renderer is not None else Renderer(human=render_mode == "human")
