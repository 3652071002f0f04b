"""``refrigerating``: open the refrigerator, pick the item from the table, store it in the refrigerator.

Embodiment gap: the door is heavy and damped and its handle moves on a 0.54 m arc. The human, standing
still, pulls the handle straight back; TIAGo's stiff arm following that straight line fights the hinge
(force-torque limit, or the handle is torn out of the fingers: grasp loss). The adaptation keeps the arm
still and turns the whole base about the hinge axis, so the gripper follows the handle's arc. Inside,
the shelf has 25 cm of clearance: the item goes in with a side grasp (the human's is top-down).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safemimic.tasks.base import STYLES, EmbodimentGap, HumanStyle, Segment, Task
from safemimic.tasks.predicates import BaseNear, Grasped, InRegion, JointOpened, LiftedAndHeld
from safemimic.tasks.scenes.common import HomeScene, add_item, add_table
from safemimic.tasks.scenes.fridge import add_fridge
from safemimic.tasks.strategy import SIDE, TOP_DOWN, BaseTo, BaseTwist, Grip, HandTo, MoveHand, ReachTo, Step
from safemimic.video.segment import Verb
from safemimic.world.failure_mode import FailureMode

CARRY = (0.5, -0.25, 1.0)


@dataclass(frozen=True)
class RefrigeratingConfig:
    fridge_front_x: float = 1.8
    fridge_center_y: float = 0.5
    shelf_z: float = 0.85
    open_angle: float = 1.8  # rad the robot opens the door to: wide enough to drive in front of the shelf
    table_center: tuple[float, float] = (1.4, -0.9)
    table_height: float = 0.6
    item_xy: tuple[float, float] = (1.28, -0.8)
    item_half: tuple[float, float, float] = (0.025, 0.025, 0.05)
    open_fraction: float = 0.75  # of the 1.9 rad range (about 82 degrees)


class Refrigerating(Task):
    """Open the refrigerator, pick the item from the table and store it in the refrigerator."""

    name = "refrigerating"
    gap = EmbodimentGap(
        segment=2,
        expected=(FailureMode.FORCE_TORQUE, FailureMode.GRASP_LOSS),
        description="pulling the heavy door straight back fights the hinge: wrist overload or grasp loss",
        adaptation="turn the base about the hinge to follow the handle's arc; side grasp for the shelf",
    )

    @classmethod
    def default_config(cls) -> RefrigeratingConfig:
        return RefrigeratingConfig()

    def build_scene(self) -> HomeScene:
        c = self.config
        return HomeScene(
            self.name,
            [
                add_fridge("fridge", c.fridge_front_x, c.fridge_center_y, shelf_z=c.shelf_z),
                add_table("table", c.table_center, half=(0.25, 0.3, 0.02), height=c.table_height),
                add_item(
                    "item",
                    "bottle",
                    c.item_xy,
                    c.table_height,
                    c.item_half,
                    mass=0.2,
                    rgba=(0.95, 0.5, 0.1, 1),
                ),
            ],
            robot_start=(0.0, 0.0, 0.0),
        )

    @property
    def _hinge(self) -> np.ndarray:
        c = self.config
        return np.array([c.fridge_front_x - 0.02, c.fridge_center_y + 0.3])

    @property
    def _handle(self) -> np.ndarray:
        h = self._hinge
        return np.array([h[0] - 0.07, h[1] - 0.54, 1.0])

    def segments(self) -> tuple[Segment, ...]:
        c = self.config
        z0 = c.table_height + c.item_half[2]
        fx, fy = c.fridge_front_x, c.fridge_center_y
        return (
            Segment(Verb.NAVIGATE_TO, ("fridge",), BaseNear("fridge_door_handle")),
            Segment(Verb.REACH_FOR_AND_GRASP, ("fridge",), Grasped("fridge_door")),
            Segment(Verb.OPEN, ("fridge",), JointOpened("fridge_door_joint", c.open_fraction)),
            Segment(Verb.NAVIGATE_TO, ("item",), BaseNear("item")),
            Segment(Verb.REACH_FOR_AND_GRASP, ("item",), Grasped("item")),
            Segment(Verb.PICK, ("item",), LiftedAndHeld("item", z0, 0.05)),
            Segment(
                Verb.NAVIGATE_WITH, ("item", "fridge"), BaseNear("fridge_shelf_0", ((0.2, 1.0), (-0.6, 0.6)))
            ),
            Segment(
                Verb.PLACE,
                ("item", "fridge"),
                InRegion(
                    "item",
                    (fx, fy - 0.28, c.shelf_z),
                    (fx + 0.56, fy + 0.28, c.shelf_z + 0.25),
                    released=True,
                ),
            ),
        )

    def _pick_and_place(self, grasp: str, st: HumanStyle) -> list[Step]:
        c = self.config
        ix, iy = c.item_xy
        zc = c.table_height + c.item_half[2] + st.grasp_height
        place = np.array([c.fridge_front_x + 0.15, c.fridge_center_y - 0.18])
        hold_z = c.shelf_z + c.item_half[2] + 0.02
        if grasp == "side":
            grasp_steps: list[Step] = [
                ReachTo(4, (ix - 0.1, iy, zc), SIDE),
                MoveHand(4, (0.1, 0.0, 0.0)),
            ]
            carry: tuple[float, float, float, float] = SIDE
        else:
            gz = c.table_height + 2 * c.item_half[2] - 0.025 + st.grasp_height
            grasp_steps = [ReachTo(4, (ix, iy, gz + 0.06), TOP_DOWN), MoveHand(4, (0.0, 0.0, -0.06))]
            carry = TOP_DOWN
            hold_z = c.shelf_z + 2 * c.item_half[2] - 0.025 + 0.02
        return [
            ReachTo(3, CARRY, SIDE, frame="base"),
            BaseTo(3, ix - (0.55 if grasp == "side" else 0.45), iy + (0.2 if grasp == "side" else 0.3)),
            *grasp_steps,
            Grip(4, True, "item"),
            MoveHand(5, (0.0, 0.0, 0.08)),
            ReachTo(5, (0.45, -0.2, hold_z), carry, frame="base"),
            BaseTo(6, place[0] - 0.7, place[1] + 0.2),
            HandTo(7, (place[0], place[1], hold_z)),
            MoveHand(7, (0.0, 0.0, -0.015)),
            Grip(7, False),
            MoveHand(7, (-0.15, 0.0, 0.0)),
        ]

    def human_strategy(self, style: HumanStyle | None = None) -> list[Step]:
        st = style or STYLES["default"]
        h = self._handle
        return [
            ReachTo(0, CARRY, SIDE, frame="base"),
            BaseTo(0, h[0] - 0.55 - st.reach, h[1] + 0.2),
            ReachTo(1, (h[0] - 0.08, h[1], h[2] + st.grasp_height), SIDE),
            MoveHand(1, (0.08, 0.0, 0.0)),
            Grip(1, True, "fridge"),
            MoveHand(2, (-0.4, 0.0, 0.0), max_step=0.05),
            Grip(2, False),
            MoveHand(2, (-0.1, 0.0, 0.0)),
            *self._pick_and_place("top", st),
        ]

    def feasible_strategies(self) -> list[list[Step]]:
        c = self.config
        h = self._handle
        base = np.array([h[0] - 0.6, h[1] + 0.2])
        rel = self._hinge - base  # hinge in the base frame (yaw 0)
        w = -c.open_angle  # the door turns clockwise seen from above
        twist = (w * rel[1], -w * rel[0], w)  # body twist rotating the base about the hinge: v = -w z x c
        return [
            [
                ReachTo(0, CARRY, SIDE, frame="base"),
                BaseTo(0, float(base[0]), float(base[1])),
                ReachTo(1, (h[0] - 0.08, h[1], h[2]), SIDE),
                MoveHand(1, (0.08, 0.0, 0.0)),
                Grip(1, True, "fridge"),
                BaseTwist(2, (float(twist[0]), float(twist[1]), float(twist[2])), pieces=16),
                Grip(2, False),
                MoveHand(2, (-0.1, 0.0, 0.0), frame="base"),
                ReachTo(3, CARRY, SIDE, frame="base"),
                BaseTo(3, 0.6, 1.4, 0.0),  # around the open door
                *self._pick_and_place("side", STYLES["default"]),
            ]
        ]
