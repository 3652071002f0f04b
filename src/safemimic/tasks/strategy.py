"""Strategies: scripted step sequences in the world frame, and their execution on the robot.

A strategy is a list of steps; each step belongs to one task segment (``segment`` = index into
``task.segments()``). The same steps describe the human's demonstration (the kinematic human of
:mod:`safemimic.demos` follows them) and drive the robot (:func:`run_strategy`):

======================  ===========================================================================
step                    robot execution
======================  ===========================================================================
``BaseTo(x, y, yaw)``   base to a world pose: translation (body frame, <= 0.5 m per action), then yaw
``BaseTwist(...)``      body twist split in ``pieces`` equal actions (whole-body arcs, e.g. about a hinge)
``ReachTo(pose)``       ``solve_ee`` then ``move_joints`` to a tool pose (world or base frame)
``MoveHand(delta)``     straight tool motion (world-frame translation and rotation vector), small actions
``HandTo(position)``    straight tool motion to a world position, orientation kept
``Grip(close, obj)``    close/open the gripper (``obj``: what the hand takes, for the demo)
``Wait(seconds)``       hold still
======================  ===========================================================================

Tool frame: z = approach, y = finger closing axis, origin at the finger-pad centre. Quaternions wxyz.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from safemimic.video.geometry import quat_mul
from safemimic.world.action import Action
from safemimic.world.failure_mode import FailureMode
from safemimic.world.failures.monitor import ActionSafety

if TYPE_CHECKING:
    from safemimic.tasks.base import Task
    from safemimic.world.robot.mujoco_robot import MujocoRobot

# Tool orientations in the base (or world) frame, wxyz.
SIDE = (0.7071067811865476, 0.0, 0.7071067811865476, 0.0)  # approach +x, fingers close along y
TOP_DOWN = (0.0, 1.0, 0.0, 0.0)  # approach -z, fingers close along -y


def rolled(quat: tuple[float, float, float, float], angle: float) -> tuple[float, float, float, float]:
    """``quat`` turned by ``angle`` (rad) about its own approach axis (tool z)."""
    r = np.array([np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)])
    q = quat_mul(np.asarray(quat, dtype=np.float64), r)
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def yawed(quat: tuple[float, float, float, float], yaw: float) -> tuple[float, float, float, float]:
    """``quat`` turned by ``yaw`` (rad) about the world z axis."""
    r = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    q = quat_mul(r, np.asarray(quat, dtype=np.float64))
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


@dataclass(frozen=True)
class Step:
    segment: int


@dataclass(frozen=True)
class BaseTo(Step):
    x: float
    y: float
    yaw: float = 0.0


@dataclass(frozen=True)
class BaseTwist(Step):
    twist: tuple[float, float, float]  # body (dx, dy, dyaw) of the whole motion
    pieces: int = 8


@dataclass(frozen=True)
class ReachTo(Step):
    position: tuple[float, float, float]
    quat: tuple[float, float, float, float] = SIDE
    frame: str = "world"  # or "base"


@dataclass(frozen=True)
class MoveHand(Step):
    delta: tuple[float, float, float]
    rotation: tuple[float, float, float] = (0.0, 0.0, 0.0)  # world rotation vector, rad
    max_step: float = 0.05  # m per action
    frame: str = "world"  # or "base": delta and rotation in the current base frame


@dataclass(frozen=True)
class HandTo(Step):
    """Straight tool motion to a world position (orientation kept), from the commanded tool pose."""

    position: tuple[float, float, float]
    max_step: float = 0.05


@dataclass(frozen=True)
class Grip(Step):
    close: bool
    obj: str | None = None  # object taken (close) for the kinematic human


@dataclass(frozen=True)
class Wait(Step):
    seconds: float = 0.3


@dataclass
class StepRecord:
    index: int
    step: Step
    safety: list[ActionSafety] = field(default_factory=list)
    error: str | None = None  # a step the robot could not execute (unreachable pose)

    @property
    def unsafe(self) -> bool:
        return any(s.unsafe for s in self.safety)


@dataclass
class StrategyResult:
    """What happened: per-step records, per-segment success (None: not reached), first failure."""

    records: list[StepRecord]
    segment_success: list[bool | None]

    @property
    def failure_modes(self) -> set[FailureMode]:
        return {m for r in self.records for s in r.safety for m in s.events}

    @property
    def errors(self) -> list[str]:
        return [r.error for r in self.records if r.error]

    @property
    def success(self) -> bool:
        return all(s is True for s in self.segment_success) and not self.failure_modes and not self.errors

    def describe(self) -> str:
        lines = [f"segments: {self.segment_success}"]
        for r in self.records:
            if r.unsafe or r.error:
                bad = "; ".join(s.describe() for s in r.safety if s.unsafe)
                lines.append(f"step {r.index} {r.step}: {r.error or ''} {bad}")
        return "\n".join(lines)


def _base_pose(robot: MujocoRobot) -> np.ndarray:
    d, m = robot.data, robot.model
    return np.array([d.qpos[m.joint(n).qposadr[0]] for n in ("base_x", "base_y", "base_yaw")])


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


def execute_step(robot: MujocoRobot, step: Step, seed: int = 0) -> StepRecord:
    """Execute one step on ``robot``; the record holds the safety of every action it took."""
    n0 = len(robot.monitor.history)
    rec = StepRecord(index=-1, step=step)
    x, y, yaw = _base_pose(robot)
    c, s = np.cos(yaw), np.sin(yaw)
    to_base = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1.0]])
    if isinstance(step, BaseTo):
        d = to_base @ np.array([step.x - x, step.y - y, 0.0])
        dist = float(np.linalg.norm(d[:2]))
        n = int(np.ceil(dist / 0.5)) if dist > 1e-4 else 0
        for _ in range(n):
            robot.act(Action.base(d[0] / n, d[1] / n, 0.0))
        dyaw = _wrap(step.yaw - yaw)
        k = int(np.ceil(abs(dyaw) / (np.pi / 4))) if abs(dyaw) > 1e-4 else 0
        for _ in range(k):
            robot.act(Action.base(0.0, 0.0, dyaw / k))
    elif isinstance(step, BaseTwist):
        tw = np.asarray(step.twist, dtype=np.float64) / step.pieces
        for _ in range(step.pieces):
            robot.act(Action.base(*tw))
    elif isinstance(step, ReachTo):
        p = np.asarray(step.position, dtype=np.float64)
        q = np.asarray(step.quat, dtype=np.float64)
        if step.frame == "world":
            p = to_base @ (p - np.array([x, y, 0.0]))
            q = quat_mul(np.array([np.cos(-yaw / 2), 0, 0, np.sin(-yaw / 2)]), q)
        res = robot.solve_ee(np.concatenate([p, q]), seed=seed)
        if res is None:
            rec.error = f"tool pose {np.round(p, 3).tolist()} (base frame) is out of reach"
        else:
            robot.move_joints(res.q)
    elif isinstance(step, MoveHand):
        tb = np.eye(3) if step.frame == "base" else to_base
        d = tb @ np.asarray(step.delta, dtype=np.float64)
        r = tb @ np.asarray(step.rotation, dtype=np.float64)
        n = int(max(1, np.ceil(max(np.linalg.norm(d) / step.max_step, np.linalg.norm(r) / 0.3))))
        for _ in range(n):
            robot.act(Action.ee(d / n, r / n))
    elif isinstance(step, HandTo):
        cur = robot.ee_command()[:3]
        d = to_base @ (np.asarray(step.position, dtype=np.float64) - np.array([x, y, 0.0])) - cur
        n = int(max(1, np.ceil(np.linalg.norm(d) / step.max_step)))
        for _ in range(n):
            robot.act(Action.ee(d / n))
    elif isinstance(step, Grip):
        robot.act(Action.close_gripper() if step.close else Action.open_gripper())
    elif isinstance(step, Wait):
        robot.hold(step.seconds)
    else:
        raise TypeError(
            f"unknown step {step!r}; use BaseTo, BaseTwist, ReachTo, MoveHand, HandTo, Grip or Wait"
        )
    rec.safety = list(robot.monitor.history[n0:])
    return rec


def run_strategy(
    task: Task, robot: MujocoRobot, steps: list[Step], *, stop_on_failure: bool = True, seed: int = 0
) -> StrategyResult:
    """Run ``steps`` from the robot's current state; each segment's predicate is checked when it ends.

    With ``stop_on_failure`` the run stops after the first unsafe or unexecutable step."""
    segs = task.segments()
    result = StrategyResult(records=[], segment_success=[None] * len(segs))
    for i, step in enumerate(steps):
        if not 0 <= step.segment < len(segs):
            raise ValueError(
                f"step {i} ({step}) names segment {step.segment}; the task has {len(segs)} segments"
            )
        rec = execute_step(robot, step, seed=seed + i)
        rec.index = i
        result.records.append(rec)
        last_of_segment = i + 1 == len(steps) or steps[i + 1].segment != step.segment
        if last_of_segment:
            result.segment_success[step.segment] = segs[step.segment].predicate.check(robot)
        if stop_on_failure and (rec.unsafe or rec.error):
            break
    return result
