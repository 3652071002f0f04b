"""Demonstrations: every task records a valid human track with ground truth; styles and layouts differ."""

import dataclasses

import numpy as np
import pytest

from safemimic.cli.main import main
from safemimic.demos import DemoConfig, record_demo
from safemimic.demos.generator import ground_truth_segments
from safemimic.demos.human import HumanFrame
from safemimic.tasks import TASKS, make_task
from safemimic.tasks.shelving import LAYOUTS, Shelving
from safemimic.video.segment import SegmentType, Verb
from safemimic.video.track import HumanTrack, TrackNoise

CLEAN = DemoConfig(noise=TrackNoise())


@pytest.mark.parametrize("name", list(TASKS))
def test_demo_has_ground_truth_segments(name):
    tr = record_demo(name, seed=0, config=CLEAN)
    gt = tr.ground_truth
    assert [s.label.text for s in gt] == [s.label.text for s in make_task(name).segments()]
    assert gt[0].start_frame >= 0 and gt[-1].end_frame <= tr.num_frames
    assert all(s.start_frame < s.end_frame for s in gt)
    assert all(a.end_frame <= b.start_frame for a, b in zip(gt[:-1], gt[1:], strict=True))
    assert tr.contact.max() == 1.0 and tr.fps == 30.0
    # boundaries sit on the human's motion and contact events (clean track: exact)
    hip_step = np.linalg.norm(np.diff(tr.hip[:, :2], axis=0), axis=1) + np.abs(np.diff(tr.hip[:, 3]))
    for k, s in enumerate(gt):
        if s.type is SegmentType.NAVIGATION:
            assert hip_step[s.start_frame - 1] > 0 and hip_step[s.end_frame - 2] > 0
            assert s.start_frame < 2 or hip_step[s.start_frame - 2] == 0
        elif s.type is SegmentType.GRASPING:
            assert tr.contact[s.end_frame] == 1.0 and tr.contact[s.end_frame - 1] == 0.0
            assert gt[k + 1].start_frame == s.end_frame
    for s in gt:
        if s.label.verb is Verb.PLACE:  # ends on the release, not after the hand retracted
            assert tr.contact[s.end_frame - 1] == 1.0 and tr.contact[s.end_frame] == 0.0


def test_ground_truth_skips_pauses_and_ends_on_contact_events():
    def frame(x: float, hand: float, contact: float, seg: int) -> HumanFrame:
        return HumanFrame(
            np.array([x, 0.0, 0.95, 0.0]), np.array([hand, 0, 0.8, 1, 0, 0, 0]), contact, None, seg
        )

    # segment 0 (frames 0-9): pause, hand to its carrying pose, walk; 1 (10-14): pause, reach, touch;
    # 2 (15-19): push, let go, retract the hand
    xs = [0.0] * 7 + [0.1, 0.2, 0.3] + [0.3] * 10
    hands = [0.3] * 5 + [0.35, 0.4, 0.4, 0.4, 0.4] + [0.4, 0.4, 0.5, 0.6, 0.65] + [0.7, 0.75, 0.75, 0.6, 0.5]
    contact = [0.0] * 14 + [1.0, 1.0, 1.0, 0.0, 0.0, 0.0]
    segs = [0] * 10 + [1] * 5 + [2] * 5
    frames = [frame(*v) for v in zip(xs, hands, contact, segs, strict=True)]
    task = make_task("store_in_drawer")
    declared = task.segments()[:3]  # navigate_to, reach_for_and_grasp, open
    gt = ground_truth_segments(frames, declared)
    assert [(g.start_frame, g.end_frame) for g in gt] == [(7, 10), (12, 14), (14, 17)]
    assert [g.label for g in gt] == [s.label for s in declared]


def test_save_load_roundtrip_with_noise(tmp_path):
    tr = record_demo("boxing", seed=3)
    p = tr.save(tmp_path / "boxing.h5")
    back = HumanTrack.load(p)
    assert back.num_frames == tr.num_frames and back.metadata["task"] == "boxing"
    assert back.num_objects == tr.num_objects >= 5  # 3 scene objects + 2 distractors
    assert len(back.ground_truth) == 5
    assert np.array_equal(record_demo("boxing", seed=3).hip, tr.hip)  # deterministic in the seed


def test_styles_differ():
    a = record_demo("shelving", config=CLEAN)
    b = record_demo("shelving", config=dataclasses.replace(CLEAN, style="hasty_tall"))
    assert b.num_frames < a.num_frames and b.hip[0, 2] > a.hip[0, 2]


def test_three_shelving_layouts():
    shelves = []
    for lay in LAYOUTS:
        task = Shelving(dataclasses.replace(Shelving.default_config(), layout=lay))
        tr = record_demo(task, config=CLEAN)
        assert tr.metadata["layout"] == lay
        shelves.append(tr.object_positions[tr.object_index("shelf"), 0])
    assert len({tuple(np.round(s, 2)) for s in shelves}) == 3


def test_keyframes_render_or_skip():
    tr = record_demo("boxing", config=dataclasses.replace(CLEAN, keyframes=2, keyframe_size=(48, 64)))
    if tr.keyframes is not None:
        assert tr.keyframes.shape == (2, 48, 64, 3)


def test_cli(tmp_path, capsys):
    assert main(["tasks", "--json"]) == 0
    assert '"boxing"' in capsys.readouterr().out
    assert main(["record-demo", "--task", "nope", "--out", str(tmp_path / "x.h5")]) == 2
    assert "valid tasks" in capsys.readouterr().err
    assert main(["record-demo", "--task", "fill_pot", "--seed", "1", "--out", str(tmp_path / "f.h5")]) == 0
    assert HumanTrack.load(tmp_path / "f.h5").metadata["task"] == "fill_pot"
