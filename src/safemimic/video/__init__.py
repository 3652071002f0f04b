"""Human video parsing: the human track file, the parser, the labellers and the accuracy harness.

Main entry points (see ``docs/human_track.md`` for the file format)::

    from safemimic.video import HumanTrack, parse_track
    track = HumanTrack.load("demo.h5")
    segments = parse_track(track)            # list[ParsedSegment]

The VLM labeller lives in :mod:`safemimic.video.vlm` (imported on demand: it needs ``openai``).
"""

from safemimic.video.accuracy import AccuracyTable, EvalCase, evaluate, robustness_cases, score_segments
from safemimic.video.consistency import ConsistencyPass, RuleBasedConsistency
from safemimic.video.labelers import (
    GeometricLabeler,
    GeometricLabelerConfig,
    LabelingError,
    ParseContext,
    SegmentCandidate,
    SegmentLabeler,
)
from safemimic.video.parser import HumanVideoParser, ParserConfig, contact_mask, navigation_mask, parse_track
from safemimic.video.segment import Label, LabelError, ParsedSegment, SegmentType, Verb, verbs_of_type
from safemimic.video.synthetic import STYLES, TASKS, DemonstratorStyle, generate_demo
from safemimic.video.track import FORMAT_VERSION, HumanTrack, TrackFormatError, TrackNoise

__all__ = [
    "FORMAT_VERSION",
    "STYLES",
    "TASKS",
    "AccuracyTable",
    "ConsistencyPass",
    "DemonstratorStyle",
    "EvalCase",
    "GeometricLabeler",
    "GeometricLabelerConfig",
    "HumanTrack",
    "HumanVideoParser",
    "Label",
    "LabelError",
    "LabelingError",
    "ParseContext",
    "ParsedSegment",
    "ParserConfig",
    "RuleBasedConsistency",
    "SegmentCandidate",
    "SegmentLabeler",
    "SegmentType",
    "TrackFormatError",
    "TrackNoise",
    "Verb",
    "contact_mask",
    "evaluate",
    "generate_demo",
    "navigation_mask",
    "parse_track",
    "robustness_cases",
    "score_segments",
    "verbs_of_type",
]
