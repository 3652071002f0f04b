"""Small rigid-body helpers shared by the video parser and the translation (numpy, vectorised).

Conventions: quaternions are ``wxyz`` (scalar first), unit norm; rotation vectors are axis * angle
(rad); planar poses are ``(x, y, yaw)``. Every function accepts a single element or a leading batch
dimension (``(..., 4)`` quaternions, ``(..., 3)`` vectors).
"""

from __future__ import annotations

import numpy as np

_EPS = 1e-12


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a, dtype=np.float64) + np.pi) % (2.0 * np.pi) - np.pi


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions scaled to unit norm."""
    q = np.asarray(q, dtype=np.float64)
    return q / np.maximum(np.linalg.norm(q, axis=-1, keepdims=True), _EPS)


def quat_conj(q: np.ndarray) -> np.ndarray:
    """(..., 4) conjugate (the inverse of a unit quaternion)."""
    q = np.asarray(q, dtype=np.float64)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of (..., 4) wxyz quaternions (broadcasting)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_from_yaw(yaw: np.ndarray | float) -> np.ndarray:
    """(..., 4) quaternion of a rotation by ``yaw`` rad about +z."""
    yaw = np.asarray(yaw, dtype=np.float64)
    out = np.zeros(yaw.shape + (4,))
    out[..., 0] = np.cos(yaw / 2.0)
    out[..., 3] = np.sin(yaw / 2.0)
    return out


def rotvec_to_quat(r: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors -> (..., 4) unit quaternions."""
    r = np.asarray(r, dtype=np.float64)
    angle = np.linalg.norm(r, axis=-1, keepdims=True)
    half = angle / 2.0
    # sin(half)/angle, with its limit 1/2 at angle -> 0
    scale = np.where(angle > 1e-9, np.sin(half) / np.maximum(angle, _EPS), 0.5 - angle**2 / 48.0)
    return np.concatenate([np.cos(half), r * scale], axis=-1)


def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    """(..., 4) unit quaternions -> (..., 3) rotation vectors with angle in [0, pi]."""
    q = quat_normalize(q)
    q = np.where(q[..., :1] < 0.0, -q, q)  # same rotation, angle <= pi
    w = np.clip(q[..., :1], -1.0, 1.0)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, w)
    scale = np.where(s > 1e-9, angle / np.maximum(s, _EPS), 2.0 / np.maximum(w, _EPS))
    return v * scale


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate (..., 3) vectors by (..., 4) unit quaternions (broadcasting)."""
    q = np.asarray(q, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    u = q[..., 1:]
    w = q[..., :1]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def quat_slerp(a: np.ndarray, b: np.ndarray, s: np.ndarray | float) -> np.ndarray:
    """Spherical interpolation from quaternion ``a`` (4,) to ``b`` (4,) at fractions ``s`` (...,)."""
    a = quat_normalize(a)
    b = quat_normalize(b)
    if float(np.dot(a, b)) < 0.0:
        b = -b
    s = np.asarray(s, dtype=np.float64)
    rel = quat_to_rotvec(quat_mul(quat_conj(a), b))
    return quat_mul(a, rotvec_to_quat(s[..., None] * rel))


def rot_z(yaw: np.ndarray | float, v: np.ndarray) -> np.ndarray:
    """Rotate (..., 3) or (..., 2) vectors by ``yaw`` about +z (only x, y change)."""
    yaw = np.asarray(yaw, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    c, s = np.cos(yaw), np.sin(yaw)
    out = v.copy()
    out[..., 0] = c * v[..., 0] - s * v[..., 1]
    out[..., 1] = s * v[..., 0] + c * v[..., 1]
    return out


def se2_relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pose of ``b`` in the frame of ``a``: ``a^-1 b`` for (..., 3) planar poses (x, y, yaw)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    d = rot_z(-a[..., 2], b[..., :2] - a[..., :2])
    return np.concatenate([d, wrap_angle(b[..., 2] - a[..., 2])[..., None]], axis=-1)


def se2_compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a b`` for (..., 3) planar poses."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    p = a[..., :2] + rot_z(a[..., 2], b[..., :2])
    return np.concatenate([p, wrap_angle(a[..., 2] + b[..., 2])[..., None]], axis=-1)


def _se2_v_coeffs(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients (A, B) of V = [[A, -B], [B, A]] with A = sin(t)/t, B = (1 - cos t)/t."""
    small = np.abs(theta) < 1e-6
    t = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(t) / t)
    b = np.where(small, theta / 2.0 - theta**3 / 24.0, (1.0 - np.cos(t)) / t)
    return a, b


def se2_exp(xi: np.ndarray) -> np.ndarray:
    """Planar pose reached by following the constant body twist ``xi`` = (vx, vy, w) for unit time.

    This is how :meth:`safemimic.world.action.Action.base` integrates ``(dx, dy, dyaw)`` (an arc).
    """
    xi = np.asarray(xi, dtype=np.float64)
    a, b = _se2_v_coeffs(xi[..., 2])
    x = a * xi[..., 0] - b * xi[..., 1]
    y = b * xi[..., 0] + a * xi[..., 1]
    return np.stack([x, y, wrap_angle(xi[..., 2])], axis=-1)


def se2_log(pose: np.ndarray) -> np.ndarray:
    """Body twist (vx, vy, w) whose :func:`se2_exp` is ``pose`` (x, y, yaw), yaw in [-pi, pi)."""
    pose = np.asarray(pose, dtype=np.float64)
    theta = wrap_angle(pose[..., 2])
    a, b = _se2_v_coeffs(theta)
    det = a * a + b * b
    vx = (a * pose[..., 0] + b * pose[..., 1]) / det
    vy = (-b * pose[..., 0] + a * pose[..., 1]) / det
    return np.stack([vx, vy, theta], axis=-1)


def moving_average(x: np.ndarray, width: int) -> np.ndarray:
    """Centered moving average of (T, ...) along axis 0 with edge padding; ``width`` <= 1 is identity."""
    x = np.asarray(x, dtype=np.float64)
    if width <= 1 or x.shape[0] < 2:
        return x.copy()
    half = width // 2
    width = 2 * half + 1
    pad = [(half, half)] + [(0, 0)] * (x.ndim - 1)
    xp = np.pad(x, pad, mode="edge")
    c = np.cumsum(xp, axis=0)
    c = np.concatenate([np.zeros((1,) + x.shape[1:]), c], axis=0)
    return (c[width:] - c[:-width]) / float(width)


def fill_nan_nearest(x: np.ndarray) -> np.ndarray:
    """(T, D) with NaN rows replaced by the nearest valid row in time (ties: earlier); all-NaN stays NaN."""
    x = np.asarray(x, dtype=np.float64)
    valid = np.all(np.isfinite(x), axis=-1)
    if valid.all() or not valid.any():
        return x.copy()
    idx = np.flatnonzero(valid)
    t = np.arange(x.shape[0])
    pos = np.clip(np.searchsorted(idx, t), 1, len(idx) - 1) if len(idx) > 1 else np.zeros_like(t)
    if len(idx) == 1:
        return np.broadcast_to(x[idx[0]], x.shape).copy()
    left = idx[pos - 1]
    right = idx[pos]
    choose = np.where(np.abs(t - left) <= np.abs(right - t), left, right)
    choose = np.where(t <= idx[0], idx[0], np.where(t >= idx[-1], idx[-1], choose))
    return x[choose]
