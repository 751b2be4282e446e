"""The CubeMars MIT-mode codec: byte layouts, quantization, clipping, NaN rejection."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from brachia_cli.deploy.mit import (
    DISABLE,
    ENABLE,
    MIT_RANGES,
    SET_ZERO,
    MitRanges,
    decode_command,
    decode_reply,
    encode_command,
    encode_reply,
    float_to_uint,
    is_special,
    step,
    uint_to_float,
)

AK70 = MIT_RANGES["AK70-10"]
AK10 = MIT_RANGES["AK10-9"]
BOTH_MODELS = pytest.mark.parametrize("ranges", [AK70, AK10], ids=["AK70-10", "AK10-9"])
models = st.sampled_from([AK70, AK10])
unit = st.floats(0.0, 1.0)  # a fraction of a field's range
finite = st.floats(allow_nan=False, allow_infinity=False)


def field_ranges(ranges: MitRanges) -> dict[str, tuple[float, float, int]]:
    """Command field -> (lo, hi, bits)."""
    return {
        "p": (-ranges.p_max, ranges.p_max, 16),
        "v": (-ranges.v_max, ranges.v_max, 12),
        "kp": (0.0, ranges.kp_max, 12),
        "kd": (0.0, ranges.kd_max, 12),
        "t_ff": (-ranges.t_max, ranges.t_max, 12),
    }


def command_values(ranges: MitRanges, fractions: list[float]) -> dict[str, float]:
    return {
        name: lo + f * (hi - lo)
        for (name, (lo, hi, _)), f in zip(field_ranges(ranges).items(), fractions, strict=True)
    }


def as_tuple(command) -> tuple[float, ...]:
    return (command.position, command.velocity, command.kp, command.kd, command.torque_ff)


# --- catalogue ranges -----------------------------------------------------------------------


def test_catalogue_ranges_match_the_spec():
    for ranges in (AK70, AK10):
        assert (ranges.p_max, ranges.v_max, ranges.kp_max, ranges.kd_max) == (12.5, 50, 500, 5)
    assert AK70.t_max == 25.0
    assert AK10.t_max == 65.0


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_ranges_reject_non_positive_or_non_finite_maxima(bad):
    with pytest.raises(ValueError, match="t_max"):
        MitRanges(t_max=bad)


# --- quantization ---------------------------------------------------------------------------


def test_step_is_span_over_code_count():
    assert step(-12.5, 12.5, 16) == 25.0 / 65535
    assert step(0.0, 500.0, 12) == 500.0 / 4095


def test_float_to_uint_ends_and_midscale():
    assert float_to_uint(-12.5, -12.5, 12.5, 16) == 0
    assert float_to_uint(12.5, -12.5, 12.5, 16) == 0xFFFF
    assert float_to_uint(0.0, -12.5, 12.5, 16) == 0x7FFF  # 32767.5 truncates
    assert float_to_uint(0.0, -50.0, 50.0, 12) == 0x7FF
    assert uint_to_float(0xFFF, 0.0, 5.0, 12) == 5.0
    assert uint_to_float(0, -65.0, 65.0, 12) == -65.0


@given(finite, finite)
def test_float_to_uint_is_monotonic(a, b):
    lo, hi = sorted((a, b))
    assert float_to_uint(lo, -25.0, 25.0, 12) <= float_to_uint(hi, -25.0, 25.0, 12)


@given(st.integers(0, 0xFFFF))
def test_every_code_survives_decode_then_encode(code):
    assert float_to_uint(uint_to_float(code, -12.5, 12.5, 16), -12.5, 12.5, 16) == code


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_float_to_uint_rejects_non_finite(bad):
    with pytest.raises(ValueError):
        float_to_uint(bad, -12.5, 12.5, 16)


def test_uint_to_float_rejects_codes_that_do_not_fit():
    with pytest.raises(ValueError, match="12 bits"):
        uint_to_float(0x1000, 0.0, 5.0, 12)


# --- special frames -------------------------------------------------------------------------


def test_special_frames_exact_bytes():
    assert ENABLE == bytes.fromhex("FF FF FF FF FF FF FF FC")
    assert DISABLE == bytes.fromhex("FF FF FF FF FF FF FF FD")
    assert SET_ZERO == bytes.fromhex("FF FF FF FF FF FF FF FE")
    assert is_special(ENABLE) == "enable"
    assert is_special(bytearray(DISABLE)) == "disable"
    assert is_special(SET_ZERO) == "set_zero"
    assert is_special(bytes.fromhex("FF FF FF FF FF FF FF FF")) is None
    assert is_special(ENABLE[:7]) is None


@pytest.mark.parametrize("frame", [ENABLE, DISABLE, SET_ZERO])
def test_special_frame_is_not_decoded_as_command(frame):
    with pytest.raises(ValueError, match=is_special(frame)):
        decode_command(frame, AK70)


@BOTH_MODELS
@pytest.mark.parametrize("t_code", [0xFFC, 0xFFD, 0xFFE])
def test_saturated_command_never_spells_a_special_frame(ranges, t_code):
    # All fields at max with t at these codes would be the special frames' bit pattern.
    t_ff = uint_to_float(t_code, -ranges.t_max, ranges.t_max, 12)
    frame = encode_command(100.0, 100.0, 1e4, 100.0, t_ff, ranges)
    assert is_special(frame) is None
    assert frame == bytes([0xFF] * 6 + [0xEF, t_code & 0xFF])  # kd one step below max
    assert decode_command(frame, ranges).torque_ff == t_ff


# --- command frames by hand -----------------------------------------------------------------


@BOTH_MODELS
def test_zero_command_is_midscale(ranges):
    # p 0x7FFF | v 0x7FF | kp 0x000 | kd 0x000 | t 0x7FF
    assert encode_command(0, 0, 0, 0, 0, ranges) == bytes.fromhex("7F FF 7F F0 00 00 07 FF")


@BOTH_MODELS
def test_range_ends_are_all_ones_and_all_zeros(ranges):
    top = encode_command(12.5, 50.0, 500.0, 5.0, ranges.t_max, ranges)
    assert top == bytes.fromhex("FF FF FF FF FF FF FF FF")
    bottom = encode_command(-12.5, -50.0, 0.0, 0.0, -ranges.t_max, ranges)
    assert bottom == bytes.fromhex("00 00 00 00 00 00 00 00")


@BOTH_MODELS
def test_position_extremes(ranges):
    assert encode_command(12.5, 0, 0, 0, 0, ranges)[:2] == b"\xff\xff"
    assert encode_command(-12.5, 0, 0, 0, 0, ranges)[:2] == b"\x00\x00"


def test_mixed_command_ak70_by_hand():
    # p  1.0:  13.5/25  * 65535 = 35388.9 -> 35388 = 0x8A3C
    # v -10:   40/100   * 4095  = 1638    -> 0x666
    # kp 100:  100/500  * 4095  = 819     -> 0x333
    # kd 3:    3/5      * 4095  = 2457    -> 0x999
    # t  5:    30/50    * 4095  = 2457    -> 0x999
    frame = encode_command(1.0, -10.0, 100.0, 3.0, 5.0, AK70)
    assert frame == bytes.fromhex("8A 3C 66 63 33 99 99 99")


def test_torque_ak10_by_hand():
    # t 13: 78/130 * 4095 = 2457 -> 0x999; t -65 -> 0x000; kd 0.5: 409.5 -> 409 = 0x199
    assert encode_command(0, 0, 0, 0.5, 13.0, AK10)[5:] == bytes.fromhex("19 99 99")
    assert encode_command(0, 0, 0, 0.5, -65.0, AK10)[5:] == bytes.fromhex("19 90 00")
    # the same torque on the AK70-10's narrower range saturates
    assert encode_command(0, 0, 0, 0, 65.0, AK70)[6:] == bytes.fromhex("0F FF")


@given(
    models,
    st.integers(0, 0xFFFF),
    st.integers(0, 0xFFF),
    st.integers(0, 0xFFF),
    st.integers(0, 0xFFF),
    st.integers(0, 0xFFF),
)
def test_command_layout_is_p16_v12_kp12_kd12_t12_msb_first(ranges, p, v, kp, kd, t):
    frame = (p << 48 | v << 36 | kp << 24 | kd << 12 | t).to_bytes(8, "big")
    if is_special(frame):
        return
    command = decode_command(frame, ranges)
    lims = field_ranges(ranges)
    codes = dict(zip(lims, (p, v, kp, kd, t), strict=True))
    expected = tuple(uint_to_float(codes[name], *lims[name]) for name in lims)
    assert as_tuple(command) == expected
    assert encode_command(*as_tuple(command), ranges) == frame


# --- command properties ---------------------------------------------------------------------


@given(models, st.lists(unit, min_size=5, max_size=5))
def test_command_round_trip_within_one_step(ranges, fractions):
    values = command_values(ranges, fractions)
    decoded = decode_command(encode_command(**values, ranges=ranges), ranges)
    for (name, (lo, hi, bits)), got in zip(
        field_ranges(ranges).items(), as_tuple(decoded), strict=True
    ):
        assert abs(got - values[name]) <= step(lo, hi, bits), name


@given(models, st.lists(st.floats(1.0, 1e6), min_size=5, max_size=5), st.booleans())
def test_values_beyond_the_range_decode_to_the_range_end(ranges, factors, above):
    # kp and kd below 0 clip to 0; the symmetric fields clip to -max.
    lims = field_ranges(ranges)
    values = {
        name: (hi * f if above else (-hi * f if lo < 0 else -f))
        for (name, (lo, hi, _)), f in zip(lims.items(), factors, strict=True)
    }
    decoded = decode_command(encode_command(**values, ranges=ranges), ranges)
    assert as_tuple(decoded) == tuple(hi if above else lo for lo, hi, _ in lims.values())


@given(models, st.lists(finite, min_size=5, max_size=5))
def test_encode_decode_is_idempotent(ranges, raw):
    values = dict(zip(field_ranges(ranges), raw, strict=True))
    frame = encode_command(**values, ranges=ranges)
    once = decode_command(frame, ranges)
    assert encode_command(*as_tuple(once), ranges) == frame
    assert decode_command(encode_command(*as_tuple(once), ranges), ranges) == once


@pytest.mark.parametrize("field", ["p", "v", "kp", "kd", "t_ff"])
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_nan_or_inf_command_is_rejected(field, bad):
    values = {"p": 0.0, "v": 0.0, "kp": 10.0, "kd": 1.0, "t_ff": 0.0, field: bad}
    with pytest.raises(ValueError, match=field):
        encode_command(**values, ranges=AK70)


def test_command_of_wrong_length_is_rejected():
    with pytest.raises(ValueError, match="8 bytes, got 7"):
        decode_command(bytes(7), AK70)


# --- reply frames ---------------------------------------------------------------------------


def test_reply_by_hand():
    # id 3 | p 0x7FFF | v 0x7FF | t 0x7FF | 30 degC + 40 = 0x46 | error 0
    frame = encode_reply(3, 0.0, 0.0, 0.0, 30.0, 0, AK70)
    assert frame == bytes.fromhex("03 7F FF 7F F7 FF 46 00")
    reply = decode_reply(bytes.fromhex("01 FF FF 00 0F FF 28 07"), AK10)
    assert (reply.motor_id, reply.position, reply.velocity, reply.torque) == (1, 12.5, -50, 65)
    assert (reply.temperature_c, reply.error) == (0, 7)


@given(
    st.integers(0, 0xFF),
    st.integers(0, 0xFFFF),
    st.integers(0, 0xFFF),
    st.integers(0, 0xFFF),
    st.integers(0, 0xFF),
    st.integers(0, 0xFF),
)
def test_reply_layout_is_id_p16_v12_t12_temperature_error(motor_id, p, v, t, temp, error):
    frame = (motor_id << 56 | p << 40 | v << 28 | t << 16 | temp << 8 | error).to_bytes(8, "big")
    reply = decode_reply(bytearray(frame), AK70)
    assert reply.motor_id == motor_id
    assert reply.position == uint_to_float(p, -12.5, 12.5, 16)
    assert reply.velocity == uint_to_float(v, -50.0, 50.0, 12)
    assert reply.torque == uint_to_float(t, -25.0, 25.0, 12)
    assert reply.temperature_c == temp - 40
    assert reply.error == error
    again = encode_reply(
        reply.motor_id,
        reply.position,
        reply.velocity,
        reply.torque,
        reply.temperature_c,
        reply.error,
        AK70,
    )
    assert again == frame


@given(
    models,
    st.integers(0, 0xFF),
    st.lists(unit, min_size=3, max_size=3),
    st.integers(-40, 215),
    st.integers(0, 0xFF),
)
def test_reply_round_trip_within_one_step(ranges, motor_id, fractions, temperature, error):
    lims = [
        (-ranges.p_max, ranges.p_max, 16),
        (-ranges.v_max, ranges.v_max, 12),
        (-ranges.t_max, ranges.t_max, 12),
    ]
    p, v, t = (lo + f * (hi - lo) for (lo, hi, _), f in zip(lims, fractions, strict=True))
    reply = decode_reply(encode_reply(motor_id, p, v, t, temperature, error, ranges), ranges)
    assert (reply.motor_id, reply.temperature_c, reply.error) == (motor_id, temperature, error)
    for sent, got, (lo, hi, bits) in zip(
        (p, v, t), (reply.position, reply.velocity, reply.torque), lims, strict=True
    ):
        assert abs(got - sent) <= step(lo, hi, bits)


def test_reply_temperature_rounds_and_clips_to_the_byte():
    assert decode_reply(encode_reply(1, 0, 0, 0, 36.6, 0, AK70), AK70).temperature_c == 37
    assert decode_reply(encode_reply(1, 0, 0, 0, 900.0, 0, AK70), AK70).temperature_c == 215
    assert decode_reply(encode_reply(1, 0, 0, 0, -90.0, 0, AK70), AK70).temperature_c == -40
    plain = MitRanges(t_max=25.0, temperature_offset_c=0)
    assert encode_reply(1, 0, 0, 0, 45.0, 0, plain)[6] == 45


@pytest.mark.parametrize("length", [0, 6, 7, 9])
def test_reply_of_wrong_length_is_rejected(length):
    with pytest.raises(ValueError, match=f"reply frame must be 8 bytes, got {length}"):
        decode_reply(bytes(length), AK70)


def test_reply_rejects_nan_and_out_of_byte_fields():
    with pytest.raises(ValueError):
        encode_reply(1, math.nan, 0, 0, 30, 0, AK70)
    with pytest.raises(ValueError, match="temperature"):
        encode_reply(1, 0, 0, 0, math.nan, 0, AK70)
    with pytest.raises(ValueError, match="motor id"):
        encode_reply(256, 0, 0, 0, 30, 0, AK70)
    with pytest.raises(ValueError, match="error code"):
        encode_reply(1, 0, 0, 0, 30, -1, AK70)
