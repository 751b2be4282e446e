"""Where a number came from: the machine, the library versions and the commit.

Every record brachia writes (a training run's config, an eval or bench report, a shipped
policy's README) names these, so any figure can be traced to what produced it.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
from datetime import datetime, timezone
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from brachia_cli import PROJECT_ROOT
from brachia_cli.errors import BrachiaError
from brachia_cli.threads import available_cores

#: The libraries whose release changes a trial's last bits (MuJoCo is pinned for that).
TRACKED_PACKAGES = ("mujoco", "mujoco-mjx", "jax", "pybullet", "torch", "rsl-rl-lib", "numpy")


def machine(device: str = "cpu") -> dict:
    """The CPU, cores, memory, Python and load; with a CUDA ``device``, the GPU's name."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:  # pragma: no cover
        pass
    mem_gb = float("nan")
    try:
        with open("/proc/meminfo") as f:
            mem_gb = int(f.readline().split()[1]) / 1024**2
    except (OSError, ValueError, IndexError):  # pragma: no cover
        pass
    try:
        load = list(os.getloadavg())
    except OSError:  # pragma: no cover
        load = []
    out = {"cpu": cpu, "cores": available_cores(), "memory_gb": round(mem_gb, 1),
           "python": platform.python_version(), "platform": platform.platform(),
           "load_average_at_start": load}
    if device.startswith("cuda"):
        import torch

        out["gpu"] = (torch.cuda.get_device_name(device) if torch.cuda.is_available()
                      else None)
    return out


def versions() -> dict:
    """The installed release of each library in ``TRACKED_PACKAGES`` (None: not installed)."""
    out = {}
    for pkg in TRACKED_PACKAGES:
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = None
    return out


def commit() -> str:
    """The checkout's short commit, ``-dirty`` when tracked files differ from it, or
    ``unknown`` outside a git checkout (an installed package)."""
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=PROJECT_ROOT,
                             capture_output=True, text=True, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=PROJECT_ROOT, capture_output=True, text=True).stdout.strip()
        return out.stdout.strip() + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def stamped(report: dict, command: str) -> dict:
    """``report`` with the command, the commit, the date, the machine, the CPU and the
    library versions first: a 60 s trial is chaotic, and another CPU's floating point (or
    another MuJoCo) takes the same policy to other outcomes (lab/gap.md)."""
    return {"command": command, "commit": commit(),
            "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "machine": f"{platform.node()} {platform.machine()}",
            "cpu": machine()["cpu"], "versions": versions(), **report}


def write_report(path: Path, report: dict, command: str) -> dict:
    """Write ``report``, stamped, as JSON to ``path``; the stamped report. A folder that
    cannot be written is one BrachiaError naming it."""
    out = stamped(report, command)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(out, indent=2, default=str) + "\n")
    except OSError as exc:
        raise BrachiaError(f"{path}: cannot write the report ({exc.strerror or exc})") from exc
    return out
