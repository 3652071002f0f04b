"""Small hand-built tracks for the video and translation tests."""

from __future__ import annotations

from typing import Any

import numpy as np

from safemimic.video.track import HumanTrack


def simple_track(n: int = 60, fps: float = 30.0, **overrides: Any) -> HumanTrack:
    """A valid track with ``n`` frames, a still human and two detected objects (one articulated)."""
    hip = np.zeros((n, 4))
    hip[:, 2] = 0.95
    wrist = np.zeros((n, 7))
    wrist[:, :3] = (0.3, -0.2, 0.8)
    wrist[:, 3] = 1.0
    pos = np.zeros((2, n, 3))
    pos[0] = (0.6, 0.0, 0.8)
    pos[1] = (1.0, 0.5, 0.45)
    parts = np.full((2, n, 3), np.nan)
    parts[1] = (0.7, 0.5, 0.7)
    kwargs: dict[str, Any] = dict(
        timestamps=np.arange(n) / fps,
        hip=hip,
        wrist=wrist,
        contact=np.zeros(n),
        object_names=("cup", "drawer"),
        object_categories=("cup", "drawer"),
        object_articulated=np.array([False, True]),
        object_positions=pos,
        object_part_positions=parts,
        fps=fps,
    )
    kwargs.update(overrides)
    return HumanTrack(**kwargs)


def contact_track(onsets: list[tuple[int, int]], n: int = 300) -> HumanTrack:
    """A still human whose contact probability is 1 on the given half-open frame ranges."""
    c = np.zeros(n)
    for a, b in onsets:
        c[a:b] = 1.0
    return simple_track(n, contact=c)


def moving_hip_track(step_m: float, step_rad: float = 0.0, n: int = 90, fps: float = 30.0) -> HumanTrack:
    """A human whose hip translates ``step_m`` per frame along x and turns ``step_rad`` per frame
    on frames [30, 60), and stands still otherwise."""
    v = np.zeros(n)
    v[30:60] = step_m
    w = np.zeros(n)
    w[30:60] = step_rad
    hip = np.zeros((n, 4))
    hip[:, 0] = np.cumsum(v)
    hip[:, 2] = 0.95
    hip[:, 3] = np.cumsum(w)
    return simple_track(n, fps, hip=hip)
