"""``brachia deploy``: the policy on the robot over CAN, or on the HIL simulator."""

from __future__ import annotations

import sys
import threading
from dataclasses import replace

import click
from rich.console import Console

from brachia_cli import plugins
from brachia_cli.errors import BrachiaError

console = Console()


def _keyboard(keys, stop: threading.Event) -> None:
    """Feed operator keys from the terminal (cbreak mode) until ``stop``."""
    import select
    import termios
    import tty

    fd = sys.stdin.fileno()
    old = termios.tcgetattr(fd)
    try:
        tty.setcbreak(fd)
        while not stop.is_set():
            ready, _, _ = select.select([sys.stdin], [], [], 0.05)
            if ready:
                keys.press(sys.stdin.read(1))
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, old)


@click.command("deploy")
@click.option("--port", "ports", multiple=True, default=("can0",), show_default=True,
              help="CAN port(s) (SocketCAN at 1 Mbit/s; repeatable); 'virtual' with --hil")
@click.option("--policy", default=None, help="checkpoint, run directory, run name, or a "
              "model from `brachia export` (default: hold the default pose)")
@click.option("--imu", "imu_name", default=None,
              help="IMU driver plugin (brachia.imus): sim (with --hil), wt901, ...")
@click.option("--imu-port", default="/dev/ttyUSB0", show_default=True)
@click.option("--hil", is_flag=True, help="run against the hardware-in-the-loop simulator")
@click.option("--course", default="hw4", show_default=True, help="HIL course")
@click.option("--phase", "phase_mode", type=click.Choice(["key", "auto"]), default="key",
              show_default=True, help="phase command: operator keys (l / r / space), or auto")
@click.option("--duration", type=click.FloatRange(0.1), default=None,
              help="stop after this many seconds of policy control")
@click.option("--log", "log_path", default="deploy_log.jsonl", show_default=True)
@click.option("--dry-run", is_flag=True, help="everything but the motors: nothing is sent")
@click.option("--yes", is_flag=True, help="skip the confirmation before enabling motors")
@click.option("--fault", "faults", multiple=True,
              type=click.Choice(["silent-motor", "wrong-id", "hot-motor", "imu-stale",
                                 "push"]),
              help="HIL only: inject a fault after 1 s of policy control (repeatable)")
@click.option("--runs-dir", default="runs", show_default=True)
def deploy(ports, policy, imu_name, imu_port, hil, course, phase_mode, duration, log_path,
           dry_run, yes, faults, runs_dir) -> None:
    """Run a policy on the robot with every safety rule (docs/deploy.md).

    Keys: l / r set the reaching hand, space toggles it, e (or q, Esc) is the e-stop.
    Exit 0 after a normal stop, 1 when a safety rule fired, 2 for a setup error.
    """
    from brachia_cli.deploy.bus import MotorBus
    from brachia_cli.deploy.loop import DeployConfig, DeployLoop, KeySource
    from brachia_cli.policy import load_deploy_policy
    from brachia_cli.robot.model import load_robot

    robot = load_robot()
    imu_name = imu_name or ("sim" if hil else None)
    if imu_name is None:
        raise BrachiaError("--imu is required on the robot (available: "
                           + ", ".join(plugins.available("imus")) + ")")
    if imu_name not in plugins.available("imus"):
        raise BrachiaError(f"unknown IMU driver {imu_name!r}; available: "
                           + ", ".join(plugins.available("imus")))
    if imu_name == "sim" and not hil:
        raise BrachiaError("--imu sim reads the HIL simulator: add --hil")
    if faults and not hil:
        raise BrachiaError("--fault needs --hil (faults are injected into the simulator)")
    pol = load_deploy_policy(policy, robot, runs_dir) if policy else None
    robot_ports = sorted({j.port for j in robot.joints})
    if hil:
        if list(ports) in (["virtual"], ["can0"]):
            ports = robot_ports
        from brachia_cli.course.resolve import resolve_course
        from brachia_cli.deploy.hil import HilRobot

        sim = HilRobot(robot, resolve_course(course), ports=list(ports)).start()
        interface = "virtual"
    else:
        sim = None
        interface = "socketcan"
    keys = KeySource()
    stop_keys = threading.Event()
    imu = bus = None
    try:
        bus = MotorBus(robot, list(ports), interface=interface)
        params = {"source": sim} if imu_name == "sim" else {"port": imu_port}
        imu = plugins.load("imus", imu_name)(**params)
        imu.open()
        cfg = replace(DeployConfig(), phase_mode=phase_mode, duration_s=duration)
        if not dry_run and not yes:
            where = "the HIL simulator" if hil else f"the robot on {', '.join(ports)}"
            if not sys.stdin.isatty():
                raise BrachiaError("refusing to enable motors without confirmation: run in "
                                   "a terminal, or pass --yes (or --dry-run)")
            click.confirm(f"Enable {len(robot.joints)} motors of {where}?", abort=True)
        if sys.stdin.isatty():
            threading.Thread(target=_keyboard, args=(keys, stop_keys), daemon=True).start()
        hooks = {}
        if faults:
            hooks["before_cycle"] = _fault_injector(sim, faults, cfg)
        loop = DeployLoop(robot, pol, bus, imu, cfg, log_path=log_path, keys=keys,
                          dry_run=dry_run, hooks=hooks)
        console.print(f"deploying ({'dry run' if dry_run else 'motors live'}); log {log_path}")
        code = loop.run()
    finally:
        stop_keys.set()
        if imu is not None:
            imu.close()
        if bus is not None:
            bus.close()
        if sim is not None:
            sim.stop()
    if code:
        console.print(f"[bold red]safety stop:[/] {loop.fault} (damped, zero command, "
                      f"disabled); see {log_path}", soft_wrap=True)
        sys.exit(1)
    console.print(f"stopped: {loop.stop_reason}; zero command sent, motors disabled; "
                  f"log {log_path}")


def _fault_injector(sim, faults, cfg):
    """Arm the chosen HIL faults 1 s after policy control begins."""
    import numpy as np

    state = {"armed": False}
    delay_cycles = int(cfg.motor_hz * (cfg.soft_start_s + 1.0))

    def hook(loop):
        if state["armed"] or loop.cycle < delay_cycles:
            return
        state["armed"] = True
        motor = loop.bus.motors[3].can_id  # an elbow
        for f in faults:
            if f == "silent-motor":
                sim.faults.silent_motors.add(motor)
            elif f == "wrong-id":
                sim.faults.wrong_id_motors.add(motor)
            elif f == "hot-motor":
                sim.faults.hot_motors.add(motor)
            elif f == "imu-stale":
                sim.faults.imu_frozen = True
            elif f == "push":
                sim.faults.push = np.array([0.0, 400.0, 0.0])

    return hook
