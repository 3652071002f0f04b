"""Human video parsing (paper Sec. III-A and Appendix "Human Video Parsing").

Pipeline, on a :class:`~safemimic.video.track.HumanTrack`:

a. **Coarse split** into navigation and stationary frames by thresholding the hip motion
   (translation 0.07 m, rotation 0.2 rad: the paper's hyperparameters) over a short window.
b. **Contact split** of the stationary parts: contact state sampled coarsely at 3 fps (paper), then
   every change refined to the exact frame with the per-frame contact probability. Stationary pieces
   without contact that end in contact are *grasping* segments; pieces in contact are *manipulation*,
   cut further where a lift ends, a wiping oscillation starts or ends, and before a release.
c. **Labelling** of every segment by a :class:`~safemimic.video.labelers.SegmentLabeler`
   (offline :class:`~safemimic.video.labelers.GeometricLabeler` by default, or the VLM labeller).
d. **Backward consistency** of the ordered labels (:mod:`safemimic.video.consistency`).

Frames without a semantic change (standing idle, retracting the empty hand, pausing while carrying)
are not segments; the returned segments are ordered and do not overlap, and may leave such gaps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from safemimic.video.consistency import ConsistencyPass, RuleBasedConsistency
from safemimic.video.features import (
    Oscillation,
    SurfaceSlide,
    TrackView,
    detect_oscillation,
    lift_end,
    nearest_object_to_wrist,
    object_following_wrist,
    remove_short_runs,
    runs,
    surface_slide,
)
from safemimic.video.geometry import moving_average
from safemimic.video.labelers import GeometricLabeler, ParseContext, SegmentCandidate, SegmentLabeler
from safemimic.video.segment import ParsedSegment, SegmentType
from safemimic.video.track import HumanTrack


@dataclass(frozen=True)
class ParserConfig:
    """Parser hyperparameters. Defaults are the paper's values where it gives one.

    Attributes:
        position_threshold: m of hip translation over ``motion_window_s`` above which a frame is
            navigation. Paper: "Nav/Stationary Pos Threshold" 0.07.
        rotation_threshold: rad of hip yaw change over the window. Paper: "Nav/Stationary Ori
            Threshold" 0.2.
        motion_window_s: the window (s) the motion is measured over, centred on the frame.
            Deviation: the paper thresholds "inter-frame" motion of its video; at 30 fps a walking human
            moves about 0.03 m per frame, below 0.07 m, so we measure over 1/3 s (the paper's 3 fps
            sampling interval), i.e. 0.21 m/s or 0.6 rad/s.
        pose_smoothing_s: width (s) of a moving average on hip and wrist positions against tracker
            jitter. Deviation (not in the paper); 0 disables.
        extension_fraction: navigation runs grow over adjacent frames whose motion score (motion in
            units of the two thresholds) exceeds this fraction, or ``extension_noise_factor`` times the
            median score of stationary frames if that is larger (jittery tracks). Deviation: the paper
            thresholds once; a single threshold cuts the slow start and end of every walk. 1 disables.
        extension_noise_factor: see ``extension_fraction``.
        min_navigation_s: shorter navigation runs are sway, and become stationary. Deviation.
        min_stationary_s: shorter stationary runs between navigations are merged into navigation.
            Deviation.
        contact_fps: rate of the coarse contact pass. Paper: 3 fps.
        contact_on, contact_off: hysteresis thresholds on the coarse contact probability. Deviation:
            the paper's detectors answer yes/no; a probability needs a threshold, hysteresis keeps a
            borderline value from toggling.
        contact_median_s: each coarse sample is the median probability over this window (s) around
            its frame, against flicker and dropouts. Deviation (the paper looks at single frames).
        contact_min_samples: a contact state must last this many coarse samples. Deviation.
        refine_margin_s: the frame-exact refinement searches this far (s) beyond the two coarse
            samples that bracket a change.
        min_segment_s: manipulation phases shorter than this (s) merge into a neighbour. Deviation.
        lift_min_horizontal, lift_still: the lift phase of a grasp ends where the held object starts
            moving sideways: before the first frame beyond ``lift_min_horizontal`` m (horizontal, from
            the grasp point), at the last frame still within ``lift_still`` m. Deviation.
        place_min_displacement: a grasp-to-release contact piece contains a place only if the object
            moved this far (m). Deviation.
        wipe_min_amplitude, wipe_min_extrema: a wiping oscillation has this many turning points of at
            least this hysteresis (m). Deviation.
    """

    position_threshold: float = 0.07
    rotation_threshold: float = 0.2
    motion_window_s: float = 1.0 / 3.0
    pose_smoothing_s: float = 0.2
    extension_fraction: float = 0.2
    extension_noise_factor: float = 2.0
    min_navigation_s: float = 0.5
    min_stationary_s: float = 0.4
    contact_fps: float = 3.0
    contact_on: float = 0.6
    contact_off: float = 0.4
    contact_median_s: float = 1.0 / 3.0
    contact_min_samples: int = 2
    refine_margin_s: float = 1.0 / 3.0
    min_segment_s: float = 0.2
    lift_min_horizontal: float = 0.06
    lift_still: float = 0.02
    place_min_displacement: float = 0.10
    wipe_min_amplitude: float = 0.04
    wipe_min_extrema: int = 4

    def __post_init__(self) -> None:
        if not 0.0 <= self.contact_off <= self.contact_on <= 1.0:
            raise ValueError(
                f"need 0 <= contact_off <= contact_on <= 1, got off={self.contact_off}, on={self.contact_on}"
            )
        for name in ("position_threshold", "rotation_threshold", "motion_window_s", "contact_fps"):
            if getattr(self, name) <= 0:
                raise ValueError(f"ParserConfig.{name} must be positive, got {getattr(self, name)}")

    def frames(self, seconds: float, fps: float) -> int:
        """``seconds`` as a whole number of frames at ``fps`` (at least 0)."""
        return max(0, int(round(seconds * fps)))


# -------------------------------------------------------------------------------------------------
# (a) navigation vs stationary
# -------------------------------------------------------------------------------------------------
def navigation_mask(track: HumanTrack, config: ParserConfig | None = None) -> np.ndarray:
    """(T,) True on frames where the human navigates.

    The hip floor position (x, y) and yaw are smoothed over ``pose_smoothing_s``; the motion score of
    frame t is ``max(translation / position_threshold, rotation / rotation_threshold)`` between frames
    t - h and t + h (2h = ``motion_window_s``). Frames scoring above 1 seed navigation runs (the
    paper's thresholds); runs then grow over neighbouring frames whose score stays above a lower,
    noise-adaptive level (hysteresis, see ``extension_fraction``), so that the slow start of a walk
    or a turn belongs to the navigation. Short runs are removed last.
    """
    cfg = config or ParserConfig()
    score = motion_score(track, cfg)
    high = score > 1.0
    moving = high
    if cfg.extension_fraction < 1.0 and high.any():
        rest = score[~high]
        noise = float(np.median(rest)) if rest.size else 0.0
        low = min(0.95, max(cfg.extension_fraction, cfg.extension_noise_factor * noise))
        moving = np.zeros_like(high)
        for s, e, v in runs(score > low):
            if v and high[s:e].any():
                moving[s:e] = True
    fps = track.fps
    moving = remove_short_runs(moving, True, cfg.frames(cfg.min_navigation_s, fps))
    moving = remove_short_runs(moving, False, cfg.frames(cfg.min_stationary_s, fps), keep_edges=True)
    return moving


def motion_score(track: HumanTrack, config: ParserConfig | None = None) -> np.ndarray:
    """(T,) hip motion over the window in units of the thresholds (> 1 = navigation by the paper's rule)."""
    cfg = config or ParserConfig()
    fps, n = track.fps, track.num_frames
    w = cfg.frames(cfg.pose_smoothing_s, fps)
    xy = moving_average(track.hip[:, :2], w)
    yaw = moving_average(np.unwrap(track.hip[:, 3]), w)
    h = max(1, cfg.frames(cfg.motion_window_s, fps) // 2)
    idx = np.arange(n)
    a = np.clip(idx - h, 0, n - 1)
    b = np.clip(idx + h, 0, n - 1)
    trans = np.linalg.norm(xy[b] - xy[a], axis=1)
    rot = np.abs(yaw[b] - yaw[a])
    return np.maximum(trans / cfg.position_threshold, rot / cfg.rotation_threshold)


# -------------------------------------------------------------------------------------------------
# (b) contact, coarse to fine
# -------------------------------------------------------------------------------------------------
def coarse_contact(track: HumanTrack, config: ParserConfig | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Coarse contact states at ``contact_fps``: (K,) sample frames and (K,) bool states.

    Each sample is the median contact probability over ``contact_median_s`` around its frame, passed
    through on/off hysteresis; states lasting fewer than ``contact_min_samples`` samples are removed.
    """
    cfg = config or ParserConfig()
    p = track.contact
    n = p.shape[0]
    step = max(1, int(round(track.fps / cfg.contact_fps)))
    frames = np.arange(0, n, step)
    half = cfg.frames(cfg.contact_median_s, track.fps) // 2
    if half > 0:
        win = sliding_window_view(np.pad(p, half, mode="edge"), 2 * half + 1)
        v = np.median(win[frames], axis=1)
    else:
        v = p[frames]
    states = np.empty(len(v), dtype=bool)
    cur = bool(v[0] >= 0.5)
    for i, x in enumerate(v):  # hysteresis is sequential by nature (K = T / 10 samples)
        if x >= cfg.contact_on:
            cur = True
        elif x <= cfg.contact_off:
            cur = False
        states[i] = cur
    states = remove_short_runs(states, True, cfg.contact_min_samples)
    states = remove_short_runs(states, False, cfg.contact_min_samples, keep_edges=True)
    return frames, states


def refine_change(p: np.ndarray, lo: int, hi: int, before: bool, after: bool) -> int:
    """Frame-exact change of contact state in ``p[lo:hi]``: the first frame of the new state.

    Maximum-likelihood split of a step signal: minimises the L1 misfit ``sum |p - before|`` over
    ``[lo, s)`` plus ``sum |p - after|`` over ``[s, hi)``. A flickering frame costs as much as it
    disagrees; a dropped frame (p = 0.5) is neutral.
    """
    seg = p[lo:hi]
    a, b = float(before), float(after)
    cost_before = np.concatenate([[0.0], np.cumsum(np.abs(seg - a))])  # misfit of [lo, lo + k)
    cost_after = np.concatenate([np.cumsum(np.abs(seg - b)[::-1])[::-1], [0.0]])  # misfit of [lo + k, hi)
    total = cost_before + cost_after
    return lo + int(np.argmin(total))


def contact_mask(track: HumanTrack, config: ParserConfig | None = None) -> np.ndarray:
    """(T,) True on frames with hand-object contact: coarse 3 fps states refined frame-exact."""
    cfg = config or ParserConfig()
    n = track.num_frames
    frames, states = coarse_contact(track, cfg)
    out = np.zeros(n, dtype=bool)
    changes = np.flatnonzero(states[1:] != states[:-1]) + 1  # coarse index of the first new sample
    margin = cfg.frames(cfg.refine_margin_s, track.fps)
    bounds = [0]
    for j, k in enumerate(changes):
        lo = max(int(frames[k - 1]) - margin, bounds[-1])
        nxt = int(frames[changes[j + 1] - 1]) if j + 1 < len(changes) else n
        hi = min(int(frames[k]) + margin + 1, nxt, n)
        bounds.append(refine_change(track.contact, lo, max(hi, lo + 1), bool(states[k - 1]), bool(states[k])))
    bounds.append(n)
    state = bool(states[0])
    for s, e in zip(bounds[:-1], bounds[1:], strict=True):
        out[s:e] = state
        state = not state
    return out


# -------------------------------------------------------------------------------------------------
# candidates
# -------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Piece:
    kind: str  # "nav", "free", "contact"
    start: int
    end: int
    obj: int | None


class HumanVideoParser:
    """Parses a :class:`HumanTrack` into labelled :class:`ParsedSegment` s (see the module docstring).

    Args:
        config: hyperparameters (paper defaults).
        labeler: names the segments; :class:`GeometricLabeler` by default.
        consistency: backward-consistency pass; :class:`RuleBasedConsistency` by default.
        backward_consistency: False skips step (d) entirely.
    """

    def __init__(
        self,
        config: ParserConfig | None = None,
        labeler: SegmentLabeler | None = None,
        consistency: ConsistencyPass | None = None,
        backward_consistency: bool = True,
    ) -> None:
        self.config = config or ParserConfig()
        self.labeler: SegmentLabeler = labeler or GeometricLabeler()
        self.consistency: ConsistencyPass | None = (
            (consistency or RuleBasedConsistency()) if backward_consistency else None
        )

    # -- public --------------------------------------------------------------------------------
    def parse(self, track: HumanTrack) -> list[ParsedSegment]:
        """Ordered, non-overlapping labelled segments of ``track``."""
        ctx, cands = self.candidates(track)
        segs = []
        for c in cands:
            label = self.labeler.label(ctx, c)
            segs.append(
                ParsedSegment(
                    type=c.type,
                    label=label,
                    start_frame=c.start_frame,
                    end_frame=c.end_frame,
                    source=self.labeler.name,
                    contact_object=None if c.held_object is None else ctx.name(c.held_object),
                )
            )
        if self.consistency is not None:
            segs = self.consistency.apply(ctx, segs)
        return _merge_navigation(segs)

    def context(self, track: HumanTrack) -> ParseContext:
        """Masks and gap-filled arrays of ``track`` (what labellers see)."""
        cfg = self.config
        view = TrackView.of(track, cfg.frames(cfg.pose_smoothing_s, track.fps))
        return ParseContext(
            track=track, view=view, moving=navigation_mask(track, cfg), in_contact=contact_mask(track, cfg)
        )

    def candidates(self, track: HumanTrack) -> tuple[ParseContext, list[SegmentCandidate]]:
        """The parse context and the unlabelled segments (steps a and b)."""
        cfg = self.config
        ctx = self.context(track)
        view, in_contact = ctx.view, ctx.in_contact
        n, fps = track.num_frames, track.fps
        held = np.full(n, -1, dtype=np.int64)
        run_objects: list[tuple[int, int, int | None]] = []
        step = max(1, int(round(fps / cfg.contact_fps)))
        for s, e, v in runs(in_contact):
            if not v:
                continue
            obj = self._contact_object(track, view, s, e, step)
            run_objects.append((s, e, obj))
            if obj is not None:
                held[s:e] = obj
        # The body moves while pulling a fridge door: that is manipulation, not navigation.
        moving = ctx.moving.copy()
        for s, e, obj in run_objects:
            if obj is not None and bool(track.object_articulated[obj]):
                moving[s:e] = False
        moving = remove_short_runs(moving, True, cfg.frames(cfg.min_navigation_s, fps))
        ctx = ParseContext(track=track, view=view, moving=moving, in_contact=in_contact)

        pieces: list[_Piece] = []
        for s, e, mv in runs(moving):
            if mv:
                h = held[s:e]
                obj = None
                if np.mean(h >= 0) > 0.5:
                    obj = int(np.bincount(h[h >= 0]).argmax())
                pieces.append(_Piece("nav", s, e, obj))
                continue
            for cs, ce, cv in runs(in_contact[s:e]):
                a, b = s + cs, s + ce
                obj = None
                if cv:
                    hh = held[a:b]
                    obj = int(np.bincount(hh[hh >= 0]).argmax()) if (hh >= 0).any() else None
                pieces.append(_Piece("contact" if cv else "free", a, b, obj))

        def full(p: _Piece | None) -> bool:
            return p is not None and (p.kind == "contact" or (p.kind == "nav" and p.obj is not None))

        cands: list[SegmentCandidate] = []
        for i, p in enumerate(pieces):
            prev = pieces[i - 1] if i > 0 else None
            nxt = pieces[i + 1] if i + 1 < len(pieces) else None
            if p.kind == "nav":
                cands.append(
                    SegmentCandidate(SegmentType.NAVIGATION, p.start, p.end, p.obj, phase="navigation")
                )
            elif p.kind == "free":
                if nxt is not None and nxt.kind == "contact":
                    cands.append(
                        SegmentCandidate(
                            SegmentType.GRASPING,
                            p.start,
                            p.end,
                            nxt.obj,
                            ends_with_release=False,
                            phase="reach",
                        )
                    )
            else:
                grasp = p.start > 0 and not full(prev)
                release = p.end < n and not full(nxt)
                cands.extend(self._manipulation_phases(ctx, p, grasp, release))
        return ctx, cands

    # -- helpers -------------------------------------------------------------------------------
    @staticmethod
    def _contact_object(track: HumanTrack, view: TrackView, s: int, e: int, step: int) -> int | None:
        """Object in contact for the contact run ``[s, e)``: tracker id, else nearest to the wrist."""
        if track.contact_object is not None:
            ids = track.contact_object[s : min(e, s + step)]
            ids = ids[ids >= 0]
            if len(ids):
                return int(np.bincount(ids).argmax())
        if s == 0:  # the video starts with the object already in the hand
            return object_following_wrist(track, view, s, e)
        return nearest_object_to_wrist(track, view, np.arange(s, min(e, s + 5)))

    def _manipulation_phases(
        self, ctx: ParseContext, p: _Piece, grasp: bool, release: bool
    ) -> list[SegmentCandidate]:
        """Cut one contact piece into pick / wipe / place phases (or one articulated phase)."""
        cfg, track, view = self.config, ctx.track, ctx.view
        s, e, obj = p.start, p.end, p.obj
        man = SegmentType.MANIPULATION
        if obj is not None and bool(track.object_articulated[obj]):
            return [SegmentCandidate(man, s, e, obj, grasp, release, "articulated")]
        min_len = max(1, cfg.frames(cfg.min_segment_s, track.fps))
        pts = view.positions[obj, s:e] if obj is not None and view.detected[obj] else view.wrist[s:e]
        osc: Oscillation | SurfaceSlide | None = detect_oscillation(
            view.wrist[s:e], cfg.wipe_min_amplitude, cfg.wipe_min_extrema, offset=s
        )
        if osc is None and obj is not None:
            # a few long strokes: the held tool slides along a surface (not before its own release)
            slide = surface_slide(track, view, obj, s, e)
            if slide is not None and (not release or slide.end <= e - min_len):
                osc = slide
        moved = float(np.linalg.norm(pts[-1, :2] - pts[0, :2])) >= cfg.place_min_displacement
        phases: list[tuple[str, int, int]] = []
        cur = s
        if grasp:
            if osc is not None or (release and moved):
                limit = osc.start if osc is not None else e
                le = s + lift_end(pts[: max(1, limit - s)], cfg.lift_min_horizontal, cfg.lift_still)
                le = min(le, limit)
                if le - s >= min_len:
                    phases.append(("lift", s, le))
                    cur = le
            else:
                phases.append(("lift", s, e))
                cur = e
        if osc is not None and cur < e:
            wend = osc.end if (release and e - osc.end >= min_len) else e
            if wend - cur >= min_len:
                phases.append(("wipe", cur, wend))
                cur = wend
        if cur < e and release:
            phases.append(("release", cur, e))
            cur = e
        elif cur < e and phases:
            name, a, _ = phases[-1]
            phases[-1] = (name, a, e)
        # merge too-short phases into their predecessor
        merged: list[tuple[str, int, int]] = []
        for ph in phases:
            if merged and ph[2] - ph[1] < min_len:
                merged[-1] = (merged[-1][0], merged[-1][1], ph[2])
            else:
                merged.append(ph)
        out = []
        for k, (name, a, b) in enumerate(merged):
            out.append(
                SegmentCandidate(
                    man,
                    a,
                    b,
                    obj,
                    starts_with_grasp=grasp and k == 0,
                    ends_with_release=release and k == len(merged) - 1,
                    phase=name,
                )
            )
        return out


def _merge_navigation(segs: list[ParsedSegment]) -> list[ParsedSegment]:
    """Merge consecutive navigation segments with the same label (a pause while walking)."""
    out: list[ParsedSegment] = []
    for seg in segs:
        if (
            out
            and seg.type is SegmentType.NAVIGATION
            and out[-1].type is SegmentType.NAVIGATION
            and (out[-1].label == seg.label)
        ):
            last = out[-1]
            out[-1] = ParsedSegment(
                type=last.type,
                label=last.label,
                start_frame=last.start_frame,
                end_frame=seg.end_frame,
                confidence=min(last.confidence, seg.confidence),
                source=last.source,
                contact_object=last.contact_object,
            )
        else:
            out.append(seg)
    return out


def parse_track(
    track: HumanTrack,
    labeler: SegmentLabeler | None = None,
    config: ParserConfig | None = None,
    consistency: ConsistencyPass | None = None,
    backward_consistency: bool = True,
) -> list[ParsedSegment]:
    """Parse ``track`` with :class:`HumanVideoParser` (geometric labels and rule consistency by default)."""
    return HumanVideoParser(config, labeler, consistency, backward_consistency).parse(track)


__all__ = [
    "HumanVideoParser",
    "ParserConfig",
    "coarse_contact",
    "contact_mask",
    "motion_score",
    "navigation_mask",
    "parse_track",
    "refine_change",
]
