"""Read a deploy cycle log (`brachia deploy --log FILE`): the phases completed (as the
paper table counts them), each joint's fastest reply, and optionally one joint's last
policy cycles with the torque its command asked for at the reply's state.

    brachia deploy --hil --course hw4 --policy default --yes --log /tmp/hil.jsonl
    python scripts/hil_log.py /tmp/hil.jsonl
    python scripts/hil_log.py /tmp/hil.jsonl --joint l_shoulder_roll --last 9
"""

from __future__ import annotations

import argparse
import gzip
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from paper_table import hil_phases  # noqa: E402 - the table's own reading


def read_log(path: Path) -> list[dict]:
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt") as f:
        return [json.loads(line) for line in f if line.strip()]


def policy_cycles(records: list[dict]) -> list[dict]:
    return [r for r in records if r.get("stage") == "policy" and "qd" in r]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("log", type=Path)
    parser.add_argument("--course", default="hw4")
    parser.add_argument("--phases", type=int, default=3)
    parser.add_argument("--joint", help="print this joint's last policy cycles")
    parser.add_argument("--last", type=int, default=8)
    args = parser.parse_args(argv)
    records = read_log(args.log)
    names = records[0]["joint_names"]
    cycles = policy_cycles(records)
    if not cycles:
        raise SystemExit(f"{args.log}: no policy cycles")
    print(json.dumps(hil_phases(args.log, args.course, args.phases)))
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
