"""Parsing accuracy: the percent of correctly identified segments (paper, Appendix "Robustness of the
Human Video Parsing Module": camera angles 86 %, lighting 100 %, clutter 88 %).

A ground-truth segment is correctly identified when a parsed segment matched to it (in order, by
largest temporal overlap) has the same type, verb and objects, and both its boundaries lie within
``tolerance`` frames of the truth. The paper gives no tolerance; we use 0.5 s by default.

:func:`evaluate` takes tracks with ground truth (synthetic ones from :mod:`safemimic.video.synthetic`,
or the simulated task demonstrations, which store theirs in the track file) and returns an
:class:`AccuracyTable` grouped by condition (factor, level).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from safemimic.video.parser import HumanVideoParser
from safemimic.video.segment import ParsedSegment
from safemimic.video.synthetic import STYLES, generate_demo, transform_track
from safemimic.video.track import HumanTrack, TrackNoise

DEFAULT_TOLERANCE_S = 0.5  # not in the paper
FACTOR_KEY = "condition_factor"  # track metadata keys read by evaluate() for grouping
LEVEL_KEY = "condition_level"


@dataclass(frozen=True)
class EvalCase:
    """One track to evaluate, its ground truth and the condition it belongs to."""

    track: HumanTrack
    ground_truth: tuple[ParsedSegment, ...]
    factor: str = "all"
    level: str = "default"
    name: str = ""


@dataclass(frozen=True)
class SegmentResult:
    """Outcome for one ground-truth segment; ``reason`` says why it is wrong ("" if correct)."""

    truth: ParsedSegment
    predicted: ParsedSegment | None
    correct: bool
    reason: str = ""


def _overlap(a: ParsedSegment, b: ParsedSegment) -> int:
    return max(0, min(a.end_frame, b.end_frame) - max(a.start_frame, b.start_frame))


def score_segments(
    predicted: Sequence[ParsedSegment], truth: Sequence[ParsedSegment], tolerance_frames: int
) -> tuple[list[SegmentResult], int]:
    """Per-truth results and the number of predicted segments left unmatched (extras).

    Matching keeps the order: each truth segment takes, among the predicted segments after the last
    matched one, the one overlapping it most (none if nothing overlaps).
    """
    results: list[SegmentResult] = []
    used: set[int] = set()
    last = -1
    for g in truth:
        best, best_ov = None, 0
        for j in range(last + 1, len(predicted)):
            ov = _overlap(g, predicted[j])
            if ov > best_ov:
                best, best_ov = j, ov
        if best is None:
            results.append(SegmentResult(g, None, False, "missing"))
            continue
        p = predicted[best]
        used.add(best)
        last = best
        reasons = []
        if p.type is not g.type:
            reasons.append(f"type {p.type.value} != {g.type.value}")
        if p.verb is not g.verb:
            reasons.append(f"verb {p.verb.value} != {g.verb.value}")
        elif p.objects != g.objects:
            reasons.append(f"objects {list(p.objects)} != {list(g.objects)}")
        ds, de = p.start_frame - g.start_frame, p.end_frame - g.end_frame
        if abs(ds) > tolerance_frames:
            reasons.append(f"start off by {ds:+d} frames")
        if abs(de) > tolerance_frames:
            reasons.append(f"end off by {de:+d} frames")
        results.append(SegmentResult(g, p, not reasons, "; ".join(reasons)))
    return results, len(predicted) - len(used)


@dataclass(frozen=True)
class AccuracyRow:
    """Counts for one condition."""

    factor: str
    level: str
    tracks: int
    segments: int
    correct: int
    extra: int

    @property
    def percent(self) -> float:
        return 100.0 * self.correct / self.segments if self.segments else float("nan")


@dataclass(frozen=True)
class AccuracyTable:
    """Rows per (factor, level), in first-seen order, plus per-factor totals and failure reasons."""

    rows: tuple[AccuracyRow, ...]
    tolerance_frames: int
    failures: tuple[tuple[str, str, str], ...] = ()  # (case name, segment label, reason)

    def totals(self) -> tuple[AccuracyRow, ...]:
        """One row per factor summing its levels (level ``all``)."""
        out: dict[str, list[int]] = {}
        for r in self.rows:
            acc = out.setdefault(r.factor, [0, 0, 0, 0])
            acc[0] += r.tracks
            acc[1] += r.segments
            acc[2] += r.correct
            acc[3] += r.extra
        return tuple(AccuracyRow(f, "all", *v) for f, v in out.items())

    def percent(self) -> float:
        seg = sum(r.segments for r in self.rows)
        return 100.0 * sum(r.correct for r in self.rows) / seg if seg else float("nan")

    def format(self) -> str:
        """A plain-text table like the paper's robustness results."""
        head = (
            f"{'factor':<14} {'level':<14} {'tracks':>6} {'segments':>8} "
            f"{'correct':>7} {'extra':>5} {'% correct':>9}"
        )
        lines = [head, "-" * len(head)]
        totals = {t.factor: t for t in self.totals()}
        factors = list(dict.fromkeys(r.factor for r in self.rows))
        for f in factors:
            for r in (r for r in self.rows if r.factor == f):
                lines.append(_fmt_row(r))
            if sum(1 for r in self.rows if r.factor == f) > 1:
                lines.append(_fmt_row(totals[f]))
        lines.append("-" * len(head))
        lines.append(
            f"overall {self.percent():.1f} % correct; boundary tolerance {self.tolerance_frames} frames"
        )
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        return {
            "tolerance_frames": self.tolerance_frames,
            "rows": [dict(r.__dict__, percent=r.percent) for r in self.rows],
            "totals": [dict(r.__dict__, percent=r.percent) for r in self.totals()],
            "overall_percent": self.percent(),
        }


def _fmt_row(r: AccuracyRow) -> str:
    return (
        f"{r.factor:<14} {r.level:<14} {r.tracks:>6} {r.segments:>8} "
        f"{r.correct:>7} {r.extra:>5} {r.percent:>9.1f}"
    )


def _as_case(item: EvalCase | HumanTrack | tuple[HumanTrack, Sequence[ParsedSegment]], i: int) -> EvalCase:
    if isinstance(item, EvalCase):
        return item
    if isinstance(item, HumanTrack):
        if item.ground_truth is None:
            raise ValueError(
                f"track {i} has no ground truth; pass (track, segments) or store /ground_truth in the file"
            )
        md = item.metadata
        return EvalCase(
            item,
            item.ground_truth,
            str(md.get(FACTOR_KEY, "all")),
            str(md.get(LEVEL_KEY, "default")),
            str(md.get("layout", f"track{i}")),
        )
    track, gt = item
    return EvalCase(track, tuple(gt), name=f"track{i}")


def evaluate(
    tracks_with_ground_truth: Iterable[EvalCase | HumanTrack | tuple[HumanTrack, Sequence[ParsedSegment]]],
    parser: HumanVideoParser | None = None,
    tolerance_s: float = DEFAULT_TOLERANCE_S,
) -> AccuracyTable:
    """Parse every track and count correctly identified segments per condition.

    Items are :class:`EvalCase` s, tracks carrying ``ground_truth`` (grouped by the metadata keys
    ``condition_factor`` / ``condition_level`` if present), or ``(track, segments)`` pairs.
    ``tolerance_s`` is converted to frames with each track's fps (the table reports the first).
    """
    parser = parser or HumanVideoParser()
    counts: dict[tuple[str, str], list[int]] = {}
    failures: list[tuple[str, str, str]] = []
    tol_report: int | None = None
    for i, item in enumerate(tracks_with_ground_truth):
        case = _as_case(item, i)
        tol = int(round(tolerance_s * case.track.fps))
        tol_report = tol if tol_report is None else tol_report
        predicted = parser.parse(case.track)
        results, extra = score_segments(predicted, case.ground_truth, tol)
        acc = counts.setdefault((case.factor, case.level), [0, 0, 0, 0])
        acc[0] += 1
        acc[1] += len(results)
        acc[2] += sum(r.correct for r in results)
        acc[3] += extra
        failures.extend((case.name, r.truth.label.text, r.reason) for r in results if not r.correct)
    rows = tuple(AccuracyRow(f, lv, *v) for (f, lv), v in counts.items())
    return AccuracyTable(rows, tol_report if tol_report is not None else 0, tuple(failures))


# -------------------------------------------------------------------------------------------------
# the paper's robustness conditions, on synthetic shelving demonstrations
# -------------------------------------------------------------------------------------------------
_BASE = {
    "hip_position_std": 0.01,
    "hip_yaw_std": 0.02,
    "wrist_position_std": 0.01,
    "wrist_rotation_std": 0.03,
    "detection_std": 0.01,
    "dropout_rate": 0.01,
    "detection_miss_rate": 0.02,
}

# factor -> level -> noise overrides; "camera angle" also draws a random floor frame per trial.
# Camera angles: farther and more oblique views track worse (jitter, lost frames, missed detections).
# Lighting: the contact detector flickers and is noisier in poor light. Clutter: distractor
# detections (paper: few 1-3, several 3-5, many > 5; we draw 6-8 for many).
CONDITIONS: dict[str, dict[str, dict[str, Any]]] = {
    "camera angle": {
        "frontal": {},
        "oblique": {
            "hip_position_std": 0.02,
            "hip_yaw_std": 0.04,
            "wrist_position_std": 0.02,
            "wrist_rotation_std": 0.05,
            "detection_std": 0.02,
            "dropout_rate": 0.03,
            "detection_miss_rate": 0.08,
        },
        "side": {
            "hip_position_std": 0.03,
            "hip_yaw_std": 0.06,
            "wrist_position_std": 0.03,
            "wrist_rotation_std": 0.08,
            "detection_std": 0.03,
            "dropout_rate": 0.06,
            "detection_miss_rate": 0.15,
        },
    },
    "lighting": {
        "bright": {"contact_flicker_rate": 0.02, "contact_noise_std": 0.05},
        "dim": {"contact_flicker_rate": 0.08, "contact_noise_std": 0.15, "detection_miss_rate": 0.05},
        "dark": {
            "contact_flicker_rate": 0.15,
            "contact_noise_std": 0.25,
            "dropout_rate": 0.03,
            "detection_miss_rate": 0.10,
        },
    },
    "clutter": {
        "few (1-3)": {"distractors": (1, 3)},
        "several (3-5)": {"distractors": (3, 5)},
        "many (>5)": {"distractors": (6, 8)},
    },
}


def _condition(
    rng: np.random.Generator, factor: str, over: dict[str, Any]
) -> tuple[TrackNoise, int, float, tuple[float, float]]:
    """Draw one trial of a condition: its noise, track seed, camera yaw (rad) and floor offset (m)."""
    params: dict[str, Any] = dict(_BASE)
    params.update({key: v for key, v in over.items() if key != "distractors"})
    lo, hi = over.get("distractors", (0, 0))
    params["num_distractors"] = int(rng.integers(lo, hi + 1))
    trial_seed = int(rng.integers(0, 2**31 - 1))
    yaw = float(rng.uniform(-np.pi, np.pi)) if factor == "camera angle" else 0.0
    off = (float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2))) if factor == "camera angle" else (0.0, 0.0)
    return TrackNoise(**params), trial_seed, yaw, off


def robustness_cases(trials_per_level: int = 10, seed: int = 0, task: str = "shelving") -> list[EvalCase]:
    """Synthetic demonstrations for every condition in :data:`CONDITIONS` (styles cycle per trial)."""
    rng = np.random.default_rng(seed)
    styles = list(STYLES)
    cases: list[EvalCase] = []
    for factor, levels in CONDITIONS.items():
        for level, over in levels.items():
            for k in range(trials_per_level):
                noise, trial_seed, yaw, off = _condition(rng, factor, over)
                track = generate_demo(
                    task,
                    styles[k % len(styles)],
                    seed=trial_seed,
                    noise=noise,
                    camera_yaw=yaw,
                    camera_offset=off,
                )
                track = track.replace(metadata={**track.metadata, FACTOR_KEY: factor, LEVEL_KEY: level})
                assert track.ground_truth is not None
                cases.append(EvalCase(track, track.ground_truth, factor, level, f"{factor}/{level}/{k}"))
    return cases


def task_demo_cases(
    trials_per_level: int = 2, seed: int = 0, tasks: Sequence[str] | None = None
) -> list[EvalCase]:
    """The evaluation tasks' kinematic-human demonstrations under every condition of :data:`CONDITIONS`.

    Per task, level and trial: :func:`safemimic.demos.generator.record_demo` with the level's noise
    (``_BASE`` plus its overrides, distractors drawn in the level's range), a fresh noise seed, and for
    the camera-angle levels the track seen in a random floor frame (:func:`transform_track`, as for
    the synthetic demonstrations). Ground truth is the track's own (the declared segments where the
    human's motion and contact change). Needs MuJoCo (imported here). ``tasks``: default all seven.
    """
    from safemimic.demos.generator import DemoConfig, record_demo  # noqa: PLC0415 - needs mujoco
    from safemimic.tasks import TASKS as TASK_NAMES  # noqa: PLC0415

    rng = np.random.default_rng(seed)
    cases: list[EvalCase] = []
    for name in tasks if tasks is not None else TASK_NAMES:
        for factor, levels in CONDITIONS.items():
            for level, over in levels.items():
                for k in range(trials_per_level):
                    noise, trial_seed, yaw, off = _condition(rng, factor, over)
                    track = record_demo(name, trial_seed, DemoConfig(noise=noise))
                    if factor == "camera angle":
                        track = transform_track(track, yaw, off)
                    track = track.replace(metadata={**track.metadata, FACTOR_KEY: factor, LEVEL_KEY: level})
                    assert track.ground_truth is not None
                    cases.append(EvalCase(track, track.ground_truth, factor, level, f"{name}/{level}/{k}"))
    return cases
