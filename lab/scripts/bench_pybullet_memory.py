"""Memory and speed of the PyBullet engine by envs per client (developer benchmark).

Each configuration runs in a fresh process (one core): VmRSS growth over the process
before the engine was built, divided by the env count, and env-steps/s with the robots
hanging on bar 0 under held targets (``step`` reads the state back, as training does).

    python lab/scripts/bench_pybullet_memory.py --envs 64 256 1024 --per-client 1 16 32

The machine this was written on is shared: speed figures are noisy (take several runs).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path


def _rss_mib() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return 0.0


def bench(envs: int, per_client: int, seconds: float) -> dict:
    from brachia_cli.course.resolve import resolve_course
    from brachia_cli.engines import EngineConfig, make_engine
    from brachia_cli.robot.model import load_robot

    robot = load_robot()
    course = resolve_course("hw4")
    rss0 = _rss_mib()
    eng = make_engine("pybullet", robot, course, num_envs=envs,
                      config=EngineConfig(pybullet_envs_per_client=per_client))
    eng.reset_hanging(list(range(envs)), 0, 0)
    eng.step()
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        eng.step()
        steps += 1
    rate = steps * envs / (time.perf_counter() - t0)
    rss = _rss_mib() - rss0
    engaged = float(eng.state.hook_engaged.mean())
    eng.close()
    return {"envs": envs, "per_client": per_client, "mib_per_env": rss / envs,
            "env_steps_per_s": rate, "engaged": engaged}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", type=int, nargs="+", default=[64, 256, 1024])
    ap.add_argument("--per-client", type=int, nargs="+", default=[1, 16, 32])
    ap.add_argument("--seconds", type=float, default=3.0, help="stepping time per run")
    ap.add_argument("--one", nargs=2, type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        print(json.dumps(bench(*args.one, args.seconds)))
        return
    print(f"{'envs':>6} {'per client':>10} {'MiB/env':>8} {'env-steps/s':>12} {'engaged':>8}")
    for envs in args.envs:
        for per in args.per_client:
            out = subprocess.run([sys.executable, __file__, "--one", str(envs), str(per),
                                  "--seconds", str(args.seconds)],
                                 capture_output=True, text=True, check=True).stdout
            r = json.loads(out.strip().splitlines()[-1])
            print(f"{envs:>6} {per:>10} {r['mib_per_env']:>8.2f} "
                  f"{r['env_steps_per_s']:>12.0f} {r['engaged']:>8.2f}", flush=True)


if __name__ == "__main__":
    main()
