"""Geometric augmentation of memory records: a rotation about the vertical axis and a translation.

A transform ``g = (yaw, t)`` acts in the robot base frame (z up) as ``p -> R_z(yaw) p + t`` on points.
Applied consistently to one record:

* cloud (N, 3) and grasp position (3,): points, ``R p + t``;
* grasp orientation (quaternion wxyz): ``R_grasp -> R R_grasp``;
* actions (T, 10): deltas are vectors, rotated and never translated: the end-effector translation
  ``a[0:3] -> R a[0:3]``, the rotation vector ``a[3:6] -> R a[3:6]`` (``R exp([r]) R^T = exp([R r])``,
  so a left-applied rotation keeps its meaning), the base twist ``(vx, vy) -> R_2 (vx, vy)`` with
  ``dyaw`` unchanged (the SE(2) exponential commutes with planar rotations), the gripper unchanged.

The deltas are exactly consistent with the cloud when the motion starts from a pose the augmentation
also moved, which is the case of post-grasp actions (they start at the grasp): integrating the rotated
deltas from the moved grasp gives the moved path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class AugmentConfig:
    """Ranges of the random transforms (uniform). Not in the paper; sized to the robot's viewpoint spread
    after a navigation segment (a few cm to ~15 cm, ~15 degrees)."""

    max_yaw: float = 0.3  # rad, about the base frame's vertical axis
    max_xy: float = 0.12  # m, translation in x and y
    max_z: float = 0.02  # m, translation in z

    def sample(self, rng: np.random.Generator) -> Transform:
        return Transform(
            float(rng.uniform(-self.max_yaw, self.max_yaw)),
            np.array(
                [
                    rng.uniform(-self.max_xy, self.max_xy),
                    rng.uniform(-self.max_xy, self.max_xy),
                    rng.uniform(-self.max_z, self.max_z),
                ]
            ),
        )


@dataclass(frozen=True)
class Transform:
    """``p -> R_z(yaw) p + translation``, base frame."""

    yaw: float
    translation: np.ndarray  # (3,) m

    @property
    def rotation(self) -> np.ndarray:
        return yaw_matrix(self.yaw)

    def inverse(self) -> Transform:
        r = self.rotation
        return Transform(-self.yaw, -(r.T @ np.asarray(self.translation, dtype=np.float64)))

    def compose(self, other: Transform) -> Transform:
        """``self ∘ other``: apply ``other`` first."""
        return Transform(self.yaw + other.yaw, self.rotation @ other.translation + self.translation)


def yaw_matrix(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# -- quaternions (wxyz, as MuJoCo) ---------------------------------------------------------------------


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(4,) wxyz (normalised here) -> (3, 3)."""
    w, x, y, z = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """(3, 3) rotation -> (4,) wxyz with w >= 0 (Shepperd's method)."""
    m = np.asarray(m, dtype=np.float64)
    tr = np.trace(m)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s])
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(max(1.0 + m[i, i] - m[j, j] - m[k, k], 1e-12))
        q = np.zeros(4)
        q[0] = (m[k, j] - m[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + k] = (m[k, i] + m[i, k]) / s
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


# -- applying a transform ------------------------------------------------------------------------------


def transform_points(g: Transform, points: np.ndarray) -> np.ndarray:
    """(..., 3) points -> (..., 3), dtype kept."""
    p = np.asarray(points)
    out = p.astype(np.float64) @ g.rotation.T + g.translation
    return out.astype(p.dtype if np.issubdtype(p.dtype, np.floating) else np.float64)


def transform_pose(g: Transform, pose: np.ndarray) -> np.ndarray:
    """(7,) xyz + quaternion wxyz -> (7,)."""
    pose = np.asarray(pose, dtype=np.float64)
    pos = g.rotation @ pose[:3] + g.translation
    return np.concatenate([pos, matrix_to_quat(g.rotation @ quat_to_matrix(pose[3:]))])


def transform_actions(g: Transform, actions: np.ndarray) -> np.ndarray:
    """(T, 10) action vectors -> (T, 10): deltas rotated (see the module docstring), never translated."""
    a = np.array(actions, dtype=np.float64, copy=True).reshape(-1, 10)
    r = g.rotation
    a[:, 0:3] = a[:, 0:3] @ r.T
    a[:, 3:6] = a[:, 3:6] @ r.T
    a[:, 6:8] = a[:, 6:8] @ r[:2, :2].T
    return a


def augment(
    g: Transform, cloud: np.ndarray, grasp: np.ndarray | None, actions: np.ndarray
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Apply ``g`` to a record's cloud (N, 3), grasp pose (7,) or None, and actions (T, 10)."""
    return (
        transform_points(g, cloud),
        None if grasp is None else transform_pose(g, grasp),
        transform_actions(g, actions),
    )
