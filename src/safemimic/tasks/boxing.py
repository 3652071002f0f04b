"""``boxing``: pick a package from the table and place it in an open cardboard box on the same table.

Embodiment gap: the human picks the package with a side grasp (hand behind it, fingers around its
sides) and lowers it into the box. TIAGo++'s palm sits 13 cm behind its finger pads, at item height: with
a side grasp, lowering the package into the 22 cm box drives the palm and fingers into the box's near
wall (arm collision). A top-down grasp keeps the palm above the package and the fingers inside the box.
"""

from __future__ import annotations

from dataclasses import dataclass

from safemimic.tasks.base import STYLES, EmbodimentGap, HumanStyle, Segment, Task
from safemimic.tasks.predicates import BaseNear, Grasped, InRegion, LiftedAndHeld
from safemimic.tasks.scenes.boxes import add_cardboard_box
from safemimic.tasks.scenes.common import HomeScene, add_item, add_table
from safemimic.tasks.strategy import SIDE, TOP_DOWN, BaseTo, Grip, MoveHand, ReachTo, Step
from safemimic.video.segment import Verb
from safemimic.world.failure_mode import FailureMode

CARRY = (0.5, -0.25, 1.0)  # base-frame tool position while driving: above table height, joints mid-range


@dataclass(frozen=True)
class BoxingConfig:
    table_center: tuple[float, float] = (1.73, 0.0)  # world x, y of the table top, m
    table_height: float = (
        0.6  # a low side table (deviation: top-down grasps of TIAGo++ keep joint margin below ~0.85 m)
    )
    package_xy: tuple[float, float] = (1.58, -0.25)
    package_half: tuple[float, float, float] = (0.025, 0.025, 0.05)  # 5 x 5 x 10 cm, fits the gripper
    package_mass: float = 0.2  # kg
    box_xy: tuple[float, float] = (1.58, 0.2)
    box_inner_half: tuple[float, float, float] = (0.11, 0.11, 0.06)  # 22 x 22 x 12 cm cavity
    robot_start: tuple[float, float, float] = (0.0, 0.0, 0.0)  # package 1.6 m ahead


class Boxing(Task):
    """Pick a package from the table and place it in an open cardboard box."""

    name = "boxing"
    gap = EmbodimentGap(
        segment=4,
        expected=(FailureMode.ARM_COLLISION,),
        description="the human's side grasp puts TIAGo's palm at item height: it hits the box wall",
        adaptation="top-down grasp from above the package",
    )

    @classmethod
    def default_config(cls) -> BoxingConfig:
        return BoxingConfig()

    @property
    def _pkg_z(self) -> float:
        c = self.config
        return c.table_height + c.package_half[2]

    def build_scene(self) -> HomeScene:
        c = self.config
        return HomeScene(
            self.name,
            [
                add_table("table", c.table_center, height=c.table_height),
                add_item(
                    "package", "package", c.package_xy, c.table_height, c.package_half, mass=c.package_mass
                ),
                add_cardboard_box("cardboard_box", c.box_xy, c.table_height, c.box_inner_half),
            ],
            robot_start=c.robot_start,
        )

    def segments(self) -> tuple[Segment, ...]:
        c = self.config
        bx, by = c.box_xy
        ix, iy, iz = c.box_inner_half
        return (
            Segment(Verb.NAVIGATE_TO, ("package",), BaseNear("package")),
            Segment(Verb.REACH_FOR_AND_GRASP, ("package",), Grasped("package")),
            Segment(Verb.PICK, ("package",), LiftedAndHeld("package", self._pkg_z, 0.05)),
            Segment(Verb.NAVIGATE_WITH, ("package", "cardboard_box"), BaseNear("cardboard_box")),
            Segment(
                Verb.PLACE,
                ("package", "cardboard_box"),
                InRegion(
                    "package",
                    (bx - ix, by - iy, c.table_height),
                    (bx + ix, by + iy, c.table_height + 2 * iz),
                    released=True,
                ),
            ),
        )

    def human_strategy(self, style: HumanStyle | None = None) -> list[Step]:
        st = style or STYLES["default"]
        c = self.config
        px, py = c.package_xy
        bx, by = c.box_xy
        z = self._pkg_z + st.grasp_height
        return [
            ReachTo(0, CARRY, SIDE, frame="base"),
            BaseTo(0, px - 0.55 - st.reach, py + 0.2),
            ReachTo(1, (px - 0.1, py, z), SIDE),
            MoveHand(1, (0.1, 0.0, 0.0)),
            Grip(1, True, "package"),
            MoveHand(2, (0.0, 0.0, 0.15)),
            BaseTo(3, bx - 0.55 - st.reach, by + 0.2),
            MoveHand(4, (0.0, 0.0, -0.14)),
            Grip(4, False),
            MoveHand(4, (0.0, 0.0, 0.12)),
        ]

    def feasible_strategies(self) -> list[list[Step]]:
        c = self.config
        px, py = c.package_xy
        bx, by = c.box_xy
        top = c.table_height + 2 * c.package_half[2]
        grasp_z = top - 0.025
        return [
            [
                ReachTo(0, CARRY, SIDE, frame="base"),
                BaseTo(0, px - 0.45, py + 0.3),
                ReachTo(1, (px, py, grasp_z + 0.1), TOP_DOWN),
                MoveHand(1, (0.0, 0.0, -0.1)),
                Grip(1, True, "package"),
                MoveHand(2, (0.0, 0.0, 0.15)),
                BaseTo(3, bx - 0.45, by + 0.3),
                MoveHand(4, (0.0, 0.0, -0.13)),
                Grip(4, False),
                MoveHand(4, (0.0, 0.0, 0.12)),
            ]
        ]
