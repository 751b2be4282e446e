"""Faults from outside: a separate node on the virtual CAN bus (deploy/inject.py) sends
each fault of issue #11 onto the wire while the deploy loop runs against the HIL in
lock-step. Each test asserts the rule, the command sequence on the wire (damping, zero
command, disable), the exit code and the log."""

import json
import os
import subprocess
import sys
import textwrap
from dataclasses import replace

import pytest
from test_deploy import FAST, assert_safe_stop, cycles, deploy, events

from brachia_cli.deploy.mit import MitRanges, decode_reply, encode_reply
from brachia_cli.deploy.safety import EXIT_OK, EXIT_SAFETY_STOP

ELBOW, WRIST = 3, 4  # l_elbow_pitch (AK10-9, CAN id 4), l_wrist_pitch (AK70-10, id 5)
POLICY_ROUND = 5 + 80  # rounds: clear, enable, zero, 0.3 s soft start (60), 20 of policy


def wire_sequence(injector, joint):
    """What the controller sent the motor, as runs of frame kinds."""
    runs = []
    for _, kind, cmd in injector.sent_to(joint):
        if kind == "command":
            if cmd.kp == 0 and cmd.kd == pytest.approx(FAST.damping_kd, abs=0.01):
                kind = "damp"
            elif cmd.kp == 0 and cmd.kd == 0:
                kind = "zero"
        if not runs or runs[-1] != kind:
            runs.append(kind)
    return runs


def assert_stopped_on_the_wire(injector):
    """Every motor: commands, then damping, then a zero command, then DISABLE, last."""
    for joint in range(10):
        seq = wire_sequence(injector, joint)
        assert seq[:3] == ["zero", "enable", "zero"], seq  # clear command before ENABLE
        assert seq[-4:] == ["command", "damp", "zero", "disable"], seq


def run_with(robot, hil, injector, tmp_path, *frames, at=POLICY_ROUND, **cue):
    injector.at_round(at, *frames, **cue)
    return deploy(robot, hil, tmp_path)


def test_a_joint_far_outside_its_limits_stops(robot, hil, injector, tmp_path):
    code, loop, records = run_with(robot, hil, injector, tmp_path,
                                   injector.echo(ELBOW, q=10.0))
    assert_safe_stop(code, loop, records, hil, "position outside limits")
    assert "l_elbow_pitch (CAN id 4) at +10.00 rad" in loop.fault.detail
    assert_stopped_on_the_wire(injector)
    tripped = events(records, "safety")[0]["cycle"]
    assert next(r for r in cycles(records) if r["cycle"] == tripped)["q"][ELBOW] == \
        pytest.approx(10.0, abs=1e-3)  # the tripping cycle shows the reading


def test_an_impossible_jump_between_cycles_stops(robot, hil, injector, tmp_path):
    q = float(robot.default_pose[ELBOW])
    code, loop, records = run_with(robot, hil, injector, tmp_path,
                                   injector.echo(ELBOW, q=q + 0.6 if q < 0.5 else q - 0.6))
    assert_safe_stop(code, loop, records, hil, "position jump")
    assert "l_elbow_pitch (CAN id 4) moved" in loop.fault.detail
    assert_stopped_on_the_wire(injector)


def test_the_motor_error_byte_stops_naming_the_motor_and_code(robot, hil, injector, tmp_path):
    code, loop, records = run_with(robot, hil, injector, tmp_path,
                                   injector.echo(ELBOW, error=2))
    assert_safe_stop(code, loop, records, hil, "motor error")
    assert loop.fault.detail == "l_elbow_pitch (CAN id 4) reports error 2 (over-current)"
    assert_stopped_on_the_wire(injector)
    tripped = events(records, "safety")[0]["cycle"]
    assert next(r for r in cycles(records) if r["cycle"] == tripped)["error"][ELBOW] == 2


@pytest.mark.parametrize("delay", [0.00005, 0.002], ids=["in-window", "between-windows"])
@pytest.mark.parametrize("fault, rule", [("foreign-id", "wrong-id reply"),
                                         ("duplicate", "duplicate replies"),
                                         ("malformed", "malformed frames"),
                                         ("foreign-frame", "foreign frames")])
def test_bad_frames_that_persist_stop(robot, hil, injector, tmp_path, fault, rule, delay):
    if fault == "foreign-id":
        frame = injector.reply(ELBOW, q=float(robot.default_pose[ELBOW]), motor_id=0x33)
    elif fault == "duplicate":
        frame = injector.echo(ELBOW)
    elif fault == "malformed":
        frame = injector.frame(0, bytes([4, 0x80, 0x00]))  # a 3-byte "reply"
    else:
        frame = injector.frame(0x123, bytes(8))
    code, loop, records = run_with(robot, hil, injector, tmp_path, frame, delay=delay,
                                   every_round=True)
    assert_safe_stop(code, loop, records, hil, rule)
    assert_stopped_on_the_wire(injector)
    # the third bad frame trips it: each is counted in its cycle's record
    tripped = events(records, "safety")[0]["cycle"]
    kind = {"foreign-id": "wrong_id", "foreign-frame": "foreign"}.get(fault, fault)
    counted = [r["cycle"] for r in cycles(records)
               if r.get("frames", {}).get(kind) and r["stage"] == "policy"]
    assert counted[-1] == tripped and len(counted) == FAST.max_bad_frames


@pytest.mark.parametrize("fault", ["duplicate", "malformed", "foreign-id", "foreign-frame"])
def test_one_stray_frame_is_counted_and_logged_not_a_stop(robot, hil, injector, tmp_path,
                                                          fault):
    frame = {"duplicate": injector.echo(ELBOW),
             "malformed": injector.frame(4, bytes([1, 2, 3])),  # addressed to a motor
             "foreign-id": injector.reply(ELBOW, q=0.0, motor_id=0x33),
             "foreign-frame": injector.frame(0x123, bytes(8))}[fault]
    code, loop, records = run_with(robot, hil, injector, tmp_path, frame)
    assert code == EXIT_OK, loop.fault
    kind = {"foreign-id": "wrong_id", "foreign-frame": "foreign", "malformed": "foreign"}.get(
        fault, fault)
    assert sum(r.get("frames", {}).get(kind, 0) for r in cycles(records)) == 1
    assert loop.bus.stats.totals[kind] == 1
    if fault == "malformed":
        assert hil.malformed == 1  # the HIL's motor dropped it and kept answering


def test_a_saturated_torque_reading_on_an_ak70_10_joint_stops(robot, hil, injector, tmp_path):
    assert robot.joints[WRIST].actuator.name == "AK70-10"
    assert robot.torque_limit[WRIST] == 25.0  # == the reply's full scale
    code, loop, records = run_with(robot, hil, injector, tmp_path,
                                   injector.echo(WRIST, tau=30.0))  # clips to 25.0 on the wire
    assert_safe_stop(code, loop, records, hil, "torque limit")
    assert "l_wrist_pitch (CAN id 5) at 25.00 N m" in loop.fault.detail
    assert_stopped_on_the_wire(injector)


def test_a_saturated_reading_the_last_command_asked_for_is_the_motors_clip(robot):
    """A policy step turns the target round: the motor answers the new command with the
    torque it still makes for the last one (measured in HIL with the shipped policy). That
    is the clip of a command that asked for it; a saturated reading neither command asked
    for is still a fault."""
    import numpy as np

    from brachia_cli.deploy.bus import Reply
    from brachia_cli.deploy.hardware import motor_firmware, motor_specs
    from brachia_cli.deploy.loop import DeployConfig
    from brachia_cli.deploy.safety import ReplyCheck, SafetyFault

    firmware = motor_firmware(robot)
    check = ReplyCheck(robot, motor_specs(robot, firmware), firmware, DeployConfig())
    q = np.array(robot.default_pose, dtype=float)
    kp, kd = np.array(robot.kp, dtype=float), np.array(robot.kd, dtype=float)
    period = 0.005

    def saturated(stamp):
        return [Reply(i, q[i], 0.0, 25.0 if i == WRIST else 0.0, 30.0, 0, stamp, "reply")
                for i in range(10)]

    push = q.copy()
    push[WRIST] += 40.0 / kp[WRIST]  # asks 40 N m of the 25 N m wrist: clipped
    turned = q.copy()
    turned[WRIST] -= 2.0 / kp[WRIST]  # the next policy step asks -2 N m
    check.check(saturated(0.0), period, (push, kp, kd))
    check.check(saturated(period), period, (turned, kp, kd))  # the last command's clip
    with pytest.raises(SafetyFault) as fault:  # neither this command nor the last asked
        check.check(saturated(2 * period), period, (turned, kp, kd))
    assert fault.value.rule == "torque limit"
    assert "the command asked for -2.0, the one before -2.0" in fault.value.detail


def test_the_temperature_offset_comes_from_the_firmware_version(robot, hil, tmp_path):
    plain = MitRanges(t_max=25.0, temperature_offset_c=0)
    assert decode_reply(encode_reply(1, 0, 0, 0, 95, 0, plain), plain).temperature_c == 95
    # robot files naming plain-degC firmware while the motors add 40: pre-flight refuses
    fw = dict(robot.motor_firmware, firmware="cubemars-mit-plain-degc")
    code, loop, records = deploy(robot, hil, tmp_path,
                                 bus_robot=replace(robot, motor_firmware=fw))
    assert loop.fault.rule == "pre-flight: temperature implausible at start"
    assert "temperature offset (0)" in loop.fault.detail
    header = json.loads((tmp_path / "log.jsonl").read_text().splitlines()[0])
    assert header["firmware"]["version"] == "cubemars-mit-plain-degc"
    assert header["firmware"]["temperature_offset_c"] == 0


def test_an_unknown_firmware_version_is_a_setup_error(robot):
    from brachia_cli.deploy.hardware import motor_firmware
    from brachia_cli.errors import BrachiaError

    fw = dict(robot.motor_firmware, firmware="cubemars-v9")
    with pytest.raises(BrachiaError, match="firmware 'cubemars-v9' is not one of"):
        motor_firmware(replace(robot, motor_firmware=fw))


def test_a_sigkill_loses_at_most_the_cycle_in_flight(tmp_path):
    log = tmp_path / "log.jsonl"
    script = textwrap.dedent(f"""
        import os, signal
        from brachia_cli.robot.model import load_robot
        from brachia_cli.course.resolve import resolve_course
        from brachia_cli.deploy.hil import HilRobot
        from brachia_cli.deploy.bus import MotorBus
        from brachia_cli.deploy.imu import SimImu
        from brachia_cli.deploy.loop import DeployConfig, DeployLoop
        robot = load_robot()
        sim = HilRobot(robot, resolve_course("hw4")).start()
        bus = MotorBus(robot, ["can0"], interface="virtual", clock=sim.clock)
        imu = SimImu(sim); imu.open()
        def kill(loop):
            if loop.cycle == 123:
                os.kill(os.getpid(), signal.SIGKILL)
        DeployLoop(robot, None, bus, imu, DeployConfig(soft_start_s=0.3, duration_s=5.0),
                   log_path={str(log)!r}, hooks={{"before_cycle": kill}}).run()
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, cwd=os.getcwd())
    assert proc.returncode == -9, proc.stderr
    lines = log.read_text().splitlines()
    records = [json.loads(line) for line in lines]  # every line whole
    control = [r["cycle"] for r in records if r.get("stage") in ("soft start", "policy")]
    assert control == list(range(123))  # cycle 123 was in flight; none before it lost


def test_cli_wire_fault_stops_the_hil_run(tmp_path):
    from click.testing import CliRunner

    from brachia_cli.cli import cli

    log = tmp_path / "f.jsonl"
    r = CliRunner().invoke(cli, ["deploy", "--hil", "--yes", "--duration", "2", "--fault",
                                 "bad-position", "--log", str(log)])
    assert r.exit_code == EXIT_SAFETY_STOP, r.output
    assert "position outside limits" in r.output
    last = json.loads(log.read_text().splitlines()[-1])
    assert last["event"] == "stopped" and last["disable_confirmed"] is True
