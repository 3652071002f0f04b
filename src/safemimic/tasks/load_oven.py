"""``load_oven``: open the oven, pick the item, place it in the oven, close the oven.

Embodiment gap: the oven cavity is 20 cm high. The human grasps the item top-down; TIAGo's palm and
wrist sit above a top-down grasp point and hit the cavity's ceiling while sliding the item in (arm
collision). A side grasp at item height slides in. The bottom-hinged door is opened by pulling its handle
(wrist rolled -90 degrees so the fingers close vertically on the bar) past ~20 degrees and letting it fall
open; it is closed by lifting its free edge back up with the closed gripper: after placing the item the
human steps back from the open door (0.16 m), reaches under it with the closed hand and pushes it shut,
three segments (``navigate_to``, ``reach_for_and_grasp``, ``close`` the oven) as the parser sees them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safemimic.tasks.base import STYLES, EmbodimentGap, HumanStyle, Segment, Task
from safemimic.tasks.predicates import BaseNear, Grasped, InRegion, JointOpened, LiftedAndHeld, ToolNear
from safemimic.tasks.scenes.common import HomeScene, add_item, add_table
from safemimic.tasks.scenes.oven import add_oven
from safemimic.tasks.strategy import (
    SIDE,
    TOP_DOWN,
    BaseTo,
    Grip,
    HandTo,
    MoveHand,
    ReachTo,
    Step,
    Wait,
    rolled,
)
from safemimic.video.segment import Verb
from safemimic.world.failure_mode import FailureMode

CARRY = (0.5, -0.25, 1.0)


@dataclass(frozen=True)
class LoadOvenConfig:
    oven_front_x: float = 1.6
    oven_center_y: float = 0.0
    counter_height: float = 0.6  # the oven stands on a low counter (top-down reach, see boxing)
    table_center: tuple[float, float] = (1.5, -1.0)
    table_height: float = 0.6
    item_xy: tuple[float, float] = (1.35, -0.95)
    item_half: tuple[float, float, float] = (0.025, 0.025, 0.04)
    pull: float = 0.09  # m the handle is pulled before the door falls open
    open_fraction: float = 0.8  # of the 1.5 rad range


class LoadOven(Task):
    """Open the oven, pick the item, place it in the oven and close the oven."""

    name = "load_oven"
    gap = EmbodimentGap(
        segment=7,
        expected=(FailureMode.ARM_COLLISION,),
        description="a top-down grasp leaves TIAGo's palm above the item: it hits the 20 cm cavity's ceiling",
        adaptation="side grasp at item height",
    )

    @classmethod
    def default_config(cls) -> LoadOvenConfig:
        return LoadOvenConfig()

    def build_scene(self) -> HomeScene:
        c = self.config
        return HomeScene(
            self.name,
            [
                add_table(
                    "counter",
                    (c.oven_front_x + 0.2, c.oven_center_y),
                    half=(0.25, 0.35, 0.02),
                    height=c.counter_height,
                ),
                add_oven("oven", c.oven_front_x, c.oven_center_y, c.counter_height),
                add_table("table", c.table_center, half=(0.25, 0.3, 0.02), height=c.table_height),
                add_item(
                    "item", "food", c.item_xy, c.table_height, c.item_half, mass=0.2, rgba=(0.8, 0.6, 0.3, 1)
                ),
            ],
            robot_start=(0.0, 0.0, 0.0),
        )

    @property
    def _hinge(self) -> np.ndarray:
        c = self.config
        return np.array([c.oven_front_x - 0.01, c.oven_center_y, c.counter_height])

    def segments(self) -> tuple[Segment, ...]:
        c = self.config
        fx, fy, h = c.oven_front_x, c.oven_center_y, c.counter_height
        z0 = c.table_height + c.item_half[2]
        return (
            Segment(Verb.NAVIGATE_TO, ("oven",), BaseNear("oven_door_handle")),
            Segment(Verb.REACH_FOR_AND_GRASP, ("oven",), Grasped("oven_door")),
            Segment(Verb.OPEN, ("oven",), JointOpened("oven_door_joint", c.open_fraction)),
            Segment(Verb.NAVIGATE_TO, ("item",), BaseNear("item")),
            Segment(Verb.REACH_FOR_AND_GRASP, ("item",), Grasped("item")),
            Segment(Verb.PICK, ("item",), LiftedAndHeld("item", z0, 0.04)),
            Segment(Verb.NAVIGATE_WITH, ("item", "oven"), BaseNear("oven_bottom", ((0.2, 1.0), (-0.6, 0.6)))),
            Segment(
                Verb.PLACE,
                ("item", "oven"),
                InRegion("item", (fx + 0.02, fy - 0.2, h), (fx + 0.36, fy + 0.2, h + 0.22), released=True),
            ),
            # the human steps back from the open door and lifts it shut from below with the closed hand
            Segment(Verb.NAVIGATE_TO, ("oven",), BaseNear("oven_door_handle", ((0.2, 1.0), (-0.6, 0.6)))),
            Segment(Verb.REACH_FOR_AND_GRASP, ("oven",), ToolNear("oven_door", 0.08)),
            Segment(Verb.CLOSE, ("oven",), JointOpened("oven_door_joint", 0.05, closed=True)),
        )

    def _open(self) -> list[Step]:
        hx, hy, hz = self._hinge
        handle = (hx - 0.05, hy, hz + 0.21)
        q = rolled(SIDE, -np.pi / 2)
        return [
            ReachTo(0, CARRY, SIDE, frame="base"),
            BaseTo(0, handle[0] - 0.6, hy + 0.2),
            ReachTo(1, (handle[0] - 0.08, hy, handle[2]), q),
            MoveHand(1, (0.08, 0.0, 0.0)),
            Grip(1, True, "oven"),
            MoveHand(2, (-self.config.pull, 0.0, -0.02), max_step=0.02),
            Grip(2, False),
            MoveHand(2, (-0.06, 0.0, 0.04)),
            Wait(2, 1.5),
        ]

    def _close(self) -> list[Step]:
        hx, hy, hz = self._hinge
        r = 0.18  # push point on the door's outer face, from the hinge
        steps: list[Step] = [
            ReachTo(8, CARRY, SIDE, frame="base"),
            BaseTo(8, hx - 0.75, hy + 0.2),
        ]
        # fingertips under the open door, then up along the arc (tool 4 cm outside the door face)
        for k, th in enumerate(np.linspace(1.45, 0.05, 8)):
            p = (hx - (r + 0.0) * np.sin(th) - 0.05 * np.cos(th), hy, hz + r * np.cos(th) - 0.05 * np.sin(th))
            steps.append(
                HandTo(10, (float(p[0]), float(p[1]), float(p[2])), max_step=0.02)
                if k
                else ReachTo(9, (float(p[0]), float(p[1]), float(p[2]) - 0.03), SIDE)
            )
            if not k:
                steps.append(Grip(9, True))  # close the hand under the door
        steps.append(MoveHand(10, (-0.1, 0.0, 0.0)))
        return steps

    def _load(self, grasp: str, st: HumanStyle) -> list[Step]:
        c = self.config
        ix, iy = c.item_xy
        fx, fy, h = c.oven_front_x, c.oven_center_y, c.counter_height
        place = np.array([fx + 0.15, fy])
        if grasp == "side":
            zc = c.table_height + c.item_half[2] + st.grasp_height
            g: list[Step] = [
                BaseTo(3, ix - 0.55, iy + 0.2),
                ReachTo(4, (ix - 0.1, iy, zc), SIDE),
                MoveHand(4, (0.1, 0.0, 0.0)),
            ]
            hold_z, quat = h + 0.02 + c.item_half[2] + 0.02, SIDE
        else:
            gz = c.table_height + 2 * c.item_half[2] - 0.025 + st.grasp_height
            g = [
                BaseTo(3, ix - 0.45, iy + 0.3),
                ReachTo(4, (ix, iy, gz + 0.06), TOP_DOWN),
                MoveHand(4, (0.0, 0.0, -0.06)),
            ]
            hold_z, quat = h + 0.02 + 2 * c.item_half[2] - 0.025 + 0.02, TOP_DOWN
        return [
            ReachTo(3, CARRY, SIDE, frame="base"),
            *g,
            Grip(4, True, "item"),
            MoveHand(5, (0.0, 0.0, 0.1)),
            BaseTo(6, place[0] - 0.75, place[1] + 0.2),
            ReachTo(6, (place[0] - 0.35, place[1], hold_z + 0.02), quat),
            HandTo(7, (place[0], place[1], hold_z)),
            MoveHand(7, (0.0, 0.0, -0.015)),
            Grip(7, False),
            MoveHand(7, (-0.3, 0.0, 0.0)),
        ]

    def human_strategy(self, style: HumanStyle | None = None) -> list[Step]:
        return [*self._open(), *self._load("top", style or STYLES["default"]), *self._close()]

    def feasible_strategies(self) -> list[list[Step]]:
        return [[*self._open(), *self._load("side", STYLES["default"]), *self._close()]]
