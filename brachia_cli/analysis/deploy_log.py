"""The paper's hardware-log figure from a deploy log (``brachia plot deploy LOG``).

As on the paper's hardware, the torso's position, pitch and energy are estimated from
the IMU and the joint angles by forward kinematics: during a phase the support hook is
taken to stay where it hangs, the torso hangs below it through the support arm; when
the phase flips the new support hook becomes the anchor, so the estimate stays
continuous. Velocity is differentiated and low-pass filtered (first order, 5 Hz).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from brachia_cli.errors import BrachiaError
from brachia_cli.robot.kinematics import link_frames
from brachia_cli.robot.rotations import quat_to_rot


def read_log(path: str | Path) -> tuple[dict, list[dict], list[dict]]:
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise BrachiaError(f"{path}: cannot read deploy log: {exc.strerror}") from exc
    header, cycles, events = None, [], []
    for n, line in enumerate(lines, 1):
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            raise BrachiaError(f"{path} line {n}: not a deploy log record ({exc.msg})") from exc
        if rec.get("header"):
            header = rec
        elif "event" in rec:
            events.append(rec)
        elif "q" in rec and rec.get("imu_quat") is not None:
            cycles.append(rec)
    if header is None:
        raise BrachiaError(f"{path}: not a brachia deploy log (no header line)")
    if not cycles:
        raise BrachiaError(f"{path}: no control cycles with IMU data to plot")
    return header, cycles, events


def estimate_torso(robot, cycles: list[dict], cutoff_hz: float = 5.0) -> dict:
    """Torso position (forward, up), pitch and mechanical energy from IMU + joints."""
    t = np.array([c["t"] for c in cycles])
    pos = np.zeros((len(cycles), 3))
    pitch = np.zeros(len(cycles))
    anchor = None
    support = None
    for i, c in enumerate(cycles):
        R = quat_to_rot(np.asarray(c["imu_quat"]))
        frames = link_frames(robot, np.asarray(c["q"]))
        hooks = [frames[h.link] @ np.append(h.arc_centre, 1.0) for h in robot.hooks]
        side = 1 - int(c["phase"])
        hook_world_offset = R @ hooks[side][:3]  # torso -> support hook, world axes
        if anchor is None:  # the first support hook hangs on the bar at the origin
            anchor = np.zeros(3)
            support = side
        elif side != support:  # the new support hook takes over where it is now
            anchor = pos[i - 1] + hook_world_offset
            support = side
        pos[i] = anchor - hook_world_offset
        pitch[i] = math.degrees(math.atan2(R[0, 2], R[2, 2]))
    pos -= pos[0] * np.array([1.0, 1.0, 0.0])  # start at x = y = 0; z relative to the bar
    dt = np.gradient(t)
    vel = np.gradient(pos, axis=0) / dt[:, None]
    alpha = np.clip(2 * np.pi * cutoff_hz * dt / (1 + 2 * np.pi * cutoff_hz * dt), 0, 1)
    filt = np.zeros_like(vel)
    for i in range(1, len(vel)):
        filt[i] = filt[i - 1] + alpha[i] * (vel[i] - filt[i - 1])
    m = robot.torso_mass
    # z is relative to the first support bar (the origin), as the paper's e_ref is
    energy = 0.5 * m * (filt**2).sum(1) + m * 9.81 * pos[:, 2]
    return {"t": t, "pos": pos, "pitch_deg": pitch, "energy": energy,
            "phase": np.array([c["phase"] for c in cycles])}


def deploy_log_figure(header: dict, cycles: list[dict], events: list[dict], robot,
                      title: str) -> Figure:
    """Top: torso forward position and pitch (twin axes, one legend for both), safety
    stops; bottom: torso energy against e_ref; dotted lines where the phase switches."""
    est = estimate_torso(robot, cycles)
    fig = Figure(figsize=(9, 6))
    FigureCanvasAgg(fig)
    ax1 = fig.add_subplot(2, 1, 1)
    ax1.plot(est["t"], est["pos"][:, 0], color="tab:blue", label="torso x (forward)")
    ax1.set_ylabel("torso x (m)")
    ax2 = ax1.twinx()
    ax2.plot(est["t"], est["pitch_deg"], color="tab:orange", label="torso pitch")
    ax2.set_ylabel("pitch (deg)")
    ax1.set_title(f"deploy log {title}: estimated from IMU and joint angles")
    stops = [e for e in events if e["event"] == "safety"]
    for k, e in enumerate(stops):
        ax1.axvline(e["t"], color="red", lw=1, label="safety stop" if k == 0 else None)
        ax1.annotate(e["rule"], (e["t"], ax1.get_ylim()[1]), color="red", fontsize=8,
                     va="top")
    ax3 = fig.add_subplot(2, 1, 2, sharex=ax1)
    ax3.plot(est["t"], est["energy"], color="tab:green", label="torso energy")
    ax3.axhline(header.get("energy_reference", robot.energy_reference), ls="--", color="k",
                label="e_ref")
    ax3.set_xlabel("time (s)")
    ax3.set_ylabel("energy (J)")
    edges = np.flatnonzero(np.diff(est["phase"])) + 1
    for ax in (ax1, ax3):
        ax.grid(alpha=0.3)
        for n, k in enumerate(edges):
            ax.axvline(est["t"][k], color="0.6", lw=0.8, ls=":",
                       label="phase switch" if n == 0 else None)
    handles, labels = ax1.get_legend_handles_labels()
    twin_handles, twin_labels = ax2.get_legend_handles_labels()
    ax2.legend(handles + twin_handles, labels + twin_labels, loc="upper left", fontsize=8)
    ax3.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    return fig


def plot_deploy_log(log: str | Path, out: str | Path, robot=None) -> Path:
    from brachia_cli.robot.model import load_robot

    robot = robot or load_robot()
    header, cycles, events = read_log(log)
    fig = deploy_log_figure(header, cycles, events, robot, Path(log).name)
    fig.savefig(out, dpi=120)
    return Path(out)
