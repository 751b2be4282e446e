"""Rotations as numpy arrays, quaternions (w, x, y, z) scalar first.

The lowest floor of the house: the robot's kinematics, the engines, the task's traces and
the deploy log all read orientations through these two functions.
"""

from __future__ import annotations

import numpy as np


def quat_from_rot_batch(R: np.ndarray) -> np.ndarray:
    """(M, 3, 3) -> (M, 4) w x y z (Shepperd's method, vectorised)."""
    m = R.shape[0]
    q = np.empty((m, 4))
    tr = R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2]
    w = np.sqrt(np.maximum(0.0, 1.0 + tr)) / 2
    x = np.sqrt(np.maximum(0.0, 1.0 + R[:, 0, 0] - R[:, 1, 1] - R[:, 2, 2])) / 2
    y = np.sqrt(np.maximum(0.0, 1.0 - R[:, 0, 0] + R[:, 1, 1] - R[:, 2, 2])) / 2
    z = np.sqrt(np.maximum(0.0, 1.0 - R[:, 0, 0] - R[:, 1, 1] + R[:, 2, 2])) / 2
    q[:, 0] = w
    q[:, 1] = np.copysign(x, R[:, 2, 1] - R[:, 1, 2])
    q[:, 2] = np.copysign(y, R[:, 0, 2] - R[:, 2, 0])
    q[:, 3] = np.copysign(z, R[:, 1, 0] - R[:, 0, 1])
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def quat_to_rot(q: np.ndarray) -> np.ndarray:
    """(..., 4) w x y z -> (..., 3, 3)."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )
