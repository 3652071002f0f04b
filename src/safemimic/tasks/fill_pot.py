"""``fill_pot``: pick the saucepan from the counter, place it in the sink and toggle the faucet on.

Segments: navigate to the saucepan, grasp it by its handle, pick it, carry it to the sink, place it
in the basin, step to the faucet, bring the fist to its lever and push the lever on (``open faucet``:
the faucet joint past ``FAUCET_ON``).

Embodiment gap: the human holds the saucepan by its handle (the hand 20 cm from the pot's centre) and
lowers it into the basin. Held that way by TIAGo++, whose palm is 13 cm behind the finger pads, the
gripper and wrist end up below the counter top outside the basin: they hit the sink's front edge (arm
collision). A top-down grasp on the pot's side wall keeps the gripper over the basin, above the counter.
"""

from __future__ import annotations

from dataclasses import dataclass

from safemimic.tasks.base import STYLES, EmbodimentGap, HumanStyle, Segment, Task
from safemimic.tasks.predicates import BaseNear, Grasped, InRegion, JointAbove, LiftedAndHeld, ToolNear
from safemimic.tasks.scenes.common import HomeScene
from safemimic.tasks.scenes.kitchen import FAUCET_ON, add_saucepan, add_sink_counter
from safemimic.tasks.strategy import SIDE, TOP_DOWN, BaseTo, Grip, HandTo, MoveHand, ReachTo, Step
from safemimic.video.segment import Verb
from safemimic.world.failure_mode import FailureMode

CARRY = (0.5, -0.25, 1.0)


@dataclass(frozen=True)
class FillPotConfig:
    counter_front_x: float = 1.5
    counter_center_y: float = 0.2
    counter_height: float = (
        0.65  # deviation: kitchen counters are ~0.9 m; TIAGo's top-down reach ends ~0.85 m
    )
    basin_center_y: float = 0.35
    basin_half: tuple[float, float] = (0.16, 0.22)
    basin_depth: float = 0.18
    pot_xy: tuple[float, float] = (1.66, -0.15)
    pot_half: float = 0.08
    pot_height: float = 0.1
    pot_mass: float = 0.3  # kg (deviation: a light pan, held by friction only)


class FillPot(Task):
    """Pick the saucepan, place it in the sink and toggle the faucet on."""

    name = "fill_pot"
    gap = EmbodimentGap(
        segment=4,
        expected=(FailureMode.ARM_COLLISION,),
        description="held by the handle, the pot hangs 20 cm off: lowering it, the arm hits the sink edge",
        adaptation="top-down grasp on the pot's side wall",
    )

    @classmethod
    def default_config(cls) -> FillPotConfig:
        return FillPotConfig()

    def build_scene(self) -> HomeScene:
        c = self.config
        return HomeScene(
            self.name,
            [
                add_sink_counter(
                    "counter",
                    c.counter_front_x,
                    c.counter_center_y,
                    c.counter_height,
                    basin_center_y=c.basin_center_y,
                    basin_half=c.basin_half,
                    basin_depth=c.basin_depth,
                ),
                add_saucepan(
                    "saucepan", c.pot_xy, c.counter_height, c.pot_half, c.pot_height, mass=c.pot_mass
                ),
            ],
            robot_start=(0.0, 0.0, 0.0),
        )

    @property
    def _basin_center_x(self) -> float:
        c = self.config
        return c.counter_front_x + 0.05 + c.basin_half[0]

    def segments(self) -> tuple[Segment, ...]:
        c = self.config
        bx, (hx, hy) = self._basin_center_x, c.basin_half
        floor = c.counter_height - c.basin_depth
        return (
            Segment(Verb.NAVIGATE_TO, ("saucepan",), BaseNear("saucepan")),
            Segment(Verb.REACH_FOR_AND_GRASP, ("saucepan",), Grasped("saucepan")),
            Segment(Verb.PICK, ("saucepan",), LiftedAndHeld("saucepan", c.counter_height, 0.02)),
            Segment(Verb.NAVIGATE_WITH, ("saucepan", "sink"), BaseNear("counter_basin_floor")),
            Segment(
                Verb.PLACE,
                ("saucepan", "sink"),
                InRegion(
                    "saucepan",
                    (bx - hx, c.basin_center_y - hy, floor - 0.01),
                    (bx + hx, c.basin_center_y + hy, floor + 0.05),
                    released=True,
                ),
            ),
            Segment(Verb.NAVIGATE_TO, ("faucet",), BaseNear("counter_faucet_lever")),
            Segment(Verb.REACH_FOR_AND_GRASP, ("faucet",), ToolNear("counter_faucet", 0.06)),
            Segment(Verb.OPEN, ("faucet",), JointAbove("counter_faucet_joint", FAUCET_ON)),
        )

    def _faucet_steps(self, seg: int) -> list[Step]:
        """Segments ``seg`` (step to the faucet), ``seg + 1`` (fist to the lever) and ``seg + 2`` (push
        the lever on, then take the hand back)."""
        c = self.config
        fx = self._basin_center_x + c.basin_half[0] + 0.07
        fy = c.basin_center_y - c.basin_half[1] + 0.03
        fz = c.counter_height + 0.12 + 0.075
        return [
            ReachTo(seg, (0.45, -0.2, 1.0), SIDE, frame="base"),
            BaseTo(seg, fx - 0.75, fy + 0.2),
            Grip(seg + 1, True),
            HandTo(seg + 1, (fx - 0.06, fy, fz + 0.05)),
            HandTo(seg + 1, (fx - 0.04, fy, fz)),
            HandTo(seg + 2, (fx + 0.015, fy, fz), max_step=0.02),
            HandTo(seg + 2, (fx - 0.08, fy, fz + 0.05)),
        ]

    def human_strategy(self, style: HumanStyle | None = None) -> list[Step]:
        st = style or STYLES["default"]
        c = self.config
        px, py = c.pot_xy
        hx = px - c.pot_half - 0.008 - 0.06  # middle of the handle
        hz = c.counter_height + c.pot_height - 0.015 + st.grasp_height
        dy = c.basin_center_y - py
        return [
            ReachTo(0, CARRY, SIDE, frame="base"),
            BaseTo(0, hx - 0.55 - st.reach, py + 0.2),
            ReachTo(1, (hx - 0.08, py, hz), SIDE),
            MoveHand(1, (0.08, 0.0, 0.0)),
            Grip(1, True, "saucepan"),
            MoveHand(2, (0.0, 0.0, 0.06)),
            BaseTo(3, hx - 0.55 - st.reach, py + 0.2 + dy),
            MoveHand(4, (0.0, 0.0, -(c.basin_depth + 0.06))),
            Grip(4, False),
            MoveHand(4, (0.0, 0.0, 0.1)),
            *self._faucet_steps(5),
        ]

    def feasible_strategies(self) -> list[list[Step]]:
        c = self.config
        px, py = c.pot_xy
        wy = py - c.pot_half - 0.004  # middle of the right-hand wall
        gz = c.counter_height + c.pot_height - 0.015
        dy = c.basin_center_y - py
        return [
            [
                ReachTo(0, CARRY, SIDE, frame="base"),
                BaseTo(0, px - 0.45, wy + 0.3),
                ReachTo(1, (px, wy, gz + 0.06), TOP_DOWN),
                MoveHand(1, (0.0, 0.0, -0.06)),
                Grip(1, True, "saucepan"),
                MoveHand(2, (0.0, 0.0, 0.05)),
                BaseTo(3, px - 0.45, wy + 0.3 + dy),
                MoveHand(4, (0.0, 0.0, -(c.basin_depth + 0.05) + 0.005), max_step=0.04),
                Grip(4, False),
                MoveHand(4, (0.0, 0.0, 0.1)),
                *self._faucet_steps(5),
            ]
        ]
