"""Is a fine-tune's weight change directed, or a random walk? The actor's layer weights
(no normaliser, no action std) of each CHECKPOINT, as a change from BASE's:

- its RMS, and per run the exponent of RMS against updates (a log-log fit over the run's
  checkpoints): 1 for a steady drift in one direction, 0.5 for a random walk;
- the cosine between every two changes. Two checkpoints of one random walk, after a and
  b updates (a < b), have cosine sqrt(a / b), printed beside it; two independent walks
  (another seed, another reward) have cosine near 0, and two runs pulled by one gradient
  have it near 1.

    python lab/scripts/weight_drift.py BASE CHECKPOINT... [--json OUT]

A checkpoint's updates since BASE are its iteration + 1 (a fine-tune started from BASE
counts from 0). Its run is the run name in its training config, else the folder it
belongs to (brachia_cli/policy/runs.py).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import torch

from brachia_cli.policy.load import load_checkpoint
from brachia_cli.policy.runs import resolve_checkpoint, run_of_checkpoint


def layer_vector(path: Path) -> tuple[torch.Tensor, int, str]:
    """The actor's layer weights and biases as one vector, the checkpoint's iteration and
    its run: the run name its training config gives, else the folder it belongs to."""
    ckpt = load_checkpoint(path)
    actor = ckpt["actor_state_dict"]
    keys = sorted(k for k in actor if k.startswith("mlp."))
    if not keys:
        raise SystemExit(f"{path}: no actor layers (mlp.*) in its actor_state_dict")
    run = ((ckpt.get("infos") or {}).get("train_config") or {}).get("run_name")
    return (torch.cat([actor[k].double().reshape(-1) for k in keys]), int(ckpt["iter"]),
            run or run_of_checkpoint(path).name)


def drift(base: str, checkpoints: list[str]) -> dict:
    base_vec, _, _ = layer_vector(resolve_checkpoint(base))
    rows = []
    for name in checkpoints:
        path = resolve_checkpoint(name)
        vec, iteration, run = layer_vector(path)
        if vec.shape != base_vec.shape:
            raise SystemExit(f"{path}: {vec.numel()} layer weights, the base has "
                             f"{base_vec.numel()}")
        change = vec - base_vec
        rows.append({"checkpoint": str(name), "run": run,
                     "updates": iteration + 1,
                     "rms": float(change.pow(2).mean().sqrt()), "_change": change})
    cosines = [[float(torch.nn.functional.cosine_similarity(a["_change"], b["_change"],
                                                             dim=0))
                for b in rows] for a in rows]
    pairs = []
    for i, a in enumerate(rows):
        for j, b in enumerate(rows):
            if j > i and a["run"] == b["run"] and a["updates"] != b["updates"]:
                lo, hi = sorted((a["updates"], b["updates"]))
                pairs.append({"run": a["run"], "updates": [lo, hi], "cosine": cosines[i][j],
                              "random_walk": math.sqrt(lo / hi)})
    exponents = {}
    for run in dict.fromkeys(r["run"] for r in rows):
        points = [(r["updates"], r["rms"]) for r in rows if r["run"] == run]
        if len({u for u, _ in points}) >= 2:
            x, y = np.log([u for u, _ in points]), np.log([v for _, v in points])
            exponents[run] = float(np.polyfit(x, y, 1)[0])
    for r in rows:
        del r["_change"]
    return {"base": base, "checkpoints": rows, "cosine": cosines, "same_run_pairs": pairs,
            "rms_exponent": exponents}


def main(argv: list[str]) -> None:
    out = None
    if "--json" in argv:
        k = argv.index("--json")
        if k + 1 >= len(argv):
            raise SystemExit("--json needs a file name")
        out = argv[k + 1]
        argv = argv[:k] + argv[k + 2:]
    if len(argv) < 2:
        raise SystemExit(__doc__)
    result = drift(argv[0], argv[1:])
    rows = result["checkpoints"]
    width = max(len(r["checkpoint"]) for r in rows)
    print(f"layer-weight change from {argv[0]}")
    for k, r in enumerate(rows):
        print(f"  [{k}] {r['checkpoint']:<{width}}  updates {r['updates']:>5}  "
              f"RMS {r['rms']:.6f}")
    print("cosine between the changes")
    for k, line in enumerate(result["cosine"]):
        print(f"  [{k}] " + " ".join(f"{c:+.2f}" for c in line))
    for p in result["same_run_pairs"]:
        print(f"  {p['run']}: {p['updates'][0]} and {p['updates'][1]} updates: cosine "
              f"{p['cosine']:.3f}, a random walk's {p['random_walk']:.3f}")
    for run, e in result["rms_exponent"].items():
        print(f"  {run}: RMS grows as updates^{e:.2f} (random walk 0.5, steady drift 1)")
    if out:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Path(out).write_text(json.dumps(result, indent=1) + "\n")
        print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1:])
