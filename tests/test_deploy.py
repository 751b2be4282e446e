"""Deploy: the unchanged deploy path against the HIL simulator in lock-step simulated
time, every safety rule by injecting its fault, and the setup errors that must stop
before anything is enabled. Nothing here depends on the machine's speed: the HIL and the
loop share a SimClock, so a 5 ms cycle is 5 ms however busy the cores are."""

import json
import os
import signal
from dataclasses import replace

import can
import numpy as np
import pytest
import torch
from click.testing import CliRunner

from brachia_cli.cli import cli
from brachia_cli.course.resolve import resolve_course
from brachia_cli.deploy.bus import MotorBus
from brachia_cli.deploy.hil import HilRobot
from brachia_cli.deploy.imu import SimImu
from brachia_cli.deploy.loop import DeployConfig, DeployLoop, KeySource
from brachia_cli.deploy.mit import ENABLE, decode_command, is_special
from brachia_cli.deploy.safety import (
    EXIT_INTERNAL_ERROR,
    EXIT_NOT_DISABLED,
    EXIT_OPERATOR_STOP,
    EXIT_SAFETY_STOP,
)
from brachia_cli.errors import BrachiaError

# Short runs in simulated time: 0.3 s soft start, 0.5 s of policy control.
FAST = DeployConfig(soft_start_s=0.3, duration_s=0.5, damping_s=0.1)


@pytest.fixture
def hil(robot):
    sim = HilRobot(robot, resolve_course("hw4")).start()
    yield sim
    sim.stop()


def deploy(robot, sim, tmp_path, cfg=FAST, hooks=None, keys=None, bus_factory=None,
           dry_run=False, policy=None, imu=None, bus_robot=None):
    kwargs = {} if bus_factory is None else {"bus_factory": bus_factory}
    bus = MotorBus(bus_robot or robot, ["can0"], interface="virtual", clock=sim.clock,
                   **kwargs)
    if imu is None:
        imu = SimImu(sim)
        imu.open()
    log = tmp_path / "log.jsonl"
    loop = DeployLoop(robot, policy, bus, imu, cfg, log_path=log, keys=keys, hooks=hooks,
                      dry_run=dry_run)
    try:
        code = loop.run()
    finally:
        bus.close()
    records = [json.loads(line) for line in log.read_text().splitlines()]
    return code, loop, records


def events(records, name=None):
    return [r for r in records if "event" in r and (name is None or r["event"] == name)]


def cycles(records, stage=None):
    return [r for r in records if "stage" in r and "q" in r
            and (stage is None or r["stage"] == stage)]


def assert_safe_stop(code, loop, records, sim, rule, exit_code=EXIT_SAFETY_STOP,
                     damped=True):
    """The rule fired, the tripping cycle is logged, then damping, zero command and a
    disable every motor confirmed, and the HIL's motors all ended disabled."""
    assert loop.fault is not None and loop.fault.rule == rule, loop.fault
    assert code == exit_code, (code, loop.fault)
    safety = events(records, "safety")
    assert len(safety) == 1 and safety[0]["rule"] == rule
    tripped = safety[0]["cycle"]
    assert any(r["cycle"] == tripped for r in cycles(records) if r["stage"] != "damping")
    if damped:
        damping = cycles(records, "damping")
        assert damping and all(r["kd"] == [FAST.damping_kd] * 10 and r["kp"] == [0.0] * 10
                               for r in damping)
        # 0.1 s of damping: 20 cycles at 200 Hz, fewer when a silent motor's replies
        # are waited for (8 ms each); a cycle is logged after its round, so the last one
        # begun before the end may log up to one reply window (8 ms) after it
        span = damping[-1]["t"] - damping[0]["t"]
        assert FAST.damping_s - 0.01 <= span <= FAST.damping_s + 0.008
        assert len(damping) >= 12
    stages = [r["stage"] for r in cycles(records)]
    assert stages[-1] == "zero"
    last = records[-1]
    assert last["event"] == "stopped" and last["rule"] == rule
    assert last["exit_code"] == code
    if code != EXIT_NOT_DISABLED:
        assert last["disable_confirmed"] is True
        assert all(m["disable_confirmed"] for m in last["motors"])
    assert not sim.enabled.any(), "every motor must end disabled"


def after(cycles, action):
    def hook(loop):
        if loop.cycle == cycles:
            action(loop)
    return hook


def test_normal_hil_run_soft_starts_over_3s_logs_every_cycle_and_ends_disabled(
        robot, hil, tmp_path):
    cfg = replace(FAST, soft_start_s=3.0, duration_s=0.5)
    code, loop, records = deploy(robot, hil, tmp_path, cfg)
    assert code == 0 and loop.fault is None, loop.fault
    control = [r for r in cycles(records) if r["stage"] in ("soft start", "policy")]
    assert [r["cycle"] for r in control] == list(range(loop_cycles(control)))  # every cycle
    scale = np.array([r["gain_scale"] for r in control])
    t = np.array([r["t"] for r in control])
    assert scale[0] < 0.05 and scale[-1] == 1.0
    assert np.all(np.diff(scale) >= -1e-9)
    ramp_end = t[np.argmax(scale >= 1.0)] - t[0]
    assert ramp_end == pytest.approx(3.0, abs=0.006)  # gains ramp over 3 s
    assert np.diff(t).max() == pytest.approx(0.005, abs=1e-9)  # lock-step: exactly 200 Hz
    assert not cycles(records, "damping")  # a normal stop does not damp
    last = records[-1]
    assert last["event"] == "stopped" and last["outcome"] == "finished"
    assert last["exit_code"] == 0 and last["disable_confirmed"] is True
    assert [m["joint"] for m in last["motors"]] == list(robot.joint_names)
    assert hil.torso_height > 1.0  # still hanging
    assert not hil.enabled.any()


def loop_cycles(control):
    return control[-1]["cycle"] + 1


def test_preflight_refuses_a_silent_motor_and_says_it_cannot_confirm_its_disable(
        robot, hil, tmp_path):
    hil.faults.silent_motors.add(4)
    code, loop, records = deploy(robot, hil, tmp_path)
    assert_safe_stop(code, loop, records, hil, "pre-flight: motors not answering",
                     exit_code=EXIT_NOT_DISABLED)
    assert "l_elbow_pitch" in loop.fault.detail
    last = records[-1]
    assert last["disable_confirmed"] is False
    assert [m["joint"] for m in last["motors"] if not m["disable_confirmed"]] == \
        ["l_elbow_pitch"]
    tries = events(records, "disable")
    assert len(tries) == FAST.disable_tries and tries[-1]["unconfirmed"] == ["l_elbow_pitch"]


def test_preflight_refuses_a_hot_motor(robot, hil, tmp_path):
    hil.faults.hot_motors.add(2)
    code, loop, records = deploy(robot, hil, tmp_path)
    assert_safe_stop(code, loop, records, hil, "motor temperature")


def test_preflight_refuses_a_pose_far_from_hanging(robot, tmp_path):
    sim = HilRobot(robot, resolve_course("hw4"))
    pose = sim.engine.hanging_pose(0, 0, 0)
    q = pose.q.copy()
    q[5] = 0.59  # right shoulder roll near its limit, 0.6 rad from the hanging pose
    sim.place(pose.base_pos, pose.base_quat, q)
    sim.start()
    try:
        # no listen before the first frame: in its 0.1 s the unpowered shoulder roll
        # sags from 0.59 to 0.535 rad, inside the limit's margin again
        code, loop, records = deploy(robot, sim, tmp_path, cfg=replace(FAST, listen_s=0.0))
    finally:
        sim.stop()
    assert code == EXIT_SAFETY_STOP
    assert loop.fault.rule == "pre-flight: position outside limits"  # 0.59 > 0.6 - 0.02


@pytest.mark.parametrize("fault, rule, exit_code", [
    ("silent", "missing replies", EXIT_NOT_DISABLED),
    ("wrong_id", "wrong-id reply", EXIT_NOT_DISABLED),
    ("hot", "motor temperature", EXIT_SAFETY_STOP),
    ("imu_stale", "IMU stale or missing", EXIT_SAFETY_STOP),
    ("velocity", "velocity limit", EXIT_SAFETY_STOP),
    ("torque", "torque limit", EXIT_SAFETY_STOP),
])
def test_each_runtime_fault_damps_then_disables(robot, hil, tmp_path, fault, rule, exit_code):
    def inject(loop):
        f = hil.faults
        if fault == "silent":
            f.silent_motors.add(7)
        elif fault == "wrong_id":
            f.wrong_id_motors.add(7)
        elif fault == "hot":
            f.hot_motors.add(7)
        elif fault == "imu_stale":
            f.imu_frozen = True
        elif fault == "velocity":
            f.fake_velocity[7] = 30.0
        elif fault == "torque":
            f.fake_torque[9] = 60.0

    code, loop, records = deploy(robot, hil, tmp_path, hooks={"before_cycle": after(20, inject)})
    assert_safe_stop(code, loop, records, hil, rule, exit_code=exit_code)
    # the IMU fault shows in the next physics step's sample
    expected_cycle = {"silent": 22, "wrong_id": 22, "imu_stale": 40}.get(fault, 20)
    assert events(records, "safety")[0]["cycle"] == expected_cycle  # lock-step: exact


def test_missing_reply_rule_waits_for_three_silent_cycles(robot, hil, tmp_path):
    """One lost reply is not a fault; the window waits its full 8 ms for it."""
    hooks = {"before_cycle": after(20, lambda _: hil.faults.silent_motors.add(7))}
    unsilence = after(21, lambda _: hil.faults.silent_motors.discard(7))

    def both(loop):
        hooks["before_cycle"](loop) if loop.cycle == 20 else unsilence(loop)

    code, loop, records = deploy(robot, hil, tmp_path, hooks={"before_cycle": both})
    assert code == 0, loop.fault
    c20 = next(r for r in cycles(records) if r["cycle"] == 20)
    assert c20["missing"][6] == 1 and c20["cycle_ms"] == pytest.approx(8.0, abs=0.01)


def test_actions_past_the_tasks_clip_are_clipped_as_in_training(robot, hil, tmp_path):
    """The env clips each action at 5 (TaskConfig.action_clip); a policy's mean may ask a
    little past it (the shipped policy asked 5.18 in HIL). Deploy clips it the same way
    and runs on; only |action| > 10 is a fault (test_bad_policy_output_is_a_fault)."""
    action = np.zeros((1, 10))
    action[0, 1] = 5.4  # l_shoulder_pitch: default + 0.5 * 5 stays inside its limits
    code, loop, records = deploy(robot, hil, tmp_path, hooks={"policy": lambda obs: action})
    assert code == 0, loop.fault
    targets = np.array([r["q_target"] for r in cycles(records, "policy")])
    assert len(targets)
    expected = robot.default_pose[1] + loop.action_scale * 5.0
    assert expected < robot.upper[1]
    assert targets[:, 1] == pytest.approx(expected)


def test_deploy_bounds_each_targets_step_as_the_policy_trained(robot, hil, tmp_path):
    """A policy trained with TaskConfig.target_speed_ratio deploys with the same bound:
    from the soft start's last target, each policy step moves a joint's target by at most
    ratio x its speed limit x the policy period."""
    from types import SimpleNamespace

    action = np.zeros((1, 10))
    action[0, 7] = -2.0  # r_shoulder_yaw: 1 rad from the default pose in one step
    policy = SimpleNamespace(action_scale=0.5, action_clip=5.0, target_speed_ratio=0.5,
                             act=lambda obs: torch.as_tensor(action))
    code, loop, records = deploy(robot, hil, tmp_path, policy=policy,
                                 hooks={"policy": lambda obs: action})
    assert code == 0, loop.fault
    step = 0.5 * robot.velocity_limit[7] * FAST.decimation / FAST.motor_hz  # 0.24 rad
    last_soft = cycles(records, "soft start")[-1]["q_target"][7]
    targets = [last_soft] + [r["q_target"][7] for r in cycles(records, "policy")]
    moves = np.abs(np.diff(targets))
    assert moves.max() == pytest.approx(step)  # the bound, not the 1 rad jump
    assert np.all(moves <= step + 1e-9)
    goal = max(robot.default_pose[7] - 1.0, robot.lower[7])
    assert targets[-1] == pytest.approx(goal)  # and there in steps


def test_a_motor_clipped_at_its_limit_is_not_a_torque_fault(robot):
    """The AK10-9's 12-bit torque field spans +-65 N m: a motor clipped at its 48 N m
    limit of -48 reads -48.02, the limit's nearest code. One code past the limit is the fault."""
    from brachia_cli.deploy.bus import Reply
    from brachia_cli.deploy.hardware import motor_firmware, motor_specs
    from brachia_cli.deploy.mit import decode_reply, encode_reply
    from brachia_cli.deploy.safety import ReplyCheck, SafetyFault

    elbow = 3  # l_elbow_pitch, AK10-9
    firmware = motor_firmware(robot)
    motors = motor_specs(robot, firmware)
    ranges = motors[elbow].ranges
    assert robot.torque_limit[elbow] == 48.0 and ranges.t_max == 65.0
    reading = decode_reply(encode_reply(4, 0.0, 0.0, -48.0, 30.0, 0, ranges), ranges).torque
    assert -48.05 < reading < -48.0  # the quantised limit reads past it
    check = ReplyCheck(robot, motors, firmware, DeployConfig())
    q = np.array(robot.default_pose, dtype=float)

    def replies(tau, stamp):
        return [Reply(i, q[i], 0.0, tau if i == elbow else 0.0, 30.0, 0, stamp, "reply")
                for i in range(10)]

    check.check(replies(reading, 0.0), 0.005)
    with pytest.raises(SafetyFault, match="l_elbow_pitch .* at 48.10 N m \\(limit 48.00\\)"):
        check.check(replies(48.1, 0.005), 0.005)


def test_a_hil_reply_reports_the_torque_at_the_state_it_reports(robot, hil):
    """A real motor's current loop runs at kHz: the torque in its reply is its PD at the
    position and speed in the same reply, not the torque of the 5 ms physics step before."""
    hil.held = False
    hil.enabled[:] = True
    hil.cmd[:, 0] = robot.default_pose + 0.3  # p: a step away from where it hangs
    hil.cmd[:, 2], hil.cmd[:, 3] = robot.kp, robot.kd
    hil._physics_step(hil.clock.now())  # the torques of this step, at the state before it
    q, qd = hil._joints  # the state after the step, as a reply reports it
    now = np.clip(robot.kp * (robot.default_pose + 0.3 - q) - robot.kd * qd,
                  -robot.torque_limit, robot.torque_limit)
    assert not np.allclose(hil.tau, now, atol=0.5)  # the step moved the joints
    with hil._lock:
        assert hil._motor_torques(q, qd) == pytest.approx(now)


def test_targets_are_clamped_to_the_joint_limits(robot, hil, tmp_path):
    calls = {"n": 0}

    def creeping(obs):  # the wrist target creeps past its 1.7 rad limit (no whip)
        calls["n"] += 1
        a = np.zeros((1, 10))
        a[0, 4] = min(4.5, 0.25 * calls["n"])
        return a

    cfg = replace(FAST, duration_s=1.0)
    code, loop, records = deploy(robot, hil, tmp_path, cfg, hooks={"policy": creeping})
    targets = np.array([r["q_target"] for r in cycles(records, "policy")])
    assert code == 0 and len(targets), loop.fault
    assert targets[:, 4].max() <= robot.upper[4] + 1e-9


@pytest.mark.parametrize("bad, rule", [(np.nan, "policy output NaN"),
                                       (12.0, "policy output out of range")])
def test_bad_policy_output_is_a_fault(robot, hil, tmp_path, bad, rule):
    action = np.zeros((1, 10))
    action[0, 3] = bad
    code, loop, records = deploy(robot, hil, tmp_path, hooks={"policy": lambda obs: action})
    assert_safe_stop(code, loop, records, hil, rule)
    tripped = [r for r in cycles(records) if r.get("tripped")]
    assert len(tripped) == 1 and tripped[0]["stage"] == "policy"  # logged, never commanded


def test_control_loop_overrun_is_a_fault(robot, hil, tmp_path):
    """A stall of 50 ms in simulated time: the HIL's physics and IMU run on meanwhile."""
    code, loop, records = deploy(robot, hil, tmp_path,
                                 hooks={"before_cycle": after(10, lambda lp: lp.clock.sleep(0.05))})
    assert_safe_stop(code, loop, records, hil, "control-loop overrun")
    assert "cycle 10 took 50.1 ms" in loop.fault.detail


def test_bus_errors_are_a_fault(robot, hil, tmp_path):
    class Flaky:
        def __init__(self, port):
            self.bus = can.Bus(interface="virtual", channel=port)
            self.sent = 0

        def send(self, msg):
            self.sent += 1
            if 150 < self.sent <= 160:
                raise can.CanError("simulated bus-off")
            self.bus.send(msg)

        def recv(self, timeout=None):
            return self.bus.recv(timeout)

        def shutdown(self):
            self.bus.shutdown()

    code, loop, records = deploy(robot, hil, tmp_path, bus_factory=Flaky)
    assert_safe_stop(code, loop, records, hil, "bus errors")


@pytest.mark.parametrize("how, rule", [("sigint", "Ctrl-C"), ("sigterm", "SIGTERM"),
                                       ("key", "e-stop key")])
def test_operator_stops_damp_and_exit_3(robot, hil, tmp_path, how, rule):
    keys = KeySource()

    def stop(loop):
        if how == "key":
            keys.press("e")
        else:
            os.kill(os.getpid(), signal.SIGINT if how == "sigint" else signal.SIGTERM)

    code, loop, records = deploy(robot, hil, tmp_path, keys=keys,
                                 hooks={"before_cycle": after(15, stop)})
    assert_safe_stop(code, loop, records, hil, rule, exit_code=EXIT_OPERATOR_STOP)
    assert records[-1]["outcome"] == "operator stop"


def test_phase_keys_switch_the_reaching_hand(robot, hil, tmp_path):
    keys = KeySource()
    hooks = {"before_cycle": after(80, lambda _: keys.press("l"))}
    code, loop, records = deploy(robot, hil, tmp_path, keys=keys, hooks=hooks)
    phases = [r["phase"] for r in cycles(records)]
    assert code == 0 and phases[0] == 1 and phases[-1] == 0


def test_dry_run_sends_nothing(robot, hil, tmp_path):
    before = hil.frames_in
    code, loop, records = deploy(robot, hil, tmp_path, dry_run=True)
    assert code == 0 and hil.frames_in == before and not hil.enabled.any()
    assert any(r.get("stage") == "dry run" for r in records)


def test_frames_on_the_wire_follow_the_mit_layout(robot, hil):
    sniffer = can.Bus(interface="virtual", channel="can0")
    bus = MotorBus(robot, ["can0"], interface="virtual", clock=hil.clock)
    try:
        bus.clear()
        bus.enable()
        q = np.full(10, 0.1)
        bus.command(q, np.zeros(10), np.full(10, 5.0), np.full(10, 0.5), np.zeros(10))
        frames = []
        while (msg := sniffer.recv(timeout=0.0)) is not None:
            frames.append(msg)
    finally:
        bus.zero_command()
        bus.disable()
        bus.close()
        sniffer.shutdown()
    sent = [m for m in frames if m.arbitration_id != 0]  # replies use id 0 + id byte
    first = [bytes(m.data) for m in sent if m.arbitration_id == 4][:2]
    clear = decode_command(first[0], bus.motors[3].ranges)
    assert (clear.kp, clear.kd, clear.torque_ff) == (0.0, 0.0, pytest.approx(0, abs=0.02))
    assert first[1] == ENABLE  # the clear command comes first, then ENABLE
    enables = [m for m in sent if bytes(m.data) == ENABLE]
    assert sorted(m.arbitration_id for m in enables) == list(range(1, 11))
    commands = [m for m in sent if is_special(bytes(m.data)) is None][10:20]
    right_roll = next(m for m in commands if m.arbitration_id == 6)
    cmd = decode_command(bytes(right_roll.data), bus.motors[5].ranges)
    assert cmd.position == pytest.approx(-0.1, abs=1e-3)  # direction -1 on the right arm
    assert cmd.kp == pytest.approx(5.0, abs=0.2) and cmd.kd == pytest.approx(0.5, abs=0.01)


def test_setup_errors_stop_before_anything_is_enabled(tmp_path):
    runner = CliRunner()
    r = runner.invoke(cli, ["deploy", "--port", "can0", "--imu", "wt901", "--yes",
                            "--log", str(tmp_path / "l.jsonl")])
    assert r.exit_code == 2 and "can0" in r.output  # no such interface on this machine
    r = runner.invoke(cli, ["deploy", "--hil", "--imu", "gyro9000", "--yes"])
    assert r.exit_code == 2 and "available: sim, wt901" in r.output
    r = runner.invoke(cli, ["deploy", "--port", "can0", "--port", "can1", "--hil", "--yes",
                            "--log", str(tmp_path / "l.jsonl")])
    assert r.exit_code == 2 and "can1" in r.output
    r = runner.invoke(cli, ["deploy", "--port", "can0", "--yes"])
    assert r.exit_code == 2 and "--imu is required" in r.output
    r = runner.invoke(cli, ["deploy", "--hil", "--realtime", "--fault", "malformed-frame",
                            "--yes"])
    assert r.exit_code == 2 and "lock-step" in r.output


def test_missing_can_interface_is_a_one_line_error(robot):
    with pytest.raises(BrachiaError, match="CAN port can7: cannot open the socketcan"):
        MotorBus(replace(robot, joints=tuple(replace(j, port="can7") for j in robot.joints)),
                 ["can7"])


def test_hil_deploy_from_the_cli_says_hil_and_logs_under_runs(tmp_path):
    runs = tmp_path / "runs"
    r = CliRunner().invoke(cli, ["deploy", "--hil", "--course", "hw4", "--yes", "--duration",
                                 "0.5", "--runs-dir", str(runs)])
    assert r.exit_code == 0, r.output
    assert "HIL" in r.output and "motors live" not in r.output
    assert "disable confirmed by every motor" in r.output
    # no --policy: a normal stop, exit 0, and the last line says that no policy ran
    assert r.output.splitlines()[-1] == ("no --policy given: the HIL robot held its default "
                                         "pose for 0.5 s; no policy ran")
    logs = list((runs / "deploy").glob("hil-*.jsonl"))
    assert len(logs) == 1
    lines = logs[0].read_text().splitlines()
    assert json.loads(lines[0])["header"] and len(lines) > 700  # 3 s soft start at 200 Hz
    assert json.loads(lines[0])["clock"] == "lock-step"


def test_deploy_log_figure_estimates_torso_energy_from_imu_and_joints(robot, hil, tmp_path):
    from brachia_cli.analysis.deploy_log import estimate_torso, plot_deploy_log, read_log

    code, loop, records = deploy(robot, hil, tmp_path)
    assert code == 0
    header, cycles_, _ = read_log(tmp_path / "log.jsonl")
    est = estimate_torso(robot, cycles_)
    # hanging still: about 0.9 m below the bar, energy near e_ref (docs/physics.md)
    assert est["pos"][0, 2] == pytest.approx(-0.9, abs=0.05)
    assert est["energy"][0] == pytest.approx(robot.energy_reference, abs=5.0)
    out = plot_deploy_log(tmp_path / "log.jsonl", tmp_path / "log.png", robot)
    assert out.stat().st_size > 10_000
    r = CliRunner().invoke(cli, ["plot", "deploy", str(tmp_path / "missing.jsonl"), "-o",
                                 str(tmp_path / "x.png")])
    assert r.exit_code == 2 and "cannot read deploy log" in r.output


@pytest.mark.parametrize("switch, rule", [("imu-stale", "IMU stale"),
                                          ("push", "safety stop")])
def test_cli_fault_switches_stop_the_hil_run_safely(tmp_path, switch, rule):
    log = tmp_path / "f.jsonl"
    r = CliRunner().invoke(cli, ["deploy", "--hil", "--yes", "--duration", "3", "--fault",
                                 switch, "--log", str(log)])
    assert r.exit_code == EXIT_SAFETY_STOP, r.output
    assert "safety stop" in r.output and rule in r.output
    last = [json.loads(line) for line in log.read_text().splitlines()][-1]
    assert last["event"] == "stopped" and last["disable_confirmed"] is True


def test_an_exception_in_the_policy_damps_disables_and_exits_4(robot, hil, tmp_path):
    def broken(obs):
        raise RuntimeError("the policy broke")

    code, loop, records = deploy(robot, hil, tmp_path, hooks={"policy": broken})
    assert_safe_stop(code, loop, records, hil, "exception", exit_code=EXIT_INTERNAL_ERROR)
    safety = events(records, "safety")[0]
    assert "in the policy: RuntimeError: the policy broke" in safety["detail"]
    assert "Traceback" in safety["exception"] and "the policy broke" in safety["exception"]
    assert records[-1]["outcome"] == "internal error"


def test_an_exception_in_the_imu_damps_disables_and_exits_4(robot, hil, tmp_path):
    class BrokenImu(SimImu):
        def read(self):
            if loop_ref and loop_ref[0].cycle >= 30:
                raise OSError("serial port unplugged")
            return super().read()

    loop_ref = []
    imu = BrokenImu(hil)
    imu.open()
    hook = {"before_cycle": lambda lp: loop_ref.append(lp) if not loop_ref else None}
    code, loop, records = deploy(robot, hil, tmp_path, imu=imu, hooks=hook)
    assert_safe_stop(code, loop, records, hil, "exception", exit_code=EXIT_INTERNAL_ERROR)
    assert "in the IMU: OSError" in loop.fault.detail


def test_cli_exit_code_4_on_a_crash(tmp_path, monkeypatch):
    from brachia_cli.deploy import loop as loop_module

    def crash(self):
        raise RuntimeError("bug")

    monkeypatch.setattr(loop_module.DeployLoop, "run", crash)
    r = CliRunner().invoke(cli, ["deploy", "--hil", "--yes", "--log", str(tmp_path / "l")])
    assert r.exit_code == EXIT_INTERNAL_ERROR and "internal error" in r.output


@pytest.mark.parametrize("fmt", ["torchscript", "onnx"])
def test_deploy_runs_an_exported_policy(tmp_path, fmt):
    runs = tmp_path / "runs"
    runner = CliRunner()
    assert runner.invoke(cli, ["train", "--engine", "mujoco", "--num-envs", "2", "--iterations",
                               "1", "--runs-dir", str(runs), "--run-name", "p"]).exit_code == 0
    out = tmp_path / ("policy.pt" if fmt == "torchscript" else "policy.onnx")
    r = runner.invoke(cli, ["export", "--policy", str(runs / "p"), "--format", fmt, "-o",
                            str(out)])
    assert r.exit_code == 0, r.output
    r = runner.invoke(cli, ["deploy", "--hil", "--yes", "--duration", "0.3", "--policy",
                            str(out), "--log", str(tmp_path / "log.jsonl")])
    assert r.exit_code == 0, r.output
