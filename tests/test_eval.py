"""Evaluation, sim-to-sim and experiments, end to end and against scripted behaviour."""

import json

import numpy as np
import pytest
import torch
from click.testing import CliRunner
from conftest import start_scripted_reach

from brachia_cli.cli import cli
from brachia_cli.course.model import Bar, Course
from brachia_cli.course.resolve import resolve_course
from brachia_cli.engines.base import EngineConfig
from brachia_cli.errors import BrachiaError
from brachia_cli.evaluation.evaluate import EpisodeMetrics, make_eval_env, run_episodes, summarize
from brachia_cli.evaluation.sim2sim import sim2sim
from brachia_cli.policy.load import load_policy
from brachia_cli.robot.kinematics import arm_ik


def run(*args):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    runs = tmp_path_factory.mktemp("runs")
    result = run("train", "--engine", "mujoco", "--num-envs", "2", "--iterations", "1",
                 "--runs-dir", str(runs), "--run-name", "tiny")
    assert result.exit_code == 0, result.output
    return runs / "tiny"


def test_eval_cli_reports_per_episode_and_total_and_writes_json_and_traces(checkpoint,
                                                                          tmp_path):
    out = tmp_path / "eval.json"
    result = run("eval", "--policy", str(checkpoint), "--course", "hw4", "--episodes", "2",
                 "--seconds", "1", "--json", str(out), "--traces", str(tmp_path / "tr"))
    assert result.exit_code == 0, result.output
    report = json.loads(out.read_text())
    assert len(report["per_episode"]) == 2
    # where it ran: trials are chaotic, another CPU or MuJoCo gives other outcomes
    from importlib.metadata import version

    assert report["versions"]["mujoco"] == version("mujoco") and report["cpu"]
    for key in ("bars_reached_mean", "reach_attempts", "reach_success_rate", "regrasps",
                "falls", "distance_m_mean", "time_per_bar_s_mean"):
        assert key in report["total"]
    for e in [*report["per_episode"], report["total"]]:
        for what in ("attempts", "successes"):
            assert e[f"left_reach_{what}"] + e[f"right_reach_{what}"] == e[f"reach_{what}"]
    assert report["per_episode"][0]["duration_s"] == pytest.approx(1.0)
    trace = np.load(tmp_path / "tr" / "episode_000.npz")
    assert trace["base_pos"].shape == (50, 3) and trace["q"].shape == (50, 10)


def test_the_first_joint_past_its_motors_speed_limit_is_reported(robot):
    """Deploy's velocity rule would stop the robot there: eval reports when and which."""
    course = resolve_course("hw4")
    results = {}
    for name, action in (("still", 0.0), ("whip", 5.0)):
        env = make_eval_env(None, robot, course, "mujoco", 2, 1.0, 0, False)
        results[name] = run_episodes(env, None, course, max_steps=10,
                                     actions_fn=lambda env, a=action: torch.full((2, 10), a))
        env.close()
    still, whip = results["still"]["episodes"], results["whip"]["episodes"]
    assert all(e.overspeed_s is None and e.overspeed_joint is None for e in still)
    assert summarize(still)["overspeeds"] == 0
    assert all(e.overspeed_peak_s is None for e in still)
    assert summarize(still)["overspeeds_peak"] == 0
    for e in whip:  # every target 2.5 rad away: a joint whips past its limit at once
        assert 0 < e.overspeed_s <= 0.2 and e.overspeed_joint in robot.joint_names
        # at the physics steps (deploy's view) no later than at the policy steps
        assert 0 < e.overspeed_peak_s <= e.overspeed_s
        assert e.overspeed_peak_joint in robot.joint_names
    assert summarize(whip)["overspeeds"] == 2 and summarize(whip)["overspeeds_peak"] == 2


def test_a_scripted_reach_is_one_attempt_one_success_and_one_bar(robot):
    env = make_eval_env(None, robot, resolve_course("hw4"), "mujoco", 1, 5.0, 0, False)
    eng = env.engine
    q, points = start_scripted_reach(env, robot)
    clock = {"i": 0}

    def servo(env):
        i = clock["i"]
        clock["i"] += 1
        if i == 60:
            eng.set_fixture([0], False)
        u = min(i / 60, 1.0) * 2
        k = min(int(u), 1)
        point = np.asarray(points[k]) * (1 - (u - k)) + np.asarray(points[k + 1]) * (u - k)
        s = eng.state
        want = q.copy()
        want[5:10] = arm_ik(robot, 1, s.base_pos[0], s.base_quat[0], point, clamp=True)[5:10]
        if env.bars_reached[0] >= 1:  # after the reach: hold still
            want = env.q_target[0].numpy()
        return ((torch.as_tensor(want, dtype=torch.float32) - env.default_pose)
                / env.task_cfg.action_scale)[None]

    result = run_episodes(env, None, resolve_course("hw4"), max_steps=110, actions_fn=servo)
    ep = result["episodes"][0]
    assert ep.bars_reached == 1
    assert ep.reach_attempts == 1 and ep.reach_successes == 1 and ep.misses == 0
    assert ep.reach_success_rate == 1.0 and not ep.fell
    assert ep.distance_m == pytest.approx(0.4)
    # the right hand reaches first (phase 1): the reach is the right hand's
    assert (ep.right_reach_attempts, ep.right_reach_successes) == (1, 1)
    assert (ep.left_reach_attempts, ep.left_reach_successes) == (0, 0)
    assert ep.right_reach_success_rate == 1.0 and ep.left_reach_success_rate is None
    env.close()


def test_per_hand_reach_counts_sum_to_the_totals_in_the_summary():
    def episode(i, left, right):  # (attempts, successes) for each hand
        att, succ = left[0] + right[0], left[1] + right[1]
        return EpisodeMetrics(
            episode=i, bars_reached=succ, reach_attempts=att, reach_successes=succ,
            reach_success_rate=succ / att if att else None, misses=att - succ, regrasps=0,
            fell=False, distance_m=0.4 * succ, duration_s=10.0,
            time_per_bar_s=10.0 / succ if succ else None,
            left_reach_attempts=left[0], left_reach_successes=left[1],
            left_reach_success_rate=left[1] / left[0] if left[0] else None,
            right_reach_attempts=right[0], right_reach_successes=right[1],
            right_reach_success_rate=right[1] / right[0] if right[0] else None)

    total = summarize([episode(0, (3, 1), (4, 4)), episode(1, (1, 0), (2, 1))])
    assert (total["left_reach_attempts"], total["left_reach_successes"]) == (4, 1)
    assert (total["right_reach_attempts"], total["right_reach_successes"]) == (6, 5)
    assert total["left_reach_attempts"] + total["right_reach_attempts"] \
        == total["reach_attempts"] == 10
    assert total["left_reach_successes"] + total["right_reach_successes"] \
        == total["reach_successes"] == 6
    assert total["left_reach_success_rate"] == pytest.approx(0.25)
    assert total["right_reach_success_rate"] == pytest.approx(5 / 6)
    assert summarize([episode(0, (0, 0), (2, 2))])["left_reach_success_rate"] is None


def test_a_fall_is_counted(robot):
    env = make_eval_env(None, robot, resolve_course("hw4"), "mujoco", 1, 5.0, 0, False)
    pose = env.engine.hanging_pose(0, 0, 0)
    env.engine.reset([0], (pose.base_pos - [0, 0, 0.3])[None], pose.base_quat[None],
                     pose.q[None])
    env._ingest(env.engine.state)
    result = run_episodes(env, None, resolve_course("hw4"),
                          actions_fn=lambda e: torch.zeros(1, 10))
    assert result["episodes"][0].fell
    env.close()


def test_sim2sim_runs_and_measures_the_gap(checkpoint, robot, tmp_path):
    out = tmp_path / "s2s.json"
    result = run("sim2sim", "--policy", str(checkpoint), "--course", "hw4", "--episodes", "1",
                 "--seconds", "1", "--json", str(out))
    report = json.loads(out.read_text())
    assert all(c["ok"] for c in report["checks"])
    assert set(report["totals"]) == {"mujoco", "pybullet"}
    assert report["gap"]["torso_divergence_first_reach_m"] >= 0.0
    assert result.exit_code == (0 if report["passed"] else 1)


@pytest.mark.parametrize("mismatch", ["decimation", "kp", "joint order", "quaternion",
                                      "units"])
def test_sim2sim_refuses_mismatched_sides(checkpoint, robot, monkeypatch, mismatch):
    policy = load_policy(checkpoint, robot)
    configs = (None, None)
    hook = None
    if mismatch == "decimation":
        configs = (None, EngineConfig(decimation=5))
    elif mismatch == "kp":
        def hook(sides):
            sides[1].kp = sides[1].kp * 1.5
    elif mismatch == "joint order":
        def hook(sides):
            names = list(sides[1].joint_names)
            names[0], names[5] = names[5], names[0]
            sides[1].joint_names = tuple(names)
    elif mismatch == "quaternion":
        from brachia_cli.engines.pybullet_engine import PyBulletEngine

        original = PyBulletEngine._read_bodies

        def xyzw(self):
            out = original(self)
            out["base_quat"] = out["base_quat"][:, [1, 2, 3, 0]]  # the other convention
            return out

        monkeypatch.setattr(PyBulletEngine, "_read_bodies", xyzw)
    elif mismatch == "units":
        from brachia_cli.engines.mujoco_engine import MujocoEngine

        original = MujocoEngine._read_joints
        monkeypatch.setattr(MujocoEngine, "_read_joints",
                            lambda self: tuple(np.degrees(a) for a in original(self)))
    with pytest.raises(BrachiaError, match="sim2sim refused") as err:
        sim2sim(policy, robot, resolve_course("hw4"), "pybullet", episodes=1, seconds=0.5,
                engine_configs=configs, sides_hook=hook)
    assert mismatch.split()[0] in str(err.value)


def test_experiment_is_one_command(checkpoint, tmp_path):
    out = tmp_path / "hw4.json"
    result = run("experiment", "hw4", "--policy", str(checkpoint), "--json", str(out))
    assert result.exit_code == 0, result.output
    report = json.loads(out.read_text())
    assert report["experiment"] == "hw4" and len(report["per_episode"]) == 3
    assert "3/3" in report["paper"]


def test_bad_policy_and_impossible_course_are_one_line_errors(checkpoint, tmp_path):
    result = run("eval", "--policy", str(tmp_path / "nope.pt"))
    assert result.exit_code == 2 and "no policy" in result.output
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint at all")
    result = run("eval", "--policy", str(junk))
    assert result.exit_code == 2 and "not a readable brachia checkpoint" in result.output
    low = Course("low", (Bar((0.0, 0.0, 0.8)), Bar((0.4, 0.0, 0.8))))
    from brachia_cli.course.io import save_course

    save_course(low, tmp_path / "low.yaml")
    result = run("eval", "--policy", str(checkpoint), "--course", str(tmp_path / "low.yaml"))
    assert result.exit_code == 2 and "cannot start on bar 0" in result.output
    assert result.output.count("\n") <= 3  # one message, wrapped at most


def test_eval_writes_its_report_under_the_run_with_progress_lines(checkpoint):
    result = run("eval", "--policy", str(checkpoint), "--course", "hw4", "--episodes", "2",
                 "--seconds", "1")
    assert result.exit_code == 0, result.output
    report = checkpoint / "results" / "eval_hw4_mujoco.json"
    assert json.loads(report.read_text())["total"]["episodes"] == 2
    assert str(report) in result.output
    lines = [line for line in result.output.splitlines() if line.startswith("eval hw4")]
    assert lines and "step 50/50" in lines[-1] and "episodes 2/2" in lines[-1]
    assert "bars so far" in lines[-1] and "ETA" in lines[-1]


def test_the_episode_table_fits_80_columns_with_whole_headers(checkpoint, tmp_path,
                                                              monkeypatch):
    from brachia_cli.commands import evaluate as commands

    monkeypatch.setattr(commands.console, "width", 80)
    result = run("eval", "--policy", str(checkpoint), "--course", "hw4", "--episodes", "1",
                 "--seconds", "0.5", "--out", str(tmp_path))
    assert result.exit_code == 0, result.output
    header = next(line for line in result.output.splitlines() if " ep " in line)
    for _, name in commands.EPISODE_COLUMNS:
        assert f" {name} " in header, header
    assert "…" not in result.output
    assert (tmp_path / "eval_hw4_mujoco.json").is_file()  # --out: the folder


def test_experiment_on_a_committed_run_leaves_the_repository_untouched(checkpoint, tmp_path,
                                                                       monkeypatch):
    import shutil

    from brachia_cli.policy import runs

    committed = tmp_path / "committed"
    shutil.copytree(checkpoint, committed / "old")  # the committed layout: latest.pt at root
    shutil.move(committed / "old" / "checkpoints" / "latest.pt", committed / "old" / "latest.pt")
    shutil.rmtree(committed / "old" / "checkpoints")
    shutil.rmtree(committed / "old" / "results", ignore_errors=True)
    before = sorted(p.relative_to(committed) for p in committed.rglob("*"))
    monkeypatch.setattr(runs, "COMMITTED_RUNS", committed)
    monkeypatch.setenv(runs.RUNS_ENV, str(tmp_path / "mine"))
    monkeypatch.chdir(tmp_path)
    result = run("experiment", "hw4", "--policy", "old", "--runs-dir", str(committed))
    assert result.exit_code == 0, result.output
    assert sorted(p.relative_to(committed) for p in committed.rglob("*")) == before
    assert (tmp_path / "mine" / "old" / "results" / "experiment_hw4.json").is_file()


def test_sim2sim_ends_with_one_pass_or_fail_line(checkpoint, tmp_path):
    result = run("sim2sim", "--policy", str(checkpoint), "--course", "hw4", "--episodes", "1",
                 "--seconds", "0.5", "--out", str(tmp_path))
    last = result.output.strip().splitlines()[-1]
    report = json.loads((tmp_path / "sim2sim_hw4.json").read_text())
    assert last.startswith("PASS: " if report["passed"] else "FAIL: "), last
    assert "mujoco vs pybullet" in last


def test_a_truncated_checkpoint_is_one_line_without_torch_internals(checkpoint, tmp_path):
    data = (checkpoint / "checkpoints" / "latest.pt").read_bytes()
    for size in (0, 10, len(data) // 2):
        cut = tmp_path / f"cut{size}.pt"
        cut.write_bytes(data[:size])
        result = run("eval", "--policy", str(cut))
        lines = result.output.strip().splitlines()
        assert result.exit_code == 2 and len(lines) == 1, result.output
        assert "not a readable brachia checkpoint" in lines[0]
        for leak in ("pop from", "miniz", "EOFError", "Error)"):
            assert leak not in lines[0], lines[0]


def test_eval_can_set_the_swap_on_a_lost_support(robot):
    """The policy's training task decides it (configs saved before the field: off);
    ``lost_support_s`` replaces it for an evaluation."""
    course = resolve_course("hw4")
    env = make_eval_env(None, robot, course, "mujoco", 1, 1.0, 0, False)
    assert env.task_cfg.lost_support_s == 0.5  # no policy: the task's default
    env.close()
    env = make_eval_env(None, robot, course, "mujoco", 1, 1.0, 0, False, lost_support_s=0.0)
    assert env.task_cfg.lost_support_s == 0.0
    env.close()


def test_the_torsos_tilt_is_reported_as_deploys_imu_rule_reads_it(robot):
    """Its largest tilt from upright over the trial, and when it passed the limit."""
    from brachia_cli.evaluation.evaluate import UPRIGHT_TILT_DEG
    from brachia_cli.task.observations import quat_to_rot

    assert UPRIGHT_TILT_DEG == 75.0  # reported only: no longer a deploy rule
    course = resolve_course("hw4")
    env = make_eval_env(None, robot, course, "mujoco", 2, 1.0, 0, False)
    out = run_episodes(env, None, course, max_steps=20, traces=True,
                       actions_fn=lambda env: torch.full((2, 10), 1.0))
    env.close()
    rot = quat_to_rot(torch.stack([r["base_quat"] for r in out["traces"]]).reshape(-1, 4))
    tilt = torch.rad2deg(torch.acos(rot[:, 2, 2].clamp(-1, 1))).reshape(20, 2)
    for e, metrics in enumerate(out["episodes"]):
        assert metrics.tilt_max_deg == pytest.approx(float(tilt[:, e].max()), abs=0.01)
        assert metrics.tilt_s is None  # a hang: far from the limit
        assert 0 < metrics.tilt_max_deg < UPRIGHT_TILT_DEG
    assert summarize(out["episodes"])["tilts"] == 0
    # a limit below the trial's largest tilt is passed, at the first step above it
    env = make_eval_env(None, robot, course, "mujoco", 2, 1.0, 0, False)
    low = float(tilt.max(dim=0).values.min()) - 0.5
    again = run_episodes(env, None, course, max_steps=20, max_tilt_deg=low,
                         actions_fn=lambda env: torch.full((2, 10), 1.0))
    env.close()
    for e, metrics in enumerate(again["episodes"]):
        first = int(torch.nonzero(tilt[:, e] > low)[0])
        assert metrics.tilt_s == pytest.approx((first + 1) * env.dt)
    assert summarize(again["episodes"])["tilts"] == 2


def test_the_energy_error_is_the_torsos_energy_less_the_reference_over_the_live_steps(robot):
    """Stage 2's energy term reads e - e_ref: eval reports its mean and RMS per trial and
    its percentiles over every live step; a trial that ended early counts only its steps."""
    from brachia_cli.evaluation.evaluate import energy_error_totals

    course = resolve_course("hw4")
    env = make_eval_env(None, robot, course, "mujoco", 2, 1.0, 0, False)
    out = run_episodes(env, None, course, max_steps=20, traces=True,
                       actions_fn=lambda env: torch.full((2, 10), 1.0))
    e_ref = env.energy_reference
    env.close()
    energy = torch.stack([r["energy"] for r in out["traces"]]).numpy()  # (steps, 2)
    error = energy - e_ref
    for e, metrics in enumerate(out["episodes"]):
        assert metrics.energy_error_mean_j == pytest.approx(float(error[:, e].mean()), abs=1e-3)
        rms = float(np.sqrt(np.mean(error[:, e] ** 2)))
        assert metrics.energy_error_rms_j == pytest.approx(rms, abs=1e-3)
    totals = energy_error_totals(out["energy_errors"])
    assert totals["energy_error_p50_j"] == pytest.approx(float(np.median(error)), abs=1e-3)
    assert totals["energy_error_p5_j"] <= totals["energy_error_p50_j"] <= totals[
        "energy_error_p95_j"]
    # NaN marks the steps after a trial ended: they are left out
    from brachia_cli.evaluation.evaluate import _energy_error

    assert _energy_error(np.array([1.0, 3.0, np.nan])) == {"energy_error_mean_j": 2.0,
                                                           "energy_error_rms_j": 2.236}
    assert _energy_error(np.array([np.nan]))["energy_error_mean_j"] is None
    assert energy_error_totals(np.array([]))["energy_error_p50_j"] is None
