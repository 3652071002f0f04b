"""Segment labelling: the :class:`SegmentLabeler` protocol and the offline :class:`GeometricLabeler`.

The parser cuts a track into :class:`SegmentCandidate` s (frame range, segment type, the object in the
hand from the contact detector, contact events at the ends); a labeller names each candidate with a
:class:`~safemimic.video.segment.Label`. The geometric labeller uses only the motion, contact and
detections stored in the track (never the task's declared segments or the ground truth); the VLM
labeller (:mod:`safemimic.video.vlm`) looks at keyframes instead.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from safemimic.video.features import (
    TrackView,
    box_distance,
    detect_oscillation,
    navigation_target,
    nearest_object_to_wrist,
    object_following_wrist,
    receptacle_for,
    surface_slide,
)
from safemimic.video.segment import Label, SegmentType, Verb
from safemimic.video.track import HumanTrack


class LabelingError(RuntimeError):
    """A segment that a labeller cannot name; the message says what is missing in the track."""


@dataclass(frozen=True)
class SegmentCandidate:
    """A segment cut by the parser, before labelling.

    Attributes:
        type: navigation, grasping or manipulation.
        start_frame, end_frame: half-open frame range ``[start, end)``.
        held_object: index of the object in the hand (manipulation, navigate_with), or of the object
            touched at the end of a grasping segment; None if the hand is empty.
        starts_with_grasp: the hand closes on ``held_object`` at ``start_frame``.
        ends_with_release: the hand lets go at ``end_frame``.
        phase: the parser's cut reason (``navigation``, ``reach``, ``contact``, ``lift``, ``wipe``,
            ``release``, ``articulated``); informative only.
    """

    type: SegmentType
    start_frame: int
    end_frame: int
    held_object: int | None = None
    starts_with_grasp: bool = False
    ends_with_release: bool = False
    phase: str = ""


@dataclass(frozen=True)
class ParseContext:
    """What a labeller may look at: the track and the parser's per-frame masks.

    Attributes:
        track: the human track.
        view: gap-filled, smoothed arrays (:class:`~safemimic.video.features.TrackView`).
        moving: (T,) True on navigation frames.
        in_contact: (T,) True on frames with hand-object contact (coarse-to-fine estimate).
    """

    track: HumanTrack
    view: TrackView
    moving: np.ndarray
    in_contact: np.ndarray

    def name(self, index: int) -> str:
        return self.track.object_names[index]


@runtime_checkable
class SegmentLabeler(Protocol):
    """Names one candidate segment. Implementations: :class:`GeometricLabeler`, ``VLMLabeler``."""

    name: str

    def label(self, context: ParseContext, candidate: SegmentCandidate) -> Label:
        """The label of ``candidate``; its verb must be of ``candidate.type``. Raises on failure."""
        ...


@dataclass(frozen=True)
class GeometricLabelerConfig:
    """Thresholds of the geometric labeller. None of them is in the paper (which labels with a VLM).

    Attributes:
        facing_weight: m per rad of bearing added to the hip-object distance when ranking
            navigation targets (an object straight ahead at 1 m beats one 45 deg aside at 0.7 m).
        receptacle_penalty: m added to objects whose category is not a receptacle when choosing Y
            in ``place X in Y``.
        place_min_displacement: the held object must move this far (m) between grasp and release for
            a grasp-to-release segment to be a place rather than a pick.
        wipe_min_amplitude: hysteresis (m) of a wiping stroke turning point.
        wipe_min_extrema: number of turning points that make a wipe.
        radial_fraction: open/close is read from the part-to-body distance when that distance
            changes by at least this fraction of the part's displacement, else from the part's
            distance to its rest position (see :meth:`GeometricLabeler._open_or_close`).
        end_window: frames outside a manipulation segment (before its start, after its end) over
            which the part's position before and after the motion is a median; also the number of
            first detections that give the part's rest position.
        inner_window: frames inside the segment added to those medians.
    """

    facing_weight: float = 0.5
    receptacle_penalty: float = 0.3
    place_min_displacement: float = 0.10
    wipe_min_amplitude: float = 0.04
    wipe_min_extrema: int = 4
    radial_fraction: float = 0.5
    end_window: int = 15
    inner_window: int = 3


class GeometricLabeler:
    """Offline labeller from motion, contact and detections (the default).

    Rules (W = world frame of the track):

    * navigation: target = object the hip ends nearest to and facing (floor distance +
      ``facing_weight`` * |bearing| at the last frame); with an object in the hand ->
      ``navigate_with [held] to [target]``, else ``navigate_to [target]``.
    * grasping: ``reach_for_and_grasp`` the object in contact at the end (the parser's contact
      object, else the object nearest to the wrist at the last frame).
    * manipulation, articulated held object: ``open`` if the part (handle) moves away from the
      object's body (distance part-body grows), ``close`` if it moves toward it; when the part moves
      mostly around the body's centre instead (a lever), ``open`` if it moves away from its rest
      position (where it was first detected), ``close`` if it comes back; without part detections
      the wrist stands in for the part.
    * manipulation, free held object: an oscillating wrist -> ``wipe [surface] with [held]`` where
      the surface is the object nearest to the tool during the strokes; a segment that ends with the
      release of an object that moved (or was already held when the segment began) ->
      ``place [held] in [receptacle]`` (receptacle containing or nearest to the release point);
      otherwise ``pick [held]``.
    """

    name = "geometric"

    def __init__(self, config: GeometricLabelerConfig | None = None) -> None:
        self.config = config or GeometricLabelerConfig()

    def label(self, context: ParseContext, candidate: SegmentCandidate) -> Label:
        if candidate.type is SegmentType.NAVIGATION:
            return self._navigation(context, candidate)
        if candidate.type is SegmentType.GRASPING:
            return self._grasping(context, candidate)
        return self._manipulation(context, candidate)

    # -- navigation ---------------------------------------------------------------------------
    def _navigation(self, ctx: ParseContext, c: SegmentCandidate) -> Label:
        exclude = () if c.held_object is None else (c.held_object,)
        last = min(c.end_frame, ctx.track.num_frames - 1)
        tgt = navigation_target(ctx.track, ctx.view, last, exclude, self.config.facing_weight)
        if tgt is None:
            raise LabelingError(
                f"navigation [{c.start_frame}, {c.end_frame}): no detected object to navigate to; "
                "the track needs object detections"
            )
        if c.held_object is not None:
            return Label(Verb.NAVIGATE_WITH, (ctx.name(c.held_object), ctx.name(tgt)))
        return Label(Verb.NAVIGATE_TO, (ctx.name(tgt),))

    # -- grasping -----------------------------------------------------------------------------
    def _grasping(self, ctx: ParseContext, c: SegmentCandidate) -> Label:
        obj = c.held_object
        if obj is None:
            last = min(c.end_frame, ctx.track.num_frames - 1)
            obj = nearest_object_to_wrist(ctx.track, ctx.view, np.arange(max(0, last - 2), last + 1))
        if obj is None:
            raise LabelingError(
                f"grasping [{c.start_frame}, {c.end_frame}): no detected object near the wrist"
            )
        return Label(Verb.REACH_FOR_AND_GRASP, (ctx.name(obj),))

    # -- manipulation -------------------------------------------------------------------------
    def _manipulation(self, ctx: ParseContext, c: SegmentCandidate) -> Label:
        track, view, cfg = ctx.track, ctx.view, self.config
        s, e = c.start_frame, min(c.end_frame, track.num_frames)
        obj = c.held_object
        if obj is None:
            obj = object_following_wrist(track, view, s, e)
        if obj is None:
            raise LabelingError(f"manipulation [{s}, {e}): no detected object in the hand")
        name = ctx.name(obj)
        if bool(track.object_articulated[obj]):
            return Label(self._open_or_close(ctx, obj, s, e), (name,))
        osc = detect_oscillation(view.wrist[s:e], cfg.wipe_min_amplitude, cfg.wipe_min_extrema, offset=s)
        if osc is not None:
            surface = self._surface(ctx, obj, osc.start, osc.end)
            if surface is not None:
                return Label(Verb.WIPE, (ctx.name(surface), name))
        elif c.phase == "wipe" or not (c.starts_with_grasp or c.ends_with_release):
            slide = surface_slide(track, view, obj, s, e)  # a few long strokes along a surface
            if slide is not None:
                return Label(Verb.WIPE, (ctx.name(slide.surface), name))
        moved = float(np.linalg.norm(view.positions[obj, e - 1, :2] - view.positions[obj, s, :2]))
        if c.ends_with_release and (moved >= cfg.place_min_displacement or not c.starts_with_grasp):
            after = np.arange(e - 1, min(track.num_frames, e + 5))
            point = np.median(view.positions[obj, after], axis=0)
            half = None if track.object_extents is None else track.object_extents[obj] / 2.0
            rec = receptacle_for(track, view, point, (obj,), int(after[-1]), cfg.receptacle_penalty, half)
            if rec is not None:
                return Label(Verb.PLACE, (name, ctx.name(rec)))
        return Label(Verb.PICK, (name,))

    def _open_or_close(self, ctx: ParseContext, obj: int, s: int, e: int) -> Verb:
        """``open`` or ``close`` for the articulated object ``obj`` moved over frames ``[s, e)``.

        The part (handle) positions before and after the motion are medians over ``end_window`` frames
        reaching out of the segment (the part rests while nobody touches it) and ``inner_window``
        frames into it, all in W (m). Two cues:

        * body cue: the part-to-body distance (detection box centre) grows (open) or shrinks
          (close). Decisive when the change is at least ``radial_fraction`` of the part's
          displacement: a drawer, a door swinging away from its cabinet.
        * rest cue, otherwise (the part moves about the body centre, e.g. a lever on a pivot near the
          centre of its detection box): open when the part ends farther from its rest position (the
          median of its first ``end_window`` detections in the track: a demonstration starts with
          the objects at rest) than it started, close when it comes back towards it.

        Without part detections the wrist stands in for the handle and only the body cue is used.
        """
        cfg, view = self.config, ctx.view
        n = ctx.track.num_frames
        body = view.positions[obj]
        part = view.parts[obj]
        has_part = bool(np.all(np.isfinite(part[[s, e - 1]])))
        if not has_part:
            part = view.wrist  # no part detections: the hand stands in for the handle
        w_out, w_in = cfg.end_window, cfg.inner_window
        before = slice(max(0, s - w_out), min(e, s + w_in))
        after = slice(max(s, e - w_in), min(n, e + w_out))
        p0, p1 = np.median(part[before], axis=0), np.median(part[after], axis=0)
        b0, b1 = np.median(body[before], axis=0), np.median(body[after], axis=0)
        d0, d1 = float(np.linalg.norm(p0 - b0)), float(np.linalg.norm(p1 - b1))
        moved = float(np.linalg.norm(p1 - p0))
        if not has_part or abs(d1 - d0) >= cfg.radial_fraction * moved:
            return Verb.OPEN if d1 >= d0 else Verb.CLOSE
        raw = ctx.track.object_part_positions
        assert raw is not None  # has_part
        seen = raw[obj][np.all(np.isfinite(raw[obj]), axis=1)]
        rest = np.median(seen[:w_out], axis=0)
        r0, r1 = float(np.linalg.norm(p0 - rest)), float(np.linalg.norm(p1 - rest))
        return Verb.OPEN if r1 >= r0 else Verb.CLOSE

    def _surface(self, ctx: ParseContext, tool: int, s: int, e: int) -> int | None:
        """Object nearest (box distance, median over the strokes) to the tool, excluding the tool."""
        track, view = ctx.track, ctx.view
        frames = np.arange(s, max(s + 1, e))
        tool_pos = view.positions[tool, frames]
        if not np.all(np.isfinite(tool_pos)):
            tool_pos = view.wrist[frames]
        d = np.stack(
            [
                box_distance(tool_pos[i], view.positions[:, f], track.object_extents)
                for i, f in enumerate(frames)
            ]
        )
        med = np.median(np.nan_to_num(d, nan=np.inf), axis=0)
        med[tool] = np.inf
        med[~view.detected] = np.inf
        return int(np.argmin(med)) if np.isfinite(med).any() else None
