"""The verdicts of lab/recipe/judge.sh's measurements, one row per judged run: MuJoCo and
PyBullet bars per 60 s flat400 trial (mean, and the sample sd over the 4 MuJoCo eval seeds),
the hw4 HIL phases, and whether the run passes the rule in lab/README.md (>= 20 bars in
each engine, 3 of 3 phases). The passing run with the most MuJoCo bars ships."""

import gzip
import json
import statistics
import sys
from pathlib import Path

from brachia_cli.course.resolve import resolve_course
from brachia_cli.deploy.summary import count_phases
from brachia_cli.robot.model import load_robot

BARS, PHASES = 20.0, 3


def bars(path: Path) -> float:
    return json.loads(path.read_text())["total"]["bars_reached_mean"]


def phases(log: Path) -> int:
    with gzip.open(log, "rt") as f:
        records = [json.loads(x) for x in f if x.strip()]
    done = count_phases(records, load_robot(), resolve_course("hw4").bars, radius_m=0.08)
    return done.completed


rows = []
for folder in map(Path, sys.argv[1:]):
    per_seed = [bars(p) for p in sorted(folder.glob("flat400_mujoco_s*.json"))]
    mujoco = statistics.mean(per_seed)
    spread = statistics.stdev(per_seed) if len(per_seed) > 1 else 0.0  # over eval seeds
    pybullet = bars(folder / "flat400_pybullet.json")
    hil = phases(folder / "hil_hw4.jsonl.gz")
    ok = mujoco >= BARS and pybullet >= BARS and hil >= PHASES and len(per_seed) == 4
    rows.append((folder.name, mujoco, spread, pybullet, hil, ok))
print("| run | MuJoCo bars / 60 s (4 x 30) | PyBullet bars / 60 s (10) | hw4 HIL phases | passes |")
print("|---|---|---|---|---|")
for name, mujoco, spread, pybullet, hil, ok in rows:
    print(f"| {name} | {mujoco:.2f} ± {spread:.2f} | {pybullet:.2f} | {hil} of 3 | "
          f"{'yes' if ok else 'no'} |")
passing = [r for r in rows if r[5]]
print("ships:", max(passing, key=lambda r: r[1])[0] if passing else "none passes")
