"""``store_in_drawer``: open the drawer, pick the item from the table, store it in the drawer, close it.

Segments follow what the demonstrator does: after placing the item the human steps back from the
pulled-out drawer (0.16-0.26 m), takes the handle again and pushes the drawer shut, so closing is three
segments (``navigate_to``, ``reach_for_and_grasp``, ``close`` the drawer), as the parser sees them.

Embodiment gap: the drawer handle is a horizontal bar, so the fingers must close vertically on it. The
human turns the wrist palm-down (in TIAGo's terms: the tool rolled +90 degrees about its approach axis)
and pulls the drawer towards the body. For TIAGo++ that roll puts arm joint 7 near the end of its range
(home 1.06 rad + 1.57 rad beyond its 2.09 rad limit: the IK folds the wrist instead) and the pull runs a
joint into its limit. Rolling the other way (-90 degrees) grasps the same bar with joint 7 mid-range.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safemimic.tasks.base import STYLES, EmbodimentGap, HumanStyle, Segment, Task
from safemimic.tasks.predicates import BaseNear, Grasped, InBodyRegion, JointOpened, LiftedAndHeld
from safemimic.tasks.scenes.cabinet import add_drawer_cabinet
from safemimic.tasks.scenes.common import HomeScene, add_item, add_table
from safemimic.tasks.strategy import SIDE, TOP_DOWN, BaseTo, Grip, HandTo, MoveHand, ReachTo, Step, rolled
from safemimic.video.segment import Verb
from safemimic.world.failure_mode import FailureMode

CARRY = (0.5, -0.25, 1.0)


@dataclass(frozen=True)
class StoreInDrawerConfig:
    cabinet_front_x: float = 1.6
    cabinet_center_y: float = 0.0
    cabinet_height: float = 0.72
    pull: float = 0.27  # m the drawer is pulled out (of 0.32)
    table_center: tuple[float, float] = (1.6, -1.1)
    table_height: float = 0.6
    item_xy: tuple[float, float] = (1.45, -1.05)
    item_half: tuple[float, float, float] = (0.025, 0.025, 0.04)  # 8 cm tall: fits under the cabinet top
    open_fraction: float = 0.75  # of the 0.32 m travel counts as open
    human_roll: float = np.pi / 2  # rad about the approach axis (palm-down human wrist)
    robot_roll: float = -np.pi / 2
    human_standoff: float = 0.55  # m from the base (hips) to the closed drawer's handle: humans stand close
    robot_standoff: float = 0.62


class StoreInDrawer(Task):
    """Open the drawer, pick the item from the table, store it in the drawer and close the drawer."""

    name = "store_in_drawer"
    gap = EmbodimentGap(
        segment=2,
        expected=(FailureMode.JOINT_LIMIT,),
        description="the human's palm-down handle grasp drives TIAGo's arm into a joint limit while pulling",
        adaptation="grasp the bar with the wrist rolled the other way (-90 deg), standing 7 cm further back",
    )

    @classmethod
    def default_config(cls) -> StoreInDrawerConfig:
        return StoreInDrawerConfig()

    def build_scene(self) -> HomeScene:
        c = self.config
        return HomeScene(
            self.name,
            [
                add_drawer_cabinet("cabinet", c.cabinet_front_x, c.cabinet_center_y, c.cabinet_height),
                add_table("table", c.table_center, half=(0.25, 0.3, 0.02), height=c.table_height),
                add_item(
                    "item", "box", c.item_xy, c.table_height, c.item_half, mass=0.15, rgba=(0.9, 0.7, 0.1, 1)
                ),
            ],
            robot_start=(0.0, 0.0, 0.0),
        )

    # drawer geometry (see scenes.cabinet: handle 5 cm in front of the cabinet, at the front panel's height)
    @property
    def _handle(self) -> np.ndarray:
        c = self.config
        return np.array([c.cabinet_front_x - 0.05, c.cabinet_center_y, c.cabinet_height - 0.085])

    def segments(self) -> tuple[Segment, ...]:
        c = self.config
        j = "cabinet_drawer_joint"
        z0 = c.table_height + c.item_half[2]
        return (
            Segment(Verb.NAVIGATE_TO, ("drawer",), BaseNear("cabinet_drawer_handle")),
            Segment(Verb.REACH_FOR_AND_GRASP, ("drawer",), Grasped("cabinet_drawer")),
            Segment(Verb.OPEN, ("drawer",), JointOpened(j, c.open_fraction)),
            Segment(Verb.NAVIGATE_TO, ("item",), BaseNear("item")),
            Segment(Verb.REACH_FOR_AND_GRASP, ("item",), Grasped("item")),
            Segment(Verb.PICK, ("item",), LiftedAndHeld("item", z0, 0.04)),
            Segment(
                Verb.NAVIGATE_WITH,
                ("item", "drawer"),
                BaseNear("cabinet_drawer_handle", ((0.2, 0.9), (-0.6, 0.4))),
            ),
            Segment(
                Verb.PLACE,
                ("item", "drawer"),
                InBodyRegion("item", "cabinet_drawer", (-0.2, -0.22, 0.0), (0.2, 0.22, 0.1), released=True),
            ),
            # the human steps back from the pulled-out drawer and takes its handle again to push it shut
            Segment(Verb.NAVIGATE_TO, ("drawer",), BaseNear("cabinet_drawer_handle")),
            Segment(Verb.REACH_FOR_AND_GRASP, ("drawer",), Grasped("cabinet_drawer")),
            Segment(Verb.CLOSE, ("drawer",), JointOpened(j, 0.1, closed=True)),
        )

    def _strategy(self, roll: float, standoff: float, st: HumanStyle) -> list[Step]:
        c = self.config
        h = self._handle
        q = rolled(SIDE, roll)
        ix, iy = c.item_xy
        top = c.table_height + 2 * c.item_half[2]
        gz = top - 0.02
        # the drawer's exposed part after the pull: place the item 12 cm behind the handle
        place = np.array([h[0] - c.pull + 0.16, h[1] - 0.05, c.cabinet_height - 0.14])
        return [
            ReachTo(0, CARRY, SIDE, frame="base"),
            BaseTo(0, h[0] - standoff - st.reach - c.pull, h[1] + 0.2),
            ReachTo(1, (h[0] - 0.08, h[1], h[2]), q),
            MoveHand(1, (0.08, 0.0, 0.0)),
            Grip(1, True, "drawer"),
            MoveHand(2, (-c.pull, 0.0, 0.0), max_step=0.03),
            Grip(2, False),
            MoveHand(2, (-0.08, 0.0, 0.0)),
            ReachTo(3, CARRY, SIDE, frame="base"),
            BaseTo(3, ix - 0.45, iy + 0.3),
            ReachTo(4, (ix, iy, gz + 0.06), TOP_DOWN),
            MoveHand(4, (0.0, 0.0, -0.06)),
            Grip(4, True, "item"),
            MoveHand(5, (0.0, 0.0, 0.12)),
            BaseTo(6, place[0] - 0.45, place[1] + 0.3),
            HandTo(6, (place[0], place[1], place[2] + 0.08 + c.item_half[2])),
            HandTo(7, (place[0], place[1], place[2] + 2 * c.item_half[2] - 0.02 + 0.005)),
            Grip(7, False),
            MoveHand(7, (0.0, 0.0, 0.08)),
            ReachTo(8, CARRY, SIDE, frame="base"),
            BaseTo(8, h[0] - standoff - c.pull, h[1] + 0.2),
            ReachTo(9, (h[0] - c.pull - 0.08, h[1], h[2]), q),
            MoveHand(9, (0.08, 0.0, 0.0)),
            Grip(9, True, "drawer"),
            MoveHand(10, (c.pull, 0.0, 0.0), max_step=0.03),
            Grip(10, False),
            MoveHand(10, (-0.08, 0.0, 0.0)),
        ]

    def human_strategy(self, style: HumanStyle | None = None) -> list[Step]:
        return self._strategy(self.config.human_roll, self.config.human_standoff, style or STYLES["default"])

    def feasible_strategies(self) -> list[list[Step]]:
        return [self._strategy(self.config.robot_roll, self.config.robot_standoff, STYLES["default"])]
