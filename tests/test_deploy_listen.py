"""Listen before enable, on every path that enables: the deploy loop itself listens
(``DeployConfig.listen_s`` of the bus's clock) before its clear command, so a caller of
:class:`DeployLoop` gets the same refusal as ``brachia deploy``. Another controller is a
separate node on the HIL's virtual bus (deploy/inject.py); what deploy sent is read from
a second, independent node; whether a motor was ever enabled, from the HIL every step."""

import json

import numpy as np
import pytest
from click.testing import CliRunner
from test_deploy import FAST, deploy

from brachia_cli.cli import cli
from brachia_cli.deploy.bus import MotorBus
from brachia_cli.deploy.imu import SimImu
from brachia_cli.deploy.inject import FaultInjector
from brachia_cli.deploy.loop import DeployConfig, DeployLoop
from brachia_cli.deploy.mit import is_special
from brachia_cli.errors import BrachiaError

ELBOW = 3  # l_elbow_pitch, CAN id 4
# another controller's command to the elbow: zero gains at a position one code off
# deploy's clear command (0 rad), so that the two can be told apart on the wire
FOREIGN = bytes([0x80, 0x00, 0x7F, 0xF0, 0, 0, 0x07, 0xFF])


class EnableWatch:
    """A device on the lock-step clock that reads the HIL's motors at every event: did
    any motor ever enter motor mode (a disable at the end hides it from the final state)."""

    def __init__(self, hil):
        self.hil, self.ever = hil, False

    def poll(self, now: float) -> None:
        self.ever |= bool(self.hil.enabled.any())

    def next_event(self) -> float:
        return float("inf")


@pytest.fixture
def sniffer(robot, hil):
    """An independent node that only records the wire (no cues, sends nothing)."""
    node = FaultInjector(robot, hil.clock).start()
    yield node
    node.stop()


@pytest.fixture
def other_controller(robot, hil):
    """A second controller commanding the elbow every 5 ms (it never sees its own frames)."""
    node = FaultInjector(robot, hil.clock)
    node.every(0.005, node.frame(robot.joints[ELBOW].can_id, FOREIGN))
    node.start()
    yield node
    node.stop()


def from_deploy(robot, sniffer):
    """The frames to a motor that the other controller did not send: deploy's."""
    motor_ids = {j.can_id for j in robot.joints}
    foreign_id = robot.joints[ELBOW].can_id
    return [f for f in sniffer.wire if f.arbitration_id in motor_ids
            and not (f.arbitration_id == foreign_id and f.data == FOREIGN)]


def test_a_loop_started_directly_refuses_a_bus_another_controller_talks_on(
        robot, hil, sniffer, other_controller, tmp_path):
    watch = EnableWatch(hil)
    hil.clock.attach(watch)
    bus = MotorBus(robot, ["can0"], interface="virtual", clock=hil.clock)
    imu = SimImu(hil)
    imu.open()
    loop = DeployLoop(robot, None, bus, imu, FAST, log_path=tmp_path / "log.jsonl")
    t0 = hil.clock.now()
    try:
        with pytest.raises(BrachiaError) as refused:
            loop.run()
    finally:
        bus.close()
    message = str(refused.value)
    assert "\n" not in message and message.startswith("refusing to enable")
    assert "another controller running?" in message and "Nothing was sent" in message
    assert hil.clock.now() - t0 == pytest.approx(FAST.listen_s)  # refused after listening
    foreign = [f for f in sniffer.wire if f.data == FOREIGN]
    assert len(foreign) >= 10  # the other controller spoke all along
    assert from_deploy(robot, sniffer) == []  # not even the clear command
    assert not any(is_special(f.data) == "enable" for f in sniffer.wire)
    assert hil.frames_in == len(foreign)  # the motors heard the other controller only
    assert not watch.ever
    assert not (tmp_path / "log.jsonl").exists()


def test_a_loop_started_directly_on_a_silent_bus_listens_then_starts(
        robot, hil, sniffer, tmp_path):
    t0 = hil.clock.now()
    code, loop, records = deploy(robot, hil, tmp_path)
    assert code == 0, loop.fault
    sent = from_deploy(robot, sniffer)
    assert sent[0].t == pytest.approx(t0 + FAST.listen_s)  # silent for listen_s, then...
    first_round = sent[:len(robot.joints)]
    assert all(is_special(f.data) is None for f in first_round)  # ...the clear command
    assert is_special(sent[len(robot.joints)].data) == "enable"
    assert json.loads((tmp_path / "log.jsonl").read_text().splitlines()[0])["header"]


def test_the_listen_time_is_the_loops_config(robot, hil, sniffer, tmp_path):
    cfg = DeployConfig(**{**FAST.__dict__, "listen_s": 0.25})
    t0 = hil.clock.now()
    code, loop, _ = deploy(robot, hil, tmp_path, cfg=cfg)
    assert code == 0, loop.fault
    assert from_deploy(robot, sniffer)[0].t == pytest.approx(t0 + 0.25)


def test_a_deployment_listens_once_before_its_first_frame(robot, tmp_path):
    """``Deployment.run`` leaves the listening to the loop: one listen_s, not two."""
    from brachia_cli.deploy.setup import LISTEN_S, DeploySettings, open_deployment

    settings = DeploySettings(hil=True, duration_s=0.05, log_path=tmp_path / "log.jsonl")
    with open_deployment(settings) as dep:
        sniffer = FaultInjector(dep.robot, dep.sim.clock).start()
        try:
            t0 = dep.sim.clock.now()
            assert dep.run() == 0
            first = from_deploy(dep.robot, sniffer)[0]
        finally:
            sniffer.stop()
    assert LISTEN_S == DeployConfig.listen_s
    assert first.t == pytest.approx(t0 + LISTEN_S)


def test_a_dry_run_does_not_listen_and_sends_nothing(robot, hil, sniffer, other_controller,
                                                     tmp_path):
    """Nothing is enabled in a dry run, so another node on the bus does not refuse it."""
    code, loop, records = deploy(robot, hil, tmp_path, dry_run=True)
    assert code == 0, loop.fault
    assert any(r.get("stage") == "dry run" for r in records)
    assert from_deploy(robot, sniffer) == []


def test_the_cli_refuses_a_bus_another_controller_talks_on_in_one_line(
        robot, monkeypatch, tmp_path):
    """``brachia deploy --hil`` with a second controller on its bus: after its banner,
    one error line and exit 2; no log, no motor enabled."""
    from brachia_cli.deploy.hil import HilRobot

    started = {}
    start = HilRobot.start

    def start_with_another_controller(self):
        start(self)
        other = FaultInjector(robot, self.clock)
        other.every(0.005, other.frame(robot.joints[ELBOW].can_id, FOREIGN))
        started.update(hil=self, other=other.start(), watch=EnableWatch(self))
        self.clock.attach(started["watch"])
        return self

    monkeypatch.setattr(HilRobot, "start", start_with_another_controller)
    log = tmp_path / "log.jsonl"
    result = CliRunner().invoke(cli, ["deploy", "--hil", "--yes", "--duration", "0.2",
                                      "--log", str(log)])
    started["other"].stop()
    assert result.exit_code == 2, result.output
    banner, *rest = result.output.strip().splitlines()  # "HIL: deploying on ...; log ..."
    assert banner.startswith("HIL: deploying") and len(rest) == 1, result.output
    assert rest[0].startswith("error: refusing to enable"), result.output
    assert not log.exists()
    assert started["hil"].frames_in > 0 and not started["watch"].ever
    assert not np.any(started["hil"].enabled)
