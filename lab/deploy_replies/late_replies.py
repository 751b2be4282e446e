"""Every elbow reply D ms late, with a live (not frozen) position, marked by 55 degC:
how many cycles use one as the elbow's state, and how the run ends."""
import sys, tempfile
from pathlib import Path
sys.path.insert(0, "tests")
from test_deploy import deploy, cycles, events
from test_deploy_faults_outside import ELBOW, FAULT_CYCLE, elbow_replies_from_injector, sweeping_elbow
from brachia_cli.course.resolve import resolve_course
from brachia_cli.deploy.hil import HilRobot
from brachia_cli.deploy.inject import FaultInjector
from brachia_cli.robot.model import load_robot
robot = load_robot()
for d in (0.010, 0.017, 0.020, 0.030):
    hil = HilRobot(robot, resolve_course("hw4")).start()
    inj = FaultInjector(robot, hil.clock).start()
    sweeping_elbow.step = 0
    hook = elbow_replies_from_injector(hil, inj, inj.echo(ELBOW, temperature_c=55.0), delay=d, every_round=True)
    with tempfile.TemporaryDirectory() as tmp:
        code, loop, records = deploy(robot, hil, Path(tmp), hooks={"before_cycle": hook, "policy": sweeping_elbow})
    used = sum(1 for r in cycles(records) if r["stage"] in ("policy", "soft start") and r["temperature"][ELBOW] == 55.0)
    s = events(records, "safety")
    print(f"{d*1000:.0f} ms late: exit {code}, rule {s[0]['rule'] if s else None}, "
          f"tripped {s[0]['cycle'] - FAULT_CYCLE if s else '-'} cycles after the fault; "
          f"cycles whose elbow state is a late reply: {used}")
    inj.stop(); hil.stop()
