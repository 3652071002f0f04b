"""Explorer helpers: grasp-mode bookkeeping."""

from __future__ import annotations

import numpy as np

from safemimic.exploration.explorer import _repeats
from safemimic.exploration.grasp_modes import GraspCandidate


def test_a_grasp_is_not_tried_twice() -> None:
    """Re-detected modes are matched to the planned ones; a grasp already executed is never picked again."""
    side = GraspCandidate(pose=np.array([0.5, 0.0, 0.7, 0.5, 0.5, 0.5, 0.5]), score=1.0)
    down = GraspCandidate(pose=np.array([0.5, 0.0, 0.7, 0.0, 1.0, 0.0, 0.0]), score=1.0)
    near = GraspCandidate(pose=np.array([0.51, 0.0, 0.7, 0.5, 0.5, 0.5, 0.5]), score=0.5)
    assert not _repeats(side, [])
    assert _repeats(near, [side]) and not _repeats(down, [side])
