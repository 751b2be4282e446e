"""The motor bus: CubeMars MIT-mode motors over python-can, in joint space.

Each joint maps to a motor (CAN id, port, direction, zero offset, motor model with its
MIT ranges) through the robot files; nothing here restates them. ``command`` sends one
frame per motor and collects the replies (each must come back with the id it was sent
to); missing replies, replies from the wrong id and bus errors are counted per cycle
for the safety rules to act on.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import can
import numpy as np

from brachia_cli.deploy.mit import (
    DISABLE,
    ENABLE,
    MitRanges,
    decode_reply,
    encode_command,
)
from brachia_cli.errors import BrachiaError


@dataclass(frozen=True)
class MotorSpec:
    joint: str
    index: int  # joint index in SPEC order
    can_id: int
    port: str
    direction: int
    zero_offset: float
    model: str
    ranges: MitRanges


def motor_specs(robot) -> list[MotorSpec]:
    specs = []
    for i, j in enumerate(robot.joints):
        mit = j.actuator.mit
        ranges = MitRanges(p_max=mit["p_max"], v_max=mit["v_max"], kp_max=mit["kp_max"],
                           kd_max=mit["kd_max"], t_max=mit["t_max"])
        specs.append(MotorSpec(j.name, i, j.can_id, j.port, j.direction, j.zero_offset,
                               j.actuator.name, ranges))
    return specs


@dataclass
class BusStats:
    """Counters of the last ``command`` and in total."""

    missing: np.ndarray  # (10,) consecutive cycles without a reply, per joint
    wrong_id: int = 0  # replies whose id matched no motor on that port (last cycle)
    bus_errors: int = 0  # send/receive errors (last cycle)
    total_missing: int = 0
    total_wrong_id: int = 0
    total_bus_errors: int = 0
    total_late: int = 0  # replies that came after their round's timeout
    last_error: str = ""


@dataclass
class MotorStates:
    """Joint-space state from the newest reply of each motor, (10,) arrays."""

    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    temperature: np.ndarray
    error: np.ndarray
    stamp: np.ndarray  # time.monotonic() of each reply (nan: never)
    seen: np.ndarray = field(default=None)  # (10,) bool: replied at least once


class MotorBus:
    """MIT-mode motors on one or more CAN ports."""

    def __init__(self, robot, ports: list[str], interface: str = "socketcan",
                 reply_timeout: float = 0.008, bus_factory=None):
        self.motors = motor_specs(robot)
        self.reply_timeout = reply_timeout
        wanted = {m.port for m in self.motors}
        missing = sorted(wanted - set(ports))
        if missing:
            raise BrachiaError(
                f"the robot files map motors to port(s) {', '.join(missing)}, which were not "
                f"given (--port {' --port '.join(sorted(wanted))})"
            )
        extra = sorted(set(ports) - wanted)
        if extra:
            raise BrachiaError(f"no motor of the robot is on port(s) {', '.join(extra)}")
        factory = bus_factory or (lambda port: can.Bus(interface=interface, channel=port))
        self.buses: dict[str, can.BusABC] = {}
        for port in sorted(wanted):
            try:
                self.buses[port] = factory(port)
            except (OSError, can.CanError, ValueError, ImportError) as exc:
                self.close()
                raise BrachiaError(
                    f"CAN port {port}: cannot open the {interface} interface ({exc}); "
                    f"is it up? (ip link set {port} up type can bitrate 1000000)"
                ) from exc
        n = len(self.motors)
        self.states = MotorStates(np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n),
                                  np.zeros(n, dtype=int), np.full(n, np.nan),
                                  np.zeros(n, dtype=bool))
        self.stats = BusStats(missing=np.zeros(n, dtype=int))
        self._by_port_id = {(m.port, m.can_id): m for m in self.motors}

    # ------------------------------------------------------------------ frames
    def _send(self, motor: MotorSpec, data: bytes) -> None:
        msg = can.Message(arbitration_id=motor.can_id, data=data, is_extended_id=False)
        try:
            self.buses[motor.port].send(msg)
        except can.CanError as exc:
            self.stats.bus_errors += 1
            self.stats.total_bus_errors += 1
            self.stats.last_error = f"{motor.port}: {exc}"

    def _collect(self, expected: set[tuple[str, int]]) -> set[tuple[str, int]]:
        """Read replies until every expected motor answered or the timeout passed."""
        got: set[tuple[str, int]] = set()
        deadline = time.monotonic() + self.reply_timeout
        while expected - got:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            for port, bus in self.buses.items():
                try:
                    msg = bus.recv(timeout=min(remaining, 0.0005))
                except can.CanError as exc:
                    self.stats.bus_errors += 1
                    self.stats.total_bus_errors += 1
                    self.stats.last_error = f"{port}: {exc}"
                    continue
                if msg is None or len(msg.data) != 8:
                    continue
                key = (port, msg.data[0])
                motor = self._by_port_id.get(key)
                if key in got:  # a second answer: a straggler from the previous round
                    self.stats.total_late += 1
                    continue
                if motor is None or key not in expected:  # an id nobody was asked for
                    self.stats.wrong_id += 1
                    self.stats.total_wrong_id += 1
                    continue
                reply = decode_reply(bytes(msg.data), motor.ranges)
                i, d = motor.index, motor.direction
                s = self.states
                s.q[i] = d * (reply.position - motor.zero_offset)
                s.qd[i] = d * reply.velocity
                s.tau[i] = d * reply.torque
                s.temperature[i] = reply.temperature_c
                s.error[i] = reply.error
                s.stamp[i] = time.monotonic()
                s.seen[i] = True
                got.add(key)
        return got

    def _drain(self) -> None:
        """Drop replies that arrived after their round's timeout (counted as late)."""
        for bus in self.buses.values():
            try:
                while bus.recv(timeout=0.0) is not None:
                    self.stats.total_late += 1
            except can.CanError:
                pass

    def _round(self, frames: dict[int, bytes]) -> MotorStates:
        self.stats.wrong_id = 0
        self.stats.bus_errors = 0
        self._drain()
        expected = set()
        for motor in self.motors:
            self._send(motor, frames[motor.index])
            expected.add((motor.port, motor.can_id))
        got = self._collect(expected)
        for motor in self.motors:
            if (motor.port, motor.can_id) in got:
                self.stats.missing[motor.index] = 0
            else:
                self.stats.missing[motor.index] += 1
                self.stats.total_missing += 1
        return self.states

    # ------------------------------------------------------------------ API
    def enable(self) -> MotorStates:
        return self._round({m.index: ENABLE for m in self.motors})

    def disable(self) -> MotorStates:
        return self._round({m.index: DISABLE for m in self.motors})

    def command(self, q, qd, kp, kd, tau) -> MotorStates:
        """One MIT command per motor, joint-space arrays (10,); returns the replies."""
        frames = {}
        for m in self.motors:
            i, d = m.index, m.direction
            frames[i] = encode_command(d * q[i] + m.zero_offset, d * qd[i], kp[i], kd[i],
                                       d * tau[i], m.ranges)
        return self._round(frames)

    def zero_command(self) -> MotorStates:
        """Zero gains, zero torque: the motors hold nothing."""
        z = np.zeros(len(self.motors))
        return self.command(self.states.q.copy(), z, z, z, z)

    def close(self) -> None:
        for bus in self.buses.values():
            try:
                bus.shutdown()
            except Exception:  # noqa: BLE001 - closing must never mask the real error
                pass
        self.buses = {}
