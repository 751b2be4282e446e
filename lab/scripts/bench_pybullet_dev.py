"""Developer benchmark of the PyBullet engine: env-steps/s and memory per env.

One env-step = one policy step (``decimation`` x ``sim_dt`` of PD, 4 x 5 ms), robots hanging
on the course with both hooks on bar 0, targets held at the hanging pose. The state is read
every step (``step`` returns it), as training does.

    python lab/scripts/bench_pybullet_dev.py --envs 64 256 --workers 1 2 --steps 50

Each configuration runs in a fresh process. Memory is VmRSS of that process plus its
worker processes (from /proc); the per-env figure is the growth over the process before
the engine was built, divided by the env count (worker interpreters
included). Not a test; ``brachia bench`` is the user-facing benchmark.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np


def _rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return 0.0


def _tree_rss_mib() -> float:
    """RSS of this process and its direct children (the engine's worker processes)."""
    me = os.getpid()
    total = _rss_mib(me)
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            if int(fields[1]) == me:  # ppid
                total += _rss_mib(int(entry.name))
        except (OSError, IndexError, ValueError):
            continue
    return total


def bench(envs: int, workers: int, steps: int, warmup: int, course: str) -> dict:
    from brachia_cli.course.resolve import resolve_course
    from brachia_cli.engines import EngineConfig, make_engine
    from brachia_cli.robot.model import load_robot

    robot = load_robot()
    rss0 = _tree_rss_mib()
    t0 = time.perf_counter()
    eng = make_engine("pybullet", robot, resolve_course(course), num_envs=envs,
                      config=EngineConfig(workers=workers))
    build_s = time.perf_counter() - t0
    try:
        eng.reset_hanging(np.arange(envs), 0, 0)
        target = eng.q_target.copy()  # (N, 10) held at the hanging pose
        for _ in range(warmup):
            eng.step(target)
        rss_built = _tree_rss_mib()
        t0 = time.perf_counter()
        for _ in range(steps):
            s = eng.step(target)
        wall = time.perf_counter() - t0
        engaged = float(s.hook_engaged.mean())
        rss = _tree_rss_mib()
    finally:
        eng.close()
    return {
        "envs": envs, "workers": workers, "steps": steps,
        "env_steps_per_s": envs * steps / wall, "build_s": build_s,
        "rss_mib": rss, "rss_per_env_mib": (max(rss, rss_built) - rss0) / envs,
        "engaged": engaged,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", type=int, nargs="+", default=[64, 256])
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=1, help="best of this many runs")
    ap.add_argument("--course", default="hw4")
    ap.add_argument("--one", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:  # a single configuration, in a fresh process so that memory is its own
        print(json.dumps(bench(args.envs[0], args.workers[0], args.steps, args.warmup,
                               args.course)))
        return
    print(f"{'envs':>5} {'workers':>7} {'env-steps/s':>12} {'build s':>8} {'RSS MiB':>8} "
          f"{'MiB/env':>8} {'engaged':>7}")
    for n in args.envs:
        for w in args.workers:
            runs = []
            for _ in range(args.repeats):
                out = subprocess.run(
                    [sys.executable, __file__, "--one", "--envs", str(n), "--workers", str(w),
                     "--steps", str(args.steps), "--warmup", str(args.warmup),
                     "--course", args.course],
                    check=True, capture_output=True, text=True).stdout
                runs.append(json.loads(out.strip().splitlines()[-1]))
            r = max(runs, key=lambda r: r["env_steps_per_s"])
            print(f"{r['envs']:>5} {r['workers']:>7} {r['env_steps_per_s']:>12.0f} "
                  f"{r['build_s']:>8.1f} {r['rss_mib']:>8.0f} {r['rss_per_env_mib']:>8.2f} "
                  f"{r['engaged']:>7.2f}", flush=True)

if __name__ == "__main__":
    main()
