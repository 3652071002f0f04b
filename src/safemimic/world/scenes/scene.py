"""Base class of scenes: a scene builds its bodies into an ``MjSpec`` and declares its semantics.

Conventions every scene follows (the world, the sensors and the failure detectors rely on them):

* all scene geoms are in geom groups 0 or 1 (the robot uses group 2, skipped by the depth camera);
* the floor is the world-body geom named ``floor``; furniture and objects are bodies of their own;
* free objects the robot may pick are bodies with a free joint, listed in ``SceneInfo.graspables``;
* articulated parts (drawers, doors, faucets) list their joint and their handle geoms;
* ``SceneInfo.touchable_geoms`` are geoms the gripper may touch without it counting as an arm collision
  (the graspable objects, handles, the eraser); everything else touching the arm is a collision.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import mujoco
import numpy as np


@dataclass(frozen=True)
class ArticulatedPart:
    """A movable part of the scene: ``joint`` (hinge or slide) and the geoms of its handle."""

    name: str
    joint: str
    handle_geoms: tuple[str, ...]


@dataclass
class SceneInfo:
    """What a scene declares after building. Names refer to bodies/geoms/joints of the compiled model."""

    graspables: list[str] = field(default_factory=list)  # free-joint bodies
    articulated: list[ArticulatedPart] = field(default_factory=list)
    touchable_geoms: list[str] = field(default_factory=list)
    robot_start: tuple[float, float, float] = (0.0, 0.0, 0.0)  # base x, y (m), yaw (rad) in the world
    workspace: tuple[tuple[float, float, float], tuple[float, float, float]] = (
        (0.2, -1.2, 0.02),
        (2.2, 1.2, 2.0),
    )
    # point-cloud crop box (lo, hi) in the robot base frame, m


class Scene(ABC):
    """A scene adds its bodies to the world body of ``spec`` and returns what it contains."""

    name: str = "scene"

    @abstractmethod
    def build(self, spec: mujoco.MjSpec, rng: np.random.Generator) -> SceneInfo:
        """Add bodies to ``spec.worldbody``; randomize with ``rng`` only (for domain randomization)."""


def add_box_body(
    parent: mujoco.MjsBody,
    name: str,
    pos: tuple[float, float, float] | list[float] | np.ndarray,
    half_size: tuple[float, float, float] | list[float],
    *,
    rgba: tuple[float, float, float, float] = (0.6, 0.45, 0.3, 1.0),
    free: bool = False,
    mass: float | None = None,
    friction: float = 1.0,
    quat: tuple[float, float, float, float] | list[float] = (1.0, 0.0, 0.0, 0.0),
) -> mujoco.MjsBody:
    """A body with one box geom named ``name`` (free-floating if ``free``)."""
    body = parent.add_body(name=name, pos=list(pos), quat=list(quat))
    if free:
        body.add_freejoint(name=f"{name}_free")
    g = body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=list(half_size), rgba=list(rgba))
    g.friction = [friction, 0.01, 0.001]
    if mass is not None:
        g.mass = mass
    return body
