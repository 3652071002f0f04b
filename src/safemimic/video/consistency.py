"""Backward consistency of the ordered labels (paper, Appendix "Human Video Parsing").

Segments are labelled one at a time, so consecutive labels can disagree, e.g. ``navigate_to [sink]``
followed by ``open [drawer]`` when the sink stands next to the drawer. A consistency pass sees all
labels in order and fixes them. :class:`RuleBasedConsistency` is the offline default;
``VLMConsistency`` (:mod:`safemimic.video.vlm`) re-prompts the VLM as in the paper.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

from safemimic.video.labelers import ParseContext
from safemimic.video.segment import Label, ParsedSegment, SegmentType, Verb

CONSISTENCY_SUFFIX = "+consistency"


@runtime_checkable
class ConsistencyPass(Protocol):
    """Fixes inconsistencies between consecutive labels; returns segments with the same frames."""

    name: str

    def apply(self, context: ParseContext, segments: Sequence[ParsedSegment]) -> list[ParsedSegment]: ...


def _relabel(seg: ParsedSegment, label: Label) -> ParsedSegment:
    if label == seg.label:
        return seg
    src = seg.source if seg.source.endswith(CONSISTENCY_SUFFIX) else seg.source + CONSISTENCY_SUFFIX
    return seg.with_label(label, source=src)


class RuleBasedConsistency:
    """Deterministic rules, applied in two passes over the ordered segments.

    Forward (what is in the hand): the object grasped by ``reach_for_and_grasp [X]`` is the object of
    the following ``pick`` / ``open`` / ``close``, the carried object of ``navigate_with``, the placed
    object of ``place``, and the tool of ``wipe``, until it is released (``place``, ``open``,
    ``close``) or another object is grasped.

    Backward (where navigation goes): the target of a navigation segment is the target of the next
    segment (``navigate_to sink`` + ``open drawer`` -> ``navigate_to drawer``; ``navigate_with cup to
    sink`` + ``place cup in shelf`` -> ``navigate_with cup to shelf``; for ``wipe X with Y`` it is X).
    A navigation followed by another navigation takes that one's target.
    """

    name = "rules"

    def apply(self, context: ParseContext, segments: Sequence[ParsedSegment]) -> list[ParsedSegment]:
        segs = list(segments)
        self._forward(segs)
        self._backward(segs)
        return segs

    @staticmethod
    def _forward(segs: list[ParsedSegment]) -> None:
        held: str | None = None
        for i, seg in enumerate(segs):
            lab = seg.label
            v = lab.verb
            if v is Verb.REACH_FOR_AND_GRASP:
                held = lab.objects[0]
                continue
            if held is None:
                if v in (Verb.PICK, Verb.NAVIGATE_WITH, Verb.PLACE, Verb.OPEN, Verb.CLOSE) and lab.held:
                    held = lab.held  # trust the label when no grasp was seen (video starts holding)
                if v in (Verb.PLACE, Verb.OPEN, Verb.CLOSE):
                    held = None
                continue
            new = lab
            if v in (Verb.PICK, Verb.OPEN, Verb.CLOSE):
                new = Label(v, (held,))
            elif v is Verb.NAVIGATE_WITH:
                target = lab.objects[1] if lab.objects[1] != held else lab.objects[0]
                new = Label(v, (held, target))
            elif v is Verb.PLACE:
                rec = lab.objects[1] if lab.objects[1] != held else lab.objects[0]
                new = Label(v, (held, rec))
            elif v is Verb.WIPE:
                surface = lab.objects[0] if lab.objects[0] != held else lab.objects[1]
                new = Label(v, (surface, held))
            if new.objects != lab.objects and len(set(new.objects)) == len(new.objects):
                segs[i] = _relabel(seg, new)
            if v in (Verb.PLACE, Verb.OPEN, Verb.CLOSE):
                held = None

    @staticmethod
    def _backward(segs: list[ParsedSegment]) -> None:
        next_target: str | None = None
        for i in range(len(segs) - 1, -1, -1):
            seg = segs[i]
            lab = seg.label
            if seg.type is SegmentType.NAVIGATION:
                if next_target is not None:
                    if lab.verb is Verb.NAVIGATE_WITH and next_target != lab.objects[0]:
                        segs[i] = _relabel(seg, Label(Verb.NAVIGATE_WITH, (lab.objects[0], next_target)))
                    elif lab.verb is Verb.NAVIGATE_TO:
                        segs[i] = _relabel(seg, Label(Verb.NAVIGATE_TO, (next_target,)))
                next_target = segs[i].label.target
            else:
                next_target = lab.target
