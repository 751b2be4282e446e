"""The scripted waypoint follower: the guidance is physically consistent (issue 9)."""

import json

import pytest
from click.testing import CliRunner

from brachia_cli.cli import cli
from brachia_cli.follower import run_follower

# Measured with `brachia follower` (docs/results/follower.md); the bounds leave margin
# for 8 envs instead of 16.


@pytest.mark.parametrize("engine", ["mujoco", "pybullet"])
@pytest.mark.parametrize("start", ["two-bar", "one-bar"])
def test_the_follower_releases_and_passes_w1_to_w3(engine, start):
    r = run_follower(engine, start, num_envs=8, seconds=3.0, threshold=0.3)
    assert r["released"] >= 0.5  # measured 69-100 % of 16
    assert r["passed"][2] >= 0.4  # w1, w2, w3: off the bar and beneath it (69-100 %)
    assert r["fell"] <= 0.25


@pytest.mark.parametrize("engine", ["mujoco", "pybullet"])
def test_the_follower_passes_all_five_and_hooks_the_bar_from_a_two_bar_start(engine):
    r = run_follower(engine, "two-bar", num_envs=16, seconds=3.0, threshold=0.3)
    assert r["all_five"] > 0 and r["reached"] > 0  # measured 31 % and 12 % of 16


def test_the_shaping_agrees_with_the_follower_on_every_leg_it_passes():
    """Along the follower's path r_prog sums positive on the legs to w1, w2 and w3."""
    r = run_follower("mujoco", "two-bar", num_envs=8, seconds=3.0, threshold=0.3)
    assert all(p > 0 for p in r["progress_sum_per_leg"][:3]), r["progress_sum_per_leg"]


def test_follower_command_reports_rates_and_writes_json(tmp_path):
    out = tmp_path / "follower.json"
    result = CliRunner().invoke(cli, ["follower", "--engine", "mujoco", "--start", "two-bar",
                                      "--num-envs", "2", "--seconds", "0.5",
                                      "--json", str(out)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    record = json.loads(out.read_text())
    row = record["results"][0]
    assert (row["engine"], row["start"], len(row["passed"])) == ("mujoco", "two-bar", 5)
    assert "commit" in record and "machine" in record and "command" in record
