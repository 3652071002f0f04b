"""The geometric labeller's open/close rule on hand-built articulated motions (a drawer, a lever)."""

from __future__ import annotations

import numpy as np

from safemimic.video.labelers import GeometricLabeler, SegmentCandidate
from safemimic.video.parser import HumanVideoParser
from safemimic.video.segment import SegmentType, Verb

from .helpers import simple_track

N = 150
MOVES = ((30, 60), (90, 120))  # frames of the two manipulations


def _profile(a: float, b: float) -> np.ndarray:
    """(N,) a joint value: ``a`` until frame 30, ramp to ``b`` by 60, hold, back to ``a`` over 90-120."""
    q = np.full(N, a)
    q[30:60] = np.linspace(a, b, 30)
    q[60:90] = b
    q[90:120] = np.linspace(b, a, 30)
    return q


def _verbs(parts: np.ndarray, body: tuple[float, float, float]) -> list[Verb]:
    """Labels of the two manipulations of object 1 (articulated) with part positions (N, 3)."""
    pos = np.zeros((2, N, 3))
    pos[0] = (0.6, 0.0, 0.8)
    pos[1] = body
    all_parts = np.full((2, N, 3), np.nan)
    all_parts[1] = parts
    track = simple_track(N, object_positions=pos, object_part_positions=all_parts)
    ctx = HumanVideoParser().context(track)
    lab = GeometricLabeler()
    return [
        lab.label(ctx, SegmentCandidate(SegmentType.MANIPULATION, s, e, held_object=1)).verb for s, e in MOVES
    ]


def test_drawer_reads_from_the_distance_to_its_body() -> None:
    body = (1.0, 0.5, 0.45)
    front = np.array([-1.0, 0.0, 0.0])
    closed = np.array([0.75, 0.5, 0.7])
    out = closed + _profile(0.0, 0.3)[:, None] * front
    assert _verbs(out, body) == [Verb.OPEN, Verb.CLOSE]
    # a drawer first seen open: pushed in, then pulled out again (the body cue decides)
    ajar = closed + _profile(0.3, 0.0)[:, None] * front
    assert _verbs(ajar, body) == [Verb.CLOSE, Verb.OPEN]


def test_lever_on_a_pivot_at_its_box_centre_reads_from_its_rest_position() -> None:
    centre = np.array([1.9, 0.2, 0.76])
    pivot = centre + (0.0, 0.0, 0.01)
    q = _profile(0.0, 0.5)
    lever = pivot + 0.05 * np.stack([np.sin(q), np.zeros(N), np.cos(q)], axis=1)
    d = np.linalg.norm(lever - centre, axis=1)
    assert 0.0 < d[0] - d[60] < 0.005  # the part-to-body distance barely changes, and shrinks
    assert _verbs(lever, tuple(centre)) == [Verb.OPEN, Verb.CLOSE]
