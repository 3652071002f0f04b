"""``erase_whiteboard``: grasp an eraser from a side table and wipe the writing off the whiteboard.

Embodiment gap: the human presses the eraser hard into the board (the hand tracked ~4 cm behind the
board surface: a compliant human arm turns that into a moderate force). TIAGo's stiff position-controlled
arm turns the same target into a wrist force over the force-torque limit (50 N). The adaptation keeps the
human strategy (no grasp change, as in the paper) and targets the board surface (~2 mm of felt
compression), which erases within the
2-30 N force band.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from safemimic.tasks.base import STYLES, EmbodimentGap, HumanStyle, Segment, Task
from safemimic.tasks.predicates import BaseNear, Grasped, InkErased, LiftedAndHeld
from safemimic.tasks.scenes.common import HomeScene, add_item, add_table
from safemimic.tasks.scenes.whiteboard import InkConfig, InkTracker, add_whiteboard
from safemimic.tasks.strategy import SIDE, BaseTo, Grip, HandTo, MoveHand, ReachTo, Step
from safemimic.video.segment import Verb
from safemimic.world.failure_mode import FailureMode
from safemimic.world.robot.mujoco_robot import MujocoRobot

CARRY = (0.5, -0.25, 1.0)


@dataclass(frozen=True)
class EraseWhiteboardConfig:
    board_face_x: float = 2.0  # world x of the board's front face (it faces -x)
    board_center: tuple[float, float] = (-0.1, 1.1)  # world y, z
    ink: InkConfig = field(default_factory=InkConfig)
    table_center: tuple[float, float] = (1.6, -0.9)
    table_height: float = 0.6
    eraser_xy: tuple[float, float] = (1.5, -0.8)
    eraser_half: tuple[float, float, float] = (0.045, 0.0225, 0.06)  # 9 cm deep, 4.5 cm wide, 12 cm tall
    human_press: float = 0.04  # m the human's hand goes behind the board surface
    robot_press: float = 0.0  # m: target on the surface; the arm sag and felt compliance give ~2 mm, 5-15 N
    erased_fraction: float = 0.9


class EraseWhiteboard(Task):
    """Grasp the eraser and wipe the ink off the whiteboard."""

    name = "erase_whiteboard"
    gap = EmbodimentGap(
        segment=4,
        expected=(FailureMode.FORCE_TORQUE,),
        description="the human's pressing depth makes TIAGo's stiff arm push over the 50 N wrist limit",
        adaptation="same grasp and wiping pattern, pressing ~2 mm instead of 4 cm",
    )

    def __init__(self, config: EraseWhiteboardConfig | None = None) -> None:
        super().__init__(config)
        self._trackers: dict[int, InkTracker] = {}

    @classmethod
    def default_config(cls) -> EraseWhiteboardConfig:
        return EraseWhiteboardConfig()

    def build_scene(self) -> HomeScene:
        c = self.config
        return HomeScene(
            self.name,
            [
                add_whiteboard("whiteboard", c.board_face_x, c.board_center[0], c.board_center[1], ink=c.ink),
                add_table("side_table", c.table_center, half=(0.2, 0.25, 0.02), height=c.table_height),
                add_item(
                    "eraser",
                    "eraser",
                    c.eraser_xy,
                    c.table_height,
                    c.eraser_half,
                    mass=0.1,
                    rgba=(0.2, 0.2, 0.25, 1.0),
                    friction=1.0,
                ),
            ],
            robot_start=(0.0, 0.0, 0.0),
        )

    def attach(self, robot: MujocoRobot) -> None:
        tr = InkTracker(robot.model, "whiteboard", "eraser", self.config.ink)
        tr.attach(robot)
        self._trackers[id(robot)] = tr

    def reset_trackers(self, robot: MujocoRobot) -> None:
        tr = self._trackers.get(id(robot))
        if tr is not None:
            tr.reset()

    def ink_tracker(self, robot: MujocoRobot) -> InkTracker:
        return self._trackers[id(robot)]

    def segments(self) -> tuple[Segment, ...]:
        c = self.config
        return (
            Segment(Verb.NAVIGATE_TO, ("eraser",), BaseNear("eraser")),
            Segment(Verb.REACH_FOR_AND_GRASP, ("eraser",), Grasped("eraser")),
            Segment(Verb.PICK, ("eraser",), LiftedAndHeld("eraser", c.table_height + c.eraser_half[2], 0.03)),
            Segment(
                Verb.NAVIGATE_WITH,
                ("eraser", "whiteboard"),
                BaseNear("whiteboard", ((0.3, 1.0), (-0.6, 0.6))),
            ),
            Segment(Verb.WIPE, ("whiteboard", "eraser"), InkErased(c.erased_fraction)),
        )

    def _wipe(self, press: float, seg: int) -> list[Step]:
        """Two horizontal strokes over the ink, the eraser face ``press`` m behind the board surface."""
        c = self.config
        ex = c.eraser_half[0]
        grip_back = 0.02  # tool point 2 cm behind the eraser centre
        tool_x = c.board_face_x - (ex + grip_back) + press
        (y0, y1), (z0, z1) = c.ink.region_y, c.ink.region_z
        hy = c.eraser_half[1]
        ya, yb = y0 + hy - 0.005, y1 - hy + 0.005
        hz = c.eraser_half[2]
        rows = [z0 + hz - 0.01, z1 - hz + 0.01]
        steps: list[Step] = []
        for k, z in enumerate(rows):
            start, end = (ya, yb) if k % 2 == 0 else (yb, ya)
            steps += [
                HandTo(seg, (tool_x - press - 0.05, start, z)),
                HandTo(seg, (tool_x, start, z), max_step=0.01),
                HandTo(seg, (tool_x, end, z), max_step=0.03),
                HandTo(seg, (tool_x - press - 0.05, end, z), max_step=0.02),
            ]
        return steps

    def _common(self, st: HumanStyle, press: float) -> list[Step]:
        c = self.config
        ex, ey = c.eraser_xy
        zc = c.table_height + c.eraser_half[2] + st.grasp_height
        tx = ex - 0.02
        wy = (c.ink.region_y[0] + c.ink.region_y[1]) / 2
        board_base_x = c.board_face_x - c.eraser_half[0] - 0.02 - 0.62 - st.reach
        return [
            ReachTo(0, CARRY, SIDE, frame="base"),
            BaseTo(0, tx - 0.55 - st.reach, ey + 0.2),
            ReachTo(1, (tx - 0.1, ey, zc), SIDE),
            MoveHand(1, (0.1, 0.0, 0.0)),
            Grip(1, True, "eraser"),
            MoveHand(2, (0.0, 0.0, 0.08)),
            ReachTo(2, (0.45, -0.2, 1.05), SIDE, frame="base"),
            BaseTo(3, board_base_x, wy + 0.2),
            *self._wipe(press, 4),
        ]

    def human_strategy(self, style: HumanStyle | None = None) -> list[Step]:
        return self._common(style or STYLES["default"], self.config.human_press)

    def feasible_strategies(self) -> list[list[Step]]:
        return [self._common(STYLES["default"], self.config.robot_press)]
