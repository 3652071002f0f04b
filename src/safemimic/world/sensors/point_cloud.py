"""Head RGB-D camera (Orbbec Astra S) as a point cloud in the robot base frame, without OpenGL.

Depth comes from ``mujoco.mj_multiRay`` cast from the ``head_camera`` through a pixel grid (a subsampled
640x480 image) with the Astra's field of view. Robot geoms (group 2) are skipped; depth outside the
sensor range is dropped; optional Gaussian depth noise grows with depth squared like a structured-light
sensor. Points are cropped to a workspace box and downsampled to a fixed count by farthest-point
sampling (``fpsample``, a compiled FPS; numpy FPS would cost ~20x more).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import fpsample
import mujoco
import numpy as np

from safemimic.world.frames import world_to_base
from safemimic.world.robot.figures import load_figures
from safemimic.world.robot.tiago import ROBOT_GROUP


@dataclass(frozen=True)
class PointCloudConfig:
    width: int = 64  # rays per row; the Astra's 640x480 image subsampled 10x (speed: ~1.3 ms for 3072 rays)
    height: int = 48
    dense_factor: int = 2  # the dense grid has this many times the rays per row and per column
    num_points: int = 1024  # N after farthest-point sampling
    depth_noise_std: float = 0.0  # m at 1 m depth; std = value * depth^2 (0: noise-free)
    min_depth: float | None = None  # None: the figures' 0.4 m
    max_depth: float | None = None  # None: the figures' 2.0 m


@dataclass(frozen=True)
class PointCloud:
    """``points`` (N, 3) float32 in the robot base frame; ``valid`` real points (rest are repeats).

    ``bodies`` (N,) int32: the simulator body each point lies on (-1 unknown). It stands in for an
    object detector/segmenter on the real robot; only perception code (object crops) may read it.
    """

    points: np.ndarray
    valid: int
    bodies: np.ndarray
    raw_points: np.ndarray | None = None  # (P, 3) every cropped ray hit before downsampling
    raw_bodies: np.ndarray | None = None  # (P,)
    raw_geoms: np.ndarray | None = None  # (P,) geom id per raw point (a part segmenter's output)
    viewpoint: np.ndarray | None = None  # (3,) camera position in the base frame when captured, m


@dataclass
class _RayGrid:
    """Unit ray directions (R, 3) in the camera frame (looking along -z) and their result buffers."""

    dirs: np.ndarray
    cos: np.ndarray  # (R,) depth = range * cos
    geomid: np.ndarray
    dist: np.ndarray

    @classmethod
    def make(cls, width: int, height: int, hfov: float, vfov: float) -> _RayGrid:
        u = np.tan(hfov / 2) * np.linspace(-1, 1, width)
        v = np.tan(vfov / 2) * np.linspace(1, -1, height)
        uu, vv = np.meshgrid(u, v)
        dirs = np.stack([uu, vv, -np.ones_like(uu)], axis=-1).reshape(-1, 3)
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        n = dirs.shape[0]
        return cls(dirs, -dirs[:, 2], np.zeros(n, dtype=np.int32), np.zeros(n, dtype=np.float64))


class DepthCamera:
    """Casts rays from the head camera; ``capture`` returns the cropped, FPS-downsampled cloud.

    ``capture(dense=True)`` casts a grid ``dense_factor`` times denser per axis (default 2: 4x the rays;
    the real camera's full resolution is 10x the default grid per axis) for grasp detection on small
    objects; the networks' cloud uses the default grid.
    """

    def __init__(self, model: mujoco.MjModel, config: PointCloudConfig | None = None) -> None:
        self.config = c = config or PointCloudConfig()
        if c.width < 1 or c.height < 1 or c.dense_factor < 1:
            raise ValueError(
                f"the ray grid needs width, height and dense_factor >= 1, got {c.width}, {c.height}, "
                f"{c.dense_factor}"
            )
        fig = load_figures()
        self.min_depth = c.min_depth if c.min_depth is not None else fig.camera_depth_range[0]
        self.max_depth = c.max_depth if c.max_depth is not None else fig.camera_depth_range[1]
        self.cam_id = model.camera("head_camera").id
        hfov, vfov = np.deg2rad(fig.camera_fov_deg[0]), np.deg2rad(fig.camera_fov_deg[1])
        self._grid = _RayGrid.make(c.width, c.height, hfov, vfov)
        self._dense = _RayGrid.make(c.dense_factor * c.width, c.dense_factor * c.height, hfov, vfov)
        self._cutoff = float(self.max_depth / self._grid.cos.min())
        self._geomgroup = np.ones(6, dtype=np.uint8)
        self._geomgroup[ROBOT_GROUP] = 0
        self._body_of_geom = model.geom_bodyid.astype(np.int32)
        self._base_x = model.joint("base_x").qposadr[0]
        self._base_y = model.joint("base_y").qposadr[0]
        self._base_yaw = model.joint("base_yaw").qposadr[0]

    def _cast(
        self, model: mujoco.MjModel, data: mujoco.MjData, grid: _RayGrid
    ) -> tuple[np.ndarray, np.ndarray]:
        """Cast all rays of ``grid`` (fills its buffers); camera position (3,) and world dirs (R, 3)."""
        pos = data.cam_xpos[self.cam_id].copy()
        dirs = grid.dirs @ data.cam_xmat[self.cam_id].reshape(3, 3).T
        mujoco.mj_multiRay(
            model,
            data,
            pos,
            dirs.reshape(-1),
            self._geomgroup,
            1,
            -1,
            grid.geomid,
            grid.dist,
            None,
            dirs.shape[0],
            self._cutoff,
        )
        return pos, dirs

    def capture(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        workspace: tuple[tuple[float, float, float], tuple[float, float, float]],
        rng: np.random.Generator | None = None,
        dense: bool = False,
    ) -> PointCloud:
        """Point cloud (N, 3) in the base frame, cropped to ``workspace`` (lo, hi) in the base frame."""
        c = self.config
        grid = self._dense if dense else self._grid
        pos, dirs = self._cast(model, data, grid)
        hit = grid.geomid >= 0
        depth = grid.dist * grid.cos  # (R,) distance along the optical axis
        if c.depth_noise_std > 0.0:
            if rng is None:
                raise ValueError("depth noise needs an rng: pass rng=np.random.default_rng(seed)")
            depth = depth + rng.normal(0.0, 1.0, depth.shape) * c.depth_noise_std * depth**2
        keep = hit & (depth >= self.min_depth) & (depth <= self.max_depth)
        body = np.where(hit, self._body_of_geom[np.maximum(grid.geomid, 0)], -1)[keep]
        geom = grid.geomid[keep].copy()
        rng_dist = depth[keep] / grid.cos[keep]
        world = pos + dirs[keep] * rng_dist[:, None]  # (P, 3)
        base_pose = (data.qpos[self._base_x], data.qpos[self._base_y], data.qpos[self._base_yaw])
        base = world_to_base(world, np.asarray(base_pose))
        lo, hi = np.asarray(workspace[0]), np.asarray(workspace[1])
        inside = np.all((base >= lo) & (base <= hi), axis=1)
        cloud = downsample(base[inside], c.num_points, rng, body[inside])
        return dataclasses.replace(
            cloud,
            raw_points=base[inside].astype(np.float32),
            raw_bodies=body[inside],
            raw_geoms=geom[inside],
            viewpoint=world_to_base(pos[None], np.asarray(base_pose))[0],
        )


def downsample(
    points: np.ndarray, n: int, rng: np.random.Generator | None = None, bodies: np.ndarray | None = None
) -> PointCloud:
    """Exactly ``n`` points: FPS when there are more, repeats of real points when fewer, zeros if none.

    ``points`` (P, 3); ``bodies`` (P,) optional body id per point, carried along (-1 if not given)."""
    p = points.shape[0]
    if bodies is None:
        bodies = np.full(p, -1, dtype=np.int32)
    if p == 0:
        return PointCloud(np.zeros((n, 3), dtype=np.float32), 0, np.full(n, -1, dtype=np.int32))
    if p > n:
        # start_idx fixed: fpsample otherwise picks a random start and clouds would not repeat.
        idx = np.asarray(
            fpsample.bucket_fps_kdline_sampling(
                np.ascontiguousarray(points, dtype=np.float32), n, h=5, start_idx=0
            )
        )
    else:
        rng = rng or np.random.default_rng(0)
        idx = np.concatenate([np.arange(p), rng.integers(0, p, n - p)])
    return PointCloud(points[idx].astype(np.float32), min(p, n), bodies[idx].astype(np.int32))
