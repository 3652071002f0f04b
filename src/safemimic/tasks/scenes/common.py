"""Shared pieces of the home scenes: a composable scene, static boxes, free items, and object records.

Every scene part is a small function ``add_*(spec, ...) -> PartInfo`` that adds one piece of furniture or
one object to ``spec.worldbody`` (world frame: z up, metres, radians). :class:`HomeScene` calls a list of
parts and merges what they declare into one :class:`~safemimic.world.scenes.scene.SceneInfo`, plus the
:class:`SceneObject` records that the demonstration generator reports as detections.

Contacts are kept few on purpose: furniture is static (static/static pairs are never checked), moving
parts are children of their furniture (parent/child pairs are filtered by MuJoCo), geoms are boxes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from safemimic.world.scenes.scene import ArticulatedPart, Scene, SceneInfo, add_box_body

Vec3 = tuple[float, float, float]
WOOD = (0.55, 0.4, 0.25, 1.0)
WHITE = (0.92, 0.92, 0.9, 1.0)
STEEL = (0.7, 0.72, 0.75, 1.0)
CARDBOARD = (0.72, 0.55, 0.35, 1.0)


@dataclass(frozen=True)
class SceneObject:
    """A semantic object of the scene, as a detector would report it.

    ``body`` is the body whose position is the detection (for articulated objects: the fixed body),
    ``part_geom`` the geom of the moving part's handle (articulated objects only), ``extents`` the
    axis-aligned size (m) of the object in the world frame.
    """

    name: str
    category: str
    body: str
    extents: Vec3
    part_geom: str | None = None
    joint: str | None = None

    @property
    def articulated(self) -> bool:
        return self.part_geom is not None


@dataclass
class PartInfo:
    """What one scene part declares (merged by :class:`HomeScene`)."""

    graspables: list[str] = field(default_factory=list)
    articulated: list[ArticulatedPart] = field(default_factory=list)
    touchable_geoms: list[str] = field(default_factory=list)
    objects: list[SceneObject] = field(default_factory=list)


PartBuilder = Callable[[mujoco.MjSpec, np.random.Generator], PartInfo]


class HomeScene(Scene):
    """A scene made of parts (see the module docstring). ``objects`` is filled by :meth:`build`."""

    def __init__(
        self,
        name: str,
        parts: Sequence[PartBuilder],
        robot_start: tuple[float, float, float],
        workspace: tuple[Vec3, Vec3] = ((0.15, -1.2, 0.02), (2.0, 1.2, 1.8)),
    ) -> None:
        self.name = name
        self.parts = tuple(parts)
        self.robot_start = robot_start
        self.workspace = workspace
        self.objects: list[SceneObject] = []

    def build(self, spec: mujoco.MjSpec, rng: np.random.Generator) -> SceneInfo:
        info = SceneInfo(robot_start=self.robot_start, workspace=self.workspace)
        self.objects = []
        for part in self.parts:
            p = part(spec, rng)
            info.graspables += p.graspables
            info.articulated += p.articulated
            info.touchable_geoms += p.touchable_geoms
            self.objects += p.objects
        names = [o.name for o in self.objects]
        if len(set(names)) != len(names):
            raise ValueError(f"scene {self.name!r} has duplicate object names {names}; rename a part")
        return info


def box_geom(
    body: mujoco.MjsBody,
    name: str,
    pos: Sequence[float],
    half: Sequence[float],
    rgba: tuple[float, float, float, float] = WOOD,
    *,
    friction: float = 0.8,
    mass: float | None = None,
    collide: bool = True,
) -> mujoco.MjsGeom:
    """Add a box geom (group 0) to ``body`` at ``pos`` (body frame) with half sizes ``half``."""
    g = body.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=list(half), pos=list(pos), rgba=list(rgba)
    )
    g.friction = [friction, 0.01, 0.001]
    g.group = 0
    if mass is not None:
        g.mass = mass
    if not collide:
        g.contype = 0
        g.conaffinity = 0
        g.group = 1
    return g


def add_table(
    name: str, center: tuple[float, float], half: Vec3 = (0.3, 0.5, 0.02), height: float = 0.72
) -> PartBuilder:
    """A static table whose top surface is at ``height``; ``center`` is the world (x, y) of the top.

    Legs are set 10 cm in from the corners: TIAGo's tucked left arm reaches 0.36 m ahead of the base."""

    def build(spec: mujoco.MjSpec, rng: np.random.Generator) -> PartInfo:
        hx, hy, hz = half
        body = add_box_body(spec.worldbody, name, (center[0], center[1], height - hz), half, rgba=WOOD)
        leg_h = (height - 2 * hz) / 2
        for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
            box_geom(
                body,
                f"{name}_leg_{i}",
                (sx * (hx - 0.1), sy * (hy - 0.1), -hz - leg_h),
                (0.025, 0.025, leg_h),
            )
        return PartInfo(objects=[SceneObject(name, "table", name, (2 * hx, 2 * hy, height))])

    return build


def add_item(
    name: str,
    category: str,
    pos_xy: tuple[float, float],
    support_height: float,
    half: Vec3,
    *,
    mass: float = 0.2,
    rgba: tuple[float, float, float, float] = (0.85, 0.2, 0.15, 1.0),
    friction: float = 1.0,
) -> PartBuilder:
    """A free box-shaped item standing on a surface at ``support_height`` (graspable, touchable)."""

    def build(spec: mujoco.MjSpec, rng: np.random.Generator) -> PartInfo:
        pos = (pos_xy[0], pos_xy[1], support_height + half[2] + 1e-4)
        add_box_body(spec.worldbody, name, pos, half, rgba=rgba, free=True, mass=mass, friction=friction)
        ext = (2 * half[0], 2 * half[1], 2 * half[2])
        return PartInfo(
            graspables=[name], touchable_geoms=[name], objects=[SceneObject(name, category, name, ext)]
        )

    return build


def hollow_box(
    body: mujoco.MjsBody,
    prefix: str,
    inner: Vec3,
    wall: float,
    *,
    open_side: str = "top",
    rgba: tuple[float, float, float, float] = CARDBOARD,
    base_z: float = 0.0,
    mass: float | None = None,
) -> list[str]:
    """Five box geoms forming a box with inner half sizes ``inner`` and one open side ('top' or '-x').

    The inner cavity is centred at (0, 0, base_z + wall + inner_z) of ``body``. Returns the geom names."""
    ix, iy, iz = inner
    cz = base_z + wall + iz
    w = wall / 2
    specs: dict[str, tuple[Vec3, Vec3]] = {
        "bottom": ((0.0, 0.0, base_z + w), (ix + wall, iy + wall, w)),
        "top": ((0.0, 0.0, cz + iz + w), (ix + wall, iy + wall, w)),
        "px": ((ix + w, 0.0, cz), (w, iy + wall, iz)),
        "nx": ((-ix - w, 0.0, cz), (w, iy + wall, iz)),
        "py": ((0.0, iy + w, cz), (ix, w, iz)),
        "ny": ((0.0, -iy - w, cz), (ix, w, iz)),
    }
    skip = {"top": "top", "-x": "nx", "+x": "px"}[open_side]
    names = []
    for k, (p, h) in specs.items():
        if k == skip:
            continue
        n = f"{prefix}_{k}"
        box_geom(body, n, p, h, rgba, mass=None if mass is None else mass / 5)
        names.append(n)
    return names
