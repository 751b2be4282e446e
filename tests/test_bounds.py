"""PPO's bound loss on the actor's mean (brachia_cli/train/bounds.py)."""

import json

import pytest
import torch
import yaml
from click.testing import CliRunner

from brachia_cli.cli import cli
from brachia_cli.robot.model import load_robot
from brachia_cli.task.config import TaskConfig
from brachia_cli.train import bounds


class Actor(torch.nn.Module):
    def __init__(self):
        super().__init__()
        torch.manual_seed(0)
        self.mlp = torch.nn.Sequential(torch.nn.Linear(3, 8), torch.nn.ELU(),
                                       torch.nn.Linear(8, 2))


LO, HI = torch.tensor([-1.0, -0.5]), torch.tensor([1.0, 0.2])


def test_the_bounds_are_the_actions_whose_targets_are_the_joint_limits():
    robot, task = load_robot(), TaskConfig()
    default = torch.as_tensor(robot.default_pose, dtype=torch.float32)
    lower = torch.as_tensor(robot.lower, dtype=torch.float32)
    upper = torch.as_tensor(robot.upper, dtype=torch.float32)
    lo, hi = bounds.action_bounds(default, lower, upper, task.action_scale, task.action_clip)
    # the env's own map: default + scale * action, clamped to the limits
    assert torch.allclose(default + task.action_scale * hi, upper.clamp(
        max=default + task.action_scale * task.action_clip))
    assert torch.allclose(default + task.action_scale * lo, lower.clamp(
        min=default - task.action_scale * task.action_clip))
    assert (lo < hi).all()
    robot_lo, robot_hi = bounds.robot_action_bounds(robot, task)  # the same, from the robot
    assert torch.equal(robot_lo, lo) and torch.equal(robot_hi, hi)


def test_the_hook_adds_the_bound_losss_gradient_to_the_output_layer_alone():
    obs = torch.randn(64, 3) * 3
    weights = torch.randn(64, 2)
    ppo, with_bound, hooked = Actor(), Actor(), Actor()
    hook = bounds.install(hooked, LO, HI, coef=10.0)
    mean = ppo.mlp(obs)
    assert (bounds.overshoot(mean, LO, HI) > 0).any(), "the test needs means past a bound"
    (mean * weights).mean().backward()
    mean_b = with_bound.mlp(obs)
    ((mean_b * weights).mean() + 10.0 * bounds.bound_loss(mean_b, LO, HI)).backward()
    out = hooked.mlp(obs)
    assert torch.equal(out, mean.detach())  # the forward is exactly the mean
    (out * weights).mean().backward()
    def linear(actor):
        return [m for m in actor.mlp if isinstance(m, torch.nn.Linear)]

    layers = linear(hooked)
    for k, (a, b, c) in enumerate(zip(linear(ppo), linear(with_bound), layers, strict=True)):
        expected = b if k == len(layers) - 1 else a  # the bound's gradient: last layer only
        assert torch.allclose(c.weight.grad, expected.weight.grad, atol=1e-6), k
        assert torch.allclose(c.bias.grad, expected.bias.grad, atol=1e-6), k
    assert not torch.allclose(layers[-1].weight.grad, ppo.mlp[-1].weight.grad)
    share = hook.beyond()
    assert share == pytest.approx((bounds.overshoot(mean, LO, HI) > 0).float().mean(0).tolist())
    assert hook.beyond() is None  # counted since the last call: nothing since


def test_the_bound_reaches_only_the_rows_of_joints_past_their_bounds():
    obs = torch.randn(64, 3) * 3
    actor = Actor()
    with torch.no_grad():
        actor.mlp[-1].bias[0] = -10.0  # joint 0 far below its bound -1
        actor.mlp[-1].bias[1] = -0.15  # joint 1 around the middle of [-0.5, 0.2]
        actor.mlp[-1].weight[1] = 0.0
    bounds.install(actor, LO, HI, coef=1.0)
    (actor.mlp(obs) * 0).sum().backward()  # PPO's gradient zero: the bound's alone
    grad = actor.mlp[-1].weight.grad
    assert grad[0].abs().sum() > 0 and grad[1].abs().sum() == 0
    assert actor.mlp[0].weight.grad.abs().sum() == 0


def test_off_or_without_autograd_the_hook_changes_nothing():
    obs = torch.randn(32, 3) * 3
    plain, counted = Actor(), Actor()
    hook = bounds.install(counted, LO, HI, coef=0.0)
    plain.mlp(obs).sum().backward()
    counted.mlp(obs).sum().backward()
    for a, b in zip(plain.parameters(), counted.parameters(), strict=True):
        assert torch.equal(a.grad, b.grad)
    assert hook.beyond() is not None  # off, it still counts
    with torch.inference_mode():  # a rollout: not counted, not hooked
        counted.mlp(obs)
    assert hook.beyond() is None


def test_inside_the_bounds_the_loss_and_its_gradient_are_zero():
    mean = torch.tensor([[0.5, 0.0], [-0.9, -0.4]], requires_grad=True)
    loss = bounds.bound_loss(mean, LO, HI)
    loss.backward()
    assert loss.item() == 0 and mean.grad.abs().sum() == 0
    past = torch.tensor([[2.0, 0.2], [-1.0, -1.5]])
    assert bounds.overshoot(past, LO, HI).tolist() == [[1.0, 0.0], [0.0, 1.0]]
    assert bounds.bound_loss(past, LO, HI).item() == pytest.approx(1.0)


def test_train_bound_loss_is_recorded_and_the_share_past_the_limits_is_logged(tmp_path):
    result = CliRunner().invoke(cli, [
        "train", "--engine", "mujoco", "--num-envs", "4", "--iterations", "2",
        "--bound-loss", "5", "--runs-dir", str(tmp_path), "--run-name", "bounded"],
        catch_exceptions=False)
    assert result.exit_code == 0, result.output
    config = yaml.safe_load((tmp_path / "bounded" / "config.yaml").read_text())
    assert config["ppo"]["bound_coef"] == 5.0
    rows = [json.loads(line) for line in
            (tmp_path / "bounded" / "metrics.jsonl").read_text().splitlines()]
    for row in rows:
        share = row["mean_beyond_limit"]
        assert len(share) == 10 and all(0.0 <= s <= 1.0 for s in share)
    result = CliRunner().invoke(cli, ["train", "--bound-loss", "-1"])
    assert result.exit_code == 2 and "--bound-loss" in result.output


def test_the_refit_brings_means_inside_and_keeps_what_the_env_does_with_them():
    torch.manual_seed(1)
    actor = Actor()
    actor.obs_normalizer = torch.nn.Identity()
    with torch.no_grad():
        actor.mlp[-1].bias[0] += 3.0  # joint 0 past its upper bound in most states
        actor.mlp[-1].weight[1] *= 0.1  # joint 1 inside [-0.5, 0.2]
        actor.mlp[-1].bias[1] = -0.15
    obs = torch.randn(4000, 3)
    with torch.no_grad():
        before = actor.mlp(obs)
    untouched = (actor.mlp[-1].weight[1].clone(), actor.mlp[-1].bias[1].clone())
    assert (before[:, 0] > HI[0]).float().mean() > 0.5
    assert (bounds.overshoot(before, LO, HI)[:, 1] > 0).float().mean() < 0.01
    assert bounds.refit_output_rows(actor, obs, LO, HI) == [0]
    with torch.no_grad():
        after = actor.mlp(obs)
    assert (after[:, 0] > HI[0]).float().mean() < (before[:, 0] > HI[0]).float().mean() / 2
    # the clamped mean, what the PD target becomes, is a least-squares fit of the old one
    moved = (after[:, 0].clamp(LO[0], HI[0]) - before[:, 0].clamp(LO[0], HI[0])).abs()
    assert moved.mean() < 0.1
    assert torch.equal(actor.mlp[-1].weight[1], untouched[0])  # joint 1 was inside
    assert torch.equal(actor.mlp[-1].bias[1], untouched[1])


def test_with_a_margin_the_loss_starts_that_many_noise_stds_past_the_limit():
    actor = Actor()
    actor.obs_normalizer = torch.nn.Identity()
    std = torch.tensor([0.5, 0.1])
    hook = bounds.BoundLoss(LO, HI, coef=1.0, margin=2.0, std=lambda: std)
    actor.mlp[-1].register_forward_hook(hook)
    with torch.no_grad():
        actor.mlp[-1].weight.zero_()
        actor.mlp[-1].bias.copy_(torch.tensor([1.8, 0.5]))  # 0.8 and 0.3 past the bounds
    actor.mlp(torch.randn(16, 3)).sum().mul(0).backward()
    grad = actor.mlp[-1].bias.grad
    assert grad[0] == 0  # within 2 * 0.5 of its bound 1.0: free
    assert grad[1] == pytest.approx(2 * (0.5 - (0.2 + 2 * 0.1)))  # 0.1 past 0.2 + 0.2
    assert hook.beyond() == [1.0, 1.0]  # counted against the limits themselves
    with pytest.raises(ValueError, match="noise std"):
        bounds.BoundLoss(LO, HI, coef=1.0, margin=1.0)


def test_the_margin_is_recorded_and_needs_the_bound_loss(tmp_path):
    args = ["train", "--engine", "mujoco", "--num-envs", "4", "--iterations", "1",
            "--runs-dir", str(tmp_path)]
    result = CliRunner().invoke(cli, [*args, "--bound-margin", "2", "--run-name", "a"])
    assert result.exit_code == 2 and "--bound-margin needs --bound-loss" in result.output
    result = CliRunner().invoke(cli, [*args, "--bound-loss", "1", "--bound-margin", "2",
                                      "--run-name", "b"], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    ppo = yaml.safe_load((tmp_path / "b" / "config.yaml").read_text())["ppo"]
    assert ppo["bound_coef"] == 1.0 and ppo["bound_margin"] == 2.0
