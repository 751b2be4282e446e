"""Two or more training runs side by side, at the same iterations (an ablation of one run).

    python scripts/compare_runs.py docs/results/runs/A docs/results/runs/B -o fig.png

Prints, per window of iterations, the mean of bars reached, the waypoint pass rates
(w1..w5) and the episode length of each run, and plots bars reached and the w2 pass rate
vs iteration. Runs are labelled by their directory names. Only iterations every run has
are compared.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def load(run: Path) -> dict[str, np.ndarray]:
    rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()
            if line.strip()]
    return {
        "iteration": np.array([r["iteration"] for r in rows]),
        "bars": np.array([r["bars_reached"] for r in rows]),
        "passes": np.array([r["waypoint_pass_rate"] for r in rows]),
        "length": np.array([r["mean_episode_length"] for r in rows]),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--window", type=int, default=200, help="iterations per row")
    ap.add_argument("-o", "--output", type=Path, help="figure (.png)")
    args = ap.parse_args()
    data = {run.name: load(run) for run in args.runs}
    last = min(int(d["iteration"].max()) for d in data.values())
    print(f"iterations 0..{last}, windows of {args.window}; per run: bars reached, "
          "pass w1..w5, episode length (steps)")
    for start in range(0, last + 1, args.window):
        cells = []
        for d in data.values():
            sel = (d["iteration"] >= start) & (d["iteration"] < min(start + args.window,
                                                                    last + 1))
            p = d["passes"][sel].mean(axis=0)
            cells.append(f"{d['bars'][sel].mean():.3f} "
                         + " ".join(f"{x:.2f}" for x in p)
                         + f" {d['length'][sel].mean():5.0f}")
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
