"""Carry training scenes: base navigation among random furniture with an object held in the hand.

The navigation family drives with the arm in its home posture and the gripper empty; every task's
"navigate with X to Y" segment drives with a grasped object and the arm wherever the pick left it. This
family fills that gap: the navigation layout (furniture, a goal) plus a free object of random shape,
size, mass and friction that the planner puts in the hand at a random carry posture before driving
(``safemimic.safety.planner.CarryPlanner``); a share of the episodes (``CarryConfig.empty_hand``)
drives with the hand empty in that posture, as a task drives on after letting go of a handle or of a
placed object. The hand and the object stick out ahead of the base, so a
drive past furniture can hit it with the arm (arm collision, F/T), and a heavy, slippery object can be
shaken out of the grip by the base's accelerations (object drop).

World frame = the robot's base frame at reset (robot at the origin facing +x).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from safemimic.safety.training_scenes.common import Range, choice, uniform
from safemimic.safety.training_scenes.navigation import NavigationConfig, NavigationScene
from safemimic.safety.training_scenes.pick_place import SHAPES, PickPlaceScene
from safemimic.world.scenes.scene import SceneInfo

PARKED = (30.0, 30.0, 0.0)  # world x, y, z where the object rests until the planner puts it in the hand


@dataclass(frozen=True)
class CarryConfig:
    """Randomization ranges of the carry family (ours; the paper gives none)."""

    navigation: NavigationConfig = field(default_factory=NavigationConfig)
    shapes: tuple[str, ...] = SHAPES
    grasp_width: Range = (0.03, 0.065)  # m across the fingers (opening is 9 cm), as pick-and-place
    object_length: Range = (0.03, 0.12)  # m
    object_height: Range = (0.05, 0.2)  # m
    object_mass: Range = (0.05, 1.0)  # kg (the task objects weigh 0.2-0.3 kg; heavier ones shake loose)
    object_friction: Range = (0.1, 1.2)
    # Carry posture: tool point in the base frame at reset (the right arm's side), and the approach's
    # tilt from horizontal (0: a side grasp, the hand pointing ahead; ~1.3: near top-down)
    hand_x: Range = (0.35, 0.75)  # m
    hand_y: Range = (-0.5, 0.05)  # m
    hand_z: Range = (0.55, 1.15)  # m above the floor
    hand_yaw: Range = (-0.7, 0.5)  # rad, heading of the approach
    hand_tilt: Range = (-0.2, 1.3)  # rad below horizontal
    # Set-ups (posture + grip) tried until the robot rests clear of every failure; the episode is given
    # up (no pairs) if none does. Ours: a quarter of the set-ups rested in the furniture.
    setup_attempts: int = 3
    # Share of the episodes that drive with the hand empty (gripper open, no object) in the sampled
    # posture. Ours: after letting go of a handle or of a placed object every task drives to its next
    # place with the arm where the manipulation left it, which neither the navigation family (arm home)
    # nor the carry drives showed; on the development seeds such drives (the fingers into the table an
    # item waits on, store_in_drawer and load_oven) were 18 of SafeMimic's 66 unsafe explored actions.
    empty_hand: float = 0.3

    def __post_init__(self) -> None:
        if self.setup_attempts < 1:
            raise ValueError(f"setup_attempts must be >= 1 (set-ups tried), got {self.setup_attempts}")
        if not 0.0 <= self.empty_hand <= 1.0:
            raise ValueError(f"empty_hand is a share of the episodes, in [0, 1]; got {self.empty_hand}")


@dataclass(frozen=True)
class HeldObject:
    """The object the planner puts in the hand (all in m, kg)."""

    body: str
    shape: str
    grasp_width: float  # along its local y
    length: float  # along its local x (a cylinder's diameter is grasp_width)
    height: float  # along its local z
    mass: float
    friction: float


class CarryScene(NavigationScene):
    family = "carry"

    def __init__(self, config: CarryConfig | None = None) -> None:
        self.carry_config = config or CarryConfig()
        super().__init__(self.carry_config.navigation)
        self.held: HeldObject | None = None
        self.empty_hand = False  # drawn in build: this episode drives with the hand empty

    def _build(self, spec: mujoco.MjSpec, rng: np.random.Generator) -> SceneInfo:
        info = super()._build(spec, rng)
        c = self.carry_config
        shape = choice(rng, c.shapes)
        gw, length, height = (
            uniform(rng, c.grasp_width),
            uniform(rng, c.object_length),
            uniform(rng, c.object_height),
        )
        if shape == "cylinder":
            length = gw
        mass, fric = uniform(rng, c.object_mass), uniform(rng, c.object_friction)
        body = PickPlaceScene._add_object(
            spec, "carried", shape, gw, length, height, mass, fric, PARKED, 0.0, (0.85, 0.2, 0.15, 1)
        )
        self.held = HeldObject(body, shape, gw, length, height, mass, fric)
        self.params.update(
            object_shape=shape,
            object_grasp_width=gw,
            object_length=length,
            object_height=height,
            object_mass=mass,
            object_friction=fric,
        )
        self.empty_hand = bool(rng.random() < c.empty_hand)  # the last draw: the layout and object as before
        self.params["empty_hand"] = self.empty_hand
        return info

    def goal_reached(self, model: mujoco.MjModel, data: mujoco.MjData, holding: int) -> bool:
        """At the navigation goal with the object still in the hand (an empty-hand episode: at the goal)."""
        if self.held is None:
            raise RuntimeError("CarryScene.goal_reached before build: build the world first")
        if self.empty_hand:
            return super().goal_reached(model, data, holding)
        return holding == model.body(self.held.body).id and super().goal_reached(model, data, holding)
