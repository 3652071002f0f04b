"""Demonstrations: every task records a valid human track with ground truth; styles and layouts differ."""

import dataclasses

import numpy as np
import pytest

from safemimic.cli.main import main
from safemimic.demos import DemoConfig, record_demo
from safemimic.tasks import TASKS
from safemimic.tasks.shelving import LAYOUTS, Shelving
from safemimic.video.track import HumanTrack, TrackNoise

CLEAN = DemoConfig(noise=TrackNoise())


@pytest.mark.parametrize("name", list(TASKS))
def test_demo_has_ground_truth_segments(name):
    tr = record_demo(name, seed=0, config=CLEAN)
    gt = tr.ground_truth
    from safemimic.tasks import make_task

    assert [s.label.text for s in gt] == [s.label.text for s in make_task(name).segments()]
    assert gt[0].start_frame == 0 and gt[-1].end_frame == tr.num_frames
    assert all(a.end_frame == b.start_frame for a, b in zip(gt[:-1], gt[1:], strict=True))
    assert tr.contact.max() == 1.0 and tr.fps == 30.0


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
