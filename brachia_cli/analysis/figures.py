"""Figures of the method itself: the waypoints of a reaching phase and the r_pos fields."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Arc, Circle

from brachia_cli.builtin.rewards import R_POS_FIELDS
from brachia_cli.task.config import WaypointConfig
from brachia_cli.task.waypoints import phase_waypoints


def plot_waypoints(out: Path, cfg: WaypointConfig | None = None, spacing: float = 0.4,
                   threshold: float | None = None) -> Path:
    """The five waypoints of one reaching phase in the sagittal plane (paper Fig. 3).

    The reaching hand starts on the bar behind the support bar; a seated hook's arc
    centre sits 15 mm below the bar's axis, its tip (the default reference point) 4 cm in
    front of that, and the hand's origin (the wrist) below it by the hand's arc-centre
    offset. Circles show the initial thresholds (normalised by each segment's length).
    """
    from brachia_cli.robot.model import load_robot

    cfg = cfg or WaypointConfig()
    hook = load_robot().hooks[0]
    arc_x, _, arc_z = hook.arc_centre
    tip_x, _, tip_z = hook.tip
    threshold = cfg.threshold_start if threshold is None else threshold
    bars = {"reaching hand's bar": -spacing, "support bar": 0.0, "target bar": spacing}
    anchors = [torch.tensor([[x, 0.0]]) for x in bars.values()]
    pts = phase_waypoints(cfg, *anchors)[0].numpy()
    seat = np.array([-spacing, -0.015])  # the seated hook's arc centre
    start = {"hook": seat, "hand": seat - [arc_x, arc_z],
             "tip": seat + [tip_x - arc_x, tip_z - arc_z]}[cfg.reference]
    fig = Figure(figsize=(8, 4.8))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for name, x in bars.items():
        ax.add_patch(Circle((x, 0.0), 0.015, color="0.35"))
        ax.annotate(name, (x, 0.0), xytext=(0, 14), textcoords="offset points", ha="center",
                    fontsize=8)
        # a seated hook (inner radius 30 mm): the arc over the bar
        if name != "target bar":
            ax.add_patch(Arc((x, -0.015), 0.06, 0.06, theta1=0, theta2=180, color="tab:orange"))
            if cfg.reference == "hand":  # the hand's shank from the wrist up to the arc
                ax.plot([x - arc_x, x - 0.03], [-0.015 - arc_z, -0.015], color="tab:orange")
    path = np.vstack([start, pts])
    ax.plot(path[:, 0], path[:, 1], "--", color="tab:blue", lw=1)
    prev = start
    for i, p in enumerate(pts):
        seg = np.linalg.norm(p - prev)
        ax.add_patch(Circle(p, max(seg, cfg.min_segment) * threshold, fill=False,
                            color="tab:blue", lw=0.8))
        ax.plot(*p, "o", color="tab:blue")
        ax.annotate(f"w{i + 1}", p, xytext=(6, -10), textcoords="offset points")
        prev = p
    ax.plot(*start, "s", color="tab:orange")
    point = {"hook": "arc centre", "hand": "hand", "tip": "hook tip"}[cfg.reference]
    ax.annotate(f"start ({point})", start, xytext=(-10, -18), textcoords="offset points",
                fontsize=8, ha="right")
    ax.set_aspect("equal")
    ax.set_xlabel("along travel (m), from the support bar")
    ax.set_ylabel("height (m), from the bar axes")
    ax.set_title("WGRL waypoints of one reaching phase (circles: initial thresholds)")
    ax.grid(alpha=0.3)
    ax.set_xlim(-spacing - 0.25, spacing + 0.15)
    ax.set_ylim(top=0.12)
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    return Path(out)


def plot_reward_fields(out: Path, resolution: int = 241) -> Path:
    """The four r_pos fields (paper Fig. 4): target at the origin, previous waypoint at
    (-1, 0), positions in units of the segment length."""
    xs = np.linspace(-2.0, 2.0, resolution)
    X, Z = np.meshgrid(xs, xs)
    p = torch.tensor(np.stack([X, Z], -1), dtype=torch.float32)
    ref = torch.zeros(2)
    prev = torch.tensor([-1.0, 0.0])
    to_ref = ref - p
    seg = ref - prev
    dist = to_ref.norm(dim=-1)
    cos = (to_ref * seg).sum(-1) / (dist.clamp(min=1e-6) * seg.norm())
    ell = dist / seg.norm()
    titles = {"wgrl-a": "(a) distance only", "wgrl-b": "(b) direction only",
              "wgrl-c": "(c) multiplicative", "wgrl-d": "(d) additive (paper)"}
    fig = Figure(figsize=(12, 3.4))
    FigureCanvasAgg(fig)
    for i, (name, func) in enumerate(R_POS_FIELDS.items()):
        ax = fig.add_subplot(1, 4, i + 1)
        field = func(cos, ell).numpy()
        lim = max(abs(field.min()), abs(field.max()))
        im = ax.pcolormesh(X, Z, field, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="auto")
        ax.contour(X, Z, field, levels=[0.0], colors="k", linewidths=0.6)
        ax.plot([-1, 0], [0, 0], "k-", lw=0.8)
        ax.plot(-1, 0, "ko", ms=4)
        ax.plot(0, 0, "k*", ms=9)
        ax.set_aspect("equal")
        ax.set_title(f"{titles.get(name, name)}: {name}", fontsize=9)
        fig.colorbar(im, ax=ax, fraction=0.046)
    fig.suptitle("r_pos = f(cos theta, l~): previous waypoint (dot) -> target (star); "
                 "black line: r_pos = 0", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    return Path(out)
