"""Built-in reward terms (entry-point group ``brachia.rewards``): the paper's Table III.

A term is a plain function ``term(env, **params) -> Tensor[num_envs]`` (float32) that returns
the *unweighted* value. The reward manager multiplies it by the weight from the reward config
and by dt; the sign lives in the weight, so penalties return positive magnitudes here and get
negative weights there (Table III, both weight stages).

The four ``r_pos = f(cos θ, ℓ̃)`` variants of the ablation (paper §IV, Fig. "fields") are also
exposed as pure functions of tensors (``r_pos_distance`` ... ``r_pos_additive``, collected in
:data:`R_POS_FIELDS`) so the same formulas can be drawn as reward fields.

The terms only read tensors the task has already computed on ``env``; shapes are
``N = num_envs``, hands are indexed 0 = left, 1 = right, joints in the robot's joint order.
"""

from __future__ import annotations

import torch

from brachia_cli.errors import BrachiaError

#: coefficient of the ℓ̃² penalty in r_pos (a) and (d); paper §IV: ``cos θ − 0.25 ℓ̃²``
DISTANCE_PENALTY = 0.25


def _as_float(x: torch.Tensor) -> torch.Tensor:
    return x.to(torch.float32)


def _limit_like(limit, ref: torch.Tensor) -> torch.Tensor:
    """A per-joint limit (float or (J,) tensor) as a tensor on ``ref``'s device and dtype."""
    return torch.as_tensor(limit, dtype=ref.dtype, device=ref.device)


# --------------------------------------------------------------------------------------------
# r_pos = f(cos θ, ℓ̃): pure fields (paper Eq. (2)-(4), §IV ablation)
# --------------------------------------------------------------------------------------------


def r_pos_distance(cos_theta: torch.Tensor, dist_norm: torch.Tensor) -> torch.Tensor:
    """(a) distance only: ``f = 1 − 0.25 ℓ̃²``.

    Paper Fig. "fields"(a); ``cos θ`` is ignored (it only sets the output shape by
    broadcasting). Maximum 1 at the target, isotropic, so the target bar may be approached
    from below, which the paper reports as the failure mode of this variant.
    """
    cos_theta, dist_norm = torch.broadcast_tensors(cos_theta, dist_norm)
    return 1.0 - DISTANCE_PENALTY * dist_norm.square()


def r_pos_direction(cos_theta: torch.Tensor, dist_norm: torch.Tensor) -> torch.Tensor:
    """(b) direction only: ``f = cos θ``.

    Paper Fig. "fields"(b); ``ℓ̃`` is ignored. No incentive to get closer along the approach
    ray, the weakest variant in the paper's ablation.
    """
    cos_theta, dist_norm = torch.broadcast_tensors(cos_theta, dist_norm)
    return cos_theta.clone()


def r_pos_multiplicative(cos_theta: torch.Tensor, dist_norm: torch.Tensor) -> torch.Tensor:
    """(c) multiplicative coupling: ``f = max(cos θ, 0) · (1 − ℓ̃)``.

    Paper Fig. "fields"(c). Positive only when the hand is closer than the previous waypoint
    was (ℓ̃ < 1) *and* on the approach side (cos θ > 0): the paper's "narrow positive
    region". Zero behind the target, negative (growing linearly) farther than ℓ̃ = 1 on the
    approach side. Never exceeds 1 since cos θ ≤ 1 and ℓ̃ ≥ 0.
    """
    return cos_theta.clamp(min=0.0) * (1.0 - dist_norm)


def r_pos_additive(cos_theta: torch.Tensor, dist_norm: torch.Tensor) -> torch.Tensor:
    """(d) additive: ``f = cos θ − 0.25 ℓ̃²`` (the paper's choice, §IV).

    Paper Fig. "fields"(d): the direction term plus a smooth penalty that grows with the
    distance to the target, guiding the hand from anywhere. Bounded above by 1.
    """
    return cos_theta - DISTANCE_PENALTY * dist_norm.square()


# --------------------------------------------------------------------------------------------
# WGRL terms (paper Eq. (1), Table III rows "WGRL (Position/Progress/Success)")
# --------------------------------------------------------------------------------------------


def wgrl_position_distance(env) -> torch.Tensor:
    """WGRL (Position), variant (a) ``wgrl-a``: ``1 − 0.25 ℓ̃²``. Table III row 1."""
    wp = env.waypoints
    return _as_float(r_pos_distance(wp.cos_theta, wp.dist_norm))


def wgrl_position_direction(env) -> torch.Tensor:
    """WGRL (Position), variant (b) ``wgrl-b``: ``cos θ``. Table III row 1."""
    wp = env.waypoints
    return _as_float(r_pos_direction(wp.cos_theta, wp.dist_norm))


def wgrl_position_multiplicative(env) -> torch.Tensor:
    """WGRL (Position), variant (c) ``wgrl-c``: ``max(cos θ, 0)(1 − ℓ̃)``. Table III row 1."""
    wp = env.waypoints
    return _as_float(r_pos_multiplicative(wp.cos_theta, wp.dist_norm))


def wgrl_position_additive(env) -> torch.Tensor:
    """WGRL (Position), variant (d) ``wgrl-d``: ``cos θ − 0.25 ℓ̃²``. Table III row 1."""
    wp = env.waypoints
    return _as_float(r_pos_additive(wp.cos_theta, wp.dist_norm))


def wgrl_progress(env, lo: float = -0.1, hi: float = 0.1) -> torch.Tensor:
    """WGRL (Progress): ``r_prog = clip(ℓ̃_{t−1} − ℓ̃_t, −0.1, 0.1)``. Paper Eq. (5), row 2.

    ``env.waypoints.progress`` (N,) is the decrease of ℓ̃ measured against the same target
    waypoint, so the jump of ℓ̃ when the target advances is not counted as (negative)
    progress.
    """
    return _as_float(env.waypoints.progress.clamp(min=lo, max=hi))


def wgrl_success(env) -> torch.Tensor:
    """WGRL (Success): ``r_succ = 𝕀{target waypoint advanced this step}``. Row 3."""
    return _as_float(env.waypoints.advanced)


# --------------------------------------------------------------------------------------------
# task terms (Table III)
# --------------------------------------------------------------------------------------------


def reach(env) -> torch.Tensor:
    """``𝕀{the reach counts this step}``: the reaching hook has held the target bar for
    ``reach_hold_steps``. Not a Table III row: the event that ``bars_reached`` counts, as
    r_succ is for a waypoint, so that seating the hook pays when it happens and not only
    over the rest of the episode (a reward file gives it ``per_second: false``)."""
    return _as_float(env.reached)


def torso_ahead(env, span: float = 0.4) -> torch.Tensor:
    """``clip(d, 0, span) / span``: d, how far (m) the torso is ahead of the support bar
    along its forward axis. Not a Table III row. Hanging from one bar, the body's centre
    of mass settles below it, so the torso is ahead only at the forward end of a swing,
    or to stay, once the reaching hook holds the next bar (where a reach leaves it about
    half a bar interval ahead); after the reach the support bar is the next one and d
    starts again from behind. Rocking the torso on its shoulders moves it a few cm; a
    swing moves it tens of cm: the term pays the swing that carries the hand, which a
    still robot needs (lab/follower.md: 28 cm short of w4)."""
    if not span > 0:
        raise BrachiaError(f"reward term torso_ahead: params.span {span!r} must be > 0 (m)")
    n = torch.arange(env.num_envs, device=env.base_pos.device)
    centre = env.bar_centre[n, env.support_bar]
    ahead = ((env.base_pos - centre) * env.bar_forward[n, env.support_bar]).sum(-1)
    return _as_float(ahead.clamp(0.0, span) / span)


def hand_spacing(env, min_m: float = 0.25) -> torch.Tensor:
    """``clip((min_m − s) / min_m, 0, 2)``: s, how far (m) the left hook is left of the
    right one along the support bar's axis. Not a Table III row. The robot hangs with
    its hooks 36-38 cm apart; on flat400 the shipped policy's hands drew together, to
    15 cm or less in 8 of 10 trials and crossed in 5 (lab/stalls_flat400.md).
    0 while the hands are ``min_m`` apart or more; 1 with the hooks side by side, 2 (the
    cap) with them crossed by ``min_m``. Measured at 1 per second in a fine-tune
    (wgrl10-spacing-s0, lab/training.md): the hooks still crossed, no gain."""
    if not min_m > 0:
        raise BrachiaError(f"reward term hand_spacing: params.min_m {min_m!r} must be > 0 (m)")
    n = torch.arange(env.num_envs, device=env.hook_pos.device)
    axis = env.bar_axis[n, env.support_bar]
    spacing = ((env.hook_pos[:, 0] - env.hook_pos[:, 1]) * axis).sum(-1)
    return _as_float(((min_m - spacing) / min_m).clamp(0.0, 2.0))


def support_grasp(env) -> torch.Tensor:
    """Support-Hand Grasp: ``𝕀{support-hand grasp}``. Table III row 4.

    ``env.hook_engaged`` (N, 2) bool read at ``env.support_hand`` (N,) long (0 left, 1 right).
    """
    engaged = env.hook_engaged.gather(1, env.support_hand.long().unsqueeze(1)).squeeze(1)
    return _as_float(engaged)


def bars_reached(env) -> torch.Tensor:
    """Bars Reached: ``N_bar``, bars reached since the episode start. Table III row 5."""
    return _as_float(env.bars_reached)


def mechanical_energy(env, e_ref: float | None = None, scale: float = 1.0) -> torch.Tensor:
    """Mechanical Energy: ``−((e − e_ref) / scale)² + 0.5``. Table III row 6 (2nd stage only).

    ``e = env.torso_energy`` (N,) J: base-link kinetic energy from its linear velocity plus
    potential energy relative to the bar height (paper §III-D). ``e_ref`` defaults to
    ``env.energy_reference`` (the robot's stable dual-hand suspension value; −72 J in the
    paper). ``scale`` (J) is 1 for the paper's formula; positive within ``scale/√2`` of e_ref.
    """
    if e_ref is None:
        e_ref = env.energy_reference
    err = (env.torso_energy - e_ref) / scale
    return _as_float(0.5 - err.square())


def hook_orientation(env) -> torch.Tensor:
    """Hook Orientation: ``Σ_hands (φ_hook² + ψ_hook²)``. Table III row 7.

    ``env.hook_roll_yaw`` (N, 2 hands, 2 = roll, yaw) rad: the hooks' tilt out of the
    sagittal plane.
    """
    return _as_float(env.hook_roll_yaw.square().sum(dim=(1, 2)))


def hook_lin_vel(env, hands: str = "both") -> torch.Tensor:
    """Hook Lin. Vel.: ``Σ_hands ‖v_hook‖²``. Table III row 8. ``env.hook_vel`` (N, 2, 3).

    ``hands``: ``"both"`` (the paper's row read literally) or ``"support"``, the hook on
    the bar only: a reaching hand swings at 1-2 m/s, so on both hands the term taxes the
    reach itself (docs/wgrl.md, "What the reward pays for letting go").
    """
    if hands == "both":
        return _as_float(env.hook_vel.square().sum(dim=(1, 2)))
    if hands != "support":
        raise BrachiaError(f"reward term hook_lin_vel: params.hands {hands!r} is not "
                           "'both' or 'support'")
    n = torch.arange(env.num_envs, device=env.hook_vel.device)
    return _as_float(env.hook_vel[n, env.support_hand.long()].square().sum(dim=1))


def base_position(env) -> torch.Tensor:
    """Base Position: ``y_base²``, lateral offset (m) of the torso from the course line. Row 9."""
    return _as_float(env.base_lateral.square())


def base_orientation(env) -> torch.Tensor:
    """Base Orientation: ``θ_base²``, ``env.base_tilt`` (N,) rad off the sagittal plane. Row 10."""
    return _as_float(env.base_tilt.square())


def base_lin_vel(env) -> torch.Tensor:
    """Base Lin. Vel.: ``‖v_base‖²``, ``env.base_lin_vel`` (N, 3). Table III row 11."""
    return _as_float(env.base_lin_vel.square().sum(dim=1))


def base_ang_vel(env) -> torch.Tensor:
    """Base Ang. Vel.: ``‖ω_base‖²``, ``env.base_ang_vel`` (N, 3). Table III row 12."""
    return _as_float(env.base_ang_vel.square().sum(dim=1))


def joint_torques(env) -> torch.Tensor:
    """Joint Torques: ``‖τ‖²``, ``env.tau`` (N, J). Table III row 13."""
    return _as_float(env.tau.square().sum(dim=1))


def joint_acc(env) -> torch.Tensor:
    """Joint Acceleration: ``‖q̈‖²``, ``env.qdd`` (N, J). Table III row 14."""
    return _as_float(env.qdd.square().sum(dim=1))


def joint_pos_limit(env, soft_ratio: float = 1.0, joints: list[str] | None = None
                    ) -> torch.Tensor:
    """Joint Pos. Limit: ``Σ_j |q − clip(q, q_min, q_max)|``. Table III row 15.

    ``q_min, q_max``: the middle of ``env.q_lower``/``env.q_upper`` (J,) ± ``soft_ratio``
    × half the range. The default 1 is the paper's clip at the real limits; a reward file
    may ask for soft limits inside them (e.g. 0.95, Legged Gym's ``soft_dof_pos_limit``),
    which also penalises the wrist rotation that detaches the hook (docs/wgrl.md).
    ``joints``: the sum over these joints only (names of ``env.robot.joint_names``; None =
    every joint), so that a second term may hold some joints to a softer limit, e.g. the
    shoulder rolls the still two-hook hang sits at both ends of (lab/gap.md).
    """
    if not 0.0 < soft_ratio <= 1.0:
        raise BrachiaError(f"reward term joint_pos_limit: params.soft_ratio {soft_ratio!r} "
                           "must lie in (0, 1]")
    q = env.q  # (N, J)
    lower = _limit_like(env.q_lower, q)
    upper = _limit_like(env.q_upper, q)
    mid = 0.5 * (lower + upper)
    half = 0.5 * soft_ratio * (upper - lower)
    soft_lo, soft_hi = mid - half, mid + half
    excess = (q - q.clamp(min=soft_lo, max=soft_hi)).abs()
    if joints is not None:
        excess = excess[:, _joint_columns(env, joints, "joint_pos_limit")]
    return _as_float(excess.sum(dim=1))


def _joint_columns(env, joints, term: str) -> list[int]:
    """The columns of ``joints`` (names) in ``env.robot.joint_names``; an unknown name,
    or none at all, is an error naming the term."""
    names = list(env.robot.joint_names)
    if isinstance(joints, str) or not joints:
        raise BrachiaError(f"reward term {term}: params.joints must be a non-empty list of "
                           f"joint names, got {joints!r}")
    unknown = [j for j in joints if j not in names]
    if unknown:
        raise BrachiaError(f"reward term {term}: params.joints {unknown} are not joints of "
                           f"robot {env.robot.name!r} ({', '.join(names)})")
    return [names.index(j) for j in joints]


def joint_vel_limit(env, ratio: float = 0.9) -> torch.Tensor:
    """Joint Vel. Limits: ``Σ_j clip(|q̇| − 0.9 q̇_max, 0, 1)``. Table III row 16.

    |q̇| is ``env.rule_speed()`` (N, J) where the env has it (the task's
    ``joint_speed``: at the policy step, or the peak over its physics steps), else
    ``env.qd``; ``env.qd_limit`` (J,) rad/s; the per-joint excess saturates at 1.
    """
    speed = env.rule_speed() if hasattr(env, "rule_speed") else env.qd.abs()
    excess = speed - ratio * _limit_like(env.qd_limit, speed)
    return _as_float(excess.clamp(min=0.0, max=1.0).sum(dim=1))


def joint_torque_limit(env, ratio: float = 0.9) -> torch.Tensor:
    """Joint Torque Limit: ``Σ_j clip(|τ| − 0.9 τ_max, 0, ∞)``. Table III row 17.

    ``env.tau`` (N, J), ``env.tau_limit`` (J,) N·m.
    """
    tau = env.tau
    excess = tau.abs() - ratio * _limit_like(env.tau_limit, tau)
    return _as_float(excess.clamp(min=0.0).sum(dim=1))


def action_rate(env) -> torch.Tensor:
    """Action Rate: ``‖a_{t−1} − a_t‖²``, ``env.actions``/``env.last_actions`` (N, J). Row 18."""
    return _as_float((env.actions - env.last_actions).square().sum(dim=1))


def forearm_collision(env) -> torch.Tensor:
    """Forearm Col.: ``Σ_hands 𝕀{forearm collision}``, ``env.forearm_touch`` (N, 2). Row 19."""
    return _as_float(env.forearm_touch.sum(dim=1))


def reaching_hand_collision(env) -> torch.Tensor:
    """Reaching-Hand Col.: ``𝕀{reaching hand touches a bar other than the target}``. Row 20.

    ``env.hook_touch`` (N, 2) bool and ``env.hook_bar`` (N, 2) long (bar touched or held, −1
    none) read at ``env.reaching_hand`` (N,); compared with ``env.target_bar`` (N,). Touching
    the target bar is the goal, not a collision; hitting the support-hand bar or any other
    one (e.g. while passing beneath it, waypoints w2-w3) is.
    """
    hand = env.reaching_hand.long().unsqueeze(1)  # (N, 1)
    touching = env.hook_touch.gather(1, hand).squeeze(1)
    bar = env.hook_bar.gather(1, hand).squeeze(1)
    return _as_float(touching & (bar != env.target_bar))


def termination(env) -> torch.Tensor:
    """Termination: ``𝕀{end in failure}``, ``env.terminated`` (N,), time-outs excluded. Row 21."""
    return _as_float(env.terminated)


#: the r_pos fields by their entry-point name, for drawing the paper's Fig. "fields"
R_POS_FIELDS = {
    "wgrl-a": r_pos_distance,
    "wgrl-b": r_pos_direction,
    "wgrl-c": r_pos_multiplicative,
    "wgrl-d": r_pos_additive,
}
