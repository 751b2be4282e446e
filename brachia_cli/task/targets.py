"""The bound on each joint target's step (``TaskConfig.target_speed_ratio``): the one
definition the env and deploy share."""

from __future__ import annotations

import numpy as np
import torch


def max_target_step(ratio: float, velocity_limit, dt: float) -> np.ndarray | None:
    """(J,) the most a joint's target may move in one policy step (rad): ``ratio`` x its
    motor's speed limit x ``dt``; None when the bound is off (``ratio`` 0)."""
    if ratio <= 0:
        return None
    return ratio * np.asarray(velocity_limit, dtype=np.float64) * dt


def bound_target_step(target, previous, max_step):
    """``target`` moved from ``previous`` by at most ``max_step`` in each joint (torch
    tensors or numpy arrays, as given). With both inside the joint limits, so is the
    result."""
    if isinstance(target, torch.Tensor):
        return torch.max(torch.min(target, previous + max_step), previous - max_step)
    return np.maximum(np.minimum(target, previous + max_step), previous - max_step)
