"""Shelves: a two-board wall shelf above a sink counter, and a freestanding bookshelf (``shelving``).

Both leave a small clearance (22 cm by default) between the board an item goes on and the board above:
a top-down grasp puts the gripper's palm and wrist above the item, into the board above; a side grasp
slides in under it.
"""

from __future__ import annotations

import mujoco
import numpy as np

from safemimic.tasks.scenes.common import WHITE, WOOD, PartBuilder, PartInfo, SceneObject, box_geom


def _boards(
    body: mujoco.MjsBody, name: str, levels: tuple[float, ...], half_depth: float, half_width: float, t: float
) -> None:
    for i, z in enumerate(levels):  # z = top surface of the board, body frame
        box_geom(body, f"{name}_board_{i}", (0.0, 0.0, z - t), (half_depth, half_width, t), WHITE)
    top = max(levels)
    for s in (-1, 1):
        box_geom(
            body,
            f"{name}_side_{'l' if s > 0 else 'r'}",
            (0.0, s * (half_width + t), top / 2),
            (half_depth, t, top / 2),
            WOOD,
        )
    box_geom(body, f"{name}_back", (half_depth + t, 0.0, top / 2), (t, half_width + 2 * t, top / 2), WOOD)


def add_wall_shelf(
    name: str,
    front_x: float,
    center_y: float,
    board_z: float = 1.0,
    clearance: float = 0.22,
    half_depth: float = 0.14,
    half_width: float = 0.35,
    yaw: float = 0.0,
) -> PartBuilder:
    """Two boards (item board top at ``board_z``, the one above ``clearance`` higher) facing -x (rotated by
    ``yaw`` about the front centre). The boards hang on a back panel mounted from ``board_z - 0.2``."""

    def build(spec: mujoco.MjSpec, rng: np.random.Generator) -> PartInfo:
        c, s = np.cos(yaw), np.sin(yaw)
        cx, cy = front_x + c * half_depth, center_y + s * half_depth
        body = spec.worldbody.add_body(
            name=name, pos=[cx, cy, 0.0], quat=[np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]
        )
        t = 0.01
        levels = (board_z, board_z + clearance + 2 * t)
        for i, z in enumerate(levels):
            box_geom(body, f"{name}_board_{i}", (0.0, 0.0, z - t), (half_depth, half_width, t), WHITE)
        for sg in (-1, 1):
            box_geom(
                body,
                f"{name}_side_{'l' if sg > 0 else 'r'}",
                (0.0, sg * (half_width + t), board_z + clearance / 2),
                (half_depth, t, clearance / 2 + 2 * t),
                WOOD,
            )
        box_geom(
            body, f"{name}_back", (half_depth + t, 0.0, board_z + 0.05), (t, half_width + 2 * t, 0.25), WOOD
        )
        ext = (2 * half_depth, 2 * half_width, clearance)
        obj = SceneObject(name, "shelf", name, ext)
        return PartInfo(objects=[obj])

    return build


def add_bookshelf(
    name: str,
    front_x: float,
    center_y: float,
    levels: tuple[float, ...] = (0.05, 0.45, 0.88, 1.12),
    half_depth: float = 0.16,
    half_width: float = 0.4,
) -> PartBuilder:
    """A freestanding bookshelf facing -x; ``levels`` are board tops (the item goes on the third by
    default, whose clearance to the fourth is 22 cm)."""

    def build(spec: mujoco.MjSpec, rng: np.random.Generator) -> PartInfo:
        body = spec.worldbody.add_body(name=name, pos=[front_x + half_depth, center_y, 0.0])
        _boards(body, name, levels, half_depth, half_width, 0.01)
        ext = (2 * half_depth, 2 * half_width, max(levels))
        return PartInfo(objects=[SceneObject(name, "bookshelf", name, ext)])

    return build
