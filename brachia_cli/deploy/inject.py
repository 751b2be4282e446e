"""An external fault injector: one more node on the virtual CAN bus.

It is not a switch inside the HIL: like a faulty motor, a second controller or a bad
cable on a real bus, it can only see the frames on the wire and add its own. It records
every frame it sees (``wire``, with the clock's time), and on cue — the n-th command round
it sees — sends the frames it was given (forged replies, frames of the wrong length or
with foreign ids), once or every round; or, as a second controller would, on a period
of its own from a given time (:meth:`FaultInjector.every`). In lock-step it is a device of the
:class:`~brachia_cli.deploy.clock.SimClock`, so it acts at exact simulated times.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import can

from brachia_cli.deploy.hardware import motor_firmware, motor_specs
from brachia_cli.deploy.mit import decode_command, decode_reply, encode_reply, is_special


@dataclass(frozen=True)
class WireFrame:
    t: float  # clock time it was seen
    arbitration_id: int
    data: bytes
    is_extended_id: bool = False


@dataclass
class _Cue:
    round: int  # act when this many rounds have been seen
    frames: list  # can.Message
    delay: float  # s after the round's first frame
    every_round: bool  # repeat on every later round too
    count: int = 0  # times it fired


class FaultInjector:
    """A bus node that sniffs and, on cue, sends frames of its own."""

    def __init__(self, robot, clock, channel: str = "can0"):
        self.robot = robot
        self.clock = clock
        self.firmware = motor_firmware(robot)
        self.motors = motor_specs(robot, self.firmware)
        self.bus = can.Bus(interface="virtual", channel=channel)
        self.wire: list[WireFrame] = []
        self.rounds = 0  # frames seen addressed to the first motor: one per round
        self.last_reply: dict[int, bytes] = {}  # motor id byte -> its newest reply seen
        self._cues: list[_Cue] = []
        self._due: list[tuple[float, can.Message]] = []
        self._periodic: list[list] = []  # [next time, period, frames]

    # ------------------------------------------------------------ frames to send
    def reply(self, joint: int, q: float = 0.0, qd: float = 0.0, tau: float = 0.0,
              temperature_c: float = 30.0, error: int = 0, motor_id: int | None = None):
        """A reply frame as motor ``joint`` would send it (joint-space values)."""
        m = self.motors[joint]
        d = m.direction
        data = encode_reply(m.can_id if motor_id is None else motor_id,
                            d * q + m.zero_offset, d * qd, d * tau, temperature_c, error,
                            m.ranges)
        return can.Message(arbitration_id=self.firmware.reply_arbitration_id, data=data,
                           is_extended_id=False)

    def echo(self, joint: int, **changes):
        """A frame made when the cue fires: motor ``joint``'s newest reply seen on the
        wire, with ``changes`` (q, qd, tau, temperature_c, error; joint space)."""
        m = self.motors[joint]

        def make():
            old = decode_reply(self.last_reply[m.can_id], m.ranges)
            d = m.direction
            fields = {"q": d * old.position - m.zero_offset * d, "qd": d * old.velocity,
                      "tau": d * old.torque, "temperature_c": old.temperature_c,
                      "error": old.error}
            return self.reply(joint, **{**fields, **changes})

        return make

    def frame(self, arbitration_id: int, data: bytes, extended: bool = False):
        return can.Message(arbitration_id=arbitration_id, data=data, is_extended_id=extended)

    def at_round(self, n: int, *frames, delay: float = 0.00005, every_round: bool = False):
        """Send ``frames`` (messages, or callables making one) ``delay`` s after the n-th
        round's first frame (before the motors' 0.1 ms replies by default), and on every
        later round if asked."""
        self._cues.append(_Cue(n, list(frames), delay, every_round))
        return self

    def every(self, period: float, *frames, start: float = 0.0):
        """Send ``frames`` every ``period`` s of the clock from ``start`` on, whatever the
        bus does (another controller's command cycle)."""
        self._periodic.append([start, period, list(frames)])
        return self

    # ------------------------------------------------------------------ device
    def poll(self, now: float) -> None:
        first_id = self.motors[0].can_id
        while (msg := self.bus.recv(timeout=0.0)) is not None:
            data = bytes(msg.data)
            self.wire.append(WireFrame(now, msg.arbitration_id, data, msg.is_extended_id))
            if (msg.arbitration_id == self.firmware.reply_arbitration_id
                    and len(data) == self.firmware.reply_length):
                self.last_reply[data[self.firmware.reply_id_byte]] = data
            if msg.arbitration_id == first_id and not msg.is_extended_id:
                self.rounds += 1
                for cue in self._cues:
                    if self.rounds == cue.round or (cue.every_round and self.rounds > cue.round):
                        cue.count += 1
                        self._due.extend((now + cue.delay, f) for f in cue.frames)
                self._due.sort(key=lambda d: d[0])
        for job in self._periodic:
            while job[0] <= now:
                self._due.extend((job[0], f) for f in job[2])
                job[0] += job[1]
        self._due.sort(key=lambda d: d[0])
        while self._due and self._due[0][0] <= now:
            _, msg = self._due.pop(0)
            self.bus.send(msg() if callable(msg) else msg)

    def next_event(self) -> float:
        due = self._due[0][0] if self._due else math.inf
        return min([due, *(job[0] for job in self._periodic)])

    def start(self) -> FaultInjector:
        self.clock.attach(self)
        return self

    def stop(self) -> None:
        self.clock.detach(self)
        self.bus.shutdown()

    # -------------------------------------------------------------- the record
    def sent_to(self, joint: int, since: float = -math.inf) -> list[tuple[float, str, object]]:
        """What the controller sent motor ``joint`` since ``since``: (t, kind, command),
        kind "enable" | "disable" | "set_zero" | "command" (command decoded, motor space)."""
        m = self.motors[joint]
        out = []
        for f in self.wire:
            if f.t < since or f.arbitration_id != m.can_id or len(f.data) != 8:
                continue
            special = is_special(f.data)
            if special is not None:
                out.append((f.t, special, None))
            else:
                out.append((f.t, "command", decode_command(f.data, m.ranges)))
        return out
