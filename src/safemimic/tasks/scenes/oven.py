"""A countertop oven with a bottom-hinged door and a small cavity (``load_oven``).

The cavity is 20 cm high: an item held top-down has the palm and wrist above it and does not fit; held
from the side it slides in. The door (0.44 m wide, 1.5 kg, damped) turns on a hinge along its outer
bottom edge, 2 mm above the counter; its hinge friction holds it closed below ~12 degrees, past that it
falls open under its weight onto its stop (1.5 rad, level with the cavity floor). Its handle is a tubular
bar, 4 cm in front of the door: a hand holding it can lower the door along its arc without turning with
it, the bar turning between the finger pads. It is closed by lifting the door back up, e.g. by the bar.
"""

from __future__ import annotations

import mujoco
import numpy as np

from safemimic.tasks.scenes.common import STEEL, PartBuilder, PartInfo, SceneObject, box_geom, hollow_box
from safemimic.world.scenes.scene import ArticulatedPart

DOOR_RANGE = (0.0, 1.5)  # rad, 0 = closed (vertical)
DARK = (0.15, 0.15, 0.17, 1.0)
DOOR_THICKNESS = 0.02  # m
DOOR_CLEARANCE = 0.002  # m between the door's bottom edge and the counter
HANDLE_RADIUS = 0.012  # m
HANDLE_OUT = 0.05  # m from the door panel's mid-plane to the bar's axis
HANDLE_BELOW_TOP = 0.03  # m from the door's top edge down to the bar's axis


def door_hinge(front_x: float, center_y: float, support_height: float) -> np.ndarray:
    """World point on the door's hinge axis (its outer bottom edge) of an oven placed as in ``add_oven``."""
    return np.array([front_x - DOOR_THICKNESS, center_y, support_height + DOOR_CLEARANCE])


def handle_axis(
    front_x: float,
    center_y: float,
    support_height: float,
    angle: float,
    cavity_half: tuple[float, float, float] = (0.16, 0.2, 0.1),
    wall: float = 0.02,
) -> np.ndarray:
    """World centre of the handle bar with the door ``angle`` rad open (0: closed, vertical)."""
    out = HANDLE_OUT - DOOR_THICKNESS / 2  # in front of the hinge, door closed
    up = 2 * (cavity_half[2] + wall) - HANDLE_BELOW_TOP  # above it
    s, c = np.sin(angle), np.cos(angle)
    return door_hinge(front_x, center_y, support_height) + np.array(
        [-out * c - up * s, 0.0, up * c - out * s]
    )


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
        # The door hangs 2 mm above the counter on a hinge along its outer bottom edge: the panel swings
        # up and away from the counter (a hinge at the panel's mid-plane would dig its front edge into
        # the counter and jam the door a few degrees open).
        t = DOOR_THICKNESS / 2
        door = body.add_body(name=f"{name}_door", pos=[-cx - wall - t, 0.0, DOOR_CLEARANCE])
        j = door.add_joint(name=f"{name}_door_joint", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, -1, 0])
        j.pos = [-t, 0.0, 0.0]
        j.range = list(DOOR_RANGE)
        j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        j.damping = [1.5, 0.0, 0.0]
        j.frictionloss = 0.4  # N m: holds the door closed until pulled past ~12 degrees
        j.armature = 0.02
        panel = f"{name}_door_panel"
        box_geom(door, panel, (0.0, 0.0, door_h / 2), (t, cy + wall, door_h / 2), DARK, mass=door_mass)
        handle = f"{name}_door_handle"
        # Tubular bar handle (2.4 cm diameter) along y: it turns between the closed finger pads while the
        # door swings and the hand keeps its own orientation.
        bar = door.add_geom(
            name=handle,
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            size=[HANDLE_RADIUS, 0.12, 0.0],
            pos=[-HANDLE_OUT, 0.0, door_h - HANDLE_BELOW_TOP],
            quat=[np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0],
            rgba=list(STEEL),
        )
        bar.friction = [1.2, 0.01, 0.001]
        bar.mass = 0.1
        posts = []
        for s in (-1, 1):
            n = f"{name}_door_post_{'l' if s > 0 else 'r'}"
            x, half = -(HANDLE_OUT + t) / 2, (HANDLE_OUT - t) / 2  # from the panel's face to the bar
            box_geom(door, n, (x, s * 0.1, door_h - HANDLE_BELOW_TOP), (half, 0.006, 0.006), STEEL)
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
