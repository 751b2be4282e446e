"""CubeMars MIT-mode CAN codec (AK70-10, AK10-9): special frames, commands, replies.

Pure byte packing, no bus access: the deploy loop and the hardware-in-the-loop motor
emulator both use it, so the two ends of the virtual bus speak exactly the same protocol.

Every float travels as an unsigned integer by linear quantization over a fixed range
(``float_to_uint``): clip to ``[lo, hi]``, then ``(x - lo) / (hi - lo) * (2**bits - 1)``
truncated toward zero, as the motor firmware does. Because ``2**bits - 1`` is odd, zero is
not a code: a symmetric field's midscale code (``0x7FFF``, ``0x7FF``) decodes half a step
below zero. NaN and infinity raise ValueError: they are never a real quantity, only a bug
upstream, and must never reach a motor.

Command frame, 8 bytes, most significant bits first (p 16 | v 12 | kp 12 | kd 12 | t 12)::

    b0 = p >> 8                       b4 = kp & 0xFF
    b1 = p & 0xFF                     b5 = kd >> 4
    b2 = v >> 4                       b6 = (kd & 0xF) << 4 | t >> 8
    b3 = (v & 0xF) << 4 | kp >> 8     b7 = t & 0xFF

Reply frame, 8 bytes (id | p 16 | v 12 | t 12 | temperature 8 | error 8)::

    b0 = motor id                     b4 = (v & 0xF) << 4 | t >> 8
    b1 = p >> 8                       b5 = t & 0xFF
    b2 = p & 0xFF                     b6 = temperature_c + temperature_offset_c
    b3 = v >> 4                       b7 = error code (0 = no fault)

The reply's 12-bit field is read as the motor's torque over ``[-t_max, t_max]``. CubeMars'
manual calls it "current" and does not state its scale; check it on a real motor (a known
load) before trusting torque readings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

P_BITS = 16
V_BITS = 12
KP_BITS = 12
KD_BITS = 12
T_BITS = 12

FRAME_LENGTH = 8  # bytes, commands, special frames and replies alike

# Special frames: seven 0xFF then the mode byte.
ENABLE = bytes([0xFF] * 7 + [0xFC])  # enter motor (MIT) mode
DISABLE = bytes([0xFF] * 7 + [0xFD])  # exit motor mode: the motor goes limp
SET_ZERO = bytes([0xFF] * 7 + [0xFE])  # current position becomes zero
_SPECIAL_NAMES = {ENABLE: "enable", DISABLE: "disable", SET_ZERO: "set_zero"}

# Truncation after float round-off could turn an exact code u into u - 1; a millionth of a
# step is far below any physical meaning and keeps encode(decode(code)) == code.
_CODE_TOLERANCE = 1e-6


@dataclass(frozen=True, kw_only=True)
class MitRanges:
    """The ranges a motor's firmware maps its MIT fields onto.

    p, v and t are symmetric (``[-max, max]``); kp and kd start at 0. They must match the
    motor's firmware exactly, otherwise every value is scaled wrong: the robot files give
    them per joint, ``MIT_RANGES`` holds only the catalogue defaults.

    ``temperature_offset_c``: the reply's temperature byte is ``degC + offset``, so with the
    default 40 a byte covers -40..215 degC. Set 0 for firmware that sends plain degC.
    """

    p_max: float = 12.5  # rad
    v_max: float = 50.0  # rad/s
    kp_max: float = 500.0  # N·m/rad
    kd_max: float = 5.0  # N·m·s/rad
    t_max: float  # N·m
    temperature_offset_c: int = 40

    def __post_init__(self) -> None:
        for name in ("p_max", "v_max", "kp_max", "kd_max", "t_max"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"MitRanges.{name} must be a positive finite number, got {value}")
        if not 0 <= self.temperature_offset_c <= 255:
            raise ValueError(
                f"MitRanges.temperature_offset_c must be in 0..255, got {self.temperature_offset_c}"
            )

    @property
    def temperature_range_c(self) -> tuple[int, int]:
        """The temperatures one reply byte can carry, in degC."""
        return -self.temperature_offset_c, 255 - self.temperature_offset_c


MIT_RANGES = {
    "AK70-10": MitRanges(t_max=25.0),
    "AK10-9": MitRanges(t_max=65.0),
}


@dataclass(frozen=True)
class MitCommand:
    """One decoded command frame: the motor applies
    ``torque = kp * (position - q) + kd * (velocity - qd) + torque_ff``."""

    position: float  # rad
    velocity: float  # rad/s
    kp: float  # N·m/rad
    kd: float  # N·m·s/rad
    torque_ff: float  # N·m


@dataclass(frozen=True)
class MitReply:
    """One decoded reply frame: the motor's state."""

    motor_id: int
    position: float  # rad
    velocity: float  # rad/s
    torque: float  # N·m
    temperature_c: int  # degC
    error: int  # 0 = no fault


def step(lo: float, hi: float, bits: int) -> float:
    """The quantization step: the value between two neighbouring codes."""
    _check_span(lo, hi, bits)
    return (hi - lo) / ((1 << bits) - 1)


def float_to_uint(x: float, lo: float, hi: float, bits: int) -> int:
    """Quantize ``x`` to a ``bits``-bit code; out-of-range values clip, NaN and inf raise."""
    _check_span(lo, hi, bits)
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"{x} cannot be quantized: a non-finite value must never reach a motor")
    top = (1 << bits) - 1
    x = min(max(x, lo), hi)
    code = math.floor((x - lo) / (hi - lo) * top + _CODE_TOLERANCE)
    return min(max(code, 0), top)


def uint_to_float(u: int, lo: float, hi: float, bits: int) -> float:
    """The value a ``bits``-bit code stands for."""
    _check_span(lo, hi, bits)
    top = (1 << bits) - 1
    if not 0 <= u <= top:
        raise ValueError(f"code {u} does not fit in {bits} bits")
    return lo + u * (hi - lo) / top


def is_special(data: bytes | bytearray) -> str | None:
    """``"enable"``, ``"disable"`` or ``"set_zero"`` for a special frame, else None."""
    return _SPECIAL_NAMES.get(bytes(data))


def encode_command(
    p: float, v: float, kp: float, kd: float, t_ff: float, ranges: MitRanges
) -> bytes:
    """Pack one MIT command. Values beyond the ranges clip to the range end (never wrap);
    NaN or infinity in any field raises ValueError naming the field."""
    fields = {"p": p, "v": v, "kp": kp, "kd": kd, "t_ff": t_ff}
    for name, value in fields.items():
        if not math.isfinite(float(value)):
            raise ValueError(f"MIT command field {name} is {value}; it must never reach a motor")
    p_code = float_to_uint(p, -ranges.p_max, ranges.p_max, P_BITS)
    v_code = float_to_uint(v, -ranges.v_max, ranges.v_max, V_BITS)
    kp_code = float_to_uint(kp, 0.0, ranges.kp_max, KP_BITS)
    kd_code = float_to_uint(kd, 0.0, ranges.kd_max, KD_BITS)
    t_code = float_to_uint(t_ff, -ranges.t_max, ranges.t_max, T_BITS)
    frame = _pack_command(p_code, v_code, kp_code, kd_code, t_code)
    if frame in _SPECIAL_NAMES:
        # All fields at their maximum with t in 0xFFC..0xFFE spell a special frame: the
        # motor would re-zero or switch mode. One kd step less (1e-3 N·m·s/rad) avoids it.
        frame = _pack_command(p_code, v_code, kp_code, kd_code - 1, t_code)
    return frame


def decode_command(data: bytes | bytearray, ranges: MitRanges) -> MitCommand:
    """Unpack one MIT command frame (the motor's side, for the emulator)."""
    data = _check_length(data, "command")
    special = is_special(data)
    if special is not None:
        raise ValueError(f"frame {data.hex(' ')} is the special frame {special!r}, not a command")
    p_code = data[0] << 8 | data[1]
    v_code = data[2] << 4 | data[3] >> 4
    kp_code = (data[3] & 0xF) << 8 | data[4]
    kd_code = data[5] << 4 | data[6] >> 4
    t_code = (data[6] & 0xF) << 8 | data[7]
    return MitCommand(
        position=uint_to_float(p_code, -ranges.p_max, ranges.p_max, P_BITS),
        velocity=uint_to_float(v_code, -ranges.v_max, ranges.v_max, V_BITS),
        kp=uint_to_float(kp_code, 0.0, ranges.kp_max, KP_BITS),
        kd=uint_to_float(kd_code, 0.0, ranges.kd_max, KD_BITS),
        torque_ff=uint_to_float(t_code, -ranges.t_max, ranges.t_max, T_BITS),
    )


def encode_reply(
    motor_id: int,
    p: float,
    v: float,
    t: float,
    temperature_c: float,
    error: int,
    ranges: MitRanges,
) -> bytes:
    """Pack one reply frame (the motor's side, for the emulator).

    p, v, t clip to the ranges, the temperature rounds to whole degC and clips to what the
    byte can carry; NaN or infinity raises.
    """
    if not 0 <= motor_id <= 0xFF:
        raise ValueError(f"motor id {motor_id} does not fit in one byte")
    if not 0 <= error <= 0xFF:
        raise ValueError(f"error code {error} does not fit in one byte")
    temperature_c = float(temperature_c)
    if not math.isfinite(temperature_c):
        raise ValueError(f"reply temperature is {temperature_c}")
    p_code = float_to_uint(p, -ranges.p_max, ranges.p_max, P_BITS)
    v_code = float_to_uint(v, -ranges.v_max, ranges.v_max, V_BITS)
    t_code = float_to_uint(t, -ranges.t_max, ranges.t_max, T_BITS)
    low, high = ranges.temperature_range_c
    temperature_byte = round(min(max(temperature_c, low), high)) + ranges.temperature_offset_c
    return bytes(
        [
            motor_id,
            p_code >> 8,
            p_code & 0xFF,
            v_code >> 4,
            (v_code & 0xF) << 4 | t_code >> 8,
            t_code & 0xFF,
            temperature_byte,
            error,
        ]
    )


def decode_reply(data: bytes | bytearray, ranges: MitRanges) -> MitReply:
    """Unpack one reply frame from a motor."""
    data = _check_length(data, "reply")
    p_code = data[1] << 8 | data[2]
    v_code = data[3] << 4 | data[4] >> 4
    t_code = (data[4] & 0xF) << 8 | data[5]
    return MitReply(
        motor_id=data[0],
        position=uint_to_float(p_code, -ranges.p_max, ranges.p_max, P_BITS),
        velocity=uint_to_float(v_code, -ranges.v_max, ranges.v_max, V_BITS),
        torque=uint_to_float(t_code, -ranges.t_max, ranges.t_max, T_BITS),
        temperature_c=data[6] - ranges.temperature_offset_c,
        error=data[7],
    )


def _pack_command(p: int, v: int, kp: int, kd: int, t: int) -> bytes:
    return bytes(
        [
            p >> 8,
            p & 0xFF,
            v >> 4,
            (v & 0xF) << 4 | kp >> 8,
            kp & 0xFF,
            kd >> 4,
            (kd & 0xF) << 4 | t >> 8,
            t & 0xFF,
        ]
    )


def _check_length(data: bytes | bytearray, what: str) -> bytes:
    data = bytes(data)
    if len(data) != FRAME_LENGTH:
        raise ValueError(
            f"MIT {what} frame must be {FRAME_LENGTH} bytes, got {len(data)}: {data.hex(' ')!r}"
        )
    return data


def _check_span(lo: float, hi: float, bits: int) -> None:
    if not lo < hi:
        raise ValueError(f"quantization range needs lo < hi, got [{lo}, {hi}]")
    if not 1 <= bits <= 32:
        raise ValueError(f"quantization needs 1..32 bits, got {bits}")
