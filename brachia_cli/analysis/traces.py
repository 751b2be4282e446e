"""Figures of episode traces (:mod:`brachia_cli.analysis.trace_io`).

* :func:`plot_torso_positions`: the base link centre over time, one line per episode (the
  lower plots of the paper's Sim-to-Sim figure, ``figure:mujoco``).
* :func:`plot_energy_pitch`: one episode as the paper's hardware log (``figure:graph``):
  forward base position and pitch on top, base energy with e_ref below.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg  # no global backend switch
from matplotlib.figure import Figure

from brachia_cli.analysis.trace_io import base_pitch, load_trace
from brachia_cli.errors import BrachiaError

Trace = dict[str, Any]
PHASE_COLOR = "0.9"  # shading of the right hand's reaching phases (phase 1)
MIN_SPAN = 0.05  # m: a panel shows at least this range, so 1e-11 m of drift looks flat


def _as_trace(trace: Trace | str | Path) -> Trace:
    return trace if isinstance(trace, dict) else load_trace(trace)


def _save(fig: Figure, out: str | Path) -> Path:
    out = Path(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=130)
    except OSError as exc:
        raise BrachiaError(f"{out}: cannot write figure: {exc.strerror or exc}") from None
    except ValueError as exc:  # unknown extension
        raise BrachiaError(f"{out}: {exc}") from None
    return out


def _reach_times(trace: Trace) -> np.ndarray:
    """Times at which ``bars_reached`` went up (a hook seated on the target bar)."""
    bars = np.asarray(trace["bars_reached"])
    return np.asarray(trace["t"])[1:][np.diff(bars) > 0]


def _shade_phases(ax, trace: Trace) -> None:
    """Grey spans where the right hand reaches (phase 1); white: the left hand reaches."""
    t, phase = np.asarray(trace["t"]), np.asarray(trace["phase"])
    if len(t) < 2 or not (phase == 1).any():
        return
    edges = np.flatnonzero(np.diff(np.r_[0, (phase == 1).astype(int), 0]))
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        ax.axvspan(t[start], t[min(stop, len(t) - 1)], color=PHASE_COLOR, lw=0, zorder=0)


def plot_torso_positions(
    traces: Sequence[Trace | str | Path], out_png: str | Path, *, axes: str = "xyz"
) -> Path:
    """Torso (base link) x, y, z vs time, one line per trace labelled with its ``label``.

    Dots on the x panel mark the times a bar was reached. ``axes`` picks the panels
    (``"xy"`` for the paper's two).
    """
    traces = [_as_trace(t) for t in traces]
    if not traces:
        raise BrachiaError("no traces to plot")
    unknown = set(axes) - set("xyz")
    if unknown or not axes:
        raise BrachiaError(f"axes must be letters of 'xyz', got {axes!r}")
    index = {"x": 0, "y": 1, "z": 2}
    fig = Figure(figsize=(8, 1.2 + 2.0 * len(axes)))
    FigureCanvasAgg(fig)
    panels = fig.subplots(len(axes), 1, sharex=True, squeeze=False)[:, 0]
    colors = [f"C{i % 10}" for i in range(len(traces))]
    for ax, name in zip(panels, axes, strict=True):
        for trace, color in zip(traces, colors, strict=True):
            t, pos = trace["t"], trace["base_pos"][:, index[name]]
            ax.plot(t, pos, color=color, lw=1.2, label=trace["label"] or None)
            if name == "x":
                reached = _reach_times(trace)
                ax.plot(reached, np.interp(reached, t, pos), ".", color=color, ms=5)
        ax.set_ylabel(f"torso {name} (m)")
        ax.grid(alpha=0.3)
        low, high = ax.get_ylim()
        if high - low < MIN_SPAN:
            middle = 0.5 * (low + high)
            ax.set_ylim(middle - 0.5 * MIN_SPAN, middle + 0.5 * MIN_SPAN)
    panels[-1].set_xlabel("time (s)")
    handles, labels = panels[0].get_legend_handles_labels()
    if labels:
        panels[0].legend(fontsize=7, ncol=2 if len(labels) > 4 else 1, loc="best")
    engines = sorted({t["engine"] for t in traces})
    fig.suptitle(f"Torso position over time ({', '.join(engines)}; dots: bar reached)", fontsize=10)
    fig.tight_layout()
    return _save(fig, out_png)


def plot_energy_pitch(trace: Trace | str | Path, out_png: str | Path) -> Path:
    """One episode as the paper's hardware log.

    Top: forward torso position x (left axis) and pitch from ``base_quat`` in degrees
    (right axis). Bottom: torso mechanical energy and the reference e_ref (dashed).
    Grey spans: the right hand reaches (phase 1); vertical lines: a bar was reached.
    """
    trace = _as_trace(trace)
    t = np.asarray(trace["t"])
    fig = Figure(figsize=(8, 5.5))
    FigureCanvasAgg(fig)
    top, bottom = fig.subplots(2, 1, sharex=True)
    for ax in (top, bottom):
        _shade_phases(ax, trace)
        for when in _reach_times(trace):
            ax.axvline(when, color="tab:green", lw=0.8, alpha=0.6)
        ax.grid(alpha=0.3)

    top.plot(t, trace["base_pos"][:, 0], color="tab:blue", lw=1.2)
    top.set_ylabel("forward position x (m)", color="tab:blue")
    top.tick_params(axis="y", colors="tab:blue")
    pitch_ax = top.twinx()
    pitch_ax.plot(t, np.degrees(base_pitch(trace["base_quat"])), color="tab:red", lw=1.0)
    pitch_ax.set_ylabel("pitch (deg)", color="tab:red")
    pitch_ax.tick_params(axis="y", colors="tab:red")

    e_ref = float(trace["energy_reference"])
    bottom.plot(t, trace["energy"], color="tab:purple", lw=1.2, label="torso energy")
    bottom.axhline(e_ref, color="k", ls="--", lw=1.0, label=f"$e_{{ref}}$ = {e_ref:g} J")
    bottom.set_ylabel("energy (J)")
    bottom.set_xlabel("time (s)")
    bottom.legend(fontsize=8, loc="best")
    title = trace["label"] or "trace"
    fig.suptitle(f"{title} ({trace['engine']}): base position, pitch and energy", fontsize=10)
    fig.tight_layout()
    return _save(fig, out_png)


__all__ = ["plot_torso_positions", "plot_energy_pitch"]
