"""Small scenes that construct each unsafe case for the failure-detector tests."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pytest

from safemimic.world.robot.mujoco_robot import MujocoRobot
from safemimic.world.scenes import ArticulatedPart, Scene, SceneInfo, TabletopScene
from safemimic.world.scenes.scene import add_box_body
from safemimic.world.scenes.tabletop import TabletopConfig


class LowObstacleScene(Scene):
    """A 15 cm high block 0.45 m ahead of the base: only the base can hit it."""

    name = "low_obstacle"

    def build(self, spec: mujoco.MjSpec, rng: np.random.Generator) -> SceneInfo:
        add_box_body(spec.worldbody, "block", (0.85, 0.0, 0.075), (0.1, 0.4, 0.075))
        return SceneInfo()


@dataclass(frozen=True)
class DrawerConfig:
    handle_friction: float = 1.0


class SlipperyHandleScene(Scene):
    """A fixed frame with a sliding panel whose handle bar sits at the gripper's home pose."""

    name = "slippery_handle"

    def __init__(self, handle_friction: float = 0.05) -> None:
        self.handle_friction = handle_friction

    def build(self, spec: mujoco.MjSpec, rng: np.random.Generator) -> SceneInfo:
        panel = spec.worldbody.add_body(name="panel", pos=[0.75, -0.2, 0.75])
        panel.add_joint(
            name="panel_slide",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[1, 0, 0],
            range=[-0.3, 0.3],
            damping=5.0,
        )
        panel.add_geom(name="panel", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.2, 0.2], pos=[0.08, 0, 0])
        h = panel.add_geom(
            name="panel_handle", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.05, 0.012, 0.05], pos=[-0.2, 0, 0]
        )
        h.friction = [self.handle_friction, 0.005, 0.0001]
        panel.add_geom(
            name="panel_bar", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.08, 0.01, 0.01], pos=[-0.07, 0, 0.06]
        )
        return SceneInfo(
            articulated=[ArticulatedPart("panel", "panel_slide", ("panel_handle",))],
            touchable_geoms=["panel_handle"],
        )


def make_robot(scene: Scene | None) -> MujocoRobot:
    r = MujocoRobot(scene)
    r.reset(seed=0)
    return r


@pytest.fixture
def tabletop_robot() -> MujocoRobot:
    return make_robot(TabletopScene())


@pytest.fixture
def free_robot() -> MujocoRobot:
    return make_robot(None)


def heavy_box_scene() -> TabletopScene:
    return TabletopScene(TabletopConfig(box_mass=6.0))
