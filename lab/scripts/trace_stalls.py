"""Where a flat400 trial stops making progress, read from `brachia eval --traces DIR`.

For each episode trace: bars reached, the time of the last reach, the share of the time
after it with both hooks on bars and with only the reaching hand's hook on one, and the
hands' lateral positions (y, along the bars) at the start and the end. The hands start
37 cm apart (left +y, right -y); a negative separation at the end means they have
crossed. Last, the torso's largest turn about the vertical (yaw from the course's +x,
degrees) in the trial, which the actor does not see, and its turn at the end. And how
the trial ends: the hand the phase has reaching, and how long the torso has stayed
within 2 cm of where it ends (a still hang: the policy has stopped moving). And how much
of the time before the last reach each shoulder roll spends within 0.03 rad of a limit
(the default robot's limits, +-0.6 rad; the still hang sits at both ends).

    brachia eval --policy default --course flat400 --seconds 60 --traces /tmp/tr60 \\
        --json /tmp/eval60.json
    python lab/scripts/trace_stalls.py /tmp/tr60
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def torso_yaw(quat: np.ndarray) -> np.ndarray:
    """(T,) degrees: the heading of the torso's x axis from the world's +x, of (T, 4)
    w x y z quaternions."""
    w, x, y, z = quat.T
    return np.degrees(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def still_seconds(base_pos: np.ndarray, times: np.ndarray, radius: float = 0.02) -> float:
    """Seconds at the end of a trace over which the torso stays within ``radius`` (m) of
    where it ends."""
    away = np.flatnonzero(np.linalg.norm(base_pos - base_pos[-1], axis=1) > radius)
    start = int(away[-1]) + 1 if len(away) else 0
    return round(float(times[-1] - (times[start - 1] if start else 0.0)), 2)


ROLLS = ("l_shoulder_roll", "r_shoulder_roll")


def roll_limits() -> dict[str, tuple[int, float, float]]:
    """Each shoulder roll's column in a trace's ``q`` and its limits, from the default
    robot (the one ``brachia eval`` runs)."""
    from brachia_cli.robot.model import load_robot

    robot = load_robot()
    names = list(robot.joint_names)
    return {name: (names.index(name), float(robot.lower[names.index(name)]),
                   float(robot.upper[names.index(name)])) for name in ROLLS}


def at_limit(q: np.ndarray, limit: tuple[int, float, float],
             margin: float = 0.03) -> float | None:
    """The share of the rows of ``q`` (T, J) with joint ``limit[0]`` within ``margin`` of
    its limits ``limit[1:]``."""
    if not len(q):
        return None
    joint, lower, upper = limit
    near = (q[:, joint] < lower + margin) | (q[:, joint] > upper - margin)
    return round(float(near.mean()), 2)


def reacher_only(phase: np.ndarray, engaged: np.ndarray) -> float:
    """The share of steps on which the hand the phase has reaching is the only hook on a
    bar: the support's grip lost, the phase asking the holding hand to let go."""
    if not len(phase):
        return 0.0
    rows = np.arange(len(phase))
    hand = phase.astype(int)
    only = engaged[rows, hand] & ~engaged[rows, 1 - hand]
    return round(float(only.mean()), 2)


def stall_rows(trace_dir: Path) -> list[dict]:
    limits = roll_limits()
    rows = []
    for path in sorted(trace_dir.glob("episode_*.npz")):
        t = np.load(path, allow_pickle=True)
        bars, engaged, hooks = t["bars_reached"], t["hook_engaged"], t["hook_pos"]
        times = t["t"]
        changes = np.flatnonzero(np.diff(bars)) + 1
        last = int(changes[-1]) if len(changes) else 0
        after = engaged[last:]
        yaw = torso_yaw(t["base_quat"])
        rows.append({
            "episode": path.stem,
            "bars": int(bars[-1]),
            "last_reach_s": round(float(times[last]), 2) if len(changes) else None,
            "length_s": round(float(times[-1]), 2),
            "both_hooked_after": round(float(after.all(axis=1).mean()), 2) if len(after) else 0.0,
            "reacher_only_after": reacher_only(t["phase"][last:], after),
            "separation_start_m": round(float(hooks[0, 0, 1] - hooks[0, 1, 1]), 2),
            "separation_end_m": round(float(hooks[-1, 0, 1] - hooks[-1, 1, 1]), 2),
            "yaw_max_deg": round(float(np.abs(yaw).max())),
            "yaw_end_deg": round(float(yaw[-1])),
            "reaching_end": ("left", "right")[int(t["phase"][-1])],
            "still_end_s": (still_seconds(t["base_pos"], times)
                            if "base_pos" in t.files else None),
            "l_roll_at_limit_before": (at_limit(t["q"][:last], limits[ROLLS[0]])
                                       if "q" in t.files else None),
            "r_roll_at_limit_before": (at_limit(t["q"][:last], limits[ROLLS[1]])
                                       if "q" in t.files else None),
        })
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trace_dir", type=Path)
    args = parser.parse_args(argv)
    rows = stall_rows(args.trace_dir)
    if not rows:
        raise SystemExit(f"{args.trace_dir}: no episode_*.npz traces")
    keys = list(rows[0])
    print("| " + " | ".join(keys) + " |")
    print("|" + "---|" * len(keys))
    for r in rows:
        print("| " + " | ".join(str(r[k]) for k in keys) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
