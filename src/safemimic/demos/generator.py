"""Record a simulated human demonstration of a task as a human track file.

:func:`record_demo` plays the task's human strategy (``task.human_strategy(style)``) with a
:class:`~safemimic.demos.human.KinematicHuman` at 30 fps, reports every scene object as a detection
(articulated ones with their moving handle), applies tracker noise (:class:`TrackNoise`), optionally
renders RGB keyframes with ``mujoco.Renderer``, and attaches the ground-truth segments (verb, objects,
frame range where the human's motion and contact change: :func:`ground_truth_segments`) for measuring
the parser. Frame ``W`` of the track is the task's world frame, whose origin
is the robot's start pose: the robot watches the demonstration from where it starts.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from safemimic.demos.human import HumanFrame, KinematicHuman, PartModel, wrist_from_hand
from safemimic.tasks.base import STYLES, HumanStyle, Segment, Task
from safemimic.tasks.registry import TASKS, make_task
from safemimic.video.segment import Label, ParsedSegment, SegmentType
from safemimic.video.track import HumanTrack, TrackNoise
from safemimic.world.model import build_world

log = logging.getLogger(__name__)

# Mild tracker noise (HaMeR/SLAHMR-like jitter, a few dropouts, two distractor detections).
DEFAULT_NOISE = TrackNoise(
    hip_position_std=0.01,
    hip_yaw_std=0.02,
    wrist_position_std=0.008,
    wrist_rotation_std=0.03,
    detection_std=0.01,
    dropout_rate=0.01,
    detection_miss_rate=0.02,
    contact_flicker_rate=0.01,
    contact_noise_std=0.05,
    num_distractors=2,
)


@dataclass(frozen=True)
class DemoConfig:
    style: str = "default"  # key of safemimic.tasks.base.STYLES
    fps: float = 30.0
    noise: TrackNoise = field(default_factory=lambda: DEFAULT_NOISE)
    keyframes: int = 0  # RGB keyframes to render (0: none)
    keyframe_size: tuple[int, int] = (240, 320)  # H, W
    camera: tuple[float, float, float, float, float] = (
        -0.3,
        0.0,
        1.3,
        0.0,
        -0.25,
    )  # x, y, z, yaw, pitch (rad)


def _scene_objects(
    task: Task,
) -> tuple[list, dict[str, np.ndarray], dict[str, np.ndarray], mujoco.MjModel, mujoco.MjData]:
    scene = task.build_scene()
    world = build_world(scene)
    m = world.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    pos, part = {}, {}
    for o in scene.objects:
        pos[o.name] = d.xpos[m.body(o.body).id].copy()
        if _free_qpos(m, o.body) is None:
            # a static object (an articulated one: its closed state) is detected as a 3-D box: report
            # the centre of its geometry's box
            centre = _box_centre(m, d, o.body, o.name, o.extents)
            if centre is not None:
                pos[o.name] = centre
        if o.part_geom is not None:
            part[o.name] = d.geom_xpos[m.geom(o.part_geom).id].copy()
    return scene.objects, pos, part, m, d


def record_demo(task: Task | str, seed: int = 0, config: DemoConfig | None = None) -> HumanTrack:
    """A noisy human track of ``task`` by the demonstrator ``config.style`` (deterministic in ``seed``)."""
    cfg = config or DemoConfig()
    if isinstance(task, str):
        task = make_task(task)
    if cfg.style not in STYLES:
        raise KeyError(f"unknown demonstrator style {cfg.style!r}; choose one of {list(STYLES)}")
    style: HumanStyle = STYLES[cfg.style]
    objects, pos, part, model, data = _scene_objects(task)
    movable = {o.name: (part[o.name] if o.articulated else pos[o.name]) for o in objects}
    start = task.build_scene().robot_start
    human = KinematicHuman(
        start,
        movable,
        speed=style.speed,
        hip_height=style.hip_height,
        fps=cfg.fps,
        parts=_part_models(model, data, objects),
    )
    steps = task.human_strategy(style)
    frames = human.play(steps)
    t = len(frames)
    names = [o.name for o in objects]
    hip = np.stack([f.hip for f in frames])
    hand = np.stack([f.hand for f in frames])
    contact = np.array([f.contact for f in frames])
    # the object in contact: the one held, else the part the empty hand pushes
    in_hand = [f.held if f.held is not None else f.touched for f in frames]
    contact_obj = np.array(
        [
            names.index(h) if h in names and f.contact > 0.5 else -1
            for h, f in zip(in_hand, frames, strict=True)
        ],
        dtype=np.int32,
    )
    opos = np.zeros((len(objects), t, 3))
    ppos = np.full((len(objects), t, 3), np.nan)
    for i, o in enumerate(objects):
        if o.articulated:
            opos[i] = pos[o.name]
            ppos[i] = np.stack([f.objects[o.name] for f in frames])
        else:
            opos[i] = np.stack([f.objects[o.name] for f in frames])
    gt = ground_truth_segments(frames, task.segments())
    layout = getattr(task.config, "layout", "default")
    meta: dict[str, str | int | float | bool] = {
        "task": task.name,
        "style": style.name,
        "layout": str(layout),
        "seed": int(seed),
        "producer": "safemimic.demos",
        "frame": "task world frame; origin = robot start pose (x forward, z up)",
        "wrist_back_m": 0.08,
        "hand_axes": "z approach, y finger closing (robot tool convention)",
        "robot_start": json.dumps(list(start)),
    }
    kf = kfi = None
    if cfg.keyframes > 0:
        kf, kfi = _render_keyframes(model, data, objects, frames, cfg)
    track = HumanTrack(
        timestamps=np.arange(t) / cfg.fps,
        hip=hip,
        wrist=wrist_from_hand(hand),
        contact=contact,
        contact_object=contact_obj,
        object_names=tuple(names),
        object_categories=tuple(o.category for o in objects),
        object_articulated=np.array([o.articulated for o in objects]),
        object_positions=opos,
        object_part_positions=ppos,
        object_extents=np.array([o.extents for o in objects], dtype=np.float64),
        keyframes=kf,
        keyframe_indices=kfi,
        fps=cfg.fps,
        metadata=meta,
        ground_truth=tuple(gt),
    )
    return cfg.noise.apply(track, seed)


# frame-to-frame changes below these count as no motion (the kinematic human is exact)
_STILL_M = 1e-6  # m
_STILL_RAD = 1e-6  # rad


def ground_truth_segments(
    frames: Sequence[HumanFrame], segments: Sequence[Segment]
) -> tuple[ParsedSegment, ...]:
    """The declared ``segments`` located in the demonstration where its motion and contact change.

    Frame ``t`` of ``frames`` was played by a step of segment ``frames[t].segment``; a segment's steps
    may start with a pause or with motion of another kind (the hand going to its carrying pose before
    a walk), and may end with one (the empty hand retracting after a release). The boundaries of
    segment k (frames ``F_k`` played by its steps, half-open ``[start, end)``) are instead the
    kinematic human's own events:

    * navigation: the first to the last frame of ``F_k`` on which the hips move (x, y or yaw).
    * grasping: from the first frame on which the hand moves to the first frame of hand contact from
      then on (the touch or the grasp, possibly played by the next segment's steps).
    * manipulation: from the contact onset that ended a grasping segment just before it, else from
      the first frame on which the hand moves or its contact changes; to the frame after
      the last contact frame of ``F_k`` when the hand lets go within ``F_k`` (the release), else
      the frame after the last frame of ``F_k`` on which the hand moves.

    "First frame" means of ``F_k``, or, after a navigation segment, from the frame its hips stopped:
    hand motion after the walk still played by the navigation's steps (bringing the carried object up
    to the oven) begins what follows. Any rule that finds no such frame keeps the step range.

    ``frames``: the played frames (hip (4,) x, y, z, yaw; hand pose (7,); contact), task world frame.
    Returns one ground-truth segment per declared segment that has frames, ordered, not overlapping.
    """
    t = len(frames)
    if t == 0:
        return ()
    hip = np.stack([f.hip for f in frames])  # (T, 4) x, y, z, yaw
    hand = np.stack([f.hand for f in frames])  # (T, 7) position, quaternion
    contact = np.array([f.contact > 0.5 for f in frames])  # (T,)
    seg_of_frame = np.array([f.segment for f in frames])  # (T,)
    zero = np.zeros(1, dtype=bool)
    hip_moves = np.concatenate(
        [
            zero,
            (np.linalg.norm(np.diff(hip[:, :2], axis=0), axis=1) > _STILL_M)
            | (np.abs(np.diff(hip[:, 3])) > _STILL_RAD),
        ]
    )
    hand_moves = np.concatenate(
        [
            zero,
            (np.linalg.norm(np.diff(hand[:, :3], axis=0), axis=1) > _STILL_M)
            | (np.linalg.norm(np.diff(hand[:, 3:], axis=0), axis=1) > _STILL_RAD),
        ]
    )
    contact_changes = np.concatenate([zero, contact[1:] != contact[:-1]])
    gt: list[ParsedSegment] = []
    prev: tuple[SegmentType, int] | None = None  # type and end of the previous ground-truth segment
    for k, s in enumerate(segments):
        idx = np.flatnonzero(seg_of_frame == k)
        if idx.size == 0:
            continue
        a = int(idx[0])
        later = np.flatnonzero(seg_of_frame > k)
        b = int(later[0]) if later.size else t
        start, end = a, b
        # hand motion after the hips stopped, still played by a navigation segment's steps (bringing
        # the carried object to the oven), is the beginning of what follows
        look = prev[1] if prev is not None and prev[0] is SegmentType.NAVIGATION and prev[1] < a else a
        if s.type is SegmentType.NAVIGATION:
            on = a + np.flatnonzero(hip_moves[a:b])
            if on.size:
                start, end = int(on[0]), int(on[-1]) + 1
        elif s.type is SegmentType.GRASPING:
            on = look + np.flatnonzero(hand_moves[look:b] | hip_moves[look:b])
            if on.size:
                start = int(on[0])
            nxt = np.flatnonzero(seg_of_frame > k + 1)
            horizon = int(nxt[0]) if nxt.size else t
            touch = start + np.flatnonzero(contact[start:horizon])
            if touch.size:
                end = max(start + 1, int(touch[0]))
        else:
            if prev is not None and prev[0] is SegmentType.GRASPING:
                start = prev[1]
            else:
                on = look + np.flatnonzero(hand_moves[look:b] | contact_changes[look:b])
                if on.size:
                    start = int(on[0])
            held = a + np.flatnonzero(contact[a:b])
            if held.size and held[-1] + 1 < b:
                end = int(held[-1]) + 1
            else:
                on = a + np.flatnonzero(hand_moves[a:b])
                if on.size:
                    end = int(on[-1]) + 1
            end = max(end, start + 1)
        gt.append(
            ParsedSegment(
                type=s.type,
                label=s.label,
                start_frame=start,
                end_frame=end,
                source="ground_truth",
                contact_object=Label(s.verb, s.objects).held,
            )
        )
        prev = (s.type, end)
    return tuple(gt)


def _part_models(model: mujoco.MjModel, data: mujoco.MjData, objects: list) -> dict[str, PartModel]:
    """The articulated objects' moving parts on their joints (closed state of ``data``), for the human."""
    out: dict[str, PartModel] = {}
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    for o in objects:
        if o.part_geom is None or o.joint is None:
            continue
        j = model.joint(o.joint)
        jid, kind = int(j.id), int(model.jnt_type[j.id])
        if kind not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            continue
        body, dof = int(model.jnt_bodyid[jid]), int(model.jnt_dofadr[jid])
        sub = set()
        for b in range(model.nbody):
            k = b
            while k > 0 and k != body:
                k = int(model.body_parentid[k])
            if k == body:
                sub.add(b)
        boxes = tuple(
            (data.geom_xpos[g].copy(), data.geom_xmat[g].reshape(3, 3).copy(), model.geom_size[g].copy())
            for g in range(model.ngeom)
            if int(model.geom_bodyid[g]) in sub and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
        )
        lo, hi = (float(v) for v in model.jnt_range[jid]) if model.jnt_limited[jid] else (-np.inf, np.inf)
        out[o.name] = PartModel(
            kind="hinge" if kind == mujoco.mjtJoint.mjJNT_HINGE else "slide",
            anchor=data.xanchor[jid].copy(),
            axis=data.xaxis[jid].copy(),
            q0=float(data.qpos[model.jnt_qposadr[jid]]),
            lo=lo,
            hi=hi,
            handle=data.geom_xpos[model.geom(o.part_geom).id].copy(),
            boxes=boxes,
            mass=float(model.body_subtreemass[body]),
            com=data.subtree_com[body].copy(),
            friction=float(model.dof_frictionloss[dof]),
            damping=float(model.dof_damping[dof]),
            inertia=max(float(mass[dof, dof]), 1e-6),
        )
    return out


def _render_keyframes(
    model: mujoco.MjModel, data: mujoco.MjData, objects: list, frames: list, cfg: DemoConfig
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """RGB images of the scene (free objects where the human moved them) at evenly spaced frames."""
    h, w = cfg.keyframe_size
    try:
        renderer = mujoco.Renderer(model, height=h, width=w)
    except Exception as exc:  # noqa: BLE001 - no GL context: keyframes are optional
        log.warning("RGB keyframes skipped: mujoco.Renderer unavailable (%s); set MUJOCO_GL=egl", exc)
        return None, None
    x, y, z, yaw, pitch = cfg.camera
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance = 2.5
    cam.azimuth = float(np.degrees(yaw))
    cam.elevation = float(np.degrees(pitch))
    cam.lookat[:] = [x + 2.5 * np.cos(yaw), y + 2.5 * np.sin(yaw), z - 2.5 * np.sin(-pitch)]
    idx = np.linspace(0, len(frames) - 1, cfg.keyframes).round().astype(np.int64)
    idx = np.unique(idx)
    images = []
    free = {
        o.name: m_adr
        for o in objects
        if not o.articulated
        for m_adr in [_free_qpos(model, o.body)]
        if m_adr is not None
    }
    for i in idx:
        for name, adr in free.items():
            data.qpos[adr : adr + 3] = frames[i].objects[name]
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera=cam)
        images.append(renderer.render().copy())
    renderer.close()
    return np.stack(images).astype(np.uint8), idx


# Geom-name keys of objects that share their body with another object (the sink is the counter's
# basin): the detector's box of such an object covers only the geoms whose names contain a key.
_GEOM_KEYS: dict[str, tuple[str, ...]] = {"sink": ("sink", "basin")}


def detector_geoms(
    model: mujoco.MjModel,
    body: str,
    name: str,
    extents: tuple[float, float, float],
    data: mujoco.MjData | None = None,
) -> list[int]:
    """Ids of the box geoms an RGB-D detector's 3-D box of object ``name`` covers: a geom called
    ``name`` that alone has the object's ``extents`` (a whiteboard on its mount); else the box geoms of
    ``body`` and its children whose names contain one of the object's keys (``_GEOM_KEYS``, default
    ``name``) if any, else all of them. ``data`` (for the geoms' orientation) defaults to the model's
    initial state."""
    if data is None:
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
    gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
    if gid >= 0 and model.geom_type[gid] == mujoco.mjtGeom.mjGEOM_BOX:
        size = 2.0 * np.abs(data.geom_xmat[gid].reshape(3, 3)) @ model.geom_size[gid]
        if np.all(np.abs(size - np.asarray(extents)) < 0.02):
            return [int(gid)]
    keys = _GEOM_KEYS.get(name, (name,))
    root = model.body(body).id
    sub = set()
    for i in range(model.nbody):
        j = i
        while j > 0 and j != root:
            j = int(model.body_parentid[j])
        if j == root:
            sub.add(i)
    geoms = [g for g in range(model.ngeom) if int(model.geom_bodyid[g]) in sub]
    named = [g for g in geoms if any(k in model.geom(g).name for k in keys)]
    return [g for g in (named or geoms) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX]


def _box_centre(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    body: str,
    name: str,
    extents: tuple[float, float, float],
) -> np.ndarray | None:
    """Centre of the world AABB of the geoms :func:`detector_geoms` picks (what an RGB-D detector's
    3-D box is centred on)."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for g in detector_geoms(model, body, name, extents, data):
        half = np.abs(data.geom_xmat[g].reshape(3, 3)) @ model.geom_size[g]
        lo = np.minimum(lo, data.geom_xpos[g] - half)
        hi = np.maximum(hi, data.geom_xpos[g] + half)
    return (lo + hi) / 2.0 if np.all(np.isfinite(lo)) else None


def _free_qpos(model: mujoco.MjModel, body: str) -> int | None:
    b = model.body(body)
    if b.jntnum[0] == 0 or model.jnt_type[b.jntadr[0]] != mujoco.mjtJoint.mjJNT_FREE:
        return None
    return int(model.jnt_qposadr[b.jntadr[0]])


def write_demo(task: Task | str, path: str | Path, seed: int = 0, config: DemoConfig | None = None) -> Path:
    """Record and save a demonstration (HDF5); returns the path."""
    return record_demo(task, seed, config).save(path)


__all__ = ["DEFAULT_NOISE", "TASKS", "DemoConfig", "ground_truth_segments", "record_demo", "write_demo"]
