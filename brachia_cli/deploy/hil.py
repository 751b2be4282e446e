"""Hardware-in-the-loop simulator: the robot's motors on a python-can ``virtual`` bus.

The HIL plays the ten CubeMars motors: it answers every MIT frame on the same
in-process virtual channels the deploy path opens, with replies quantised by the same
codec (16/12-bit) and laid out as the robot file's firmware says, after a reply latency,
from a MuJoCo simulation of the robot hanging on a course. The PD runs motor-side, as in
the real motors: each motor applies kp (p* - p) + kd (v* - v) + t_ff from its last
command, clipped to its torque limit; a disabled motor applies nothing. Temperatures
follow a first-order thermal model.

Time comes from a clock (:mod:`brachia_cli.deploy.clock`). By default a
:class:`SimClock`: the HIL is a device of it and runs only when the deploy loop waits,
physics step by physics step, reply by reply, so a run is the same on an idle and on a
loaded machine (lock-step). With ``realtime=True`` a thread runs it against the wall
clock (the soak benchmark). Fault switches (``HilFaults``) break the motors themselves;
faults on the wire come from an external node (:mod:`brachia_cli.deploy.inject`).

A :class:`HilRecord` set as ``HilRobot.record`` (off, None, by default) keeps the
simulator's true state after every physics step, which step each reply and IMU sample
reported, and every command as the motors decoded it: what a parity test compares the
deploy loop's observations and commands with.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field

import can
import numpy as np

from brachia_cli.deploy.clock import RealClock, SimClock
from brachia_cli.deploy.hardware import motor_firmware, motor_specs
from brachia_cli.deploy.imu import ImuReading
from brachia_cli.deploy.mit import FRAME_LENGTH, decode_command, encode_reply, is_special
from brachia_cli.robot.rotations import quat_to_rot


@dataclass
class HilFaults:
    """Switches, changeable while running."""

    silent_motors: set[int] = field(default_factory=set)  # CAN ids that stop replying
    wrong_id_motors: set[int] = field(default_factory=set)  # reply with another id
    hot_motors: set[int] = field(default_factory=set)  # report 95 degC
    imu_frozen: bool = False  # IMU samples stop (stale)
    imu_tilt_deg: float = 0.0  # the IMU reports the torso rolled by this much
    fake_velocity: dict[int, float] = field(default_factory=dict)  # CAN id -> rad/s reported
    fake_torque: dict[int, float] = field(default_factory=dict)  # CAN id -> N m reported
    reply_latency: float = 0.0  # s, added to each reply's latency
    push: np.ndarray | None = None  # (3,) N on the torso, e.g. to tip it over


@dataclass(frozen=True, eq=False)
class TrueState:
    """The simulator's state after one physics step (``HilRobot.steps`` at that time)."""

    step: int
    time: float
    base_quat: np.ndarray  # (4,) w x y z, torso in the world
    base_ang_vel: np.ndarray  # (3,) rad/s, torso angular velocity in the world frame
    q: np.ndarray  # (10,) joint space
    qd: np.ndarray  # (10,)
    tau: np.ndarray  # (10,) N m the motors applied over the step that led here


@dataclass
class HilRecord:
    """What the HIL did, for a parity test (``HilRobot.record``)."""

    states: dict[int, TrueState] = field(default_factory=dict)  # by physics step
    replies: list[tuple[float, int, int]] = field(default_factory=list)  # time, joint, step
    imu: dict[float, int] = field(default_factory=dict)  # sample stamp -> physics step
    # time, joint, (p, v, kp, kd, t_ff) in joint space, as the motor decoded the frame
    commands: list[tuple[float, int, tuple]] = field(default_factory=list)


AMBIENT_C = 30.0
REPLY_LATENCY_S = 0.0001  # a motor answers 0.1 ms after a frame reached it


class HilRobot:
    """The robot on its course, behind a virtual CAN bus; ``start()`` attaches it to its
    clock (lock-step) or starts its real-time thread."""

    def __init__(self, robot, course, ports=None, faults: HilFaults | None = None,
                 engine: str = "mujoco", start_bars=(0, 0), clock=None,
                 realtime: bool = False):
        from brachia_cli.engines.base import EngineConfig
        from brachia_cli.engines.registry import make_engine

        self.robot = robot
        self.clock = clock or (RealClock() if realtime else SimClock())
        self.firmware = motor_firmware(robot)
        self.motors = motor_specs(robot, self.firmware)
        self.faults = faults or HilFaults()
        ports = ports or sorted({m.port for m in self.motors})
        self.buses = {p: can.Bus(interface="virtual", channel=p) for p in ports}
        # torque control: the HIL's motors run their own PD from the CAN commands
        self.engine = make_engine(engine, robot, course, num_envs=1,
                                  config=EngineConfig(pd="python", threads=1))
        self.engine.reset_hanging([0], start_bars[0], start_bars[1])
        # Until the first enable the robot is held in the pose it was hung in, as the
        # operator holds the real one; a limp arm would drift out of the hanging pose.
        self.held = True
        self._hold_q = self.engine._read_joints()[0][0].copy()
        self.dt = self.engine.config.sim_dt
        n = len(self.motors)
        self.enabled = np.zeros(n, dtype=bool)
        self.cmd = np.zeros((n, 5))  # p, v, kp, kd, t_ff in joint space
        self.temperature = np.full(n, AMBIENT_C)
        self.tau = np.zeros(n)
        self._by_id = {(m.port, m.can_id): m for m in self.motors}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._imu = None
        self._pending: list = []  # (due time, port, motor), oldest first
        self._next_step = math.inf  # clock time of the next physics step (set by start)
        self.steps = 0
        self.frames_in = 0  # frames addressed to one of its motors
        self.malformed = 0  # frames to one of its motors it could not read (ignored)
        self.record: HilRecord | None = None  # set one to record (see the module docstring)
        q, qd = self.engine._read_joints()
        self._joints = (q[0].copy(), qd[0].copy())
        self._sample_imu(self.clock.now())

    # ----------------------------------------------------------------- motors
    def _handle(self, port: str, msg: can.Message, now: float) -> None:
        if msg.is_error_frame or msg.is_remote_frame or msg.is_extended_id:
            return
        motor = self._by_id.get((port, msg.arbitration_id))
        if motor is None:  # other motors' replies, other nodes' frames
            return
        data = bytes(msg.data)
        if len(data) != FRAME_LENGTH:  # a motor drops a frame it cannot parse
            self.malformed += 1
            return
        self.frames_in += 1
        special = is_special(data)
        with self._lock:
            if special == "enable":
                self.enabled[motor.index] = True
                self.held = False
            elif special == "disable":
                self.enabled[motor.index] = False
                self.cmd[motor.index] = 0.0
            elif special is None:
                c = decode_command(data, motor.ranges)
                d = motor.direction
                self.cmd[motor.index] = (d * (c.position - motor.zero_offset), d * c.velocity,
                                         c.kp, c.kd, d * c.torque_ff)
                if self.record is not None:
                    self.record.commands.append((now, motor.index,
                                                 tuple(self.cmd[motor.index])))
        due = now + REPLY_LATENCY_S + self.faults.reply_latency
        self._pending.append((due, port, motor))
        self._pending.sort(key=lambda p: p[0])

    def _send_due(self, now: float) -> None:
        """Send the replies whose latency has passed (oldest first)."""
        while self._pending and self._pending[0][0] <= now:
            _, port, motor = self._pending.pop(0)
            self._reply(port, motor)

    def _reply(self, port: str, motor) -> None:
        f = self.faults
        if motor.can_id in f.silent_motors:
            return
        q, qd_all = self._joints
        i, d = motor.index, motor.direction
        temp = 95.0 if motor.can_id in f.hot_motors else float(self.temperature[i])
        # a misconfigured motor: it answers with an id no motor on the bus has
        reply_id = motor.can_id + 0x40 if motor.can_id in f.wrong_id_motors else motor.can_id
        qd = f.fake_velocity.get(motor.can_id, qd_all[i])
        # the torque it makes now: its PD at the state it reports (a real motor's current
        # loop runs at kHz), not the torque of the physics step that led there
        with self._lock:
            now_tau = self._motor_torques(q, qd_all)[i]
        tau = f.fake_torque.get(motor.can_id, now_tau)
        data = encode_reply(reply_id & 0xFF, d * q[i] + motor.zero_offset, d * qd,
                            d * tau, temp, 0, motor.ranges)
        if self.record is not None:
            self.record.replies.append((self.clock.now(), i, self.steps))
        try:
            self.buses[port].send(can.Message(arbitration_id=self.firmware.reply_arbitration_id,
                                              data=data, is_extended_id=False))
        except can.CanError:
            pass

    def _motor_torques(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Each motor's PD from its last command at joint state (q, qd), clipped to its
        limit; nothing from a disabled motor; the operator's hold before the first enable.
        Call with the lock held."""
        if self.held:
            return self.robot.kp * (self._hold_q - q) - self.robot.kd * qd
        p, v, kp, kd, tff = self.cmd.T
        tau = np.clip(kp * (p - q) + kd * (v - qd) + tff, -self.robot.torque_limit,
                      self.robot.torque_limit)
        return np.where(self.enabled, tau, 0.0)

    def _physics_step(self, now: float) -> None:
        with self._lock:
            q, qd = self.engine._read_joints()
            tau = self._motor_torques(q[0], qd[0])
            self.tau = tau
        self.engine._write_torques(tau[None])
        if self.faults.push is not None:
            self._apply_push()
        self.engine._step_physics()
        self.engine._state = None
        q, qd = self.engine._read_joints()
        self._joints = (q[0].copy(), qd[0].copy())
        # heating ~ tau^2, cooling toward ambient (tau 25 N m steady: about +30 degC)
        self.temperature += self.dt * (0.002 * tau**2 - 0.02 * (self.temperature - AMBIENT_C))
        self.steps += 1
        if self.record is not None:
            self._record_state(now, q[0], qd[0], tau)
        if not self.faults.imu_frozen:
            self._sample_imu(now)

    def _record_state(self, now: float, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> None:
        b = self.engine._read_bodies()
        self.record.states[self.steps] = TrueState(
            self.steps, now, b["base_quat"][0].copy(), b["base_ang_vel"][0].copy(),
            q.copy(), qd.copy(), np.array(tau, dtype=float))

    def _apply_push(self) -> None:
        """A force on the torso (MuJoCo's applied Cartesian force), held while set."""
        self.engine.datas[0].xfrc_applied[self.engine._torso, :3] = self.faults.push

    def place(self, base_pos, base_quat, q) -> None:
        """Before ``start()``: hang the robot in another pose (held there until enable)."""
        self.engine.reset([0], np.asarray(base_pos)[None], np.asarray(base_quat)[None],
                          np.asarray(q)[None])
        self._hold_q = np.asarray(q, dtype=float).copy()
        jq, jqd = self.engine._read_joints()
        self._joints = (jq[0].copy(), jqd[0].copy())
        self._sample_imu(self.clock.now())

    # -------------------------------------------------------------------- IMU
    def _sample_imu(self, now: float) -> None:
        b = self.engine._read_bodies()  # torso only matters: no contact pass
        R = quat_to_rot(b["base_quat"][0])
        quat = b["base_quat"][0].copy()
        if self.faults.imu_tilt_deg:
            half = np.radians(self.faults.imu_tilt_deg) / 2
            quat = _quat_mul(quat, np.array([np.cos(half), np.sin(half), 0.0, 0.0]))
        self._imu = ImuReading(quat=quat, ang_vel=R.T @ b["base_ang_vel"][0], stamp=now)
        if self.record is not None:
            self.record.imu[now] = self.steps

    def imu_sample(self):
        """The torso IMU's newest sample (the ``sim`` IMU plugin reads this)."""
        return self._imu

    # ------------------------------------------------------------- time steps
    def poll(self, now: float) -> None:
        """Read the frames that arrived, step physics and send the replies due by ``now``."""
        for port, bus in self.buses.items():
            while (msg := bus.recv(timeout=0.0)) is not None:
                self._handle(port, msg, now)
        while self._next_step <= now:
            self._physics_step(self._next_step)
            self._next_step += self.dt
        self._send_due(now)

    def next_event(self) -> float:
        return min(self._next_step, self._pending[0][0] if self._pending else math.inf)

    def _run(self) -> None:
        """Real-time mode: poll against the wall clock, wait for frames in between."""
        clock = self.clock
        while not self._stop.is_set():
            now = clock.now()
            if now - self._next_step > 0.1:  # far behind (debugger, load): don't spiral
                self._next_step = now
            try:
                self.poll(now)
            except can.CanError:
                pass
            remaining = min(self.next_event(), now + 0.0005) - clock.now()
            if remaining > 0:
                for port, bus in self.buses.items():
                    try:
                        msg = bus.recv(timeout=remaining / len(self.buses))
                    except can.CanError:
                        continue
                    if msg is not None:
                        self._handle(port, msg, clock.now())

    def start(self) -> HilRobot:
        self._next_step = self.clock.now() + self.dt
        if self.clock.lockstep:
            self.clock.attach(self)
            return self
        # Two Python threads share the GIL: hand it over every 0.2 ms, not every 5 ms,
        # so replies come back within the deploy loop's reply window.
        import sys

        self._switch = sys.getswitchinterval()
        sys.setswitchinterval(0.0002)
        self._thread = threading.Thread(target=self._run, name="hil-robot", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        import sys

        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            sys.setswitchinterval(self._switch)
        if self.clock.lockstep:
            self.clock.detach(self)
        for bus in self.buses.values():
            bus.shutdown()
        self.engine.close()

    @property
    def torso_height(self) -> float:
        return float(self.engine._read_bodies()["base_pos"][0, 2])


def _quat_mul(a, b) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])
