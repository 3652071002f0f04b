from __future__ import annotations

import pytest

from safemimic.video.segment import (
    Label,
    LabelError,
    ParsedSegment,
    SegmentType,
    Verb,
    segments_from_json,
    segments_to_json,
    verbs_of_type,
)


def test_vocabulary_matches_the_paper_table() -> None:
    assert verbs_of_type(SegmentType.NAVIGATION) == (Verb.NAVIGATE_TO, Verb.NAVIGATE_WITH)
    assert verbs_of_type(SegmentType.GRASPING) == (Verb.REACH_FOR_AND_GRASP,)
    assert verbs_of_type(SegmentType.MANIPULATION) == (
        Verb.PICK,
        Verb.PLACE,
        Verb.OPEN,
        Verb.CLOSE,
        Verb.WIPE,
    )
    assert Verb.PLACE.arity == 2 and Verb.OPEN.arity == 1


def test_label_text_roundtrip_and_roles() -> None:
    lab = Label(Verb.PLACE, ("cup", "shelf"))
    assert lab.text == "place [cup] in [shelf]" and Label.parse(lab.text) == lab
    assert lab.target == "shelf" and lab.held == "cup"
    wipe = Label(Verb.WIPE, ("whiteboard", "eraser"))
    assert wipe.target == "whiteboard" and wipe.held == "eraser"
    assert Label.from_dict(wipe.to_dict()) == wipe


def test_label_errors_say_what_is_allowed() -> None:
    with pytest.raises(LabelError, match="takes 2 object"):
        Label(Verb.PLACE, ("cup",))
    with pytest.raises(LabelError, match="unknown verb"):
        Label.from_dict({"verb": "grab", "objects": ["cup"]})
    with pytest.raises(LabelError, match="does not match verb"):
        ParsedSegment(SegmentType.NAVIGATION, Label(Verb.PICK, ("cup",)), 0, 5)
    with pytest.raises(LabelError, match="empty"):
        ParsedSegment(SegmentType.MANIPULATION, Label(Verb.PICK, ("cup",)), 5, 5)


def test_segments_json_roundtrip() -> None:
    segs = (
        ParsedSegment(SegmentType.NAVIGATION, Label(Verb.NAVIGATE_TO, ("cup",)), 0, 10),
        ParsedSegment(
            SegmentType.GRASPING, Label(Verb.REACH_FOR_AND_GRASP, ("cup",)), 10, 20, contact_object="cup"
        ),
    )
    back = segments_from_json(segments_to_json(segs))
    assert [(s.label, s.start_frame, s.end_frame, s.contact_object) for s in back] == [
        (s.label, s.start_frame, s.end_frame, s.contact_object) for s in segs
    ]
