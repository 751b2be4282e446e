"""The robust stage's pilot table: one row per checkpoint measured by measure.sh, from
lab/robust/eval/NAME_<course>.json. Run from the repository root:
    python3 lab/robust/table.py [NAME ...]     (default: every NAME there, sorted)"""

import json
import sys
from pathlib import Path

EVAL = Path(__file__).parent / "eval"
COURSES = ("flat400", "circular36", "incline5", "flat400-pybullet")


def pct(x):
    return "–" if x is None else f"{100 * x:.1f} %"


def row(name: str) -> str:
    cells = [name]
    for course in COURSES:
        path = EVAL / f"{name}_{course}.json"
        if not path.exists():
            cells += ["–"] * {"flat400": 3, "flat400-pybullet": 1}.get(course, 2)
            continue
        t = json.loads(path.read_text())["total"]
        if course == "flat400-pybullet":
            cells.append(f"{t['bars_reached_mean']:.2f} ({t['bars_before_stop_mean']:.2f})")
        elif course == "flat400":
            good = t["envelope_non_falling"]
            cells += [f"{t['bars_reached_mean']:.2f} ({t['bars_before_stop_mean']:.2f})",
                      str(t["falls"]),
                      f"{t['envelope_non_falling_stopped']} / {good}"]
        else:
            cells += [f"{pct(t['reach_success_rate'])} of {t['reach_attempts']}",
                      f"{pct(t['left_reach_success_rate'])} / "
                      f"{pct(t['right_reach_success_rate'])}"]
    return "| " + " | ".join(cells) + " |"


names = sys.argv[1:] or sorted({p.name.rsplit("_", 1)[0] for p in EVAL.glob("*.json")})
print("| checkpoint | flat400 bars / 60 s (before the envelope's stop) | falls | "
      "envelope stops, good trials | circular36 reach success | left / right | "
      "incline5 reach success | left / right | PyBullet flat400 bars / 60 s (10) |")
print("|---|---|---|---|---|---|---|---|---|")
for name in names:
    print(row(name))
