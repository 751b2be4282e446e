"""Two or more training runs side by side, at the same iterations (an ablation of one run).

    python lab/scripts/compare_runs.py lab/runs/A lab/runs/B -o fig.png

Prints, per window of iterations, the mean of bars reached, the waypoint pass rates
(w1..w5) and the episode length of each run, and, where every run logs them (since
``mean_beyond_limit``, 2026-12-21), the share of PPO's mean actions past the left and
right shoulder roll's limits and those joints' action noise std (rad): in a joint past
its limit, exploration changes nothing (brachia_cli/train/bounds.py). Plots bars reached
and the w2 pass rate vs iteration. The joint order and action scale are each run's
(config.yaml). Runs are labelled by their directory names. Only
iterations every run has are compared.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from run_record import metrics_rows  # noqa: E402  (a sibling script, not a package)

ROLLS = ("l_shoulder_roll", "r_shoulder_roll")


def _joints_and_scale(run: Path) -> tuple[list[str], float]:
    """The run's joint order and action scale (rad per unit action), from its config.yaml,
    else this brachia's robot and task defaults."""
    import yaml

    from brachia_cli.robot.model import load_robot
    from brachia_cli.task.config import TaskConfig

    config = run / "config.yaml"
    data = yaml.safe_load(config.read_text()) if config.is_file() else {}
    joints = (data.get("resolved") or {}).get("joint_names") or list(load_robot().joint_names)
    scale = (data.get("task") or {}).get("action_scale", TaskConfig().action_scale)
    return joints, float(scale)


def load(run: Path) -> dict[str, np.ndarray]:
    rows = metrics_rows(run)
    data = {
        "iteration": np.array([r["iteration"] for r in rows]),
        "bars": np.array([r["bars_reached"] for r in rows]),
        "passes": np.array([r["waypoint_pass_rate"] for r in rows]),
        "length": np.array([r["mean_episode_length"] for r in rows]),
    }
    if all(r.get("mean_beyond_limit") and r.get("action_std") for r in rows):
        joints, scale = _joints_and_scale(run)
        rolls = [joints.index(name) for name in ROLLS]
        data["beyond"] = np.array([r["mean_beyond_limit"] for r in rows])[:, rolls]
        data["std"] = np.array([r["action_std"] for r in rows])[:, rolls] * scale
    return data


def window_cell(d: dict[str, np.ndarray], sel: np.ndarray, limits: bool) -> str:
    """One run's numbers over the iterations ``sel``."""
    p = d["passes"][sel].mean(axis=0)
    cell = (f"{d['bars'][sel].mean():.3f} " + " ".join(f"{x:.2f}" for x in p)
            + f" {d['length'][sel].mean():5.0f}")
    if limits:
        past = d["beyond"][sel].mean(axis=0)
        std = d["std"][sel].mean(axis=0)
        cell += f" {past[0]:.2f} {past[1]:.2f} {std[0]:.4f} {std[1]:.4f}"
    return cell


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--window", type=int, default=200, help="iterations per row")
    ap.add_argument("-o", "--output", type=Path, help="figure (.png)")
    args = ap.parse_args(argv)
    data = {run.name: load(run) for run in args.runs}
    last = min(int(d["iteration"].max()) for d in data.values())
    limits = all("beyond" in d for d in data.values())
    print(f"iterations 0..{last}, windows of {args.window}; per run: bars reached, "
          "pass w1..w5, episode length (steps)"
          + (", roll means past their limit L R, roll noise std L R (rad)" if limits
             else ""))
    for start in range(0, last + 1, args.window):
        cells = []
        for d in data.values():
            sel = (d["iteration"] >= start) & (d["iteration"] < min(start + args.window,
                                                                    last + 1))
            cells.append(window_cell(d, sel, limits))
        print(f"{start:5d}-{min(start + args.window, last + 1) - 1:<5d} | " + " | ".join(cells))
    print("runs:", " | ".join(data))
    if args.output:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
        k = max(1, args.window // 10)
        smooth = lambda y: np.convolve(y, np.ones(k) / k, mode="valid")  # noqa: E731
        for name, d in data.items():
            sel = d["iteration"] <= last
            it = d["iteration"][sel][k - 1:]
            axes[0].plot(it, smooth(d["bars"][sel]), label=name)
            axes[1].plot(it, smooth(d["passes"][sel][:, 1]), label=name)
        axes[0].set(xlabel="iteration", ylabel="bars reached per episode")
        axes[1].set(xlabel="iteration", ylabel="w2 pass rate (phases)")
        axes[0].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(args.output, dpi=120)
        print("wrote", args.output)


if __name__ == "__main__":
    main()
