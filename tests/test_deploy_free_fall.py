"""Deploy applies the envelope's ``free_fall`` rule to the IMU's accelerometer: the HIL's
IMU reads the specific force physics says it should, the loop filters it as eval does
(the envelope's own function, started at g), a drop stops by "free fall" before the torso
has fallen 0.3 m, a normal run of the shipped default does not, and an IMU without an
accelerometer is said at start instead of silently leaving the rule off. Lock-step
SimClock throughout: every number here is the same on any machine."""

import io
import json
import math
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner
from rich.console import Console
from test_deploy import FAST, assert_safe_stop, deploy, events

from brachia_cli.cli import cli
from brachia_cli.deploy import setup as deploy_setup
from brachia_cli.deploy.imu import ImuReading, SimImu
from brachia_cli.deploy.safety import (
    EXIT_OK,
    EXIT_SAFETY_STOP,
    FreeFallCheck,
    SafetyFault,
    SupportCheck,
)
from brachia_cli.deploy.setup import HIL_FAULTS, DeploySettings, open_deployment
from brachia_cli.envelope import GRAVITY, EnvelopeMonitor, load_envelope
from brachia_cli.robot.rotations import quat_to_rot

ENVELOPE = load_envelope()
FREE_FALL = ENVELOPE["free_fall"]
SUPPORT_LOST = ENVELOPE["support_lost"]
DROP_LIMIT_M = 0.3  # the torso must not have fallen further when the rule fires


# ---------------------------------------------------------------- the HIL's IMU
def test_the_hil_imu_reads_g_upward_hanging_at_rest_and_zero_when_dropped(hil):
    hil.clock.sleep(0.5)  # settle on the bar, held in the hanging pose
    norms, up = [], []
    for _ in range(200):  # 1 s, one sample per 5 ms physics step
        hil.clock.sleep(hil.dt)
        s = hil.imu_sample()
        norms.append(np.linalg.norm(s.accel))
        up.append(quat_to_rot(s.quat) @ s.accel / np.linalg.norm(s.accel))  # world frame
    assert np.allclose(norms, GRAVITY, rtol=0.02), (min(norms), max(norms))
    assert np.degrees(np.arccos(np.min(np.array(up)[:, 2]))) < 5.0  # it points up
    hil.faults.drop = True  # the bars let go: nothing holds the robot
    start = hil.torso_height
    hil.clock.sleep(0.1)
    for _ in range(20):
        hil.clock.sleep(hil.dt)
        assert np.linalg.norm(hil.imu_sample().accel) < 0.5  # falling freely, limbs held
    assert hil.torso_height < start - 0.05


# ------------------------------------------------------------------ the filter
def test_deploys_filter_is_the_envelopes_and_starts_at_g():
    """Fed the same samples, deploy's check and eval's monitor hold the same value; the
    first sample (no time since a last one) cannot move it, a repeated stamp is fed
    once, and from rest a zero reading fires at the rule's 0.21 s, not before."""
    check = FreeFallCheck(ENVELOPE)
    monitor = EnvelopeMonitor(ENVELOPE, 1, np.ones(10), -np.ones(10), np.ones(10))
    zero = ImuReading([1.0, 0, 0, 0], [0, 0, 0], 0.0, accel=[0.0, 0.0, 0.0])
    check.check(zero, 0.0)
    assert check.applies and check.force == GRAVITY
    dt, t = 0.005, 0.0
    while True:
        t += dt
        reading = replace_stamp(zero, t)
        monitor_fired = monitor.update(dt, [[1.0, 0, 0, 0]], [[0, 0, 0]], np.zeros((1, 10)),
                                       np.zeros((1, 10)), accel=[[0.0, 0.0, 0.0]])["free_fall"]
        try:
            check.check(reading, t)
            check.check(reading, t)  # the same sample again: no second filter step
        except SafetyFault as fault:
            assert fault.rule == "free fall" and monitor_fired[0]
            assert "below 2.5" in fault.detail and "\n" not in fault.detail
            break
        assert check.force == pytest.approx(monitor.force[0], abs=1e-12)
        assert not monitor_fired[0]
    assert t == pytest.approx(FREE_FALL.window_s * math.log(GRAVITY / FREE_FALL.threshold),
                              abs=0.01)


def replace_stamp(reading, stamp):
    return ImuReading(reading.quat, reading.ang_vel, stamp, accel=reading.accel)


# ------------------------------------------------------------- readings, drivers
class AccelImu(SimImu):
    """The HIL's IMU with its acceleration replaced by ``accel`` (a (3,) vector, or None
    for none): from the first sample, or with ``at`` from that cycle of the loop on (the
    loop is known once :func:`hooked`'s hook has run)."""

    def __init__(self, sim, accel=None, at=None):
        super().__init__(sim)
        self.accel, self.at, self.loop = accel, at, None
        self.open()

    def read(self):
        reading = super().read()
        if reading is None or (self.at is not None
                               and (self.loop is None or self.loop.cycle < self.at)):
            return reading
        return ImuReading(reading.quat, reading.ang_vel, reading.stamp, accel=self.accel)


def hooked(imu):
    def hook(loop):
        imu.loop = loop
    return {"before_cycle": hook}


def test_an_imu_without_an_accelerometer_is_said_once_at_start_and_the_run_goes_on(
        robot, hil, tmp_path):
    from brachia_cli.deploy.bus import MotorBus
    from brachia_cli.deploy.loop import DeployLoop

    imu = AccelImu(hil)  # no acceleration from the first sample on
    out = io.StringIO()
    bus = MotorBus(robot, ["can0"], interface="virtual", clock=hil.clock)
    loop = DeployLoop(robot, None, bus, imu, FAST, log_path=tmp_path / "log.jsonl",
                      console=Console(file=out, width=200))
    try:
        code = loop.run()
    finally:
        bus.close()
    records = [json.loads(line) for line in (tmp_path / "log.jsonl").read_text().splitlines()]
    assert code == EXIT_OK and not loop.free_fall.applies
    said = events(records, "free fall not applied")
    assert len(said) == 1 and "gives no acceleration" in said[0]["reason"]
    # said before the soft start: at the pre-flight's IMU sample
    assert said[0]["t"] <= events(records, "pre-flight passed")[0]["t"]
    assert out.getvalue().count("free fall not applied") == 1
    assert all(r["free_fall_force"] is None for r in records if "stage" in r)


@pytest.mark.parametrize("accel, rule, detail", [
    (None, "IMU reading invalid", "acceleration missing"),
    ([math.nan, 0.0, GRAVITY], "IMU reading invalid", "acceleration not finite"),
    ([0.0, 200.0, GRAVITY], "IMU reading invalid", "beyond the sensor's range"),
])
def test_a_bad_or_vanished_acceleration_is_an_imu_fault(robot, hil, tmp_path, accel, rule,
                                                        detail):
    imu = AccelImu(hil, accel, at=20)
    code, loop, records = deploy(robot, hil, tmp_path, imu=imu, hooks=hooked(imu))
    assert_safe_stop(code, loop, records, hil, rule)
    assert detail in loop.fault.detail
    assert events(records, "safety")[0]["cycle"] == 20


def test_the_soft_start_and_the_hold_stay_near_g_and_every_cycle_logs_it(robot, hil,
                                                                         tmp_path):
    """3 s of soft start from the operator's hold, then the default pose held: the gains
    ramp from zero and the arms settle, and the filtered value stays near g."""
    code, loop, records = deploy(robot, hil, tmp_path,
                                 cfg=replace(FAST, soft_start_s=3.0, duration_s=0.5))
    assert code == EXIT_OK and loop.free_fall.applies
    control = [r for r in records if r.get("stage") in ("soft start", "policy")]
    assert all(len(r["imu_accel"]) == 3 for r in control)
    assert min(r["free_fall_force"] for r in control) == loop.free_fall.lowest
    assert loop.free_fall.lowest > 0.85 * GRAVITY  # 9.05 m/s^2 (2026-12-24)
    assert not events(records, "free fall not applied")


# ------------------------------------------------------------------ the drop
#: per stopping rule: the console's words, and when it fires after the bars let go (s)
DROP_STOPS = {
    # the filter's time from rest, 0.15 ln(9.81 / 2.5)
    "free fall": ("free fall: low-passed |specific force|", 0.21),
    # both hooks' estimated drop passes 0.10 m over 0.1 s: g/2 (0.2 t - 0.01) = 0.10 at
    # t = 0.15 s for a free fall, a little later with the estimate's pull towards support
    "support lost": ("support lost: both hooks at least", 0.16),
}


@pytest.mark.parametrize("rule", ["support lost", "free fall"])
def test_a_drop_stops_before_the_torso_has_fallen_03_m(tmp_path, monkeypatch, rule):
    """``brachia deploy --hil --fault drop``: 1 s into policy control (no policy: the
    default pose held) the bars let go. The support rule fires first (the hooks' estimated
    heights drop); with it switched off, the free-fall rule fires 0.21 s after the release.
    Either way the torso is less than 0.3 m lower and the robot is damped and disabled."""
    assert "drop" in HIL_FAULTS
    seen = {}
    switches = deploy_setup.fault_switches

    def watched_switches(sim, faults, cfg):
        arm = switches(sim, faults, cfg)
        seen["sim"] = sim

        def hook(loop):
            arm(loop)
            if sim.faults.drop:  # armed: from here the torso's highest point
                seen.setdefault("armed_cycle", loop.cycle)
                seen["highest_z"] = max(seen.get("highest_z", -math.inf), sim.torso_height)
        return hook

    def watched(check):
        def wrapper(self, *args):
            try:
                check(self, *args)
            except SafetyFault:
                seen["stop_z"] = seen["sim"].torso_height
                raise
        return wrapper

    monkeypatch.setattr(deploy_setup, "fault_switches", watched_switches)
    monkeypatch.setattr(FreeFallCheck, "check", watched(FreeFallCheck.check))
    if rule == "free fall":
        monkeypatch.setattr(SupportCheck, "check", lambda self, imu, q, t: None)
    else:
        monkeypatch.setattr(SupportCheck, "check", watched(SupportCheck.check))
    log = tmp_path / "drop.jsonl"
    r = CliRunner().invoke(cli, ["deploy", "--hil", "--yes", "--duration", "3", "--fault",
                                 "drop", "--log", str(log)])
    assert r.exit_code == EXIT_SAFETY_STOP, r.output
    words, expected_s = DROP_STOPS[rule]
    line = next(x for x in r.output.splitlines() if x.startswith("safety stop:"))
    assert words in line and "disable confirmed by every motor" in line, line
    records = [json.loads(x) for x in log.read_text().splitlines()]
    safety = events(records, "safety")
    assert len(safety) == 1 and safety[0]["rule"] == rule
    drop = seen["highest_z"] - seen["stop_z"]
    after = (safety[0]["cycle"] - seen["armed_cycle"]) / 200  # 200 Hz cycles
    print(f"{rule} {after:.3f} s after the bars let go, the torso {drop:.3f} m lower")
    assert 0.05 < drop < DROP_LIMIT_M, drop
    assert after == pytest.approx(expected_s, abs=0.02)
    damping = [x for x in records if x.get("stage") == "damping"]
    assert damping and all(x["kp"] == [0.0] * 10 and x["kd"] == [1.0] * 10 for x in damping)
    last = records[-1]
    assert last["event"] == "stopped" and last["rule"] == rule
    assert last["exit_code"] == EXIT_SAFETY_STOP and last["disable_confirmed"] is True
    assert not seen["sim"].enabled.any()


# --------------------------------------------------- the shipped default policy
def run_default(tmp_path, faults=()):
    """``brachia deploy --hil --course hw4 --policy default --phase auto --duration 7.5``
    (3 s with a fault): the loop, its exit code, the torso's height at each cycle."""
    settings = DeploySettings(hil=True, policy="default", course="hw4", phase_mode="auto",
                              duration_s=3.0 if faults else 7.5, faults=tuple(faults),
                              log_path=tmp_path / "hil.jsonl")
    with open_deployment(settings) as dep:
        heights = {}
        arm = dep.loop.hooks.get("before_cycle")

        def hook(loop):
            if arm is not None:
                arm(loop)
            heights[loop.cycle] = dep.sim.torso_height

        dep.loop.hooks["before_cycle"] = hook
        code = dep.run()
        return code, dep.loop, heights


def test_the_default_policy_on_hw4_stops_on_neither_free_fall_nor_support_lost(tmp_path):
    code, loop, _ = run_default(tmp_path)
    assert code == EXIT_OK and loop.fault is None, loop.fault
    assert loop.free_fall.applies and loop.free_fall.samples > 2000  # every cycle's sample
    assert loop.support.applies and loop.support.samples == loop.free_fall.samples
    # the margins (docs/deploy.md): 6.98 m/s^2 at its lowest, the threshold 2.5; the
    # higher hook's estimated drop over 0.1 s at most 0.018 m, the threshold 0.10
    print(f"lowest low-passed |specific force|: {loop.free_fall.lowest:.2f} m/s^2; largest "
          f"estimated support drop: {loop.support.largest_drop:.4f} m")
    assert loop.free_fall.lowest > FREE_FALL.threshold + 2.0
    assert loop.support.largest_drop < 0.5 * SUPPORT_LOST.threshold


def test_a_drop_under_the_default_policy_stops_by_support_lost_before_03_m(tmp_path):
    """The bars let go while the default policy swings: its moving arms keep the torso's
    specific force at a median 2.8 m/s^2, so free fall does not fire before the floor; the
    hooks' estimated heights (IMU and encoders) fall, and support lost fires."""
    code, loop, heights = run_default(tmp_path, faults=("drop",))
    assert loop.fault is not None and loop.fault.rule == "support lost", loop.fault
    armed = deploy_setup._fault_cycle(loop.cfg)
    drop = max(z for c, z in heights.items() if c >= armed) - heights[max(heights)]
    print(f"support lost {(max(heights) - armed) / 200:.3f} s after the bars let go, the "
          f"torso {drop:.3f} m lower")
    assert code == EXIT_SAFETY_STOP and 0.05 < drop < DROP_LIMIT_M
