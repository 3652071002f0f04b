"""Geometric base-collision check of base motions against what the camera has seen (ours, not in the
paper; ``ExplorationConfig.base_sweep``, off: measured worse, docs/exploration.md).

The base-collision Q-function is the head that stops drives most often: on the 73 development trials it
was the highest of the risks over epsilon for 61 % of the filtered base motions, while base collisions
almost never happen (1 in 4,164 actions of exploration without a safety model, unseen grid). A mobile
base's footprint swept along its motion against what its sensors saw is the classic answer (a costmap):

* every seen point from ``z_min`` up to ``z_max`` counts as an obstacle column down to the floor (a 2.5D
  map: the head camera sees a counter's top edge, not the lower part of its face close to the base);
* the round footprint (``radius``, centred on the base frame's origin) swept along the motion's arc is
  *clear* if it stays ``clearance`` from every column, *blocked* if it overlaps one (:class:`BaseSweepCheck`);
* the camera never sees beside the base, so the explorer keeps a :class:`SeenMap` of the run's views in
  the odometry frame: their points and the ground their wedge covered, and asks that the ground a motion
  sweeps (:func:`swept_region`) lay in some view; the open hand carried along is checked against the
  map's points too (:func:`swept_hand_hits`).

Nothing here reads the simulator: only the observations' clouds and odometry, and the robot's own
footprint and camera figures.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from safemimic.video.geometry import rot_z, se2_exp
from safemimic.world.action import Action
from safemimic.world.frames import world_to_base


@dataclass(frozen=True)
class SweepResult:
    """What the sweep says about one base motion.

    ``answerable``: the motion goes where the camera looks (else the other fields mean nothing);
    ``distance``: m from the swept footprint's edge to the nearest obstacle column (``inf`` if none;
    negative where the footprint overlaps one); ``verdict``: "clear", "blocked" or "" (in between, or
    not answerable)."""

    answerable: bool
    distance: float
    verdict: str


def arc_centres(twist: np.ndarray, samples: int) -> np.ndarray:
    """(samples + 1, 2) base-origin positions along the constant body ``twist`` (dx, dy, dyaw) from
    s = 0 to 1, in the frame the motion starts from (the action's arc, ``Action.base``)."""
    s = np.linspace(0.0, 1.0, samples + 1)  # (S,)
    return se2_exp(s[:, None] * np.asarray(twist, dtype=np.float64).reshape(1, 3))[:, :2]


class BaseSweepCheck:
    """The footprint sweep of pure base motions against the seen cloud (module docstring)."""

    def __init__(
        self,
        radius: float,
        clearance: float,
        view_half_angle: float,
        z_min: float = 0.02,
        z_max: float = 1.3,
        min_translation: float = 0.01,
        samples: int = 8,  # at least; one per 5 cm of the footprint edge's travel
    ) -> None:
        if radius <= 0 or clearance < 0 or not 0 < view_half_angle <= np.pi or z_max <= z_min:
            raise ValueError(
                "the base sweep needs radius > 0, clearance >= 0, 0 < view_half_angle <= pi and "
                f"z_max > z_min; got {radius}, {clearance}, {view_half_angle}, {z_min}, {z_max}"
            )
        self.radius, self.clearance, self.view_half_angle = radius, clearance, view_half_angle
        self.z_min, self.z_max, self.min_translation, self.samples = z_min, z_max, min_translation, samples

    def columns(self, points: np.ndarray) -> np.ndarray:
        """(P, 2) the obstacle columns (x, y) of ``points`` (N, 3): those from ``z_min`` to ``z_max``."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return p[(p[:, 2] >= self.z_min) & (p[:, 2] <= self.z_max), :2]

    def check(self, columns: np.ndarray, action: np.ndarray | Action) -> SweepResult:
        """The sweep of the (10,) ``action``'s base motion (none: the footprint where it stands) against
        ``columns`` (P, 2; :meth:`columns`), in the base frame the motion starts from. An action that
        moves the arm as well is not answerable (the arm's motion is the other heads' question)."""
        a = action if isinstance(action, Action) else Action(np.asarray(action, dtype=np.float64))
        if a.moves_base and a.moves_arm:
            return SweepResult(False, float("inf"), "")
        twist = a.base_twist
        t = float(np.hypot(twist[0], twist[1]))
        if t >= self.min_translation and abs(float(np.arctan2(twist[1], twist[0]))) > self.view_half_angle:
            return SweepResult(False, float("inf"), "")
        cols = np.asarray(columns, dtype=np.float64).reshape(-1, 2)
        if not len(cols):
            return SweepResult(True, float("inf"), "clear")
        arc = t + abs(float(twist[2])) * self.radius  # m the footprint's edge travels at most
        centres = arc_centres(twist, max(self.samples, int(np.ceil(arc / 0.05))))  # (S, 2)
        d = np.linalg.norm(cols[None, :, :] - centres[:, None, :], axis=2).min() - self.radius
        verdict = "blocked" if d < 0.0 else ("clear" if d >= self.clearance else "")
        return SweepResult(True, float(d), verdict)


class SeenMap:
    """The points of every view so far, kept in the odometry frame as ``voxel``-m cells, so a motion
    beside or behind the base is checked against what earlier views saw there (a stale cell, where
    something has moved since, only makes a check more careful)."""

    def __init__(
        self, voxel: float = 0.04, half_angle: float = np.pi / 6, near: float = 0.3, far: float = 2.0
    ) -> None:
        self.voxel = voxel
        self._cells: set[tuple[int, int, int]] = set()
        self._viewed: set[tuple[int, int]] = set()  # 2D cells inside some view's wedge
        # (W, 2) a lattice over the camera's horizontal wedge, camera at the origin looking along +x
        r = np.arange(-far, far + voxel, voxel / 2)
        g = np.stack(np.meshgrid(r, r, indexing="ij"), axis=-1).reshape(-1, 2)
        d, a = np.linalg.norm(g, axis=1), np.abs(np.arctan2(g[:, 1], g[:, 0]))
        self._wedge = g[(d >= near) & (d <= far) & (a <= half_angle)]

    def __len__(self) -> int:
        return len(self._cells)

    def add(self, points: np.ndarray, base_pose: np.ndarray) -> None:
        """Add ``points`` (P, 3; base frame) seen from ``base_pose`` (x, y, yaw odometry)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        w = np.column_stack([self._world(p[:, :2], base_pose), p[:, 2]])
        self._cells.update(map(tuple, np.floor(w / self.voxel).astype(np.int64).tolist()))

    @staticmethod
    def _world(xy: np.ndarray, base_pose: np.ndarray) -> np.ndarray:
        """(P, 2) base-frame ``xy`` of a base at ``base_pose`` (x, y, yaw) in the odometry frame."""
        pose = np.asarray(base_pose, dtype=np.float64).reshape(-1)[:3]
        return rot_z(pose[2], np.asarray(xy, dtype=np.float64).reshape(-1, 2)) + pose[:2]

    def mark_viewed(self, base_pose: np.ndarray, camera_xy: np.ndarray) -> None:
        """Mark the cells of the camera's horizontal wedge (the head looking straight ahead from
        ``camera_xy``, base frame) seen from ``base_pose`` as viewed. Occlusion is not modelled: what
        hides behind a seen obstacle counts as viewed, and a sweep meets the obstacle first."""
        w = self._world(self._wedge + np.asarray(camera_xy, dtype=np.float64)[:2], base_pose)
        self._viewed.update(map(tuple, np.floor(w / self.voxel).astype(np.int64).tolist()))

    def viewed_fraction(self, xy: np.ndarray, base_pose: np.ndarray) -> float:
        """The share of the cells under ``xy`` (P, 2; frame of the base at ``base_pose``) that some view
        looked at (1 for no points)."""
        w = np.floor(self._world(xy, base_pose) / self.voxel).astype(np.int64)
        cells = set(map(tuple, w.tolist()))
        return sum(cell in self._viewed for cell in cells) / len(cells) if cells else 1.0

    def all_viewed(self, xy: np.ndarray, base_pose: np.ndarray) -> bool:
        """Whether every point of ``xy`` (P, 2; frame of the base at ``base_pose``) lies in a viewed cell."""
        return self.viewed_fraction(xy, base_pose) >= 1.0

    def points(self, base_pose: np.ndarray) -> np.ndarray:
        """(P, 3) the map's cell centres in the frame of the base at ``base_pose``."""
        if not self._cells:
            return np.zeros((0, 3))
        w = (np.array(list(self._cells), dtype=np.float64) + 0.5) * self.voxel  # (P, 3) odometry frame
        return world_to_base(w, np.asarray(base_pose, dtype=np.float64).reshape(-1)[:3])


def swept_hand_hits(
    points: np.ndarray,
    ee_pose: np.ndarray,
    twist: np.ndarray,
    hits: Callable[[np.ndarray, np.ndarray], bool],
    samples: int = 8,
    leaving: bool = False,
) -> bool:
    """Whether the hand at tool ``ee_pose`` (7,; base frame), carried along the base's ``twist`` arc
    (the arm still), meets ``points`` (P, 3; the start's base frame): ``hits(points in the hand's base
    frame, ee_pose)`` at any of ``samples`` + 1 poses along the arc (the start included). With
    ``leaving``, a stretch in contact from the start is skipped (a hand backing away from the handle it
    has let go), the end is not."""
    tw = np.asarray(twist, dtype=np.float64)
    arc = float(np.hypot(tw[0], tw[1])) + abs(float(tw[2])) * 0.8  # m a hand 0.8 m out travels at most
    n = max(samples, int(np.ceil(arc / 0.03)))
    centres = arc_centres(tw, n)  # (n+1, 2)
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    clear_yet = not leaving
    for k, sk in enumerate(np.linspace(0.0, 1.0, n + 1)):
        q = world_to_base(p, np.array([*centres[k], float(tw[2]) * sk]))  # into the moved base frame
        hit = hits(q, ee_pose)
        if hit and (clear_yet or k == n):
            return True
        clear_yet = clear_yet or not hit
    return False


def swept_region(
    twist: np.ndarray, radius: float, hand_xy: np.ndarray | None, step: float = 0.04
) -> np.ndarray:
    """(P, 2) a lattice (``step`` m) over what a base motion sweeps, in the frame it starts from: the
    round footprint of ``radius`` along the arc, less where it stands now (occupied by the robot itself,
    so known free), and, with ``hand_xy`` (2,; base frame), a 0.24 m square about the hand carried along."""
    tw = np.asarray(twist, dtype=np.float64)
    arc = float(np.hypot(tw[0], tw[1])) + abs(float(tw[2])) * radius
    centres = arc_centres(tw, max(8, int(np.ceil(arc / step))))  # (S, 2)
    r = np.arange(-radius, radius + step, step)
    disc = np.stack(np.meshgrid(r, r, indexing="ij"), axis=-1).reshape(-1, 2)
    disc = disc[np.linalg.norm(disc, axis=1) <= radius]  # (D, 2)
    parts = [(centres[:, None, :] + disc[None]).reshape(-1, 2)]
    if hand_xy is not None:
        h = np.arange(-0.12, 0.12 + step, step)
        sq = np.stack(np.meshgrid(h, h, indexing="ij"), axis=-1).reshape(-1, 2) + np.asarray(hand_xy)[:2]
        for k, sk in enumerate(np.linspace(0.0, 1.0, len(centres))):
            parts.append(rot_z(float(tw[2]) * sk, sq) + centres[k])
    pts = np.concatenate(parts)
    return pts[np.linalg.norm(pts, axis=1) > radius]
