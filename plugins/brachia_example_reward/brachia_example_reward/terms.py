"""Reward terms of the example plugin.

A brachia reward term has the shape of an Isaac Lab ``RewardTermCfg.func``: a plain function
``term(env, **params) -> Tensor[num_envs]``. The reward manager multiplies it by the weight
of the current stage (and by dt), so the term itself returns an unweighted, unsigned value:
give a penalty a negative weight in the reward config.
"""

from __future__ import annotations

import torch


def torso_upright(env, **params) -> torch.Tensor:
    """Squared tilt of the torso from vertical, θ² (rad²), (num_envs,).

    θ is the angle between the torso's z-axis and the world's z-axis, from
    ``env.base_quat`` (num_envs, 4), w-x-y-z. Yaw does not count: 0 when upright whatever
    the heading, π² upside down. Use it with a negative weight to keep the torso upright.
    The quaternion need not be normalized. The term takes no parameters.
    """
    if params:
        raise TypeError(f"torso_upright takes no params, got {sorted(params)}")
    w, x, y, z = env.base_quat.unbind(dim=-1)  # each (num_envs,)
    # third column of the rotation matrix (the torso z-axis in world), times |q|²;
    # atan2 of its horizontal and vertical parts is the tilt, well-conditioned near 0 and
    # independent of the quaternion's norm
    horizontal = torch.hypot(2.0 * (x * z + w * y), 2.0 * (y * z - w * x))
    vertical = w * w - x * x - y * y + z * z
    tilt = torch.atan2(horizontal, vertical)
    return tilt.square()
