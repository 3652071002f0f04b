"""Kinematic joint-limit check of candidate actions, from the robot's own model (ours, not in the paper).

The paper's proprioception (end-effector pose, F/T bin) does not show how close the arm's joints are to
their range ends, and the joint-limit Q-function misses most joint-limit events (benchmark, unseen seeds:
170 of SafeMimic's 312 unsafe actions). The robot knows its kinematics and joint ranges, so before an
arm action runs the explorer asks the controller for the joint path it would command
(:meth:`Robot.plan_motion`, the same IK, nothing moves) and vetoes the action if that path takes a joint
into the zone the robot's own sensed-failure reflex watches (``sensed_joint_margin`` from a range end)
plus ``kinematic_buffer`` for the prediction's error (measured 5-9 mm / mrad against the encoders). The
rule mirrors the reflex: a joint moving towards its end into the zone, or ending an arm motion in the zone
without moving out of it by more than 1 mm. Nothing here reads the simulator's failure detectors.
"""

from __future__ import annotations

import numpy as np

from safemimic.world.action import Action
from safemimic.world.robot.interface import MotionPlan


def limit_entry(
    plan: MotionPlan, margin: float, rest_margin: float | None = None, moved: float = 1e-3
) -> int:
    """The first joint of ``plan`` that runs into its limit zone, -1 if none (NaN ranges never do).

    ``margin`` (rad; m for the torso lift) from a range end is the zone a moving joint must not enter: a
    joint counts if its gap to the nearer end falls inside it somewhere along the path while shrinking
    by more than ``moved`` from the start. A joint also counts if it ends within ``rest_margin`` without
    having grown by more than ``moved`` (a posture resting in the reflex's zone that this motion does not
    move out of; the reflex's ``sensed_joint_rest``; ``-inf`` turns this off). ``rest_margin`` defaults
    to ``margin``. The sensed-failure reflex applies the same rule to the two-row path (before, after)
    of the encoders."""
    rest = margin if rest_margin is None else rest_margin
    with np.errstate(invalid="ignore"):
        gaps = plan.gaps()  # (W+1, J)
        g0, gmin, gend = gaps[0], gaps.min(axis=0), gaps[-1]
        bad = ((gmin < margin) & (gmin < g0 - moved)) | ((gend < rest) & (gend < g0 + moved))
    return int(np.argmax(bad)) if bad.any() else -1


def joint_limit_veto(
    plan: MotionPlan, margin: float, rest_margin: float | None = None, moved: float = 1e-3
) -> str:
    """Why ``plan`` runs a joint into its limit zone ("" if it does not; the rule: :func:`limit_entry`)."""
    k = limit_entry(plan, margin, rest_margin, moved)
    if k < 0:
        return ""
    return f"{plan.names[k]} planned {float(plan.gaps().min(axis=0)[k]):.3f} from its limit"


class KinematicCheck:
    """Vetoes arm actions whose planned joint path enters a joint's limit zone (see module docstring).

    ``robot`` should offer ``plan_motion(action) -> MotionPlan``; one without it (a minimal stub) makes
    every check pass. Base and gripper actions move no arm joint and always pass."""

    def __init__(self, robot: object) -> None:
        self._plan = getattr(robot, "plan_motion", None)

    @property
    def available(self) -> bool:
        return self._plan is not None

    def veto(self, action: np.ndarray | Action, margin: float, rest_margin: float | None = None) -> str:
        """Why the (10,) ``action`` is vetoed with a limit zone ``margin`` wide and the resting rule at
        ``rest_margin`` (see :func:`limit_entry`; ``-inf`` turns it off) ("" if it passes)."""
        if margin < 0:
            raise ValueError(f"the kinematic check's margin must be >= 0, got {margin}")
        a = action if isinstance(action, Action) else Action(np.asarray(action, dtype=np.float64))
        if self._plan is None or not a.moves_arm:
            return ""
        return joint_limit_veto(self._plan(a), margin, rest_margin)
