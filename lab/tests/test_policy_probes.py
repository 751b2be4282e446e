"""lab/scripts/policy_probes.py: the changed policies its probes evaluate, and the end
states it reads."""

import copy
import json
from types import SimpleNamespace

import pytest
import torch
from lab_scripts import load_script

from brachia_cli.course.resolve import resolve_course
from brachia_cli.policy.load import load_policy
from brachia_cli.task.config import NoiseConfig
from brachia_cli.train.symmetry import mirror_actor, mirror_joints


def observations(phase: float, n: int = 4) -> torch.Tensor:
    obs = torch.randn(n, 27, generator=torch.Generator().manual_seed(1))
    obs[:, -1] = phase
    return obs


def test_a_mirrored_policy_keeps_one_hands_skill_and_mirrors_it_for_the_other(
        robot, default_checkpoint):
    probes = load_script("policy_probes")
    policy = load_policy(default_checkpoint, robot)
    left = probes.mirrored(policy, 0)
    left_phase, right_phase = observations(0.0), observations(1.0)
    assert torch.equal(left.act(left_phase), policy.act(left_phase))
    assert torch.allclose(left.act(right_phase),
                          mirror_joints(policy.act(mirror_actor(right_phase))))
    right = probes.mirrored(policy, 1)
    assert torch.equal(right.act(right_phase), policy.act(right_phase))
    assert not torch.allclose(right.act(left_phase), policy.act(left_phase))


def test_the_noise_is_the_trainings_and_stays_within_its_amplitudes():
    probes = load_script("policy_probes")
    noise = NoiseConfig(ang_vel=0.2, gravity=0.05, q=0.01, qd=1.5)
    scale = probes.noise_scale(noise)
    assert scale.shape == (27,) and scale[-1] == 0.0  # none on the phase command
    assert scale[:3].tolist() == pytest.approx([0.2] * 3)
    assert scale[16:26].tolist() == pytest.approx([1.5] * 10)
    echo = SimpleNamespace(act=lambda obs: obs)
    obs = observations(1.0, 500)
    moved = probes.noisy(echo, scale).act(obs) - obs
    assert (moved.abs() <= scale + 1e-6).all()
    assert (moved[:, :26].abs() > 0).all() and (moved[:, -1] == 0).all()
    assert moved[:, 16:26].abs().max() > 1.0  # spread over the amplitude, not a bias


def test_sampled_actions_spread_by_the_learned_std(robot, default_checkpoint):
    probes = load_script("policy_probes")
    policy = load_policy(default_checkpoint, robot)
    std = probes.action_std(policy)
    assert std.shape == (10,) and (std > 0).all()
    obs = observations(0.0, 1).expand(4000, 27)
    spread = (probes.sampled(policy, std).act(obs) - policy.act(obs)).std(dim=0)
    assert torch.allclose(spread, std, rtol=0.1)


def test_the_normaliser_of_another_checkpoint_replaces_only_the_normaliser(
        robot, default_checkpoint):
    probes = load_script("policy_probes")
    policy = load_policy(default_checkpoint, robot)
    other = copy.copy(policy)
    other.actor = copy.deepcopy(policy.actor)
    other.actor.obs_normalizer._mean.add_(0.5)
    changed = probes.with_normaliser(policy, other)
    assert torch.equal(changed.actor.obs_normalizer._mean, other.actor.obs_normalizer._mean)
    assert not torch.equal(policy.actor.obs_normalizer._mean,
                           other.actor.obs_normalizer._mean)  # the original is untouched
    weights = dict(changed.actor.named_parameters())
    assert all(torch.equal(p, weights[k]) for k, p in policy.actor.named_parameters())


def test_end_states_name_the_phase_the_waypoint_and_the_clamped_targets(
        robot, default_checkpoint):
    from brachia_cli.course.resolve import resolve_course

    probes = load_script("policy_probes")
    policy = load_policy(default_checkpoint, robot)
    (row,) = probes.end_states(policy, robot, resolve_course("flat400"), 1, 0.2)
    assert row["bars"] == 0 and row["reaching"] == "right"  # the hardware start
    assert row["waypoint"] in {f"w{k}" for k in range(1, 7)}
    assert set(row["q"]) == set(row["target"]) == set(robot.joint_names)
    for j, name in enumerate(robot.joint_names):
        assert robot.lower[j] <= row["target"][name] <= robot.upper[j]
    with pytest.raises(SystemExit):
        probes.main([str(default_checkpoint), "normaliser-of"])  # needs --other


def test_a_perturbed_policy_changes_its_layers_only_and_by_sigma(robot, default_checkpoint):
    probes = load_script("policy_probes")
    policy = load_policy(default_checkpoint, robot)
    before = copy.deepcopy(policy.actor.state_dict())
    changed = probes.perturbed(policy, 1e-3, seed=3)
    after = changed.actor.state_dict()
    squares, count = 0.0, 0
    for key, value in before.items():
        if key.startswith("mlp."):
            squares += ((after[key] - value) ** 2).sum().item()
            count += value.numel()
        else:  # the normaliser and the action std
            assert torch.equal(after[key], value), key
    assert (squares / count) ** 0.5 == pytest.approx(1e-3, rel=0.02)
    assert all(torch.equal(policy.actor.state_dict()[k], v) for k, v in before.items())
    again = probes.perturbed(policy, 1e-3, seed=3).actor.state_dict()
    assert all(torch.equal(again[k], after[k]) for k in after)  # the seed fixes it


def test_saturation_measures_how_far_past_its_limits_each_mean_target_lies(
        robot, tmp_path, default_checkpoint):
    probes = load_script("policy_probes")
    policy = load_policy(default_checkpoint, robot)
    joints = probes.saturation(policy, robot, resolve_course("flat400"), 2, 1.0)
    assert list(joints) == list(robot.joint_names)
    roll = joints["r_shoulder_roll"]  # the default presses it past its limit (lab/gap.md)
    assert roll["past_limit"] > 0.5 and roll["median_overshoot_rad"] > 0.1
    assert roll["past_by_3_std"] <= roll["past_limit"]
    assert joints["r_shoulder_pitch"]["past_limit"] == 0.0  # the default keeps it inside
    assert all(0 <= j["past_limit"] <= 1 and j["noise_std_rad"] > 0 for j in joints.values())
    out = tmp_path / "saturation.json"
    assert probes.main([str(default_checkpoint), "saturation", "--episodes", "1",
                        "--seconds", "0.5", "--json", str(out)]) == 0
    record = json.loads(out.read_text())
    assert record["probe"] == "saturation" and set(record["joints"]) == set(joints)


def test_refit_bounds_saves_a_policy_with_its_means_inside_that_eval_takes(
        robot, tmp_path, default_checkpoint):
    refit = load_script("refit_bounds")
    out, report = tmp_path / "refit.pt", tmp_path / "refit.json"
    assert refit.main([str(default_checkpoint), str(out), "--episodes", "2",
                       "--seconds", "2", "--json", str(report)]) == 0
    rows = json.loads(report.read_text())["joints"]
    roll = rows["r_shoulder_roll"]
    assert roll["refitted"] and roll["past_limit_after"] < roll["past_limit_before"]
    assert not rows["r_shoulder_pitch"]["refitted"]
    assert rows["r_shoulder_pitch"]["target_moved_p99_rad"] == 0.0
    saved = torch.load(out, weights_only=True)
    assert saved["infos"]["refit_bounds"]["refitted"][0] == "l_shoulder_roll"
    base, refitted = load_policy(default_checkpoint, robot), load_policy(out, robot)
    obs = observations(1.0, 8)
    # only the refitted joints' outputs change
    moved = (refitted.act(obs) - base.act(obs)).abs().amax(0)
    names = list(robot.joint_names)
    for j, name in enumerate(names):
        if not rows[name]["refitted"]:
            assert moved[j] == 0, name
