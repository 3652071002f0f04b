"""Grasp loss on an articulated object, and object drop: the held body leaves the finger pads.

The world's grasp tracker decides when a grasp is lost (no pad contact for several consecutive substeps
without an open command); these two detectors split that event by what was held.
"""

from __future__ import annotations

from safemimic.world.failure_mode import FailureMode
from safemimic.world.failures.base import FailureDetector, StepContext


class GraspLoss(FailureDetector):
    mode = FailureMode.GRASP_LOSS

    def check(self, ctx: StepContext) -> str | None:
        if ctx.grasp.lost and ctx.grasp.articulated:
            return f"grasp on {ctx.model.body(ctx.grasp.body).name} lost while manipulating it"
        return None


class ObjectDrop(FailureDetector):
    mode = FailureMode.OBJECT_DROP

    def check(self, ctx: StepContext) -> str | None:
        if ctx.grasp.lost and not ctx.grasp.articulated:
            return f"{ctx.model.body(ctx.grasp.body).name} slipped out of the gripper"
        return None
