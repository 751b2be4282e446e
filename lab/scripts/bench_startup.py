"""Start-up time of the ``brachia`` command: wall time of whole processes, N runs each.

    python lab/scripts/bench_startup.py [--runs 10] [--out lab/startup.md]

Each case runs the installed ``brachia`` entry point (the one ``pip install -e .`` made) in
a fresh subprocess and times it from start to exit. The target (issue #12): under 2 s for
``--help``, ``--version``, ``info`` and argument errors. Not a test: the numbers depend on
the machine and on what else runs on it, so the file states both.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]  # the repository (this is lab/scripts/)

CASES = [
    ("brachia --help", ["--help"]),
    ("brachia --version", ["--version"]),
    ("brachia info", ["info"]),
    ("brachia info plugins", ["info", "plugins"]),
    ("brachia info robot", ["info", "robot"]),
    ("brachia eval --episodes x", ["eval", "--episodes", "x"]),  # an argument error
    ("brachia train --help", ["train", "--help"]),
]


def _brachia() -> list[str]:
    found = shutil.which("brachia") or str(Path(sys.executable).parent / "brachia")
    return [found] if Path(found).exists() else [sys.executable, "-m", "brachia_cli.cli"]


def _commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                             capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=ROOT, capture_output=True, text=True).stdout.strip()
        return out + (" (working tree has uncommitted changes)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def time_case(command: list[str], args: list[str], runs: int) -> tuple[list[float], int]:
    times, code = [], 0
    for _ in range(runs):
        start = time.perf_counter()
        done = subprocess.run([*command, *args], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
        times.append(time.perf_counter() - start)
        code = done.returncode
    return times, code


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--out", type=Path, default=ROOT / "lab" / "startup.md")
    args = parser.parse_args()

    command = _brachia()
    subprocess.run([*command, "--version"], capture_output=True)  # warm the file cache
    load_before = os.getloadavg()
    rows = []
    for label, case in CASES:
        times, code = time_case(command, case, args.runs)
        rows.append((label, code, min(times), statistics.median(times), max(times)))
        print(f"{label}: median {statistics.median(times):.2f} s (exit {code})")
    load_after = os.getloadavg()

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    lines = [
        "# Start-up time of `brachia`",
        "",
        "Wall time of a whole process (interpreter start to exit), "
        f"{args.runs} runs per case, measured by",
        "",
        "```sh",
        "python lab/scripts/bench_startup.py" + (f" --runs {args.runs}" if args.runs != 10 else ""),
        "```",
        "",
        f"- date: {datetime.now(timezone.utc).isoformat(timespec='seconds')}",
        f"- machine: {platform.node()} ({platform.machine()}, {cores} cores, "
        f"Python {platform.python_version()}, {platform.system()} {platform.release()})",
        f"- commit: {_commit()}",
        f"- entry point: `{' '.join(command)}`",
        f"- load average (1 min) before / after: {load_before[0]:.2f} / {load_after[0]:.2f}",
        "",
        "The machine was shared with other work while this ran (see the load average), so "
        "the numbers are noisy: take the minimum as what the command costs and the median "
        "as what one sees on a busy machine. The target is under 2 s for `--help`, "
        "`--version`, `info` and argument errors; `info robot` reads the URDF (yourdfpy, "
        "trimesh) and is listed for comparison. That no heavy library (torch, tensordict, "
        "onnx, mujoco, pybullet, rsl-rl, matplotlib, yourdfpy) is imported by the light "
        "commands is checked by `tests/test_startup.py`; their time is measured here only.",
        "",
        "| command | exit | min (s) | median (s) | max (s) |",
        "|---|---|---|---|---|",
        *[f"| `{label}` | {code} | {lo:.2f} | {med:.2f} | {hi:.2f} |"
          for label, code, lo, med, hi in rows],
        "",
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
