"""Sum lab/stage2/measure.sh's evaluations: per policy tag, bars per 60 s flat400 trial
(the seeds' means, their mean and sd), falls, e - e_ref (each seed's 5th/50th/95th
percentile over all its steps; the table gives the seeds' mean of each), the 200 Hz joint
speeds, and the torso's tilt. Usage: python lab/stage2/summarise.py [lab/stage2/eval]"""

import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

folder = Path(sys.argv[1] if len(sys.argv) > 1 else "lab/stage2/eval")
by = defaultdict(list)
for path in sorted(folder.glob("*_s*.json")):
    by[path.stem.rsplit("_s", 1)[0]].append(json.loads(path.read_text()))
print("| policy | trials | bars / 60 s (seed means) | mean ± sd | falls | "
      "e - e_ref p5 / p50 / p95 (J) | fastest joint median, max (rad/s) | "
      "trials past a motor limit (200 Hz) | tilt max median (deg) | trials past 75 deg |")
print("|---|---|---|---|---|---|---|---|---|---|")
for tag, reports in by.items():
    totals = [r["total"] for r in reports]
    means = [t["bars_reached_mean"] for t in totals]
    sd = np.std(means, ddof=1) if len(means) > 1 else float("nan")
    pct = [np.mean([t[f"energy_error_p{q}_j"] for t in totals]) for q in (5, 50, 95)]
    peaks = [e["joint_speed_max"] for r in reports for e in r["per_episode"]]
    tilts = [e["tilt_max_deg"] for r in reports for e in r["per_episode"]]
    print(f"| {tag} | {sum(t['episodes'] for t in totals)} | "
          f"{', '.join(f'{m:.2f}' for m in means)} | {np.mean(means):.2f} ± {sd:.2f} | "
          f"{sum(t['falls'] for t in totals)} | {' / '.join(f'{p:.1f}' for p in pct)} | "
          f"{np.median(peaks):.1f}, {max(peaks):.1f} | "
          f"{sum(t['overspeeds_peak'] for t in totals)} | {np.median(tilts):.0f} | "
          f"{sum(t['tilts'] for t in totals)} |")
