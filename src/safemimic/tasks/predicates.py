"""Success predicates of task segments, computed from simulator state only.

A predicate is a small frozen dataclass called as ``pred(model, data) -> bool`` (``pred.check(robot)``
is the same on a ``MujocoRobot``). Names refer to bodies, geoms and joints of the compiled model. Frames:
world, metres, radians; the robot base pose is read from the ``base_x``, ``base_y``, ``base_yaw`` joints.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import mujoco
import numpy as np

from safemimic.tasks.scenes.whiteboard import ink_tracker_of
from safemimic.world.failures.monitor import pad_contact_bodies
from safemimic.world.frames import world_to_base
from safemimic.world.robot.tiago import ROBOT_GROUP

PAD_GEOMS = ("gripper_right_left_finger_pad", "gripper_right_right_finger_pad")
# m above a place region's top from which letting go still counts as placing (the object drops in:
# boxing's human lets the package go 13-19 cm above the box's rim)
RELEASE_DROP = 0.25


class Predicate:
    """Base class: ``__call__(model, data) -> bool``; ``describe()`` says what it checks."""

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        raise NotImplementedError

    def check(self, robot: object) -> bool:
        """Evaluate on a robot exposing ``model`` and ``data`` (``MujocoRobot``)."""
        return bool(self(robot.model, robot.data))  # type: ignore[attr-defined]

    def describe(self) -> str:
        return repr(self)

    def before_release(self) -> Predicate | None:
        """For a goal reached by letting go of a held object (a place): the check that letting go now
        would reach it, while the object is still held. ``None`` for goals of any other kind."""
        return None


def base_pose(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """(3,) world x, y, yaw of the robot base."""
    return np.array([data.qpos[model.joint(n).qposadr[0]] for n in ("base_x", "base_y", "base_yaw")])


def to_base_frame(model: mujoco.MjModel, data: mujoco.MjData, p: np.ndarray) -> np.ndarray:
    """World point ``p`` (3,) in the robot base frame (x forward, y left)."""
    return world_to_base(p, base_pose(model, data))


def entity_position(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> np.ndarray:
    """World position of a geom called ``name``, else of the body called ``name``."""
    gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
    if gid >= 0:
        return data.geom_xpos[gid].copy()
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    if bid < 0:
        raise KeyError(f"no geom or body named {name!r} in the model; check the task's object names")
    return data.xpos[bid].copy()


def pads_touching(model: mujoco.MjModel, data: mujoco.MjData, body: int) -> int:
    """Number of the right gripper's finger pads in contact with body id ``body`` (0..2)."""
    pads = np.zeros(model.ngeom, dtype=bool)
    pads[[model.geom(p).id for p in PAD_GEOMS]] = True
    return pad_contact_bodies(data, pads, model.geom_group == ROBOT_GROUP, model.geom_bodyid).get(body, 0)


@dataclass(frozen=True)
class BaseNear(Predicate):
    """The base is within reach of ``target`` (geom or body): the target lies in the box ``reach`` of the
    base frame ((x_lo, x_hi), (y_lo, y_hi)), default 0.3-0.9 m ahead and 0.65 m right to 0.35 m left."""

    target: str
    reach: tuple[tuple[float, float], tuple[float, float]] = ((0.3, 0.9), (-0.65, 0.35))

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        p = to_base_frame(model, data, entity_position(model, data, self.target))
        (xl, xh), (yl, yh) = self.reach
        return bool(xl <= p[0] <= xh and yl <= p[1] <= yh)


@dataclass(frozen=True)
class Grasped(Predicate):
    """Both finger pads touch body ``body`` (an object or the body of an articulated part)."""

    body: str

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        return pads_touching(model, data, model.body(self.body).id) == 2


@dataclass(frozen=True)
class LiftedAndHeld(Predicate):
    """``body`` is held by both pads and its lowest point is ``min_height`` above the surface it started on
    (``start_z`` = its initial centre height; lifted means centre z > start_z + min_height)."""

    body: str
    start_z: float
    min_height: float = 0.03

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        bid = model.body(self.body).id
        return bool(
            pads_touching(model, data, bid) == 2 and data.xpos[bid][2] > self.start_z + self.min_height
        )


@dataclass(frozen=True)
class InRegion(Predicate):
    """The centre of body ``body`` lies in the world box ``lo``..``hi`` (optionally: not held anymore)."""

    body: str
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    released: bool = False

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        bid = model.body(self.body).id
        p = data.xpos[bid]
        inside = bool(np.all(p >= np.asarray(self.lo)) and np.all(p <= np.asarray(self.hi)))
        if self.released:
            inside = inside and pads_touching(model, data, bid) == 0
        return inside

    def before_release(self) -> Predicate | None:
        """Centre in the region or up to ``RELEASE_DROP`` above it, held or not."""
        return _raised_unreleased(self)


def _raised_unreleased(p: InRegion | InBodyRegion) -> Predicate | None:
    """``p`` without its release condition and with its region's top ``RELEASE_DROP`` higher (its
    frame's z); None if ``p`` does not ask for a release."""
    if not p.released:
        return None
    return replace(p, released=False, hi=(p.hi[0], p.hi[1], p.hi[2] + RELEASE_DROP))


@dataclass(frozen=True)
class InBodyRegion(Predicate):
    """Like :class:`InRegion` with the box given in the frame of body ``frame`` (moves with a drawer)."""

    body: str
    frame: str
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    released: bool = False

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        bid, fid = model.body(self.body).id, model.body(self.frame).id
        rel = data.xmat[fid].reshape(3, 3).T @ (data.xpos[bid] - data.xpos[fid])
        inside = bool(np.all(rel >= np.asarray(self.lo)) and np.all(rel <= np.asarray(self.hi)))
        if self.released:
            inside = inside and pads_touching(model, data, bid) == 0
        return inside

    def before_release(self) -> Predicate | None:
        """Centre in the region or up to ``RELEASE_DROP`` above it (along the frame's z), held or not."""
        return _raised_unreleased(self)


@dataclass(frozen=True)
class ToolNear(Predicate):
    """The tool point (finger-pad centre) is within ``distance`` m of a box geom of body ``body`` (a part
    about to be pushed with the closed gripper, which ``Grasped`` cannot see)."""

    body: str
    distance: float = 0.06

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        tool = np.mean([data.geom_xpos[model.geom(p).id] for p in PAD_GEOMS], axis=0)
        bid = model.body(self.body).id
        for g in np.flatnonzero(model.geom_bodyid == bid):
            if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX:
                continue
            rot = data.geom_xmat[g].reshape(3, 3)
            local = rot.T @ (tool - data.geom_xpos[g])
            if float(np.linalg.norm(np.maximum(np.abs(local) - model.geom_size[g], 0.0))) <= self.distance:
                return True
        return False


@dataclass(frozen=True)
class JointOpened(Predicate):
    """Joint ``joint`` is past ``fraction`` of its range from the lower end (``closed=True``: below it)."""

    joint: str
    fraction: float
    closed: bool = False

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        j = model.joint(self.joint)
        lo, hi = model.jnt_range[j.id]
        f = (data.qpos[j.qposadr[0]] - lo) / (hi - lo)
        return bool(f <= self.fraction) if self.closed else bool(f >= self.fraction)


@dataclass(frozen=True)
class JointAbove(Predicate):
    """Joint ``joint`` is at or above ``value`` (rad or m), e.g. a faucet lever toggled past its threshold."""

    joint: str
    value: float

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        return bool(data.qpos[model.joint(self.joint).qposadr[0]] >= self.value)


@dataclass(frozen=True)
class InkErased(Predicate):
    """At least ``fraction`` of the ink cells are erased (needs an ``InkTracker`` attached to the robot)."""

    fraction: float = 0.9

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        tr = ink_tracker_of(data)
        if tr is None:
            raise RuntimeError(
                "no ink tracker on this robot: build it with task.make_robot() so the ink is tracked"
            )
        return tr.fraction_erased >= self.fraction


@dataclass(frozen=True)
class AllOf(Predicate):
    parts: tuple[Predicate, ...]

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        return all(p(model, data) for p in self.parts)
