"""``safemimic parse FILE [--json]``: parse a human track into labelled segments and robot actions."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

HELP = "Parse a human track file (HDF5, docs/human_track.md) into labelled segments and robot actions."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "file", metavar="FILE", help="human track file (.h5) written by record-demo or a tracker"
    )
    parser.add_argument("--json", action="store_true", help="print the segments as JSON on stdout")
    parser.add_argument(
        "--labeler",
        choices=("geometric", "vlm"),
        default="geometric",
        help="segment labeller: geometric (offline, default) or vlm (needs SAFEMIMIC_VLM_BASE_URL/MODEL)",
    )
    parser.add_argument(
        "--no-consistency", action="store_true", help="skip the backward-consistency pass over the labels"
    )
    parser.add_argument(
        "--score", action="store_true", help="also score against the ground truth stored in the file, if any"
    )


def _fail(message: str, code: int) -> int:
    print(f"safemimic parse: error: {' '.join(message.split())}", file=sys.stderr)
    return code


def run(args: argparse.Namespace) -> int:
    from safemimic.translation.translate import translate
    from safemimic.video.accuracy import DEFAULT_TOLERANCE_S, score_segments
    from safemimic.video.labelers import LabelingError, SegmentLabeler
    from safemimic.video.parser import HumanVideoParser
    from safemimic.video.track import HumanTrack, TrackFormatError

    try:
        track = HumanTrack.load(args.file)
    except TrackFormatError as exc:
        return _fail(str(exc), 2)
    labeler: SegmentLabeler | None = None
    consistency = None
    try:
        if args.labeler == "vlm":
            from safemimic.video.vlm import VLMClient, VLMConsistency, VLMLabeler

            client = VLMClient()
            labeler = VLMLabeler(client)
            consistency = VLMConsistency(client)
        parser = HumanVideoParser(
            labeler=labeler, consistency=consistency, backward_consistency=not args.no_consistency
        )
        segments = parser.parse(track)
        plan = translate(track, segments, source=str(args.file))
    except LabelingError as exc:
        return _fail(f"{args.file}: {exc}", 2)
    except RuntimeError as exc:  # VLMError and other labeller failures
        return _fail(f"{args.file}: {exc}", 1)

    ts = track.timestamps
    rows: list[dict[str, Any]] = []
    for i, ps in enumerate(plan.segments):
        s = ps.segment
        rows.append(
            {
                "index": i,
                "type": s.type.value,
                "verb": s.verb.value,
                "objects": list(s.objects),
                "label": s.label.text,
                "start_frame": s.start_frame,
                "end_frame": s.end_frame,
                "start_time": round(float(ts[s.start_frame]), 4),
                "end_time": round(float(ts[min(s.end_frame, track.num_frames - 1)]), 4),
                "num_actions": ps.num_actions,
                "success": ps.success.name,
                "contact_object": s.contact_object,
                "source": s.source,
            }
        )
    out: dict[str, Any] = {
        "file": str(args.file),
        "format_version": track.format_version,
        "fps": track.fps,
        "num_frames": track.num_frames,
        "task": track.metadata.get("task"),
        "labeler": args.labeler,
        "num_actions": plan.num_actions,
        "segments": rows,
    }
    if args.score and track.ground_truth is not None:
        tol = int(round(DEFAULT_TOLERANCE_S * track.fps))
        results, extra = score_segments(segments, track.ground_truth, tol)
        out["score"] = {
            "tolerance_frames": tol,
            "correct": sum(r.correct for r in results),
            "segments": len(results),
            "extra": extra,
            "failures": [{"label": r.truth.label.text, "reason": r.reason} for r in results if not r.correct],
        }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(
        f"{args.file}: {track.num_frames} frames at {track.fps:g} fps, "
        f"{len(rows)} segments, {plan.num_actions} actions"
    )
    for r in rows:
        print(
            f"  {r['index']:>2}  {r['type']:<12} {r['label']:<40} "
            f"frames {r['start_frame']:>5}-{r['end_frame']:<5}"
            f" {r['num_actions']:>3} actions"
        )
    if "score" in out:
        sc = out["score"]
        print(
            f"  ground truth: {sc['correct']}/{sc['segments']} correct "
            f"(tolerance {sc['tolerance_frames']} frames)"
        )
    return 0
