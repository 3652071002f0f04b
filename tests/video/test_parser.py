from __future__ import annotations

import numpy as np
import pytest

from safemimic.video.features import runs
from safemimic.video.parser import (
    HumanVideoParser,
    ParserConfig,
    coarse_contact,
    contact_mask,
    navigation_mask,
    parse_track,
    refine_change,
)
from safemimic.video.segment import Label, ParsedSegment, SegmentType, Verb
from safemimic.video.synthetic import STYLES, TASKS, generate_demo, transform_track
from safemimic.video.track import TrackNoise

from .helpers import contact_track, moving_hip_track

# single threshold, no smoothing: the paper's rule alone
RAW = ParserConfig(pose_smoothing_s=0.0, extension_fraction=1.0, min_navigation_s=0.1)


def test_paper_defaults() -> None:
    cfg = ParserConfig()
    assert cfg.position_threshold == 0.07 and cfg.rotation_threshold == 0.2 and cfg.contact_fps == 3.0


@pytest.mark.parametrize(
    ("step_m", "step_rad", "moving"),
    [
        (0.0075, 0.0, True),  # 10 frames * 7.5 mm = 0.075 m > 0.07 m over the 1/3 s window
        (0.0065, 0.0, False),  # 0.065 m < 0.07 m
        (0.0, 0.021, True),  # 0.21 rad > 0.2 rad
        (0.0, 0.019, False),  # 0.19 rad < 0.2 rad
    ],
)
def test_coarse_split_thresholds(step_m: float, step_rad: float, moving: bool) -> None:
    mask = navigation_mask(moving_hip_track(step_m, step_rad), RAW)
    assert bool(mask[40:50].all()) is moving
    assert not mask[:20].any() and not mask[70:].any()


def test_coarse_split_defaults_cover_the_motion() -> None:
    mask = navigation_mask(moving_hip_track(0.03))  # 0.9 m/s walk on frames [30, 60), abrupt start
    ((s, e, _),) = [r for r in runs(mask) if r[2]]
    # the centred window (half 5 frames) and the smoothing (half 3 frames) see an abrupt start early
    assert 22 <= s <= 30 and 60 <= e <= 68


def test_contact_refinement_is_frame_exact_on_a_clean_track() -> None:
    truth = [(47, 153), (201, 262)]
    track = contact_track(truth)
    frames, states = coarse_contact(track)
    assert np.all(np.diff(frames) == 10)  # 3 fps at 30 fps
    mask = contact_mask(track)
    assert [(s, e) for s, e, v in runs(mask) if v] == truth


def test_contact_refinement_is_robust_to_flicker_and_dropouts() -> None:
    truth = [(47, 153), (201, 262)]
    noise = TrackNoise(contact_flicker_rate=0.12, contact_noise_std=0.15, dropout_rate=0.05)
    for seed in range(5):
        track = noise.apply(contact_track(truth), seed)
        got = [(s, e) for s, e, v in runs(contact_mask(track)) if v]
        assert len(got) == 2, (seed, got)
        for (s, e), (ts, te) in zip(got, truth, strict=True):
            assert abs(s - ts) <= 3 and abs(e - te) <= 3, (seed, got)


def test_refine_change_is_the_least_misfit_split() -> None:
    p = np.r_[np.zeros(10), np.ones(10)]
    assert refine_change(p, 0, 20, False, True) == 10
    p[12] = 0.0  # one flickering frame after the change does not move it
    p[5] = 1.0
    assert refine_change(p, 0, 20, False, True) == 10
    assert refine_change(1 - p, 0, 20, True, False) == 10


@pytest.mark.parametrize("task", TASKS)
def test_labeller_recovers_the_sequence_on_clean_tracks(task: str) -> None:
    for style in STYLES:
        track = generate_demo(task, style, seed=1)
        assert track.ground_truth is not None
        segs = parse_track(track)
        assert [s.label for s in segs] == [g.label for g in track.ground_truth], (task, style)
        assert [s.type for s in segs] == [g.type for g in track.ground_truth]
        for s, g in zip(segs, track.ground_truth, strict=True):
            assert abs(s.start_frame - g.start_frame) <= 15 and abs(s.end_frame - g.end_frame) <= 15


def test_labeller_recovers_the_sequence_on_noisy_tracks() -> None:
    noise = TrackNoise(
        hip_position_std=0.01,
        hip_yaw_std=0.02,
        wrist_position_std=0.01,
        detection_std=0.01,
        dropout_rate=0.02,
        detection_miss_rate=0.05,
        contact_flicker_rate=0.05,
        contact_noise_std=0.1,
        num_distractors=3,
    )
    for task in TASKS:
        track = generate_demo(task, "steady", seed=4, noise=noise)
        assert track.ground_truth is not None
        assert [s.label for s in parse_track(track)] == [g.label for g in track.ground_truth], task


def test_segments_are_ordered_and_never_use_the_ground_truth() -> None:
    track = generate_demo("store_in_drawer", "brisk", seed=0)
    segs = parse_track(track)
    for a, b in zip(segs[:-1], segs[1:], strict=True):
        assert a.end_frame <= b.start_frame
    bogus = (ParsedSegment(SegmentType.MANIPULATION, Label(Verb.WIPE, ("table", "cup")), 0, 10),)
    for other in (track.replace(ground_truth=None), track.replace(ground_truth=bogus)):
        assert [(s.label, s.start_frame, s.end_frame) for s in parse_track(other)] == [
            (s.label, s.start_frame, s.end_frame) for s in segs
        ]


def test_parse_is_invariant_to_the_camera_floor_frame() -> None:
    track = generate_demo("shelving", "steady", seed=7)
    moved = transform_track(track, 1.1, (3.0, -2.0))
    a = [(s.label, s.start_frame, s.end_frame) for s in parse_track(track)]
    b = [(s.label, s.start_frame, s.end_frame) for s in parse_track(moved)]
    assert a == b


def test_candidates_mark_grasp_and_release() -> None:
    track = generate_demo("shelving", "steady", seed=0)
    _, cands = HumanVideoParser().candidates(track)
    pick = next(c for c in cands if c.phase == "lift")
    place = next(c for c in cands if c.phase == "release")
    assert pick.starts_with_grasp and not pick.ends_with_release
    assert place.ends_with_release and not place.starts_with_grasp
    assert track.object_names[pick.held_object or 0] == "cup"


def test_config_is_checked() -> None:
    with pytest.raises(ValueError, match="contact_off"):
        ParserConfig(contact_on=0.3, contact_off=0.5)
