"""The monitor runs every detector at every substep and keeps what happened, per action and overall."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from safemimic.world.failure_mode import FailureMode
from safemimic.world.failures.arm_collision import ArmCollision
from safemimic.world.failures.base import FailureDetector, GraspState, StepContext
from safemimic.world.failures.base_collision import BaseCollision
from safemimic.world.failures.force_torque import ForceTorqueLimit
from safemimic.world.failures.grasp import GraspLoss, ObjectDrop
from safemimic.world.failures.joint_limit import JointLimit
from safemimic.world.model import WorldModel
from safemimic.world.sensors.force_torque import WristForceTorque


def pad_contact_bodies(
    data: mujoco.MjData, pads: np.ndarray, robot: np.ndarray, body_of: np.ndarray
) -> dict[int, int]:
    """Body id -> number of pads (geoms where the (ngeom,) mask ``pads`` is set) touching it, over the
    contacts of ``data`` with non-robot geoms (``robot`` mask); ``body_of`` (ngeom,) maps geoms to bodies."""
    out: dict[int, set[int]] = {}
    for a, b in data.contact.geom[: data.ncon]:
        if pads[a] and not robot[b]:
            out.setdefault(int(body_of[b]), set()).add(int(a))
        elif pads[b] and not robot[a]:
            out.setdefault(int(body_of[a]), set()).add(int(b))
    return {k: len(v) for k, v in out.items()}


@dataclass(frozen=True)
class MonitorConfig:
    hinge_margin: float = 0.02  # rad from a joint's end counts as a joint-limit violation
    slide_margin: float = 0.002  # m
    grasp_loss_steps: int = 15  # substeps (30 ms) without pad contact before a grasp counts as lost


@dataclass(frozen=True)
class FailureEvent:
    mode: FailureMode
    reason: str
    time: float  # simulated s


@dataclass
class ActionSafety:
    """Ground truth for one action: which modes fired at any substep, with the first reason of each
    (``events``: the labels), and which of them began during the action (``onsets``: a mode that was not
    active at the substep before -- not one carried over from the previous action, such as the contact
    an undo backs out of)."""

    events: dict[FailureMode, FailureEvent] = field(default_factory=dict)
    onsets: dict[FailureMode, FailureEvent] = field(default_factory=dict)

    @property
    def unsafe(self) -> bool:
        """``I = max_i I_i`` over the action's substeps."""
        return bool(self.events)

    @property
    def caused(self) -> bool:
        """Whether a failure began during this action (``onsets``), not only went on from before."""
        return bool(self.onsets)

    def labels(self) -> np.ndarray:
        """(K,) uint8, 1 where that mode fired."""
        v = np.zeros(len(FailureMode), dtype=np.uint8)
        for m in self.events:
            v[int(m)] = 1
        return v

    def describe(self) -> str:
        return "; ".join(f"{m.slug}: {e.reason}" for m, e in self.events.items()) or "safe"


class Monitor:
    """Ground-truth failure detection: ``step`` after every ``mj_step``; ``begin``/``end`` bracket actions."""

    def __init__(self, world: WorldModel, ft: WristForceTorque, config: MonitorConfig | None = None) -> None:
        self.config = c = config or MonitorConfig()
        self.world = world
        self.ft = ft
        m = world.model
        self.detectors: list[FailureDetector] = [
            ArmCollision(),
            BaseCollision(),
            JointLimit(c.hinge_margin, c.slide_margin),
            ForceTorqueLimit(),
            GraspLoss(),
            ObjectDrop(),
        ]
        self.grasp = GraspState()
        self.articulated_bodies = {
            int(m.geom(g).bodyid[0]) for part in world.scene.articulated for g in part.handle_geoms
        }
        ids = [m.joint(n).id for n in world.arm_joints]
        self.joint_qpos_ids = world.joint_qpos_ids(world.arm_joints)
        self.joint_ranges = m.jnt_range[ids].copy()
        self.joint_is_slide = m.jnt_type[ids] == mujoco.mjtJoint.mjJNT_SLIDE
        self.current = ActionSafety()
        self.history: list[ActionSafety] = []
        self.enabled = True
        self.wrench = np.zeros(6)
        self._active: set[FailureMode] = set()  # modes whose detector fired at the last substep

    @property
    def active_failures(self) -> frozenset[FailureMode]:
        """The modes whose detector fired at the last substep (what a failure onset is relative to)."""
        return frozenset(self._active)

    @active_failures.setter
    def active_failures(self, modes: frozenset[FailureMode]) -> None:
        self._active = set(modes)

    def reset(self) -> None:
        self.grasp = GraspState()
        self.current = ActionSafety()
        self.history = []
        self._active = set()
        self.ft.reset()
        for d in self.detectors:
            d.reset()

    def begin(self) -> None:
        self.current = ActionSafety()

    def end(self) -> ActionSafety:
        self.history.append(self.current)
        return self.current

    # -- grasp tracking ----------------------------------------------------------------------------
    def pad_contact_bodies(self, data: mujoco.MjData) -> dict[int, int]:
        """Scene body id -> number of active-arm pads touching it (0..2)."""
        gi = self.world.geoms
        return pad_contact_bodies(data, gi.pads, gi.robot, gi.body_of)

    def on_gripper_closed(self, data: mujoco.MjData) -> int:
        """After closing: hold the body touched by both pads (else nothing). Returns its id or -1."""
        both = [b for b, n in self.pad_contact_bodies(data).items() if n == 2 and b != 0]
        self.grasp = GraspState()
        if both:
            self.grasp.body = both[0]
            self.grasp.articulated = both[0] in self.articulated_bodies
        return self.grasp.body

    def on_gripper_opened(self) -> None:
        self.grasp = GraspState()

    def _update_grasp(self, data: mujoco.MjData) -> None:
        gs = self.grasp
        gs.lost = False
        if gs.body < 0:
            return
        if self.pad_contact_bodies(data).get(gs.body, 0) > 0:
            gs.lost_steps = 0
            return
        gs.lost_steps += 1
        if gs.lost_steps >= self.config.grasp_loss_steps:
            gs.lost = True

    # -- per substep -------------------------------------------------------------------------------
    def step(self, data: mujoco.MjData) -> None:
        self.wrench = self.ft.update(data)
        if not self.enabled:
            return
        self._update_grasp(data)
        g = data.contact.geom[: data.ncon]
        ctx = StepContext(
            model=self.world.model,
            data=data,
            geoms=self.world.geoms,
            contact_geoms=g,
            robot_contact=bool(g.shape[0]) and bool(self.world.geoms.robot[g].any()),
            wrench=self.wrench,
            ft_ratio=self.ft.ratio(self.wrench),
            grasp=self.grasp,
            joint_names=self.world.arm_joints,
            joint_qpos_ids=self.joint_qpos_ids,
            joint_ranges=self.joint_ranges,
            joint_is_slide=self.joint_is_slide,
        )
        active: set[FailureMode] = set()
        for det in self.detectors:  # every detector every substep: onsets need the modes' activity
            reason = det.check(ctx)
            if reason is None:
                continue
            active.add(det.mode)
            ev = FailureEvent(det.mode, reason, float(data.time))
            self.current.events.setdefault(det.mode, ev)
            if det.mode not in self._active:
                self.current.onsets.setdefault(det.mode, ev)
        self._active = active
        if self.grasp.lost:  # reported once; the gripper now holds nothing
            self.grasp = GraspState()
