"""Read a deploy cycle log (`brachia deploy --log FILE`): its summary as JSON (the phases
completed, as the paper table counts them; brachia_cli.deploy.summary), each joint's
fastest reply, and optionally one joint's last policy cycles with the torque its command
asked for at the reply's state. `brachia deploy --hil --policy ...` prints the same
summary at its end; this reads a log again, later.

    brachia deploy --hil --course hw4 --policy default --yes --log /tmp/hil.jsonl
    python scripts/hil_log.py /tmp/hil.jsonl
    python scripts/hil_log.py /tmp/hil.jsonl --joint l_shoulder_roll --last 9
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from brachia_cli.course.resolve import resolve_course
from brachia_cli.deploy.summary import control_cycles, read_records, summarize
from brachia_cli.evaluation.evaluate import ATTEMPT_RADIUS
from brachia_cli.robot.model import load_robot


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("log", type=Path)
    parser.add_argument("--course", default="hw4")
    parser.add_argument("--phases", type=int, default=None,
                        help="count at most this many (default: one per bar after the first)")
    parser.add_argument("--joint", help="print this joint's last policy cycles")
    parser.add_argument("--last", type=int, default=8)
    args = parser.parse_args(argv)
    records = read_records(args.log)
    names = records[0]["joint_names"]
    cycles = control_cycles(records, "policy")
    if not cycles:
        raise SystemExit(f"{args.log}: no policy cycles")
    summary = summarize(records, load_robot(), resolve_course(args.course).bars,
                        ATTEMPT_RADIUS, args.phases)
    print(json.dumps(summary.as_dict()))
    peak = np.abs(np.array([c["qd"] for c in cycles])).max(axis=0)
    print("fastest reply (rad/s): "
          + ", ".join(f"{n} {v:.1f}" for n, v in zip(names, peak, strict=True)))
    if args.joint:
        j = names.index(args.joint)
        for c in cycles[-args.last:]:
            asked = c["kp"][j] * (c["q_target"][j] - c["q"][j]) - c["kd"][j] * c["qd"][j]
            print(f"t {c['t']:.4f}  q {c['q'][j]:+.3f}  qd {c['qd'][j]:+.2f}  "
                  f"tau {c['tau'][j]:+.2f}  target {c['q_target'][j]:+.3f}  "
                  f"asked {asked:+.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
