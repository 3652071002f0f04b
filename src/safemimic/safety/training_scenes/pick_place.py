"""Rigid pick-and-place training scenes: a table of random height and pose, a random object to pick
(box or cylinder of random size, mass and friction), a random receptacle (a flat region, an open
container, or a raised shelf board) and random distractor objects.

All positions are in the world frame, which is the robot's base frame at reset (robot at the origin,
facing +x). The object's narrow side (the grasp width along its local y) always fits the 9 cm gripper.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from safemimic.safety.training_scenes.common import (
    Range,
    TrainingScene,
    add_box,
    choice,
    home_tool_height,
    uniform,
    yaw_quat,
)
from safemimic.world.scenes.scene import SceneInfo

RECEPTACLES = ("region", "container", "shelf")
SHAPES = ("box", "cylinder")


@dataclass(frozen=True)
class PickPlaceConfig:
    """Randomization ranges of the pick-and-place family (ours; the paper gives none)."""

    table_near_edge: Range = (0.38, 0.48)  # m ahead of the base centre (base radius 0.27 m)
    table_depth: Range = (0.5, 0.8)  # m along x
    table_center_y: Range = (-0.3, 0.1)  # m
    table_half_width: Range = (0.45, 0.7)  # m along y
    table_height: Range = (0.6, 0.8)  # m, top surface; capped 10 cm below the start posture's tool point
    # (its palm hangs 6.5 cm below it) so that the robot never starts inside the table
    table_friction: Range = (0.3, 1.0)
    shapes: tuple[str, ...] = SHAPES
    grasp_width: Range = (0.03, 0.065)  # m across the fingers (opening is 9 cm)
    object_length: Range = (0.03, 0.08)  # m, the other horizontal side of a box
    object_height: Range = (0.06, 0.18)  # m
    object_mass: Range = (0.05, 3.0)  # kg
    object_friction: Range = (0.05, 1.2)  # used against the finger pads too (object geom priority 2):
    # light, rough objects hold; heavy, slippery ones slip out of the 2 x 40 N grip when lifted fast
    object_x: Range = (0.5, 0.68)  # m
    object_y: Range = (-0.42, -0.1)  # m
    receptacles: tuple[str, ...] = RECEPTACLES
    target_x: Range = (0.5, 0.75)  # m, receptacle centre
    target_y: Range = (-0.5, 0.15)  # m
    target_half: Range = (0.08, 0.13)  # m, inner half size of the region / container / board
    min_separation: float = 0.2  # m between object and receptacle centres
    container_wall: Range = (0.04, 0.1)  # m wall height
    shelf_height: Range = (0.12, 0.28)  # m, board above the table top
    num_distractors: tuple[int, int] = (0, 2)  # inclusive
    place_tolerance_z: float = 0.03  # m: placed when resting within this of the support surface


@dataclass(frozen=True)
class PickPlaceLayout:
    """Ground truth for the planner and the goal test (world frame)."""

    object_body: str
    shape: str
    grasp_half_width: float  # m
    object_half_height: float  # m
    receptacle: str
    target_center: tuple[float, float]  # x, y
    target_half: float  # m, square region
    support_z: float  # m, surface an object placed in the receptacle rests on
    clear_z: float  # m, highest obstacle top around the receptacle (walls, board)
    table_top: float
    place_tolerance_z: float


class PickPlaceScene(TrainingScene):
    family = "pick_place"

    def __init__(self, config: PickPlaceConfig | None = None) -> None:
        super().__init__()
        self.config = config or PickPlaceConfig()
        self.layout: PickPlaceLayout | None = None

    def _build(self, spec: mujoco.MjSpec, rng: np.random.Generator) -> SceneInfo:
        c = self.config
        near, depth = uniform(rng, c.table_near_edge), uniform(rng, c.table_depth)
        cy, hy = uniform(rng, c.table_center_y), uniform(rng, c.table_half_width)
        cap = home_tool_height(self.home_torso) - 0.1
        top = uniform(rng, (min(c.table_height[0], cap), min(c.table_height[1], cap)))
        tfric = uniform(rng, c.table_friction)
        hx = depth / 2
        table = spec.worldbody.add_body(name="table", pos=[near + hx, cy, top - 0.02])
        add_box(table, "table_top", [0, 0, 0], [hx, hy, 0.02], friction=tfric, rgba=(0.55, 0.4, 0.25, 1))
        leg = (top - 0.04) / 2
        for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
            add_box(
                table,
                f"table_leg_{i}",
                [sx * (hx - 0.03), sy * (hy - 0.03), -0.02 - leg],
                [0.025, 0.025, leg],
                friction=tfric,
                rgba=(0.45, 0.32, 0.2, 1),
            )

        def on_table(x: float, y: float, margin: float) -> tuple[float, float]:
            return (
                float(np.clip(x, near + margin, near + depth - margin)),
                float(np.clip(y, cy - hy + margin, cy + hy - margin)),
            )

        # The object to pick.
        shape = choice(rng, c.shapes)
        gw, length, height = (
            uniform(rng, c.grasp_width),
            uniform(rng, c.object_length),
            uniform(rng, c.object_height),
        )
        mass, ofric = uniform(rng, c.object_mass), uniform(rng, c.object_friction)
        ox, oy = on_table(uniform(rng, c.object_x), uniform(rng, c.object_y), 0.08)
        oyaw = uniform(rng, (-np.pi / 2, np.pi / 2))
        obj = self._add_object(
            spec, "object", shape, gw, length, height, mass, ofric, (ox, oy, top), oyaw, (0.85, 0.2, 0.15, 1)
        )

        # The receptacle, away from the object.
        rec = choice(rng, c.receptacles)
        half = uniform(rng, c.target_half)
        tx, ty = on_table(uniform(rng, c.target_x), uniform(rng, c.target_y), half + 0.02)
        for _ in range(50):
            if np.hypot(tx - ox, ty - oy) >= c.min_separation + half:
                break
            tx, ty = on_table(uniform(rng, c.target_x), uniform(rng, c.target_y), half + 0.02)
        else:  # no free spot sampled: put it beside the object
            tx, ty = on_table(ox, oy + (c.min_separation + half) * (1 if oy < cy else -1), half + 0.02)
        wall = shelf_h = 0.0
        body = spec.worldbody.add_body(name="receptacle", pos=[tx, ty, top])
        grey = (0.4, 0.55, 0.7, 1.0)
        if rec == "region":
            add_box(body, "receptacle_mat", [0, 0, 0.001], [half, half, 0.001], friction=tfric, rgba=grey)
            support, clear = top + 0.002, top + 0.002
        elif rec == "container":
            wall = uniform(rng, c.container_wall)
            add_box(
                body,
                "receptacle_floor",
                [0, 0, 0.005],
                [half + 0.01, half + 0.01, 0.005],
                friction=tfric,
                rgba=grey,
            )
            for i, (px, py, wx, wy) in enumerate(
                (
                    (half + 0.005, 0.0, 0.005, half + 0.01),
                    (-half - 0.005, 0.0, 0.005, half + 0.01),
                    (0.0, half + 0.005, half + 0.01, 0.005),
                    (0.0, -half - 0.005, half + 0.01, 0.005),
                )
            ):
                add_box(
                    body,
                    f"receptacle_wall_{i}",
                    [px, py, 0.01 + wall / 2],
                    [wx, wy, wall / 2],
                    friction=tfric,
                    rgba=grey,
                )
            support, clear = top + 0.01, top + 0.01 + wall
        else:
            shelf_h = uniform(rng, c.shelf_height)
            add_box(
                body,
                "receptacle_board",
                [0, 0, shelf_h],
                [half, half + 0.04, 0.01],
                friction=tfric,
                rgba=grey,
            )
            for i, sy in enumerate((-1, 1)):
                add_box(
                    body,
                    f"receptacle_post_{i}",
                    [0, sy * (half + 0.03), shelf_h / 2],
                    [half, 0.01, shelf_h / 2],
                    friction=tfric,
                    rgba=grey,
                )
            add_box(
                body,
                "receptacle_back",
                [half + 0.01, 0, shelf_h + 0.12],
                [0.01, half + 0.04, 0.11],
                friction=tfric,
                rgba=grey,
            )
            support, clear = top + shelf_h + 0.01, top + shelf_h + 0.01

        # Distractors: free objects elsewhere on the table.
        lo, hi = c.num_distractors
        n_d = int(rng.integers(lo, hi + 1))
        placed = [(ox, oy, 0.08), (tx, ty, half + 0.05)]
        distractors = []
        for k in range(n_d):
            dshape = choice(rng, c.shapes)
            dgw, dl, dh = (
                uniform(rng, c.grasp_width),
                uniform(rng, c.object_length),
                uniform(rng, c.object_height),
            )
            for _ in range(30):
                dx, dy = on_table(uniform(rng, (near, near + depth)), uniform(rng, (cy - hy, cy + hy)), 0.06)
                if all(np.hypot(dx - px, dy - py) > pr + 0.06 for px, py, pr in placed):
                    name = f"distractor_{k}"
                    self._add_object(
                        spec,
                        name,
                        dshape,
                        dgw,
                        dl,
                        dh,
                        uniform(rng, c.object_mass),
                        uniform(rng, c.object_friction),
                        (dx, dy, top),
                        uniform(rng, (-np.pi, np.pi)),
                        (0.3, 0.6, 0.3, 1),
                    )
                    placed.append((dx, dy, 0.06))
                    distractors.append(name)
                    break

        self.layout = PickPlaceLayout(
            object_body=obj,
            shape=shape,
            grasp_half_width=gw / 2,
            object_half_height=height / 2,
            receptacle=rec,
            target_center=(tx, ty),
            target_half=half,
            support_z=support,
            clear_z=clear,
            table_top=top,
            place_tolerance_z=c.place_tolerance_z,
        )
        self.params.update(
            table_near_edge=near,
            table_depth=depth,
            table_center_y=cy,
            table_half_width=hy,
            table_height=top,
            table_friction=tfric,
            object_shape=shape,
            grasp_width=gw,
            object_length=length,
            object_height=height,
            object_mass=mass,
            object_friction=ofric,
            object_pos=[ox, oy],
            object_yaw=oyaw,
            receptacle=rec,
            target_center=[tx, ty],
            target_half=half,
            container_wall=wall,
            shelf_height=shelf_h,
            num_distractors=len(distractors),
        )
        graspables = [obj, *distractors]
        return SceneInfo(graspables=graspables, touchable_geoms=list(graspables))

    @staticmethod
    def _add_object(
        spec: mujoco.MjSpec,
        name: str,
        shape: str,
        gw: float,
        length: float,
        height: float,
        mass: float,
        friction: float,
        base: tuple[float, float, float],
        yaw: float,
        rgba: tuple[float, float, float, float],
    ) -> str:
        """A free body ``name`` with one geom ``name`` resting on the surface at ``base`` (x, y, z)."""
        body = spec.worldbody.add_body(
            name=name, pos=[base[0], base[1], base[2] + height / 2 + 1e-3], quat=yaw_quat(yaw)
        )
        body.add_freejoint(name=f"{name}_free")
        if shape == "cylinder":
            g = body.add_geom(
                name=name, type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[gw / 2, height / 2, 0], rgba=list(rgba)
            )
            g.friction = [friction, 0.01, 0.001]
            g.mass = mass
        else:
            g = add_box(
                body,
                name,
                [0, 0, 0],
                [length / 2, gw / 2, height / 2],
                friction=friction,
                mass=mass,
                rgba=rgba,
            )
        # Above the finger pads' priority 1: the object's own (randomized) friction governs the grip,
        # so that slippery objects can slip out (object drop); condim 4 like the pads.
        g.priority = 2
        g.condim = 4
        return name

    def goal_reached(self, model: mujoco.MjModel, data: mujoco.MjData, holding: int) -> bool:
        lay = self.layout
        if lay is None:
            raise RuntimeError("PickPlaceScene.goal_reached before build: build the world first")
        b = model.body(lay.object_body).id
        if holding == b:
            return False
        p = data.xpos[b]
        inside = (
            abs(p[0] - lay.target_center[0]) <= lay.target_half
            and abs(p[1] - lay.target_center[1]) <= lay.target_half
        )
        resting = abs(p[2] - lay.object_half_height - lay.support_z) <= lay.place_tolerance_z
        return bool(inside and resting)
