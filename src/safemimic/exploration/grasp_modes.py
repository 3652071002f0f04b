"""Grasp candidates from the target object's point cloud, clustered into modes with K-medoids.

GPD-style sampling (ten Pas et al.): approach directions over the upper hemisphere facing away from the
robot, several closing axes about each, centred on seed points of the object's surface. A candidate is
local: it grips the part of the object between its pads (a pot's rim, a box's sides, a handle bar), which
must fit the opening; the surface where each pad touches must face along the closing axis (antipodal,
normals from the cloud); and no point may lie in the volume the open fingers and palm sweep from the
pre-grasp pose to the grasp (a collision check against the cloud, the object's own points included).
Candidates are clustered into ``k`` modes with K-medoids (``kmedoids.fasterpam``) on a pose distance, and
the modes are ordered by closeness of their approach direction to the human's.

Tool frame (see ``world/robot/tiago.py``): z = approach, y = the axis the fingers close along.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import kmedoids
import mujoco
import numpy as np

from safemimic.world.frames import quat_to_matrix
from safemimic.world.observation import Observation


@dataclass(frozen=True)
class GraspCandidate:
    """``pose`` (7,): tool pose at the grasp in the base frame (xyz, quaternion wxyz)."""

    pose: np.ndarray
    score: float

    @property
    def rotation(self) -> np.ndarray:
        return quat_to_matrix(self.pose[3:])

    @property
    def approach(self) -> np.ndarray:
        return self.rotation[:, 2]

    @property
    def closing(self) -> np.ndarray:
        return self.rotation[:, 1]

    def pregrasp(self, distance: float) -> np.ndarray:
        """(7,) the pose ``distance`` m back along the approach."""
        p = self.pose.copy()
        p[:3] = p[:3] - distance * self.approach
        return p


@dataclass(frozen=True)
class GraspSamplerConfig:
    num_approaches: int = 64
    num_rolls: int = 4  # closing axes per approach
    max_width: float = 0.08  # m: the fingers open to 0.09 m
    pad_half_length: float = 0.025  # m along the approach
    finger_length: float = 0.17  # m from the finger root to its tip
    finger_clearance: float = 0.012  # m of finger thickness outside the opening
    palm_half: tuple[float, float] = (0.035, 0.065)  # x, y half sizes of the palm, m
    pad_half_width: float = 0.02  # m across the pads (x)
    pregrasp_distance: float = 0.22  # m (swept volume checked from here; the explorer passes its transit)
    num_seeds: int = 12  # surface points a local grasp is centred on
    max_object_points: int = 3000  # object points kept (random subset above this) for the geometry
    antipodal_angle: float = 0.52  # rad (30 deg): a pad's contact normal within this of the closing axis
    min_antipodal: float = 0.5  # fraction of the points at a pad that must face it (one pad at least)
    # A handle (a part, ``target_geom``) whose seen surface in the window ends within this depth along
    # the approach (a 2.4 cm bar) lies wholly between the pads: closing centres it, whatever the normals
    # say (at ~7 mm per ray a bar's cross-section holds too few points for its normals; the facing ones
    # lie within 1.6 mm of its extreme). load_oven's bar had no candidate without it. Not for whole
    # objects: on boxing's package and shelving's item it added modes that lost seed 102 of both. Not in
    # GPD, whose clouds are dense enough for normals on a bar.
    enclosed_depth: float = 0.025  # m; 0 turns it off
    scene_margin: float = 0.45  # m around the object's box: farther scene points cannot meet a sweep
    # A depth camera sees surfaces, not solids: a table's top is seen but its edge and thickness are not,
    # and a palm passing just below a seen edge hits it. Each seen non-target point stands for this much
    # solid behind it along its view ray (not in GPD, whose clouds come from several views).
    surface_thickness: float = 0.04  # m; 0 turns it off (also off when the observation has no viewpoint)
    thickness_step: float = 0.01  # m between the points added behind a seen one
    scene_voxel: float = 0.01  # m: other points are thinned to one per voxel before thickening (speed)
    hand_clearance: float = 0.015  # m added around the palm and fingers when checking the scene (not in
    # GPD, whose hand model is exact: the dense grid's rays are ~1 cm apart at 1.3 m, so a seen edge can be
    # 1 cm short of the real one)
    min_approach_z: float = -1.0  # approach z component >= this (-1: straight down allowed)
    max_approach_z: float = 0.35  # no approaches from below
    # A mode is represented by its best-scoring member among this fraction of its members nearest the
    # medoid (1.0: the whole cluster, the default). Not in the paper (it executes cluster centres). The
    # whole cluster can let a mode's representative sit at its border, next to another mode's (shelving
    # seed 102: the frontal side grasps' cluster was represented by a grasp from the left, 56 deg from
    # its medoid). Measured with 0.5 on 100 development trials: 28 instead of 27 successes (boxing 100-129
    # 23 instead of 21 / 30; store_in_drawer seed 108 lost its item grasp) but 387 instead of 404 stages,
    # 7.0 % instead of 6.9 % unsafe; shelving got its frontal modes and still placed nothing (the torso
    # at its top), so the default stays (docs/exploration.md).
    mode_core: float = 1.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not 0.0 < self.mode_core <= 1.0:
            raise ValueError(f"mode_core is a fraction of a cluster's members, in (0, 1]: {self.mode_core}")


def quat_from_axes(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.stack([x, y, z], axis=1).reshape(-1))
    return q


class GraspModeSampler:
    def __init__(self, config: GraspSamplerConfig | None = None) -> None:
        self.config = config or GraspSamplerConfig()

    def candidates(self, obs: Observation, target_body: int, target_geom: int = -1) -> list[GraspCandidate]:
        """All collision-free candidates for the object ``target_body`` seen in ``obs`` (only its part
        ``target_geom``, e.g. a handle, when given and the observation labels geoms).

        Local, as in GPD: a candidate grips the part of the object between its pads around a seed point
        on the object's surface (the rim of a pot, a box's side, a handle bar), not the whole object, so
        objects wider than the opening still have grasps. Points in the base frame, (P, 3)."""
        c = self.config
        pts, seg = self._labelled_points(obs, target_body, target_geom)
        obj = pts[seg == target_body]
        if obj.shape[0] < 3:
            return []
        rng = np.random.default_rng(c.seed)
        if obj.shape[0] > c.max_object_points:
            obj = obj[rng.choice(obj.shape[0], c.max_object_points, replace=False)]
        lo, hi = obj.min(axis=0) - c.scene_margin, obj.max(axis=0) + c.scene_margin
        others = pts[seg != target_body]
        scene = others[np.all((others > lo) & (others < hi), axis=1)]  # only what a sweep can touch
        if obs.viewpoint is not None and c.surface_thickness > 0 and scene.shape[0] > 0:
            scene = thicken(
                voxel_thin(scene, c.scene_voxel), obs.viewpoint, c.surface_thickness, c.thickness_step
            )
        seeds = obj[rng.choice(obj.shape[0], min(c.num_seeds, obj.shape[0]), replace=False)]  # (S, 3)
        centroid = obj.mean(axis=0)
        normals = surface_normals(obj)  # (N, 3), sign-free
        enclosed = c.enclosed_depth if target_geom >= 0 else 0.0
        out: list[GraspCandidate] = []
        for rot in self._frames(rng):
            x, y, z = rot[:, 0], rot[:, 1], rot[:, 2]
            o = obj @ rot  # (N, 3): object points along the candidate's x (pad width), y (closing), z
            for p in seeds @ rot:
                cand = self._local_candidate(o - p, normals @ y, scene, p, rot, enclosed)
                if cand is None:
                    continue
                centre, width, support = cand
                off = abs(float((centre - centroid) @ x))  # off-centre along the pads' width
                score = support + 0.2 * (1.0 - width / c.max_width) + 0.2 * max(0.0, 1.0 - off / 0.05)
                out.append(
                    GraspCandidate(pose=np.concatenate([centre, quat_from_axes(x, y, z)]), score=score)
                )
        return out

    @staticmethod
    def _labelled_points(
        obs: Observation, target_body: int, target_geom: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """(P, 3) points in the base frame and (P,) body labels (the target part relabelled as the body)."""
        if target_geom >= 0 and obs.raw_points is not None and obs.raw_geoms is not None:
            return obs.raw_points.astype(np.float64), np.where(obs.raw_geoms == target_geom, target_body, -1)
        if obs.raw_points is not None and obs.raw_segmentation is not None:
            return obs.raw_points.astype(np.float64), obs.raw_segmentation
        if obs.segmentation is not None:
            n_valid = max(obs.points_valid, 0)
            return obs.points[:n_valid].astype(np.float64), obs.segmentation[:n_valid]
        raise ValueError("grasp sampling needs an object mask: this observation has no segmentation")

    def _frames(self, rng: np.random.Generator) -> list[np.ndarray]:
        """Candidate orientations (3, 3), columns x, y (closing), z (approach): approaches facing away
        from the robot (four canonical ones first), ``num_rolls`` closing axes about each."""
        c = self.config
        dirs = rng.normal(size=(c.num_approaches * 4, 3))
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        dirs = dirs[
            (dirs[:, 0] >= -0.2) & (dirs[:, 2] <= c.max_approach_z) & (dirs[:, 2] >= c.min_approach_z)
        ]
        canonical = np.array([[1.0, 0, 0], [0, 0, -1.0], [0.7071, 0.7071, 0], [0.7071, -0.7071, 0]])
        frames = []
        for a in np.concatenate([canonical, dirs[: c.num_approaches]]):
            ref = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
            u = np.cross(a, ref)
            u /= np.linalg.norm(u)
            v = np.cross(a, u)
            for k in range(c.num_rolls):
                ang = np.pi * k / c.num_rolls
                y = np.cos(ang) * u + np.sin(ang) * v
                frames.append(np.stack([np.cross(y, a), y, a], axis=1))
        return frames

    def _local_candidate(
        self,
        rel: np.ndarray,
        n_close: np.ndarray,
        scene: np.ndarray,
        p: np.ndarray,
        rot: np.ndarray,
        enclosed_depth: float = 0.0,
    ) -> tuple[np.ndarray, float, float] | None:
        """The grasp around seed ``p`` (3,) (candidate-frame coordinates) or None.

        ``rel`` (N, 3): object points minus ``p`` in the candidate frame; ``scene`` (S, 3): base-frame
        points of everything else; ``n_close`` (N,): surface normals dotted with the closing axis;
        ``enclosed_depth`` > 0: a part that shallow passes the antipodal test (see the config).
        Returns (grasp centre (3,) in the base frame, width m, antipodal support in [0, 1])."""
        c = self.config
        open_half = c.max_width / 2 + 0.005
        win = (np.abs(rel[:, 0]) < c.pad_half_width) & (np.abs(rel[:, 1]) < open_half)
        if np.count_nonzero(win) < 3:
            return None
        wz = rel[win, 2]
        top = wz.min()  # the first surface the fingertips meet along the approach
        cz = top + min(c.pad_half_length + 0.005, (wz.max() - top) / 2)
        local = win & (np.abs(rel[:, 2] - cz) <= c.pad_half_length)
        fit = _fit_between_pads(rel[local, 1], c.max_width)
        if fit is None:
            return None
        cx = float(rel[local, 0].mean())
        cy, width = fit
        # Re-centre: the window around the seed can cut the object off at one side; all object points
        # within the fingers' reach of the centre must fit between the pads (else a pad lands on them).
        reach = open_half + c.finger_clearance + c.hand_clearance
        local = (
            (np.abs(rel[:, 0] - cx) < c.pad_half_width)
            & (np.abs(rel[:, 1] - cy) < reach)
            & (np.abs(rel[:, 2] - cz) <= c.pad_half_length)
        )
        ly = rel[local, 1]
        fit = _fit_between_pads(ly, c.max_width)
        if fit is None:
            return None
        cy, width = fit
        # Antipodal (GPD's test): where a pad touches, the surface faces along the closing axis. One
        # camera rarely sees both contact faces (a box's back face is hidden), so one facing side is
        # required; an edge pinched diagonally has faces at 45 degrees on both sides and slips out.
        lo, hi = ly.min(), ly.max()
        facing = np.abs(n_close[local]) > np.cos(c.antipodal_angle)
        fracs = [float(np.mean(facing[side])) for side in (ly < lo + 0.01, ly > hi - 0.01)]
        support = max(fracs)
        if float(wz.max() - top) <= enclosed_depth:
            support = max(support, c.min_antipodal)
        if support < c.min_antipodal:
            return None
        offset = np.array([cx, cy, cz])
        centre = rot @ (p + offset)  # base frame
        # the sweep (the costly test, last): (., 3) points in the candidate frame around the grasp centre
        for q, is_scene in ((rel - offset, False), ((scene - centre) @ rot, True)):
            if q.shape[0] == 0:
                continue
            sx, sy, sz = q[:, 0], q[:, 1], q[:, 2]
            m = c.hand_clearance if is_scene else 0.0
            fingers = (
                (np.abs(sx) < c.pad_half_width + m)
                & (np.abs(sy) > open_half - 0.005 - m)
                & (np.abs(sy) < open_half + c.finger_clearance + m)
                & (sz > -c.pregrasp_distance - c.finger_length)
                & (sz < c.pad_half_length + 0.01)  # no clearance at the tips: a handle's gap is 3 cm
            )
            palm = (np.abs(sx) < c.palm_half[0] + m) & (np.abs(sy) < c.palm_half[1] + m)
            palm &= (sz > -c.pregrasp_distance - 0.19) & (sz < -0.125 + m)
            hit = fingers | palm
            if is_scene:  # other things between the fingers along the sweep; the object itself may be there
                between = (np.abs(sx) < c.pad_half_width) & (np.abs(sy) <= open_half)
                hit |= between & (sz < c.pad_half_length + 0.01) & (sz > -c.pregrasp_distance - 0.02)
            if hit.any():
                return None
        return centre, width, support

    def modes(
        self,
        obs: Observation,
        target_body: int,
        human_approach: np.ndarray | None = None,
        k: int = 3,
        target_geom: int = -1,
        keep: Callable[[GraspCandidate], bool] | None = None,
    ) -> list[GraspCandidate]:
        """Up to ``k`` grasp modes (K-medoids medoids), the closest to ``human_approach`` (3,) first.
        ``keep``: only the candidates it accepts are clustered (the robot's reachability), unless it
        accepts none."""
        cands = one_per_frame(self.candidates(obs, target_body, target_geom))
        if keep is not None:
            kept = [c for c in cands if keep(c)]
            cands = kept or cands
        h: np.ndarray | None = None
        if human_approach is not None and np.linalg.norm(human_approach) > 1e-9:
            h = np.asarray(human_approach, dtype=np.float64) / np.linalg.norm(human_approach)
        if len(cands) <= k:
            modes = cands
        else:
            dist = pose_distance_matrix(cands)
            res = kmedoids.fasterpam(dist, k, random_state=self.config.seed, n_cpu=1)
            labels = np.asarray(res.labels)
            # Each mode is represented by the best-scoring member of its core (the medoid is merely
            # central: on a long handle it can be a poor grasp while its cluster holds good ones).
            modes = []
            for j, med in enumerate(res.medoids):
                members = np.flatnonzero(labels == j)
                if members.size:  # the core: the members nearest the medoid
                    core = members[np.argsort(dist[med, members], kind="stable")]
                    core = core[: max(1, int(np.ceil(self.config.mode_core * core.size)))]
                    rep = max(core, key=lambda i: cands[int(i)].score)
                else:
                    rep = med
                modes.append(cands[int(rep)])
            if h is not None:
                # The human's mode is represented by its candidate closest to the human grasp, not by the
                # cluster's medoid: the paper executes "the grasp closest to the human's" first.
                best = int(np.argmax([float(c.approach @ h) for c in cands]))
                modes[int(labels[best])] = cands[best]
        if h is not None:
            modes.sort(key=lambda g: -float(g.approach @ h))
        else:
            modes.sort(key=lambda g: -g.score)
        return modes


def surface_normals(points: np.ndarray, k: int = 12) -> np.ndarray:
    """(N, 3) unit normals of a surface cloud (N, 3): the least-variance axis of each point's ``k``
    nearest neighbours (sign arbitrary)."""
    from scipy.spatial import cKDTree  # noqa: PLC0415

    k = min(k, points.shape[0])
    _, idx = cKDTree(points).query(points, k=k)
    nb = points[idx] - points[idx].mean(axis=1, keepdims=True)  # (N, k, 3)
    cov = np.einsum("nki,nkj->nij", nb, nb)  # (N, 3, 3)
    _, vec = np.linalg.eigh(cov)  # ascending eigenvalues
    return vec[:, :, 0]


def _fit_between_pads(ly: np.ndarray, max_width: float) -> tuple[float, float] | None:
    """(centre, width) along the closing axis of the points ``ly`` (L,) between the pads, or None if
    fewer than 3 or wider than ``max_width``."""
    if ly.shape[0] < 3:
        return None
    width = float(ly.max() - ly.min())
    if width > max_width:
        return None
    return float((ly.max() + ly.min()) / 2), width


def hand_hits(points: np.ndarray, pose: np.ndarray, c: GraspSamplerConfig, margin: float) -> bool:
    """Whether any of ``points`` (P, 3, base frame) lies in the open hand at tool ``pose`` (7,): the two
    fingers, the palm and the wrist (the sampler's hand geometry, grown by ``margin`` m)."""
    q = (points - pose[:3]) @ quat_to_matrix(pose[3:])  # (P, 3) in the tool frame
    ax, ay, z = np.abs(q[:, 0]), np.abs(q[:, 1]), q[:, 2]
    open_half = c.max_width / 2 + 0.005
    fingers = (ax < c.pad_half_width + margin) & (ay > open_half - 0.005 - margin)
    fingers &= (ay < open_half + c.finger_clearance + margin) & (z > -c.finger_length + c.pad_half_length)
    fingers &= z < c.pad_half_length + 0.01  # no margin at the tips (see _local_candidate)
    palm = (ax < c.palm_half[0] + margin) & (ay < c.palm_half[1] + margin) & (z > -0.19 - margin)
    palm &= z < -0.125 + margin
    wrist = (ax < 0.04 + margin) & (ay < 0.04 + margin) & (z > -0.25) & (z <= -0.19 - margin)
    return bool(np.any(fingers | palm | wrist))


def one_per_frame(cands: list[GraspCandidate]) -> list[GraspCandidate]:
    """The best-scoring candidate of each hand orientation (approach and closing axis), in first-seen
    order: a small object passes the tests at many seed points of one orientation, and without this the
    clustering would weigh orientations by how many seeds pass, not by how the hand comes in (a top-down
    grasp of a small box was swallowed by the side grasps' clusters)."""
    best: dict[tuple[float, ...], GraspCandidate] = {}
    for g in cands:
        key = tuple(np.round(np.concatenate([g.approach, g.closing]), 3).tolist())
        if key not in best or g.score > best[key].score:
            best[key] = g
    return list(best.values())


def voxel_thin(points: np.ndarray, voxel: float) -> np.ndarray:
    """(M, 3) one point (the first) per ``voxel``-sized cube of ``points`` (N, 3)."""
    keys = np.floor(points / voxel).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return points[np.sort(first)]


def thicken(points: np.ndarray, viewpoint: np.ndarray, thickness: float, step: float) -> np.ndarray:
    """(N * (1 + k), 3): ``points`` (N, 3) seen from ``viewpoint`` (3,) plus copies every ``step`` m up to
    ``thickness`` m behind each along its view ray (k = round(thickness / step)), all in one frame."""
    ray = points - viewpoint
    ray /= np.maximum(np.linalg.norm(ray, axis=1, keepdims=True), 1e-9)
    k = int(round(thickness / step))
    offsets = step * np.arange(k + 1)  # (k + 1,)
    return (points[None] + offsets[:, None, None] * ray[None]).reshape(-1, 3)


def pose_distance_matrix(cands: list[GraspCandidate]) -> np.ndarray:
    """(C, C) distance: position / 15 cm + approach angle / 45 deg + closing-axis misalignment + the
    approach's difference in elevation (z component) / 0.5.

    Modes are meant to differ in how the hand comes in (top-down, from the side, ...), so the approach
    dominates; positions along one small object or handle count less."""
    p = np.stack([g.pose[:3] for g in cands])
    a = np.stack([g.approach for g in cands])
    y = np.stack([g.closing for g in cands])
    dp = np.linalg.norm(p[:, None] - p[None], axis=-1) / 0.15
    da = np.arccos(np.clip(a @ a.T, -1.0, 1.0)) / (np.pi / 4)
    dy = 1.0 - np.abs(y @ y.T)
    dz = np.abs(a[:, 2][:, None] - a[:, 2][None]) / 0.5  # from above vs from the side counts double
    return dp + da + dy + dz
