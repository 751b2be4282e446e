"""Hardware-in-the-loop simulator: the robot's motors on a python-can ``virtual`` bus.

A thread plays the ten CubeMars motors: it answers every MIT frame on the same
in-process virtual channels the deploy path opens, with replies quantised by the same
codec (16/12-bit), after a reply latency, from a MuJoCo simulation of the robot hanging
on a course. The PD runs motor-side, as in the real motors: each motor applies
kp (p* - p) + kd (v* - v) + t_ff from its last command, clipped to its torque limit;
a disabled motor applies nothing. Temperatures follow a first-order thermal model.
Fault switches (``HilFaults``) break it on purpose, for the safety tests.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

import can
import numpy as np

from brachia_cli.deploy.bus import motor_specs
from brachia_cli.deploy.mit import decode_command, encode_reply, is_special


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
    reply_latency: float = 0.0  # s, added to the in-process delay (itself ~0.5-2 ms here)
    push: np.ndarray | None = None  # (3,) N on the torso, e.g. to tip it over


AMBIENT_C = 30.0


class HilRobot:
    """The robot on its course, behind a virtual CAN bus; ``start()`` runs it in real time."""

    def __init__(self, robot, course, ports=None, faults: HilFaults | None = None,
                 engine: str = "mujoco", start_bars=(0, 0)):
        from brachia_cli.engines.base import EngineConfig, make_engine

        self.robot = robot
        self.motors = motor_specs(robot)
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
        self._pending: list = []
        self.steps = 0
        self.frames_in = 0
        q, qd = self.engine._read_joints()
        self._joints = (q[0].copy(), qd[0].copy())
        self._sample_imu()

    # ----------------------------------------------------------------- motors
    def _handle(self, port: str, msg: can.Message) -> None:
        motor = self._by_id.get((port, msg.arbitration_id))
        if motor is None:
            return
        self.frames_in += 1
        data = bytes(msg.data)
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
        self._pending.append((time.monotonic() + self.faults.reply_latency, port, motor))

    def _flush_replies(self) -> None:
        """Send the replies whose latency has passed (oldest first)."""
        now = time.monotonic()
        while self._pending and self._pending[0][0] <= now:
            _, port, motor = self._pending.pop(0)
            self._reply(port, motor)
        if self._pending:  # wait out the shortest latency, then send the rest
            time.sleep(max(0.0, self._pending[0][0] - time.monotonic()))
            now = time.monotonic()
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
        tau = f.fake_torque.get(motor.can_id, self.tau[i])
        data = encode_reply(reply_id & 0xFF, d * q[i] + motor.zero_offset, d * qd,
                            d * tau, temp, 0, motor.ranges)
        try:
            self.buses[port].send(can.Message(arbitration_id=0, data=data,
                                              is_extended_id=False))
        except can.CanError:
            pass

    def _physics_step(self) -> None:
        with self._lock:
            q, qd = self.engine._read_joints()
            p, v, kp, kd, tff = self.cmd.T
            tau = kp * (p - q[0]) + kd * (v - qd[0]) + tff
            tau = np.where(self.enabled, np.clip(tau, -self.robot.torque_limit,
                                                 self.robot.torque_limit), 0.0)
            if self.held:
                tau = self.robot.kp * (self._hold_q - q[0]) - self.robot.kd * qd[0]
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
        if not self.faults.imu_frozen:
            self._sample_imu()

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
        self._sample_imu()

    # -------------------------------------------------------------------- IMU
    def _sample_imu(self) -> None:
        from brachia_cli.deploy.imu import ImuReading
        from brachia_cli.engines.base import quat_to_rot

        b = self.engine._read_bodies()  # torso only matters: no contact pass
        R = quat_to_rot(b["base_quat"][0])
        quat = b["base_quat"][0].copy()
        if self.faults.imu_tilt_deg:
            half = np.radians(self.faults.imu_tilt_deg) / 2
            quat = _quat_mul(quat, np.array([np.cos(half), np.sin(half), 0.0, 0.0]))
        self._imu = ImuReading(quat=quat, ang_vel=R.T @ b["base_ang_vel"][0],
                               stamp=time.monotonic())

    def imu_sample(self):
        """The torso IMU's newest sample (the ``sim`` IMU plugin reads this)."""
        return self._imu

    # ------------------------------------------------------------------ thread
    def _run(self) -> None:
        next_step = time.monotonic()
        while not self._stop.is_set():
            for port, bus in self.buses.items():
                while True:
                    msg = bus.recv(timeout=0.0)
                    if msg is None:
                        break
                    self._handle(port, msg)
            self._flush_replies()
            now = time.monotonic()
            if now >= next_step:
                self._physics_step()
                next_step += self.dt
                if now - next_step > 0.1:  # far behind (debugger, load): don't spiral
                    next_step = now
            else:
                for port, bus in self.buses.items():
                    msg = bus.recv(timeout=min(0.0005, next_step - now))
                    if msg is not None:
                        self._handle(port, msg)
                self._flush_replies()

    def start(self) -> HilRobot:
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
