"""The motors as data: each joint's CubeMars motor and the firmware it runs.

Everything that differs between motors or firmware versions comes from the robot files
(``robots/<robot>/robot.yaml``), nothing is restated here: per joint its CAN id, port,
direction, zero offset and model (``joints``); per model its MIT ranges (``actuators``);
per firmware version (``motor_firmware``) the reply layout, the temperature byte's offset,
the error codes and range overrides. The motor bus, the HIL and the pre-flight check all
read the same :class:`MotorSpec` list.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from brachia_cli.deploy.mit import FRAME_LENGTH, MitRanges
from brachia_cli.errors import BrachiaError

# What a robot file without a ``motor_firmware`` section means: AK-series MIT firmware.
DEFAULT_FIRMWARE = {
    "firmware": "cubemars-mit",
    "versions": {"cubemars-mit": {"temperature_offset_c": 40,
                                  "reply": {"arbitration_id": 0, "length": 8, "id_byte": 0},
                                  "error_codes": {}, "ranges": {}}},
}


@dataclass(frozen=True)
class MotorFirmware:
    """One firmware version's wire details."""

    version: str
    temperature_offset_c: int  # the reply's temperature byte is degC + this
    reply_arbitration_id: int  # every reply frame has this (standard, 11-bit) id
    reply_length: int  # bytes
    reply_id_byte: int  # which data byte holds the replying motor's id
    error_codes: dict = field(default_factory=dict)  # code -> meaning
    ranges: dict = field(default_factory=dict)  # actuator -> MIT range overrides

    def error_name(self, code: int) -> str:
        return self.error_codes.get(int(code), "unknown code")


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


def motor_firmware(robot) -> MotorFirmware:
    """The firmware version the robot file names, with its details checked."""
    where = f"robot {robot.name}: motor_firmware"
    meta = robot.motor_firmware or DEFAULT_FIRMWARE
    version = meta.get("firmware")
    versions = meta.get("versions") or {}
    if version not in versions:
        raise BrachiaError(f"{where}: firmware {version!r} is not one of the versions listed "
                           f"({', '.join(versions) or 'none'})")
    entry = versions[version]
    reply = entry.get("reply") or {}
    try:
        fw = MotorFirmware(
            version=str(version),
            temperature_offset_c=int(entry["temperature_offset_c"]),
            reply_arbitration_id=int(reply["arbitration_id"]),
            reply_length=int(reply["length"]),
            reply_id_byte=int(reply.get("id_byte", 0)),
            error_codes={int(k): str(v) for k, v in (entry.get("error_codes") or {}).items()},
            ranges=dict(entry.get("ranges") or {}),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise BrachiaError(f"{where}.versions.{version}: missing or bad field ({exc})") from exc
    if not 0 <= fw.temperature_offset_c <= 255:
        raise BrachiaError(f"{where}.versions.{version}.temperature_offset_c must be 0..255, "
                           f"got {fw.temperature_offset_c}")
    if fw.reply_length != FRAME_LENGTH or fw.reply_id_byte != 0:
        # the codec decodes the 8-byte layout id | p16 | v12 | t12 | temp | error only
        raise BrachiaError(f"{where}.versions.{version}.reply: the codec reads 8-byte replies "
                           f"with the id in byte 0, got length {fw.reply_length}, id byte "
                           f"{fw.reply_id_byte}")
    if not 0 <= fw.reply_arbitration_id <= 0x7FF:
        raise BrachiaError(f"{where}.versions.{version}.reply.arbitration_id must be a "
                           f"standard 11-bit id, got {fw.reply_arbitration_id}")
    return fw


def motor_specs(robot, firmware: MotorFirmware | None = None) -> list[MotorSpec]:
    fw = firmware or motor_firmware(robot)
    specs = []
    for i, j in enumerate(robot.joints):
        mit = {**j.actuator.mit, **(fw.ranges.get(j.actuator.name) or {})}
        try:
            ranges = MitRanges(p_max=mit["p_max"], v_max=mit["v_max"], kp_max=mit["kp_max"],
                               kd_max=mit["kd_max"], t_max=mit["t_max"],
                               temperature_offset_c=fw.temperature_offset_c)
        except (KeyError, ValueError) as exc:
            raise BrachiaError(f"robot {robot.name}: actuator {j.actuator.name} MIT ranges "
                               f"({fw.version}): {exc}") from exc
        specs.append(MotorSpec(j.name, i, j.can_id, j.port, j.direction, j.zero_offset,
                               j.actuator.name, ranges))
    return specs
