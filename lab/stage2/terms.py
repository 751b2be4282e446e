"""Each reward term's mean episode sum in a run's TensorBoard log, over two iteration
windows (the start and the end of a stage-2 screening run). Usage:
  python lab/stage2/terms.py RUN_DIR [FIRST_FROM FIRST_TO LAST_FROM LAST_TO]"""

import sys
from pathlib import Path

from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

run = Path(sys.argv[1])
a0, a1, b0, b1 = (int(x) for x in (sys.argv[2:6] if len(sys.argv) > 5 else (20, 60, 220, 261)))
events = EventAccumulator(str(next(run.glob("events.out.tfevents.*"))),
                          size_guidance={"scalars": 0})
events.Reload()


def mean(values, lo, hi):
    xs = [e.value for e in values if lo <= e.step < hi]
    return sum(xs) / len(xs) if xs else float("nan")


print(f"| term | iterations {a0}-{a1 - 1} | iterations {b0}-{b1 - 1} |")
print("|---|---|---|")
for tag in events.Tags()["scalars"]:
    if tag.startswith("Episode_Reward/"):
        values = events.Scalars(tag)
        print(f"| {tag.split('/', 1)[1]} | {mean(values, a0, a1):.2f} | {mean(values, b0, b1):.2f} |")
