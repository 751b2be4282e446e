"""The quick start, `brachia train --quick`: its preset, its run and the learning summary
every training run ends with. Not a learning test: tiny runs, for the wiring."""

import json

import yaml
from click.testing import CliRunner

from brachia_cli.cli import cli
from brachia_cli.commands.train import QUICK, _quick
from brachia_cli.commands.train import train as train_command
from brachia_cli.train import learning


def run(*args):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def test_the_quick_start_runs_the_recipes_first_stage_and_says_what_moved(tmp_path):
    result = run("train", "--quick", "--num-envs", "2", "--iterations", "2",
                 "--runs-dir", str(tmp_path))
    assert result.exit_code == 0, result.output
    assert result.output.startswith("quick start: the recipe's first stage, mujoco, 2 envs")
    config = yaml.safe_load((tmp_path / "quick-s0" / "config.yaml").read_text())
    assert config["engine"] == "mujoco" and config["num_envs"] == 2
    task = config["task"]
    assert task["episode_s"] == 8.0 and task["mid_reach_prob"] == 0.5
    assert task["waypoints"]["threshold_start"] == 0.3
    terms = config["rewards"]["terms"]
    assert terms["reach"]["weight"] == [5.0, 5.0]
    assert terms["termination"]["weight"] == [-20.0, -20.0]
    assert "learning: mean of iterations 1-1 -> 2-2" in result.output
    assert "waypoint pass w1-w5" in result.output and "thresholds w1-w5" in result.output


def test_the_quick_preset_fills_only_the_options_not_given():
    ctx = train_command.make_context("train", ["--quick", "--engine", "pybullet",
                                               "--iterations", "5"])
    preset = _quick(ctx)
    assert "engine" not in preset and "iterations" not in preset
    assert preset["num_envs"] == QUICK["num_envs"] == 128
    assert preset["task_config"].endswith("quickstart_task.yaml")
    assert preset["reward_config"].endswith("quickstart_rewards.yaml")


def test_quick_and_resume_together_are_a_one_line_error(tmp_path):
    result = run("train", "--quick", "--resume", "x", "--runs-dir", str(tmp_path))
    assert result.exit_code == 2
    assert len(result.output.strip().splitlines()) == 1
    assert "--quick" in result.output and "--resume" in result.output


def _row(it, passed, threshold, length, bars=0.0):
    return {"iteration": it, "waypoint_pass_rate": passed, "waypoint_threshold": threshold,
            "mean_episode_length": length, "bars_reached": bars}


def test_learning_compares_the_means_of_the_first_and_last_iterations(tmp_path):
    rows = [_row(0, [0.5, 0, 0, 0, 0], [0.3] * 5, None),
            _row(1, [0.7, 0.2, 0, 0, 0], [0.3] * 5, 40.0),
            _row(2, [0.9, 0.6, 0, 0, 0], [0.6, 0.4, 0.3, 0.3, 0.3], 100.0),
            _row(3, [1.0, 0.8, 0, 0, 0], [0.6, 0.5, 0.3, 0.3, 0.3], 200.0, bars=0.5)]
    (tmp_path / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({"resolved": {"policy_dt": 0.02}}))
    moved = learning.learning(tmp_path, window=10)  # 4 rows: 2 at each end
    assert moved.first_iterations == (0, 1) and moved.last_iterations == (2, 3)
    assert moved.pass_rate.first[:2] == (0.6, 0.1)
    assert moved.pass_rate.last[:2] == (0.95, 0.7)
    assert moved.episode_s.first == (0.8,)  # the one length logged, 40 steps of 0.02 s
    assert moved.episode_s.last == (3.0,)
    lines = learning.describe(moved)
    assert lines[0] == "learning: mean of iterations 1-2 -> 3-4"
    assert "0.80 s -> 3.00 s" in lines[3] and lines[4].endswith("0.00 -> 0.25")
    assert all(len(line) < 80 for line in lines)


def test_learning_needs_two_iterations(tmp_path):
    assert learning.learning(tmp_path) is None  # no metrics
    (tmp_path / "metrics.jsonl").write_text(json.dumps(_row(0, [0] * 5, [0.3] * 5, 10.0)))
    assert learning.learning(tmp_path) is None
