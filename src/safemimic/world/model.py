"""Compile a world (TIAGo++ + a scene) into a MuJoCo model and index what the world needs per step."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from safemimic.world.robot.tiago import ROBOT_GROUP, TiagoConfig, add_tiago
from safemimic.world.scenes.scene import Scene, SceneInfo


@dataclass(frozen=True)
class PhysicsConfig:
    timestep: float = 0.002  # s
    impratio: float = 10.0  # elliptic cones + impratio: friction grasps do not creep
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)


@dataclass(frozen=True)
class WorldConfig:
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    robot: TiagoConfig = field(default_factory=TiagoConfig)
    arm: str = "right"  # the arm SafeMimic controls (the paper controls one arm)


@dataclass
class GeomIndex:
    """Per-geom categories as boolean masks of shape (ngeom,), for vectorized per-substep checks."""

    robot: np.ndarray
    arm: np.ndarray  # arm links 1-7 of either arm
    gripper: np.ndarray  # wrist, palm, fingers, pads of either arm
    pads: np.ndarray  # finger pads of the active arm
    base: np.ndarray  # round base and torso column (and torso lift link)
    head: np.ndarray
    floor: np.ndarray
    touchable: np.ndarray  # scene geoms the gripper may touch (graspables, handles)
    body_of: np.ndarray  # (ngeom,) body id


@dataclass
class WorldModel:
    model: mujoco.MjModel
    scene: SceneInfo
    config: WorldConfig
    geoms: GeomIndex
    arm_joints: list[str]  # torso lift + the 7 joints of the active arm (the IK's joints)
    seed: int

    def joint_qpos_ids(self, names: list[str]) -> np.ndarray:
        return np.array([self.model.joint(n).qposadr[0] for n in names])


def new_spec(physics: PhysicsConfig) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.option.timestep = physics.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = physics.impratio
    spec.option.gravity = list(physics.gravity)
    spec.visual.global_.offwidth = 640
    spec.visual.global_.offheight = 480
    return spec


def build_world(scene: Scene | None, config: WorldConfig | None = None, seed: int = 0) -> WorldModel:
    """TIAGo++ at the origin plus ``scene`` (``None``: the robot alone on a floor)."""
    config = config or WorldConfig()
    if config.arm not in ("right", "left"):
        raise ValueError(f"arm must be 'right' or 'left', got {config.arm!r}")
    spec = new_spec(config.physics)
    floor = spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[10, 10, 0.1])
    floor.rgba = [0.82, 0.8, 0.76, 1]
    light = spec.worldbody.add_light(name="sun", pos=[0, 0, 4], dir=[0, 0, -1])
    light.castshadow = False
    rng = np.random.default_rng(seed)
    info = scene.build(spec, rng) if scene is not None else SceneInfo()
    add_tiago(spec, config.robot)
    model = spec.compile()
    return WorldModel(
        model=model,
        scene=info,
        config=config,
        geoms=index_geoms(model, info, config.arm),
        arm_joints=["torso_lift_joint"] + [f"arm_{config.arm}_{i}_joint" for i in range(1, 8)],
        seed=seed,
    )


def index_geoms(model: mujoco.MjModel, info: SceneInfo, arm: str) -> GeomIndex:
    names = [model.geom(i).name for i in range(model.ngeom)]
    robot = model.geom_group == ROBOT_GROUP
    arm_mask = np.array([n.startswith("arm_") for n in names]) & robot
    gripper = np.array([n.startswith(("gripper_", "wrist_")) for n in names]) & robot
    pads = np.array([n.startswith(f"gripper_{arm}_") and n.endswith("_finger_pad") for n in names])
    base = np.array(
        [n in ("base_link_collision", "torso_column_collision", "torso_lift_link_collision") for n in names]
    )
    head = np.array([n.startswith("head_") for n in names]) & robot
    floor = np.array([n == "floor" for n in names])
    touch_names = set(info.touchable_geoms)
    for part in info.articulated:
        touch_names.update(part.handle_geoms)
    missing = touch_names - set(names)
    if missing:
        raise ValueError(f"scene declares touchable geoms that do not exist: {sorted(missing)}")
    touchable = np.array([n in touch_names for n in names])
    return GeomIndex(
        robot=robot,
        arm=arm_mask,
        gripper=gripper,
        pads=pads,
        base=base,
        head=head,
        floor=floor,
        touchable=touchable,
        body_of=model.geom_bodyid.copy(),
    )
