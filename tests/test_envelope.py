"""The safety envelope: its file, each rule on constructed states, eval's fields, and
deploy's IMU rule reading the same thresholds."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
import torch
import yaml

from brachia_cli.course.resolve import resolve_course
from brachia_cli.deploy.loop import DeployConfig
from brachia_cli.deploy.safety import SafetyFault, check_imu
from brachia_cli.envelope import (
    GRAVITY,
    RULES,
    EnvelopeMonitor,
    HookHeightEstimate,
    SupportLostWindow,
    envelope_path,
    load_envelope,
)
from brachia_cli.errors import BrachiaError
from brachia_cli.evaluation.evaluate import make_eval_env, run_episodes, summarize

UPRIGHT = np.array([[1.0, 0.0, 0.0, 0.0]])


@pytest.fixture(scope="module")
def envelope():
    return load_envelope()


def monitor(envelope, robot):
    return EnvelopeMonitor(envelope, 1, robot.velocity_limit, robot.lower, robot.upper)


def still(robot, **over):
    state = dict(quat=UPRIGHT, ang_vel=np.zeros((1, 3)), q=robot.default_pose[None],
                 qd=np.zeros((1, len(robot.joints))), accel=np.array([[0.0, 0.0, GRAVITY]]))
    state.update(over)
    return state


def test_every_rule_states_its_threshold_source_and_fault(envelope, robot):
    assert envelope.path == envelope_path(robot)
    assert envelope.names == RULES
    for rule in envelope.rules.values():
        assert rule.threshold > 0 and rule.source and rule.fault and rule.unit


def test_a_still_hang_breaks_no_rule(envelope, robot):
    m = monitor(envelope, robot)
    for _ in range(100):
        fired = m.update(0.02, **still(robot))
    assert not any(f.any() for f in fired.values())


def test_free_fall_fires_after_the_filter_and_before_a_03_m_drop(envelope, robot):
    """A release from rest: the accelerometer reads 0; the rule fires once the low-passed
    reading crosses its threshold, while the drop is still under 0.3 m."""
    rule, m, dt = envelope["free_fall"], monitor(envelope, robot), 0.005
    t = 0.0
    while not m.update(dt, **still(robot, accel=np.zeros((1, 3))))["free_fall"][0]:
        t += dt
        assert t < 1.0
    expected = rule.window_s * np.log(GRAVITY / rule.threshold)
    assert t == pytest.approx(expected, abs=2 * dt)
    assert 0.5 * GRAVITY * t**2 < 0.3
    # without an accelerometer it cannot fire
    m = monitor(envelope, robot)
    assert not m.update(dt, **still(robot, accel=None))["free_fall"][0]


def test_angular_rate_speed_and_position_rules_fire_past_their_thresholds(envelope, robot):
    rate = envelope["angular_rate"].threshold
    fired = monitor(envelope, robot).update(0.02, **still(robot, ang_vel=[[0, rate * 1.01, 0]]))
    assert fired["angular_rate"][0] and not fired["joint_speed"][0]
    qd = np.zeros((1, len(robot.joints)))
    qd[0, 3] = -1.01 * envelope["joint_speed"].threshold * robot.velocity_limit[3]
    fired = monitor(envelope, robot).update(0.02, **still(robot, qd=qd))
    assert fired["joint_speed"][0] and not fired["angular_rate"][0]
    q = robot.default_pose[None].copy()
    q[0, 0] = robot.upper[0] + envelope["joint_position"].threshold + 0.01
    assert monitor(envelope, robot).update(0.02, **still(robot, q=q))["joint_position"][0]
    q[0, 0] = robot.upper[0] + envelope["joint_position"].threshold - 0.01
    assert not monitor(envelope, robot).update(0.02, **still(robot, q=q))["joint_position"][0]


def _write(tmp_path, mutate):
    data = yaml.safe_load(envelope_path().read_text())
    mutate(data)
    path = tmp_path / "envelope.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d["rules"]["angular_rate"].pop("source"), "rule 'angular_rate': needs a 'source'"),
    (lambda d: d["rules"]["joint_speed"].update(threshold=-1), "rule 'joint_speed': threshold"),
    (lambda d: d["rules"]["free_fall"].update(threshold="low"), "rule 'free_fall': threshold"),
    (lambda d: d["rules"].pop("joint_position"), "missing: joint_position"),
    (lambda d: d["rules"].update(tilt={}), "unknown: tilt"),
    (lambda d: d["imu_range"].pop("gyro"), "'imu_range' must give"),
])
def test_a_bad_envelope_file_is_a_one_line_error_naming_file_and_rule(tmp_path, mutate,
                                                                      message):
    path = _write(tmp_path, mutate)
    with pytest.raises(BrachiaError) as err:
        load_envelope(path)
    text = str(err.value)
    assert str(path) in text and message in text and "\n" not in text


def _reading(quat=(1.0, 0.0, 0.0, 0.0), ang_vel=(0.0, 0.0, 0.0)):
    return SimpleNamespace(quat=np.array(quat), ang_vel=np.array(ang_vel), stamp=1.0)


@pytest.mark.parametrize("reading, rule, detail", [
    (_reading(quat=(np.nan, 0, 0, 0)), "IMU reading invalid", "quaternion not finite"),
    (_reading(ang_vel=(0, np.inf, 0)), "IMU reading invalid", "angular rate not finite"),
    (_reading(quat=(0.5, 0, 0, 0)), "IMU reading invalid", "quaternion norm"),
    (_reading(ang_vel=(40.0, 0, 0)), "IMU reading invalid", "beyond the gyro's range"),
    (_reading(ang_vel=(0, 0, 20.0)), "torso angular rate", "limit 15.0"),
])
def test_deploys_imu_rule_reads_the_envelope(reading, rule, detail):
    cfg, e = DeployConfig(), load_envelope()
    assert cfg.max_angular_rate == e["angular_rate"].threshold
    assert cfg.velocity_ratio == e["joint_speed"].threshold
    assert cfg.position_margin == e["joint_position"].threshold
    with pytest.raises(SafetyFault) as err:
        check_imu(reading, 1.0, cfg)
    assert err.value.rule == rule and detail in err.value.detail


def test_a_torso_tilted_past_75_degrees_is_no_longer_a_stop():
    half = np.radians(120.0) / 2  # swung far past horizontal, about the bar's axis
    check_imu(_reading(quat=(np.cos(half), 0.0, np.sin(half), 0.0)), 1.0, DeployConfig())


def test_eval_reports_when_and_by_which_rule_the_envelope_stops_a_trial(robot, envelope):
    """A short real trial: a hang breaks nothing; with an angular-rate limit below the
    trial's, the stop is that rule's first time, and the totals count it."""
    course = resolve_course("hw4")
    env = make_eval_env(None, robot, course, "mujoco", 2, 0.4, 0, False)
    out = run_episodes(env, None, course, actions_fn=lambda env: torch.zeros(2, 10))
    env.close()
    for e in out["episodes"]:
        assert e.envelope_stop_s is None and e.envelope_stop_rule is None
        assert all(getattr(e, f"envelope_{name}_s") is None for name in RULES)
        assert e.bars_before_stop == e.bars_reached  # never stopped: the trial's bars
    total = summarize(out["episodes"])
    assert total["envelope_stopped"] == 0 and total["envelope_non_falling"] == 2
    rules = {**envelope.rules, "angular_rate": replace(envelope["angular_rate"], threshold=1e-4)}
    tight = replace(envelope, rules=rules)
    env = make_eval_env(None, robot, course, "mujoco", 2, 0.4, 0, False)
    out = run_episodes(env, None, course, actions_fn=lambda env: torch.full((2, 10), 1.0),
                       envelope=tight)
    env.close()
    for e in out["episodes"]:
        assert e.envelope_stop_rule == "angular_rate"
        assert e.envelope_stop_s == e.envelope_angular_rate_s
        assert 0 < e.envelope_stop_s <= 0.4 and e.envelope_stop_depth_m > 0
        assert e.bars_before_stop == 0  # stopped at the start, before any bar
    total = summarize(out["episodes"])
    assert total["envelope_stopped"] == total["envelope_stopped_by_angular_rate"] == 2
    assert total["envelope_non_falling_stopped"] == 2


def test_the_envelope_term_ends_training_episodes_on_the_same_thresholds(robot, envelope):
    from brachia_cli.builtin.terminations import envelope as envelope_term

    n, j = 3, len(robot.joints)
    qd = torch.zeros(n, j)
    env = SimpleNamespace(robot=robot, num_envs=n, dt=0.02,
                          episode_length_buf=torch.tensor([100, 100, 1]),
                          ang_vel_b=torch.zeros(n, 3),
                          q=torch.as_tensor(robot.default_pose, dtype=torch.float32).repeat(n, 1),
                          qd_limit=torch.as_tensor(robot.velocity_limit, dtype=torch.float32),
                          rule_speed=lambda: qd)
    env.ang_vel_b[0, 1] = 1.01 * envelope["angular_rate"].threshold
    qd[1, 2] = 1.01 * envelope["joint_speed"].threshold * robot.velocity_limit[2]
    qd[2, 2] = qd[1, 2]  # but its episode is younger than settle_s
    assert envelope_term(env, settle_s=0.2).tolist() == [True, True, False]
    assert envelope_term(env, rules=("joint_speed",), settle_s=0.2).tolist() == [False, True, False]


def pendulum(t, amplitude=1.2, omega=4.0, arm=0.6):
    """A torso swung as a rigid pendulum below a hook fixed at the origin, about the
    world y axis: angle ``amplitude sin(omega t)``. Its quaternion, its accelerometer's
    specific force (torso frame) and the fixed hook's point in the torso frame."""
    th = amplitude * np.sin(omega * t)
    thd = amplitude * omega * np.cos(omega * t)
    thdd = -amplitude * omega**2 * np.sin(omega * t)
    # p = -arm (sin th, 0, cos th): the torso hangs ``arm`` below the hook
    acc = -arm * np.array([np.cos(th) * thdd - np.sin(th) * thd**2, 0.0,
                           -np.sin(th) * thdd - np.cos(th) * thd**2])
    c, s = np.cos(th), np.sin(th)
    R = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    quat = np.array([np.cos(th / 2), 0.0, np.sin(th / 2), 0.0])
    return quat, R.T @ (acc + [0.0, 0.0, GRAVITY]), np.array([0.0, 0.0, arm])


def test_the_hook_estimate_holds_a_swinging_robots_support_hook_still(envelope):
    """A torso swinging +-69 deg below its hook at 200 Hz, the other hook waving about:
    over any window the higher hook's estimated drop stays under a twentieth of the
    threshold; an accelerometer bias of -0.2 m/s^2 (the estimate drifting down) keeps it
    under a tenth (the pull towards the support hook bounds the drift to bias x tau)."""
    rule, dt = envelope["support_lost"], 0.005
    for bias, bound in ((0.0, 0.05), (-0.2, 0.1)):
        est, window = HookHeightEstimate(1, rule.estimator_tau_s), SupportLostWindow(rule)
        drops = []
        for k in range(int(20 / dt)):
            t = k * dt
            quat, force, support = pendulum(t)
            free = support + [0.3 * np.sin(7 * t), 0.0, -0.5 + 0.2 * np.cos(9 * t)]
            z = est.update(dt if k else 0.0, quat[None], (force + [0, 0, bias])[None],
                           np.stack([support, free])[None])
            assert not window.update(t, z)[0]
            drops.append(window.drop[0])
        assert max(drops) < bound * rule.threshold, (bias, max(drops))


def test_the_hook_estimate_fires_support_lost_in_a_free_fall_before_03_m(envelope):
    """Released from a still hang: the accelerometer reads 0 and the hooks do not move
    relative to the torso. The rule fires once both estimated hooks have dropped 0.10 m
    in 0.1 s, the torso then less than 0.3 m lower."""
    rule, dt = envelope["support_lost"], 0.005
    est, window = HookHeightEstimate(1, rule.estimator_tau_s), SupportLostWindow(rule)
    hooks = np.array([[[0.0, 0.2, 0.6], [0.0, -0.2, 0.6]]])
    for k in range(int(0.5 / dt)):  # 0.5 s hanging still, then the release
        z = est.update(dt if k else 0.0, UPRIGHT, [[0.0, 0.0, GRAVITY]], hooks)
        assert not window.update(k * dt, z)[0]
    t = 0.0
    while True:
        t += dt
        z = est.update(dt, UPRIGHT, [[0.0, 0.0, 0.0]], hooks)
        if window.update(0.5 + t, z)[0]:
            break
        assert t < 0.5
    print(f"support lost {t:.3f} s after the release, the torso {GRAVITY * t**2 / 2:.3f} "
          "m lower")
    assert 0.14 < t < 0.2 and GRAVITY * t**2 / 2 < 0.3


def test_support_lost_window_reads_stamps_not_sample_counts(envelope):
    """Irregular samples: the drop is measured against the newest sample at least the
    window old, not a fixed number of samples back."""
    rule = envelope["support_lost"]
    w = SupportLostWindow(rule)
    assert not w.update(0.0, [[1.0, 1.0]])[0]
    assert not w.update(0.01, [[0.98, 0.98]])[0]  # one sample soon after
    assert not w.update(0.05, [[0.95, 0.95]])[0]
    fired = w.update(0.101, [[0.88, 0.88]])[0]  # 0.101 s after 1.0: a drop of 0.12
    assert fired and w.drop[0] == pytest.approx(0.12)
    w = SupportLostWindow(rule)
    for t, z in ((0.0, 1.0), (0.06, 0.97), (0.12, 0.91)):  # 0.12 - 0.06: the window's
        fired = w.update(t, [[z, z]])[0]
    assert not fired and w.drop[0] == pytest.approx(0.09)  # from 1.0 would be 0.09 too


def test_support_lost_fires_when_both_hooks_drop_within_its_window(envelope, robot):
    """A swing moves the support hook a few cm; both hooks dropping by more than the
    threshold within the window is a lost support. One hook dropping is a reach."""
    rule, dt = envelope["support_lost"], 0.02
    steps = round(rule.window_s / dt)
    speed = 1.2 * rule.threshold / rule.window_s  # m/s: past the threshold in the window
    for falling, expected in (((0, 1), True), ((1,), False)):
        m = monitor(envelope, robot)
        z = np.array([[1.0, 1.0]])
        fired = []
        for _ in range(steps + 1):
            fired.append(m.update(dt, **still(robot), hook_z=z.copy())["support_lost"][0])
            z[0, list(falling)] -= speed * dt
        assert bool(fired[-1]) == expected and not any(fired[:-1])


def test_bars_before_stop_count_each_trial_until_the_envelope_stops_it():
    """The totals' bars as deploy would run the trials: a stopped trial counts the bars it
    had when the envelope fired, one never stopped all of its bars."""
    from brachia_cli.evaluation.evaluate import EpisodeMetrics

    def trial(bars, before):
        stopped = before is not None
        return EpisodeMetrics(episode=0, bars_reached=bars, reach_attempts=bars,
                              reach_successes=bars, reach_success_rate=1.0, misses=0,
                              regrasps=0, fell=False, distance_m=0.4 * bars,
                              duration_s=60.0, time_per_bar_s=None,
                              envelope_stop_s=10.0 if stopped else None,
                              envelope_stop_rule="joint_speed" if stopped else None,
                              bars_before_stop=bars if before is None else before)

    total = summarize([trial(20, 4), trial(24, None), trial(18, 18)])
    assert total["bars_reached_mean"] == pytest.approx(62 / 3)
    assert total["bars_before_stop_mean"] == pytest.approx((4 + 24 + 18) / 3)
    assert total["envelope_stopped"] == 2 and total["envelope_non_falling_stopped"] == 2
