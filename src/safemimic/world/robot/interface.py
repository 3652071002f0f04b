"""One robot interface for the simulated and the real TIAGo++ (lerobot style).

Everything above the world (exploration, memory, evaluation) talks to a ``Robot``. There is no way to
restore a saved state through it: the deployment robot undoes an action only by executing ``-a``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from safemimic.world.action import Action
from safemimic.world.observation import Observation


@dataclass(frozen=True)
class JointState:
    names: tuple[str, ...]
    positions: np.ndarray  # (J,) rad or m
    velocities: np.ndarray  # (J,)
    # (J, 2) lower, upper position limits of the joints whose range ends are the robot's joint limits
    # (torso and arm, from the robot model's joint ranges), NaN for the others; None if not given.
    limits: np.ndarray | None = None


@dataclass(frozen=True)
class ActionOutcome:
    """What executing an action tells its caller (never the simulator's ground-truth failures).

    ``tracking_error`` is the distance between the commanded and the reached end-effector position (m)
    at the end of an arm action, the base position error for a base action; large values mean the motion
    was blocked or unreachable. While the wrist admittance holds a handle (``set_compliance``) the
    command is where the arm gave way, so a motion the mechanism resists shows in ``yielded`` (m the
    admittance moved the tool's commanded position during the action), not in ``tracking_error``.
    ``holding`` is whether the gripper feels an object between its pads.
    """

    action: Action
    duration: float  # simulated s
    ik_error: float  # m, residual of the IK for the final target (0 for base/gripper actions)
    tracking_error: float
    holding: bool
    yielded: float = 0.0


@dataclass(frozen=True)
class MotionPlan:
    """What :meth:`Robot.plan_motion` predicts for an action, before (instead of) executing it.

    ``joints`` (W+1, J): the joint positions (m, rad) the encoders are expected to read at the start and
    at each IK waypoint of the tool's straight path (``plan_motion``: J = 8, torso lift + 7 arm joints);
    ``ranges`` (J, 2): those joints' lower and upper position limits (NaN: none); ``ik_error``: the IK's
    residual at the final target (m)."""

    joints: np.ndarray
    ranges: np.ndarray
    names: tuple[str, ...]
    ik_error: float

    def gaps(self) -> np.ndarray:
        """(W+1, J) distance of each joint from its nearer range end at each waypoint."""
        return np.minimum(self.joints - self.ranges[:, 0], self.ranges[:, 1] - self.joints)


class IKSolution(Protocol):
    """What :meth:`Robot.solve_ee` returns: joint targets ``q`` (8,) and the residual errors."""

    @property
    def q(self) -> np.ndarray: ...

    @property
    def position_error(self) -> float: ...

    @property
    def orientation_error(self) -> float: ...


@runtime_checkable
class Robot(Protocol):
    def observe(self, dense: bool = False) -> Observation: ...

    def act(self, action: Action) -> ActionOutcome: ...

    def open_gripper(self) -> ActionOutcome: ...

    def close_gripper(self) -> ActionOutcome: ...

    def joint_state(self) -> JointState: ...

    def hold(self, seconds: float) -> None:
        """Keep the current commands for ``seconds`` (the robot stays where it is)."""
        ...

    def look(self, pan: float = 0.0, tilt: float | None = None, duration: float = 0.4) -> None:
        """Point the head camera (rad; ``tilt`` None: the default); ``look()`` restores the default view."""
        ...

    def solve_ee(
        self,
        pose: np.ndarray,
        num_seeds: int = 24,
        seed: int = 0,
        min_margin: float = 0.0,
        posture_weight: float = 0.01,
        q_start: np.ndarray | None = None,
    ) -> IKSolution | None:
        """Plan joint targets (torso + arm) putting the tool at ``pose`` (7,) in the base frame (the
        solver warm-starts from ``q_start`` (8,), default the current command)."""
        ...

    def plan_motion(self, action: Action) -> MotionPlan:
        """The joint path ``action`` would take from here (the controller's IK), nothing moves."""
        ...

    def tool_pose(self, q: np.ndarray) -> np.ndarray:
        """(7,) tool pose (position, quaternion wxyz) in the base frame for joints ``q`` (8,) (FK)."""
        ...

    def move_joints(self, q: np.ndarray, speed: float = 0.8) -> ActionOutcome:
        """Joint-space motion of torso + arm to ``q`` (8,); undone by moving back to the prior command."""
        ...

    @property
    def joint_command(self) -> np.ndarray:
        """(8,) commanded torso + arm joint positions."""
        ...

    def set_compliance(self, on: bool) -> None:
        """Yield to the wrist wrench while the gripper is closed (True: a handle is held) or stay stiff."""
        ...
