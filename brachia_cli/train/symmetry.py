"""Left/right mirror augmentation for rsl-rl's symmetry extension (``--symmetry``).

Mirroring about the robot's sagittal (xz) plane swaps the arms; rotations about x and z
change sign (shoulder roll, shoulder yaw), rotations about y do not (pitch joints); a
vector's y component changes sign; the phase command swaps (0 <-> 1). The paper leaves
the left/right asymmetry of its policy as future work; this is that experiment.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict

from brachia_cli.task.observations import CRITIC_LAYOUT, IMU_HISTORY, NEAREST_BARS, Q_HISTORY

# per joint in SPEC order: index of the mirrored joint and the sign
_SWAP = torch.tensor([5, 6, 7, 8, 9, 0, 1, 2, 3, 4])
_SIGN = torch.tensor([-1.0, 1.0, -1.0, 1.0, 1.0] * 2)
_VEC = torch.tensor([1.0, -1.0, 1.0])  # a polar vector (position, force, gravity)
_AXIAL = torch.tensor([-1.0, 1.0, -1.0])  # an axial vector (angular velocity)


def mirror_joints(x: torch.Tensor) -> torch.Tensor:
    """(..., 10) joint quantities of the mirrored robot."""
    return x[..., _SWAP] * _SIGN


def mirror_actor(obs: torch.Tensor) -> torch.Tensor:
    ang, grav, q, qd, phase = obs.split([3, 3, 10, 10, 1], dim=-1)
    return torch.cat([ang * _AXIAL, grav * _VEC, mirror_joints(q), mirror_joints(qd),
                      1.0 - phase], -1)


def mirror_critic(obs: torch.Tensor) -> torch.Tensor:
    """(N, 187) or (N, 183): the critic group with or without the waypoint target (its
    last 4 entries: index, p_ref - p in the sagittal plane, l~; all mirror-invariant)."""
    n = obs.shape[0]
    sizes = [size for _, size in CRITIC_LAYOUT]
    if obs.shape[-1] == sum(sizes[:-1]):
        sizes = sizes[:-1]  # saved with critic_waypoints off
    elif obs.shape[-1] != sum(sizes):
        raise ValueError(f"critic observation has {obs.shape[-1]} entries, expected "
                         f"{sum(sizes)} or {sum(sizes[:-1])}")
    qh, qdh, eh, imu, contact, force, friction, hooks, bars, *waypoint = obs.split(sizes, -1)
    hist = lambda h: mirror_joints(h.reshape(n, Q_HISTORY, 10)).reshape(n, -1)  # noqa: E731
    imu = imu.reshape(n, IMU_HISTORY, 2, 3) * torch.stack([_AXIAL, _VEC])
    pair = lambda v: (v.reshape(n, 2, 3).flip(1) * _VEC).reshape(n, 6)  # noqa: E731
    bars = bars.reshape(n, NEAREST_BARS, 6) * torch.tensor([1.0, -1.0, 1.0, -1.0, 1.0, 1.0])
    return torch.cat([hist(qh), hist(qdh), hist(eh), imu.reshape(n, -1), contact.flip(1),
                      pair(force), friction, pair(hooks), bars.reshape(n, -1), *waypoint], -1)


def mirror_augmentation(env=None, obs: TensorDict | None = None, actions=None):
    """rsl-rl ``data_augmentation_func``: originals followed by their mirror images."""
    out_obs = None
    if obs is not None:
        out_obs = TensorDict(
            {"policy": torch.cat([obs["policy"], mirror_actor(obs["policy"])]),
             "critic": torch.cat([obs["critic"], mirror_critic(obs["critic"])])},
            batch_size=[2 * obs.batch_size[0]],
        )
    out_actions = None if actions is None else torch.cat([actions, mirror_joints(actions)])
    return out_obs, out_actions
