"""The action vocabulary of the paper (Appendix, Table "Segment Types and Possible Actions").

A parsed video is an ordered list of :class:`ParsedSegment`; each carries a :class:`Label` = a verb
and the names of the objects it applies to, in the order of the verb's template (e.g.
``place [cup] in [shelf]`` -> ``Label(Verb.PLACE, ("cup", "shelf"))``). Frame ranges are half-open
``[start_frame, end_frame)`` over the frames of the human track; the motion of a segment runs from
the pose at ``start_frame`` to the pose at ``end_frame`` (the first frame of the next segment).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from enum import StrEnum
from typing import Any


class SegmentType(StrEnum):
    """The three segment types of the paper."""

    NAVIGATION = "navigation"
    GRASPING = "grasping"
    MANIPULATION = "manipulation"


class Verb(StrEnum):
    """The verbs a segment can be labelled with (paper's Table of possible actions)."""

    NAVIGATE_TO = "navigate_to"
    NAVIGATE_WITH = "navigate_with"
    REACH_FOR_AND_GRASP = "reach_for_and_grasp"
    PICK = "pick"
    PLACE = "place"
    OPEN = "open"
    CLOSE = "close"
    WIPE = "wipe"

    @property
    def segment_type(self) -> SegmentType:
        return VERB_SPECS[self].segment_type

    @property
    def arity(self) -> int:
        return VERB_SPECS[self].arity

    @property
    def template(self) -> str:
        return VERB_SPECS[self].template


@dataclass(frozen=True)
class VerbSpec:
    """Segment type, number of objects and the text template (``{0}``, ``{1}`` are the objects)."""

    segment_type: SegmentType
    arity: int
    template: str


VERB_SPECS: dict[Verb, VerbSpec] = {
    Verb.NAVIGATE_TO: VerbSpec(SegmentType.NAVIGATION, 1, "navigate_to [{0}]"),
    Verb.NAVIGATE_WITH: VerbSpec(SegmentType.NAVIGATION, 2, "navigate_with [{0}] to [{1}]"),
    Verb.REACH_FOR_AND_GRASP: VerbSpec(SegmentType.GRASPING, 1, "reach_for_and_grasp [{0}]"),
    Verb.PICK: VerbSpec(SegmentType.MANIPULATION, 1, "pick [{0}]"),
    Verb.PLACE: VerbSpec(SegmentType.MANIPULATION, 2, "place [{0}] in [{1}]"),
    Verb.OPEN: VerbSpec(SegmentType.MANIPULATION, 1, "open [{0}]"),
    Verb.CLOSE: VerbSpec(SegmentType.MANIPULATION, 1, "close [{0}]"),
    Verb.WIPE: VerbSpec(SegmentType.MANIPULATION, 2, "wipe [{0}] with [{1}]"),
}


def verbs_of_type(segment_type: SegmentType) -> tuple[Verb, ...]:
    """The verbs allowed for a segment of ``segment_type``, in vocabulary order."""
    return tuple(v for v in Verb if v.segment_type is segment_type)


class LabelError(ValueError):
    """A label that does not fit the vocabulary; the message says what is allowed."""


_TEXT_RE = re.compile(r"\[([^\]]+)\]")


@dataclass(frozen=True)
class Label:
    """A verb and its objects, e.g. ``Label(Verb.WIPE, ("whiteboard", "eraser"))``.

    Objects follow the verb's template: ``navigate_with [carried] to [target]``,
    ``place [object] in [receptacle]``, ``wipe [surface] with [tool]``.
    """

    verb: Verb
    objects: tuple[str, ...]

    def __post_init__(self) -> None:
        try:
            verb = Verb(self.verb)
        except ValueError:
            raise LabelError(f"unknown verb {self.verb!r}; choose one of {[v.value for v in Verb]}") from None
        objects = tuple(str(o) for o in self.objects)
        if len(objects) != verb.arity:
            raise LabelError(
                f"verb {verb.value!r} takes {verb.arity} object(s) ({verb.template}), got {list(objects)}"
            )
        if any(not o.strip() for o in objects):
            raise LabelError(f"label {verb.value!r} has an empty object name: {list(objects)}")
        object.__setattr__(self, "verb", verb)
        object.__setattr__(self, "objects", objects)

    @property
    def segment_type(self) -> SegmentType:
        return self.verb.segment_type

    @property
    def text(self) -> str:
        """The paper-style text, e.g. ``place [cup] in [shelf]``."""
        return self.verb.template.format(*self.objects)

    @property
    def target(self) -> str:
        """The object this action goes to: what a preceding navigation should reach.

        ``navigate_*`` -> its destination, ``place X in Y`` -> Y, ``wipe X with Y`` -> X (the
        surface), otherwise the single object.
        """
        if self.verb in (Verb.NAVIGATE_WITH, Verb.PLACE):
            return self.objects[1]
        return self.objects[0]

    @property
    def held(self) -> str | None:
        """The object held in the hand while doing this action, if the verb implies one."""
        if self.verb in (Verb.NAVIGATE_WITH, Verb.PLACE):
            return self.objects[0]
        if self.verb is Verb.WIPE:
            return self.objects[1]
        if self.verb in (Verb.PICK, Verb.OPEN, Verb.CLOSE):
            return self.objects[0]
        return None

    def __str__(self) -> str:
        return self.text

    def to_dict(self) -> dict[str, Any]:
        return {"verb": self.verb.value, "objects": list(self.objects)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Label:
        """Inverse of :meth:`to_dict`; raises :class:`LabelError` on a bad verb or objects."""
        if not isinstance(d, dict) or "verb" not in d or "objects" not in d:
            raise LabelError(f"a label is a mapping with keys 'verb' and 'objects', got {d!r}")
        objects = d["objects"]
        if isinstance(objects, str):
            objects = [objects]
        if not isinstance(objects, list | tuple):
            raise LabelError(f"'objects' must be a list of names, got {objects!r}")
        return cls(Verb(str(d["verb"]).strip().lower()) if _is_verb(d["verb"]) else d["verb"], tuple(objects))

    @classmethod
    def parse(cls, text: str) -> Label:
        """Parse the paper-style text ``verb [obj] ... [obj]`` (inverse of :attr:`text`)."""
        text = text.strip()
        verb_word = text.split(" ", 1)[0].strip().lower()
        objects = tuple(o.strip() for o in _TEXT_RE.findall(text))
        if not _is_verb(verb_word):
            raise LabelError(
                f"unknown verb {verb_word!r} in {text!r}; choose one of {[v.value for v in Verb]}"
            )
        return cls(Verb(verb_word), objects)


def _is_verb(v: object) -> bool:
    return isinstance(v, str) and v.strip().lower() in {x.value for x in Verb}


@dataclass(frozen=True)
class ParsedSegment:
    """One segment of a parsed human video (or a ground-truth segment).

    Attributes:
        type: segment type; must equal ``label.verb.segment_type``.
        label: verb and objects.
        start_frame: first frame of the segment (index into the track).
        end_frame: one past the last frame; the next segment starts here.
        confidence: the labeller's confidence in [0, 1] (1 for ground truth).
        source: who produced the label, e.g. ``"geometric"``, ``"vlm"``, ``"ground_truth"``;
            a ``"+consistency"`` suffix marks a label changed by the backward-consistency pass.
        contact_object: name of the object in the hand during the segment, if any.
    """

    type: SegmentType
    label: Label
    start_frame: int
    end_frame: int
    confidence: float = 1.0
    source: str = "geometric"
    contact_object: str | None = None

    def __post_init__(self) -> None:
        st = SegmentType(self.type)
        object.__setattr__(self, "type", st)
        if self.label.segment_type is not st:
            raise LabelError(
                f"segment type {st.value!r} does not match verb {self.label.verb.value!r} "
                f"(a {self.label.segment_type.value} verb)"
            )
        s, e = int(self.start_frame), int(self.end_frame)
        if s < 0 or e <= s:
            raise LabelError(f"segment frame range [{s}, {e}) is empty or negative; need 0 <= start < end")
        object.__setattr__(self, "start_frame", s)
        object.__setattr__(self, "end_frame", e)

    @property
    def num_frames(self) -> int:
        return self.end_frame - self.start_frame

    @property
    def verb(self) -> Verb:
        return self.label.verb

    @property
    def objects(self) -> tuple[str, ...]:
        return self.label.objects

    def with_label(self, label: Label, source: str | None = None) -> ParsedSegment:
        """A copy with another label (type follows the label's verb)."""
        return ParsedSegment(
            type=label.segment_type,
            label=label,
            start_frame=self.start_frame,
            end_frame=self.end_frame,
            confidence=self.confidence,
            source=self.source if source is None else source,
            contact_object=self.contact_object,
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": self.type.value,
            "verb": self.label.verb.value,
            "objects": list(self.label.objects),
            "label": self.label.text,
            "start_frame": self.start_frame,
            "end_frame": self.end_frame,
            "confidence": self.confidence,
            "source": self.source,
            "contact_object": self.contact_object,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ParsedSegment:
        label = Label.from_dict({"verb": d["verb"], "objects": d["objects"]})
        return cls(
            type=SegmentType(d.get("type", label.segment_type.value)),
            label=label,
            start_frame=int(d["start_frame"]),
            end_frame=int(d["end_frame"]),
            confidence=float(d.get("confidence", 1.0)),
            source=str(d.get("source", "ground_truth")),
            contact_object=d.get("contact_object"),
        )


def segments_to_json(segments: list[ParsedSegment] | tuple[ParsedSegment, ...]) -> str:
    return json.dumps([s.to_dict() for s in segments])


def segments_from_json(text: str) -> tuple[ParsedSegment, ...]:
    return tuple(ParsedSegment.from_dict(d) for d in json.loads(text))
