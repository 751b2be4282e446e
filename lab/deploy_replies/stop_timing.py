"""Cycles and clock time from the fault to the stop: all-late elbow, a dead elbow,
an elbow silent for two cycles. Run from the repository root (it imports tests/)."""
import sys, tempfile, math
from pathlib import Path
sys.path.insert(0, "tests")
import torch
from test_deploy import deploy, cycles, events
from test_deploy_faults_outside import (ELBOW, FAULT_CYCLE, elbow_replies_from_injector,
                                        sweeping_elbow)
from brachia_cli.course.resolve import resolve_course
from brachia_cli.deploy.hil import HilRobot
from brachia_cli.deploy.inject import FaultInjector
from brachia_cli.robot.model import load_robot

robot = load_robot()

def report(name, code, loop, records):
    safety = events(records, "safety")
    rows = {r["cycle"]: r for r in cycles(records) if r["stage"] != "damping"}
    damping = cycles(records, "damping")
    if safety:
        trip = safety[0]["cycle"]
        t_fault = rows[FAULT_CYCLE]["sent_t"]
        dt = safety[0]["t"] - t_fault
        span = damping[-1]["t"] - damping[0]["t"] if damping else 0
        print(f"{name}: exit {code}, rule {safety[0]['rule']!r}, tripped at cycle "
              f"{trip} = FAULT_CYCLE+{trip - FAULT_CYCLE}, {dt*1000:.1f} ms of clock after the "
              f"fault cycle's send; damping {len(damping)} cycles over {span*1000:.1f} ms; "
              f"late total {loop.bus.stats.totals['late']}")
    else:
        print(f"{name}: exit {code}, no stop; late total {loop.bus.stats.totals['late']}, "
              f"missing total {loop.bus.stats.totals['missing']}")

for name in ("all late (10 ms)", "all late (20 ms)", "dead", "silent two cycles", "silent one cycle"):
    hil = HilRobot(robot, resolve_course("hw4")).start()
    inj = FaultInjector(robot, hil.clock).start()
    sweeping_elbow.step = 0
    motor = robot.joints[ELBOW].can_id
    if name.startswith("all late"):
        d = 0.010 if "10" in name else 0.020
        hook = elbow_replies_from_injector(hil, inj, inj.echo(ELBOW, q=-1.0), delay=d,
                                           every_round=True)
    elif name == "dead":
        def hook(loop):
            if loop.cycle == FAULT_CYCLE:
                hil.faults.silent_motors.add(motor)
    else:
        n = 2 if "two" in name else 1
        def hook(loop, n=n):
            if loop.cycle == FAULT_CYCLE:
                hil.faults.silent_motors.add(motor)
            elif loop.cycle == FAULT_CYCLE + n:
                hil.faults.silent_motors.discard(motor)
    with tempfile.TemporaryDirectory() as tmp:
        code, loop, records = deploy(robot, hil, Path(tmp),
                                     hooks={"before_cycle": hook, "policy": sweeping_elbow})
        used_late = any(abs(r["q"][ELBOW] + 1.0) < 1e-3 for r in cycles(records))
        report(name, code, loop, records)
        print("   a late reading (q=-1) used as state:", used_late)
    inj.stop(); hil.stop()
