"""A table with one box on it: the smallest scene, used by tests, benchmarks and the world's defaults."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from safemimic.world.scenes.scene import Scene, SceneInfo, add_box_body


@dataclass(frozen=True)
class TabletopConfig:
    table_center: tuple[float, float] = (0.85, 0.0)  # world x, y of the table top centre, m
    table_half_size: tuple[float, float, float] = (0.3, 0.5, 0.02)  # m
    table_height: float = 0.72  # top surface above the floor, m
    box_xy: tuple[float, float] = (0.68, -0.2)  # world x, y of the box, m
    box_half_size: tuple[float, float, float] = (0.04, 0.025, 0.05)  # m (5 cm wide along y: fits the gripper)
    box_mass: float = 0.3  # kg


class TabletopScene(Scene):
    name = "tabletop"

    def __init__(self, config: TabletopConfig | None = None) -> None:
        self.config = config or TabletopConfig()

    def build(self, spec: mujoco.MjSpec, rng: np.random.Generator) -> SceneInfo:
        c = self.config
        hx, hy, hz = c.table_half_size
        top = c.table_height
        table = add_box_body(
            spec.worldbody,
            "table",
            (c.table_center[0], c.table_center[1], top - hz),
            (hx, hy, hz),
            rgba=(0.55, 0.4, 0.25, 1),
        )
        leg_h = (top - 2 * hz) / 2
        for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
            g = table.add_geom(
                name=f"table_leg_{i}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[0.025, 0.025, leg_h],
                pos=[sx * (hx - 0.03), sy * (hy - 0.03), -hz - leg_h],
                rgba=[0.45, 0.32, 0.2, 1],
            )
            g.group = 0
        bx, by, bz = c.box_half_size
        add_box_body(
            spec.worldbody,
            "box",
            (c.box_xy[0], c.box_xy[1], top + bz + 1e-4),
            (bx, by, bz),
            rgba=(0.85, 0.2, 0.15, 1),
            free=True,
            mass=c.box_mass,
        )
        return SceneInfo(graspables=["box"], touchable_geoms=["box"])
