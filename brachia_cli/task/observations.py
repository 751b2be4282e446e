"""Observation terms shared by the task and the deploy loop (the paper's Tables I-II).

The actor's 27 numbers come from signals the real robot has: the torso IMU (angular
velocity, gravity direction), joint encoders and the operator's phase command. The
deploy loop calls :func:`actor_observation` with the same arguments from hardware.
"""

from __future__ import annotations

import torch

ACTOR_LAYOUT = (("base_ang_vel", 3), ("projected_gravity", 3), ("q", 10), ("qd", 10),
                ("phase", 1))
ACTOR_DIM = sum(n for _, n in ACTOR_LAYOUT)  # 27

Q_HISTORY, IMU_HISTORY, NEAREST_BARS = 3, 8, 5
CRITIC_LAYOUT = (
    ("q_history", Q_HISTORY * 10),
    ("qd_history", Q_HISTORY * 10),
    ("tracking_error_history", Q_HISTORY * 10),
    ("imu_history", IMU_HISTORY * 6),
    ("hook_contact", 2),
    ("hook_force", 6),
    ("friction", 1),
    ("hook_position", 6),
    ("nearest_bars", NEAREST_BARS * 6),  # centre (3), yaw, length, diameter; torso frame
    # simulation only (TaskConfig.critic_waypoints): target index / 5, p_ref - p (s, z)
    # in the support bar's plane, l~; last, so a critic without it is the prefix
    ("waypoint", 4),
)
CRITIC_DIM = sum(n for _, n in CRITIC_LAYOUT)  # 187
CRITIC_WAYPOINT_DIM = dict(CRITIC_LAYOUT)["waypoint"]


def critic_dim(waypoints: bool = True) -> int:
    """Entries of the critic group: 187 with the waypoint target, 183 without."""
    return CRITIC_DIM if waypoints else CRITIC_DIM - CRITIC_WAYPOINT_DIM


def quat_to_rot(q: torch.Tensor) -> torch.Tensor:
    """(..., 4) w x y z -> (..., 3, 3)."""
    w, x, y, z = q.unbind(-1)
    return torch.stack(
        [
            torch.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            torch.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            torch.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def imu_signals(base_quat: torch.Tensor, base_ang_vel_world: torch.Tensor,
                base_rot: torch.Tensor | None = None):
    """Torso-frame angular velocity (N, 3) and gravity direction (N, 3); ``base_rot``
    (N, 3, 3) is the torso's rotation when the caller has it already."""
    R = quat_to_rot(base_quat) if base_rot is None else base_rot
    ang_vel = torch.einsum("nji,nj->ni", R, base_ang_vel_world)
    down = torch.tensor([0.0, 0.0, -1.0], dtype=R.dtype, device=R.device)
    gravity = torch.einsum("nji,j->ni", R, down)
    return ang_vel, gravity


def actor_observation(ang_vel_b, gravity_b, q, qd, phase) -> torch.Tensor:
    """(N, 27): torso angular velocity, gravity in the torso frame, q, q-dot, phase s.

    ``phase``: 0 while the left hand reaches, 1 while the right hand reaches.
    """
    return torch.cat([ang_vel_b, gravity_b, q, qd, phase.reshape(-1, 1).to(q.dtype)], dim=-1)
