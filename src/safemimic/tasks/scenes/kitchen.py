"""Kitchen pieces: a sink counter (basin + toggle faucet) and a saucepan with a handle (``fill_pot``).

The basin is a 32 x 44 cm hole 18 cm deep in a counter. The faucet is a lever on a column behind the
basin: a hinge about the world y axis, pushed away from the robot to turn the water on. Its detent is
modelled by joint friction (the lever stays where it is left) and the water counts as on past a
threshold angle (``FAUCET_ON``). The saucepan is a square pot of five thin walls with a handle sticking
out towards the robot; held by the handle it hangs 20 cm from the hand, too far to go down into the basin.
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

FAUCET_RANGE = (0.0, 0.9)  # rad
FAUCET_ON = 0.45  # rad: water on past this angle


def add_sink_counter(
    name: str,
    front_x: float,
    center_y: float,
    height: float = 0.8,
    half_depth: float = 0.3,
    half_width: float = 0.6,
    basin_center_y: float = 0.0,
    basin_half: tuple[float, float] = (0.16, 0.22),
    basin_depth: float = 0.18,
    faucet: bool = True,
) -> PartBuilder:
    """A counter (front face at ``front_x`` facing -x) with a basin centred at ``basin_center_y`` (world y)
    and ``faucet`` (a ``{name}_faucet`` lever right of the basin's back)."""

    def build(spec: mujoco.MjSpec, rng: np.random.Generator) -> PartInfo:
        cx = front_x + half_depth
        body = spec.worldbody.add_body(name=name, pos=[cx, center_y, 0.0])
        t = 0.02  # half thickness of the top slab
        bx, by = basin_half
        byc = basin_center_y - center_y  # basin centre in body frame
        bxc = -half_depth + 0.05 + bx  # 5 cm lip in front of the basin
        floor_z = height - basin_depth
        box_geom(
            body,
            f"{name}_base",
            (0.0, 0.0, (floor_z - 0.02) / 2),
            (half_depth, half_width, (floor_z - 0.02) / 2),
            WHITE,
        )
        # top slab around the hole: front lip, back, left, right
        front_len = (bxc - bx) - (-half_depth)
        back_len = half_depth - (bxc + bx)
        box_geom(
            body,
            f"{name}_top_front",
            (-half_depth + front_len / 2, 0, height - t),
            (front_len / 2, half_width, t),
            WHITE,
        )
        box_geom(
            body,
            f"{name}_top_back",
            (half_depth - back_len / 2, 0, height - t),
            (back_len / 2, half_width, t),
            WHITE,
        )
        left_w = half_width - (byc + by)
        right_w = (byc - by) + half_width
        box_geom(
            body, f"{name}_top_left", (bxc, half_width - left_w / 2, height - t), (bx, left_w / 2, t), WHITE
        )
        box_geom(
            body,
            f"{name}_top_right",
            (bxc, -half_width + right_w / 2, height - t),
            (bx, right_w / 2, t),
            WHITE,
        )
        # basin: floor and four walls under the hole (below the slab), steel
        wz = (floor_z + height - 2 * t) / 2
        wh = (height - 2 * t - floor_z) / 2
        box_geom(body, f"{name}_basin_floor", (bxc, byc, floor_z - 0.01), (bx, by, 0.01), STEEL)
        for k, (p, h) in {
            "nx": ((bxc - bx - 0.005, byc, wz), (0.005, by, wh)),
            "px": ((bxc + bx + 0.005, byc, wz), (0.005, by, wh)),
            "ny": ((bxc, byc - by - 0.005, wz), (bx, 0.005, wh)),
            "py": ((bxc, byc + by + 0.005, wz), (bx, 0.005, wh)),
        }.items():
            box_geom(body, f"{name}_basin_{k}", p, h, STEEL)
        # apron under the front lip down to the base
        objs = [
            SceneObject(name, "counter", name, (2 * half_depth, 2 * half_width, height)),
            SceneObject("sink", "sink", name, (2 * bx, 2 * by, basin_depth)),
        ]
        info = PartInfo(objects=objs)
        if faucet:
            fx = bxc + bx + 0.07
            fy = byc - by + 0.03
            col = body.add_body(name=f"{name}_faucet_column", pos=[fx, fy, height])
            box_geom(col, f"{name}_faucet_column", (0, 0, 0.06), (0.02, 0.02, 0.06), STEEL)
            lever = col.add_body(name=f"{name}_faucet", pos=[0, 0, 0.12])
            j = lever.add_joint(name=f"{name}_faucet_joint", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0])
            j.range = list(FAUCET_RANGE)
            j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            j.frictionloss = 0.15  # N m: the detent holds the lever where it is left
            j.damping = [0.05, 0.0, 0.0]
            j.armature = 0.002
            box_geom(lever, f"{name}_faucet_lever", (0, 0, 0.05), (0.008, 0.012, 0.05), STEEL, mass=0.05)
            spec.add_exclude(bodyname1=f"{name}_faucet_column", bodyname2=f"{name}_faucet")
            info.articulated.append(
                ArticulatedPart("faucet", f"{name}_faucet_joint", (f"{name}_faucet_lever",))
            )
            info.objects.append(
                SceneObject(
                    "faucet",
                    "faucet",
                    f"{name}_faucet_column",
                    (0.04, 0.04, 0.22),
                    part_geom=f"{name}_faucet_lever",
                    joint=f"{name}_faucet_joint",
                )
            )
        return info

    return build


def add_saucepan(
    name: str,
    pos_xy: tuple[float, float],
    support_height: float,
    half: float = 0.08,
    height: float = 0.1,
    handle_length: float = 0.12,
    mass: float = 0.3,
) -> PartBuilder:
    """A square saucepan (inner half size ``half``, walls 8 mm) with a handle along -x (towards the robot)."""

    def build(spec: mujoco.MjSpec, rng: np.random.Generator) -> PartInfo:
        w = 0.008
        body = spec.worldbody.add_body(name=name, pos=[pos_xy[0], pos_xy[1], support_height + 1e-4])
        body.add_freejoint(name=f"{name}_free")
        ih = (height - w) / 2
        names = hollow_box(body, name, (half, half, ih), w, open_side="top", rgba=STEEL, mass=mass * 0.8)
        hz = height - 0.015
        box_geom(
            body,
            f"{name}_handle",
            (-half - w - handle_length / 2, 0, hz),
            (handle_length / 2, 0.012, 0.01),
            (0.15, 0.15, 0.15, 1.0),
            mass=mass * 0.2,
            friction=1.0,
        )
        names.append(f"{name}_handle")
        ext = (2 * (half + w) + handle_length, 2 * (half + w), height)
        return PartInfo(
            graspables=[name], touchable_geoms=names, objects=[SceneObject(name, "saucepan", name, ext)]
        )

    return build
