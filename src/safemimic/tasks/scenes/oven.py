"""A countertop oven with a bottom-hinged door and a small cavity (``load_oven``).

The cavity is 20 cm high: an item held top-down has the palm and wrist above it and does not fit; held
from the side it slides in. The door falls open under its weight once pulled past ~12 degrees (its hinge
friction holds it closed below that) and is closed by lifting its free edge back up.
"""

from __future__ import annotations

import mujoco
import numpy as np

from safemimic.tasks.scenes.common import STEEL, PartBuilder, PartInfo, SceneObject, box_geom, hollow_box
from safemimic.world.scenes.scene import ArticulatedPart

DOOR_RANGE = (0.0, 1.5)  # rad, 0 = closed (vertical)
DARK = (0.15, 0.15, 0.17, 1.0)


def add_oven(
    name: str,
    front_x: float,
    center_y: float,
    support_height: float,
    cavity_half: tuple[float, float, float] = (0.16, 0.2, 0.1),
    wall: float = 0.02,
    door_mass: float = 1.5,
) -> PartBuilder:
    """Oven standing on ``support_height`` with its front (door closed) at ``front_x``, facing -x."""

    def build(spec: mujoco.MjSpec, rng: np.random.Generator) -> PartInfo:
        cx, cy, cz = cavity_half
        body = spec.worldbody.add_body(name=name, pos=[front_x + cx + wall, center_y, support_height])
        hollow_box(body, name, cavity_half, wall, open_side="-x", rgba=STEEL)
        door_h = 2 * (cz + wall)
        door = body.add_body(name=f"{name}_door", pos=[-cx - wall - 0.01, 0.0, 0.0])
        j = door.add_joint(name=f"{name}_door_joint", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, -1, 0])
        j.range = list(DOOR_RANGE)
        j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        j.damping = [1.5, 0.0, 0.0]
        j.frictionloss = 0.4  # N m: holds the door closed until pulled past ~12 degrees
        j.armature = 0.02
        panel = f"{name}_door_panel"
        box_geom(door, panel, (0.0, 0.0, door_h / 2), (0.01, cy + wall, door_h / 2), DARK, mass=door_mass)
        handle = f"{name}_door_handle"
        box_geom(door, handle, (-0.05, 0.0, door_h - 0.03), (0.01, 0.12, 0.01), STEEL, friction=1.2, mass=0.1)
        posts = []
        for s in (-1, 1):
            n = f"{name}_door_post_{'l' if s > 0 else 'r'}"
            box_geom(door, n, (-0.03, s * 0.1, door_h - 0.03), (0.02, 0.006, 0.006), STEEL)
            posts.append(n)
        spec.add_exclude(bodyname1=name, bodyname2=f"{name}_door")  # static parent: not filtered by MuJoCo
        part = ArticulatedPart("oven", f"{name}_door_joint", (handle, *posts))
        objs = [
            SceneObject(
                "oven",
                "oven",
                name,
                (2 * (cx + wall), 2 * (cy + wall), door_h),
                part_geom=handle,
                joint=f"{name}_door_joint",
            ),
        ]
        return PartInfo(articulated=[part], touchable_geoms=[panel], objects=objs)

    return build
