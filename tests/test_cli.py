"""End-to-end CLI behaviour through click's runner."""

import json
import os
import subprocess
import sys

import pytest
from click.testing import CliRunner

from brachia_cli.cli import cli


@pytest.fixture
def run():
    runner = CliRunner()

    def invoke(*args):
        return runner.invoke(cli, list(args), catch_exceptions=False)

    return invoke


def test_help_lists_the_five_product_subcommands(run):
    out = run("--help").output
    for name in ("design-course", "train", "eval", "sim2sim", "deploy"):
        assert name in out


@pytest.mark.parametrize("name", ["design-course", "train", "eval", "sim2sim", "deploy",
                                  "export", "experiment", "ablate", "plot", "render"])
def test_every_subcommand_has_help(run, name):
    result = run(name, "--help")
    assert result.exit_code == 0 and "Usage" in result.output


def test_info_robot_prints_joints_gains_and_masses(run):
    result = run("info", "robot")
    assert result.exit_code == 0
    assert "l_shoulder_roll" in result.output and "19.60 kg" in result.output


def test_info_robot_fits_an_80_column_terminal_without_cutting_a_name():
    out = subprocess.run([sys.executable, "-m", "brachia_cli.cli", "info", "robot"],
                         env={**os.environ, "COLUMNS": "80"},
                         capture_output=True, text=True, check=True).stdout
    assert max(len(line) for line in out.splitlines()) <= 80
    assert "…" not in out and "r_shoulder_pitch" in out and "can0:10" in out


def test_info_plugins_shows_builtins_through_entry_points(run):
    result = run("info", "plugins")
    assert result.exit_code == 0
    assert "brachia.courses" in result.output and "straight" in result.output
    assert "brachia.engines" in result.output


def test_physics_command_runs_a_check_and_writes_json(run, tmp_path):
    out = tmp_path / "physics.json"
    result = run("physics", "--engine", "mujoco", "--check", "two_hand_hang", "--json", str(out))
    assert result.exit_code == 0, result.output
    record = json.loads(out.read_text())
    assert record["results"][0]["name"] == "two_hand_hang"
    assert record["results"][0]["passed"] is True
    assert "commit" in record and "machine" in record and "command" in record


def test_physics_unknown_engine_or_check_lists_choices(run):
    result = run("physics", "--engine", "gazebo")
    assert result.exit_code == 2
    assert "'gazebo' is not one of 'mjx', 'mujoco', 'pybullet'" in result.output
    result = run("physics", "--check", "fly")
    assert result.exit_code == 2 and "two_hand_hang" in result.output
