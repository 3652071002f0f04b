"""Arm collision: an arm link or the gripper touches the environment or the robot's own body.

Intended contacts are not collisions: the gripper (palm, fingers, pads) touching a scene geom declared
touchable (graspable objects, handles) or the body it currently holds; the held body touching the arm.
"""

from __future__ import annotations

import numpy as np

from safemimic.world.failure_mode import FailureMode
from safemimic.world.failures.base import FailureDetector, StepContext


class ArmCollision(FailureDetector):
    mode = FailureMode.ARM_COLLISION

    def check(self, ctx: StepContext) -> str | None:
        if not ctx.robot_contact:
            return None
        gi = ctx.geoms
        rg, eg = ctx.robot_env_contacts()
        if rg.size:
            armlike = gi.arm[rg] | gi.gripper[rg]
            held = gi.body_of[eg] == ctx.grasp.body if ctx.grasp.body >= 0 else np.zeros(eg.shape, bool)
            allowed = (gi.gripper[rg] & gi.touchable[eg]) | held
            bad = armlike & ~allowed
            if bad.any():
                k = int(np.argmax(bad))
                return f"{ctx.geom_name(rg[k])} hit {ctx.geom_name(eg[k])}"
        g = ctx.contact_geoms
        if g.shape[0]:
            both = gi.robot[g[:, 0]] & gi.robot[g[:, 1]]
            armlike = gi.arm | gi.gripper
            selfhit = both & (armlike[g[:, 0]] | armlike[g[:, 1]])
            if selfhit.any():
                k = int(np.argmax(selfhit))
                return f"self-collision {ctx.geom_name(g[k, 0])} / {ctx.geom_name(g[k, 1])}"
        return None
