"""Failure detectors: one per failure mode, each evaluated at every physics substep of an action.

``I(s) = max_i I_i(s)``: an action is unsafe if any detector fires at any of its substeps. These are the
simulator's ground truth (the paper's human monitor): they label safety data and score evaluations;
the explorer never sees them.
"""

from safemimic.world.failures.arm_collision import ArmCollision
from safemimic.world.failures.base import FailureDetector, StepContext
from safemimic.world.failures.base_collision import BaseCollision
from safemimic.world.failures.force_torque import ForceTorqueLimit
from safemimic.world.failures.grasp import GraspLoss, ObjectDrop
from safemimic.world.failures.joint_limit import JointLimit
from safemimic.world.failures.monitor import ActionSafety, FailureEvent, Monitor, MonitorConfig

__all__ = [
    "ActionSafety",
    "ArmCollision",
    "BaseCollision",
    "FailureDetector",
    "FailureEvent",
    "ForceTorqueLimit",
    "GraspLoss",
    "JointLimit",
    "Monitor",
    "MonitorConfig",
    "ObjectDrop",
    "StepContext",
]
