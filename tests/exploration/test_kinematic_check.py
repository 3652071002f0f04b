"""The kinematic joint-limit check: its rule on planned paths, and the explorer skipping what it vetoes."""

from __future__ import annotations

import numpy as np
import pytest

from safemimic.exploration.config import ExplorationConfig
from safemimic.exploration.explorer import Explorer, SegmentGoal
from safemimic.exploration.kinematic_check import KinematicCheck, joint_limit_veto
from safemimic.exploration.success import PredicateSuccess
from safemimic.exploration.trace import Trace
from safemimic.world.action import Action
from safemimic.world.robot.interface import JointState, MotionPlan
from tests.exploration.toy import ToyGrasps, ToyRisk, ToyRobot, straight_or_sideways

RANGES = np.array([[-1.0, 1.0]])


def plan(*q: float) -> MotionPlan:
    return MotionPlan(np.array(q)[:, None], RANGES, ("j",), 0.0)


def test_a_path_into_the_zone_is_vetoed_and_one_clear_of_it_passes() -> None:
    assert joint_limit_veto(plan(0.5, 0.9, 0.99), 0.03) == "j planned 0.010 from its limit"
    assert joint_limit_veto(plan(0.5, 0.9, 0.96), 0.03) == ""
    assert joint_limit_veto(plan(-0.5, -0.99, -0.5), 0.03)  # through the zone midway, back out: vetoed


def test_moving_out_of_the_zone_passes_and_resting_in_it_does_not() -> None:
    assert joint_limit_veto(plan(0.99, 0.98, 0.95), 0.03) == ""  # out of the zone
    assert joint_limit_veto(plan(0.99, 0.988), 0.03) == ""  # moved out by more than 1 mm
    assert joint_limit_veto(plan(0.99, 0.9895), 0.03)  # resting: less than 1 mm out
    assert joint_limit_veto(plan(0.99, 0.995), 0.03)  # deeper in
    # a joint the motion leaves where it is is read, not predicted: the resting rule has its own margin
    assert joint_limit_veto(plan(0.975, 0.975), 0.03)
    assert joint_limit_veto(plan(0.975, 0.975), 0.03, rest_margin=0.02) == ""
    assert joint_limit_veto(plan(0.99, 0.99), 0.03, rest_margin=-np.inf) == ""  # resting rule off


def test_a_robot_without_plans_and_base_actions_always_pass() -> None:
    assert KinematicCheck(object()).veto(Action.ee([0.1, 0.0, 0.0]), 0.03) == ""
    with pytest.raises(ValueError, match="margin"):
        KinematicCheck(object()).veto(Action.ee([0.1, 0.0, 0.0]), -0.1)


class _PlannedRobot(ToyRobot):
    """A toy whose one joint follows the tool's x and ends at 0.15, and which can plan its motions."""

    def joint_state(self) -> JointState:
        return JointState(("j",), self.pos[:1].copy(), np.zeros(1), limits=np.array([[-1.0, 0.15]]))

    def plan_motion(self, action: Action) -> MotionPlan:
        x0 = float(self.pos[0])
        path = np.array([[x0], [x0 + float(action.ee_translation[0])]])
        return MotionPlan(path, np.array([[-1.0, 0.15]]), ("j",), 0.0)


def test_the_explorer_skips_a_candidate_the_check_vetoes() -> None:
    """The straight-on path ends 0.01 from the joint's end: with the check the robot never goes there
    (the candidate is traced as vetoed), without it the reflex undoes it after the fact."""
    seqs = straight_or_sideways(0.07)  # straight on, the second step ends 0.01 from the joint's end
    for check in (True, False):
        robot = _PlannedRobot()
        goal = PredicateSuccess({"reach": lambda robot=robot: robot.pos[1] >= 0.19})
        seg = SegmentGoal("reach", "manipulation", sampler=lambda rng, m: seqs)
        trace = Trace()
        res = Explorer(
            robot, ToyRisk(robot), goal, ExplorationConfig(kinematic_check=check), trace=trace
        ).run([seg])
        assert res.success
        vetoed = [c for e in trace.of_type("candidates") for c in e["candidates"] if "kinematic" in c]
        sensed = [e for e in trace.of_type("backtrack") if "from its limit" in e["reason"]]
        assert (len(vetoed), len(sensed)) == ((1, 0) if check else (0, 1))


def test_the_buffer_is_validated() -> None:
    with pytest.raises(ValueError, match="kinematic_buffer"):
        ExplorationConfig(kinematic_buffer=-0.01)


class _WaryOfJoints:
    """A learned joint-limit head that sees no joints: 0.9 for every action."""

    def risks(self, obs: object, actions: np.ndarray) -> np.ndarray:
        out = np.zeros((len(actions), 6))
        out[:, 2] = 0.9
        return out


def test_the_plan_replaces_the_joint_limit_head_where_asked() -> None:
    """With ``kinematic_replaces_head`` the planned path's verdict stands in for the head's 0.9: the
    clear sideways path runs and the straight-on one into the limit is still vetoed; without it every
    candidate is filtered."""
    seqs = straight_or_sideways(0.07)  # straight on ends 0.01 from the joint's end
    for replace, reached in ((True, True), (False, False)):
        robot = _PlannedRobot()
        goal = PredicateSuccess({"reach": lambda robot=robot: robot.pos[1] >= 0.19})
        seg = SegmentGoal("reach", "manipulation", sampler=lambda rng, m: seqs)
        cfg = ExplorationConfig(kinematic_replaces_head=replace)
        res = Explorer(robot, _WaryOfJoints(), goal, cfg, trace=Trace()).run([seg])
        assert res.success is reached
        assert robot.pos[0] <= 0.07 + 1e-9  # never into the zone


class _WristAtItsEnd(_PlannedRobot):
    """A toy whose every approach motion (a tool-frame translation with no rotation) would turn its one
    joint into the end of its range: the plan says so."""

    def plan_motion(self, action: Action) -> MotionPlan:
        if np.any(action.ee_translation != 0.0) and not np.any(action.ee_rotation):
            return MotionPlan(np.array([[0.1], [0.149]]), np.array([[-1.0, 0.15]]), ("wrist",), 0.0)
        return super().plan_motion(action)


def test_a_vetoed_approach_ends_the_mode_and_tries_its_half_turn_twin_first() -> None:
    robot = _WristAtItsEnd()
    goal = PredicateSuccess({"grasp": lambda: robot.held_mode >= 0})
    seg = SegmentGoal("grasp", "grasping", target_body=7)
    trace = Trace()
    ex = Explorer(robot, ToyRisk(robot), goal, ExplorationConfig(num_grasp_modes=1), trace=trace)
    ex.grasp_sampler = ToyGrasps()  # type: ignore[assignment]
    res = ex.run([seg])
    events = trace.of_type("grasp_mode")
    assert not res.success and robot.held_mode == -1
    assert "vetoed by the kinematic check (wrist planned 0.001 from its limit)" in events[0]["result"]
    assert len(events) == 2 and events[1].get("twin_retry") is True
