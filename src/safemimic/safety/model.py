"""Safety Q-functions: one PointNet++ network per failure mode, and the ensemble that scores actions.

Paper (Sec. III-B, Appendix A): each safety Q-function ``Q_safe,i(s, a)`` predicts the probability that
action ``a`` taken in state ``s`` leads to failure mode ``i``. The state is a point cloud plus
proprioception; the network is a PointNet++ encoder for the cloud, a 4-layer MLP for the action and a
4-layer MLP for the proprioception, concatenated into an MLP head trained with cross-entropy.
``Q_safe = max_i Q_safe,i`` and a candidate with ``Q_safe > epsilon = 0.7`` is filtered out.

Reading order of this file:

1. :class:`SafetyModelConfig` -- every size, frozen.
2. Geometry (no learning): :func:`farthest_point_sample`, :func:`ball_query`, :func:`group_points`,
   which turn a cloud into a :class:`PointGrouping`. The grouping depends only on the geometry, so it
   is computed once per state and shared by all K networks.
3. Networks: :class:`PointNet2Encoder` (SSG: SA1, SA2, global SA), :class:`SafetyQFunction`.
4. :class:`SafetyEnsemble`: K networks evaluated in one batched pass over their stacked parameters
   (:func:`stacked_forward`), with the inference API :meth:`SafetyEnsemble.risks`,
   :meth:`SafetyEnsemble.q_safe`, :meth:`SafetyEnsemble.risks_batch` and the naive
   :meth:`SafetyEnsemble.risks_reencode` kept for benchmarking.

Frames and units: points, end-effector poses and actions are in the robot base frame (x forward,
z up), metres and radians (see ``safemimic.world.observation`` and ``safemimic.world.action``).
Shapes in comments: B states, N points, S centroids, k neighbours, M candidate actions, K modes,
C feature channels.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import fpsample
import numpy as np
import torch
from torch import Tensor, nn

from safemimic.safety.metrics import SQF_THRESHOLD
from safemimic.world.action import (
    ACTION_DIM,
    MAX_BASE_ROTATION,
    MAX_BASE_TRANSLATION,
    MAX_EE_ROTATION,
    MAX_EE_TRANSLATION,
)
from safemimic.world.failure_mode import NUM_FAILURE_MODES
from safemimic.world.observation import PROPRIO_DIM

__all__ = ["SQF_THRESHOLD", "PointGrouping", "SafetyEnsemble", "SafetyModelConfig", "SafetyQFunction"]

if TYPE_CHECKING:
    from safemimic.world.observation import Observation


@dataclass(frozen=True)
class SafetyModelConfig:
    """Sizes of one safety Q-function (all K networks of an ensemble share them).

    The paper gives the layer types (PointNet++, 4-layer MLPs, MLP head, 2-way cross-entropy) but no
    sizes; the sizes here are ours, chosen so that one decision (20 candidates x 6 modes, 1024 points)
    takes <= 15 ms on 2 CPU threads. PointNet++ SSG (Qi et al. 2017) uses 512x32 / 128x64 centroids x
    neighbours and widths up to 1024 on normalised clouds; we use fewer, narrower layers and radii in
    metres because our clouds are metric, in the robot base frame.
    """

    sa1_centroids: int = 128  # S1, chosen by farthest point sampling among the N points
    sa1_radius: float = 0.2  # m, ball-query radius around SA1 centroids
    sa1_neighbours: int = 32  # k1
    sa1_mlp: tuple[int, ...] = (16, 16, 32)  # shared MLP on (neighbour - centroid) / radius
    sa2_centroids: int = 32  # S2, chosen by FPS among the S1 centroids
    sa2_radius: float = 0.5  # m
    sa2_neighbours: int = 32  # k2 (<= S1)
    sa2_mlp: tuple[int, ...] = (32, 32, 64)  # on [offset / radius, SA1 feature]
    global_mlp: tuple[int, ...] = (64, 128)  # global SA on [centroid xyz, SA2 feature], then max-pool
    action_dim: int = ACTION_DIM
    action_mlp: tuple[int, ...] = (64, 64, 64, 64)  # paper: 4-layer MLP encoder for the action
    proprio_dim: int = PROPRIO_DIM
    proprio_mlp: tuple[int, ...] = (64, 64, 64, 64)  # paper: 4-layer MLP encoder for proprioception
    head_mlp: tuple[int, ...] = (128, 64)  # hidden layers of the head; a last linear gives 2 logits
    # Action-conditioned local geometry (ours, not in the paper; False gives the paper's network): for
    # every candidate, the k points nearest the end effector's swept segment (in the hand's start and end
    # frames) and the k points nearest the base's vertical axis after the base motion, each group through
    # a small PointNet. Measured reason: with the global cloud code alone, arm collisions in the task
    # scenes scored AUROC 0.53 -- a 128-d max-pooled code of the whole cloud does not resolve the
    # centimetres between a finger and a box wall (docs/safety.md has both models' figures).
    local_geometry: bool = True
    local_neighbours: int = 32  # k points per local group
    local_ee_scale: float = 0.2  # m, divides the hand-group coordinates
    local_base_scale: float = 0.5  # m, divides the base-group coordinates
    local_mlp: tuple[int, ...] = (32, 64, 64)  # shared MLP on the 7 features of each local point
    num_modes: int = NUM_FAILURE_MODES  # K networks in an ensemble, one per FailureMode

    def __post_init__(self) -> None:
        for name in (
            "sa1_mlp",
            "sa2_mlp",
            "global_mlp",
            "action_mlp",
            "proprio_mlp",
            "head_mlp",
            "local_mlp",
        ):
            widths = getattr(self, name)
            # JSON round trips give lists; store tuples so the config stays hashable and comparable.
            as_tuple = tuple(int(w) for w in widths)
            object.__setattr__(self, name, as_tuple)
            if not as_tuple or min(as_tuple) < 1:
                raise ValueError(f"SafetyModelConfig.{name} needs at least one positive width, got {widths}")
        if self.sa2_centroids > self.sa1_centroids:
            raise ValueError(
                f"sa2_centroids ({self.sa2_centroids}) must be <= sa1_centroids ({self.sa1_centroids}): "
                "SA2 centroids are chosen among the SA1 centroids"
            )
        if self.sa2_neighbours > self.sa1_centroids:
            raise ValueError(
                f"sa2_neighbours ({self.sa2_neighbours}) must be <= sa1_centroids ({self.sa1_centroids})"
            )
        if self.sa1_radius <= 0 or self.sa2_radius <= 0:
            raise ValueError("ball-query radii must be positive (metres)")
        if min(self.sa1_centroids, self.sa1_neighbours, self.sa2_centroids, self.sa2_neighbours) < 1:
            raise ValueError("centroid and neighbour counts must be >= 1")
        if self.num_modes < 1:
            raise ValueError("num_modes must be >= 1")
        if self.local_neighbours < 1:
            raise ValueError(f"local_neighbours must be >= 1, got {self.local_neighbours}")
        if self.local_ee_scale <= 0 or self.local_base_scale <= 0:
            raise ValueError("local_ee_scale and local_base_scale must be positive (metres)")

    @property
    def min_points(self) -> int:
        """Smallest cloud size the encoder accepts: SA1 samples this many distinct indices."""
        return max(
            self.sa1_centroids, self.sa1_neighbours, self.local_neighbours if self.local_geometry else 1
        )


# ---------------------------------------------------------------------------------------------------
# Geometry: farthest point sampling, ball query, grouping. Not learned; shared by the K networks.
# ---------------------------------------------------------------------------------------------------


def farthest_point_sample(points: np.ndarray, n: int) -> np.ndarray:
    """Indices of ``n`` farthest-point samples of ``points`` (M, 3), starting at index 0 -> (n,) int64.

    FPS is a sequential loop (each pick depends on the previous one), so we call ``fpsample``'s compiled
    implementation on numpy: ~1 ms for 1024 -> 128 here, 5-7x faster than the same loop in eager numpy
    or torch; it is a non-differentiable index selection, so leaving torch costs nothing. The start is
    fixed at index 0 (fpsample would otherwise pick it at random), so the result is deterministic.
    """
    pts = np.asarray(points, dtype=np.float32)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"farthest_point_sample needs (M, 3) points, got shape {pts.shape}")
    if n > pts.shape[0]:
        raise ValueError(f"cannot sample {n} points from a cloud of {pts.shape[0]}")
    return fpsample.fps_sampling(pts, n, start_idx=0).astype(np.int64)


def ball_query(points: Tensor, centroids: Tensor, radius: float, k: int) -> Tensor:
    """The ``k`` nearest ``points`` within ``radius`` of each centroid -> (B, S, k) long indices.

    Args:
        points: (B, M, 3) base frame, m.
        centroids: (B, S, 3), each one of ``points`` (so at least one point, itself, is in its ball).
        radius: m. Slots for which fewer than ``k`` points lie in the ball repeat the nearest point
            (the centroid itself), so max-pooling over the group ignores them -- as in PointNet++, which
            repeats the first point found; we take nearest-first rather than index order so the group
            does not depend on the order of the points.
    """
    # Exact pairwise distances (the matmul formula loses precision for nearby points).
    dist = torch.cdist(centroids, points, compute_mode="donot_use_mm_for_euclid_dist")  # (B, S, M)
    near_dist, near_idx = torch.topk(dist, k, dim=-1, largest=False, sorted=True)  # (B, S, k)
    return torch.where(near_dist <= radius, near_idx, near_idx[..., :1])  # (B, S, k)


def _gather(values: Tensor, index: Tensor) -> Tensor:
    """``values`` (B, M, C) at ``index`` (B, S, k) -> (B, S, k, C)."""
    batch = torch.arange(values.shape[0], device=values.device).view(-1, 1, 1)  # (B, 1, 1)
    return values[batch, index]


@dataclass(frozen=True)
class PointGrouping:
    """What the PointNet++ layers need from a batch of clouds; depends only on the geometry.

    Attributes:
        sa1_offsets: (B, S1, k1, 3) neighbour minus SA1 centroid, divided by ``sa1_radius``.
        sa2_index: (B, S2, k2) long, neighbours of each SA2 centroid among the S1 SA1 centroids.
        sa2_offsets: (B, S2, k2, 3) SA1 centroid minus SA2 centroid, divided by ``sa2_radius``.
        sa2_xyz: (B, S2, 3) SA2 centroids, base frame, m (the global SA sees absolute positions: whether
            an obstacle is dangerous depends on where it is relative to the robot).
        points: (B, N, 3) the clouds with their padding filled (:func:`fill_padding`); an empty cloud is
            one point far behind the robot and below the floor (``EMPTY_CLOUD_POINT``), so the
            action-conditioned local groups of :func:`local_groups` see nothing near the robot.
    """

    sa1_offsets: Tensor
    sa2_index: Tensor
    sa2_offsets: Tensor
    sa2_xyz: Tensor
    points: Tensor

    @property
    def batch_size(self) -> int:
        return int(self.sa2_xyz.shape[0])

    def tensors(self) -> tuple[Tensor, Tensor, Tensor, Tensor, Tensor]:
        return (self.sa1_offsets, self.sa2_index, self.sa2_offsets, self.sa2_xyz, self.points)


def fill_padding(points: np.ndarray, points_valid: np.ndarray | None) -> np.ndarray:
    """Replace padding rows by copies of the valid points -> (B, N, 3) float32.

    Row ``b`` keeps its first ``points_valid[b]`` points; the others become a cyclic repetition of them,
    so neither FPS nor max-pooling can see the padding values. A cloud with no valid point becomes all
    zeros: the base-frame origin lies inside the robot, where no environment point can be, so it is an
    unambiguous "nothing seen" marker.
    """
    pts = np.array(points, dtype=np.float32, copy=True)  # (B, N, 3)
    if points_valid is None:
        return pts
    n = pts.shape[1]
    valid = np.asarray(points_valid, dtype=np.int64).reshape(-1)
    if valid.shape[0] != pts.shape[0]:
        raise ValueError(f"points_valid has {valid.shape[0]} entries for {pts.shape[0]} clouds")
    if np.any(valid < 0) or np.any(valid > n):
        raise ValueError(f"points_valid must lie in [0, {n}], got {valid.min()}..{valid.max()}")
    for b in np.flatnonzero(valid < n):
        v = int(valid[b])
        pts[b] = 0.0 if v == 0 else pts[b, np.arange(n) % v]
    return pts


def group_points(
    points: np.ndarray | Tensor,
    config: SafetyModelConfig,
    points_valid: np.ndarray | Sequence[int] | None = None,
    device: torch.device | str = "cpu",
) -> PointGrouping:
    """FPS + ball query for both set-abstraction levels of a batch of clouds.

    Args:
        points: (B, N, 3) base frame, m; N >= ``config.min_points``.
        config: model sizes (centroids, radii, neighbours).
        points_valid: (B,) number of real points per cloud (the rest is padding), or None if all are.
        device: where the returned tensors live.
    """
    pts_np = points.detach().cpu().numpy() if isinstance(points, Tensor) else np.asarray(points)
    if pts_np.ndim != 3 or pts_np.shape[2] != 3:
        raise ValueError(f"points must have shape (B, N, 3), got {pts_np.shape}")
    if pts_np.shape[1] < config.min_points:
        raise ValueError(
            f"clouds have {pts_np.shape[1]} points but the model samples {config.sa1_centroids} centroids "
            f"with {config.sa1_neighbours} neighbours; give at least {config.min_points} points"
        )
    pts_np = fill_padding(pts_np, None if points_valid is None else np.asarray(points_valid))
    if not np.all(np.isfinite(pts_np)):
        raise ValueError("point cloud contains NaN or inf; drop those points (and lower points_valid)")
    idx1 = np.stack([farthest_point_sample(p, config.sa1_centroids) for p in pts_np])  # (B, S1)
    xyz1_np = np.take_along_axis(pts_np, idx1[..., None], axis=1)  # (B, S1, 3)
    idx2 = np.stack([farthest_point_sample(c, config.sa2_centroids) for c in xyz1_np])  # (B, S2)
    xyz2_np = np.take_along_axis(xyz1_np, idx2[..., None], axis=1)  # (B, S2, 3)

    pts = torch.from_numpy(pts_np).to(device)  # (B, N, 3)
    xyz1 = torch.from_numpy(xyz1_np).to(device)  # (B, S1, 3)
    xyz2 = torch.from_numpy(xyz2_np).to(device)  # (B, S2, 3)
    nb1 = ball_query(pts, xyz1, config.sa1_radius, config.sa1_neighbours)  # (B, S1, k1)
    sa1_offsets = (_gather(pts, nb1) - xyz1.unsqueeze(2)) / config.sa1_radius  # (B, S1, k1, 3)
    nb2 = ball_query(xyz1, xyz2, config.sa2_radius, config.sa2_neighbours)  # (B, S2, k2)
    sa2_offsets = (_gather(xyz1, nb2) - xyz2.unsqueeze(2)) / config.sa2_radius  # (B, S2, k2, 3)
    local = pts
    if points_valid is not None:
        empty = torch.from_numpy(np.asarray(points_valid).reshape(-1) == 0).to(device)  # (B,)
        if bool(empty.any()):
            far = torch.tensor(EMPTY_CLOUD_POINT, dtype=pts.dtype, device=device)
            local = torch.where(empty.view(-1, 1, 1), far, pts)  # (B, N, 3)
    return PointGrouping(
        sa1_offsets=sa1_offsets, sa2_index=nb2, sa2_offsets=sa2_offsets, sa2_xyz=xyz2, points=local
    )


# ---------------------------------------------------------------------------------------------------
# Action-conditioned local geometry (ours): which points lie along the hand's path and around the base
# after a candidate action. Not learned; computed once per candidate and shared by the K networks.
# ---------------------------------------------------------------------------------------------------

# m, base frame, far behind the robot and below the floor: "nothing seen" in the local groups
EMPTY_CLOUD_POINT = (-10.0, 0.0, -10.0)
LOCAL_FEATURES = 7  # per local point: 3 coordinates in one frame, 3 in the other, 1 distance


def quat_to_matrix(q: Tensor) -> Tensor:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4), w x y z (normalised here)."""
    q = q / q.norm(dim=-1, keepdim=True).clamp_min(1e-9)
    w, x, y, z = q.unbind(-1)
    rows = (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )
    return torch.stack([torch.stack(r, dim=-1) for r in rows], dim=-2)


def rotvec_to_matrix(v: Tensor) -> Tensor:
    """Rodrigues: rotation matrices (..., 3, 3) of rotation vectors (..., 3) (axis * angle, rad)."""
    theta = v.norm(dim=-1, keepdim=True)  # (..., 1)
    small = theta < 1e-6
    k = v / torch.where(small, torch.ones_like(theta), theta)  # unit axis (any where theta ~ 0)
    kx, ky, kz = k.unbind(-1)
    zero = torch.zeros_like(kx)
    cross = torch.stack(
        [
            torch.stack([zero, -kz, ky], -1),
            torch.stack([kz, zero, -kx], -1),
            torch.stack([-ky, kx, zero], -1),
        ],
        dim=-2,
    )  # (..., 3, 3) [k]x
    s, c = torch.sin(theta)[..., None], torch.cos(theta)[..., None]  # (..., 1, 1)
    eye = torch.eye(3, dtype=v.dtype, device=v.device).expand_as(cross)
    rot = eye + s * cross + (1 - c) * (cross @ cross)
    skew = torch.stack(  # first order for tiny angles: I + [v]x
        [
            torch.stack([zero, -v[..., 2], v[..., 1]], -1),
            torch.stack([v[..., 2], zero, -v[..., 0]], -1),
            torch.stack([-v[..., 1], v[..., 0], zero], -1),
        ],
        dim=-2,
    )
    return torch.where(small[..., None], eye + skew, rot)


def base_motion(twist: Tensor) -> tuple[Tensor, Tensor]:
    """End pose of a constant body twist (..., 3) = (dx, dy, dyaw) integrated over the action (an arc,
    as ``safemimic.world.action`` defines it) -> translation (..., 2) m and yaw (...,) rad, start frame."""
    vx, vy, w = twist.unbind(-1)
    small = w.abs() < 1e-6
    ws = torch.where(small, torch.ones_like(w), w)
    a = torch.where(small, 1 - w * w / 6, torch.sin(w) / ws)  # sin(w) / w
    b = torch.where(small, w / 2, (1 - torch.cos(w)) / ws)  # (1 - cos(w)) / w
    return torch.stack([a * vx - b * vy, b * vx + a * vy], dim=-1), w


def local_groups(
    points: Tensor, proprio: Tensor, action: Tensor, state_index: Tensor, config: SafetyModelConfig
) -> tuple[Tensor, Tensor]:
    """Action-conditioned local point groups of M candidates -> hand group and base group, each
    (M, k, LOCAL_FEATURES) in the inputs' dtype, k = ``config.local_neighbours``.

    Args:
        points: (B, N, 3) clouds (padding filled), base frame at the start of the action, m.
        proprio: (B, PROPRIO_DIM); its first 7 entries are the end-effector pose (position, wxyz), base frame.
        action: (M, ACTION_DIM) candidates (``safemimic.world.action`` layout).
        state_index: (M,) long, the cloud each candidate is taken from.

    The cloud is moved into the base frame at the end of the action (the inverse of the base motion);
    the hand goes from its start ``s`` (start pose, carried along by the base) to ``e = p + dp`` with
    orientation ``exp(dr) R``. Hand group: the k points nearest the segment ``s -> e``, each as its
    coordinates in the hand's start frame and in its end frame (/ ``local_ee_scale``) and its distance
    to the segment; a held object's points sit between the fingers in the start frame, which tells them
    from obstacles. Base group: the k points horizontally nearest the base's vertical axis at the end,
    as coordinates in the start and the end base frame and that horizontal distance (/ ``local_base_scale``).
    """
    k = config.local_neighbours
    pts = points[state_index]  # (M, N, 3) start base frame
    pose = proprio[state_index, :7]  # (M, 7)
    p0, r0 = pose[:, :3], quat_to_matrix(pose[:, 3:7])  # (M, 3), (M, 3, 3)
    t, yaw = base_motion(action[:, 6:9])  # (M, 2), (M,)
    cy, sy = torch.cos(yaw), torch.sin(yaw)
    # Rz(-yaw): start-frame vectors -> end-frame vectors.
    zero, one = torch.zeros_like(cy), torch.ones_like(cy)
    rz_inv = torch.stack(
        [
            torch.stack([cy, sy, zero], -1),
            torch.stack([-sy, cy, zero], -1),
            torch.stack([zero, zero, one], -1),
        ],
        dim=-2,
    )  # (M, 3, 3)
    shift = torch.cat([t, torch.zeros_like(t[:, :1])], dim=-1)  # (M, 3)
    pts_end = (pts - shift[:, None]) @ rz_inv.transpose(1, 2)  # (M, N, 3) end base frame
    s = ((p0 - shift)[:, None] @ rz_inv.transpose(1, 2))[:, 0]  # (M, 3) hand start, end base frame
    e = p0 + action[:, 0:3]  # (M, 3) hand end, end base frame
    r_end = rotvec_to_matrix(action[:, 3:6]) @ r0  # (M, 3, 3)

    # Squared distances of every point to the hand's swept segment s -> e and to the base's vertical
    # axis at the end; one top-k over both (M, N) arrays.
    seg = e - s  # (M, 3)
    rel = pts_end - s[:, None]  # (M, N, 3)
    u = (rel @ seg[:, :, None])[..., 0] / (seg * seg).sum(-1, keepdim=True).clamp_min(1e-12)  # (M, N)
    off = rel - u.clamp(0.0, 1.0)[..., None] * seg[:, None]  # (M, N, 3) point minus its foot on the segment
    d2 = torch.cat([(off * off).sum(-1), (pts_end[..., :2] ** 2).sum(-1)], dim=0)  # (2M, N)
    near2, idx = torch.topk(d2, k, dim=-1, largest=False, sorted=False)  # (2M, k)
    m = pts.shape[0]
    near = near2.sqrt()
    rows = torch.arange(m, device=pts.device)[:, None]  # (M, 1)
    hidx, bidx = idx[:m], idx[m:]  # (M, k) each
    in_start = (pts[rows, hidx] - p0[:, None]) @ r0  # R0^T (p - p0), rows as vectors: (M, k, 3)
    in_end = (pts_end[rows, hidx] - e[:, None]) @ r_end  # R_end^T (p - e)
    hand = torch.cat([in_start, in_end, near[:m, :, None]], dim=-1) / config.local_ee_scale  # (M, k, 7)
    base = torch.cat([pts[rows, bidx], pts_end[rows, bidx], near[m:, :, None]], dim=-1)  # (M, k, 7)
    return hand, base / config.local_base_scale  # (M, k, 7) each


# ---------------------------------------------------------------------------------------------------
# Networks. Parameters live in one nn.Module per failure mode (SafetyQFunction); the forward pass is
# written once, for K stacked parameter sets (leading dimension K), so that the ensemble evaluates its
# K networks with one batched matmul per layer. A single network runs the same code with K = 1.
# ---------------------------------------------------------------------------------------------------


class MLP(nn.Module):
    """Parameters of a stack of Linear layers, ReLU after each (after the last only if ``last_relu``).

    No BatchNorm (PointNet++ uses it): the paper trains with batch size 16, too small for stable batch
    statistics, and BN's running buffers would not stack across the K networks.
    """

    def __init__(self, in_dim: int, widths: Sequence[int], last_relu: bool = True) -> None:
        super().__init__()
        dims = [in_dim, *widths]
        self.layers = nn.ModuleList(nn.Linear(i, o) for i, o in zip(dims[:-1], dims[1:], strict=True))
        self.last_relu = last_relu


def _mlp(x: Tensor, params: Mapping[str, Tensor], prefix: str, module: MLP, first: int = 0) -> Tensor:
    """Apply the stacked MLP ``prefix`` (from layer ``first``) to x (K, R, C_in) or, shared by the K
    networks, (R, C_in)."""
    n = len(module.layers)
    for i in range(first, n):
        w = params[f"{prefix}.layers.{i}.weight"]  # (K, C_out, C_in)
        b = params[f"{prefix}.layers.{i}.bias"]  # (K, C_out)
        if x.ndim == 2:  # same input for the K networks (e.g. the grouped cloud): broadcast
            x = torch.matmul(x, w.transpose(1, 2)) + b.unsqueeze(1)  # (K, R, C_out)
        else:
            x = torch.baddbmm(b.unsqueeze(1), x, w.transpose(1, 2))  # (K, R, C_out)
        if i < n - 1 or module.last_relu:
            x = torch.relu_(x)  # in place: neither matmul needs its output for backward
    return x


class _MaxPoolWithIndex(torch.autograd.Function):
    """Max over ``dim`` whose backward scatters the gradient to the arg-max (one element per output).

    Same values and (tie-free) gradients as ``amax``, whose backward builds equality masks and counts
    over the whole grouped tensor -- 2-3x slower on CPU for the (K, B, S, k, C) tensors of training.
    """

    @staticmethod
    def forward(ctx: torch.autograd.function.FunctionCtx, x: Tensor, dim: int) -> Tensor:
        values, index = x.max(dim=dim)
        ctx.save_for_backward(index)
        ctx.dim, ctx.shape = dim, x.shape  # type: ignore[attr-defined]
        return values

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx: torch.autograd.function.FunctionCtx, grad: Tensor) -> tuple[Tensor, None]:
        (index,) = ctx.saved_tensors  # type: ignore[attr-defined]
        dim: int = ctx.dim  # type: ignore[attr-defined]
        grad_x = grad.new_zeros(ctx.shape)  # type: ignore[attr-defined]
        grad_x.scatter_(dim, index.unsqueeze(dim), grad.unsqueeze(dim))
        return grad_x, None


def _max_pool(x: Tensor, dim: int) -> Tensor:
    """Max over ``dim`` (the neighbours of a group): ``amax`` when no gradient is needed (the fastest
    forward), the index-based backward of :class:`_MaxPoolWithIndex` when training."""
    if torch.is_grad_enabled() and x.requires_grad:
        out = _MaxPoolWithIndex.apply(x, dim)
        assert isinstance(out, Tensor)
        return out
    return x.amax(dim=dim)


class PointNet2Encoder(nn.Module):
    """PointNet++ single-scale-grouping encoder: SA1 -> SA2 -> global SA -> (C3,) cloud feature."""

    def __init__(self, config: SafetyModelConfig) -> None:
        super().__init__()
        self.sa1 = MLP(3, config.sa1_mlp)  # PointNet on each SA1 group
        self.sa2 = MLP(3 + config.sa1_mlp[-1], config.sa2_mlp)  # PointNet on each SA2 group
        self.sa3 = MLP(3 + config.sa2_mlp[-1], config.global_mlp)  # global SA: one group, all S2 centroids
        self.out_dim = config.global_mlp[-1]


def action_scale() -> np.ndarray:
    """(ACTION_DIM,) float32 per-dimension limits of an action (``safemimic.world.action``); actions are
    divided by it so that every input of the action MLP lies in [-1, 1] (they are centimetres otherwise)."""
    t, r, bt, br = MAX_EE_TRANSLATION, MAX_EE_ROTATION, MAX_BASE_TRANSLATION, MAX_BASE_ROTATION
    return np.array([t, t, t, r, r, r, bt, bt, br, 1.0], dtype=np.float32)


class SafetyQFunction(nn.Module):
    """``Q_safe,i(s, a)`` for one failure mode: 2 logits (index 0 safe, index 1 unsafe)."""

    action_scale: Tensor

    def __init__(self, config: SafetyModelConfig) -> None:
        super().__init__()
        self.config = config
        if config.action_dim != ACTION_DIM:
            raise ValueError(f"action_dim must be {ACTION_DIM}, got {config.action_dim}")
        # Saved with the weights (persistent), so a change of the action limits shows in the checkpoint.
        self.register_buffer("action_scale", torch.from_numpy(action_scale()))
        self.cloud = PointNet2Encoder(config)
        self.proprio = MLP(config.proprio_dim, config.proprio_mlp)
        self.action = MLP(config.action_dim, config.action_mlp)
        in_dim = self.cloud.out_dim + config.proprio_mlp[-1] + config.action_mlp[-1]
        if config.local_geometry:
            self.local_hand = MLP(LOCAL_FEATURES, config.local_mlp)  # PointNet on the hand group
            self.local_base = MLP(LOCAL_FEATURES, config.local_mlp)  # PointNet on the base group
            in_dim += 2 * config.local_mlp[-1]
        self.head = MLP(in_dim, (*config.head_mlp, 2), last_relu=False)

    def forward(
        self, grouping: PointGrouping, proprio: Tensor, action: Tensor, state_index: Tensor | None = None
    ) -> Tensor:
        """Logits (M, 2) of this network alone; see :func:`stacked_forward` for the arguments."""
        params = {name: p.unsqueeze(0) for name, p in self.named_parameters()}  # (1, *shape)
        return stacked_forward(self, params, grouping, proprio, action, state_index)[0]


def stacked_forward(
    template: SafetyQFunction,
    params: Mapping[str, Tensor],
    grouping: PointGrouping,
    proprio: Tensor,
    action: Tensor,
    state_index: Tensor | None = None,
) -> Tensor:
    """Logits (K, M, 2) of K safety Q-functions with stacked parameters, for M (state, action) pairs.

    Args:
        template: any network of the ensemble; gives the layer structure (its own weights are unused).
        params: ``template``'s parameter names -> (K, *shape) stacked tensors.
        grouping: :func:`group_points` of B clouds (shared by the K networks).
        proprio: (B, PROPRIO_DIM), ``Observation.proprio()`` of each state.
        action: (M, ACTION_DIM) actions, base frame.
        state_index: (M,) long, the state (row of the B clouds) each action is taken from; None means
            M == B, action j from state j.
    """
    g = grouping
    b, s1, k1, _ = g.sa1_offsets.shape
    _, s2, k2 = g.sa2_index.shape
    m = action.shape[0]
    if state_index is None:
        if m != b:
            raise ValueError(f"{m} actions for {b} states: give state_index")
        state_index = torch.arange(m, device=action.device)
    net = template.cloud

    # SA1: a PointNet on each local group (grouping shared by the K networks), max over neighbours.
    x = _mlp(g.sa1_offsets.reshape(b * s1 * k1, 3), params, "cloud.sa1", net.sa1)  # (K, B*S1*k1, C1)
    kk = x.shape[0]
    f1 = _max_pool(x.reshape(kk, b, s1, k1, -1), dim=3)  # (K, B, S1, C1)

    # SA2: a PointNet on groups of SA1 centroids, whose input is [offset / r2, SA1 feature]. Its first
    # layer is split, W [o; f] + b = W_o o + (W_f f + b): the feature part is computed once per SA1
    # centroid (S1 rows) and then gathered, not once per (SA2 centroid, neighbour) pair (S2 * k2 rows).
    w0 = params["cloud.sa2.layers.0.weight"]  # (K, C, 3 + C1)
    b0 = params["cloud.sa2.layers.0.bias"]  # (K, C)
    hf = torch.baddbmm(b0.unsqueeze(1), f1.reshape(kk, b * s1, -1), w0[:, :, 3:].transpose(1, 2))
    rows = torch.arange(b, device=f1.device).view(b, 1, 1)  # (B, 1, 1)
    hf = hf.view(kk, b, s1, -1)[:, rows, g.sa2_index].reshape(kk, b * s2 * k2, -1)  # (K, B*S2*k2, C)
    ho = torch.matmul(g.sa2_offsets.reshape(b * s2 * k2, 3), w0[:, :, :3].transpose(1, 2))  # (K, B*S2*k2, C)
    x = torch.relu_(ho.add_(hf))  # first SA2 layer (K, B*S2*k2, C)
    x = _mlp(x, params, "cloud.sa2", net.sa2, first=1)  # (K, B*S2*k2, C2)
    f2 = _max_pool(x.reshape(kk, b, s2, k2, -1), dim=3)  # (K, B, S2, C2)

    # Global SA: one group of all S2 centroids, with their absolute positions (base frame).
    xyz = g.sa2_xyz.unsqueeze(0).expand(kk, -1, -1, -1)  # (K, B, S2, 3)
    x = torch.cat([xyz, f2], dim=-1).reshape(kk, b * s2, -1)  # (K, B*S2, 3 + C2)
    z = _max_pool(_mlp(x, params, "cloud.sa3", net.sa3).reshape(kk, b, s2, -1), dim=2)  # (K, B, C3)

    # Proprioception once per state, action per candidate; the cloud code is indexed, not recomputed.
    p = _mlp(proprio, params, "proprio", template.proprio)  # (K, B, Cp)
    a = _mlp(action / template.action_scale, params, "action", template.action)  # (K, M, Ca)
    parts = [z[:, state_index], p[:, state_index], a]  # (K, M, C3), (K, M, Cp), (K, M, Ca)
    if template.config.local_geometry:
        hand, base = local_groups(g.points, proprio, action, state_index, template.config)  # (M, k, 7) each
        kl = hand.shape[1]
        for name, group in (("local_hand", hand), ("local_base", base)):
            y = _mlp(group.reshape(m * kl, -1), params, name, getattr(template, name))  # (K, M*k, Cl)
            parts.append(_max_pool(y.reshape(kk, m, kl, -1), dim=2))  # (K, M, Cl)
    h = torch.cat(parts, dim=-1)  # (K, M, C3 + Cp + Ca [+ 2 Cl])
    return _mlp(h, params, "head", template.head)  # (K, M, 2)


class SafetyEnsemble(nn.Module):
    """K safety Q-functions, one per ``FailureMode`` (``heads[i]`` predicts ``FailureMode(i)``).

    The K networks have identical shapes, so they run together: their parameters are stacked along a
    new leading dimension and :func:`stacked_forward` evaluates all of them with one batched matmul per
    layer (a Python loop over K networks would pay K times the per-operation overhead, which dominates
    on CPU at these sizes). The cloud grouping is computed once and shared by the K networks; each
    network encodes the cloud once per state and the m candidate actions index that encoding (the
    local groups of :func:`local_groups`, with no learned part, are gathered per candidate).
    Stacking keeps the autograd graph, so the same pass trains the K networks: the loss is a sum over
    networks with disjoint parameters, so each network receives the gradient of its own loss only.
    """

    def __init__(self, config: SafetyModelConfig | None = None) -> None:
        super().__init__()
        self.config = config or SafetyModelConfig()
        self.heads = nn.ModuleList(SafetyQFunction(self.config) for _ in range(self.config.num_modes))
        self._names = [name for name, _ in self.heads[0].named_parameters()]

    @property
    def device(self) -> torch.device:
        return next(self.parameters()).device

    def stacked_parameters(self) -> dict[str, Tensor]:
        """Parameter name -> (K, *shape) tensor stacking the K networks' parameters.

        Differentiable (gradients flow back to each network's own parameters). Not cached: stacking
        the ~40 tensors costs ~0.3 ms, and a cache would have to detect every in-place update.
        """
        per_head = [list(h.parameters()) for h in self.heads]  # same order in every head
        columns = zip(*per_head, strict=True)  # one tuple of K tensors per parameter name
        return {name: torch.stack(ps) for name, ps in zip(self._names, columns, strict=True)}

    # -- batched core ---------------------------------------------------------------------------------
    def logits(
        self, grouping: PointGrouping, proprio: Tensor, action: Tensor, state_index: Tensor | None = None
    ) -> Tensor:
        """Logits (M, K, 2) of every network for M (state, action) pairs; see :func:`stacked_forward`."""
        template = self.heads[0]
        assert isinstance(template, SafetyQFunction)
        out = stacked_forward(template, self.stacked_parameters(), grouping, proprio, action, state_index)
        return out.transpose(0, 1)  # (K, M, 2) -> (M, K, 2)

    def _as_tensors(
        self, proprio: np.ndarray | Tensor, actions: np.ndarray | Tensor, rows: int | None
    ) -> tuple[Tensor, Tensor]:
        def as_tensor(x: np.ndarray | Tensor) -> Tensor:
            if isinstance(x, Tensor):
                return x.to(device=self.device, dtype=torch.float32)
            return torch.as_tensor(np.asarray(x, dtype=np.float32), device=self.device)

        p, a = as_tensor(proprio), as_tensor(actions)
        if a.ndim != 2 or a.shape[1] != self.config.action_dim:
            raise ValueError(f"actions must have shape (m, {self.config.action_dim}), got {tuple(a.shape)}")
        if p.ndim != 2 or p.shape[1] != self.config.proprio_dim:
            raise ValueError(f"proprio must have shape (B, {self.config.proprio_dim}), got {tuple(p.shape)}")
        if rows is not None and p.shape[0] != rows:
            raise ValueError(f"{p.shape[0]} proprio rows for {rows} clouds")
        if not (torch.isfinite(a).all() and torch.isfinite(p).all()):
            raise ValueError("actions or proprio contain NaN or inf")
        return p, a

    # -- inference API ----------------------------------------------------------------------------
    def risks(self, obs: Observation, actions: np.ndarray) -> np.ndarray:
        """Failure probabilities (m, K) of m candidate actions (m, ACTION_DIM) from one observation.

        The cloud is grouped and encoded once; the m x K scores come from one vectorised pass.
        Column i is ``Q_safe,i``, the probability of ``FailureMode(i)``.
        """
        with torch.inference_mode():
            p, a = self._as_tensors(obs.proprio()[None], actions, rows=1)
            if a.shape[0] == 0:
                return np.zeros((0, self.config.num_modes), dtype=np.float32)
            g = group_points(obs.points[None], self.config, [obs.points_valid], device=self.device)
            state_index = torch.zeros(a.shape[0], dtype=torch.long, device=self.device)  # (m,) all state 0
            logits = self.logits(g, p, a, state_index)  # (m, K, 2)
            return torch.softmax(logits, dim=-1)[..., 1].cpu().numpy()  # (m, K)

    def q_safe(self, obs: Observation, actions: np.ndarray) -> np.ndarray:
        """``Q_safe = max_i Q_safe,i`` per candidate -> (m,). Filter candidates with ``> SQF_THRESHOLD``."""
        return self.risks(obs, actions).max(axis=1, initial=0.0)

    def risks_batch(
        self,
        points: np.ndarray | Tensor,
        proprio: np.ndarray | Tensor,
        actions: np.ndarray | Tensor,
        points_valid: np.ndarray | Sequence[int] | None = None,
    ) -> np.ndarray:
        """Failure probabilities (B, K) of B (state, action) pairs, one action per state.

        Args:
            points: (B, N, 3) clouds, base frame. proprio: (B, PROPRIO_DIM). actions: (B, ACTION_DIM).
            points_valid: (B,) real points per cloud, or None.
        """
        with torch.inference_mode():
            n = int(points.shape[0])
            p, a = self._as_tensors(proprio, actions, rows=n)
            if a.shape[0] != n:
                raise ValueError(f"risks_batch needs one action per state: {a.shape[0]} actions, {n} states")
            if n == 0:
                return np.zeros((0, self.config.num_modes), dtype=np.float32)
            g = group_points(points, self.config, points_valid, device=self.device)
            return torch.softmax(self.logits(g, p, a), dim=-1)[..., 1].cpu().numpy()  # (B, K)

    def risks_reencode(self, obs: Observation, actions: np.ndarray) -> np.ndarray:
        """Same result as :meth:`risks`, the naive way: group and encode the cloud again for every
        candidate (one full ensemble pass per action). Only for the benchmark and tests."""
        with torch.inference_mode():
            _, a = self._as_tensors(obs.proprio()[None], actions, rows=1)
            out = np.zeros((a.shape[0], self.config.num_modes), dtype=np.float32)
            for j in range(a.shape[0]):
                out[j] = self.risks(obs, a[j : j + 1].cpu().numpy())[0]
            return out
