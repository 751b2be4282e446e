"""A run's saved checkpoints, measured the way a shipped policy is: the follower's
one-bar start (MuJoCo, 16 envs, one 4 s phase, thresholds 0.6, as ``brachia follower
--start one-bar``) and flat400 from the hardware start (``brachia eval --course flat400
--seconds S --episodes E``: MuJoCo, seed 0, the run's own task, so its swap rule).

    python lab/scripts/scan_checkpoints.py RUN [EVERY] [SECONDS] [EPISODES]

RUN is a run directory with ``checkpoints/model_N.pt`` files; every EVERY-th iteration
(default 250) is measured, and the latest; SECONDS defaults to 20, EPISODES to 10.
Prints one Markdown table row per checkpoint.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path


def checkpoints(run: Path, every: int) -> list[tuple[int, Path]]:
    found = {}
    for path in (run / "checkpoints").glob("model_*.pt"):
        iteration = int(re.fullmatch(r"model_(\d+)\.pt", path.name)[1])
        found[iteration] = path
    if not found:
        raise SystemExit(f"{run}: no checkpoints/model_N.pt")
    last = max(found)
    keep = {i for i in found if (i + 1) % every == 0} | {last}
    return [(i, found[i]) for i in sorted(keep)]


def brachia(*args: str) -> dict:
    """Run a brachia command that writes --json, and return its report."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "report.json"
        subprocess.run(["brachia", *args, "--json", str(out)], check=True,
                       stdout=subprocess.DEVNULL)
        return json.loads(out.read_text())


def main(argv: list[str]) -> None:
    if not argv:
        raise SystemExit(__doc__)
    run = Path(argv[0])
    every = int(argv[1]) if len(argv) > 1 else 250
    seconds = argv[2] if len(argv) > 2 else "20"
    episodes = argv[3] if len(argv) > 3 else "10"
    print(f"| iteration | one-bar reached | flat400 bars per {seconds} s trial ({episodes}) "
          "| mean | falls |")
    print("|---|---|---|---|---|")
    for iteration, path in checkpoints(run, every):
        follower = brachia("follower", "--policy", str(path), "--engine", "mujoco",
                           "--start", "one-bar", "--seconds", "4", "--threshold", "0.6")
        one_bar = follower["results"][0]["reached"]
        report = brachia("eval", "--policy", str(path), "--course", "flat400", "--seconds",
                         seconds, "--episodes", episodes)
        bars = [e["bars_reached"] for e in report["per_episode"]]
        print(f"| {iteration} | {one_bar:.0%} | {', '.join(str(b) for b in bars)} | "
              f"{sum(bars) / len(bars):.1f} | {report['total']['falls']} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
