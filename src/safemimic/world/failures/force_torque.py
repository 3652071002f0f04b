"""Force-torque limit: the filtered wrist wrench exceeds the configured force or torque limit."""

from __future__ import annotations

from safemimic.world.failure_mode import FailureMode
from safemimic.world.failures.base import FailureDetector, StepContext


class ForceTorqueLimit(FailureDetector):
    mode = FailureMode.FORCE_TORQUE

    def check(self, ctx: StepContext) -> str | None:
        if ctx.ft_ratio > 1.0:
            f = float((ctx.wrench[:3] ** 2).sum() ** 0.5)
            t = float((ctx.wrench[3:] ** 2).sum() ** 0.5)
            return f"wrist wrench |F| = {f:.1f} N, |T| = {t:.2f} N m over the limit ({ctx.ft_ratio:.2f}x)"
        return None
