from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest

from safemimic.video.segment import Label, ParsedSegment, SegmentType, Verb
from safemimic.video.synthetic import generate_demo
from safemimic.video.track import FORMAT_VERSION, HumanTrack, TrackFormatError, TrackNoise

from .helpers import simple_track


def _full_track() -> HumanTrack:
    n = 40
    kf = np.random.default_rng(0).integers(0, 255, (3, 8, 10, 3), dtype=np.uint8)
    gt = (
        ParsedSegment(
            SegmentType.NAVIGATION, Label(Verb.NAVIGATE_TO, ("cup",)), 0, 20, source="ground_truth"
        ),
        ParsedSegment(
            SegmentType.GRASPING, Label(Verb.REACH_FOR_AND_GRASP, ("cup",)), 20, 40, source="ground_truth"
        ),
    )
    pos = simple_track(n).object_positions.copy()
    pos[0, 5:9] = np.nan  # undetected frames are allowed
    return simple_track(
        n,
        object_positions=pos,
        contact_object=np.full(n, -1, dtype=np.int32),
        object_extents=np.array([[0.08, 0.08, 0.1], [np.nan, np.nan, np.nan]]),
        keyframes=kf,
        keyframe_indices=np.array([0, 10, 30]),
        keyframe_depth=np.ones((3, 8, 10), dtype=np.float32),
        metadata={"task": "shelving", "seed": 3, "noise_dropout_rate": 0.1, "clean": True},
        ground_truth=gt,
    )


def test_roundtrip_keeps_everything(tmp_path: Path) -> None:
    t = _full_track()
    back = HumanTrack.load(t.save(tmp_path / "t.h5"))
    assert back.format_version == FORMAT_VERSION and back.fps == 30.0
    for name in (
        "timestamps",
        "hip",
        "wrist",
        "contact",
        "object_articulated",
        "keyframes",
        "keyframe_indices",
    ):
        np.testing.assert_array_equal(getattr(back, name), getattr(t, name))
    for name in ("object_positions", "object_part_positions", "object_extents", "keyframe_depth"):
        np.testing.assert_array_equal(np.isnan(getattr(back, name)), np.isnan(getattr(t, name)))
        np.testing.assert_allclose(np.nan_to_num(getattr(back, name)), np.nan_to_num(getattr(t, name)))
    np.testing.assert_array_equal(back.contact_object, t.contact_object)
    assert back.object_names == t.object_names and back.object_categories == t.object_categories
    assert back.metadata == t.metadata
    assert isinstance(back.metadata["seed"], int) and back.metadata["clean"] is True
    assert back.ground_truth is not None and t.ground_truth is not None
    assert [s.label for s in back.ground_truth] == [s.label for s in t.ground_truth]
    assert [(s.start_frame, s.end_frame) for s in back.ground_truth] == [(0, 20), (20, 40)]


def test_roundtrip_minimal_and_synthetic(tmp_path: Path) -> None:
    t = simple_track(10, object_part_positions=None)
    back = HumanTrack.load(t.save(tmp_path / "m.h5"))
    assert back.object_part_positions is None and back.keyframes is None and back.ground_truth is None
    demo = generate_demo("shelving", seed=1, keyframe_every_s=1.0)
    back = HumanTrack.load(demo.save(tmp_path / "d.h5"))
    assert back.num_frames == demo.num_frames and back.keyframes is not None


def test_arrays_are_read_only() -> None:
    t = simple_track()
    with pytest.raises(ValueError):
        t.hip[0, 0] = 1.0


def _write_and_break(tmp_path: Path, edit: Callable[[Any], object]) -> Path:
    p = simple_track(20).save(tmp_path / "x.h5")
    with h5py.File(p, "a") as f:
        edit(f)
    return p


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda f: f.__delitem__("human/hip"), "missing dataset '/human/hip'"),
        (lambda f: f.attrs.__delitem__("format_version"), "missing root attribute 'format_version'"),
        (lambda f: f.attrs.__setitem__("format_version", 99), "format_version 99 is not supported"),
        (
            lambda f: (f.__delitem__("human/wrist"), f.create_dataset("human/wrist", data=np.zeros((20, 6)))),
            "wrist has shape (20, 6)",
        ),
        (lambda f: f["timestamps"].__setitem__(5, 0.0), "strictly increasing; frame 5"),
        (lambda f: f["human/hip"].__setitem__((3, 0), np.nan), "hip has NaN/inf at frames [3]"),
        (lambda f: f["human/contact"].__setitem__(2, 1.5), "contact probabilities must lie in [0, 1]"),
        (lambda f: f["human/wrist"].__setitem__((4, 3), 0.5), "unit norm; frame 4"),
        (lambda f: f.__delitem__("objects/categories"), "missing dataset '/objects/categories'"),
        (
            lambda f: (
                f["objects"].__delitem__("names"),
                f["objects"].create_dataset("names", data=["a", "a"]),
            ),
            "object names must be unique",
        ),
        (
            lambda f: f["human"].create_dataset("contact_object", data=np.full(20, 7, dtype=np.int32)),
            "contact_object must be -1 or an object index in [0, 2)",
        ),
        (
            lambda f: (
                f["objects"].__delitem__("positions"),
                f["objects"].create_dataset("positions", data=np.zeros((2, 19, 3))),
            ),
            "object positions has shape (2, 19, 3)",
        ),
    ],
)
def test_load_validation_errors(tmp_path: Path, edit: Callable[[Any], object], message: str) -> None:
    p = _write_and_break(tmp_path, edit)
    with pytest.raises(TrackFormatError) as err:
        HumanTrack.load(p)
    assert message in str(err.value)
    assert str(p) in str(err.value)  # the message names the file


def test_load_not_hdf5_and_missing(tmp_path: Path) -> None:
    bad = tmp_path / "bad.h5"
    bad.write_text("not hdf5")
    with pytest.raises(TrackFormatError, match="not a readable HDF5 file"):
        HumanTrack.load(bad)
    with pytest.raises(TrackFormatError, match="no such file"):
        HumanTrack.load(tmp_path / "nope.h5")


def test_constructor_validation() -> None:
    with pytest.raises(TrackFormatError, match="keyframes need their frame indices"):
        simple_track(10, keyframes=np.zeros((1, 4, 4, 3), dtype=np.uint8))
    with pytest.raises(TrackFormatError, match="keyframe indices must lie in"):
        simple_track(10, keyframes=np.zeros((1, 4, 4, 3), dtype=np.uint8), keyframe_indices=np.array([10]))
    with pytest.raises(TrackFormatError, match="uint8"):
        simple_track(10, keyframes=np.zeros((1, 4, 4, 3)), keyframe_indices=np.array([0]))
    with pytest.raises(TrackFormatError, match="metadata"):
        simple_track(10, metadata={"bad": [1, 2]})
    with pytest.raises(TrackFormatError, match="categories"):
        simple_track(10, object_categories=("cup",))


def test_noise_is_seeded_and_documented() -> None:
    clean = generate_demo("shelving", seed=2)
    noise = TrackNoise(
        hip_position_std=0.01,
        wrist_position_std=0.01,
        wrist_rotation_std=0.05,
        detection_std=0.01,
        dropout_rate=0.1,
        detection_miss_rate=0.05,
        contact_flicker_rate=0.1,
        contact_noise_std=0.1,
        num_distractors=4,
    )
    a, b, c = noise.apply(clean, 5), noise.apply(clean, 5), noise.apply(clean, 6)
    np.testing.assert_array_equal(a.hip, b.hip)
    assert not np.array_equal(a.hip, c.hip)
    assert a.num_objects == clean.num_objects + 4 and len(set(a.object_names)) == a.num_objects
    assert a.metadata["noise_num_distractors"] == 4 and a.metadata["noise_seed"] == 5
    assert np.isnan(a.object_positions).any() and not np.isnan(a.hip).any()
    assert ((a.contact >= 0) & (a.contact <= 1)).all()
    # distractors are static detections away from the real objects
    d = a.object_positions[clean.num_objects :]
    assert np.nanstd(d, axis=1).max() < 0.05
    np.testing.assert_allclose(np.linalg.norm(a.wrist[:, 3:], axis=1), 1.0, atol=1e-9)
    assert TrackNoise().apply(clean, 0).num_objects == clean.num_objects
    with pytest.raises(ValueError, match="probability"):
        TrackNoise(dropout_rate=2.0)
