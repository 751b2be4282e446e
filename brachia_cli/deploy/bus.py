"""The motor bus: CubeMars MIT-mode motors over python-can, in joint space.

Each joint maps to a motor (CAN id, port, direction, zero offset, motor model with its
MIT ranges, firmware) through the robot files (:mod:`brachia_cli.deploy.hardware`);
nothing here restates them. A *round* sends one frame per motor and collects the
replies until every motor answered or the reply window closed, in the bus's clock
(:mod:`brachia_cli.deploy.clock`: real time, or the HIL's lock-step simulated time).

Every frame read is sorted, none is dropped unseen:

* a reply (standard id = the firmware's reply id, the firmware's length, a motor id of
  that port in its id byte) is decoded: the first per motor and round is the motor's
  state (``kind="reply"``), another one in the same round, or a second answer to the
  previous round read at the start of this one, is a ``"duplicate"``, the answer of a
  motor that missed its previous round's window is ``"late"``. All of them go to
  ``replies`` for the safety rules to check; only a ``"reply"`` is the motor's state;
* a reply belongs to the round it answers. MIT replies carry no sequence number, so a
  motor that missed its window is *owed* one reply, and a reply read while it is owed is
  late: the answer to the round before, never the motor's state. Before the next round's
  frame goes out to it, the bus waits one more reply window for the owed reply; a motor
  still silent then is written off (its reply was lost), so that its answer to the new
  round, which it sends only after that frame, is its state again. The wait ends when
  the owed reply comes, so a late motor costs only its lateness. It is skipped for a
  motor that has missed ``missing_limit`` rounds in a row, the loop's missing-replies
  rule (the run is stopping, and the wait would slow every motor's damping): such a
  motor stays owed and its next reply counts late. A late reply's round counts as
  missing (``late_streak`` says which were late): a motor whose every reply comes after
  its window is a fault, not a stale state. A reply more than two windows late (16 ms)
  is taken for a lost one: without a sequence number that is the bound;
* a frame with another arbitration id, an extended id or a remote request is
  ``foreign``; one of the wrong length ``malformed``; a reply-shaped frame whose id byte
  names no motor of that port ``wrong_id``; error frames and send/receive errors are
  ``bus_errors``. Each is counted per round and in total, with the newest one described.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import can
import numpy as np

from brachia_cli.deploy.clock import RealClock
from brachia_cli.deploy.hardware import MotorSpec, motor_firmware, motor_specs
from brachia_cli.deploy.mit import DISABLE, ENABLE, decode_reply, encode_command
from brachia_cli.errors import BrachiaError

__all__ = ["MotorBus", "MotorSpec", "MotorStates", "BusStats", "Reply", "motor_specs"]

BAD_FRAME_KINDS = ("wrong_id", "duplicate", "malformed", "foreign")


@dataclass(frozen=True)
class Reply:
    """One decoded reply frame in joint space (direction and zero offset applied)."""

    index: int  # joint index
    q: float
    qd: float
    tau: float
    temperature: float
    error: int
    stamp: float  # clock time it was read
    kind: str  # "reply" | "duplicate" | "late"


@dataclass
class BusStats:
    """Counters of the last round and in total."""

    missing: np.ndarray  # (10,) consecutive rounds without a reply, per joint
    bus_errors: int = 0  # error frames, send/receive errors (last round)
    wrong_id: int = 0  # reply-shaped frames naming no motor of the port (last round)
    duplicate: int = 0  # a second reply of one motor to one command (last round)
    malformed: int = 0  # frames of the wrong length (last round)
    foreign: int = 0  # frames with another arbitration id, extended or remote (last round)
    late: int = 0  # replies after their round's window (last round; not a fault)
    late_streak: np.ndarray = None  # (10,) late replies since each motor's last good one
    totals: dict = field(default_factory=dict)  # kind -> count over the whole run
    last_error: str = ""  # the newest bus error
    last_frame: dict = field(default_factory=dict)  # kind -> the newest such frame, described

    def round_counts(self) -> dict:
        return {k: getattr(self, k) for k in (*BAD_FRAME_KINDS, "late", "bus_errors")}


@dataclass
class MotorStates:
    """Joint-space state from the newest accepted reply of each motor, (10,) arrays."""

    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    temperature: np.ndarray
    error: np.ndarray
    stamp: np.ndarray  # clock time of each reply (nan: never)
    seen: np.ndarray = field(default=None)  # (10,) bool: replied at least once


class MotorBus:
    """MIT-mode motors on one or more CAN ports."""

    def __init__(self, robot, ports: list[str], interface: str = "socketcan",
                 reply_timeout: float = 0.008, bus_factory=None, clock=None):
        self.firmware = motor_firmware(robot)
        self.motors = motor_specs(robot, self.firmware)
        self.reply_timeout = reply_timeout
        #: consecutive missed rounds at which the loop stops the run (its
        #: ``DeployConfig.max_missing_replies``; the loop sets it): below it the bus waits
        #: for a motor's owed reply before sending to it, at it no longer. None: always.
        self.missing_limit: int | None = None
        self.clock = clock or RealClock()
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
        self.stats = BusStats(missing=np.zeros(n, dtype=int), late_streak=np.zeros(n, dtype=int),
                              totals=dict.fromkeys((*BAD_FRAME_KINDS, "late", "bus_errors",
                                                    "missing"), 0))
        self.replies: list[Reply] = []  # every reply read in the last round
        self.answered = np.zeros(n, dtype=bool)  # replied in the last round
        self._by_port_id = {(m.port, m.can_id): m for m in self.motors}
        self._answered: set[tuple[str, int]] = set()
        self._answered_before: set[tuple[str, int]] = set()
        self._owed: set[tuple[str, int]] = set()  # missed their window, reply not yet read
        self._disabled: set[int] = set()  # joints sent DISABLE in the last disable round

    # ------------------------------------------------------------------ frames
    def _count(self, kind: str, detail: str = "") -> None:
        setattr(self.stats, kind, getattr(self.stats, kind) + 1)
        self.stats.totals[kind] += 1
        if kind == "bus_errors":
            self.stats.last_error = detail
        elif detail:
            self.stats.last_frame[kind] = detail

    def _send(self, motor: MotorSpec, data: bytes) -> bool:
        msg = can.Message(arbitration_id=motor.can_id, data=data, is_extended_id=False)
        try:
            self.buses[motor.port].send(msg)
            return True
        except can.CanError as exc:
            self._count("bus_errors", f"{motor.port}: send to id {motor.can_id}: {exc}")
            return False

    def _sort(self, port: str, msg: can.Message, expected: set | None) -> None:
        """Classify one received frame; decode and record it if it is a reply."""
        fw = self.firmware
        data = bytes(msg.data)
        what = f"{port}: id 0x{msg.arbitration_id:X} [{len(data)}] {data.hex(' ')}"
        if msg.is_error_frame:
            self._count("bus_errors", f"{port}: error frame {what}")
            return
        if (msg.is_remote_frame or msg.is_extended_id
                or msg.arbitration_id != fw.reply_arbitration_id):
            self._count("foreign", what)
            return
        if len(data) != fw.reply_length:
            self._count("malformed", what)
            return
        key = (port, data[fw.reply_id_byte])
        motor = self._by_port_id.get(key)
        if motor is None:
            self._count("wrong_id", what)
            return
        if key in self._owed:  # the answer to a round whose window closed
            kind = "late"
            self._owed.discard(key)
        elif expected is not None and key in expected and key not in self._answered:
            kind = "reply"
        elif key in self._answered or key in self._answered_before:
            kind = "duplicate"
        else:
            kind = "late"
        raw = decode_reply(data, motor.ranges)
        i, d = motor.index, motor.direction
        reply = Reply(i, d * (raw.position - motor.zero_offset), d * raw.velocity,
                      d * raw.torque, float(raw.temperature_c), raw.error, self.clock.now(),
                      kind)
        self.replies.append(reply)
        if kind == "reply":
            s = self.states
            s.q[i], s.qd[i], s.tau[i] = reply.q, reply.qd, reply.tau
            s.temperature[i], s.error[i], s.stamp[i] = reply.temperature, reply.error, reply.stamp
            s.seen[i] = True
            self._answered.add(key)
        else:
            if kind == "late":
                self.stats.late_streak[i] += 1
                if expected is None:
                    self._answered_before.add(key)  # a second late answer is a duplicate
            self._count(kind, what)

    def _read_available(self, expected: set | None) -> int:
        """Sort every frame already received on any port; how many there were."""
        n = 0
        for port, bus in self.buses.items():
            while True:
                try:
                    msg = bus.recv(timeout=0.0)
                except can.CanError as exc:
                    self._count("bus_errors", f"{port}: receive: {exc}")
                    break
                if msg is None:
                    break
                n += 1
                self._sort(port, msg, expected)
        return n

    def _round(self, frames: dict[int, bytes], count_missing: bool = True) -> MotorStates:
        """Send ``frames`` (joint index -> data), collect the replies."""
        self._disabled = set()  # set again by disable(): only a DISABLE round's counts
        st = self.stats
        for kind in (*BAD_FRAME_KINDS, "late", "bus_errors"):
            setattr(st, kind, 0)
        self.replies = []
        self._answered = set()
        self._read_available(None)  # what came in since the last round's window closed
        self._wait_for_stragglers()
        expected = set()
        for index, data in frames.items():
            motor = self.motors[index]
            if self._send(motor, data):
                expected.add((motor.port, motor.can_id))
        deadline = self.clock.now() + self.reply_timeout
        while expected - self._answered and self.clock.now() < deadline:
            if not self._read_available(expected):
                self.clock.wait(deadline)
        self._read_available(expected)  # whatever arrived with the last reply
        self.answered[:] = False
        for index in frames:
            motor = self.motors[index]
            key = (motor.port, motor.can_id)
            if key in self._answered:
                self.answered[index] = True
                st.missing[index] = 0
                st.late_streak[index] = 0
            elif count_missing:
                st.missing[index] += 1
                st.totals["missing"] += 1
                self._owed.add(key)
        self._answered_before = self._answered
        return self.states

    def _wait_for_stragglers(self) -> None:
        """One more reply window for the motors that owe a reply, before anything new is
        sent to them: a reply that comes now is late, not this round's. A motor still
        silent after it is written off (its reply was lost), so its answer to this round
        is its state. A motor at ``missing_limit`` is not waited for and stays owed."""
        waited = {key for key in self._owed if self._may_recover(key)}
        if not waited:
            return
        deadline = self.clock.now() + self.reply_timeout
        while waited & self._owed and self.clock.now() < deadline:
            if not self._read_available(None):
                self.clock.wait(deadline)
        self._owed -= waited

    def _may_recover(self, key: tuple[str, int]) -> bool:
        """Whether the motor has missed fewer rounds in a row than the loop allows."""
        limit = self.missing_limit
        return limit is None or self.stats.missing[self._by_port_id[key].index] < limit

    def listen(self, seconds: float) -> list[str]:
        """Read the bus for ``seconds`` (the bus's clock) without sending anything; each
        frame seen, described. The motors speak only when spoken to, so any frame before
        this controller's first one is another node's: a second controller, most likely."""
        seen: list[str] = []
        deadline = self.clock.now() + seconds
        while True:
            for port, bus in self.buses.items():
                while True:
                    try:
                        msg = bus.recv(timeout=0.0)
                    except can.CanError as exc:
                        seen.append(f"{port}: receive error {exc}")
                        break
                    if msg is None:
                        break
                    data = bytes(msg.data)
                    seen.append(f"{port}: id 0x{msg.arbitration_id:X} [{len(data)}] "
                                f"{data.hex(' ')}")
            if self.clock.now() >= deadline:
                return seen
            self.clock.wait(deadline)

    # ------------------------------------------------------------------ API
    def clear(self) -> MotorStates:
        """A zero-gain, zero-torque command to every motor before ENABLE, so that a motor
        which applies its remembered last command on entering motor mode finds this one.
        A motor not yet in motor mode need not answer: silence is not counted."""
        z = np.zeros(len(self.motors))
        return self.command(z, z, z, z, z, count_missing=False)

    def enable(self) -> MotorStates:
        return self._round({m.index: ENABLE for m in self.motors})

    def disable(self, only=None) -> MotorStates:
        """DISABLE to every motor (or the joint indices ``only``); ``answered`` says which
        motors replied to it. A late reply answers the round before: if that round sent
        the motor DISABLE too, the reply confirms it (a motor whose replies come late)."""
        indices = list(range(len(self.motors)) if only is None else only)
        disabled_before = self._disabled
        states = self._round({i: DISABLE for i in indices})
        for rep in self.replies:
            if rep.kind == "late" and rep.index in disabled_before:
                self.answered[rep.index] = True
        self._disabled = set(indices)
        return states

    def command(self, q, qd, kp, kd, tau, count_missing: bool = True) -> MotorStates:
        """One MIT command per motor, joint-space arrays (10,); returns the replies."""
        frames = {}
        for m in self.motors:
            i, d = m.index, m.direction
            frames[i] = encode_command(d * q[i] + m.zero_offset, d * qd[i], kp[i], kd[i],
                                       d * tau[i], m.ranges)
        return self._round(frames, count_missing=count_missing)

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
