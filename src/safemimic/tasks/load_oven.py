"""``load_oven``: open the oven, pick the item, place it in the oven, close the oven.

Embodiment gap: the oven cavity is 20 cm high. The human grasps the item top-down; TIAGo's palm and
wrist sit above a top-down grasp point and hit the cavity's ceiling while sliding the item in (arm
collision). A side grasp (2 cm above the item's centre, so that the forearm clears the open door lying
level with the cavity floor) slides in.

The bottom-hinged door is opened by taking its bar handle with the wrist rolled -90 degrees (fingers
closing vertically on the bar) and lowering the door along the bar's arc, the hand pitching 40 degrees
down on the way and letting go 3 degrees above the door's stop, then backing out along its approach
axis. It is closed by lifting it back up from below with the closed gripper: after placing the item
the human steps back from the open door, slides the closed hand under the handle bar and lifts it along
its arc; the last few degrees (where the bar barely rises) the fingertips push the door's face shut.
Three segments (``navigate_to``, ``reach_for_and_grasp``, ``close`` the oven) as the parser sees them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safemimic.tasks.base import STYLES, EmbodimentGap, HumanStyle, Segment, Task
from safemimic.tasks.predicates import BaseNear, Grasped, InRegion, JointOpened, LiftedAndHeld, ToolNear
from safemimic.tasks.scenes.common import HomeScene, add_item, add_table
from safemimic.tasks.scenes.oven import DOOR_RANGE, add_oven, door_hinge, handle_axis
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
    release_angle: float = 1.45  # rad: the door is lowered this far holding the handle, then let go
    release_pitch: float = 0.7  # rad the hand pitches down (about y) while lowering the door
    close_angle: float = 0.1  # rad: the lift from below ends here, the fingertips push it shut
    arc_steps: int = 16  # hand motions along the handle's arc (each way)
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
        return door_hinge(c.oven_front_x, c.oven_center_y, c.counter_height)

    def _handle_at(self, angle: float) -> np.ndarray:
        c = self.config
        return handle_axis(c.oven_front_x, c.oven_center_y, c.counter_height, angle)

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
        c = self.config
        h0 = self._handle_at(0.0)
        steps: list[Step] = [
            ReachTo(0, CARRY, SIDE, frame="base"),
            BaseTo(0, float(h0[0]) - 0.7, float(h0[1]) + 0.3),
            ReachTo(1, (float(h0[0]) - 0.08, float(h0[1]), float(h0[2])), rolled(SIDE, -np.pi / 2)),
            MoveHand(1, (0.08, 0.0, 0.0)),
            Grip(1, True, "oven"),
        ]
        # Lower the door along the bar's arc holding the bar (the door's weight opens it past the
        # detent; the hand controls it all the way instead of letting it fall), the hand pitching 40
        # degrees down on the way (keeps the wrist's joint 6 within range; the bar turns between the
        # pads). Let go 3 degrees above the stop, the hand backs out along its approach axis.
        angles = np.linspace(0.0, c.release_angle, c.arc_steps + 1)
        pitch = np.linspace(0.0, c.release_pitch, c.arc_steps + 1)
        for k in range(c.arc_steps):
            d = self._handle_at(float(angles[k + 1])) - self._handle_at(float(angles[k]))
            steps.append(
                MoveHand(
                    2,
                    (float(d[0]), float(d[1]), float(d[2])),
                    rotation=(0.0, float(pitch[k + 1] - pitch[k]), 0.0),
                    max_step=0.03,
                )
            )
        # 10 cm back along the pitched approach axis (cos, 0, -sin)
        back = (-0.1 * float(np.cos(c.release_pitch)), 0.0, 0.1 * float(np.sin(c.release_pitch)))
        steps += [Grip(2, False), MoveHand(2, back), MoveHand(2, (0.0, 0.0, 0.05)), Wait(2, 0.5)]
        return steps

    def _close(self) -> list[Step]:
        c = self.config
        h0 = self._handle_at(0.0)
        hi = DOOR_RANGE[1]
        # the closed hand's fingers 3 cm under the bar (1 cm towards the robot): they lift the door by
        # its handle, which gravity keeps on them past the detent and which stays 4 cm in front of the
        # hinge, so a push from below turns the door shut all the way
        under = np.array([-0.01, 0.0, -0.03])
        start = self._handle_at(hi) + under
        steps: list[Step] = [
            ReachTo(8, CARRY, SIDE, frame="base"),
            BaseTo(8, float(h0[0]) - 0.85, float(h0[1]) + 0.2),
            ReachTo(9, (float(start[0]) - 0.12, float(start[1]), float(start[2])), SIDE),
            Grip(9, True),  # close the hand in front of the open door, then slide it under the handle
            HandTo(9, (float(start[0]), float(start[1]), float(start[2]))),
        ]
        for th in np.linspace(hi, c.close_angle, c.arc_steps + 1)[1:]:
            p = self._handle_at(float(th)) + under
            steps.append(HandTo(10, (float(p[0]), float(p[1]), float(p[2])), max_step=0.03))
        # near closed the bar rises little per radian: the fingertips (2.5 cm ahead of the tool point)
        # push the door's face the rest of the way, stopping 5 mm short of the closed face
        steps.append(HandTo(10, (float(self._hinge[0]) - 0.03, float(p[1]), float(p[2]))))
        steps.append(MoveHand(10, (-0.1, 0.0, -0.03)))
        return steps

    def _load(self, grasp: str, st: HumanStyle) -> list[Step]:
        c = self.config
        ix, iy = c.item_xy
        fx, fy, h = c.oven_front_x, c.oven_center_y, c.counter_height
        place = np.array([fx + 0.15, fy])
        if grasp == "side":
            # grasped 2 cm above its centre: the forearm (4.5 cm radius about the wrist) then clears the
            # open door, which lies level with the cavity floor, while the item is set down
            up = c.item_half[2] / 2
            zc = c.table_height + c.item_half[2] + up + st.grasp_height
            g: list[Step] = [
                BaseTo(3, ix - 0.55, iy + 0.2),
                ReachTo(4, (ix - 0.1, iy, zc), SIDE),
                MoveHand(4, (0.1, 0.0, 0.0)),
            ]
            hold_z, quat = h + 0.02 + c.item_half[2] + up + 0.02, SIDE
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
