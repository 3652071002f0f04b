"""The robot base frame: x forward, y left, z up, origin on the floor under the base centre."""

from __future__ import annotations

import mujoco
import numpy as np


def base_rotation(yaw: float) -> np.ndarray:
    """(3, 3) rotation of the base frame in the world (about z by ``yaw``)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def world_to_base(points: np.ndarray, base_pose: np.ndarray) -> np.ndarray:
    """World points (..., 3) in the frame of a base at ``base_pose`` (3,) = x, y, yaw in the world."""
    x, y, yaw = (float(v) for v in base_pose)
    rel = np.asarray(points, dtype=np.float64) - np.array([x, y, 0.0])
    return rel @ base_rotation(yaw)  # row vectors: R^T p


def quat_to_matrix(q: np.ndarray | tuple[float, ...] | list[float]) -> np.ndarray:
    """(3, 3) rotation of a unit quaternion (4,) wxyz (MuJoCo's order; not normalised here)."""
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(q, dtype=np.float64))
    return m.reshape(3, 3)
