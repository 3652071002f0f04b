from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest

from safemimic.translation.plan import SuccessSpec
from safemimic.translation.translate import (
    TranslationConfig,
    base_actions,
    ee_actions,
    hip_poses,
    translate,
    wrist_in_body,
)
from safemimic.video.geometry import (
    quat_conj,
    quat_from_yaw,
    quat_mul,
    quat_normalize,
    quat_to_rotvec,
    rotvec_to_quat,
    se2_compose,
    se2_exp,
    se2_log,
    se2_relative,
)
from safemimic.video.parser import parse_track
from safemimic.video.segment import SegmentType, Verb
from safemimic.video.synthetic import generate_demo
from safemimic.video.track import TrackNoise
from safemimic.world.action import MAX_EE_ROTATION, MAX_EE_TRANSLATION, Action

EXACT = TranslationConfig(smoothing_s=0.0)


def _compose_base(actions: Sequence[Action]) -> np.ndarray:
    pose = np.zeros(3)
    for a in actions:
        pose = se2_compose(pose, se2_exp(a.base_twist))
    return pose


def _random_wrist(rng: np.random.Generator, n: int = 200) -> np.ndarray:
    p = np.cumsum(rng.normal(0, 0.01, (n, 3)), axis=0) + (0.4, -0.2, 0.9)
    q = quat_normalize(np.cumsum(rng.normal(0, 0.02, (n, 4)), axis=0) + (1, 0, 0, 0))
    return np.concatenate([p, q], axis=1)


def test_se2_log_is_the_inverse_of_the_integrated_twist() -> None:
    rng = np.random.default_rng(0)
    poses = np.column_stack([rng.normal(0, 1, (50, 2)), rng.uniform(-3, 3, 50)])
    np.testing.assert_allclose(se2_exp(se2_log(poses)), poses, atol=1e-12)


def test_ee_deltas_are_bounded_and_sum_to_the_relative_wrist_motion() -> None:
    rng = np.random.default_rng(1)
    for _ in range(5):
        wb = _random_wrist(rng)
        acts = ee_actions(wb, TranslationConfig(arm_spacing=0.2))  # coarse waypoints force splitting
        assert acts
        assert max(np.linalg.norm(a.ee_translation) for a in acts) <= MAX_EE_TRANSLATION + 1e-12
        assert max(np.linalg.norm(a.ee_rotation) for a in acts) <= MAX_EE_ROTATION + 1e-12
        np.testing.assert_allclose(
            np.sum([a.ee_translation for a in acts], axis=0), wb[-1, :3] - wb[0, :3], atol=1e-12
        )
        q = wb[0, 3:]
        for a in acts:  # Action.ee rotations apply on the left: R <- exp(r) R
            q = quat_mul(rotvec_to_quat(a.ee_rotation), q)
        assert np.linalg.norm(quat_to_rotvec(quat_mul(q, quat_conj(wb[-1, 3:])))) < 1e-9
        # the waypoints follow the path: replaying the deltas visits points on the trajectory
        pts = wb[0, :3] + np.cumsum([a.ee_translation for a in acts], axis=0)
        dist = np.min(np.linalg.norm(pts[:, None] - wb[None, :, :3], axis=2), axis=1)
        assert dist.max() < 0.15


def test_base_motions_compose_to_the_hip_displacement() -> None:
    track = generate_demo("shelving", "steady", seed=3)
    for seg in (s for s in parse_track(track) if s.type is SegmentType.NAVIGATION):
        hp = hip_poses(track, seg.start_frame, seg.end_frame)
        acts = base_actions(hp, EXACT)
        assert all(a.moves_base and not a.moves_arm for a in acts)
        assert max(np.linalg.norm(a.base_twist[:2]) for a in acts) <= EXACT.max_base_translation + 1e-12
        assert max(abs(a.base_twist[2]) for a in acts) <= EXACT.max_base_rotation + 1e-12
        np.testing.assert_allclose(_compose_base(acts), se2_relative(hp[0], hp[-1]), atol=1e-9)


def test_base_motion_of_a_hand_made_arc() -> None:
    t = np.linspace(0, 1, 61)
    poses = np.column_stack([2.0 * np.sin(t), 2.0 * (1 - np.cos(t)), t])  # a 2 m radius arc, 1 rad
    acts = base_actions(poses, EXACT)
    np.testing.assert_allclose(_compose_base(acts), se2_relative(poses[0], poses[-1]), atol=1e-12)
    # forward motion in the body frame: no sideways component along a tangent-following arc
    assert max(abs(a.base_twist[1]) for a in acts) < 1e-3


def test_wrist_in_body_frame() -> None:
    track = generate_demo("boxing", "steady", seed=0)
    wb = wrist_in_body(track, 0, track.num_frames - 1)
    f = 100
    hip = track.hip[f]
    expect = quat_mul(quat_from_yaw(-hip[3]), track.wrist[f, 3:])
    c, s = np.cos(hip[3]), np.sin(hip[3])
    d = track.wrist[f, :3] - (hip[0], hip[1], 0.0)
    np.testing.assert_allclose(wb[f, :3], (c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]), atol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(wb[f, 3:] * expect)), 1.0, atol=1e-12)
    assert abs(wb[0, 1]) < 0.5 and 0.5 < wb[0, 2] < 1.2  # right hand beside the hip, at hip height


def test_plan_of_a_parsed_demo() -> None:
    noise = TrackNoise(hip_position_std=0.01, wrist_position_std=0.01, wrist_rotation_std=0.03)
    track = generate_demo("store_in_drawer", "steady", seed=1, noise=noise)
    segs = parse_track(track)
    plan = translate(track, segs, source="demo")
    assert len(plan) == len(segs) and plan.num_actions == len(plan.actions)
    for ps in plan.segments:
        assert ps.success == SuccessSpec(ps.segment.verb, ps.segment.objects)
        for a in ps.actions:
            a.validate()
        if ps.segment.type is SegmentType.NAVIGATION:
            assert all(a.moves_base for a in ps.actions)
        else:
            assert not any(a.moves_base for a in ps.actions)
        if ps.segment.verb is Verb.REACH_FOR_AND_GRASP:
            assert ps.actions[-1].gripper_command == -1.0  # close at contact onset
            g = ps.human_grasp
            assert g is not None and g.object == ps.segment.objects[0] and g.frame == ps.segment.end_frame
            assert np.linalg.norm(g.wrist_relative_to_object) < 0.1  # the hand is at the object
            assert g.wrist_pose_body[0] > 0.2  # in front of the body
        else:
            assert ps.human_grasp is None
        if ps.segment.verb in (Verb.PLACE, Verb.OPEN, Verb.CLOSE):
            assert ps.actions[-1].gripper_command == 1.0  # open at release
    assert plan.segments[0].success.name == "navigate_to(drawer)"
    assert plan.to_dict()["num_actions"] == plan.num_actions


def test_smoothed_translation_sums_to_the_smoothed_motion() -> None:
    track = generate_demo("shelving", "brisk", seed=2, noise=TrackNoise(wrist_position_std=0.01))
    seg = next(s for s in parse_track(track) if s.verb is Verb.PLACE)
    cfg = TranslationConfig()
    w = int(round(cfg.smoothing_s * track.fps))
    wb = wrist_in_body(track, seg.start_frame, seg.end_frame, w)
    acts = [a for a in translate(track, [seg], cfg).segments[0].actions if not a.is_gripper]
    np.testing.assert_allclose(
        np.sum([a.ee_translation for a in acts], axis=0), wb[-1, :3] - wb[0, :3], atol=1e-12
    )


def test_stationary_segments_keep_the_wrists_start_pose_in_the_body_frame() -> None:
    track = generate_demo("shelving", "brisk", seed=2, noise=TrackNoise(wrist_position_std=0.01))
    segs = parse_track(track)
    cfg = TranslationConfig()
    w = int(round(cfg.smoothing_s * track.fps))
    plan = translate(track, segs, cfg)
    for seg, ps in zip(segs, plan.segments, strict=True):
        if seg.type is SegmentType.NAVIGATION:
            assert ps.wrist_start_body is None and ps.to_dict()["wrist_start_body"] is None
            continue
        start = ps.wrist_start_body
        assert start is not None and not start.flags.writeable
        if seg.verb is Verb.PLACE:  # the hip is still: the per-frame body frame at the first frame
            np.testing.assert_allclose(start, wrist_in_body(track, seg.start_frame, seg.end_frame, w)[0])
            pick = next(q for q in plan.segments if q.segment.verb is Verb.PICK).wrist_start_body
            assert pick is not None and start[2] > pick[2] + 0.1  # carried up to the shelf's height
    with pytest.raises(ValueError, match="wrist_start_body"):
        type(plan.segments[0])(segs[0], (), plan.segments[0].success, wrist_start_body=np.zeros(3))


def test_config_limits() -> None:
    with pytest.raises(ValueError, match="max_ee_translation"):
        TranslationConfig(max_ee_translation=0.2)
    with pytest.raises(ValueError, match="body_frame"):
        TranslationConfig(body_frame="world")  # type: ignore[arg-type]


def test_a_place_keeps_where_the_human_let_go_relative_to_the_target() -> None:
    from safemimic.demos.generator import record_demo  # noqa: PLC0415

    for task, ref_is_handle in (("boxing", False), ("store_in_drawer", True)):
        track = record_demo(task, 0)
        plan = translate(track, parse_track(track))
        places = [ps for ps in plan.segments if ps.segment.verb is Verb.PLACE]
        assert len(places) == 1 and all(
            ps.place_offset_body is None for ps in plan.segments if ps.segment.verb is not Verb.PLACE
        )
        off = places[0].place_offset_body
        assert off is not None and not off.flags.writeable
        assert places[0].to_dict()["place_offset_body"] == off.tolist()
        if ref_is_handle:  # the item goes in behind the drawer's handle, seen from where the human stood
            assert 0.05 < off[0] < 0.4 and abs(off[1]) < 0.2
        else:  # let go over the box's 22 x 22 cm cavity, around its centre
            assert np.all(np.abs(off[:2]) < 0.11)
    with pytest.raises(ValueError, match="place_offset_body"):
        type(places[0])(places[0].segment, (), places[0].success, place_offset_body=np.zeros(2))
