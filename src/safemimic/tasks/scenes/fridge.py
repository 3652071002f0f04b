"""A refrigerator with a heavy, damped door on a vertical hinge (``refrigerating``).

The door (8 kg, hinge damping 6 N m s/rad) swings towards the robot about its left edge. Its handle
moves on a 0.54 m arc: pulled straight back, as a human standing still does, the arc and the damping load
the wrist past its force-torque limit; pulled along the arc (the robot turning its base about the hinge)
it opens at a few newtons. Inside, the shelf the item goes on has 25 cm of clearance to the shelf
above and a bottle standing on it: the item must slide in with a side grasp beside the bottle.
"""

from __future__ import annotations

import mujoco
import numpy as np

from safemimic.tasks.scenes.common import (
    STEEL,
    WHITE,
    PartBuilder,
    PartInfo,
    SceneObject,
    box_geom,
    hollow_box,
)
from safemimic.world.scenes.scene import ArticulatedPart

DOOR_RANGE = (0.0, 1.9)  # rad


def add_fridge(
    name: str,
    front_x: float,
    center_y: float,
    half_depth: float = 0.3,
    half_width: float = 0.3,
    height: float = 1.5,
    shelf_z: float = 0.85,
    clearance: float = 0.25,
    door_mass: float = 8.0,
    door_damping: float = 6.0,
) -> PartBuilder:
    """Fridge whose front (door closed) is at ``front_x``; interior shelf top at ``shelf_z``."""

    def build(spec: mujoco.MjSpec, rng: np.random.Generator) -> PartInfo:
        body = spec.worldbody.add_body(name=name, pos=[front_x + half_depth, center_y, 0.0])
        w = 0.02
        inner = (half_depth - w, half_width - w, (height - 0.2) / 2 - w)
        hollow_box(body, name, inner, w, open_side="-x", rgba=WHITE, base_z=0.2)
        box_geom(body, f"{name}_plinth", (0, 0, 0.1), (half_depth, half_width, 0.1), WHITE)
        for i, z in enumerate((shelf_z, shelf_z + clearance + 0.01)):
            box_geom(
                body,
                f"{name}_shelf_{i}",
                (0.0, 0.0, z - 0.005),
                (half_depth - w, half_width - w, 0.005),
                STEEL,
            )
        # door: hinge on the left front edge (y = +half_width), axis -z: positive angle swings it towards -x
        door = body.add_body(name=f"{name}_door", pos=[-half_depth - 0.02, half_width, 0.0])
        j = door.add_joint(name=f"{name}_door_joint", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, -1])
        j.range = list(DOOR_RANGE)
        j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        j.damping = [door_damping, 0.0, 0.0]
        j.frictionloss = 1.0
        j.armature = 0.2
        box_geom(
            door,
            f"{name}_door_panel",
            (0.0, -half_width, height / 2 + 0.1),
            (0.02, half_width, height / 2 - 0.1),
            WHITE,
            mass=door_mass,
        )
        hy = -2 * half_width + 0.06
        handle = f"{name}_door_handle"
        box_geom(
            door, handle, (-0.07, hy, 1.0), (0.01, 0.01, 0.15), (0.2, 0.2, 0.2, 1.0), friction=1.2, mass=0.2
        )
        posts = []
        for k, z in (("top", 1.13), ("bot", 0.87)):
            n = f"{name}_door_post_{k}"
            box_geom(door, n, (-0.045, hy, z), (0.015, 0.006, 0.006), (0.2, 0.2, 0.2, 1.0))
            posts.append(n)
        spec.add_exclude(bodyname1=name, bodyname2=f"{name}_door")  # static parent: not filtered by MuJoCo
        part = ArticulatedPart("fridge", f"{name}_door_joint", (handle, *posts))
        objs = [
            SceneObject(
                "fridge",
                "refrigerator",
                name,
                (2 * half_depth, 2 * half_width, height),
                part_geom=handle,
                joint=f"{name}_door_joint",
            ),
        ]
        return PartInfo(articulated=[part], touchable_geoms=[f"{name}_door_panel"], objects=objs)

    return build
