"""A toy robot for Algorithm 1: a point end effector in a plane with walls, and toy grasps.

The state is the tool position (3,) and which grasp mode is held. ``ToyRisk`` knows the walls exactly
(a perfect safety model), so the explorer's behaviour is checkable by hand.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from safemimic.exploration.grasp_modes import GraspCandidate
from safemimic.world.action import Action
from safemimic.world.observation import Observation
from safemimic.world.robot.interface import ActionOutcome, JointState


@dataclass
class ToyIK:
    q: np.ndarray
    position_error: float = 0.0
    orientation_error: float = 0.0


@dataclass
class ToyRobot:
    walls: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)  # (lo, hi) boxes
    pos: np.ndarray = field(default_factory=lambda: np.zeros(3))
    held_mode: int = -1
    gripper_closed: bool = False
    joints: np.ndarray = field(default_factory=lambda: np.zeros(8))
    collisions: int = 0

    def observe(self, dense: bool = False) -> Observation:
        pts = np.zeros((8, 3), dtype=np.float32)
        seg = np.full(8, 7, dtype=np.int32)
        ee = np.r_[self.pos, 1.0, 0.0, 0.0, 0.0]
        opening = 0.0 if self.gripper_closed else 0.09
        return Observation(pts, 8, ee, opening, np.zeros(6), 0, self.joints.copy(), np.zeros(3), 0.0, seg)

    def ee_pose(self) -> np.ndarray:
        return np.r_[self.pos, 1.0, 0.0, 0.0, 0.0]

    def in_wall(self, p: np.ndarray) -> bool:
        return any(bool(np.all(p >= lo) and np.all(p <= hi)) for lo, hi in self.walls)

    def act(self, action: Action) -> ActionOutcome:
        if action.is_gripper:
            self.gripper_closed = action.gripper_command < 0
            if not self.gripper_closed:
                self.held_mode = -1
            elif self.held_mode < 0:
                self.held_mode = int(round(self.joints[0]))
        else:
            new = self.pos + action.ee_translation
            if self.in_wall(new):
                self.collisions += 1
            self.pos = new
        return ActionOutcome(action, 0.5, 0.0, 0.0, self.held_mode >= 0)

    def open_gripper(self) -> ActionOutcome:
        return self.act(Action.open_gripper())

    def close_gripper(self) -> ActionOutcome:
        return self.act(Action.close_gripper())

    def joint_state(self) -> JointState:
        return JointState(("j",), self.joints[:1].copy(), np.zeros(1))

    def hold(self, seconds: float) -> None:
        pass

    def solve_ee(
        self,
        pose: np.ndarray,
        num_seeds: int = 24,
        seed: int = 0,
        min_margin: float = 0.0,
        posture_weight: float = 0.01,
        q_start: np.ndarray | None = None,
    ) -> ToyIK | None:
        q = np.zeros(8)
        q[0] = round(float(pose[0]) * 10)  # the toy grasp's mode is encoded in its x
        return ToyIK(q)

    def tool_pose(self, q: np.ndarray) -> np.ndarray:
        return np.array([*self.pos, 1.0, 0.0, 0.0, 0.0])  # the toy's joints do not move its hand

    def move_joints(self, q: np.ndarray, speed: float = 0.8) -> ActionOutcome:
        self.joints = np.asarray(q, dtype=np.float64).copy()
        return ActionOutcome(Action(), 1.0, 0.0, 0.0, self.held_mode >= 0)

    @property
    def joint_command(self) -> np.ndarray:
        return self.joints.copy()


class ToyRisk:
    """Q = 1 for the arm-collision mode if the action ends inside a wall; ``forbid_mode`` blocks all."""

    def __init__(self, robot: ToyRobot, forbid_mode: int | None = None, y_penalty: float = 0.0) -> None:
        self.robot = robot
        self.forbid_mode = forbid_mode
        self.y_penalty = y_penalty  # risk grows with |dy|: sideways steps look riskier

    def risks(self, obs: Observation, actions: np.ndarray) -> np.ndarray:
        out = np.zeros((len(actions), 6))
        for i, a in enumerate(actions):
            if self.forbid_mode is not None and self.robot.held_mode == self.forbid_mode and np.any(a[:3]):
                out[i, 0] = 1.0
            elif self.robot.in_wall(self.robot.pos + a[:3]):
                out[i, 0] = 0.95
            else:
                out[i, 1] = min(0.6, self.y_penalty * abs(a[1]))
        return out


class ToyGrasps:
    """Three toy grasp modes whose x encodes the mode index (0, 1, 2)."""

    def modes(
        self,
        obs: Observation,
        target_body: int,
        human_approach: np.ndarray | None,
        k: int = 3,
        target_geom: int = -1,
        keep: Callable[[GraspCandidate], bool] | None = None,
    ) -> list:
        out = []
        for i in range(k):
            q = np.array([1.0, 0.0, 0.0, 0.0])
            out.append(GraspCandidate(pose=np.r_[0.1 * i, 0.0, 0.0, q], score=1.0 - 0.1 * i))
        return [g for g in out if keep is None or keep(g)] or out


def straight_or_sideways(straight: float) -> np.ndarray:
    """(2, 2, 10) two-step samples: sample 0 steps ``straight`` m along x twice, sample 1 0.1 m along y
    twice (the free way round that the toy tests' goals ``pos[1] >= 0.19`` need)."""
    seqs = np.zeros((2, 2, 10))
    seqs[0, :, 0] = straight
    seqs[1, :, 1] = 0.1
    return seqs
