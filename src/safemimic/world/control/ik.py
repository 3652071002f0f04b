"""Differential inverse kinematics of the active arm + torso with ``mink``, base held still.

The IK runs on its own robot-only model whose base sits at the origin, so targets are given in the robot
base frame and nothing in the scene (objects' free joints, doors) enters the problem.
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from safemimic.world.model import WorldConfig, build_world


@dataclass(frozen=True)
class IKConfig:
    position_cost: float = 1.0
    orientation_cost: float = 0.3  # per rad vs per m: 1 cm ~ 2 degrees
    posture_cost: float = 1e-3  # pulls the redundant arm joints towards the current posture
    torso_posture_cost: float = 0.05  # the torso moves only when the arm alone cannot reach
    lm_damping: float = 1e-3
    max_iters: int = 30
    pos_tolerance: float = 5e-4  # m
    ori_tolerance: float = 5e-3  # rad
    solver: str = "daqp"  # the QP solver that mink's qpsolvers has here
    # Soft joint limits: with a margin > 0 the IK keeps the torso and arm joints this far inside their
    # ranges (rad; m for the torso lift), like a real arm controller's soft limits. Off by default (the
    # tasks' embodiment gaps and the safety dataset assume the full ranges): measured with 0.05,
    # SafeMimic's unsafe-action rate fell from 49 % to 26 % (7 tasks x 2 seeds, prior-calibrated
    # local-geometry SQF), but the human strategies of shelving and store_in_drawer no longer reach the
    # joint limit their gaps are made of, the feasible strategies of refrigerating and load_oven lose a
    # pose they need, and 56 instead of 70 of 300 random poses in front of the robot are reachable.
    limit_margin: float = 0.0
    # Joint-limit avoidance in the null space (ours, for executed motions; ``solve_ee``'s planning keeps
    # its own margins): an arm joint nearer than ``limit_avoidance`` rad to a range end (the torso lift:
    # ``torso_avoidance`` m) has its posture target moved that far inside, at ``limit_avoidance_cost``
    # (torso ``torso_avoidance_cost``), for at least ``limit_avoidance_iters`` iterations, so the
    # redundant joints turn it away from the end while the tool keeps its target (the frame task's cost is
    # 1). Unlike ``limit_margin`` nothing is forbidden: a pose that needs the range end still gets it.
    # Off by default: on seeds 100-103 (SafeMimic) it gave 2 / 28 successes, 47 stages and 11.0 % unsafe
    # actions against 2 / 28, 48 and 9.5 % without (docs/exploration.md). 0 turns it off.
    limit_avoidance: float = 0.0
    limit_avoidance_cost: float = 0.05
    limit_avoidance_iters: int = 4
    torso_avoidance: float = 0.03  # m: the torso lift's margin (with limit_avoidance > 0)
    torso_avoidance_cost: float = 0.5  # the torso's own posture cost is 0.05: near an end it must yield


@dataclass(frozen=True)
class IKResult:
    """Joint targets ``q`` (8,) = torso lift + 7 arm joints, and the residual errors of the solution."""

    q: np.ndarray
    position_error: float  # m
    orientation_error: float  # rad
    iterations: int

    @property
    def converged(self) -> bool:
        return self.position_error < 5e-3 and self.orientation_error < 0.05


def pose_error(a: mink.SE3, b: mink.SE3) -> tuple[float, float]:
    """Position (m) and rotation angle (rad) between two poses."""
    d = a.inverse() @ b
    return float(np.linalg.norm(a.translation() - b.translation())), float(np.linalg.norm(d.rotation().log()))


class ArmIK:
    """IK of the tool site ``gripper_{arm}_grasping_frame`` over ``torso_lift_joint`` + 7 arm joints."""

    def __init__(self, world_config: WorldConfig | None = None, config: IKConfig | None = None) -> None:
        self.config = config or IKConfig()
        wc = world_config or WorldConfig()
        self.arm = wc.arm
        self.model: mujoco.MjModel = build_world(None, wc).model
        self.site = f"gripper_{self.arm}_grasping_frame"
        self.joints = ["torso_lift_joint"] + [f"arm_{self.arm}_{i}_joint" for i in range(1, 8)]
        self.qpos_ids = np.array([self.model.joint(n).qposadr[0] for n in self.joints])
        dof_ids = {int(self.model.joint(n).dofadr[0]) for n in self.joints}
        frozen = [i for i in range(self.model.nv) if i not in dof_ids]
        self.configuration = mink.Configuration(self.model)
        self.frame_task = mink.FrameTask(
            frame_name=self.site,
            frame_type="site",
            position_cost=self.config.position_cost,
            orientation_cost=self.config.orientation_cost,
            lm_damping=self.config.lm_damping,
        )
        cost = np.full(self.model.nv, self.config.posture_cost)
        cost[self.model.joint("torso_lift_joint").dofadr[0]] = self.config.torso_posture_cost
        self._posture_cost = cost.copy()
        self.posture_task = mink.PostureTask(self.model, cost=cost)
        ids = [self.model.joint(n).id for n in self.joints]
        self._ranges = self.model.jnt_range[ids].copy()  # (8, 2)
        self._dofs = np.array([self.model.joint(n).dofadr[0] for n in self.joints])
        self._avoid = np.full(len(self.joints), self.config.limit_avoidance)
        self._avoid[0] = self.config.torso_avoidance  # the torso lift is a slide (m)
        self._avoid_cost = np.full(len(self.joints), self.config.limit_avoidance_cost)
        self._avoid_cost[0] = self.config.torso_avoidance_cost
        self.freeze = mink.DofFreezingTask(self.model, dof_indices=frozen)
        # The margin is for the torso and arm only: the frozen joints (fingers, head, left arm) may rest
        # within it of their limits, and a frozen joint the limit pushed inwards makes the QP infeasible.
        # ``self.model`` is the IK's own copy, so widening their ranges by the margin changes nothing else.
        own = {int(self.model.joint(n).id) for n in self.joints}
        for j in range(self.model.njnt):
            if j not in own and self.model.jnt_limited[j]:
                self.model.jnt_range[j] += np.array([-self.config.limit_margin, self.config.limit_margin])
        self.limits = [mink.ConfigurationLimit(self.model, min_distance_from_limits=self.config.limit_margin)]

    def set_joints(self, q: np.ndarray) -> None:
        """Set the IK model's torso + arm joints to ``q`` (8,)."""
        full = self.configuration.q.copy()
        full[self.qpos_ids] = q
        self.configuration.update(full)

    def forward(self, q: np.ndarray) -> mink.SE3:
        """Tool pose in the base frame for joints ``q`` (8,)."""
        self.set_joints(q)
        return self.configuration.get_transform_frame_to_world(self.site, "site")

    def solve(self, target: mink.SE3, q_start: np.ndarray, avoid_limits: bool = True) -> IKResult:
        """Joint targets reaching ``target`` (tool pose, base frame), warm-started at ``q_start`` (8,);
        ``avoid_limits`` False: no ``limit_avoidance`` (planning a posture from a seed, which has its own
        margins)."""
        cfg = self.config
        self.set_joints(q_start)
        self.frame_task.set_target(target)
        posture = self.configuration.q.copy()
        min_iters = 0
        if cfg.limit_avoidance > 0 and avoid_limits:
            q = posture[self.qpos_ids]
            inside = np.clip(q, self._ranges[:, 0] + self._avoid, self._ranges[:, 1] - self._avoid)
            near = inside != q
            if near.any():
                posture[self.qpos_ids] = inside
                cost = self._posture_cost.copy()
                cost[self._dofs[near]] = self._avoid_cost[near]
                min_iters = cfg.limit_avoidance_iters
                self.posture_task.set_cost(cost)  # back to the plain cost below, after min_iters
        self.posture_task.set_target(posture)
        it = 0
        pe, oe = pose_error(self.configuration.get_transform_frame_to_world(self.site, "site"), target)
        for it in range(1, cfg.max_iters + 1):
            if it == min_iters + 1 and min_iters:  # avoidance done: converge as without it
                self.posture_task.set_cost(self._posture_cost)
                self.posture_task.set_target(self.configuration.q.copy())
            if pe < cfg.pos_tolerance and oe < cfg.ori_tolerance and it > min_iters:
                it -= 1
                break
            vel = mink.solve_ik(
                self.configuration,
                [self.frame_task, self.posture_task],
                dt=1.0,
                solver=cfg.solver,
                damping=1e-6,
                limits=self.limits,
                constraints=[self.freeze],
            )
            self.configuration.integrate_inplace(vel, 1.0)
            pe, oe = pose_error(self.configuration.get_transform_frame_to_world(self.site, "site"), target)
        if min_iters and it <= min_iters:  # max_iters ran out first: leave the plain cost for the next
            self.posture_task.set_cost(self._posture_cost)
        return IKResult(
            q=self.configuration.q[self.qpos_ids].copy(),
            position_error=pe,
            orientation_error=oe,
            iterations=it,
        )
