"""A deploy's setup from plain settings: the robot, the policy, the HIL simulator when one
is asked for, the motor bus, the IMU, the chosen faults and the loop that runs them.

Nothing here knows about the CLI: ``brachia deploy`` parses its options into
:class:`DeploySettings` and calls :func:`open_deployment`; a script or a test does the
same. Every setup error is a :class:`~brachia_cli.errors.BrachiaError` raised before
anything is enabled (the CLI's exit 2). The CLI reads the fault names at start-up, so
numpy, torch and python-can are imported only when a deployment opens.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

from brachia_cli import plugins
from brachia_cli.errors import BrachiaError
from brachia_cli.policy.runs import default_runs_dir

if TYPE_CHECKING:
    from brachia_cli.deploy.loop import DeployConfig, DeployLoop, KeySource

HIL_DEFAULT_DURATION_S = 10.0
# Faults the HIL's motors themselves produce (its switches) and faults an external node
# puts on the wire (deploy/inject.py); both armed 1 s into policy control.
HIL_FAULTS = ("silent-motor", "wrong-id", "hot-motor", "imu-stale", "push", "drop")
WIRE_FAULTS = ("bad-position", "motor-error", "malformed-frame", "foreign-frame",
               "duplicate-reply")
FAULT_DELAY_S = 1.0  # after the soft start
FAULT_JOINT = 3  # l_elbow_pitch: the joint whose motor the faults break


def __getattr__(name: str):
    """``LISTEN_S``: how long deploy listens before its first frame. The number is
    ``DeployConfig.listen_s`` (the loop listens, on every path that enables); read
    lazily, as this module imports no numpy or torch."""
    if name == "LISTEN_S":
        from brachia_cli.deploy.loop import DeployConfig

        return DeployConfig.listen_s
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass(frozen=True)
class DeploySettings:
    """What a deploy was asked to do (``brachia deploy``'s options)."""

    ports: tuple[str, ...] = ("can0",)
    policy: str | None = None  # None: no policy, hold the default pose
    imu: str | None = None  # IMU driver plugin (brachia.imus); "sim" with the HIL
    imu_port: str = "/dev/ttyUSB0"
    hil: bool = False
    realtime: bool = False  # HIL only: the wall clock instead of lock-step
    course: str = "hw4"  # HIL only
    phase_mode: str = "key"  # "key" (the operator) or "auto"
    duration_s: float | None = None  # policy control; None: HIL default, robot: until stopped
    log_path: str | Path | None = None  # None: RUNS_DIR/deploy/{hil,robot}-DATE-TIME.jsonl
    dry_run: bool = False
    faults: tuple[str, ...] = ()  # HIL_FAULTS and WIRE_FAULTS, HIL only
    hil_motor_model: bool = False  # HIL only: the motors follow their torque-speed line
    hil_can_wire: bool = False  # HIL only: CAN frames take their time on the wire
    runs_dir: str | Path | None = None


def check_settings(s: DeploySettings) -> str:
    """Raise :class:`BrachiaError` for settings that do not go together; returns the IMU
    driver's name (``sim`` on the HIL unless another is named)."""
    imus = plugins.available("imus")
    imu = s.imu or ("sim" if s.hil else None)
    if imu is None:
        raise BrachiaError("--imu is required on the robot (available: " + ", ".join(imus) + ")")
    if imu not in imus:
        raise BrachiaError(f"unknown IMU driver {imu!r}; available: " + ", ".join(imus))
    if imu == "sim" and not s.hil:
        raise BrachiaError("--imu sim reads the HIL simulator: add --hil")
    unknown = sorted(set(s.faults) - set(HIL_FAULTS) - set(WIRE_FAULTS))
    if unknown:
        raise BrachiaError(f"unknown fault {', '.join(unknown)}; available: "
                           + ", ".join(HIL_FAULTS + WIRE_FAULTS))
    if s.faults and not s.hil:
        raise BrachiaError("--fault needs --hil (faults are injected into the simulator)")
    if s.realtime and not s.hil:
        raise BrachiaError("--realtime is a HIL option (the robot always runs in real time)")
    for flag, on in (("--hil-motor-model", s.hil_motor_model),
                     ("--hil-can-wire", s.hil_can_wire)):
        if on and not s.hil:
            raise BrachiaError(f"{flag} is a HIL option: add --hil")
    wire = sorted(set(s.faults) & set(WIRE_FAULTS))
    if s.realtime and wire:
        raise BrachiaError(f"--fault {', '.join(wire)} needs the lock-step HIL (drop --realtime)")
    return imu


def default_log_path(runs_dir: str | Path | None, hil: bool) -> Path:
    return default_runs_dir(runs_dir) / "deploy" / f"{'hil' if hil else 'robot'}-" \
        f"{time.strftime('%Y%m%d-%H%M%S')}.jsonl"


@dataclass
class Deployment:
    """Everything opened for one deploy. ``run()`` once, then ``close()`` (or use it as a
    context manager); ``keys`` takes the operator's keys while it runs."""

    settings: DeploySettings
    robot: object
    policy: object | None
    loop: DeployLoop | None  # None only while open_deployment builds it
    keys: KeySource
    log_path: Path
    ports: tuple[str, ...]
    sim: object | None = None  # the HilRobot
    bus: object | None = None  # the MotorBus
    imu: object | None = None
    injector: object | None = None  # the FaultInjector, started by run()

    @property
    def target(self) -> str:
        """What the motors being enabled belong to, in words."""
        return "the HIL simulator" if self.settings.hil \
            else f"the robot on {', '.join(self.ports)}"

    @property
    def motors(self) -> int:
        return len(self.robot.joints)

    def run(self) -> int:
        """The loop's exit code (``brachia_cli.deploy.safety.EXIT_*``). Raises
        :class:`BrachiaError`, with nothing sent, if another node speaks on the bus while
        the loop listens before its first frame (``DeployConfig.listen_s``)."""
        if self.injector is not None:
            self.injector.start()
        return self.loop.run()

    def close(self) -> None:
        """Close whatever was opened, innermost first."""
        for part, method in ((self.imu, "close"), (self.bus, "close"),
                             (self.injector, "stop"), (self.sim, "stop")):
            if part is not None:
                getattr(part, method)()
        self.imu = self.bus = self.injector = self.sim = None

    def __enter__(self) -> Deployment:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_deployment(settings: DeploySettings, robot=None) -> Deployment:
    """Check the settings, load the policy, start the HIL (with ``settings.hil``), open the
    bus and the IMU, wire the faults and build the loop. Nothing is sent to a motor until
    :meth:`Deployment.run`. Whatever was opened is closed again if a step fails."""
    from brachia_cli.deploy.bus import MotorBus
    from brachia_cli.deploy.loop import DeployConfig, DeployLoop, KeySource
    from brachia_cli.policy.load import load_deploy_policy
    from brachia_cli.robot.model import load_robot

    s = settings
    robot = robot or load_robot()
    imu_name = check_settings(s)
    policy = load_deploy_policy(s.policy, robot, s.runs_dir) if s.policy else None
    duration = s.duration_s
    if duration is None and s.hil:
        duration = HIL_DEFAULT_DURATION_S
    cfg = replace(DeployConfig(), phase_mode=s.phase_mode, duration_s=duration)
    log_path = Path(s.log_path) if s.log_path else default_log_path(s.runs_dir, s.hil)
    robot_ports = sorted({j.port for j in robot.joints})
    ports = tuple(s.ports)
    if s.hil and list(ports) in (["virtual"], ["can0"]):
        ports = tuple(robot_ports)
    opened = Deployment(s, robot, policy, None, KeySource(), log_path, ports)
    try:
        if s.hil:
            from brachia_cli.course.resolve import resolve_course
            from brachia_cli.deploy.hil import CanWire, HilRobot

            opened.sim = HilRobot(robot, resolve_course(s.course), ports=list(ports),
                                  realtime=s.realtime,
                                  wire=CanWire() if s.hil_can_wire else None,
                                  motor_model=s.hil_motor_model).start()
        sim = opened.sim
        opened.bus = MotorBus(robot, list(ports),
                              interface="virtual" if s.hil else "socketcan",
                              clock=None if sim is None else sim.clock)
        params = {"source": sim} if imu_name == "sim" else {"port": s.imu_port}
        opened.imu = plugins.load("imus", imu_name)(**params)
        opened.imu.open()
        hooks = {}
        if s.faults:
            hooks["before_cycle"] = fault_switches(sim, s.faults, cfg)
            if set(s.faults) & set(WIRE_FAULTS):
                opened.injector = wire_faults(robot, sim, s.faults, cfg, robot_ports[0])
        opened.loop = DeployLoop(robot, policy, opened.bus, opened.imu, cfg,
                                 log_path=log_path, keys=opened.keys, dry_run=s.dry_run,
                                 hooks=hooks)
    except BaseException:
        opened.close()
        raise
    return opened


def _fault_cycle(cfg: DeployConfig) -> int:
    """The motor cycle at which the faults are armed: FAULT_DELAY_S into policy control."""
    return int(cfg.motor_hz * (cfg.soft_start_s + FAULT_DELAY_S))


def fault_switches(sim, faults, cfg: DeployConfig):
    """A loop hook that arms the chosen HIL switches FAULT_DELAY_S into policy control."""
    import numpy as np

    state = {"armed": False}
    delay_cycles = _fault_cycle(cfg)

    def hook(loop):
        if state["armed"] or loop.cycle < delay_cycles:
            return
        state["armed"] = True
        motor = loop.bus.motors[FAULT_JOINT].can_id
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
            elif f == "drop":  # the bars let go of the hooks: the robot falls
                sim.faults.drop = True

    return hook


def wire_faults(robot, sim, faults, cfg: DeployConfig, port: str):
    """An external node on the bus that sends the chosen frames FAULT_DELAY_S into policy
    control; not yet started (the :class:`~brachia_cli.deploy.inject.FaultInjector`)."""
    from brachia_cli.deploy.inject import FaultInjector

    inj = FaultInjector(robot, sim.clock, channel=port)
    at = 5 + _fault_cycle(cfg)  # rounds before the loop's cycles: clear, enable, zero...
    q = float(robot.default_pose[FAULT_JOINT])
    for f in faults:
        if f == "bad-position":
            inj.at_round(at, inj.reply(FAULT_JOINT, q=10.0))
        elif f == "motor-error":
            inj.at_round(at, inj.reply(FAULT_JOINT, q=q, error=2))
        elif f == "malformed-frame":
            inj.at_round(at, inj.frame(0, bytes([4, 0, 0])), every_round=True)
        elif f == "foreign-frame":
            inj.at_round(at, inj.frame(0x123, bytes(8)), every_round=True)
        elif f == "duplicate-reply":
            inj.at_round(at, inj.reply(FAULT_JOINT, q=q), every_round=True)
    return inj
