"""A cabinet with a top drawer on a prismatic joint (``store_in_drawer``).

The drawer slides out towards -x (joint ``{name}_drawer_joint``, 0 = closed, up to 0.32 m) with viscous
damping and dry friction like a loaded runner; its handle is a horizontal bar, so a gripper whose fingers
close horizontally must roll its wrist 90 degrees to grasp it. Rolled one way (the way a human's palm-down
wrist turns) the arm's last joint ends up near its limit while pulling; rolled the other way it does not.
"""

from __future__ import annotations

import mujoco
import numpy as np

from safemimic.tasks.scenes.common import (
    WHITE,
    WOOD,
    PartBuilder,
    PartInfo,
    SceneObject,
    box_geom,
    hollow_box,
)
from safemimic.world.scenes.scene import ArticulatedPart

DRAWER_TRAVEL = 0.32  # m


def add_drawer_cabinet(
    name: str,
    front_x: float,
    center_y: float,
    height: float = 0.72,
    half_depth: float = 0.25,
    half_width: float = 0.3,
    drawer_inner: tuple[float, float, float] = (0.2, 0.22, 0.05),
    damping: float = 10.0,
    frictionloss: float = 2.0,
) -> PartBuilder:
    """Cabinet (front at ``front_x``, facing -x) whose top drawer (inner half sizes ``drawer_inner``) opens
    towards the robot. Object names: ``{name}`` (cabinet) and ``drawer`` (the articulated part)."""

    def build(spec: mujoco.MjSpec, rng: np.random.Generator) -> PartInfo:
        body = spec.worldbody.add_body(name=name, pos=[front_x + half_depth, center_y, 0.0])
        t = 0.01
        box_geom(body, f"{name}_top", (0, 0, height - t), (half_depth, half_width, t), WOOD)
        for s in (-1, 1):
            box_geom(
                body,
                f"{name}_side_{'l' if s > 0 else 'r'}",
                (0, s * (half_width - t), height / 2),
                (half_depth, t, height / 2),
                WOOD,
            )
        box_geom(body, f"{name}_back", (half_depth - t, 0, height / 2), (t, half_width, height / 2), WOOD)
        dz = drawer_inner[2] * 2 + 0.03
        lower_top = height - 2 * t - dz - 0.01
        box_geom(
            body,
            f"{name}_lower",
            (0.0, 0.0, lower_top / 2),
            (half_depth - 0.005, half_width - 2 * t, lower_top / 2),
            WOOD,
        )
        ix, iy, iz = drawer_inner
        dpos = [-half_depth + ix + 0.02, 0.0, lower_top + 0.005]
        drawer = body.add_body(name=f"{name}_drawer", pos=dpos)
        j = drawer.add_joint(name=f"{name}_drawer_joint", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[-1, 0, 0])
        j.range = [0.0, DRAWER_TRAVEL]
        j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        j.damping = [damping, 0.0, 0.0]  # N s / m
        j.frictionloss = frictionloss  # N
        j.armature = 0.5  # kg: inertia of the runners
        hollow_box(drawer, f"{name}_drawer", (ix, iy, iz), 0.01, open_side="top", rgba=WHITE, mass=1.5)
        # front panel, then the handle: a horizontal bar 4 cm in front of it, on two posts
        fz = 0.01 + iz
        box_geom(
            drawer,
            f"{name}_drawer_front",
            (-ix - 0.02, 0, fz + 0.01),
            (0.01, half_width - 0.02, iz + 0.02),
            WOOD,
        )
        hx = -ix - 0.03 - 0.04
        handle = f"{name}_drawer_handle"
        box_geom(drawer, handle, (hx, 0, fz + 0.01), (0.01, 0.07, 0.01), (0.2, 0.2, 0.2, 1.0), friction=1.2)
        posts = []
        for s in (-1, 1):
            n = f"{name}_drawer_post_{'l' if s > 0 else 'r'}"
            box_geom(
                drawer, n, (hx + 0.025, s * 0.06, fz + 0.01), (0.015, 0.006, 0.006), (0.2, 0.2, 0.2, 1.0)
            )
            posts.append(n)
        spec.add_exclude(bodyname1=name, bodyname2=f"{name}_drawer")  # static parent: not filtered by MuJoCo
        part = ArticulatedPart("drawer", f"{name}_drawer_joint", (handle, *posts))
        objs = [
            SceneObject(name, "cabinet", name, (2 * half_depth, 2 * half_width, height)),
            SceneObject(
                "drawer",
                "drawer",
                name,
                (2 * ix, 2 * iy, 2 * iz),
                part_geom=handle,
                joint=f"{name}_drawer_joint",
            ),
        ]
        return PartInfo(articulated=[part], touchable_geoms=[f"{name}_drawer_front"], objects=objs)

    return build
