"""Human-to-robot motion translation (paper Sec. III-A, last paragraph).

* Navigation: the robot starts close to the human's initial location; the hip trajectory becomes
  relative base motions: the planar hip pose (x, y, yaw) at resampled waypoints, and between two
  waypoints the body twist ``xi = log(H_k^-1 H_k+1)`` (SE(2)), split into equal parts that respect
  the per-action limits. :meth:`Action.base` integrates a constant body twist, so the actions compose
  exactly to ``H_start^-1 H_end``.
* Grasping and manipulation: the wrist pose is expressed in the human body frame B (origin on the
  floor under the hip, x = facing, z up, like the robot base frame), resampled by path length, and
  turned into frame-to-frame deltas: translation ``p_k+1 - p_k`` and rotation vector
  ``log(R_k+1 R_k^T)`` (applied on the left, as :meth:`Action.ee` defines), each split so that no
  action exceeds 0.15 m (paper) or the rotation limit. The translations sum exactly to the wrist
  displacement in B and the rotations compose exactly to its rotation.
* The human grasp (wrist pose at contact onset in B and the object's position in B) is kept.
* So is the wrist pose in B at each stationary segment's start (its height above the floor).
* For a place, where the human let the carried object go relative to the place target, in the body
  frame at the segment's start (:func:`place_offset`; ours, not in the paper): the hand's deltas put
  the object there only if it starts where the human's did relative to the target.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from safemimic.translation.plan import HumanGrasp, Plan, PlannedSegment, SuccessSpec
from safemimic.video.features import TrackView
from safemimic.video.geometry import (
    moving_average,
    quat_conj,
    quat_from_yaw,
    quat_mul,
    quat_normalize,
    quat_to_rotvec,
    rot_z,
    se2_log,
    se2_relative,
)
from safemimic.video.segment import ParsedSegment, SegmentType, Verb
from safemimic.video.track import HumanTrack
from safemimic.world.action import (
    MAX_BASE_ROTATION,
    MAX_BASE_TRANSLATION,
    MAX_EE_ROTATION,
    MAX_EE_TRANSLATION,
    Action,
)

BodyFrameMode = Literal["per_frame", "segment_start"]


@dataclass(frozen=True)
class TranslationConfig:
    """Resampling and limits of the translation.

    Attributes:
        max_ee_translation: m per end-effector action. Paper (Appendix A): deltas in [0, 0.15].
        max_ee_rotation: rad per end-effector action (the robot's limit; not in the paper).
        arm_spacing: m of wrist path between two arm waypoints. Deviation: not in the paper; a few
            centimetres keep curved paths (placing over a shelf lip) while giving a short action list
            for safe exploration.
        arm_rotation_spacing: rad of wrist rotation between two arm waypoints. Deviation.
        max_base_translation, max_base_rotation: per base action. Deviation: the paper sends
            "relative position and yaw commands" without a size; 0.3 m / 0.5 rad steps keep them
            checkable by the safety Q-functions and undoable one by one.
        base_spacing, base_rotation_spacing: hip path between two base waypoints. Deviation.
        smoothing_s: moving average (s) on hip and wrist trajectories before resampling, against
            tracker jitter. Deviation; 0 reproduces the raw track exactly.
        body_frame: ``per_frame`` expresses the wrist in the body frame of each frame (paper: "hand
            pose relative to the human body"); ``segment_start`` in the body frame at the segment's
            first frame (keeps body motion in the hand path).
        body_motion_threshold: if the hip moves more than (m, rad) this during a grasping or
            manipulation segment (e.g. stepping back while opening a fridge), that segment uses
            ``segment_start`` so the hand path still includes the body's motion (the robot's base
            stays). Defaults: the paper's navigation thresholds. Deviation.
    """

    max_ee_translation: float = MAX_EE_TRANSLATION
    max_ee_rotation: float = MAX_EE_ROTATION
    arm_spacing: float = 0.05
    arm_rotation_spacing: float = 0.3
    max_base_translation: float = 0.3
    max_base_rotation: float = 0.5
    base_spacing: float = 0.25
    base_rotation_spacing: float = 0.35
    smoothing_s: float = 0.2
    body_frame: BodyFrameMode = "per_frame"
    body_motion_threshold: tuple[float, float] = (0.07, 0.2)

    def __post_init__(self) -> None:
        if not 0 < self.max_ee_translation <= MAX_EE_TRANSLATION:
            raise ValueError(f"max_ee_translation must be in (0, {MAX_EE_TRANSLATION}] m")
        if not 0 < self.max_ee_rotation <= MAX_EE_ROTATION:
            raise ValueError(f"max_ee_rotation must be in (0, {MAX_EE_ROTATION}] rad")
        if not 0 < self.max_base_translation <= MAX_BASE_TRANSLATION:
            raise ValueError(f"max_base_translation must be in (0, {MAX_BASE_TRANSLATION}] m")
        if not 0 < self.max_base_rotation <= MAX_BASE_ROTATION:
            raise ValueError(f"max_base_rotation must be in (0, {MAX_BASE_ROTATION:.3f}] rad")
        if self.body_frame not in ("per_frame", "segment_start"):
            raise ValueError(f"body_frame must be 'per_frame' or 'segment_start', got {self.body_frame!r}")
        for name in ("arm_spacing", "arm_rotation_spacing", "base_spacing", "base_rotation_spacing"):
            if getattr(self, name) <= 0:
                raise ValueError(f"TranslationConfig.{name} must be positive")


# -------------------------------------------------------------------------------------------------
# trajectories
# -------------------------------------------------------------------------------------------------
def _smooth_quats(q: np.ndarray, width: int) -> np.ndarray:
    """(N, 4) quaternions: sign made continuous, moving-averaged, renormalised."""
    q = np.array(q, dtype=np.float64)
    if q.shape[0] > 1:
        flip = np.cumprod(np.where(np.sum(q[1:] * q[:-1], axis=1) < 0, -1.0, 1.0))
        q[1:] *= flip[:, None]
    return quat_normalize(moving_average(q, width))


def hip_poses(track: HumanTrack, start: int, end: int, smoothing_frames: int = 0) -> np.ndarray:
    """(N, 3) planar hip poses (x, y, yaw) in W for frames ``start .. end`` inclusive (end clipped)."""
    xy = moving_average(track.hip[:, :2], smoothing_frames)
    yaw = moving_average(np.unwrap(track.hip[:, 3]), smoothing_frames)
    e = min(end, track.num_frames - 1)
    return np.concatenate([xy[start : e + 1], yaw[start : e + 1, None]], axis=1)


def wrist_in_body(
    track: HumanTrack,
    start: int,
    end: int,
    smoothing_frames: int = 0,
    mode: BodyFrameMode = "per_frame",
) -> np.ndarray:
    """(N, 7) wrist pose (position, quaternion wxyz) in the body frame B for frames ``start .. end``.

    B: origin at the hip's floor projection, x = hip yaw direction, z up. ``per_frame`` uses each
    frame's hip, ``segment_start`` the hip at ``start`` for every frame.
    """
    e = min(end, track.num_frames - 1)
    hip = hip_poses(track, 0, track.num_frames - 1, smoothing_frames)[start : e + 1]
    if mode == "segment_start":
        hip = np.repeat(hip[:1], hip.shape[0], axis=0)
    pos = moving_average(track.wrist[:, :3], smoothing_frames)[start : e + 1]
    quat = _smooth_quats(track.wrist[:, 3:], smoothing_frames)[start : e + 1]
    rel = pos - np.concatenate([hip[:, :2], np.zeros((hip.shape[0], 1))], axis=1)
    p_body = rot_z(-hip[:, 2], rel)
    q_body = quat_normalize(quat_mul(quat_from_yaw(-hip[:, 2]), quat))
    return np.concatenate([p_body, q_body], axis=1)


def _waypoints(step_progress: np.ndarray) -> np.ndarray:
    """Indices where cumulative progress (in units of one spacing) crosses an integer, plus both ends."""
    progress = np.concatenate([[0.0], np.cumsum(step_progress)])
    marks = np.floor(progress + 1e-9)
    idx = np.flatnonzero(np.diff(marks) > 0) + 1
    n = progress.shape[0]
    return np.unique(np.concatenate([[0], idx, [n - 1]])).astype(int)


def base_actions(poses: np.ndarray, config: TranslationConfig | None = None) -> list[Action]:
    """Base actions following (N, 3) planar poses (x, y, yaw in W); they compose to ``P0^-1 P_N-1``."""
    cfg = config or TranslationConfig()
    if poses.shape[0] < 2:
        return []
    step = (
        np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1) / cfg.base_spacing
        + np.abs(np.diff(poses[:, 2])) / cfg.base_rotation_spacing
    )
    wp = _waypoints(step)
    rel = se2_relative(poses[wp[:-1]], poses[wp[1:]])
    xi = se2_log(rel)  # (W-1, 3) body twists, exp(xi) == rel exactly
    parts = np.maximum(
        1,
        np.ceil(
            np.maximum(
                np.linalg.norm(xi[:, :2], axis=1) / cfg.max_base_translation,
                np.abs(xi[:, 2]) / cfg.max_base_rotation,
            )
            - 1e-9
        ),
    ).astype(int)
    out: list[Action] = []
    for twist, k in zip(xi, parts, strict=True):
        if not np.any(np.abs(twist) > 1e-12):
            continue
        a = Action.base(*(twist / k)).validate()
        out.extend([a] * int(k))
    return out


def ee_actions(wrist_body: np.ndarray, config: TranslationConfig | None = None) -> list[Action]:
    """End-effector delta actions following (N, 7) wrist poses in the body frame.

    The translations sum to ``p[-1] - p[0]`` and the left-applied rotations compose to
    ``R[-1] R[0]^T`` exactly; every action is within the translation and rotation limits.
    """
    cfg = config or TranslationConfig()
    if wrist_body.shape[0] < 2:
        return []
    p, q = wrist_body[:, :3], quat_normalize(wrist_body[:, 3:])
    dq_step = quat_mul(q[1:], quat_conj(q[:-1]))
    step = (
        np.linalg.norm(np.diff(p, axis=0), axis=1) / cfg.arm_spacing
        + np.linalg.norm(quat_to_rotvec(dq_step), axis=1) / cfg.arm_rotation_spacing
    )
    wp = _waypoints(step)
    dp = p[wp[1:]] - p[wp[:-1]]
    dr = quat_to_rotvec(quat_mul(q[wp[1:]], quat_conj(q[wp[:-1]])))
    parts = np.maximum(
        1,
        np.ceil(
            np.maximum(
                np.linalg.norm(dp, axis=1) / cfg.max_ee_translation,
                np.linalg.norm(dr, axis=1) / cfg.max_ee_rotation,
            )
            - 1e-9
        ),
    ).astype(int)
    out: list[Action] = []
    for t, r, k in zip(dp, dr, parts, strict=True):
        if not (np.any(np.abs(t) > 1e-12) or np.any(np.abs(r) > 1e-12)):
            continue
        a = Action.ee(t / k, r / k).validate()
        out.extend([a] * int(k))
    return out


# -------------------------------------------------------------------------------------------------
# plan
# -------------------------------------------------------------------------------------------------
_RELEASE_VERBS = (Verb.PLACE, Verb.OPEN, Verb.CLOSE)


def human_grasp(
    track: HumanTrack, segment: ParsedSegment, view: TrackView | None = None
) -> HumanGrasp | None:
    """The human grasp at the end of a grasping segment (the contact onset), or None."""
    if segment.type is not SegmentType.GRASPING:
        return None
    name = segment.contact_object or segment.objects[0]
    if name not in track.object_names:
        return None
    i = track.object_index(name)
    f = min(segment.end_frame, track.num_frames - 1)
    view = view or TrackView.of(track, 0)
    obj = view.grasp_points(track, f)[i]
    if not np.all(np.isfinite(obj)):
        return None
    w = wrist_in_body(track, f, f)[0]
    hip = track.hip[f]
    obj_b = rot_z(-hip[3], obj - np.array([hip[0], hip[1], 0.0]))
    return HumanGrasp(frame=f, object=name, wrist_pose_body=w, object_position_body=obj_b)


_PLACE_WINDOW = 5  # frames (at 30 fps, 0.17 s) whose median offset is kept


def place_offset(track: HumanTrack, segment: ParsedSegment, smoothing_frames: int = 0) -> np.ndarray | None:
    """(3,) for a place segment ``place X in Y``: X's position minus Y's reference point where the
    hand lets go (the median over the segment's last ``_PLACE_WINDOW`` frames where both are
    detected), in the body frame B of the segment's first frame (m; the frame its actions are in: the
    robot's base does not move in it; its yaw smoothed like the actions' over ``smoothing_frames``).
    Y's reference point is its moving part (a drawer's handle) if Y is articulated, else Y's position
    (the centre of its detected box). None for other segments, where the track lacks either object, or
    an articulated Y's part."""
    objects = segment.label.objects
    if segment.verb is not Verb.PLACE or len(objects) < 2:
        return None
    if objects[0] not in track.object_names or objects[-1] not in track.object_names:
        return None
    f = min(segment.end_frame, track.num_frames - 1)
    window = slice(max(segment.start_frame, f - _PLACE_WINDOW + 1), f + 1)  # the last frames: a tracker
    # drops and jitters (boxing seed 108: the package undetected at the last frame, +-2 cm frame to frame)
    j = track.object_index(objects[-1])
    refs = track.object_positions[j, window]
    if track.object_articulated[j]:
        if track.object_part_positions is None:
            return None  # the robot would see the handle: no body position stands in for it
        refs = track.object_part_positions[j, window]
    rel = track.object_positions[track.object_index(objects[0]), window] - refs  # (W, 3)
    rel = rel[np.all(np.isfinite(rel), axis=1)]
    if rel.shape[0] == 0:
        return None
    rel = np.median(rel, axis=0)
    s = min(segment.start_frame, f)
    return rot_z(-float(hip_poses(track, s, s, smoothing_frames)[0, 2]), rel[None])[0]


def translate_segment(
    track: HumanTrack,
    segment: ParsedSegment,
    config: TranslationConfig | None = None,
    view: TrackView | None = None,
) -> PlannedSegment:
    """Robot actions, human grasp and success name of one parsed segment."""
    cfg = config or TranslationConfig()
    w = max(0, int(round(cfg.smoothing_s * track.fps)))
    s, e = segment.start_frame, min(segment.end_frame, track.num_frames - 1)
    actions: list[Action]
    wrist_start = None
    if segment.type is SegmentType.NAVIGATION:
        actions = base_actions(hip_poses(track, s, e, w), cfg)
    else:
        mode: BodyFrameMode = cfg.body_frame
        hp = hip_poses(track, s, e, w)
        moved = float(np.linalg.norm(hp[-1, :2] - hp[0, :2]))
        turned = float(abs(hp[-1, 2] - hp[0, 2]))
        if moved > cfg.body_motion_threshold[0] or turned > cfg.body_motion_threshold[1]:
            mode = "segment_start"
        wrist = wrist_in_body(track, s, e, w, mode)  # (N, 7)
        wrist_start = wrist[0]
        actions = ee_actions(wrist, cfg)
        if segment.verb is Verb.REACH_FOR_AND_GRASP:
            actions.append(Action.close_gripper())
        elif segment.verb in _RELEASE_VERBS:
            actions.append(Action.open_gripper())
    return PlannedSegment(
        segment=segment,
        actions=tuple(actions),
        success=SuccessSpec.from_label(segment.label),
        human_grasp=human_grasp(track, segment, view),
        wrist_start_body=wrist_start,
        place_offset_body=place_offset(track, segment, w),
    )


def translate(
    track: HumanTrack,
    segments: Sequence[ParsedSegment],
    config: TranslationConfig | None = None,
    source: str = "",
) -> Plan:
    """Translate parsed segments of ``track`` into a :class:`Plan` of robot actions."""
    view = TrackView.of(track, 0)
    planned = tuple(translate_segment(track, seg, config, view) for seg in segments)
    meta = {k: v for k, v in track.metadata.items() if k in ("task", "style", "layout", "seed")}
    return Plan(segments=planned, fps=track.fps, source=source, metadata=meta)
