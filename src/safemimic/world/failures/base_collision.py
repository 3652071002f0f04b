"""Base collision: the mobile base or torso column touches anything but the floor."""

from __future__ import annotations

import numpy as np

from safemimic.world.failure_mode import FailureMode
from safemimic.world.failures.base import FailureDetector, StepContext


class BaseCollision(FailureDetector):
    mode = FailureMode.BASE_COLLISION

    def check(self, ctx: StepContext) -> str | None:
        if not ctx.robot_contact:
            return None
        rg, eg = ctx.robot_env_contacts()
        if not rg.size:
            return None
        gi = ctx.geoms
        bad = gi.base[rg] & ~gi.floor[eg]
        if bad.any():
            k = int(np.argmax(bad))
            return f"{ctx.geom_name(rg[k])} hit {ctx.geom_name(eg[k])}"
        return None
