"""Built-in termination terms (entry-point group ``brachia.terminations``).

A term is a plain function ``term(env, **params) -> BoolTensor[num_envs]``: True where the
episode ends this step (mjlab's and Isaac Lab's termination terms). Whether such an end is
a failure (the termination penalty, no bootstrap) or a time-out (a truncation whose value
PPO bootstraps) is the term config's ``time_out`` flag, not the function's; which terms
run, with which params, the task config decides (:mod:`brachia_cli.task.terminations`).

The terms only read tensors the task has already computed on ``env``: ``N = num_envs``.
"""

from __future__ import annotations

from functools import cache

import torch

from brachia_cli.envelope import envelope_path, load_envelope


def fall(env, drop_m: float) -> torch.Tensor:
    """The torso more than ``drop_m`` (m) below the support bar's axis: fallen
    (``TaskConfig.fall_drop``)."""
    n = torch.arange(env.num_envs)
    bar_z = env.bar_centre[n, env.support_bar, 2]  # (N,)
    return env.base_pos[:, 2] < bar_z - drop_m


def no_contact(env, steps: int) -> torch.Tensor:
    """Neither hook has touched a bar for ``steps`` policy steps: fallen
    (``TaskConfig.no_contact_steps``). ``env.no_contact_steps`` (N,) counts them."""
    return env.no_contact_steps >= steps


def non_finite(env) -> torch.Tensor:
    """The torso's position is not finite: the physics blew up, counted as a fall."""
    return ~torch.isfinite(env.base_pos).all(dim=1)


def phase_timeout(env, timeout_s: float) -> torch.Tensor:
    """The reaching phase has not reached its bar ``timeout_s`` after it began (a reset
    or the last reach): the reach's deadline (``TaskConfig.phase_timeout_s``)."""
    return env.phase_steps >= int(round(timeout_s / env.dt))


def _settled(env, settle_s: float) -> torch.Tensor:
    """(N,) the episode is at least ``settle_s`` old: a reset's pose kicks a joint past
    its limit in its first steps, which deploy, starting still, never has."""
    return env.episode_length_buf >= int(round(settle_s / env.dt))


def overspeed(env, ratio: float, settle_s: float = 0.0) -> torch.Tensor:
    """A joint faster than ``ratio`` times its motor's speed limit, as deploy's velocity
    rule stops the robot (``TaskConfig.overspeed_ratio``); the speed is
    ``env.rule_speed()`` (N, J), the limit ``env.qd_limit`` (J,). Not before the episode
    is ``settle_s`` old."""
    fast = (env.rule_speed() > ratio * env.qd_limit).any(dim=1)
    return _settled(env, settle_s) & fast


def tilt(env, limit_deg: float, settle_s: float = 0.0) -> torch.Tensor:
    """The torso tilted from upright by more than ``limit_deg`` degrees
    (``TaskConfig.tilt_limit_deg``; the upright limit deploy used to stop on). Not before
    the episode is ``settle_s`` old."""
    return _settled(env, settle_s) & (env.torso_tilt_deg() > limit_deg)


@cache
def _envelope(path):
    return load_envelope(path)


def envelope(env, rules: tuple[str, ...] = ("angular_rate", "joint_speed", "joint_position"),
             settle_s: float = 0.0) -> torch.Tensor:
    """The robot's safety envelope (its ``envelope.yaml``, as deploy stops on it): the
    torso's angular rate, a joint faster than its motor's limit (``env.rule_speed()``) or
    past its range by the envelope's margin. Off unless listed in ``TaskConfig.
    terminations``; ``rules`` picks which (the free-fall rule needs the accelerometer's
    filtered history and is eval's and deploy's only). Not before ``settle_s``."""
    e = _envelope(envelope_path(env.robot))
    out = torch.zeros(env.num_envs, dtype=torch.bool)
    if "angular_rate" in rules:
        out |= env.ang_vel_b.norm(dim=-1) > e["angular_rate"].threshold
    if "joint_speed" in rules:
        out |= (env.rule_speed() > e["joint_speed"].threshold * env.qd_limit).any(dim=1)
    if "joint_position" in rules:
        margin = e["joint_position"].threshold
        lower = torch.as_tensor(env.robot.lower, dtype=env.q.dtype) - margin
        upper = torch.as_tensor(env.robot.upper, dtype=env.q.dtype) + margin
        out |= ((env.q < lower) | (env.q > upper)).any(dim=1)
    return _settled(env, settle_s) & out


def time_out(env) -> torch.Tensor:
    """The episode has lasted ``env.max_episode_length`` steps (``TaskConfig.episode_s``)."""
    return env.episode_length_buf >= env.max_episode_length


def course_done(env) -> torch.Tensor:
    """The last bar of the env's course has been reached: no target bar is left."""
    return env.target_bar >= env.num_bars
