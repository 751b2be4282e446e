"""Course preview picture: top view (XY) and side view (height along the path)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg  # no global backend switch
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from brachia_cli.course.model import Course
from brachia_cli.errors import BrachiaError

BAR_COLOR = "#1f4e79"
CAP_COLOR = "#c0504d"
PATH_COLOR = "#999999"


def path_distances(course: Course) -> np.ndarray:
    """Horizontal distance travelled from bar 0 to each bar along the bar centres, (n,)."""
    centers = np.array([bar.center for bar in course.bars])[:, :2]
    steps = np.linalg.norm(np.diff(centers, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def _label_step(num_bars: int) -> int:
    """Label every bar on short courses, about ten labels on long ones (a 'nice' step)."""
    for step in (1, 2, 5, 10, 20, 50, 100, 200, 500):
        if num_bars / step <= 12:
            return step
    return math.ceil(num_bars / 10)


def _draw_top_view(ax, course: Course) -> None:
    bars, caps = [], []
    for bar in course.bars:
        center = np.array(bar.center[:2])
        axis = np.array(bar.axis[:2])
        normal = np.array(bar.forward[:2])
        half = 0.5 * bar.length
        bars.append([center - half * axis, center + half * axis])
        # a cap seen from above: thickness along the bar, diameter across it, at each end
        for end in (-1.0, 1.0):
            inner = center + end * half * axis
            outer = inner + end * bar.end_caps.thickness * axis
            across = 0.5 * bar.end_caps.diameter * normal
            caps.append([inner - across, inner + across, outer + across, outer - across])
    widths = [max(1.0, 40.0 * bar.diameter) for bar in course.bars]
    ax.add_collection(LineCollection(bars, colors=BAR_COLOR, linewidths=widths, zorder=2))
    ax.add_collection(PolyCollection(caps, facecolors=CAP_COLOR, edgecolors=CAP_COLOR, zorder=3))
    centers = np.array([bar.center for bar in course.bars])
    ax.plot(centers[:, 0], centers[:, 1], ls="--", lw=0.8, color=PATH_COLOR, zorder=1)
    ax.annotate(
        "start",
        xy=(centers[0, 0], centers[0, 1]),
        xytext=(-6, -14),
        textcoords="offset points",
        ha="right",
        fontsize=8,
        color="green",
    )
    step = _label_step(len(course.bars))
    for i in range(0, len(course.bars), step):
        bar = course.bars[i]
        tip = np.array(bar.center[:2]) + (0.5 * bar.length + 0.08) * np.array(bar.axis[:2])
        ax.text(tip[0], tip[1], str(i), fontsize=7, ha="center", va="center", zorder=4)
    ax.autoscale_view()
    ax.margins(0.05)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("top view (red: end caps)", fontsize=9)
    ax.grid(True, lw=0.3)


def _draw_side_view(ax, course: Course) -> None:
    distance = path_distances(course)
    heights = np.array([bar.center[2] for bar in course.bars])
    ax.plot(distance, heights, ls="--", lw=0.8, color=PATH_COLOR, zorder=1)
    # bar cross-sections to scale (they are small: 30 mm on a metres-wide plot)
    for d, z, bar in zip(distance, heights, course.bars, strict=True):
        ax.add_patch(Circle((d, z), bar.radius, color=BAR_COLOR, zorder=2))
    ax.scatter(distance, heights, s=6, color=BAR_COLOR, zorder=3)
    step = _label_step(len(course.bars))
    for i in range(0, len(course.bars), step):
        ax.annotate(
            str(i),
            xy=(distance[i], heights[i]),
            xytext=(0, 5),
            textcoords="offset points",
            ha="center",
            fontsize=7,
        )
    ax.axhline(0.0, color="#555555", lw=1.0)  # floor
    ax.set_xlim(distance.min() - 0.3, distance.max() + 0.3)
    ax.set_ylim(0.0 - 0.1, heights.max() + 0.3)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("distance along the path (m)")
    ax.set_ylabel("bar height z (m)")
    ax.set_title("side view (floor at z = 0)", fontsize=9)
    ax.grid(True, lw=0.3)


def _panel_heights(course: Course) -> tuple[float, float]:
    """Inches for the top and side panels of a 10 in wide figure, so equal aspect fits."""
    centers = np.array([bar.center[:2] for bar in course.bars])  # (n, 2)
    half_axes = np.array([0.5 * bar.length * np.array(bar.axis[:2]) for bar in course.bars])
    ends = np.concatenate([centers - half_axes, centers + half_axes])
    x_span, y_span = np.ptp(ends, axis=0) + 0.4
    top = float(np.clip(8.5 * y_span / x_span, 2.0, 6.5))
    z_top = max(bar.center[2] for bar in course.bars) + 0.4
    side = float(np.clip(8.5 * z_top / (path_distances(course)[-1] + 0.6), 1.2, 4.0))
    return top, side


def render_course_png(course: Course, path: str | Path) -> None:
    """Write a PNG with the course's top and side views (both to scale)."""
    top_height, side_height = _panel_heights(course)
    fig = Figure(figsize=(10, top_height + side_height + 1.4), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    top, side = fig.subplots(2, 1, height_ratios=[top_height, side_height])
    _draw_top_view(top, course)
    _draw_side_view(side, course)
    heights = [bar.center[2] for bar in course.bars]
    fig.suptitle(
        f"{course.name}: {len(course.bars)} bars, path {path_distances(course)[-1]:.2f} m, "
        f"height {min(heights):.3f}–{max(heights):.3f} m"
    )
    try:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, format="png")
    except OSError as exc:
        raise BrachiaError(
            f"{path}: cannot write the course picture: {exc.strerror or exc}"
        ) from None
