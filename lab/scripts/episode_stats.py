"""A run's bars reached (metrics.jsonl's running count) and episode statistics (falls,
bars reached per finished episode, length, stalls, overspeeds), in means over windows of
iterations.

Read from `metrics.jsonl`'s ``episode`` field, which runs record since 2026-12-18; runs
from before it have them only in their tensorboard event files (``runs/NAME/events.*``,
not committed), which this reads with ``--tensorboard``.

    python lab/scripts/episode_stats.py lab/runs/NAME --window 100
    python lab/scripts/episode_stats.py runs/NAME --window 100 --tensorboard
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from run_record import metrics_rows  # noqa: E402  (a sibling script, not a package)


def running_bars(run: Path) -> list[float]:
    """metrics.jsonl's ``bars_reached``: the running count of the envs' current
    episodes, averaged over the envs (what `brachia plot curves` draws)."""
    return [row["bars_reached"] for row in metrics_rows(run)]


def from_metrics(run: Path) -> dict[str, list[float]]:
    series: dict[str, list[float]] = {}
    for row in metrics_rows(run):
        for key, value in row.get("episode", {}).items():
            series.setdefault(key, []).append(value)
    return series


def from_tensorboard(run: Path) -> list[dict[str, list[float]]]:
    """One dict per event file (a resumed run has one per sitting)."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    out = []
    for path in sorted(run.glob("events.*")):
        acc = EventAccumulator(str(path), size_guidance={"scalars": 0})
        acc.Reload()
        out.append({tag.removeprefix("Episode/"): [e.value for e in acc.Scalars(tag)]
                    for tag in acc.Tags()["scalars"] if tag.startswith("Episode/")})
    return out


def window_means(values, window: int) -> list[float]:
    v = np.asarray(values, dtype=float)
    return [round(float(v[i:i + window].mean()), 3) for i in range(0, len(v), window)]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--window", type=int, default=100)
    parser.add_argument("--tensorboard", action="store_true",
                        help="read the run's tensorboard event files instead")
    args = parser.parse_args(argv)
    bars = running_bars(args.run)
    print(f"metrics/bars_reached {len(bars)} "
          + " ".join(f"{m:.3f}" for m in window_means(bars, args.window)))
    parts = from_tensorboard(args.run) if args.tensorboard else [from_metrics(args.run)]
    if not any(parts):
        raise SystemExit(f"{args.run}: no episode statistics")
    for part in parts:
        for key, values in part.items():
            print(f"Episode/{key} {len(values)} "
                  + " ".join(f"{m:.3f}" for m in window_means(values, args.window)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
