from __future__ import annotations

import numpy as np

from safemimic.video.consistency import RuleBasedConsistency
from safemimic.video.labelers import GeometricLabeler, ParseContext, SegmentCandidate
from safemimic.video.parser import HumanVideoParser
from safemimic.video.segment import Label, ParsedSegment, SegmentType, Verb
from safemimic.video.synthetic import generate_demo

from .helpers import simple_track


def _seg(verb: Verb, objects: tuple[str, ...], start: int) -> ParsedSegment:
    return ParsedSegment(verb.segment_type, Label(verb, objects), start, start + 10)


def _ctx() -> ParseContext:
    track = simple_track(10)
    from safemimic.video.features import TrackView

    return ParseContext(track, TrackView.of(track, 0), np.zeros(10, bool), np.zeros(10, bool))


def test_navigation_target_follows_the_next_segment() -> None:
    segs = [
        _seg(Verb.NAVIGATE_TO, ("sink",), 0),
        _seg(Verb.REACH_FOR_AND_GRASP, ("drawer",), 10),
        _seg(Verb.OPEN, ("drawer",), 20),
    ]
    out = RuleBasedConsistency().apply(_ctx(), segs)
    assert out[0].label == Label(Verb.NAVIGATE_TO, ("drawer",))
    assert out[0].source.endswith("+consistency") and out[1] is segs[1]
    # directly before "open drawer" (no grasping segment between) as in the paper's example
    out = RuleBasedConsistency().apply(_ctx(), [segs[0], segs[2]])
    assert out[0].label == Label(Verb.NAVIGATE_TO, ("drawer",))


def test_carried_object_is_the_picked_one() -> None:
    segs = [
        _seg(Verb.REACH_FOR_AND_GRASP, ("cup",), 0),
        _seg(Verb.PICK, ("mug",), 10),
        _seg(Verb.NAVIGATE_WITH, ("mug", "sink"), 20),
        _seg(Verb.PLACE, ("mug", "shelf"), 30),
        _seg(Verb.NAVIGATE_TO, ("table",), 40),
        _seg(Verb.REACH_FOR_AND_GRASP, ("eraser",), 50),
        _seg(Verb.WIPE, ("eraser", "whiteboard"), 60),
    ]
    out = [s.label for s in RuleBasedConsistency().apply(_ctx(), segs)]
    assert out == [
        Label(Verb.REACH_FOR_AND_GRASP, ("cup",)),
        Label(Verb.PICK, ("cup",)),
        Label(Verb.NAVIGATE_WITH, ("cup", "shelf")),
        Label(Verb.PLACE, ("cup", "shelf")),
        Label(Verb.NAVIGATE_TO, ("eraser",)),
        Label(Verb.REACH_FOR_AND_GRASP, ("eraser",)),
        Label(Verb.WIPE, ("whiteboard", "eraser")),
    ]


class _SinkFirst(GeometricLabeler):
    """Mislabels every empty-handed navigation as going to the sink (the paper's failure case)."""

    name = "sinkfirst"

    def label(self, context: ParseContext, candidate: SegmentCandidate) -> Label:
        if candidate.type is SegmentType.NAVIGATION and candidate.held_object is None:
            return Label(Verb.NAVIGATE_TO, ("sink",))
        return super().label(context, candidate)


def test_parser_fixes_navigate_to_sink_before_open_drawer() -> None:
    track = generate_demo("store_in_drawer", "steady", seed=3)
    raw = HumanVideoParser(labeler=_SinkFirst(), backward_consistency=False).parse(track)
    assert raw[0].label == Label(Verb.NAVIGATE_TO, ("sink",))
    fixed = HumanVideoParser(labeler=_SinkFirst()).parse(track)
    assert fixed[0].label == Label(Verb.NAVIGATE_TO, ("drawer",))
    assert fixed[3].label == Label(Verb.NAVIGATE_TO, ("cup",))
    assert track.ground_truth is not None
    assert [s.label for s in fixed] == [g.label for g in track.ground_truth]
