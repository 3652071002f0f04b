"""From a task and its human demonstration to what the explorer runs.

``prepare_trial`` records (or loads from the cache) the task's human demonstration, parses and
translates it (``safemimic.video``, ``safemimic.translation``), and binds each planned segment to:

* its success check: the task's predicate for the segment with the same verb and objects (the
  simulator stands in for the paper's VLM success detector; a planned segment that matches no task
  segment gets a predicate that never holds, so a parsing error costs the trial, as it would);
* for grasping segments, the target object as the robot's perception labels it, and the human's
  approach direction (body frame of the human ~ base frame of the robot standing where the human stood).
"""

from __future__ import annotations

import dataclasses
import functools
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from safemimic.exploration.explorer import GRASPING, SegmentGoal
from safemimic.exploration.success import PredicateSuccess, ready_name
from safemimic.translation.plan import Plan
from safemimic.world.robot.mujoco_robot import MujocoRobot

DEFAULT_CACHE = Path(".cache") / "demos"


@dataclass
class Trial:
    task: Any
    robot: MujocoRobot
    plan: Plan
    goals: list[SegmentGoal]
    success: PredicateSuccess
    task_index: list[int]  # per planned segment: index of the matching task segment (-1: none)
    warnings: list[str] = field(default_factory=list)


@functools.cache
def demo_code_hash() -> str:
    """Short hash of the code a cached demonstration depends on (tasks, scenes, the demo generator and
    the track format): a change there makes every cached demonstration stale."""
    import hashlib  # noqa: PLC0415

    import safemimic  # noqa: PLC0415

    root = Path(safemimic.__file__).parent
    h = hashlib.sha1()
    for sub in ("tasks", "demos"):
        for f in sorted((root / sub).rglob("*.py")):
            h.update(f.read_bytes())
    h.update((root / "video" / "track.py").read_bytes())
    return h.hexdigest()[:10]


def demo_path(task_name: str, seed: int, style: str, layout: str | None, cache: Path) -> Path:
    return cache / f"{task_name}_s{seed}_{style}_{layout or 'default'}_{demo_code_hash()}.h5"


def load_or_record_demo(
    task: Any, seed: int, style: str = "default", layout: str | None = None, cache: Path = DEFAULT_CACHE
) -> Any:
    """The human track of ``task`` (recorded with the demo generator on first use, then cached)."""
    from safemimic.demos.generator import DemoConfig, record_demo  # noqa: PLC0415
    from safemimic.video.track import HumanTrack  # noqa: PLC0415

    path = demo_path(task.name, seed, style, layout, cache)
    if path.exists():
        try:
            return HumanTrack.load(path)
        except Exception:  # a stale or broken cache entry is re-recorded, not trusted
            path.unlink(missing_ok=True)  # (a parallel worker may have removed it first)
    track = record_demo(task, seed=seed, config=DemoConfig(style=style))
    path.parent.mkdir(parents=True, exist_ok=True)
    # Written beside, then renamed: parallel benchmark workers may record the same demonstration, and a
    # reader must never open a half-written file.
    tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp")
    try:
        track.save(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return track


def plan_from_track(track: Any) -> Plan:
    from safemimic.translation.translate import translate  # noqa: PLC0415
    from safemimic.video.parser import parse_track  # noqa: PLC0415

    return translate(track, parse_track(track), source=str(track.metadata.get("task", "")))


def _never() -> bool:
    return False


def generic_predicate(verb: str, objects: tuple[str, ...], names: dict[str, Any], robot: MujocoRobot) -> Any:
    """A success check from the verb alone, for planned segments the task does not declare (the VLM's
    role in the paper): near the target, holding it, or an articulated part moved. ``None`` if unknown."""
    from safemimic.tasks.predicates import BaseNear, Grasped, JointOpened  # noqa: PLC0415

    if not objects:
        return None
    target = names.get(objects[-1])
    if verb in ("navigate_to", "navigate_with"):
        ref = target.part_geom or target.body if target is not None else objects[-1]
        return BaseNear(ref)
    obj = names.get(objects[0])
    if verb == "reach_for_and_grasp" and obj is not None:
        return Grasped(obj.body)
    if verb in ("open", "close") and obj is not None and obj.joint:
        return JointOpened(obj.joint, 0.1 if verb == "close" else 0.5, closed=verb == "close")
    return None


def _place_references(
    objects: tuple[str, ...], names: dict[str, Any], robot: MujocoRobot
) -> tuple[int, tuple[int, ...]]:
    """(carried object's body id, the place target's reference geom ids) as the robot's perception
    labels them, matching what the track measured (``translation.place_offset``): an articulated
    target's handle, else the geoms a detector's box of it covers; ``(-1, ())`` if either is unknown."""
    from safemimic.demos.generator import detector_geoms  # noqa: PLC0415

    item, target = names.get(objects[0]), names.get(objects[-1])
    if item is None or target is None:
        return -1, ()
    m = robot.model
    geoms: tuple[int, ...]
    if target.part_geom:
        geoms = (int(m.geom(target.part_geom).id),)
    else:
        geoms = tuple(detector_geoms(m, target.body, target.name, target.extents))
    return int(m.body(item.body).id), geoms


def bind(
    plan: Plan, task: Any, robot: MujocoRobot
) -> tuple[list[SegmentGoal], PredicateSuccess, list[int], list[str]]:
    """SegmentGoals + success predicates for ``plan`` in ``task`` on ``robot`` (see module docstring)."""
    task_segs = list(task.segments())
    preds: dict[str, Any] = {}
    goals: list[SegmentGoal] = []
    index: list[int] = []
    warnings: list[str] = []
    cursor = 0
    names = {o.name: o for o in task.scene_objects()} if hasattr(task, "scene_objects") else {}
    for k, ps in enumerate(plan.segments):
        verb, objects = ps.segment.label.verb, tuple(ps.segment.label.objects)
        match = -1
        for j in range(cursor, len(task_segs)):
            if task_segs[j].verb == verb and tuple(task_segs[j].objects) == objects:
                match = j
                break
        name = f"{k}:{ps.success.name}"
        if match >= 0:
            pred = task_segs[match].predicate
            cursor = match + 1
        else:
            pred = generic_predicate(verb.value, objects, names, robot)
            warnings.append(
                f"planned segment {k} {ps.success.name} matches no segment of task {task.name}; "
                + ("checked with a generic predicate" if pred is not None else "it can never succeed")
            )
        preds[name] = _never if pred is None else (lambda p=pred: bool(p.check(robot)))
        ready = pred.before_release() if pred is not None else None
        if ready is not None:  # a place: the question asked before letting go
            preds[ready_name(name)] = lambda p=ready: bool(p.check(robot))
        index.append(match)
        target, target_geom, approach = -1, -1, None
        if ps.segment.type.value == GRASPING and objects:
            obj = names.get(objects[0])
            part = obj.part_geom if obj is not None else None
            try:
                if part:
                    target_geom = int(robot.model.geom(part).id)
                    target = int(robot.model.geom(part).bodyid[0])
                else:
                    target = int(robot.model.body(obj.body if obj is not None else objects[0]).id)
            except KeyError:
                warnings.append(f"grasp target {objects[0]!r} is not a body the robot can see")
            if ps.human_grasp is not None:
                approach = np.asarray(ps.human_grasp.approach_direction, dtype=np.float64)
        carried, ref_geoms = (
            _place_references(objects, names, robot) if ps.place_offset_body is not None else (-1, ())
        )
        goals.append(
            SegmentGoal(
                name=name,
                kind=ps.segment.type.value,
                actions=tuple(ps.actions),
                target_body=target,
                target_geom=target_geom,
                human_approach=approach,
                human_start_height=None if ps.wrist_start_body is None else float(ps.wrist_start_body[2]),
                human_grasp_height=(
                    None if ps.human_grasp is None else float(ps.human_grasp.wrist_pose_body[2])
                ),
                human_place_offset=None if not ref_geoms else np.asarray(ps.place_offset_body),
                carried_body=carried,
                place_ref_geoms=ref_geoms,
            )
        )
    return goals, PredicateSuccess(preds), index, warnings


def prepare_trial(
    task_name: str,
    seed: int,
    style: str = "default",
    layout: str | None = None,
    cache: Path = DEFAULT_CACHE,
    robot_config: Any = None,
) -> Trial:
    from safemimic.tasks.registry import make_task  # noqa: PLC0415

    task = make_task(task_name)
    if layout is not None:
        if not hasattr(task.config, "layout"):
            raise ValueError(f"task {task_name!r} has no layouts")
        task = make_task(task_name, dataclasses.replace(task.config, layout=layout))
    track = load_or_record_demo(task, seed, style, layout, cache)
    plan = plan_from_track(track)
    robot = task.make_robot(seed=seed, config=robot_config)
    goals, success, index, warnings = bind(plan, task, robot)
    return Trial(task, robot, plan, goals, success, index, warnings)
