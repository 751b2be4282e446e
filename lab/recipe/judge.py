"""The verdicts of lab/recipe/judge.sh's measurements, one row per judged run: MuJoCo and
PyBullet bars per 60 s flat400 trial (mean, and the sample sd over the 4 MuJoCo eval seeds),
the hw4 HIL phases, and whether the run passes the rule in lab/README.md (>= 20 bars in
each engine, 3 of 3 phases). Beside them, the MuJoCo trials as deploy would run them:
the bars before the safety envelope's stop, and the share of the non-falling trials it
stops ("deployable": at most 5 %). The passing runs that are deployable go first; among
them, the one with the most MuJoCo bars ships."""

import gzip
import json
import statistics
import sys
from pathlib import Path

from brachia_cli.course.resolve import resolve_course
from brachia_cli.deploy.summary import count_phases
from brachia_cli.robot.model import load_robot

BARS, PHASES, STOPPED = 20.0, 3, 0.05


def total(path: Path) -> dict:
    return json.loads(path.read_text())["total"]


def bars(path: Path) -> float:
    return total(path)["bars_reached_mean"]


def phases(log: Path) -> int:
    with gzip.open(log, "rt") as f:
        records = [json.loads(x) for x in f if x.strip()]
    done = count_phases(records, load_robot(), resolve_course("hw4").bars, radius_m=0.08)
    return done.completed


rows = []
for folder in map(Path, sys.argv[1:]):
    reports = sorted(folder.glob("flat400_mujoco_s*.json"))
    per_seed = [bars(p) for p in reports]
    mujoco = statistics.mean(per_seed)
    totals = [total(p) for p in reports]
    # reports written before eval counted it have none
    before = (statistics.mean(t["bars_before_stop_mean"] for t in totals)
              if all("bars_before_stop_mean" in t for t in totals) else None)
    good = sum(t["envelope_non_falling"] for t in totals)
    stopped = sum(t["envelope_non_falling_stopped"] for t in totals) / good if good else 1.0
    spread = statistics.stdev(per_seed) if len(per_seed) > 1 else 0.0  # over eval seeds
    pybullet = bars(folder / "flat400_pybullet.json")
    hil = phases(folder / "hil_hw4.jsonl.gz")
    ok = mujoco >= BARS and pybullet >= BARS and hil >= PHASES and len(per_seed) == 4
    rows.append((folder.name, mujoco, spread, pybullet, hil, ok, before, stopped))
print("| run | MuJoCo bars / 60 s (4 x 30) | PyBullet bars / 60 s (10) | hw4 HIL phases | "
      "passes | MuJoCo bars before the envelope's stop | non-falling trials it stops |")
print("|---|---|---|---|---|---|---|")
for name, mujoco, spread, pybullet, hil, ok, before, stopped in rows:
    print(f"| {name} | {mujoco:.2f} ± {spread:.2f} | {pybullet:.2f} | {hil} of 3 | "
          f"{'yes' if ok else 'no'} | {'–' if before is None else f'{before:.2f}'} | "
          f"{100 * stopped:.1f} % |")
passing = [r for r in rows if r[5]]
# deployable first (the envelope stops at most 5 % of the good trials), then MuJoCo bars
best = max(passing, key=lambda r: (r[7] <= STOPPED, r[1])) if passing else None
print("ships:", best[0] if best else "none passes",
      "" if best is None or best[7] <= STOPPED else "(not deployable: the envelope stops "
      f"{100 * best[7]:.1f} % of its good trials)")
