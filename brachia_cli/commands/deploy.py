"""``brachia deploy``: the policy on the robot over CAN, or on the HIL simulator."""

from __future__ import annotations

import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

import click
from rich.console import Console

from brachia_cli import plugins
from brachia_cli.errors import BrachiaError

console = Console()

HIL_DEFAULT_DURATION_S = 10.0
# Faults the HIL's motors themselves produce (its switches) and faults an external node
# puts on the wire (deploy/inject.py); both armed 1 s into policy control.
HIL_FAULTS = ("silent-motor", "wrong-id", "hot-motor", "imu-stale", "push")
WIRE_FAULTS = ("bad-position", "motor-error", "malformed-frame", "foreign-frame",
               "duplicate-reply")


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
@click.option("--policy", default=None, help="checkpoint, run directory, run name, shipped "
              "policy name (`default`: policies/default/) or a model from `brachia export`; "
              "default: no policy, hold the default pose (a policy never runs on the robot "
              "unless named)")
@click.option("--imu", "imu_name", default=None,
              help="IMU driver plugin (brachia.imus): sim (with --hil), wt901, ...")
@click.option("--imu-port", default="/dev/ttyUSB0", show_default=True)
@click.option("--hil", is_flag=True, help="run against the hardware-in-the-loop simulator "
              "(lock-step simulated time)")
@click.option("--realtime", is_flag=True, help="HIL only: run the simulator against the "
              "wall clock instead of in lock-step")
@click.option("--course", default="hw4", show_default=True, help="HIL course")
@click.option("--phase", "phase_mode", type=click.Choice(["key", "auto"]), default="key",
              show_default=True, help="phase command: operator keys (l / r / space), or auto")
@click.option("--duration", type=click.FloatRange(0.1), default=None,
              help=f"stop after this many seconds of policy control (HIL default "
              f"{HIL_DEFAULT_DURATION_S:g}; the robot: until stopped)")
@click.option("--log", "log_path", default=None,
              help="deploy log (default RUNS_DIR/deploy/{hil,robot}-DATE-TIME.jsonl)")
@click.option("--dry-run", is_flag=True, help="everything but the motors: nothing is sent")
@click.option("--yes", is_flag=True, help="skip the confirmation before enabling motors")
@click.option("--fault", "faults", multiple=True, type=click.Choice(HIL_FAULTS + WIRE_FAULTS),
              help="HIL only: inject a fault after 1 s of policy control (repeatable)")
@click.option("--runs-dir", default=None,
              help="where runs are found and the log goes (default $BRACHIA_RUNS, else runs)")
def deploy(ports, policy, imu_name, imu_port, hil, realtime, course, phase_mode, duration,
           log_path, dry_run, yes, faults, runs_dir) -> None:
    """Run a policy on the robot with every safety rule (docs/deploy.md).

    Keys: l / r set the reaching hand, space toggles it, e (or q, Esc) is the e-stop.
    Exit 0 after a normal stop, 1 safety stop, 2 setup error (nothing enabled), 3 operator
    stop or confirmation declined, 4 internal error, 5 a motor did not confirm its disable.
    """
    try:
        code = _deploy(ports, policy, imu_name, imu_port, hil, realtime, course, phase_mode,
                       duration, log_path, dry_run, yes, faults, runs_dir)
    except (BrachiaError, click.exceptions.Exit, click.UsageError):
        raise
    except Exception as exc:  # noqa: BLE001 - a crash is exit 4, not a safety stop's 1
        from brachia_cli.deploy.safety import EXIT_INTERNAL_ERROR

        console.print(f"[bold red]internal error:[/] {type(exc).__name__}: {exc}",
                      soft_wrap=True)
        sys.exit(EXIT_INTERNAL_ERROR)
    if code:
        sys.exit(code)


def _default_log(runs_dir: str | None, hil: bool) -> Path:
    from brachia_cli.policy.runs import default_runs_dir

    return default_runs_dir(runs_dir) / "deploy" / f"{'hil' if hil else 'robot'}-" \
        f"{time.strftime('%Y%m%d-%H%M%S')}.jsonl"


def _deploy(ports, policy, imu_name, imu_port, hil, realtime, course, phase_mode, duration,
            log_path, dry_run, yes, faults, runs_dir) -> int:
    from brachia_cli.deploy.bus import MotorBus
    from brachia_cli.deploy.loop import DeployConfig, DeployLoop, KeySource
    from brachia_cli.deploy.safety import EXIT_OPERATOR_STOP
    from brachia_cli.policy.load import load_deploy_policy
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
    if realtime and not hil:
        raise BrachiaError("--realtime is a HIL option (the robot always runs in real time)")
    if realtime and set(faults) & set(WIRE_FAULTS):
        raise BrachiaError(f"--fault {', '.join(sorted(set(faults) & set(WIRE_FAULTS)))} "
                           "needs the lock-step HIL (drop --realtime)")
    pol = load_deploy_policy(policy, robot, runs_dir) if policy else None
    if hil and duration is None:
        duration = HIL_DEFAULT_DURATION_S
    log_path = Path(log_path) if log_path else _default_log(runs_dir, hil)
    robot_ports = sorted({j.port for j in robot.joints})
    injector = None
    if hil:
        if list(ports) in (["virtual"], ["can0"]):
            ports = robot_ports
        from brachia_cli.course.resolve import resolve_course
        from brachia_cli.deploy.hil import HilRobot

        sim = HilRobot(robot, resolve_course(course), ports=list(ports),
                       realtime=realtime).start()
        clock = sim.clock
        interface = "virtual"
    else:
        sim = clock = None
        interface = "socketcan"
    keys = KeySource()
    stop_keys = threading.Event()
    imu = bus = None
    try:
        bus = MotorBus(robot, list(ports), interface=interface, clock=clock)
        params = {"source": sim} if imu_name == "sim" else {"port": imu_port}
        imu = plugins.load("imus", imu_name)(**params)
        imu.open()
        cfg = replace(DeployConfig(), phase_mode=phase_mode, duration_s=duration)
        if not dry_run and not yes:
            where = "the HIL simulator" if hil else f"the robot on {', '.join(ports)}"
            if not sys.stdin.isatty():
                raise BrachiaError("refusing to enable motors without confirmation: run in "
                                   "a terminal, or pass --yes (or --dry-run)")
            try:
                go = click.confirm(f"Enable {len(robot.joints)} motors of {where}?")
            except click.Abort:
                go = False
            if not go:
                console.print("not enabled: the confirmation was declined")
                return EXIT_OPERATOR_STOP
        if sys.stdin.isatty():
            threading.Thread(target=_keyboard, args=(keys, stop_keys), daemon=True).start()
        hooks = {}
        if faults:
            hooks["before_cycle"] = _fault_switches(sim, faults, cfg)
            if set(faults) & set(WIRE_FAULTS):
                injector = _wire_faults(robot, sim, faults, cfg, robot_ports[0])
        loop = DeployLoop(robot, pol, bus, imu, cfg, log_path=log_path, keys=keys,
                          dry_run=dry_run, hooks=hooks)
        if hil:
            mode = "real time" if realtime else "lock-step simulated time"
            console.print(f"HIL: deploying on the simulator ({mode}"
                          f"{', dry run' if dry_run else ''}); log {log_path}")
        else:
            live = "dry run: nothing is sent" if dry_run else "motors live"
            console.print(f"deploying on the robot ({', '.join(ports)}; {live}); "
                          f"log {log_path}")
        code = loop.run()
    finally:
        stop_keys.set()
        if imu is not None:
            imu.close()
        if bus is not None:
            bus.close()
        if injector is not None:
            injector.stop()
        if sim is not None:
            sim.stop()
    _report(loop, code, log_path)
    return code


def _report(loop, code: int, log_path) -> None:
    from brachia_cli.deploy.safety import EXIT_NOT_DISABLED

    confirmed = loop.disable_confirmed
    if confirmed is None:
        ending = "nothing was enabled"
    elif confirmed.all():
        ending = "damped, zero command, disable confirmed by every motor" if loop.fault \
            else "zero command, disable confirmed by every motor"
    else:
        names = [loop.robot.joint_names[i] for i in range(len(confirmed)) if not confirmed[i]]
        ending = f"[bold red]no disable confirmation from {', '.join(names)}: cut the power[/]"
    if loop.outcome == "finished":
        console.print(f"stopped: {loop.stop_reason}; {ending}; log {log_path}", soft_wrap=True)
    else:
        title = {"safety stop": "safety stop", "operator stop": "operator stop",
                 "internal error": "internal error"}[loop.outcome]
        console.print(f"[bold red]{title}:[/] {loop.fault} ({ending}); see {log_path}",
                      soft_wrap=True)
    if code == EXIT_NOT_DISABLED:
        console.print(f"exit {code}: a motor did not confirm its disable", soft_wrap=True)


def _fault_switches(sim, faults, cfg):
    """Arm the chosen HIL switches 1 s after policy control begins."""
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


def _wire_faults(robot, sim, faults, cfg, port):
    """An external node on the bus sending the chosen frames 1 s into policy control."""
    from brachia_cli.deploy.inject import FaultInjector

    inj = FaultInjector(robot, sim.clock, channel=port)
    elbow = 3
    at = 5 + int(cfg.motor_hz * (cfg.soft_start_s + 1.0))  # rounds: clear, enable, zero...
    q = float(robot.default_pose[elbow])
    for f in faults:
        if f == "bad-position":
            inj.at_round(at, inj.reply(elbow, q=10.0))
        elif f == "motor-error":
            inj.at_round(at, inj.reply(elbow, q=q, error=2))
        elif f == "malformed-frame":
            inj.at_round(at, inj.frame(0, bytes([4, 0, 0])), every_round=True)
        elif f == "foreign-frame":
            inj.at_round(at, inj.frame(0x123, bytes(8)), every_round=True)
        elif f == "duplicate-reply":
            inj.at_round(at, inj.reply(elbow, q=q), every_round=True)
    return inj.start()
