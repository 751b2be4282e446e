"""The scripted waypoint follower: the guidance is physically consistent (issue 9)."""

import json

import pytest
import torch
from click.testing import CliRunner

from brachia_cli.cli import cli
from brachia_cli.evaluation.follower import FollowerConfig, follower_curriculum, run_follower

# Measured with `brachia follower` (lab/follower.md); the bounds leave margin
# for 8 envs instead of 16.


@pytest.mark.parametrize("engine", ["mujoco", "pybullet"])
@pytest.mark.parametrize("start", ["two-bar", "one-bar"])
def test_the_follower_releases_and_passes_w1_to_w3(engine, start):
    r = run_follower(engine, start, num_envs=8, seconds=3.0, threshold=0.3)
    assert r["released"] >= 0.75  # measured 88-100 % of 16
    assert r["passed"][2] >= 0.6  # w1, w2, w3: off the bar and beneath it (88-100 %)


@pytest.mark.parametrize("engine", ["mujoco", "pybullet"])
def test_the_follower_passes_all_five_from_a_two_bar_start(engine):
    r = run_follower(engine, "two-bar", num_envs=16, seconds=3.0, threshold=0.3)
    assert r["all_five"] > 0  # measured 38-44 % of 16
    # the reach rate is recorded, not pinned: 1 of 16 envs (6 %) in lab/follower.md,
    # and in PyBullet 0 or 1 of 16 depending on the machine's floating point
    assert 0.0 <= r["reached"] <= r["all_five"]
    assert r["fell"] <= 0.25


@pytest.mark.parametrize("start", ["two-bar", "one-bar"])
def test_the_shaping_agrees_with_the_follower_on_every_leg_it_passes(start):
    """Along the follower's path r_prog sums positive on every leg it passes, and r_pos
    grows over the leg to w1 (the locking pivot's negative progress is pinned in
    test_task.py). Measured with 8 envs, two-bar: r_prog +0.58, +0.81, +0.73, +1.18,
    +0.51; r_pos +0.05, +0.11, -0.38, +0.36, +0.09. On the leg to w3 the swinging torso
    carries the hand past w3 and back into its ball from the far side, so wgrl-d's
    direction term is negative there (docs/wgrl.md)."""
    r = run_follower("mujoco", start, num_envs=8, seconds=3.0, threshold=0.3)
    legs = [k for k in range(5) if r["legs_passed"][k] > 0]
    assert legs[:3] == [0, 1, 2]
    assert all(r["progress_sum_per_leg"][k] > 0 for k in legs), r["progress_sum_per_leg"]
    assert r["r_pos_gain_per_leg"][0] > 0


def test_every_threshold_grows_under_the_follower_from_two_bar_starts():
    """The curriculum can complete: with the follower as the policy (one two-bar phase
    per 3 s episode) every waypoint's phases pass it more often than not, so every
    threshold grows (the committed 180 s run drives them to the cap:
    lab/follower.md)."""
    r = follower_curriculum("mujoco", "two-bar", num_envs=16, seconds=30.0, threshold=0.3)
    final = r["thresholds"][-1]
    caps = torch.as_tensor(r["threshold_max"]).expand(5).tolist()
    # w5 starts at its cap (0.3): it cannot grow, so its phases must pass it instead,
    # more often than not in every decided interval (the rule that would grow it)
    grew = [t > 0.3 + 0.005 or (cap < 0.3 + 1e-6 and t == pytest.approx(cap))
            for t, cap in zip(final, caps, strict=True)]
    assert all(grew), (final, caps)
    w5_rates = [rates[4] for rates in r["pass_rates"] if rates[4] > 0]
    assert w5_rates and min(w5_rates) > 0.5, w5_rates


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


def test_follower_command_measures_a_trained_policy_the_same_way(tmp_path):
    out = tmp_path / "policy.json"
    result = CliRunner().invoke(cli, ["follower", "--engine", "mujoco", "--start", "one-bar",
                                      "--num-envs", "2", "--seconds", "0.2", "--policy",
                                      "default", "--json", str(out)],
                                catch_exceptions=False)
    assert result.exit_code == 0, result.output
    row = json.loads(out.read_text())["results"][0]
    assert row["actor"].endswith(".pt") and row["start"] == "one-bar"


def test_the_pump_swings_the_body_before_the_release():
    """From a still one-bar hang the pump (both shoulders, phase-locked to the swing)
    swings the body forward well past where it hangs before the hook turns; without it
    the turn starts from the still hang (about -3 degrees, 0 m/s).
    Measured with these 4 envs: a median forward swing of 12.5 degrees and a torso speed
    of 0.89 m/s after 3 s of pumping (lab/follower_pump.md: 24-32 degrees after
    6-7.5 s, 16 envs)."""
    still = run_follower("mujoco", "one-bar", num_envs=4, seconds=0.2, threshold=0.3)
    pumped = run_follower("mujoco", "one-bar", num_envs=4, seconds=5.0, threshold=0.3,
                          config=FollowerConfig(pump_s=3.0))
    assert still["pump_s"] == 0 and still["swing_peak_deg"] < 0
    assert pumped["turn_started"] == 1.0  # every pump ended in the turn, in time
    assert 3.0 <= pumped["pumped_s"] <= 3.0 + FollowerConfig().pump_period
    assert pumped["swing_peak_deg"] > still["swing_peak_deg"] + 6, pumped["swing_peak_deg"]
    assert pumped["speed_peak_m_s"] > 0.3 > still["speed_peak_m_s"]
