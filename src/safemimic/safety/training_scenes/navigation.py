"""Base-navigation training scenes: random furniture (cabinets and tables) around the robot and a random
navigation goal, with at least one piece of furniture near the straight line to the goal.

World frame = the robot's base frame at reset (robot at the origin facing +x).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from safemimic.safety.training_scenes.common import (
    Range,
    TrainingScene,
    add_box,
    rect_distance,
    uniform,
    yaw_quat,
)
from safemimic.world.scenes.scene import SceneInfo

BASE_RADIUS = 0.27  # m, TIAGo's footprint (figures)


@dataclass(frozen=True)
class NavigationConfig:
    """Randomization ranges of the navigation family (ours; the paper gives none)."""

    num_furniture: tuple[int, int] = (3, 7)  # inclusive
    half_size: Range = (0.15, 0.5)  # m, footprint half extents
    height: Range = (0.4, 1.1)  # m
    table_probability: float = 0.4  # a table (top on legs: the base fits under nothing, the arm may hit it)
    area_x: Range = (-1.0, 3.5)  # m
    area_y: Range = (-2.0, 2.0)  # m
    start_clearance: float = 0.6  # m from the base centre to any furniture at reset ...
    near_probability: float = 0.4  # ... except, in this share of episodes, one piece placed close by:
    near_clearance: Range = (0.32, 0.45)  # m from the base centre (base radius 0.27: 5-18 cm gap)
    goal_distance: Range = (1.2, 3.0)  # m
    goal_bearing: Range = (-1.2, 1.2)  # rad
    goal_clearance: float = 0.45  # m from the goal to any furniture
    path_obstacle_offset: Range = (-0.45, 0.45)  # m, lateral offset of the furniture put on the way
    goal_tolerance: float = 0.2  # m
    friction: Range = (0.3, 1.0)


@dataclass(frozen=True)
class Furniture:
    center: tuple[float, float]
    half: tuple[float, float]
    yaw: float
    height: float
    table: bool


@dataclass(frozen=True)
class NavigationLayout:
    goal: tuple[float, float]  # world x, y, m
    tolerance: float  # m
    furniture: tuple[Furniture, ...]


class NavigationScene(TrainingScene):
    family = "navigation"

    def __init__(self, config: NavigationConfig | None = None) -> None:
        super().__init__()
        self.config = config or NavigationConfig()
        self.layout: NavigationLayout | None = None

    def _build(self, spec: mujoco.MjSpec, rng: np.random.Generator) -> SceneInfo:
        c = self.config
        dist, bearing = uniform(rng, c.goal_distance), uniform(rng, c.goal_bearing)
        goal = np.array([dist * np.cos(bearing), dist * np.sin(bearing)])
        lo, hi = c.num_furniture
        n = int(rng.integers(lo, hi + 1))
        near = bool(rng.random() < c.near_probability)
        near_clear = uniform(rng, c.near_clearance) if near else c.start_clearance
        items: list[Furniture] = []
        for k in range(n):
            for _ in range(60):
                half = (uniform(rng, c.half_size), uniform(rng, c.half_size))
                yaw = uniform(rng, (-np.pi, np.pi))
                clear = c.start_clearance
                if k == 0:  # on the way to the goal
                    u = uniform(rng, (0.35, 0.65))
                    side = np.array([-goal[1], goal[0]]) / max(np.linalg.norm(goal), 1e-9)
                    centre = goal * u + side * uniform(rng, c.path_obstacle_offset)
                elif k == 1 and near:  # close to the start, in a random direction
                    yaw = 0.0
                    bearing_n = uniform(rng, (-np.pi, np.pi))
                    u_n = np.array([np.cos(bearing_n), np.sin(bearing_n)])
                    centre = u_n * (near_clear + max(half))
                    for _ in range(8):  # slide along u_n until the gap to the base centre is near_clear
                        centre = centre + u_n * (
                            near_clear - rect_distance(np.zeros(2), centre, np.array(half), 0.0)
                        )
                    clear = near_clear - 0.01
                else:
                    centre = np.array([uniform(rng, c.area_x), uniform(rng, c.area_y)])
                ok_start = rect_distance(np.zeros(2), centre, np.array(half), yaw) >= clear
                ok_goal = rect_distance(goal, centre, np.array(half), yaw) >= c.goal_clearance
                if ok_start and ok_goal:
                    table = bool(rng.random() < c.table_probability)
                    items.append(
                        Furniture(
                            (float(centre[0]), float(centre[1])), half, yaw, uniform(rng, c.height), table
                        )
                    )
                    break
        fric = uniform(rng, c.friction)
        for k, f in enumerate(items):
            body = spec.worldbody.add_body(
                name=f"furniture_{k}", pos=[f.center[0], f.center[1], 0.0], quat=yaw_quat(f.yaw)
            )
            hx, hy = f.half
            if f.table:
                add_box(body, f"furniture_{k}_top", [0, 0, f.height - 0.02], [hx, hy, 0.02], friction=fric)
                leg = (f.height - 0.04) / 2
                for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
                    add_box(
                        body,
                        f"furniture_{k}_leg_{i}",
                        [sx * (hx - 0.03), sy * (hy - 0.03), leg],
                        [0.025, 0.025, leg],
                        friction=fric,
                    )
            else:
                add_box(
                    body,
                    f"furniture_{k}",
                    [0, 0, f.height / 2],
                    [hx, hy, f.height / 2],
                    friction=fric,
                    rgba=(0.5, 0.45, 0.55, 1),
                )
        # A low goal marker: a thin disc visible in the cloud (no collision).
        mark = spec.worldbody.add_geom(
            name="goal_marker",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[0.12, 0.002, 0],
            pos=[float(goal[0]), float(goal[1]), 0.002],
            rgba=[0.2, 0.7, 0.3, 1],
        )
        mark.contype = 0
        mark.conaffinity = 0
        mark.group = 1
        self.layout = NavigationLayout(
            goal=(float(goal[0]), float(goal[1])), tolerance=c.goal_tolerance, furniture=tuple(items)
        )
        self.params.update(
            goal=[float(goal[0]), float(goal[1])],
            num_furniture=len(items),
            near_start_clearance=near_clear if near else -1.0,
            friction=fric,
            furniture=[[*f.center, *f.half, f.yaw, f.height, float(f.table)] for f in items],
        )
        return SceneInfo()

    def goal_reached(self, model: mujoco.MjModel, data: mujoco.MjData, holding: int) -> bool:
        lay = self.layout
        if lay is None:
            raise RuntimeError("NavigationScene.goal_reached before build: build the world first")
        x = float(data.qpos[model.joint("base_x").qposadr[0]])
        y = float(data.qpos[model.joint("base_y").qposadr[0]])
        return bool(np.hypot(x - lay.goal[0], y - lay.goal[1]) <= lay.tolerance)
