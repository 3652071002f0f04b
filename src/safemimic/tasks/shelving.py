"""``shelving``: pick an item from the table and store it on a shelf (above the sink, or a bookshelf).

Embodiment gap: every demonstrator grasps the item top-down (paper, Q4). TIAGo++'s palm and wrist sit
13 cm and more above a top-down grasp point, so sliding the item onto a board with 22 cm of clearance
drives the gripper into the board above (arm collision), and top-down poses at shelf height are beyond
the arm's joint ranges: executed directly, lifting the item top-down to shelf height runs the wrist into
its joint limit (the first failure, in the pick segment). A side grasp keeps the gripper at item height
and slides in under the board.

Layouts (paper Q4, one demonstrator in three environments): ``sink_shelf`` (default, shelf above the sink
on the robot's left), ``bookshelf`` (freestanding bookshelf, lower board), ``side_shelf`` (the sink shelf on
the right-hand wall: the robot turns to face it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safemimic.tasks.base import STYLES, EmbodimentGap, HumanStyle, Segment, Task
from safemimic.tasks.predicates import BaseNear, Grasped, InRegion, LiftedAndHeld
from safemimic.tasks.scenes.common import HomeScene, PartBuilder, add_item, add_table
from safemimic.tasks.scenes.kitchen import add_sink_counter
from safemimic.tasks.scenes.shelves import add_bookshelf, add_wall_shelf
from safemimic.tasks.strategy import SIDE, TOP_DOWN, BaseTo, Grip, HandTo, MoveHand, ReachTo, Step, yawed
from safemimic.video.segment import Verb
from safemimic.world.failure_mode import FailureMode

CARRY = (0.5, -0.25, 1.0)
LAYOUTS = ("sink_shelf", "bookshelf", "side_shelf")


@dataclass(frozen=True)
class ShelvingConfig:
    layout: str = "sink_shelf"  # one of LAYOUTS
    table_center: tuple[float, float] = (1.73, -0.3)
    table_height: float = 0.6  # low table (top-down grasps of TIAGo++ keep joint margin below ~0.85 m)
    item_xy: tuple[float, float] = (1.58, -0.4)
    item_half: tuple[float, float, float] = (0.025, 0.025, 0.05)
    item_mass: float = 0.2
    clearance: float = 0.22  # m between the item's board and the board above


@dataclass(frozen=True)
class _Shelf:
    front: np.ndarray  # (2,) world xy of the front edge centre
    facing: float  # yaw of the direction into the shelf
    board_z: float
    half_depth: float
    half_width: float


class Shelving(Task):
    """Pick an item from the table and store it on the shelf above the sink (or a bookshelf)."""

    name = "shelving"
    gap = EmbodimentGap(
        segment=2,
        expected=(FailureMode.ARM_COLLISION, FailureMode.JOINT_LIMIT),
        description="a top-down grasp cannot raise the item to shelf height (joint limits); where it does, "
        "TIAGo's palm above the item hits the shelf board above",
        adaptation="side grasp at item height, slid in under the upper board",
    )

    @classmethod
    def default_config(cls) -> ShelvingConfig:
        return ShelvingConfig()

    def __init__(self, config: ShelvingConfig | None = None) -> None:
        super().__init__(config)
        if self.config.layout not in LAYOUTS:
            raise ValueError(f"unknown shelving layout {self.config.layout!r}; choose one of {LAYOUTS}")

    def _shelf(self) -> _Shelf:
        lay = self.config.layout
        if lay == "sink_shelf":
            return _Shelf(np.array([1.62, 0.75]), 0.0, 1.0, 0.14, 0.35)
        if lay == "bookshelf":
            return _Shelf(np.array([1.55, 0.8]), 0.0, 0.88, 0.16, 0.4)
        return _Shelf(np.array([0.4, -1.35]), -np.pi / 2, 1.0, 0.14, 0.35)

    def build_scene(self) -> HomeScene:
        c = self.config
        sh = self._shelf()
        parts: list[PartBuilder] = [
            add_table("table", c.table_center, half=(0.3, 0.35, 0.02), height=c.table_height),
            add_item(
                "item",
                "box",
                c.item_xy,
                c.table_height,
                c.item_half,
                mass=c.item_mass,
                rgba=(0.2, 0.5, 0.85, 1),
            ),
        ]
        if c.layout == "bookshelf":
            parts.append(add_bookshelf("shelf", float(sh.front[0]), float(sh.front[1])))
        elif c.layout == "sink_shelf":
            parts.append(
                add_sink_counter(
                    "counter",
                    1.5,
                    0.8,
                    height=0.8,
                    half_depth=0.225,
                    half_width=0.4,
                    basin_center_y=0.8,
                    basin_half=(0.1, 0.2),
                    faucet=False,
                )
            )
            parts.append(
                add_wall_shelf("shelf", float(sh.front[0]), float(sh.front[1]), sh.board_z, c.clearance)
            )
        else:
            parts.append(
                add_wall_shelf(
                    "shelf", float(sh.front[0]), float(sh.front[1]), sh.board_z, c.clearance, yaw=sh.facing
                )
            )
        return HomeScene(self.name, parts, robot_start=(0.0, 0.0, 0.0))

    def _place_point(self, depth: float = 0.12) -> np.ndarray:
        sh = self._shelf()
        u = np.array([np.cos(sh.facing), np.sin(sh.facing)])
        return np.array([*(sh.front + depth * u), sh.board_z])

    def segments(self) -> tuple[Segment, ...]:
        c = self.config
        sh = self._shelf()
        u = np.array([np.cos(sh.facing), np.sin(sh.facing)])
        v = np.array([-u[1], u[0]])
        corners = np.array(
            [
                sh.front + a * u + b * v
                for a in (0, 2 * sh.half_depth)
                for b in (-sh.half_width, sh.half_width)
            ]
        )
        (x0, y0), (x1, y1) = corners.min(axis=0), corners.max(axis=0)
        lo = (float(x0), float(y0), float(sh.board_z))
        hi = (float(x1), float(y1), float(sh.board_z + c.clearance))
        z0 = c.table_height + c.item_half[2]
        return (
            Segment(Verb.NAVIGATE_TO, ("item",), BaseNear("item")),
            Segment(Verb.REACH_FOR_AND_GRASP, ("item",), Grasped("item")),
            Segment(Verb.PICK, ("item",), LiftedAndHeld("item", z0, 0.05)),
            Segment(Verb.NAVIGATE_WITH, ("item", "shelf"), BaseNear("shelf", ((0.2, 0.9), (-0.8, 0.5)))),
            Segment(Verb.PLACE, ("item", "shelf"), InRegion("item", lo, hi, released=True)),
        )

    def _base_for(
        self, tool_xy: np.ndarray, facing: float, ahead: float, right: float = 0.2
    ) -> tuple[float, float, float]:
        u = np.array([np.cos(facing), np.sin(facing)])
        v = np.array([-u[1], u[0]])
        b = tool_xy - ahead * u + right * v
        return (float(b[0]), float(b[1]), float(facing))

    def human_strategy(self, style: HumanStyle | None = None) -> list[Step]:
        st = style or STYLES["default"]
        c = self.config
        sh = self._shelf()
        ix, iy = c.item_xy
        top = c.table_height + 2 * c.item_half[2]
        gz = top - 0.025 + st.grasp_height
        p = self._place_point()
        u = np.array([np.cos(sh.facing), np.sin(sh.facing), 0.0])
        lift = top - gz  # grasp point below the item's top
        hold_z = sh.board_z + 2 * c.item_half[2] - lift + 0.02
        pre = p - 0.2 * u
        q = yawed(TOP_DOWN, sh.facing)
        return [
            ReachTo(0, CARRY, SIDE, frame="base"),
            BaseTo(0, ix - 0.5 - st.reach, iy + 0.25),
            ReachTo(1, (ix, iy, gz + 0.1), TOP_DOWN),
            MoveHand(1, (0.0, 0.0, -0.1)),
            Grip(1, True, "item"),
            MoveHand(2, (0.0, 0.0, 0.12)),
            MoveHand(2, (-0.1, 0.0, hold_z - gz - 0.12)),
            BaseTo(3, *self._base_for(p[:2], sh.facing, 0.6 + st.reach, 0.25)[:2], sh.facing),
            ReachTo(4, (pre[0], pre[1], hold_z), q),
            HandTo(4, (p[0], p[1], hold_z)),
            MoveHand(4, (0.0, 0.0, -0.02)),
            Grip(4, False),
            MoveHand(4, tuple(-0.15 * u)),
        ]

    def feasible_strategies(self) -> list[list[Step]]:
        c = self.config
        sh = self._shelf()
        ix, iy = c.item_xy
        zc = c.table_height + c.item_half[2]
        p = self._place_point()
        u = np.array([np.cos(sh.facing), np.sin(sh.facing), 0.0])
        hold_z = sh.board_z + c.item_half[2] + 0.02
        return [
            [
                ReachTo(0, CARRY, SIDE, frame="base"),
                BaseTo(0, ix - 0.55, iy + 0.2),
                ReachTo(1, (ix - 0.1, iy, zc), SIDE),
                MoveHand(1, (0.1, 0.0, 0.0)),
                Grip(1, True, "item"),
                MoveHand(2, (0.0, 0.0, 0.1)),
                ReachTo(2, (0.45, -0.2, hold_z), SIDE, frame="base"),
                BaseTo(3, *self._base_for(p[:2], sh.facing, 0.65, 0.2)),
                HandTo(4, (p[0], p[1], hold_z)),
                MoveHand(4, (0.0, 0.0, -0.015)),
                Grip(4, False),
                MoveHand(4, tuple(-0.15 * u)),
            ]
        ]
