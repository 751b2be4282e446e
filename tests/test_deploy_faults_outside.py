"""Faults from outside the deploy loop that the per-reply rules alone missed: a frozen
encoder, a motor whose every reply comes late, an IMU sending NaN, a damaged checkpoint,
an exported model of the wrong shape, and a second controller on the bus. Each is made
by something the loop does not control (a separate node on the virtual CAN bus,
deploy/inject.py; a damaged file; an IMU driver) while deploy runs against the HIL in
lock-step simulated time, and each ends in a safety stop (damped, disable confirmed) or
a refused start (exit 2, one line, nothing sent)."""

import io
import json
import math
import shutil
from types import SimpleNamespace

import numpy as np
import pytest
import torch
from click.testing import CliRunner
from test_deploy import assert_safe_stop, cycles, deploy, events
from test_deploy_faults import POLICY_ROUND, assert_stopped_on_the_wire

from brachia_cli.cli import cli
from brachia_cli.deploy.imu import ImuReading, SimImu
from brachia_cli.deploy.inject import FaultInjector
from brachia_cli.deploy.safety import ReplyCheck, SafetyFault
from brachia_cli.errors import BrachiaError
from brachia_cli.policy.runs import policies_dir

ELBOW = 3  # l_elbow_pitch, CAN id 4
FAULT_CYCLE = POLICY_ROUND - 5  # the loop cycle of the injector's POLICY_ROUND-th round
DEFAULT = policies_dir() / "default"


def sweeping_elbow(obs):
    """A policy hook whose elbow target swings +-0.5 rad at 2.5 Hz (deterministic)."""
    sweeping_elbow.step += 1
    action = torch.zeros(1, 10)
    action[0, ELBOW] = math.sin(2 * math.pi * 2.5 * sweeping_elbow.step * 0.02)
    return action


def elbow_replies_from_injector(hil, injector, make, until=None, **cue):
    """A loop hook: from FAULT_CYCLE on (to ``until``) the HIL's elbow motor still obeys
    its commands but no longer answers; the injector sends ``make``'s frames instead
    (from the same round on, as :meth:`FaultInjector.at_round` ``cue`` says)."""
    def hook(loop):
        motor = loop.bus.motors[ELBOW].can_id
        if loop.cycle == FAULT_CYCLE:
            hil.faults.silent_motors.add(motor)
            injector.at_round(injector.rounds + 1, make, **cue)  # this cycle's round
        elif loop.cycle == until:
            hil.faults.silent_motors.discard(motor)
    return hook


# ------------------------------------------------------------ a frozen encoder
def test_a_frozen_encoder_is_a_stale_encoder_stop(robot, hil, injector, tmp_path):
    """The elbow's motor keeps working but its replies (the injector's) repeat one
    position while the target sweeps: the stale-encoder rule stops it."""
    sweeping_elbow.step = 0
    frozen = elbow_replies_from_injector(hil, injector, injector.echo(ELBOW), every_round=True)
    code, loop, records = deploy(robot, hil, tmp_path,
                                 hooks={"before_cycle": frozen, "policy": sweeping_elbow})
    assert_safe_stop(code, loop, records, hil, "stale encoder")
    assert "l_elbow_pitch (CAN id 4) reads" in loop.fault.detail
    assert f"at most {ReplyCheck.STALE_ENCODER_TRAVEL_RAD} rad" in loop.fault.detail
    assert_stopped_on_the_wire(injector)
    tripped = events(records, "safety")[0]["cycle"]
    frozen = [r["q"][ELBOW] for r in cycles(records)
              if FAULT_CYCLE <= r["cycle"] <= tripped and r["stage"] == "policy"]
    assert len(set(frozen)) == 1 and len(frozen) >= ReplyCheck.STALE_ENCODER_CYCLES


def test_a_joint_held_still_with_a_still_target_is_not_stale(robot, hil, tmp_path):
    """Bit-identical positions alone are no fault: the HIL's hanging robot reads one code
    on its shoulder roll for hundreds of cycles (the rule needs the target to travel)."""
    code, loop, _ = deploy(robot, hil, tmp_path)
    assert code == 0, loop.fault


# -------------------------------------------------------------- late replies
def test_a_motor_whose_replies_all_come_late_stops_and_none_is_its_state(
        robot, hil, injector, tmp_path):
    """Every elbow reply arrives 10 ms after its command (after the 8 ms window): each is
    counted late, never taken for the next cycle's state, and the motor is a fault."""
    sweeping_elbow.step = 0
    late = elbow_replies_from_injector(hil, injector, injector.echo(ELBOW, q=-1.0),
                                       delay=0.010, every_round=True)
    code, loop, records = deploy(robot, hil, tmp_path,
                                 hooks={"before_cycle": late, "policy": sweeping_elbow})
    assert_safe_stop(code, loop, records, hil, "late replies")
    assert loop.fault.detail.startswith("l_elbow_pitch: no reply within its window for 3")
    # the late readings (q = -1.0) never became the elbow's state
    assert all(r["q"][ELBOW] != pytest.approx(-1.0, abs=1e-3) for r in cycles(records))
    assert loop.bus.stats.totals["late"] >= 2
    assert_stopped_on_the_wire(injector)


@pytest.mark.parametrize("late_ms", [17, 20])
def test_replies_more_than_two_windows_late_stop_as_intermittent_within_six_cycles(
        robot, hil, injector, tmp_path, late_ms):
    """Every elbow reply 17 or 20 ms late, its position live (the motor's own, marked by
    a 55 degC temperature): past two 8 ms windows a late reply cannot be told from a fresh
    one (MIT replies carry no sequence number), so some are taken for the elbow's state.
    The motor misses one round in two or three, never three in a row; the intermittent
    rule stops it within 6 cycles, so a late reply is the state in at most 5."""
    sweeping_elbow.step = 0
    late = elbow_replies_from_injector(hil, injector,
                                       injector.echo(ELBOW, temperature_c=55.0),
                                       delay=late_ms / 1000, every_round=True)
    code, loop, records = deploy(robot, hil, tmp_path,
                                 hooks={"before_cycle": late, "policy": sweeping_elbow})
    assert_safe_stop(code, loop, records, hil, "intermittent replies")
    assert loop.fault.detail.startswith("l_elbow_pitch: no reply within its window in 3 of")
    tripped = events(records, "safety")[0]["cycle"]
    assert tripped - FAULT_CYCLE <= 6
    used = [r for r in cycles(records) if r["stage"] in ("policy", "soft start")
            and r["temperature"][ELBOW] == 55.0]
    assert len(used) <= 5
    assert_stopped_on_the_wire(injector)


def test_one_late_reply_is_counted_late_not_used_and_not_a_fault(robot, hil, injector,
                                                                  tmp_path):
    """One reply 10 ms late: the next round waits for it first (it is late), then the
    motor's answer to that round is its state again."""
    late_once = elbow_replies_from_injector(hil, injector, injector.echo(ELBOW, q=-1.0),
                                            until=FAULT_CYCLE + 1, delay=0.010)
    code, loop, records = deploy(robot, hil, tmp_path, hooks={"before_cycle": late_once})
    assert code == 0, loop.fault
    assert loop.bus.stats.totals["late"] == 1
    assert all(r["q"][ELBOW] != pytest.approx(-1.0, abs=1e-3) for r in cycles(records))


def test_a_motor_silent_for_two_cycles_recovers(robot, hil, tmp_path):
    """Two lost replies in a row (under the 3-cycle missing rule): before each round the
    bus waits one more window for the reply the motor owes, writes it off when none
    comes, and the motor's answer to the next round is its state again."""
    motor = robot.joints[ELBOW].can_id

    def silence(loop):
        if loop.cycle == FAULT_CYCLE:
            hil.faults.silent_motors.add(motor)
        elif loop.cycle == FAULT_CYCLE + 2:
            hil.faults.silent_motors.discard(motor)
    code, loop, records = deploy(robot, hil, tmp_path, hooks={"before_cycle": silence})
    assert code == 0, loop.fault
    rows = [r for r in cycles(records) if r["cycle"] >= FAULT_CYCLE + 4]
    assert rows and all(r["missing"][ELBOW] == 0 for r in rows)


# ------------------------------------------------------------- IMU NaN, holding
class NanImu(SimImu):
    """The torso IMU's driver, sending NaN from ``after`` s of the clock on."""

    def __init__(self, sim, after):
        super().__init__(sim)
        self.sim, self.after = sim, after

    def read(self):
        reading = super().read()
        if reading is None or self.sim.clock.now() < self.after:
            return reading
        return ImuReading([math.nan] * 4, [math.nan] * 3, reading.stamp)


def test_an_imu_sending_nan_while_holding_stops(robot, hil, tmp_path):
    imu = NanImu(hil, after=hil.clock.now() + 0.5)  # during the hold, no policy
    imu.open()
    code, loop, records = deploy(robot, hil, tmp_path, imu=imu)
    assert loop.fault is not None and "IMU" in loop.fault.rule, loop.fault
    assert_safe_stop(code, loop, records, hil, loop.fault.rule)
    assert events(records, "safety")[0]["stage"] in ("soft start", "policy")


# ---------------------------------------------------------- a damaged checkpoint
def one_line_refusal(result, *needles):
    """Exit 2, one line, naming ``needles``; nothing was enabled (no log written)."""
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1, result.output
    for needle in needles:
        assert needle in lines[0], lines[0]


def deploy_cli(tmp_path, policy):
    log = tmp_path / "log.jsonl"
    result = CliRunner().invoke(cli, ["deploy", "--hil", "--yes", "--duration", "0.3",
                                      "--policy", str(policy), "--log", str(log)])
    assert not log.exists()  # the loop never ran: nothing was sent, nothing enabled
    return result


@pytest.mark.parametrize("tensor", ["mlp.2.weight", "obs_normalizer._std"])
def test_a_checkpoint_with_nan_weights_is_refused_before_enabling(tmp_path, tensor):
    ckpt = torch.load(DEFAULT / "checkpoints" / "latest.pt", map_location="cpu",
                      weights_only=True)
    ckpt["actor_state_dict"][tensor].view(-1)[:5] = math.nan
    damaged = tmp_path / "damaged.pt"
    torch.save(ckpt, damaged)
    one_line_refusal(deploy_cli(tmp_path, damaged), "damaged.pt", f"tensor {tensor}",
                     "not finite")


def test_an_exported_model_with_nan_weights_is_refused_before_enabling(tmp_path):
    model = torch.jit.load(str(DEFAULT / "policy.pt"), map_location="cpu")
    name, param = next(iter(model.named_parameters()))
    with torch.no_grad():
        param.view(-1)[:3] = math.nan
    out = tmp_path / "policy.pt"
    model.save(str(out))
    shutil.copy(DEFAULT / "policy.pt.json", tmp_path / "policy.pt.json")
    one_line_refusal(deploy_cli(tmp_path, out), "policy.pt", f"tensor {name}", "not finite")


def test_a_fault_detail_is_printed_as_written_not_as_markup(robot, monkeypatch):
    """rich would read "[nan nan]" as a markup tag and drop it."""
    import importlib

    from rich.console import Console

    command = importlib.import_module("brachia_cli.commands.deploy")
    out = io.StringIO()
    monkeypatch.setattr(command, "console", Console(file=out, width=200))
    loop = SimpleNamespace(disable_confirmed=np.ones(10, dtype=bool), robot=robot,
                           fault=SafetyFault("policy output NaN", "[nan nan 0.1]"),
                           outcome="safety stop", stop_reason="policy output NaN")
    command._report(loop, 1, "log[1].jsonl")
    assert "policy output NaN: [nan nan 0.1]" in out.getvalue()
    assert "log[1].jsonl" in out.getvalue()


# ------------------------------------------------- an exported model of another shape
def write_exported(tmp_path, inputs: int, sidecar_inputs: int):
    model = torch.jit.script(torch.nn.Linear(inputs, 10))
    out = tmp_path / "policy.pt"
    model.save(str(out))
    sidecar = json.loads((DEFAULT / "policy.pt.json").read_text())
    sidecar["input"]["shape"] = [None, sidecar_inputs]
    (tmp_path / "policy.pt.json").write_text(json.dumps(sidecar))
    return out


def test_an_exported_model_whose_sidecar_says_33_inputs_is_refused(tmp_path):
    out = write_exported(tmp_path, 33, 33)
    one_line_refusal(deploy_cli(tmp_path, out), "policy.pt.json", "input shape [None, 33]",
                     "27 observations")


def test_an_exported_model_that_does_not_take_27_inputs_is_refused(tmp_path):
    out = write_exported(tmp_path, 33, 27)  # the sidecar lies: the model itself takes 33
    one_line_refusal(deploy_cli(tmp_path, out), "policy.pt", "does not run on a zero "
                     "observation of 27 numbers")


# ------------------------------------------------- a second controller on the bus
def test_a_second_controller_on_the_bus_refuses_the_start_and_nothing_is_sent(tmp_path):
    """Another node commands a motor every 5 ms: deploy listens first (0.1 s of the HIL's
    clock), sees it and refuses, having sent nothing (not even its clear command)."""
    from brachia_cli.deploy.setup import LISTEN_S, DeploySettings, open_deployment

    settings = DeploySettings(hil=True, duration_s=0.3, log_path=tmp_path / "log.jsonl")
    with open_deployment(settings) as dep:
        other = FaultInjector(dep.robot, dep.sim.clock)
        elbow = dep.bus.motors[ELBOW]
        other.every(0.005, other.frame(elbow.can_id, bytes([0x7F, 0xFF, 0x7F, 0xF0, 0, 0,
                                                             0x07, 0xFF])))
        other.start()
        try:
            t0 = dep.sim.clock.now()
            with pytest.raises(BrachiaError) as refused:
                dep.run()
            assert dep.sim.clock.now() - t0 <= LISTEN_S + 1e-9
            motor_ids = {m.can_id for m in dep.bus.motors}
            # the injector sees every frame but its own: only the HIL's replies to it
            assert other.wire and not [f for f in other.wire if f.arbitration_id in motor_ids]
            assert dep.sim.frames_in == len(other.wire)  # one reply to each of its frames
            assert not dep.sim.enabled.any()
        finally:
            other.stop()
    message = str(refused.value)
    assert "\n" not in message and message.startswith("refusing to enable")
    assert "another controller running?" in message
    assert not (tmp_path / "log.jsonl").exists()


def test_a_silent_bus_lets_the_start_go_on(tmp_path):
    r = CliRunner().invoke(cli, ["deploy", "--hil", "--yes", "--duration", "0.2", "--log",
                                 str(tmp_path / "log.jsonl")])
    assert r.exit_code == 0, r.output
    header = json.loads((tmp_path / "log.jsonl").read_text().splitlines()[0])
    assert header["header"]
