"""Joint-limit violation: the torso or an active-arm joint comes within a margin of its range's end."""

from __future__ import annotations

import numpy as np

from safemimic.world.failure_mode import FailureMode
from safemimic.world.failures.base import FailureDetector, StepContext


class JointLimit(FailureDetector):
    mode = FailureMode.JOINT_LIMIT

    def __init__(self, hinge_margin: float = 0.02, slide_margin: float = 0.002) -> None:
        self.hinge_margin = hinge_margin  # rad
        self.slide_margin = slide_margin  # m

    def check(self, ctx: StepContext) -> str | None:
        q = ctx.data.qpos[ctx.joint_qpos_ids]
        margin = np.where(ctx.joint_is_slide, self.slide_margin, self.hinge_margin)
        lo, hi = ctx.joint_ranges[:, 0], ctx.joint_ranges[:, 1]
        near = (q < lo + margin) | (q > hi - margin)
        if near.any():
            k = int(np.argmax(near))
            return f"{ctx.joint_names[k]} at {q[k]:.3f}, limits [{lo[k]:.3f}, {hi[k]:.3f}]"
        return None
