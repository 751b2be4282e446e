"""Deploy's end summary (brachia_cli.deploy.summary): what a run did, read back from its
log. The CLI run is lock-step simulated time, so its numbers do not depend on the
machine's speed."""

import json

import pytest
from click.testing import CliRunner

from brachia_cli.cli import cli
from brachia_cli.course.resolve import resolve_course
from brachia_cli.deploy.setup import DeploySettings, check_settings
from brachia_cli.deploy.summary import read_records, summarize
from brachia_cli.errors import BrachiaError
from brachia_cli.evaluation.evaluate import ATTEMPT_RADIUS


def test_a_hil_run_of_the_default_policy_ends_with_its_summary(robot, tmp_path):
    log = tmp_path / "hil.jsonl"
    r = CliRunner().invoke(cli, ["deploy", "--hil", "--course", "hw4", "--policy", "default",
                                 "--yes", "--duration", "1", "--log", str(log)])
    assert r.exit_code == 0, r.output
    summary = summarize(read_records(log), robot, resolve_course("hw4").bars, ATTEMPT_RADIUS)
    ph, fastest = summary.phases, summary.fastest
    # phase key, no keys pressed: one phase, the right hand reaching, not ended near bar 1
    assert (ph.commanded, ph.completed) == (1, 0) and ph.end_distance_m[0] > ATTEMPT_RADIUS
    out = r.output.splitlines()
    assert out[-5:] == [
        "summary (hw4, from the log):",
        "  phases completed: 0 of 1 commanded (ending within 8 cm of the next bar)",
        f"  reaching hook at each phase's end: {ph.end_distance_m[0] * 100:.1f} cm from the "
        "next bar",
        "  safety stop: none in 1.0 s of policy control",
        f"  fastest joint: {fastest.joint} {fastest.speed:.1f} rad/s, "
        f"{fastest.speed / fastest.limit:.0%} of its {fastest.limit:g} rad/s limit"]
    assert all(len(line) <= 80 for line in out[-5:])


def _cycle(t, stage, qd):
    return {"t": t, "cycle": int(t * 200), "stage": stage, "phase": 1, "q": [0.0] * 10,
            "qd": qd, "imu_quat": [1.0, 0.0, 0.0, 0.0]}


def test_the_summary_names_the_safety_stop_and_the_joint_nearest_its_limit(robot):
    qd = [0.0] * 10
    qd[2] = -12.0  # l_shoulder_yaw: half its 24 rad/s limit
    qd[3] = 12.5  # l_elbow_pitch: faster, but 48 % of its 26 rad/s
    records = [{"header": True, "joint_names": list(robot.joint_names),
                "config": {"velocity_ratio": 1.0}},
               _cycle(2.995, "soft start", [30.0] * 10),  # not under the policy: not counted
               _cycle(3.0, "policy", [0.0] * 10), _cycle(4.2, "policy", qd),
               {"event": "safety", "rule": "IMU stale", "detail": "no sample for 0.10 s",
                "t": 4.25, "outcome": "safety stop"},
               {"event": "stopped", "t": 4.8, "outcome": "safety stop", "rule": "IMU stale"}]
    summary = summarize(records, robot)
    assert summary.phases is None and summary.outcome == "safety stop"
    assert summary.lines() == ["safety stop: IMU stale at t = 4.25 s (1.25 s into policy control)",
                               "fastest joint: l_shoulder_yaw 12.0 rad/s, 50% of its 24 "
                               "rad/s limit"]
    assert json.loads(json.dumps(summary.as_dict()))["safety"] == \
        "IMU stale: no sample for 0.10 s"
    with pytest.raises(ValueError, match="radius_m"):
        summarize(records, robot, resolve_course("hw4").bars)


def test_a_log_that_is_not_a_deploy_log_is_a_one_line_error(tmp_path):
    (tmp_path / "x.jsonl").write_text('{"a": 1}\n')
    with pytest.raises(BrachiaError, match="not a brachia deploy log"):
        read_records(tmp_path / "x.jsonl")
    with pytest.raises(BrachiaError, match="cannot read deploy log"):
        read_records(tmp_path / "missing.jsonl")


@pytest.mark.parametrize("settings, message", [
    (DeploySettings(), "--imu is required"),
    (DeploySettings(imu="sim"), "add --hil"),
    (DeploySettings(imu="wt901", faults=("push",)), "--fault needs --hil"),
    (DeploySettings(hil=True, faults=("gremlins",)), "unknown fault gremlins"),
    (DeploySettings(hil=True, realtime=True, faults=("bad-position",)), "lock-step"),
])
def test_deploy_settings_that_do_not_go_together_are_refused_without_the_cli(settings,
                                                                            message):
    with pytest.raises(BrachiaError, match=message):
        check_settings(settings)
