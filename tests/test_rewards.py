"""Reward terms of Table III against hand-computed values on a small fake env."""

from __future__ import annotations

from importlib.metadata import entry_points
from types import SimpleNamespace

import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st

from brachia_cli.builtin import rewards
from brachia_cli.errors import BrachiaError

N = 4  # envs
J = 10  # joints


def make_env(**overrides) -> SimpleNamespace:
    """A fake env with every attribute the terms read, all zero / idle unless overridden."""
    waypoints = SimpleNamespace(
        cos_theta=torch.zeros(N),
        dist_norm=torch.ones(N),
        progress=torch.zeros(N),
        advanced=torch.zeros(N, dtype=torch.bool),
    )
    env = SimpleNamespace(
        num_envs=N,
        waypoints=waypoints,
        hook_engaged=torch.zeros(N, 2, dtype=torch.bool),
        support_hand=torch.zeros(N, dtype=torch.long),
        reaching_hand=torch.ones(N, dtype=torch.long),
        bars_reached=torch.zeros(N),
        torso_energy=torch.full((N,), -72.0),
        energy_reference=-72.0,
        hook_roll_yaw=torch.zeros(N, 2, 2),
        hook_vel=torch.zeros(N, 2, 3),
        base_lateral=torch.zeros(N),
        base_tilt=torch.zeros(N),
        base_lin_vel=torch.zeros(N, 3),
        base_ang_vel=torch.zeros(N, 3),
        tau=torch.zeros(N, J),
        qdd=torch.zeros(N, J),
        q=torch.zeros(N, J),
        q_lower=torch.full((J,), -1.0),
        q_upper=torch.full((J,), 1.0),
        qd=torch.zeros(N, J),
        qd_limit=torch.full((J,), 10.0),
        tau_limit=torch.full((J,), 20.0),
        actions=torch.zeros(N, J),
        last_actions=torch.zeros(N, J),
        forearm_touch=torch.zeros(N, 2, dtype=torch.bool),
        hook_touch=torch.zeros(N, 2, dtype=torch.bool),
        hook_bar=torch.full((N, 2), -1, dtype=torch.long),
        target_bar=torch.full((N,), 2, dtype=torch.long),
        support_bar=torch.zeros(N, dtype=torch.long),
        bar_forward=torch.tensor([1.0, 0.0, 0.0]).repeat(N, 3, 1),
        bar_axis=torch.tensor([0.0, 1.0, 0.0]).repeat(N, 3, 1),
        hook_pos=torch.zeros(N, 2, 3),
        bar_centre=torch.zeros(N, 3, 3),
        base_pos=torch.zeros(N, 3),
        terminated=torch.zeros(N, dtype=torch.bool),
        reached=torch.zeros(N, dtype=torch.bool),
    )
    for key, value in overrides.items():
        setattr(env, key, value)
    return env


def t(*values) -> torch.Tensor:
    return torch.tensor(values, dtype=torch.float32)


def assert_close(actual: torch.Tensor, expected) -> None:
    assert actual.dtype == torch.float32
    torch.testing.assert_close(actual, torch.as_tensor(expected, dtype=torch.float32))


# --- r_pos variants ------------------------------------------------------------------------

COS = t(1.0, 0.5, -0.5, 1.0)
DIST = t(0.0, 0.5, 0.5, 2.0)


def waypoint_env(cos=COS, dist=DIST) -> SimpleNamespace:
    env = make_env()
    env.waypoints.cos_theta = cos
    env.waypoints.dist_norm = dist
    return env


def test_r_pos_distance_only_is_one_minus_quarter_l_squared():
    assert_close(rewards.wgrl_position_distance(waypoint_env()), [1.0, 0.9375, 0.9375, 0.0])


def test_r_pos_direction_only_is_cos_theta():
    assert_close(rewards.wgrl_position_direction(waypoint_env()), [1.0, 0.5, -0.5, 1.0])


def test_r_pos_multiplicative_is_positive_only_near_target_on_approach_side():
    assert_close(rewards.wgrl_position_multiplicative(waypoint_env()), [1.0, 0.25, 0.0, -1.0])


def test_r_pos_additive_is_cos_theta_minus_quarter_l_squared():
    assert_close(rewards.wgrl_position_additive(waypoint_env()), [1.0, 0.4375, -0.5625, 0.0])


def test_r_pos_multiplicative_is_not_positive_behind_target_or_far_away():
    cos = t(-1.0, -0.2, 0.7, 1.0)  # behind, behind, approach side but far, far
    dist = t(0.3, 0.9, 1.5, 3.0)
    r = rewards.r_pos_multiplicative(cos, dist)
    assert (r <= 0).all()
    assert_close(r, [0.0, 0.0, -0.35, -2.0])


def test_r_pos_additive_is_a_smooth_distance_penalty():
    # at fixed direction, (d) falls off as -0.25 ℓ̃², with no plateau and no kink
    dist = torch.linspace(0.0, 4.0, 41)
    r = rewards.r_pos_additive(torch.full_like(dist, 0.5), dist)
    torch.testing.assert_close(r, 0.5 - 0.25 * dist**2)
    assert (r.diff() < 0).all()
    second = r.diff().diff()
    torch.testing.assert_close(second, torch.full_like(second, -0.25 * 0.1**2 * 2))
    # behind the target (c) is flat zero while (d) still ranks nearer positions higher
    behind = torch.full_like(dist, -0.5)
    assert (rewards.r_pos_multiplicative(behind, dist) == 0).all()
    assert (rewards.r_pos_additive(behind, dist).diff() < 0).all()


def test_r_pos_fields_cover_exactly_the_task_s_r_pos_variants():
    from brachia_cli.task.config import R_POS_VARIANTS

    assert tuple(rewards.R_POS_FIELDS) == R_POS_VARIANTS == ("wgrl-a", "wgrl-b", "wgrl-c", "wgrl-d")
    cos, dist = torch.meshgrid(torch.linspace(-1, 1, 5), torch.linspace(0, 2, 3), indexing="ij")
    for field in rewards.R_POS_FIELDS.values():
        assert field(cos, dist).shape == (5, 3)


unit = st.floats(-1.0, 1.0, allow_nan=False)
distance = st.floats(0.0, 100.0, allow_nan=False)


@given(st.lists(st.tuples(unit, distance), min_size=1, max_size=32))
def test_r_pos_additive_is_direction_minus_distance_penalty_and_at_most_one(pairs):
    cos = torch.tensor([c for c, _ in pairs], dtype=torch.float64)
    dist = torch.tensor([d for _, d in pairs], dtype=torch.float64)
    d = rewards.r_pos_additive(cos, dist)
    torch.testing.assert_close(d, rewards.r_pos_direction(cos, dist) - 0.25 * dist**2)
    assert (d <= 1.0).all()


@given(st.lists(st.tuples(unit, distance), min_size=1, max_size=32))
def test_r_pos_multiplicative_never_exceeds_one(pairs):
    cos = torch.tensor([c for c, _ in pairs], dtype=torch.float64)
    dist = torch.tensor([d for _, d in pairs], dtype=torch.float64)
    assert (rewards.r_pos_multiplicative(cos, dist) <= 1.0).all()


# --- progress and success ------------------------------------------------------------------


def test_r_prog_clips_at_plus_minus_point_one():
    env = make_env()
    env.waypoints.progress = t(0.05, 0.3, -0.25, -0.1)
    assert_close(rewards.wgrl_progress(env), [0.05, 0.1, -0.1, -0.1])
    assert_close(rewards.wgrl_progress(env, lo=-0.2, hi=0.2), [0.05, 0.2, -0.2, -0.1])


def test_r_succ_is_one_when_target_advanced():
    env = make_env()
    env.waypoints.advanced = torch.tensor([True, False, False, True])
    assert_close(rewards.wgrl_success(env), [1.0, 0.0, 0.0, 1.0])


# --- task terms ----------------------------------------------------------------------------


def test_support_grasp_reads_each_envs_support_hand():
    env = make_env(
        hook_engaged=torch.tensor([[True, False], [True, False], [False, True], [True, True]]),
        support_hand=torch.tensor([0, 1, 1, 0]),
    )
    assert_close(rewards.support_grasp(env), [1.0, 0.0, 1.0, 1.0])


def test_bars_reached_is_count_since_episode_start():
    env = make_env(bars_reached=t(0, 1, 3, 7))
    assert_close(rewards.bars_reached(env), [0.0, 1.0, 3.0, 7.0])


def test_mechanical_energy_is_half_at_reference_and_minus_half_one_joule_off():
    env = make_env(torso_energy=t(-72.0, -71.0, -73.0, -72.5))
    assert_close(rewards.mechanical_energy(env), [0.5, -0.5, -0.5, 0.25])


def test_mechanical_energy_accepts_reference_and_scale_overrides():
    env = make_env(torso_energy=t(-60.0, -50.0, -70.0, -72.0))
    assert_close(rewards.mechanical_energy(env, e_ref=-60.0), [0.5, -99.5, -99.5, -143.5])
    assert_close(rewards.mechanical_energy(env, e_ref=-60.0, scale=10.0), [0.5, -0.5, -0.5, -0.94])


def test_hook_orientation_sums_roll_and_yaw_squared_over_both_hands():
    roll_yaw = torch.zeros(N, 2, 2)
    roll_yaw[0] = torch.tensor([[0.1, 0.2], [0.0, -0.3]])
    roll_yaw[2, 1, 0] = -0.5
    env = make_env(hook_roll_yaw=roll_yaw)
    assert_close(rewards.hook_orientation(env), [0.14, 0.0, 0.25, 0.0])


def test_hook_lin_vel_sums_squared_speed_over_both_hands():
    vel = torch.zeros(N, 2, 3)
    vel[0, 0] = torch.tensor([1.0, 2.0, 2.0])
    vel[0, 1] = torch.tensor([0.0, 0.0, 1.0])
    vel[3, 1] = torch.tensor([3.0, 0.0, 4.0])
    env = make_env(hook_vel=vel)
    assert_close(rewards.hook_lin_vel(env), [10.0, 0.0, 0.0, 25.0])
    assert_close(rewards.hook_lin_vel(env, hands="both"), [10.0, 0.0, 0.0, 25.0])


def test_reach_fires_on_the_step_the_reach_counts():
    env = make_env(reached=torch.tensor([False, True, False, True]))
    assert_close(rewards.reach(env), [0.0, 1.0, 0.0, 1.0])


def test_torso_ahead_pays_the_torso_ahead_of_the_support_bar_up_to_span():
    centre = torch.zeros(N, 3, 3)
    centre[:, 1, 0] = 0.4  # bar 1 at x = 0.4
    pos = torch.tensor([[0.1, 0.3, -1.0], [0.3, 0.0, -0.8], [0.9, 0.0, -1.0],
                        [0.6, 0.0, -1.0]])
    env = make_env(bar_centre=centre, base_pos=pos, support_bar=torch.tensor([0, 1, 0, 1]))
    # ahead 0.1 (the lateral 0.3 ignored); 0.1 behind bar 1: 0; 0.9 capped at 0.4; 0.2
    assert_close(rewards.torso_ahead(env), [0.25, 0.0, 1.0, 0.5])
    assert_close(rewards.torso_ahead(env, span=0.2), [0.5, 0.0, 1.0, 1.0])
    from brachia_cli.errors import BrachiaError

    with pytest.raises(BrachiaError, match="torso_ahead: params.span -1"):
        rewards.torso_ahead(env, span=-1)


def test_hand_spacing_grows_as_the_hooks_draw_together_along_the_support_bar():
    axis = torch.zeros(N, 3, 3)
    axis[:, 0] = torch.tensor([0.0, 1.0, 0.0])  # bar 0 along +y (left)
    axis[:, 1] = torch.tensor([0.0, -1.0, 0.0])  # bar 1 the other way round
    hooks = torch.zeros(N, 2, 3)
    hooks[:, 0, 1] = torch.tensor([0.2, 0.05, 0.0, -0.05])  # left hook's y
    hooks[:, 1, 1] = torch.tensor([-0.2, -0.05, 0.0, 0.05])  # right hook's y
    env = make_env(hook_pos=hooks, bar_axis=axis, support_bar=torch.tensor([0, 0, 0, 1]))
    # spacing 0.4 (none), 0.1, 0 (side by side), and -0.1 on bar 0 read +0.1 on bar 1
    assert_close(rewards.hand_spacing(env), [0.0, 0.6, 1.0, 0.6])
    assert_close(rewards.hand_spacing(env, min_m=0.05), [0.0, 0.0, 1.0, 0.0])
    hooks[3, 0, 1], hooks[3, 1, 1] = 0.3, -0.3  # crossed by 0.6 on bar 1: capped at 2
    assert_close(rewards.hand_spacing(env), [0.0, 0.6, 1.0, 2.0])
    from brachia_cli.errors import BrachiaError

    with pytest.raises(BrachiaError, match="hand_spacing: params.min_m 0"):
        rewards.hand_spacing(env, min_m=0)


def test_hook_lin_vel_on_the_support_hook_only_ignores_the_reaching_hand():
    vel = torch.zeros(N, 2, 3)
    vel[:, 0] = torch.tensor([1.0, 0.0, 0.0])  # left: 1 (m/s)^2
    vel[:, 1] = torch.tensor([0.0, 2.0, 0.0])  # right: 4 (m/s)^2
    support = torch.tensor([0, 1, 0, 1])  # the hand on the bar
    env = make_env(hook_vel=vel, support_hand=support, reaching_hand=1 - support)
    assert_close(rewards.hook_lin_vel(env, hands="support"), [1.0, 4.0, 1.0, 4.0])


def test_hook_lin_vel_names_a_bad_hands_parameter():
    from brachia_cli.errors import BrachiaError

    with pytest.raises(BrachiaError, match="hook_lin_vel: params.hands 'reaching'"):
        rewards.hook_lin_vel(make_env(), hands="reaching")


def test_base_position_and_orientation_are_squares():
    env = make_env(base_lateral=t(0.1, -0.2, 0.0, 1.0), base_tilt=t(-0.3, 0.0, 0.5, 2.0))
    assert_close(rewards.base_position(env), [0.01, 0.04, 0.0, 1.0])
    assert_close(rewards.base_orientation(env), [0.09, 0.0, 0.25, 4.0])


def test_base_velocities_are_squared_norms():
    lin = t(1, 2, 2, 0, 0, 0, 0, 3, 4, -1, 0, 0).reshape(N, 3)
    ang = t(0, 0, 0.5, 1, 1, 1, 0, 0, 0, 2, 0, 0).reshape(N, 3)
    env = make_env(base_lin_vel=lin, base_ang_vel=ang)
    assert_close(rewards.base_lin_vel(env), [9.0, 0.0, 25.0, 1.0])
    assert_close(rewards.base_ang_vel(env), [0.25, 3.0, 0.0, 4.0])


def test_joint_torques_and_acceleration_are_squared_norms():
    tau = torch.zeros(N, J)
    tau[0, :2] = torch.tensor([3.0, 4.0])
    tau[2, 9] = -2.0
    qdd = torch.ones(N, J)
    qdd[1] = 0.0
    env = make_env(tau=tau, qdd=qdd)
    assert_close(rewards.joint_torques(env), [25.0, 0.0, 4.0, 0.0])
    assert_close(rewards.joint_acc(env), [10.0, 0.0, 10.0, 10.0])


def test_joint_pos_limit_penalises_distance_past_the_real_limits_or_soft_ones():
    # hard limits [-1, 3] (mid 1, half range 2) -> soft limits 1 ± 0.95*2 = [-0.9, 2.9]
    q = torch.full((N, J), 1.0)
    q[0, 0] = -1.0  # 0.1 past the soft lower limit
    q[0, 1] = 3.2  # 0.3 past the soft upper limit
    q[1, 2] = 2.8  # inside the soft range
    q[2, 3] = -0.9  # exactly on the soft limit
    q[3, :] = 3.0  # 0.1 past on every joint
    env = make_env(q=q, q_lower=torch.full((J,), -1.0), q_upper=torch.full((J,), 3.0))
    assert_close(rewards.joint_pos_limit(env, soft_ratio=0.95), [0.4, 0.0, 0.0, 1.0])
    # the default (soft_ratio 1) is the paper's clip at the hard limits
    assert_close(rewards.joint_pos_limit(env), [0.2, 0.0, 0.0, 0.0])


def test_joint_pos_limit_uses_per_joint_limits():
    lower = torch.tensor([-1.0, 0.0] + [-10.0] * (J - 2))
    upper = torch.tensor([1.0, 2.0] + [10.0] * (J - 2))
    q = torch.zeros(N, J)
    q[0, 0], q[0, 1] = 1.0, 0.0  # soft [-0.95, 0.95] and [0.05, 1.95]: 0.05 + 0.05
    env = make_env(q=q, q_lower=lower, q_upper=upper)
    assert_close(rewards.joint_pos_limit(env, soft_ratio=0.95), [0.1, 0.05, 0.05, 0.05])
    q[0, 0] = 1.25  # 0.25 past the real limit of joint 0
    assert_close(rewards.joint_pos_limit(env), [0.25, 0.0, 0.0, 0.0])


def test_joint_pos_limit_may_sum_over_named_joints_only():
    names = [f"j{i}" for i in range(J)]
    q = torch.zeros(N, J)
    q[0, 0] = 0.9  # soft limit 0.8: 0.1 past, on a named joint
    q[0, 1] = 0.95  # 0.15 past, on a joint left out
    q[1, 3] = -1.0  # 0.2 past, named
    env = make_env(q=q, robot=SimpleNamespace(name="fake", joint_names=names))
    assert_close(rewards.joint_pos_limit(env, soft_ratio=0.8, joints=["j0", "j3"]),
                 [0.1, 0.2, 0.0, 0.0])
    assert_close(rewards.joint_pos_limit(env, soft_ratio=0.8), [0.25, 0.2, 0.0, 0.0])
    with pytest.raises(BrachiaError, match=r"params.joints \['elbow'\] are not joints"):
        rewards.joint_pos_limit(env, joints=["j0", "elbow"])
    with pytest.raises(BrachiaError, match="non-empty list"):
        rewards.joint_pos_limit(env, joints="j0")
    with pytest.raises(BrachiaError, match="soft_ratio 1.5 must lie in"):
        rewards.joint_pos_limit(env, soft_ratio=1.5)


def test_joint_vel_limit_counts_excess_over_ninety_percent_clipped_at_one():
    qd = torch.zeros(N, J)  # qd_limit 10 -> threshold 9 rad/s
    qd[0, 0] = 9.5  # excess 0.5
    qd[1, 0] = -15.0  # excess 6 -> clipped to 1
    qd[1, 1] = 9.25  # excess 0.25
    qd[2, 0] = 8.9  # below
    qd[3, :] = -20.0  # clipped to 1 on all 10 joints
    env = make_env(qd=qd)
    assert_close(rewards.joint_vel_limit(env), [0.5, 1.25, 0.0, 10.0])
    assert_close(rewards.joint_vel_limit(env, ratio=1.0)[0], 0.0)
    # an env with rule_speed (the task's joint_speed): the term reads that speed
    env.rule_speed = lambda: torch.full((N, J), 9.5)
    assert_close(rewards.joint_vel_limit(env), [5.0] * N)


def test_joint_torque_limit_counts_excess_over_ninety_percent_unclipped():
    tau = torch.zeros(N, J)  # tau_limit 20 -> threshold 18 N·m
    tau[0, 0] = 18.5
    tau[1, 0] = -40.0  # excess 22, no upper clip
    tau[1, 1] = 19.0
    tau[2, 0] = 17.0
    env = make_env(tau=tau)
    assert_close(rewards.joint_torque_limit(env), [0.5, 23.0, 0.0, 0.0])


def test_action_rate_is_squared_change_of_action():
    actions = torch.zeros(N, J)
    last = torch.zeros(N, J)
    actions[0, 0], last[0, 0] = 1.0, -1.0
    actions[1, :] = 0.5
    last[2, :] = 0.1
    env = make_env(actions=actions, last_actions=last)
    assert_close(rewards.action_rate(env), [4.0, 2.5, 0.1, 0.0])


def test_forearm_collision_counts_forearms_touching_a_bar():
    touch = torch.tensor([[False, False], [True, False], [False, True], [True, True]])
    env = make_env(forearm_touch=touch)
    assert_close(rewards.forearm_collision(env), [0.0, 1.0, 1.0, 2.0])


def test_reaching_hand_collision_ignores_target_bar_and_support_hand():
    env = make_env(
        reaching_hand=torch.tensor([1, 1, 0, 0]),
        target_bar=torch.tensor([2, 2, 3, 3]),
        hook_touch=torch.tensor([[True, True], [True, True], [False, True], [True, False]]),
        hook_bar=torch.tensor([[1, 2], [2, 1], [3, 2], [3, -1]]),
    )
    # env 0: reaching hand on the target bar; env 1: reaching hand on the support bar;
    # env 2: reaching hand touches nothing (only the support hand does); env 3: on target
    assert_close(rewards.reaching_hand_collision(env), [0.0, 1.0, 0.0, 0.0])


def test_termination_is_failure_indicator():
    env = make_env(terminated=torch.tensor([False, True, False, True]))
    assert_close(rewards.termination(env), [0.0, 1.0, 0.0, 1.0])


def test_float64_inputs_give_float32_terms():
    env = make_env(torso_energy=torch.full((N,), -72.0, dtype=torch.float64))
    env.waypoints.cos_theta = torch.zeros(N, dtype=torch.float64)
    env.waypoints.dist_norm = torch.ones(N, dtype=torch.float64)
    assert rewards.mechanical_energy(env).dtype == torch.float32
    assert rewards.wgrl_position_additive(env).dtype == torch.float32


# --- plugin registry -----------------------------------------------------------------------

EXPECTED_NAMES = {
    "wgrl-a", "wgrl-b", "wgrl-c", "wgrl-d", "wgrl_progress", "wgrl_success", "support_grasp",
    "bars_reached", "mechanical_energy", "hook_orientation", "hook_lin_vel", "base_position",
    "base_orientation", "base_lin_vel", "base_ang_vel", "joint_torques", "joint_acc",
    "joint_pos_limit", "joint_vel_limit", "joint_torque_limit", "action_rate",
    "forearm_collision", "reaching_hand_collision", "termination",
}  # fmt: skip

REWARD_ENTRY_POINTS = sorted(entry_points(group="brachia.rewards"), key=lambda ep: ep.name)


def test_every_table_iii_term_is_registered():
    assert EXPECTED_NAMES <= {ep.name for ep in REWARD_ENTRY_POINTS}


@pytest.mark.parametrize("ep", REWARD_ENTRY_POINTS, ids=lambda ep: ep.name)
def test_registered_term_loads_and_returns_one_float_per_env(ep):
    term = ep.load()
    env = make_env()
    env.waypoints.cos_theta = t(0.3, -0.7, 1.0, 0.0)
    env.waypoints.dist_norm = t(0.2, 1.5, 0.0, 3.0)
    out = term(env)
    assert isinstance(out, torch.Tensor)
    assert out.shape == (N,)
    assert out.dtype == torch.float32
    assert torch.isfinite(out).all()


def test_position_entry_points_match_their_fields():
    env = waypoint_env()
    by_name = {ep.name: ep for ep in REWARD_ENTRY_POINTS}
    for name, field in rewards.R_POS_FIELDS.items():
        expected = field(env.waypoints.cos_theta, env.waypoints.dist_norm)
        assert_close(by_name[name].load()(env), expected)


# --- only_positive_rewards (Legged Gym) ----------------------------------------------------


def clip_config(only_positive: bool | None):
    from brachia_cli.task.rewards import parse_reward_config

    data = {"format": "brachia-rewards", "version": 1,
            "terms": {"support_grasp": {"weight": [1.0, 1.0]},
                      "action_rate": {"weight": [-1.0, -1.0]},
                      "termination": {"weight": [-70.0, -70.0]}}}
    if only_positive is not None:
        data["only_positive_rewards"] = only_positive
    return parse_reward_config(data, "r.yaml")


def clip_env():
    # env 0: grasp only; 1: grasp and a fast action change; 2: the same change and a
    # failure; 3: a failure only
    engaged = torch.zeros(N, 2, dtype=torch.bool)
    engaged[:2, 0] = True
    actions = torch.zeros(N, J)
    actions[1:3, 0] = 2.0  # action rate 4
    return make_env(device="cpu", hook_engaged=engaged, actions=actions,
                    terminated=torch.tensor([False, False, True, True]))


def test_only_positive_rewards_clips_the_sum_but_not_the_termination_penalty():
    from brachia_cli.task.rewards import RewardManager

    dt = 0.02
    clipped = RewardManager(clip_config(True), dt, N).compute(clip_env())
    assert_close(clipped, [1.0 * dt, 0.0, -70.0 * dt, -70.0 * dt])
    manager = RewardManager(clip_config(False), dt, N)
    plain = manager.compute(clip_env())
    assert_close(plain, [1.0 * dt, -3.0 * dt, -74.0 * dt, -70.0 * dt])
    # the logged per-term sums are the terms themselves, unclipped
    assert manager.episode_sums["action_rate"].tolist() == pytest.approx([0, -0.08, -0.08, 0])


def test_only_positive_rewards_is_parsed_written_and_off_in_older_files():
    from brachia_cli.errors import BrachiaError
    from brachia_cli.task.rewards import load_reward_config, parse_reward_config

    assert clip_config(None).only_positive_rewards is False  # files without the key
    cfg = clip_config(True)
    assert cfg.to_dict()["only_positive_rewards"] is True
    again = parse_reward_config(cfg.to_dict(), "saved")
    assert again.only_positive_rewards is True and again.terms == cfg.terms
    assert load_reward_config().only_positive_rewards is False  # the bundled wgrl.yaml
    data = clip_config(False).to_dict()
    data["only_positive_rewards"] = "yes"
    with pytest.raises(BrachiaError, match="r.yaml: field 'only_positive_rewards': must be "
                                           "true or false, got 'yes'"):
        parse_reward_config(data, "r.yaml")


def test_termination_counts_per_failure_not_per_second():
    """The bundled file gives the failure penalty per event (-70, not -70 x dt); the field
    round-trips and a wrong value names the term and field."""
    from brachia_cli.errors import BrachiaError
    from brachia_cli.task.rewards import load_reward_config, parse_reward_config

    cfg = load_reward_config()
    by_name = {t.name: t for t in cfg.terms}
    assert by_name["termination"].per_second is False
    assert all(t.per_second for t in cfg.terms if t.name != "termination")
    again = parse_reward_config(cfg.to_dict(), "saved")
    assert again.terms == cfg.terms
    data = cfg.to_dict()
    data["terms"]["termination"]["per_second"] = "no"
    with pytest.raises(BrachiaError, match="r.yaml: term 'termination': field 'per_second': "
                                           "must be true or false, got 'no'"):
        parse_reward_config(data, "r.yaml")
