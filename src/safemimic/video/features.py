"""Geometric features of a human track used by the parser and the geometric labeller.

All positions are in the track's world frame W (camera floor frame, z up, m); frames index the track.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safemimic.video.geometry import fill_nan_nearest, moving_average, rot_z, wrap_angle
from safemimic.video.track import HumanTrack

# Categories that can receive a placed object (used to rank ``place X in Y`` receptacles).
RECEPTACLE_CATEGORIES: frozenset[str] = frozenset(
    {
        "shelf",
        "bookshelf",
        "box",
        "drawer",
        "cabinet",
        "fridge",
        "refrigerator",
        "oven",
        "microwave",
        "dishwasher",
        "sink",
        "bin",
        "basket",
        "tray",
        "bowl",
        "pot",
        "table",
        "counter",
        "container",
        "rack",
        "stove",
    }
)


def runs(mask: np.ndarray) -> list[tuple[int, int, bool]]:
    """Run-length encoding of a (T,) bool mask as ``(start, end, value)`` half-open runs."""
    mask = np.asarray(mask, dtype=bool)
    if mask.size == 0:
        return []
    change = np.flatnonzero(mask[1:] != mask[:-1]) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [mask.size]])
    return [(int(s), int(e), bool(mask[s])) for s, e in zip(starts, ends, strict=True)]


def remove_short_runs(mask: np.ndarray, value: bool, min_len: int, keep_edges: bool = False) -> np.ndarray:
    """Flip runs equal to ``value`` that are shorter than ``min_len`` frames (edge runs kept if asked)."""
    out = np.asarray(mask, dtype=bool).copy()
    if min_len <= 1:
        return out
    rr = runs(out)
    for i, (s, e, v) in enumerate(rr):
        if v is not value or e - s >= min_len:
            continue
        if keep_edges and (i == 0 or i == len(rr) - 1):
            continue
        if len(rr) == 1:
            continue
        out[s:e] = not value
    return out


@dataclass(frozen=True)
class TrackView:
    """Gap-filled, lightly smoothed arrays of a track, computed once per parse.

    Attributes:
        positions: (M, T, 3) object positions with NaN gaps filled by the nearest detection in time
            (objects never detected stay NaN), then smoothed like the wrist.
        parts: (M, T, 3) part positions filled and smoothed likewise (NaN where an object has no part).
        wrist: (T, 3) wrist position, smoothed.
        hip_xy: (T, 2) hip position on the floor, smoothed.
        hip_yaw: (T,) hip yaw (unwrapped), smoothed.
        detected: (M,) True for objects detected at least once.
    """

    positions: np.ndarray
    parts: np.ndarray
    wrist: np.ndarray
    hip_xy: np.ndarray
    hip_yaw: np.ndarray
    detected: np.ndarray

    @classmethod
    def of(cls, track: HumanTrack, smoothing_frames: int) -> TrackView:
        m, n = track.num_objects, track.num_frames
        w = smoothing_frames

        def fill(x: np.ndarray) -> np.ndarray:
            f = fill_nan_nearest(x)
            return moving_average(f, w) if np.isfinite(f).all() else f

        pos = np.stack([fill(track.object_positions[i]) for i in range(m)]) if m else np.zeros((0, n, 3))
        if track.object_part_positions is not None and m:
            parts = np.stack([fill(track.object_part_positions[i]) for i in range(m)])
        else:
            parts = np.full((m, n, 3), np.nan)
        detected = np.all(np.isfinite(pos), axis=(1, 2)) if m else np.zeros(0, dtype=bool)
        return cls(
            positions=pos,
            parts=parts,
            wrist=moving_average(track.wrist[:, :3], smoothing_frames),
            hip_xy=moving_average(track.hip[:, :2], smoothing_frames),
            hip_yaw=moving_average(np.unwrap(track.hip[:, 3]), smoothing_frames),
            detected=detected,
        )

    def grasp_points(self, track: HumanTrack, frame: int) -> np.ndarray:
        """(M, 3) where the hand would touch each object at ``frame``: part if any, else position."""
        p = self.positions[:, frame]
        q = self.parts[:, frame]
        use_part = track.object_articulated & np.all(np.isfinite(q), axis=1)
        return np.where(use_part[:, None], q, p)


def box_distance(point: np.ndarray, center: np.ndarray, extents: np.ndarray | None) -> np.ndarray:
    """(M,) distance from ``point`` (3,) to axis-aligned boxes (M, 3) (0 inside), or to centers."""
    d = point[None, :] - center
    if extents is None:
        return np.linalg.norm(d, axis=1)
    half = np.where(np.isfinite(extents), extents / 2.0, 0.0)
    outside = np.maximum(np.abs(d) - half, 0.0)
    return np.linalg.norm(outside, axis=1)


def _first_finite(x: np.ndarray) -> np.ndarray:
    """First finite row of (T, 3) ``x`` (NaN row if none)."""
    ok = np.flatnonzero(np.all(np.isfinite(x), axis=1))
    return x[ok[0]] if len(ok) else np.full(x.shape[1], np.nan)


def nearest_object_to_wrist(
    track: HumanTrack, view: TrackView, frames: np.ndarray, exclude: tuple[int, ...] = ()
) -> int | None:
    """Object whose grasp point is nearest (median over ``frames``) to the wrist, or None if none detected."""
    if track.num_objects == 0:
        return None
    frames = np.clip(np.asarray(frames, dtype=int), 0, track.num_frames - 1)
    d = np.stack(
        [np.linalg.norm(view.grasp_points(track, int(f)) - view.wrist[int(f)], axis=1) for f in frames]
    )
    med = np.median(d, axis=0)
    med[~view.detected] = np.inf
    med[list(exclude)] = np.inf
    if not np.isfinite(med).any():
        return None
    return int(np.argmin(med))


def object_following_wrist(track: HumanTrack, view: TrackView, start: int, end: int) -> int | None:
    """Object that stays closest to the wrist over frames ``[start, end)`` (the one being carried)."""
    if track.num_objects == 0 or end <= start:
        return None
    d = np.linalg.norm(view.positions[:, start:end] - view.wrist[None, start:end], axis=2)
    med = np.median(d, axis=1)
    med[~view.detected] = np.inf
    return int(np.argmin(med)) if np.isfinite(med).any() else None


def navigation_target(
    track: HumanTrack, view: TrackView, frame: int, exclude: tuple[int, ...], facing_weight: float
) -> int | None:
    """Object the hip is near and facing at ``frame``: argmin of floor distance + weight * |bearing|."""
    if track.num_objects == 0:
        return None
    f = int(np.clip(frame, 0, track.num_frames - 1))
    rel = view.positions[:, f, :2] - view.hip_xy[f]
    local = rot_z(-view.hip_yaw[f], rel)
    dist = np.linalg.norm(local, axis=1)
    bearing = np.abs(np.arctan2(local[:, 1], local[:, 0]))
    score = dist + facing_weight * bearing
    score[~view.detected] = np.inf
    score[list(exclude)] = np.inf
    return int(np.argmin(score)) if np.isfinite(score).any() else None


def receptacle_for(
    track: HumanTrack,
    view: TrackView,
    point: np.ndarray,
    exclude: tuple[int, ...],
    frame: int,
    penalty: float,
    margin: np.ndarray | None = None,
) -> int | None:
    """Receptacle that contains or is nearest to ``point`` at ``frame``.

    Distance is to the object's box if extents are known, else to its position; articulated objects
    also count their part and their box moved with the part (an open drawer). ``margin`` (3,) m grows
    every box on each side (the placed object's half size: an object resting on a table touches its
    box). Non-receptacle categories get ``penalty`` m added; ties (every box that contains the point)
    go to the smaller box.
    """
    if track.num_objects == 0:
        return None
    f = int(np.clip(frame, 0, track.num_frames - 1))
    centers = view.positions[:, f]
    ext = track.object_extents
    if ext is not None and margin is not None:
        ext = ext + 2.0 * np.nan_to_num(np.asarray(margin, dtype=np.float64), nan=0.0)[None, :]
    d = box_distance(point, centers, ext)
    parts = view.parts[:, f]
    has_part = np.all(np.isfinite(parts), axis=1)
    dpart = np.where(has_part, np.linalg.norm(parts - point[None], axis=1), np.inf)
    if ext is not None:
        # the box of an articulated object moves with its part (an open drawer slides out with it)
        first = np.array([_first_finite(view.parts[i]) for i in range(track.num_objects)])
        shift = np.nan_to_num(parts - first, nan=0.0)
        dmoved = np.where(has_part, box_distance(point, centers + shift, ext), np.inf)
        dpart = np.minimum(dpart, dmoved)
    d = np.minimum(np.nan_to_num(d, nan=np.inf), dpart)
    cats = np.array([c.lower() in RECEPTACLE_CATEGORIES for c in track.object_categories])
    d = d + np.where(cats, 0.0, penalty)
    d[~view.detected] = np.inf
    d[list(exclude)] = np.inf
    if not np.isfinite(d).any():
        return None
    vol = np.prod(np.nan_to_num(ext, nan=1.0), axis=1) if ext is not None else np.zeros(track.num_objects)
    order = np.lexsort((vol, np.round(d, 3)))
    return int(order[0])


@dataclass(frozen=True)
class Oscillation:
    """A back-and-forth wrist motion: frames ``[start, end)`` and the turning-point frames."""

    start: int
    end: int
    extrema: tuple[int, ...]
    amplitude: float


def detect_oscillation(
    wrist: np.ndarray, min_amplitude: float, min_extrema: int, offset: int = 0
) -> Oscillation | None:
    """Find a wiping-like oscillation in (N, 3) wrist positions (already smoothed).

    The dominant motion axis is the principal direction of the wrist *velocities* (a repeated stroke
    dominates the velocity covariance even if a reach precedes it). Along it, a zig-zag detector with
    hysteresis ``min_amplitude`` (m) records turning points; ``min_extrema`` or more turning points make
    an oscillation. The interval runs from half a stroke before the first turning point to half a
    stroke after the last one. ``offset`` is added to every returned frame.
    """
    n = wrist.shape[0]
    if n < 5:
        return None
    v = np.diff(wrist, axis=0)
    cov = v.T @ v
    w, vecs = np.linalg.eigh(cov)
    axis = vecs[:, int(np.argmax(w))]
    x = wrist @ axis
    extrema: list[int] = []
    hi_i = lo_i = 0
    direction = 0  # +1 rising, -1 falling, 0 unknown
    for i in range(1, n):  # zig-zag: a short sequential scan, the turning points depend on history
        if x[i] > x[hi_i]:
            hi_i = i
        if x[i] < x[lo_i]:
            lo_i = i
        if direction >= 0 and x[hi_i] - x[i] >= min_amplitude:
            extrema.append(hi_i)
            direction = -1
            lo_i = i
        elif direction <= 0 and x[i] - x[lo_i] >= min_amplitude:
            extrema.append(lo_i)
            direction = 1
            hi_i = i
    # the start of a monotone approach is not a turning point
    extrema = [e for e in extrema if e > 0]
    if len(extrema) < min_extrema:
        return None
    ex = np.array(extrema)
    # strokes are regular: a first or last turning point much farther than the median stroke is the
    # approach or the motion that follows the wipe, not a stroke
    while len(ex) > min_extrema:
        gaps = np.diff(ex)
        med = float(np.median(gaps))
        if gaps[-1] > 1.5 * med and gaps[-1] >= gaps[0]:
            ex = ex[:-1]
        elif gaps[0] > 1.5 * med:
            ex = ex[1:]
        else:
            break
    half = int(np.median(np.diff(ex)) // 2) if len(ex) > 1 else 0
    amp = float(np.median(np.abs(np.diff(x[ex])))) / 2.0
    start = int(max(0, ex[0] - half))
    end = int(min(n, ex[-1] + half + 1))
    return Oscillation(start + offset, end + offset, tuple(int(e) + offset for e in ex), amp)


@dataclass(frozen=True)
class SurfaceSlide:
    """A held tool sliding along a surface: the surface, the first and last touching frames, path (m)."""

    surface: int
    start: int
    end: int
    path: float


def surface_slide(
    track: HumanTrack,
    view: TrackView,
    tool: int,
    start: int,
    end: int,
    touch: float = 0.02,
    min_path: float = 0.3,
) -> SurfaceSlide | None:
    """A wipe without a regular oscillation (a few long strokes): the held ``tool`` touches a surface.

    Needs extents. On frames ``[start, end)`` the tool's box (its extents around its detection, the
    wrist if undetected) is within ``touch`` m of another object's box; the surface is the object
    touched most often, and the tool must travel at least ``min_path`` m (3-D path) while touching it.
    """
    ext = track.object_extents
    if ext is None or end - start < 2 or track.num_objects < 2:
        return None
    pos = view.positions[tool, start:end]
    if not np.all(np.isfinite(pos)):
        pos = view.wrist[start:end]
    grow = np.nan_to_num(ext[tool], nan=0.0)
    grown = ext + grow[None, :]  # tool half size on each side of every box
    d = np.stack([box_distance(pos[i], view.positions[:, start + i], grown) for i in range(len(pos))])
    d = np.nan_to_num(d, nan=np.inf)
    d[:, tool] = np.inf
    d[:, ~view.detected] = np.inf
    touching = d < touch
    counts = touching.sum(axis=0)
    if counts.max() < 2:
        return None
    surf = int(np.argmax(counts))
    on = touching[:, surf]
    steps = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    path = float(steps[on[1:] & on[:-1]].sum())
    if path < min_path:
        return None
    idx = np.flatnonzero(on)
    return SurfaceSlide(surf, start + int(idx[0]), start + int(idx[-1]) + 1, path)


def lift_end(points: np.ndarray, min_horizontal: float, still: float) -> int:
    """End of the lift phase in (N, 3) held-object positions: where the horizontal transport begins.

    Returns the last index before the first frame whose horizontal distance from the start exceeds
    ``min_horizontal`` at which that distance was still below ``still`` (m); ``N`` if it never leaves.
    """
    dh = np.linalg.norm(points[:, :2] - points[0, :2], axis=1)
    away = np.flatnonzero(dh > min_horizontal)
    if len(away) == 0:
        return int(points.shape[0])
    first = int(away[0])
    before = np.flatnonzero(dh[:first] < still)
    return int(before[-1] + 1) if len(before) else first


def yaw_change(view: TrackView, start: int, end: int) -> float:
    """Signed hip yaw change from ``start`` to ``end`` (rad, wrapped)."""
    e = min(end, len(view.hip_yaw) - 1)
    return float(wrap_angle(view.hip_yaw[e] - view.hip_yaw[start]))
