"""Shared pieces of the training scenes: ranges, sampling helpers, the scene base class and geometry helpers.

Every training scene is a :class:`TrainingScene`: a :class:`~safemimic.world.scenes.scene.Scene` whose
``build`` draws all its randomization from the ``rng`` it is given (the world seeds it from the episode
seed), and records what it drew in :attr:`TrainingScene.params` (a JSON-serialisable dict, stored per
episode in the dataset) and in a family-specific ``layout`` (ground-truth geometry for the scripted
planner: where the handle is, where the object and the goal region are, where the furniture is).

Frames: world z up; the robot starts at the world origin facing +x (so the base frame equals the world
frame at reset). Geometry given "in the base frame" below is the base frame at reset.
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import mujoco
import numpy as np

from safemimic.world.scenes.scene import Scene, SceneInfo

Range = tuple[float, float]  # (low, high), sampled uniformly


def uniform(rng: np.random.Generator, r: Range) -> float:
    """One uniform sample of ``r`` as a Python float (JSON-friendly)."""
    lo, hi = r
    if hi < lo:
        raise ValueError(f"range {r} has high < low; give (low, high)")
    return float(rng.uniform(lo, hi)) if hi > lo else float(lo)


def choice(rng: np.random.Generator, options: tuple[str, ...]) -> str:
    if not options:
        raise ValueError("an empty tuple of options cannot be sampled; give at least one")
    return str(options[int(rng.integers(len(options)))])


@dataclass(frozen=True)
class SensorRandomization:
    """Per-episode sensor parameters (drawn by the collector, applied to the robot's camera config).

    Deviation: the paper does not give the randomization of its simulated depth; std grows with depth
    squared like a structured-light sensor (see ``safemimic.world.sensors.point_cloud``); 0-12 mm at 1 m
    brackets the Astra's published noise.
    """

    depth_noise_std: Range = (0.0, 0.012)  # m at 1 m depth

    def sample(self, rng: np.random.Generator) -> dict[str, float]:
        return {"depth_noise_std": uniform(rng, self.depth_noise_std)}


class TrainingScene(Scene):
    """A domain-randomized scene for safety data. Subclasses set ``family`` and implement ``_build``."""

    family: ClassVar[str] = "training"

    start_torso: Range = (0.15, 0.33)  # m, torso lift of the start posture (home is 0.25; range [0, 0.35])

    def __init__(self) -> None:
        self.params: dict[str, Any] = {}
        self.home_torso = 0.25  # m; drawn in build, applied by the collector to the robot's home posture

    def build(self, spec: mujoco.MjSpec, rng: np.random.Generator) -> SceneInfo:
        """Draw the start torso height, then the scene (``_build``); record everything in ``params``."""
        self.params = {}
        self.home_torso = uniform(rng, self.start_torso)
        info = self._build(spec, rng)
        self.params["family"] = self.family
        self.params["home_torso"] = self.home_torso
        return info

    @abstractmethod
    def _build(self, spec: mujoco.MjSpec, rng: np.random.Generator) -> SceneInfo:
        """Add the bodies, fill ``self.params`` and the layout, return the scene's declarations."""

    @abstractmethod
    def goal_reached(self, model: mujoco.MjModel, data: mujoco.MjData, holding: int) -> bool:
        """Whether the family's generic goal holds in this state (``holding``: held body id or -1)."""


HOME_TOOL_HEIGHT = 0.75  # m, tool point height of the home posture at torso lift 0.25 (world.robot)


def home_tool_height(torso: float) -> float:
    """Height (m) of the tool point in the home posture with the torso at ``torso`` m."""
    return HOME_TOOL_HEIGHT + torso - 0.25


# -- geometry helpers -------------------------------------------------------------------------------


def yaw_quat(yaw: float) -> list[float]:
    """Quaternion (w, x, y, z) of a rotation by ``yaw`` rad about world z."""
    return [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]


def yaw_matrix(yaw: float) -> np.ndarray:
    """(3, 3) rotation about z."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def pitch_matrix(angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` rad about +y."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def pitch_quat(angle: float) -> list[float]:
    """wxyz quaternion of :func:`pitch_matrix`."""
    return [float(np.cos(angle / 2)), 0.0, float(np.sin(angle / 2)), 0.0]


def add_box(
    body: mujoco.MjsBody,
    name: str,
    pos: list[float] | np.ndarray,
    half: list[float] | np.ndarray,
    *,
    friction: float = 1.0,
    rgba: tuple[float, float, float, float] = (0.6, 0.5, 0.4, 1.0),
    mass: float | None = None,
    quat: list[float] | None = None,
) -> mujoco.MjsGeom:
    """A box geom (group 0) on ``body`` at ``pos`` (body frame) with half sizes ``half`` (m)."""
    g = body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[float(v) for v in half],
        pos=[float(v) for v in pos],
        rgba=list(rgba),
    )
    if quat is not None:
        g.quat = quat
    g.friction = [float(friction), 0.01, 0.001]
    g.group = 0
    if mass is not None:
        g.mass = float(mass)
    return g


def rect_distance(p: np.ndarray, center: np.ndarray, half: np.ndarray, yaw: float) -> float:
    """Distance (m) from a 2-D point ``p`` to an oriented rectangle (centre, half extents, yaw); 0 inside."""
    c, s = np.cos(yaw), np.sin(yaw)
    d = np.asarray(p, dtype=np.float64) - np.asarray(center, dtype=np.float64)
    local = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
    out = np.maximum(np.abs(local) - np.asarray(half), 0.0)
    return float(np.linalg.norm(out))
