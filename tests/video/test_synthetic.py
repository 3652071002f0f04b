from __future__ import annotations

import numpy as np
import pytest

from safemimic.video.synthetic import STYLES, TASKS, generate_demo


@pytest.mark.parametrize("task", TASKS)
def test_ground_truth_is_ordered_and_inside_the_track(task: str) -> None:
    t = generate_demo(task, "brisk", seed=5)
    gt = t.ground_truth
    assert gt is not None and len(gt) >= 4
    for a, b in zip(gt[:-1], gt[1:], strict=True):
        assert a.end_frame <= b.start_frame
    assert gt[-1].end_frame <= t.num_frames
    assert t.metadata["task"] == task and t.metadata["style"] == "brisk"


def test_generation_is_deterministic_and_styles_differ() -> None:
    a, b = generate_demo("shelving", "steady", seed=3), generate_demo("shelving", "steady", seed=3)
    np.testing.assert_array_equal(a.hip, b.hip)
    durations = {s: generate_demo("shelving", s, seed=3).duration for s in STYLES}
    assert durations["brisk"] < durations["steady"] < durations["hesitant"]
    with pytest.raises(ValueError, match="unknown synthetic task"):
        generate_demo("juggling")


def test_contact_and_carry_are_consistent() -> None:
    t = generate_demo("shelving", "steady", seed=0)
    assert t.ground_truth is not None
    pick = next(s for s in t.ground_truth if s.verb.value == "pick")
    assert t.contact[pick.start_frame] == 1.0 and t.contact[pick.start_frame - 1] == 0.0
    cup = t.object_index("cup")
    d = np.linalg.norm(t.object_positions[cup, pick.start_frame :] - t.wrist[pick.start_frame :, :3], axis=1)
    assert d[: pick.num_frames].max() < 0.1  # the cup moves with the hand while held
