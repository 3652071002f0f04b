"""BC-RNN policy of the imitation-learning baselines (paper Sec. IV, "Imitation Learning (IL)").

A robomimic-style BC-RNN, written here from the description (no code copied): per time step a
PointNet encoder (a shared per-point MLP and a max-pool over the valid points) of the point cloud and
an MLP of the normalised proprioception are concatenated and fed to a GRU (or LSTM) over a history
window of ``history`` observations; a head maps the last recurrent output to the action.

The action head is deterministic:

* motion ``a[0:9]`` is regressed (MSE) in units of the per-action limits (``ACTION_SCALE``), so that
  arm translation, rotation and base twist weigh the same;
* the gripper ``a[9]`` in {0, +1, -1} is a 3-way classification (cross-entropy); a policy that
  regressed it would output values the robot cannot execute (``Action.validate`` wants exactly +-1).

Decoding (:func:`decode_action`): if the most likely gripper class is open or close, the action is that
gripper command (no motion, as ``Action.validate`` requires); otherwise the motion, scaled back inside
the per-action limits. A GMM head (robomimic's default) is not implemented.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np
import torch
from torch import nn

from safemimic.world.action import (
    ACTION_DIM,
    MAX_BASE_ROTATION,
    MAX_BASE_TRANSLATION,
    MAX_EE_ROTATION,
    MAX_EE_TRANSLATION,
    Action,
    clip_to_limits,
)
from safemimic.world.observation import PROPRIO_DIM

MOTION_DIM = 9  # a[0:9]: ee translation (3), ee rotation (3), base twist (3)
GRIPPER_CLASSES = 3  # 0: leave as is (a[9] = 0), 1: open (+1), 2: close (-1)
# (9,) divisor of the motion entries: the per-action limits of safemimic.world.action.
ACTION_SCALE = np.array(
    [MAX_EE_TRANSLATION] * 3 + [MAX_EE_ROTATION] * 3 + [MAX_BASE_TRANSLATION] * 2 + [MAX_BASE_ROTATION],
    dtype=np.float32,
)


class ILConfigError(ValueError):
    """A policy config (or a checkpoint's config) that does not fit; the message says what to fix."""


@dataclass(frozen=True)
class ILModelConfig:
    """Architecture of the BC-RNN policy (defaults: a small robomimic BC-RNN; tests use tinier ones).

    Attributes:
        num_points: points sampled from each cloud's valid points before the encoder.
        point_mlp: widths of the shared per-point MLP; the last one is the cloud feature size.
        proprio_mlp: widths of the proprioception MLP.
        rnn_type: ``"gru"`` or ``"lstm"``.
        rnn_hidden: recurrent state size; rnn_layers: stacked recurrent layers.
        history: observations in the window the RNN runs over (robomimic's ``seq_length``).
        head_mlp: hidden widths of the action head.
    """

    num_points: int = 256
    point_mlp: tuple[int, ...] = (64, 128, 256)
    proprio_mlp: tuple[int, ...] = (64,)
    rnn_type: str = "gru"
    rnn_hidden: int = 256
    rnn_layers: int = 2
    history: int = 10
    head_mlp: tuple[int, ...] = (256,)

    def __post_init__(self) -> None:
        for name in ("point_mlp", "proprio_mlp", "head_mlp"):
            object.__setattr__(self, name, tuple(int(w) for w in getattr(self, name)))
        if self.rnn_type not in ("gru", "lstm"):
            raise ILConfigError(f"rnn_type must be 'gru' or 'lstm', got {self.rnn_type!r}")
        if not self.point_mlp or not self.proprio_mlp:
            raise ILConfigError("point_mlp and proprio_mlp need at least one layer each")
        for name in ("num_points", "rnn_hidden", "rnn_layers", "history"):
            if int(getattr(self, name)) < 1:
                raise ILConfigError(f"{name} must be >= 1, got {getattr(self, name)}")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ILModelConfig:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ILConfigError(
                f"IL model config has unknown keys {unknown} (known: {sorted(known)}); the checkpoint was "
                "written by another version of safemimic -- retrain it with "
                "`python -m safemimic.evaluation.il train`"
            )
        kwargs: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
        return cls(**kwargs)


def _mlp(widths: tuple[int, ...], d_in: int, last_act: bool = True) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, w in enumerate(widths):
        layers.append(nn.Linear(d_in, w))
        if last_act or i < len(widths) - 1:
            layers.append(nn.ReLU())
        d_in = w
    return nn.Sequential(*layers)


class PointNetEncoder(nn.Module):
    """Shared per-point MLP + max-pool over the valid points.

    ``forward(points (..., n, 3), mask (..., n) bool) -> (..., F)``; a cloud with no valid point
    encodes to zeros.
    """

    def __init__(self, widths: tuple[int, ...]) -> None:
        super().__init__()
        self.mlp = _mlp(widths, 3)
        self.out_dim = widths[-1]

    def forward(self, points: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        h = self.mlp(points)  # (..., n, F), >= 0 after the last ReLU
        h = h.masked_fill(~mask[..., None], float("-inf"))
        pooled = h.max(dim=-2).values  # (..., F)
        return torch.where(torch.isfinite(pooled), pooled, torch.zeros_like(pooled))


class BCRNN(nn.Module):
    """BC-RNN: PointNet + proprio MLP per step -> GRU/LSTM over the window -> action head.

    Normalisation constants (``proprio_mean`` / ``proprio_std`` (22,)) are buffers, saved with the
    weights; set them from the training data with :meth:`set_normalisation`.
    """

    proprio_mean: torch.Tensor
    proprio_std: torch.Tensor

    def __init__(self, config: ILModelConfig) -> None:
        super().__init__()
        self.config = c = config
        self.points = PointNetEncoder(c.point_mlp)
        self.proprio = _mlp(c.proprio_mlp, PROPRIO_DIM)
        d_in = self.points.out_dim + c.proprio_mlp[-1]
        rnn_cls = nn.GRU if c.rnn_type == "gru" else nn.LSTM
        self.rnn = rnn_cls(d_in, c.rnn_hidden, num_layers=c.rnn_layers, batch_first=True)
        self.trunk = _mlp(c.head_mlp, c.rnn_hidden) if c.head_mlp else nn.Identity()
        d_head = c.head_mlp[-1] if c.head_mlp else c.rnn_hidden
        self.motion_head = nn.Linear(d_head, MOTION_DIM)
        self.gripper_head = nn.Linear(d_head, GRIPPER_CLASSES)
        self.register_buffer("proprio_mean", torch.zeros(PROPRIO_DIM))
        self.register_buffer("proprio_std", torch.ones(PROPRIO_DIM))

    def set_normalisation(self, proprio: np.ndarray) -> None:
        """Proprio mean / std from (M, 22) training states (std floored at 1e-3: one-hot bins, constants)."""
        p = torch.as_tensor(np.asarray(proprio, dtype=np.float32))
        self.proprio_mean.copy_(p.mean(dim=0))
        self.proprio_std.copy_(p.std(dim=0, unbiased=False).clamp_min(1e-3))

    def forward(
        self, points: torch.Tensor, mask: torch.Tensor, proprio: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Action of the last step of each window.

        Args:
            points: (B, T, n, 3) float32, base frame, m (T = history, n = sampled points).
            mask: (B, T, n) bool, which sampled points are real.
            proprio: (B, T, 22) float32, raw ``Observation.proprio()``.

        Returns:
            motion: (B, 9) normalised motion (multiply by ``ACTION_SCALE`` for metres / radians);
            gripper_logits: (B, 3) over (none, open, close).
        """
        f_pts = self.points(points, mask)  # (B, T, Fp)
        p = (proprio - self.proprio_mean) / self.proprio_std
        f_prop = self.proprio(p)  # (B, T, Fq)
        out, _ = self.rnn(torch.cat([f_pts, f_prop], dim=-1))  # (B, T, H)
        h = self.trunk(out[:, -1])  # (B, D)
        return self.motion_head(h), self.gripper_head(h)


def gripper_class(action: np.ndarray) -> np.ndarray:
    """(B,) int64 gripper class of (B, 10) actions: 0 none, 1 open (a[9] > 0), 2 close (a[9] < 0)."""
    g = np.asarray(action)[..., 9]
    return np.where(g > 0, 1, np.where(g < 0, 2, 0)).astype(np.int64)


def encode_motion(action: np.ndarray) -> np.ndarray:
    """(B, 9) float32 regression target: ``a[0:9] / ACTION_SCALE``."""
    return (np.asarray(action, dtype=np.float32)[..., :MOTION_DIM] / ACTION_SCALE).astype(np.float32)


def decode_action(motion: np.ndarray, gripper_logits: np.ndarray) -> Action:
    """A valid :class:`Action` from one (9,) normalised motion and (3,) gripper logits."""
    g = int(np.argmax(np.asarray(gripper_logits)))
    if g == 1:
        return Action.open_gripper()
    if g == 2:
        return Action.close_gripper()
    v = np.zeros(ACTION_DIM)
    v[:MOTION_DIM] = np.asarray(motion, dtype=np.float64) * ACTION_SCALE
    if not np.all(np.isfinite(v)):
        raise FloatingPointError(f"the IL policy produced a non-finite action {v.tolist()}")
    return Action(clip_to_limits(v)).validate()


def sample_points(
    points: torch.Tensor, valid: torch.Tensor, n: int, generator: torch.Generator | None = None
) -> tuple[torch.Tensor, torch.Tensor]:
    """``n`` points drawn uniformly (with replacement) from the valid prefix of each cloud.

    Args:
        points: (..., N, 3) clouds whose first ``valid`` points are real (the rest padding).
        valid: (...) int64, number of real points.
    Returns:
        (..., n, 3) sampled points and (..., n) bool mask (all False for an empty cloud).
    """
    u = torch.rand((*valid.shape, n), generator=generator)
    idx = (u * valid.clamp_min(1)[..., None].to(u.dtype)).long().clamp_max(points.shape[-2] - 1)
    picked = torch.gather(points, -2, idx[..., None].expand(*idx.shape, 3))
    mask = (valid > 0)[..., None].expand(idx.shape)
    return picked, mask.clone()


__all__ = [
    "ACTION_SCALE",
    "BCRNN",
    "GRIPPER_CLASSES",
    "MOTION_DIM",
    "ILConfigError",
    "ILModelConfig",
    "PointNetEncoder",
    "clip_to_limits",
    "decode_action",
    "encode_motion",
    "gripper_class",
    "sample_points",
]
