"""Grasp candidates from the target object's point cloud, clustered into modes with K-medoids.

GPD-style sampling (ten Pas et al.): approach directions over the upper hemisphere facing away from the
robot, several closing axes about each; a candidate is kept if the object's extent along the closing axis
fits the opening, and if no scene point lies in the volume the open fingers and palm sweep from the
pre-grasp pose to the grasp (a collision check against the cloud). Candidates are clustered into
``k`` modes with K-medoids (``kmedoids.fasterpam``) on a pose distance, and the modes are ordered by
closeness of their approach direction to the human's.

Tool frame (see ``world/robot/tiago.py``): z = approach, y = the axis the fingers close along.
"""

from __future__ import annotations

from dataclasses import dataclass

import kmedoids
import mujoco
import numpy as np

from safemimic.world.observation import Observation


@dataclass(frozen=True)
class GraspCandidate:
    """``pose`` (7,): tool pose at the grasp in the base frame (xyz, quaternion wxyz)."""

    pose: np.ndarray
    score: float

    @property
    def rotation(self) -> np.ndarray:
        m = np.zeros(9)
        mujoco.mju_quat2Mat(m, np.asarray(self.pose[3:], dtype=np.float64))
        return m.reshape(3, 3)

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
    pregrasp_distance: float = 0.12  # m (swept volume checked from here)
    min_approach_z: float = -1.0  # approach z component >= this (-1: straight down allowed)
    max_approach_z: float = 0.35  # no approaches from below
    seed: int = 0


def quat_from_axes(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.stack([x, y, z], axis=1).reshape(-1))
    return q


class GraspModeSampler:
    def __init__(self, config: GraspSamplerConfig | None = None) -> None:
        self.config = config or GraspSamplerConfig()

    def candidates(self, obs: Observation, target_body: int, target_geom: int = -1) -> list[GraspCandidate]:
        """All collision-free candidates for the object ``target_body`` seen in ``obs`` (only its part
        ``target_geom``, e.g. a handle, when given and the observation labels geoms)."""
        c = self.config
        if target_geom >= 0 and obs.raw_points is not None and obs.raw_geoms is not None:
            pts = obs.raw_points.astype(np.float64)
            seg = np.where(obs.raw_geoms == target_geom, target_body, -1)
        elif obs.raw_points is not None and obs.raw_segmentation is not None:
            pts, seg = obs.raw_points.astype(np.float64), obs.raw_segmentation
        elif obs.segmentation is not None:
            n_valid = max(obs.points_valid, 0)
            pts, seg = obs.points[:n_valid].astype(np.float64), obs.segmentation[:n_valid]
        else:
            raise ValueError("grasp sampling needs an object mask: this observation has no segmentation")
        obj = pts[seg == target_body]
        if obj.shape[0] < 3:
            return []
        scene = pts[seg != target_body]
        rng = np.random.default_rng(c.seed)
        dirs = rng.normal(size=(c.num_approaches * 4, 3))
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        dirs = dirs[
            (dirs[:, 0] >= -0.2) & (dirs[:, 2] <= c.max_approach_z) & (dirs[:, 2] >= c.min_approach_z)
        ]
        canonical = np.array([[1.0, 0, 0], [0, 0, -1.0], [0.7071, 0.7071, 0], [0.7071, -0.7071, 0]])
        dirs = np.concatenate([canonical, dirs[: c.num_approaches]])
        out: list[GraspCandidate] = []
        for a in dirs:
            ref = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
            u = np.cross(a, ref)
            u /= np.linalg.norm(u)
            v = np.cross(a, u)
            for k in range(c.num_rolls):
                ang = np.pi * k / c.num_rolls
                y = np.cos(ang) * u + np.sin(ang) * v  # closing axis
                x = np.cross(y, a)
                cand = self._candidate(obj, scene, x, y, a)
                if cand is not None:
                    out.append(cand)
        return out

    def _candidate(
        self, obj: np.ndarray, scene: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray
    ) -> GraspCandidate | None:
        c = self.config
        py, pz, px = obj @ y, obj @ z, obj @ x
        width = py.max() - py.min()
        if width > c.max_width:
            return None
        depth_extent = pz.max() - pz.min()
        along_z = pz.min() + min(c.pad_half_length + 0.005, depth_extent / 2)
        centre = x * (px.max() + px.min()) / 2 + y * (py.max() + py.min()) / 2 + z * along_z
        rel = scene - centre  # (S, 3) in the candidate's frame:
        sx, sy, sz = rel @ x, rel @ y, rel @ z
        open_half = c.max_width / 2 + 0.005
        fingers = (
            (np.abs(sx) < 0.02)
            & (np.abs(sy) > open_half - 0.005)
            & (np.abs(sy) < open_half + c.finger_clearance)
            & (sz > -c.pregrasp_distance - c.finger_length)
            & (sz < c.pad_half_length + 0.01)
        )
        between = (np.abs(sx) < 0.02) & (np.abs(sy) <= open_half) & (sz < c.pad_half_length + 0.01)
        between &= sz > -c.pregrasp_distance - 0.02
        palm = (np.abs(sx) < c.palm_half[0]) & (np.abs(sy) < c.palm_half[1])
        palm &= (sz > -c.pregrasp_distance - 0.19) & (sz < -0.125)
        if (fingers | between | palm).any():
            return None
        # quality: object points close to both jaw planes (antipodal support), and a centred, deep grasp
        lo, hi = py.min(), py.max()
        support = min(np.sum(py < lo + 0.01), np.sum(py > hi - 0.01)) / max(len(obj), 1)
        score = float(support + 0.2 * (1.0 - width / c.max_width))
        return GraspCandidate(pose=np.concatenate([centre, quat_from_axes(x, y, z)]), score=score)

    def modes(
        self,
        obs: Observation,
        target_body: int,
        human_approach: np.ndarray | None = None,
        k: int = 3,
        target_geom: int = -1,
    ) -> list[GraspCandidate]:
        """Up to ``k`` grasp modes (K-medoids medoids), the closest to ``human_approach`` (3,) first."""
        cands = self.candidates(obs, target_body, target_geom)
        h: np.ndarray | None = None
        if human_approach is not None and np.linalg.norm(human_approach) > 1e-9:
            h = np.asarray(human_approach, dtype=np.float64) / np.linalg.norm(human_approach)
        if len(cands) <= k:
            modes = cands
        else:
            dist = pose_distance_matrix(cands)
            res = kmedoids.fasterpam(dist, k, random_state=self.config.seed, n_cpu=1)
            labels = np.asarray(res.labels)
            modes = [cands[int(i)] for i in res.medoids]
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


def pose_distance_matrix(cands: list[GraspCandidate]) -> np.ndarray:
    """(C, C) distance: position / 5 cm + approach angle / 45 deg + closing-axis misalignment."""
    p = np.stack([g.pose[:3] for g in cands])
    a = np.stack([g.approach for g in cands])
    y = np.stack([g.closing for g in cands])
    dp = np.linalg.norm(p[:, None] - p[None], axis=-1) / 0.05
    da = np.arccos(np.clip(a @ a.T, -1.0, 1.0)) / (np.pi / 4)
    dy = 1.0 - np.abs(y @ y.T)
    return dp + da + dy
