"""The w4 and w5 pass rates of stage 1 from scratch, with and without the motors' line and
the command delay: `python3 lab/motors_scratch/table.py` (from the repository root)."""

import gzip
import json
import statistics
from pathlib import Path

RUNS = {
    "wgrl14-scratch-s0 (the lineage's run 1: no line, no delay; 2 physics threads)":
        "lab/runs/wgrl14-scratch-s0/metrics.jsonl.gz",
    "scratch-ideal-s0 (no line, no delay)":
        "lab/motors_scratch/runs/scratch-ideal-s0.metrics.jsonl.gz",
    "scratch-line-s0 (the line, voltage ±10 %, no delay)":
        "lab/motors_scratch/runs/scratch-line-s0.metrics.jsonl.gz",
    "recipe-motors-s0 (the line and the delay, as the recipe had them)":
        "lab/runs/recipe-motors-s0/metrics.jsonl.gz",
    "recipe-motors-s1 (the same, seed 1)": "lab/runs/recipe-motors-s1/metrics.jsonl.gz",
    "recipe-default-s0 (the recipe now: no line, no delay in stages 1-7)":
        "lab/runs/recipe-default-s0/metrics.jsonl.gz",
    "recipe-default-s1 (the same, seed 1)": "lab/runs/recipe-default-s1/metrics.jsonl.gz",
}
SPANS = ((200, 299), (300, 399), (700, 849))


def rows(path: Path) -> list[dict]:
    with gzip.open(path, "rt") as f:
        return [json.loads(x) for x in f if x.strip()]


def mean(r, lo, hi, k) -> str:
    values = [x["waypoint_pass_rate"][k] for x in r if lo <= x["iteration"] <= hi]
    return f"{statistics.mean(values):.2f}" if len(values) == hi - lo + 1 else "-"


print("| run | " + " | ".join(f"w4, {lo}-{hi}" for lo, hi in SPANS) + " | "
      + " | ".join(f"w5, {lo}-{hi}" for lo, hi in SPANS[1:]) + " |")
print("|---|" + "---|" * (len(SPANS) * 2 - 1))
for name, path in RUNS.items():
    if not Path(path).is_file():
        continue
    r = rows(Path(path))
    print(f"| {name} | " + " | ".join(mean(r, lo, hi, 3) for lo, hi in SPANS) + " | "
          + " | ".join(mean(r, lo, hi, 4) for lo, hi in SPANS[1:]) + " |")
