"""Real-time soak (a benchmark, not a unit test; ``pytest -m slow``): the deploy loop on
the wall clock against the HIL's real-time thread at 200 Hz, reporting cycle jitter.

The timing rules are relaxed so that the run reports rather than stops: this measures
how well this machine keeps a 5 ms cycle in Python, which the lock-step unit tests
deliberately do not depend on. ``SOAK_S`` sets the policy-control seconds (default 20),
``SOAK_OUT`` a file for the report (lab/deploy_soak.md is one such report).
"""

import json
import os
import platform
import subprocess
from dataclasses import replace

import numpy as np
import pytest

from brachia_cli.course.resolve import resolve_course
from brachia_cli.deploy.bus import MotorBus
from brachia_cli.deploy.hil import HilRobot
from brachia_cli.deploy.imu import SimImu
from brachia_cli.deploy.loop import DeployConfig, DeployLoop


@pytest.mark.slow
def test_real_time_soak_reports_cycle_jitter(robot, tmp_path):
    seconds = float(os.environ.get("SOAK_S", "20"))
    sim = HilRobot(robot, resolve_course("hw4"), realtime=True).start()
    bus = MotorBus(robot, ["can0"], interface="virtual", clock=sim.clock)
    imu = SimImu(sim)
    imu.open()
    cfg = replace(DeployConfig(), soft_start_s=3.0, duration_s=seconds, overrun_s=10.0,
                  max_missing_replies=10**6, imu_timeout_s=10.0, max_bad_frames=10**6)
    log = tmp_path / "soak.jsonl"
    try:
        code = DeployLoop(robot, None, bus, imu, cfg, log_path=log).run()
    finally:
        bus.close()
        sim.stop()
    records = [json.loads(line) for line in log.read_text().splitlines()]
    control = [r for r in records if r.get("stage") in ("soft start", "policy") and "q" in r]
    t = np.array([r["t"] for r in control])
    period_ms = np.diff(t) * 1000
    busy_ms = np.array([r["cycle_ms"] for r in control])
    missing = sum(1 for r in control if not all(r["answered"]))
    late = bus.stats.totals["late"]
    pct = (50, 90, 99, 99.9, 100)
    rows = [("cycle period (ms, target 5.000)", np.percentile(period_ms, pct)),
            ("command round: send to last reply (ms)", np.percentile(busy_ms, pct))]
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    cpu = platform.processor() or platform.machine()
    report = [f"machine: {platform.node()} ({os.cpu_count()} cores, {cpu}), "
              f"load average {os.getloadavg()[0]:.2f}; commit {commit}",
              f"{len(control)} cycles ({seconds:g} s policy + 3 s soft start), exit {code}, "
              f"cycles with a missing reply {missing}, late replies {late}",
              "", "| | p50 | p90 | p99 | p99.9 | max |", "|---|---|---|---|---|---|"]
    report += [f"| {name} | " + " | ".join(f"{v:.3f}" for v in vals) + " |"
               for name, vals in rows]
    text = "\n".join(report)
    print("\n" + text)
    if os.environ.get("SOAK_OUT"):
        with open(os.environ["SOAK_OUT"], "a") as f:
            f.write(text + "\n\n")
    assert code == 0 and len(control) > seconds * 150
