"""Termination terms of the example plugin.

A brachia termination term has the shape of an Isaac Lab / mjlab termination term: a plain
function ``term(env, **params) -> BoolTensor[num_envs]``, True where the episode ends this
step. Whether an end is a failure or a time-out is set where the term is listed (the task
config's ``terminations``), not here.
"""

from __future__ import annotations

import math

import torch

from brachia_example_reward.terms import torso_upright


def torso_flipped(env, limit_deg: float = 90.0) -> torch.Tensor:
    """The torso tilted more than ``limit_deg`` degrees from vertical, (num_envs,) bool,
    read from ``env.base_quat`` as :func:`~brachia_example_reward.terms.torso_upright`
    reads it (the heading does not count)."""
    return torso_upright(env).sqrt() > math.radians(limit_deg)
