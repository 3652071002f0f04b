"""Algorithm 1 on toy problems with known safe paths."""

import dataclasses
from typing import Any

import numpy as np
import pytest

from safemimic.exploration import ExplorationConfig, Explorer, PredicateSuccess, SegmentGoal, Trace
from safemimic.exploration.explorer import sample_around
from safemimic.exploration.success import ready_name
from safemimic.video.geometry import se2_compose, se2_exp
from safemimic.world.action import Action
from safemimic.world.robot.interface import ActionOutcome, JointState, MotionPlan
from tests.exploration.toy import ToyGrasps, ToyRisk, ToyRobot


def corridor() -> ToyRobot:
    # A wall across the straight line at x in [0.12, 0.22], |y| < 0.04: the human path (+x) hits it.
    return ToyRobot(walls=[(np.array([0.12, -0.04, -1.0]), np.array([0.22, 0.04, 1.0]))])


def test_human_first_then_noise() -> None:
    acts = (Action.ee([0.1, 0, 0]), Action.close_gripper())
    s = sample_around(acts, 5, 0.05, np.random.default_rng(0))
    assert s.shape == (5, 2, 10)
    np.testing.assert_array_equal(s[0, 0], acts[0].vector)
    assert np.all(s[:, 1] == acts[1].vector)  # gripper commands carry no noise
    assert np.all(np.linalg.norm(s[:, 0, :3], axis=1) <= 0.15 + 1e-12)
    assert np.all(s[:, 0, 3:] == 0)  # no rotation noise where the human did not rotate


def test_finds_safe_detour_and_never_enters_the_wall() -> None:
    robot = corridor()
    goal = PredicateSuccess({"reach": lambda: robot.pos[0] >= 0.29})
    seg = SegmentGoal("reach", "manipulation", actions=tuple(Action.ee([0.1, 0, 0]) for _ in range(3)))
    cfg = ExplorationConfig(num_samples=10, sigma=0.05)
    trace = Trace()
    res = Explorer(robot, ToyRisk(robot), goal, cfg, seed=1, trace=trace).run([seg])
    assert res.success and robot.pos[0] >= 0.29
    assert robot.collisions == 0
    filtered = [c for e in trace.of_type("candidates") for c in e["candidates"] if c["filtered"]]
    assert filtered, "the wall must have filtered some candidates"


def test_backtracks_by_inverse_actions_when_stuck() -> None:
    # Two sampled sequences; the straight one looks safer at first but runs into a wall at step 2,
    # so the explorer must undo its first step (by executing the inverse) and take the sideways one.
    robot = ToyRobot(walls=[(np.array([0.15, -0.05, -1.0]), np.array([0.25, 0.05, 1.0]))])
    goal = PredicateSuccess({"reach": lambda: robot.pos[0] >= 0.19})
    seqs = np.zeros((2, 2, 10))
    seqs[:, :, 0] = 0.1
    seqs[1, 0, 1] = 0.1  # sequence 1 steps sideways first

    seg = SegmentGoal("reach", "manipulation", sampler=lambda rng, m: seqs)
    trace = Trace()
    res = Explorer(robot, ToyRisk(robot, y_penalty=3.0), goal, ExplorationConfig(), trace=trace).run([seg])
    assert res.success and robot.collisions == 0
    assert res.backtracks == 1
    np.testing.assert_allclose(robot.pos, [0.2, 0.1, 0.0])
    executed = [(e["action"][:2], e["inverse"]) for e in trace.of_type("execute")]
    assert executed[0] == ([0.1, 0.0], False) and executed[1] == ([-0.1, -0.0], True)
    assert [e["to"] for e in trace.of_type("backtrack")] == ["step"]


def test_undo_in_joint_space_moves_back_to_the_joints_the_action_started_from() -> None:
    """With ``undo_joint_space`` the backtrack of an arm motion is a joint move to the command before it
    (traced as an inverse joint move), not ``-a``."""
    robot = ToyRobot(walls=[(np.array([0.15, -0.05, -1.0]), np.array([0.25, 0.05, 1.0]))])
    robot.joints[:] = 0.3
    goal = PredicateSuccess({"reach": lambda: robot.pos[0] >= 0.19})
    seqs = np.zeros((2, 2, 10))
    seqs[:, :, 0] = 0.1
    seqs[1, 0, 1] = 0.1
    seg = SegmentGoal("reach", "manipulation", sampler=lambda rng, m: seqs)
    trace = Trace()
    moved_to: list[np.ndarray] = []
    move = robot.move_joints
    robot.move_joints = lambda q, speed=0.8: (moved_to.append(np.array(q)), move(q, speed))[1]  # type: ignore[method-assign]
    cfg = ExplorationConfig(undo_joint_space=True)
    res = Explorer(robot, ToyRisk(robot, y_penalty=3.0), goal, cfg, trace=trace).run([seg])
    assert res.success and res.backtracks == 1
    undo = [e for e in trace.of_type("execute") if e["inverse"]]
    assert [e["kind"] for e in undo] == ["joints"]
    np.testing.assert_allclose(moved_to[-1], 0.3)


def _grasp_then_lift(robot: ToyRobot, config: ExplorationConfig) -> tuple[Any, Trace]:
    """Grasp (toy modes 0-2, the human's approach +x) then lift 10 cm, which mode 0 may not: the run's
    result and trace."""
    goal = PredicateSuccess({"grasp": lambda: robot.held_mode >= 0, "lift": lambda: robot.pos[2] >= 0.09})
    segs = [
        SegmentGoal("grasp", "grasping", target_body=7, human_approach=np.array([1.0, 0, 0])),
        SegmentGoal("lift", "manipulation", actions=(Action.ee([0, 0, 0.1]),)),
    ]
    trace = Trace()
    ex = Explorer(robot, ToyRisk(robot, forbid_mode=0), goal, config, trace=trace)
    ex.grasp_sampler = ToyGrasps()  # type: ignore[assignment]
    return ex.run(segs), trace


def test_switches_grasp_mode_when_post_grasp_exploration_fails() -> None:
    robot = ToyRobot()
    res, trace = _grasp_then_lift(robot, ExplorationConfig())
    assert res.success and robot.held_mode == 1
    assert res.grasp_switches == 1
    kinds = [e["to"] for e in trace.of_type("backtrack")]
    assert "grasp" in kinds


def test_budget_forces_grasp_switch() -> None:
    robot = ToyRobot()
    # mode 0 can move freely but never succeeds (goal needs mode 2): the 50-action budget must run out.
    goal = PredicateSuccess(
        {"grasp": lambda: robot.held_mode >= 0, "lift": lambda: robot.held_mode == 2 and robot.pos[2] > 0.05}
    )
    segs = [
        SegmentGoal("grasp", "grasping", target_body=7),
        SegmentGoal("lift", "manipulation", actions=tuple(Action.ee([0, 0, 0.03]) for _ in range(4))),
    ]
    ex = Explorer(robot, ToyRisk(robot), goal, ExplorationConfig(num_samples=4, max_actions_per_mode=50))
    ex.grasp_sampler = ToyGrasps()  # type: ignore[assignment]
    res = ex.run(segs)
    assert res.success and robot.held_mode == 2
    assert res.grasp_switches == 2
    assert res.backtracks >= 50


class _OneHoldingGrasp(ToyRobot):
    """A toy whose grasp modes other than 0 miss (the gripper closes on nothing)."""

    def act(self, action: Action) -> ActionOutcome:
        if action.is_gripper and action.gripper_command < 0 and round(float(self.joints[0])) != 0:
            self.gripper_closed = True
            return ActionOutcome(action, 0.5, 0.0, 0.0, False)
        return super().act(action)


def test_a_stage_undone_by_the_backtrack_to_the_grasp_still_counts_as_reached() -> None:
    """Mode 0 is grasped, its lift fails, the run backtracks to the grasp and no other mode
    holds: the grasp was reached (the benchmark's accumulated success counts it) but is not held."""
    robot = _OneHoldingGrasp()
    goal = PredicateSuccess({"grasp": lambda: robot.held_mode >= 0, "lift": lambda: robot.held_mode == 2})
    segs = [
        SegmentGoal("grasp", "grasping", target_body=7),
        SegmentGoal("lift", "manipulation", actions=(Action.ee([0, 0, 0.03]),)),
    ]
    trace = Trace()
    ex = Explorer(robot, ToyRisk(robot), goal, ExplorationConfig(num_samples=2), trace=trace)
    ex.grasp_sampler = ToyGrasps()  # type: ignore[assignment]
    res = ex.run(segs)
    assert "grasp" in [e["to"] for e in trace.of_type("backtrack")]
    assert not res.success and res.stage_success == [False, False] and robot.held_mode == -1
    assert [(o.success, o.reached) for o in res.segments] == [(False, True), (False, False)]


def test_a_release_where_the_goal_would_not_hold_is_refused() -> None:
    """Letting go of a carried object cannot be undone by closing the gripper again: the candidate that
    opens the hand short of the target is refused (traced), the one that first moves over it runs; a
    detector with no pre-release question for the goal (or the check off) lets both go."""
    seqs = np.zeros((2, 2, 10))
    seqs[0, 0, 9] = 1.0  # let go here (x = 0), then nothing
    seqs[1, 0, 0], seqs[1, 1, 9] = 0.1, 1.0  # over the target (x = 0.1), then let go
    for check, ask, x_released in ((True, True, 0.1), (False, True, 0.0), (True, False, 0.0)):
        robot = ToyRobot(gripper_closed=True, held_mode=0)
        released_at: list[float] = []
        orig = robot.act

        def act(a: Action, robot: ToyRobot = robot, orig: Any = orig, log: list[float] = released_at) -> Any:
            if a.is_gripper and a.gripper_command > 0:
                log.append(float(robot.pos[0]))
            return orig(a)

        robot.act = act  # type: ignore[method-assign]
        preds = {"place": lambda robot=robot: not robot.gripper_closed and robot.pos[0] >= 0.09}
        if ask:
            preds[ready_name("place")] = lambda robot=robot: robot.pos[0] >= 0.09
        seg = SegmentGoal("place", "manipulation", sampler=lambda rng, m: seqs)
        trace = Trace()
        cfg = ExplorationConfig(release_check=check, risk_tie=0.0)
        Explorer(robot, ToyRisk(robot), PredicateSuccess(preds), cfg, trace=trace).run([seg])
        refused = [
            c for e in trace.of_type("candidates") for c in e["candidates"] if c.get("release_refused")
        ]
        assert released_at[0] == pytest.approx(x_released)
        assert len(refused) == (1 if check and ask else 0)


def test_gives_up_when_nothing_is_safe() -> None:
    robot = ToyRobot(walls=[(np.array([0.01, -1.0, -1.0]), np.array([1.0, 1.0, 1.0]))])
    goal = PredicateSuccess({"reach": lambda: robot.pos[0] >= 0.29})
    seg = SegmentGoal("reach", "manipulation", actions=(Action.ee([0.1, 0, 0]),))
    res = Explorer(robot, ToyRisk(robot), goal, ExplorationConfig()).run([seg])
    assert not res.success and res.stopped and robot.collisions == 0
    assert res.actions_executed == 0


class _BlockedRobot(ToyRobot):
    """A toy whose motions into x > 0.15 are blocked: the tool stays put and reports the tracking error
    (what a real arm pressed against an unseen obstacle shows); its risk model sees nothing."""

    def act(self, action: Action):  # type: ignore[no-untyped-def]
        target = self.pos + action.ee_translation
        if not action.is_gripper and target[0] > 0.15:
            self.collisions += 1
            out = super().act(Action.ee([0.0, 0.0, 0.0]))
            return dataclasses.replace(out, tracking_error=float(np.linalg.norm(action.ee_translation)))
        return super().act(action)


def test_sensed_failure_is_undone_at_once() -> None:
    """The reflex: a blocked motion the safety model missed is undone and the next candidate tried; with
    the reflex off (the paper's Algorithm 1) the explorer goes on from the blocked state."""
    seqs = np.zeros((2, 2, 10))
    seqs[0, :, 0] = 0.1  # straight on: the second step is blocked
    seqs[1, :, 1] = 0.1  # sideways: free
    for reflex in (True, False):
        robot = _BlockedRobot()
        goal = PredicateSuccess({"reach": lambda robot=robot: robot.pos[1] >= 0.19})
        seg = SegmentGoal("reach", "manipulation", sampler=lambda rng, m: seqs)
        trace = Trace()
        cfg = ExplorationConfig(sensed_failure_reflex=reflex)
        res = Explorer(robot, ToyRisk(robot), goal, cfg, trace=trace).run([seg])
        reasons = [e["reason"] for e in trace.of_type("backtrack")]
        sensed = [r for r in reasons if r.startswith("sensed failure: motion blocked")]
        assert res.success
        assert len(sensed) == (1 if reflex else 0)
        assert robot.collisions == 1


class _LimitedRobot(ToyRobot):
    """A toy whose one joint follows the tool's x and ends at 0.15 (its figures say so)."""

    def joint_state(self) -> JointState:
        return JointState(("j",), self.pos[:1].copy(), np.zeros(1), limits=np.array([[-1.0, 0.15]]))


def test_reflex_undoes_a_motion_into_a_joint_limit() -> None:
    seqs = np.zeros((2, 2, 10))
    seqs[0, :, 0] = 0.07  # straight on: the second step ends 0.01 from the joint's end
    seqs[1, :, 1] = 0.1  # sideways: free
    robot = _LimitedRobot()
    goal = PredicateSuccess({"reach": lambda: robot.pos[1] >= 0.19})
    seg = SegmentGoal("reach", "manipulation", sampler=lambda rng, m: seqs)
    trace = Trace()
    res = Explorer(robot, ToyRisk(robot), goal, ExplorationConfig(), trace=trace).run([seg])
    reasons = [e["reason"] for e in trace.of_type("backtrack")]
    assert res.success and any(r.startswith("sensed failure: j 0.010 from its limit") for r in reasons)


def test_a_joint_left_resting_at_its_limit_counts_as_sensed() -> None:
    """A joint already in the reflex's zone: an action that leaves it there is undone (with
    ``sensed_joint_rest``) and one that moves it out is taken; without it the robot goes on at the limit."""
    seqs = np.zeros((2, 2, 10))
    seqs[0, :, 1] = 0.05  # sideways twice: the joint (tool x) stays 0.01 from its end
    seqs[1, 0, :2] = (-0.05, 0.05)  # sideways and back out of the zone, then sideways
    seqs[1, 1, 1] = 0.05
    for rest, x_end in ((True, 0.09), (False, 0.14)):
        robot = _LimitedRobot(pos=np.array([0.14, 0.0, 0.0]))
        goal = PredicateSuccess({"reach": lambda robot=robot: robot.pos[1] >= 0.09})
        seg = SegmentGoal("reach", "manipulation", sampler=lambda rng, m: seqs)
        cfg = ExplorationConfig(sensed_joint_rest=rest)
        res = Explorer(robot, ToyRisk(robot), goal, cfg, trace=Trace()).run([seg])
        assert res.success
        np.testing.assert_allclose(robot.pos[0], x_end, atol=1e-9)


class _BumpRobot(ToyRobot):
    """A toy that bumps into something unseen past x = 0.15: it gets there, and reports the tracking
    error of the bump (its undo is exact, as a real robot's commanded-pose inverse is)."""

    def act(self, action: Action):  # type: ignore[no-untyped-def]
        out = super().act(action)
        if not action.is_gripper and action.ee_translation[0] > 0 and self.pos[0] > 0.15:
            self.collisions += 1
            return dataclasses.replace(out, tracking_error=0.05)
        return out


def test_a_sensed_failure_is_not_repeated_from_the_same_state() -> None:
    """Two first steps a hair apart lead to the same blocked second step: the reflex undoes it once, and
    from the second first step (the same state within tolerance) the memory skips it; without the
    memory the robot presses into the obstacle again."""
    seqs = np.zeros((3, 2, 10))
    seqs[0, 0, 0], seqs[0, 1, 0] = 0.1, 0.1  # +x, then +x: blocked (x > 0.15)
    seqs[1, 0, 0], seqs[1, 1, 0] = 0.101, 0.1  # a hair off the first, then the same blocked step
    seqs[2, :, 1] = 0.1  # sideways twice: free, reaches the goal
    for remember, collisions in ((True, 1), (False, 2)):
        robot = _BumpRobot()
        goal = PredicateSuccess({"reach": lambda robot=robot: robot.pos[1] >= 0.19})
        seg = SegmentGoal("reach", "manipulation", sampler=lambda rng, m: seqs)
        trace = Trace()
        # (the dead-end memory, off here, would skip the second arrival's whole depth as well)
        cfg = ExplorationConfig(remember_sensed_failures=remember, remember_dead_ends=False)
        res = Explorer(robot, ToyRisk(robot), goal, cfg, trace=trace).run([seg])
        assert res.success
        assert robot.collisions == collisions
        skipped = [c for e in trace.of_type("candidates") for c in e["candidates"] if c["sensed_before"]]
        assert len(skipped) == (1 if remember else 0)


def test_a_drive_after_arm_work_lifts_the_hand_and_lowers_it_on_arrival() -> None:
    robot = ToyRobot()
    arrived = {"n": False}
    goal = PredicateSuccess({"work": lambda: True, "drive": lambda: arrived["n"]})
    work = SegmentGoal("work", "manipulation", actions=(Action.ee([0.0, 0.05, 0.0]),))
    drive_seq = np.zeros((1, 1, 10))
    drive_seq[0, 0, 6] = 0.2

    def drive_sampler(rng: np.random.Generator, m: int) -> np.ndarray:
        arrived["n"] = True  # the toy's base motion does not move its hand; any drive arrives
        return drive_seq

    drive = SegmentGoal("drive", "navigation", sampler=drive_sampler)
    trace = Trace()
    res = Explorer(robot, ToyRisk(robot), goal, ExplorationConfig(sigma=0.0), trace=trace).run([work, drive])
    assert res.success
    steps = [(e["step"], e["executed"]) for e in trace.of_type("drive_hand")]
    assert steps == [("lift", True), ("lower", True)]
    zs = [e["action"][2] for e in trace.of_type("execute") if e["action"] is not None]
    assert zs.count(0.1) == 1 and zs.count(-0.1) == 1
    np.testing.assert_allclose(robot.pos, [0.0, 0.05, 0.0], atol=1e-9)  # back at the work's height
    # A first drive (nothing done with the arm before it) and drive_hand_lift = 0 leave the hand alone.
    for segs, cfg in (
        ([drive], ExplorationConfig()),
        ([work, drive], ExplorationConfig(drive_hand_lift=0.0)),
    ):
        t2 = Trace()
        Explorer(ToyRobot(), None, goal, cfg, trace=t2).run(segs)
        assert not t2.of_type("drive_hand")


class _CeilingRisk(ToyRisk):
    """The toy's risk, plus: any upward hand motion is predicted unsafe (a shelf above the hand)."""

    def risks(self, obs, actions):  # type: ignore[no-untyped-def]
        out = super().risks(obs, actions)
        out[np.asarray(actions)[:, 2] > 0, 0] = 0.9
        return out


def test_the_drive_lift_is_skipped_when_unsafe_and_undone_when_the_drive_fails() -> None:
    from safemimic.memory.experiment import exploration_by_segment

    work = SegmentGoal("work", "manipulation", actions=(Action.ee([0.0, 0.05, 0.0]),))
    drive_seq = np.zeros((1, 1, 10))
    drive_seq[0, 0, 6] = 0.2
    drive = SegmentGoal("drive", "navigation", sampler=lambda rng, m: drive_seq)
    # Predicted unsafe: skipped, the drive goes on with the hand where it was, nothing to lower.
    robot = ToyRobot()
    goal = PredicateSuccess({"work": lambda: True, "drive": lambda: True})
    trace = Trace()
    cfg = ExplorationConfig(release_back_out=False)  # (the toy's hand is open: it would back out first)
    res = Explorer(robot, _CeilingRisk(robot), goal, cfg, trace=trace).run([work, drive])
    assert res.success and [(e["step"], e["executed"]) for e in trace.of_type("drive_hand")] == [
        ("lift", False)
    ]
    # The drive fails: the lift is undone with it, the hand ends where the work left it.
    robot = ToyRobot()
    goal = PredicateSuccess({"work": lambda: True, "drive": lambda: False})
    trace = Trace()
    cfg = ExplorationConfig(max_segment_attempts=1)
    res = Explorer(robot, ToyRisk(robot), goal, cfg, trace=trace).run([work, drive])
    assert not res.success
    np.testing.assert_allclose(robot.pos, [0.0, 0.05, 0.0], atol=1e-9)
    # The lift and the lowering are not explored actions.
    robot = ToyRobot()
    goal = PredicateSuccess({"work": lambda: True, "drive": lambda: True})
    trace = Trace()
    res = Explorer(robot, ToyRisk(robot), goal, ExplorationConfig(), trace=trace).run([work, drive])
    assert res.success and len(trace.of_type("drive_hand")) == 2
    assert sum(exploration_by_segment(trace).values()) == res.explored_actions


def test_a_segment_whose_goal_holds_early_still_lets_go() -> None:
    """Open a drawer: the goal holds after the first pull, the second pull (into the drawer's stop) is
    predicted unsafe (the "nothing safe left but the goal holds" exit), so the plan's closing release
    never ran: it is done then, SQF-checked; one predicted unsafe is traced and not executed."""
    robot = ToyRobot(gripper_closed=True, held_mode=0)
    robot.walls.append((np.array([-1.0, 0.07, -1.0]), np.array([1.0, 2.0, 1.0])))  # the drawer's stop
    pulled = PredicateSuccess({"open": lambda: robot.pos[1] > 0.04})
    pull = Action.ee([0.0, 0.05, 0.0])
    seg = SegmentGoal("open", "manipulation", actions=(pull, pull, Action.open_gripper()))
    trace = Trace()
    cfg = ExplorationConfig(sigma=0.0, num_samples=1, check_success_every_action=False)
    res = Explorer(robot, ToyRisk(robot), pulled, cfg, trace=trace).run([seg])
    assert res.success
    assert not robot.gripper_closed and robot.held_mode == -1
    # A plan that ran to its end let go itself: no extra release.
    robot2 = ToyRobot(gripper_closed=True, held_mode=0)
    t2 = Trace()
    easy = PredicateSuccess({"open": lambda: robot2.pos[1] > 0.09})
    assert Explorer(robot2, ToyRisk(robot2), easy, cfg, trace=t2).run([seg]).success
    assert not robot2.gripper_closed and not t2.of_type("release")
    # The release predicted unsafe: traced, not executed, the gripper stays closed.
    robot3 = ToyRobot(gripper_closed=True, held_mode=0)
    robot3.walls.append((np.array([-1.0, 0.07, -1.0]), np.array([1.0, 2.0, 1.0])))
    t3 = Trace()
    pulled3 = PredicateSuccess({"open": lambda: robot3.pos[1] > 0.04})
    assert Explorer(robot3, _NoLettingGo(robot3), pulled3, cfg, trace=t3).run([seg]).success
    assert robot3.gripper_closed and [e["executed"] for e in t3.of_type("release")] == [False]
    # The release is not an explored action (the memory experiment's count matches the run's).
    from safemimic.memory.experiment import exploration_by_segment

    assert sum(exploration_by_segment(trace).values()) == res.explored_actions


class _NoLettingGo(ToyRisk):
    """The toy's risk, plus: opening the gripper is predicted unsafe (an object drop)."""

    def risks(self, obs, actions):  # type: ignore[no-untyped-def]
        out = super().risks(obs, actions)
        out[np.asarray(actions)[:, 9] > 0, 5] = 0.9
        return out


class _WristRobot(ToyRobot):
    """A toy whose wrist joint follows the tool's height while it holds the grasp planned with the
    identity orientation, and goes the other way for its half-turn twin; the wrist ends at 0.1."""

    def solve_ee(self, pose, *args, **kwargs):  # type: ignore[no-untyped-def]
        sol = super().solve_ee(pose, *args, **kwargs)
        sol.q[1] = 0.0 if np.allclose(np.abs(pose[3:]), [1.0, 0.0, 0.0, 0.0]) else 1.0  # which twin
        return sol

    @property
    def twin(self) -> bool:
        return bool(self.joints[1] > 0.5)

    def joint_state(self) -> JointState:
        wrist = -self.pos[2] if self.twin else self.pos[2]
        return JointState(("wrist",), np.array([wrist]), np.zeros(1), limits=np.array([[-1.0, 0.1]]))


def test_an_approach_into_a_joint_limit_ends_the_mode_and_its_twin_is_tried() -> None:
    """The grasp's approach steps have the sensed-failure reflex: the wrist driven to its limit ends
    that attempt (unwound), and the same grasp turned half a turn, which turns the wrist the other
    way, is tried before the next mode."""
    robot = _WristRobot()
    goal = PredicateSuccess({"grasp": lambda: robot.held_mode >= 0})
    seg = SegmentGoal("grasp", "grasping", target_body=7, human_approach=np.array([0.0, 0.0, 1.0]))
    trace = Trace()
    ex = Explorer(robot, ToyRisk(robot), goal, ExplorationConfig(), trace=trace)
    ex.grasp_sampler = ToyGrasps()  # type: ignore[assignment]
    res = ex.run([seg])
    attempts = trace.of_type("grasp_mode")
    assert res.success and robot.held_mode == 0 and robot.twin
    assert "sensed failing (wrist" in attempts[0]["result"]
    assert attempts[1].get("twin_retry") and attempts[1]["mode"] == 0 and attempts[1]["result"] == "holding"
    assert max(abs(e["ee"][2]) for e in trace.of_type("execute") if e["ee"]) < 0.23  # never past the limit


class _ParkingRobot(ToyRobot):
    """A toy that reaches grasps only up to x = 0.56 from where its base stands, and whose base is
    blocked (tracking error 5 cm) when moved straight forward."""

    def solve_ee(self, pose, *args, **kwargs):  # type: ignore[no-untyped-def]
        return super().solve_ee(pose, *args, **kwargs) if pose[0] <= 0.56 else None

    def act(self, action: Action) -> ActionOutcome:
        out = super().act(action)
        twist = action.base_twist
        if action.moves_base and twist[0] > 0 and abs(twist[1]) < 1e-9:
            return dataclasses.replace(out, tracking_error=0.05)
        return out


def test_a_blocked_base_repositioning_gives_way_to_the_next_offset() -> None:
    """A grasp out of the arm's reach: the nearest base offset that reaches it is blocked (sensed), so it
    is undone and the next offset that reaches the grasp is taken; with ``grasp_base_tries=1`` the mode
    is given up instead."""
    from safemimic.exploration.grasp_modes import GraspCandidate

    for tries, ok in ((3, True), (1, False)):
        robot = _ParkingRobot()
        trace = Trace()
        ex = Explorer(robot, ToyRisk(robot), None, ExplorationConfig(grasp_base_tries=tries), trace=trace)  # type: ignore[arg-type]
        g = GraspCandidate(np.array([0.65, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]), 1.0)
        assert ex._execute_grasp(g, 0) is ok
        ev = trace.of_type("grasp_mode")[0]
        undone = [e for e in trace.of_type("execute") if e["inverse"]]
        assert len(undone) == 1 and undone[0]["action"][6] == -0.1  # the blocked forward move, undone
        if ok:
            assert ev["base_move"] == [0.1, -0.1, 0.0] and ev["base_moves_refused"] == 1
            assert ev["result"] == "holding"
        else:
            assert "sensed failing (motion blocked" in ev["result"]


class _UnsafeParkRisk(ToyRisk):
    """The toy's risks, and every base repositioning straight forward predicted unsafe."""

    def risks(self, obs, actions):  # type: ignore[no-untyped-def]
        out = super().risks(obs, actions)
        for i, a in enumerate(actions):
            if np.any(a[6:9]) and a[6] > 0 and abs(a[7]) < 1e-9:
                out[i, 1] = 0.9
        return out


def test_a_base_repositioning_predicted_unsafe_is_not_executed_and_the_next_offset_is() -> None:
    from safemimic.exploration.grasp_modes import GraspCandidate

    robot = _ParkingRobot()
    trace = Trace()
    ex = Explorer(robot, _UnsafeParkRisk(robot), None, ExplorationConfig(), trace=trace)  # type: ignore[arg-type]
    before = len(ex.stack)
    assert ex._execute_grasp(GraspCandidate(np.array([0.65, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]), 1.0), 0)
    ev = trace.of_type("grasp_mode")[0]
    assert ev["base_move"] == [0.1, -0.1, 0.0] and ev["base_moves_refused"] == 1 and "risks" not in ev
    assert not [e for e in trace.of_type("execute") if e["inverse"]]  # nothing to undo: nothing was done
    base_moves = [e for e in trace.of_type("execute") if e["action"] and any(e["action"][6:9])]
    assert len(base_moves) == 1 and len(ex.stack) == before + len(trace.of_type("execute"))


class _StiffLiftRobot(_LimitedRobot):
    """A toy whose joint follows the tool's height (its end at 0.15) and reads the tool x otherwise."""

    def joint_state(self) -> JointState:
        return JointState(("j",), self.pos[2:3].copy(), np.zeros(1), limits=np.array([[-1.0, 0.15]]))


def test_a_drive_lift_sensed_failing_is_undone_and_a_release_never_is() -> None:
    """The drive's hand lift runs a joint into its limit: undone at once, the event says so and counts it
    as not executed; the late release (a gripper command) is executed whatever the joints read."""
    robot = _StiffLiftRobot(pos=np.array([0.0, 0.0, 0.14]))
    trace = Trace()
    ex = Explorer(robot, ToyRisk(robot), None, ExplorationConfig(), trace=trace)  # type: ignore[arg-type]
    assert not ex._hand_step(Action.ee([0.0, 0.0, 0.005]), "lift")
    ev = trace.of_type("drive_hand")[0]
    assert ev["executed"] is False and "from its limit" in ev["sensed"]
    np.testing.assert_allclose(robot.pos[2], 0.14)
    assert ex.stack == []
    robot.gripper_closed = True
    assert ex._traced_step(Action.open_gripper(), "release")
    assert not robot.gripper_closed and len(ex.stack) == 1


def test_the_rest_rule_reads_arm_motions_only() -> None:
    """A joint resting in the zone: a gripper command or a drive from there is not a sensed failure (they
    cannot move the arm out of it); an arm motion that leaves it there is."""
    robot = _LimitedRobot(pos=np.array([0.14, 0.0, 0.0]))
    ex = Explorer(robot, ToyRisk(robot), None, ExplorationConfig(sensed_joint_rest=True))  # type: ignore[arg-type]
    for a, sensed in (
        (Action.close_gripper(), False),
        (Action.base(0.1, 0.0, 0.0), False),
        (Action.ee([0.0, 0.05, 0.0]), True),
    ):
        assert bool(ex._reflexive(a, 0.0)) is sensed


def test_a_handle_is_held_compliantly_an_object_stiffly() -> None:
    """Each grasp segment sets the controller mode: a handle (``target_geom`` >= 0) with the wrist
    admittance, any other grasp stiff, again when a backtrack returns to the grasp."""

    @dataclasses.dataclass
    class ModalToy(ToyRobot):
        modes: list[bool] = dataclasses.field(default_factory=list)

        def set_compliance(self, on: bool) -> None:
            self.modes.append(on)

    robot = ModalToy()
    goal = PredicateSuccess(
        {
            "grasp handle": lambda: robot.held_mode >= 0,
            "open": lambda: robot.pos[2] >= 0.09,
            "grasp item": lambda: robot.held_mode >= 0,
        }
    )
    segs = [
        SegmentGoal(
            "grasp handle", "grasping", target_body=7, target_geom=3, human_approach=np.r_[1.0, 0, 0]
        ),
        SegmentGoal("open", "manipulation", actions=(Action.ee([0, 0, 0.1]), Action.open_gripper())),
        SegmentGoal("grasp item", "grasping", target_body=7, human_approach=np.r_[1.0, 0, 0]),
    ]
    ex = Explorer(robot, ToyRisk(robot, forbid_mode=0), goal, ExplorationConfig(), trace=Trace())
    ex.grasp_sampler = ToyGrasps()  # type: ignore[assignment]
    assert ex.run(segs).success
    # the handle, again after the backtrack from mode 0 (its opening was forbidden), then the item
    assert robot.modes == [True, True, False]


class _DropRisk:
    """Opening the gripper reads 0.9 on the object-drop head, everything else 0."""

    def risks(self, obs: object, actions: np.ndarray) -> np.ndarray:
        out = np.zeros((len(actions), 6))
        out[actions[:, 9] > 0, 5] = 0.9
        return out


def test_letting_go_of_a_handle_cannot_drop_an_object() -> None:
    ex = Explorer(ToyRobot(), _DropRisk(), PredicateSuccess({}), ExplorationConfig(), trace=Trace())
    handle = SegmentGoal("grasp handle", "grasping", target_body=7, target_geom=3)
    item = SegmentGoal("grasp item", "grasping", target_body=7)
    ex._hold_mode(handle)
    assert ex._action_risk(Action.open_gripper())[1] == 0.0
    ex._hold_mode(item)
    assert ex._action_risk(Action.open_gripper())[1] == 0.9  # a carried object can fall
    ex._hold_mode(handle)
    assert ex._action_risk(Action.ee([0.0, 0.0, 0.05]))[1] == 0.0


def test_after_letting_go_of_a_handle_the_hand_backs_out_along_its_approach() -> None:
    @dataclasses.dataclass
    class Facing(ToyRobot):  # the tool's approach (z) along the base's +x
        def ee_pose(self) -> np.ndarray:
            return np.r_[self.pos, np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0]

    robot = Facing()
    goal = PredicateSuccess({"grasp": lambda: robot.held_mode >= 0, "open": lambda: True, "go": lambda: True})
    segs = [
        SegmentGoal("grasp", "grasping", target_body=7, target_geom=3, human_approach=np.r_[1, 0, 0]),
        SegmentGoal("open", "manipulation", actions=(Action.ee([0, 0, 0.01]), Action.open_gripper())),
        SegmentGoal("go", "navigation", actions=(Action.base(0.1),)),
    ]
    trace = Trace()
    ex = Explorer(robot, ToyRisk(robot), goal, ExplorationConfig(), trace=trace)
    ex.grasp_sampler = ToyGrasps()  # type: ignore[assignment]
    assert ex.run(segs).success
    steps = trace.of_type("drive_hand")
    assert [e["step"] for e in steps] == ["back_out"] and steps[0]["executed"]
    back = next(e for e in trace.of_type("execute") if e["t"] > steps[0]["t"])
    np.testing.assert_allclose(back["action"][:3], [-0.12, 0.0, 0.0], atol=1e-9)
    # the successful drive and its back-out stay done: nothing is undone after the back-out
    assert not [e for e in trace.of_type("execute") if e["t"] > steps[0]["t"] and e["inverse"]]


class _EdgeRisk(ToyRisk):
    """The toy's risk, plus: an upward hand motion is predicted unsafe while the hand is at x > -0.05
    (a finger under a counter's edge after letting go)."""

    def risks(self, obs, actions):  # type: ignore[no-untyped-def]
        out = super().risks(obs, actions)
        if self.robot.pos[0] > -0.05:
            out[np.asarray(actions)[:, 2] > 0, 3] = 0.9
        return out


def test_an_open_hand_that_may_not_rise_backs_out_first() -> None:
    @dataclasses.dataclass
    class Facing(ToyRobot):  # the tool's approach (z) along the base's +x
        def ee_pose(self) -> np.ndarray:
            return np.r_[self.pos, np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0]

    for on in (True, False):
        robot = Facing()
        goal = PredicateSuccess({"place": lambda: True, "go": lambda: True})
        segs = [
            SegmentGoal("place", "manipulation", actions=(Action.ee([0, 0, -0.01]), Action.open_gripper())),
            SegmentGoal("go", "navigation", actions=(Action.base(0.1),)),
        ]
        trace = Trace()
        cfg = ExplorationConfig(sigma=0.0, release_back_out=on)
        assert Explorer(robot, _EdgeRisk(robot), goal, cfg, trace=trace).run(segs).success
        steps = [(e["step"], e["executed"]) for e in trace.of_type("drive_hand")]
        if on:  # refused, backed out, lifted from there, lowered on arrival; the hand stays back
            assert steps == [("lift", False), ("back_out", True), ("lift", True), ("lower", True)]
            np.testing.assert_allclose(robot.pos, [-0.12, 0.0, -0.01], atol=1e-9)
        else:
            assert steps == [("lift", False)]
            np.testing.assert_allclose(robot.pos, [0.0, 0.0, -0.01], atol=1e-9)
    # The drive fails: its lift and back-out are undone with it.
    robot = Facing()
    goal = PredicateSuccess({"place": lambda: True, "go": lambda: False})
    segs = [
        SegmentGoal("place", "manipulation", actions=(Action.ee([0, 0, -0.01]), Action.open_gripper())),
        SegmentGoal("go", "navigation", actions=(Action.base(0.1),)),
    ]
    cfg = ExplorationConfig(sigma=0.0, max_segment_attempts=1)
    assert not Explorer(robot, _EdgeRisk(robot), goal, cfg, trace=Trace()).run(segs).success
    np.testing.assert_allclose(robot.pos, [0.0, 0.0, -0.01], atol=1e-9)
    # A closed hand (an object still held) does not back out.
    robot = Facing()
    goal = PredicateSuccess({"carry": lambda: True, "go": lambda: True})
    segs = [
        SegmentGoal("carry", "manipulation", actions=(Action.close_gripper(), Action.ee([0, 0, -0.01]))),
        SegmentGoal("go", "navigation", actions=(Action.base(0.1),)),
    ]
    trace = Trace()
    ex = Explorer(robot, _EdgeRisk(robot), goal, ExplorationConfig(sigma=0.0), trace=trace)
    assert ex.run(segs).success
    assert [e["step"] for e in trace.of_type("drive_hand")] == ["lift"]


def test_a_failed_drive_undoes_its_back_out_so_retries_do_not_stack_them() -> None:
    @dataclasses.dataclass
    class Facing(ToyRobot):
        def ee_pose(self) -> np.ndarray:
            return np.r_[self.pos, np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0]

    robot = Facing()
    never = PredicateSuccess(
        {"grasp": lambda: robot.held_mode >= 0, "open": lambda: True, "go": lambda: False}
    )
    segs = [
        SegmentGoal("grasp", "grasping", target_body=7, target_geom=3, human_approach=np.r_[1, 0, 0]),
        SegmentGoal("open", "manipulation", actions=(Action.ee([0, 0, 0.01]), Action.open_gripper())),
        SegmentGoal("go", "navigation", actions=(Action.base(0.1),)),  # never arrives
    ]
    trace = Trace()
    cfg = ExplorationConfig(max_segment_attempts=3, num_grasp_modes=1)  # no other grasp: the drive retries
    ex = Explorer(robot, ToyRisk(robot), never, cfg, trace=trace)
    ex.grasp_sampler = ToyGrasps()  # type: ignore[assignment]
    start = robot.pos.copy()
    res = ex.run(segs)
    assert not res.success
    backs = [e for e in trace.of_type("drive_hand") if e["step"] == "back_out"]
    assert len(backs) == 3  # one per attempt of the drive
    assert robot.pos[0] > start[0] - 0.12 - 1e-9  # never more than one back-out deep


def test_handle_back_out_is_one_action_at_most() -> None:
    with pytest.raises(ValueError, match="handle_back_out"):
        ExplorationConfig(handle_back_out=0.2)


def _carry(
    robot: ToyRobot, config: ExplorationConfig, handle: bool = False, sinking: bool = False
) -> tuple[bool, Trace]:
    """Grasp (human wrist at 0.7 m), then a place the human began 0.4 m higher: two 5 cm steps forward
    and let go; the place holds if the tool rose at least 0.3 m since the grasp."""
    grasped_at: list[float] = []  # the tool's height when the gripper closed

    class Recording(ToyRisk):
        def risks(self, obs: Any, actions: np.ndarray) -> np.ndarray:
            if robot.held_mode >= 0 and not grasped_at:
                grasped_at.append(float(robot.pos[2]))
            out = super().risks(obs, actions)
            if sinking:  # the lower a candidate goes, the safer it looks: the search sinks
                out[:, 3] = np.clip(0.4 + 3.0 * actions[:, 2], 0.0, 0.69)
            return out

    goal = PredicateSuccess(
        {
            "grasp": lambda: robot.held_mode >= 0,
            "place": lambda: bool(grasped_at) and robot.pos[2] - grasped_at[0] >= 0.3,
        }
    )
    segs = [
        SegmentGoal(
            "grasp",
            "grasping",
            target_body=7,
            target_geom=3 if handle else -1,
            human_approach=np.r_[1, 0, 0],
            human_grasp_height=0.7,
        ),
        SegmentGoal(
            "place",
            "manipulation",
            actions=(Action.ee([0.05, 0, 0]), Action.ee([0.05, 0, 0]), Action.open_gripper()),
            human_start_height=1.1,
        ),
    ]
    trace = Trace()
    ex = Explorer(robot, Recording(robot), goal, config, trace=trace, seed=3)
    ex.grasp_sampler = ToyGrasps()  # type: ignore[assignment]
    return ex.run(segs).success, trace


def test_a_carried_object_is_raised_to_the_humans_height_before_the_place() -> None:
    robot = ToyRobot()
    ok, trace = _carry(robot, ExplorationConfig(num_grasp_modes=1))
    assert ok
    (ev,) = trace.of_type("carry_height")
    assert ev["dz"] == pytest.approx(0.4) and ev["steps"] == 8  # 0.4 m in steps of at most 5 cm
    # the height tracking puts the search back on the human's height profile at every step
    grasp_z = ex_grasp_z(trace)
    assert robot.pos[2] - grasp_z == pytest.approx(0.4, abs=0.06)
    off = ExplorationConfig(num_grasp_modes=1, carry_height_match=False, max_segment_attempts=1)
    assert not _carry(ToyRobot(), off)[0]


def ex_grasp_z(trace: Trace) -> float:
    """The tool's height at the first place candidates (right after the grasp)."""
    first = next(e for e in trace.of_type("execute") if e["segment"] == 1)
    return float(first["ee"][2]) - float(first["action"][2])


def test_no_height_matching_for_a_handle() -> None:
    _, trace = _carry(ToyRobot(), ExplorationConfig(num_grasp_modes=1, max_segment_attempts=1), handle=True)
    assert not trace.of_type("carry_height")


def test_height_tracking_adds_the_height_error_to_arm_candidates_only() -> None:
    robot = ToyRobot()
    ex = Explorer(robot, ToyRisk(robot), PredicateSuccess({}), ExplorationConfig())
    step = np.zeros((3, 10))
    step[0, 0] = 0.05  # an arm step
    step[1, 9] = 1.0  # a gripper command
    step[2, 6] = 0.1  # a base step
    assert ex._path_tracked(step, 1) is step  # no reference outside a height-matched segment
    robot.pos = np.array([0.0, 0.0, 1.0])
    ex._set_path_ref((Action.ee([0.02, 0.0, 0.01]), Action.ee([0.0, 0.0, 0.01])), np.array([0.0, 0.0, 1.0]))
    robot.pos = np.array([0.0, 0.0, 0.97])
    out = ex._path_tracked(step, 1)
    assert out[0, 2] == pytest.approx(0.04)  # planned 1.01 m after one step, at 0.97 m
    assert out[0, 0] == pytest.approx(0.05)  # x is not tracked here
    np.testing.assert_array_equal(out[1:], step[1:])


def test_path_tracking_on_every_axis_adds_the_position_error() -> None:
    robot = ToyRobot()
    ex = Explorer(robot, ToyRisk(robot), PredicateSuccess({}), ExplorationConfig())
    robot.pos = np.array([0.5, -0.2, 0.8])
    ex._set_path_ref((Action.ee([0.07, 0.02, 0.0]), Action.ee([0.07, 0.02, 0.0])), np.ones(3))
    robot.pos = np.array([0.5, -0.2, 0.81])  # the first step left out, and 1 cm up
    step = np.zeros((1, 10))
    step[0, 0:3] = [0.07, 0.02, 0.0]
    out = ex._path_tracked(step, 1)
    np.testing.assert_allclose(out[0, 0:3], [0.14, 0.04, -0.01])  # catches up with the plan


def test_carry_height_settings_are_checked() -> None:
    with pytest.raises(ValueError, match="carry_height_step"):
        ExplorationConfig(carry_height_step=0.0)


@dataclasses.dataclass
class _NextToTable(ToyRobot):
    """A base (x, y) that starts right at a table ahead (x > -0.02): a sideways drive there scrapes it."""

    base: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(2))

    def act(self, action: Action) -> ActionOutcome:
        if action.moves_base:
            self.base = self.base + action.base_twist[:2]
            return ActionOutcome(action, 0.5, 0.0, 0.0, self.held_mode >= 0)
        return super().act(action)


class _TableRisk(ToyRisk):
    def risks(self, obs: Any, actions: np.ndarray) -> np.ndarray:
        out = super().risks(obs, actions)
        robot = self.robot
        assert isinstance(robot, _NextToTable)
        out[:, 1] = np.where((robot.base[0] > -0.02) & (actions[:, 7] != 0.0), 0.9, out[:, 1])
        return out


def _sideways(config: ExplorationConfig) -> tuple[_NextToTable, bool, Trace]:
    robot = _NextToTable()
    goal = PredicateSuccess({"go": lambda: robot.base[1] >= 0.15})
    seg = SegmentGoal("go", "navigation", actions=(Action.base(0.0, 0.1), Action.base(0.0, 0.1)))
    trace = Trace()
    res = Explorer(robot, _TableRisk(robot), goal, config, trace=trace, seed=1).run([seg])
    return robot, res.success, trace


def test_a_drive_blocked_from_its_first_step_steps_back_tries_again_and_returns() -> None:
    robot, ok, trace = _sideways(ExplorationConfig())
    assert ok
    steps = trace.of_type("drive_base")
    assert [e["step"] for e in steps] == ["back_off", "return"] and all(e["executed"] for e in steps)
    assert robot.base[0] == pytest.approx(0.0, abs=1e-9)  # back where the human's drive put it
    off = ExplorationConfig(drive_back_off=0.0, max_segment_attempts=1)
    assert not _sideways(off)[1]
    with pytest.raises(ValueError, match="drive_back_off"):
        ExplorationConfig(drive_back_off=0.5)


def test_a_drive_whose_goal_holds_only_once_forward_again_succeeds_from_the_step_back() -> None:
    """The retry's sequences end with the step forward before their goal check: a short drive whose goal
    needs the base where the human's drive puts it (not 10 cm back) succeeds from the step back."""
    robot = _NextToTable()
    goal = PredicateSuccess({"go": lambda: robot.base[1] >= 0.15 and robot.base[0] > -0.05})
    seg = SegmentGoal("go", "navigation", actions=(Action.base(0.0, 0.1), Action.base(0.0, 0.1)))
    trace = Trace()
    cfg = ExplorationConfig(max_segment_attempts=1)
    assert Explorer(robot, _TableRisk(robot), goal, cfg, trace=trace, seed=1).run([seg]).success
    steps = trace.of_type("drive_base")
    assert [(e["step"], e["executed"]) for e in steps] == [("back_off", True), ("return", True)]
    assert robot.base[0] == pytest.approx(0.0, abs=1e-9)


def test_the_retrys_step_forward_ends_only_the_retrys_own_sequences() -> None:
    robot = _NextToTable()
    goal = PredicateSuccess({"go": lambda: robot.base[1] >= 0.15, "on": lambda: robot.base[0] >= 0.05})
    segs = [
        SegmentGoal("go", "navigation", actions=(Action.base(0.0, 0.1), Action.base(0.0, 0.1))),
        SegmentGoal("on", "navigation", actions=(Action.base(0.1, 0.0),)),
    ]
    trace = Trace()
    assert (
        Explorer(robot, _TableRisk(robot), goal, ExplorationConfig(), trace=trace, seed=1).run(segs).success
    )
    steps = trace.of_type("drive_base")
    assert [e["step"] for e in steps] == ["back_off", "return"] and all(e["segment"] == 0 for e in steps)


def test_a_step_forward_felt_blocked_is_not_tried_again_in_the_same_retry() -> None:
    """The step forward that ends each retried sequence is blocked (something now stands where the base
    stood): the reflex undoes it once, and the retry's other sequences check their goal where they are."""

    @dataclasses.dataclass
    class Blocked(_NextToTable):
        returns: int = 0

        def act(self, action: Action) -> ActionOutcome:
            out = super().act(action)
            if action.moves_base and action.base_twist[0] > 0.05:  # the step forward
                self.returns += 1
                return dataclasses.replace(out, tracking_error=0.05)
            return out

    robot = Blocked()
    goal = PredicateSuccess({"go": lambda: robot.base[1] >= 0.19})  # held by no sample but the last
    seqs = np.zeros((3, 2, 10))
    seqs[:, :, 7] = 0.09
    seqs[2, :, 7] = 0.1
    seg = SegmentGoal("go", "navigation", sampler=lambda rng, m: seqs)
    trace = Trace()
    cfg = ExplorationConfig(max_segment_attempts=1)
    assert Explorer(robot, _TableRisk(robot), goal, cfg, trace=trace, seed=1).run([seg]).success
    assert robot.returns == 1
    assert robot.base[0] == pytest.approx(-0.1, abs=1e-9)  # it stays back


def test_no_step_back_while_the_wrist_feels_the_hand_pushed() -> None:
    @dataclasses.dataclass
    class Pressed(_NextToTable):
        def observe(self, dense: bool = False) -> Any:
            return dataclasses.replace(super().observe(dense), ft_bin=5)  # the hand against furniture

    robot = Pressed()
    goal = PredicateSuccess({"go": lambda: robot.base[1] >= 0.15})
    seg = SegmentGoal("go", "navigation", actions=(Action.base(0.0, 0.1), Action.base(0.0, 0.1)))
    trace = Trace()
    cfg = ExplorationConfig(max_segment_attempts=1)
    assert not Explorer(robot, _TableRisk(robot), goal, cfg, trace=trace, seed=1).run([seg]).success
    assert not trace.of_type("drive_base") and robot.base[0] == 0.0


def test_height_tracking_keeps_a_sinking_search_on_the_humans_height() -> None:
    robot = ToyRobot()
    ok, trace = _carry(robot, ExplorationConfig(num_grasp_modes=1), sinking=True)
    assert ok and robot.pos[2] - ex_grasp_z(trace) >= 0.3  # the last pick's sinking only
    # without it the lowest-risk picks sink below the place's height and the place fails
    cfg = ExplorationConfig(num_grasp_modes=1, carry_height_track=False, max_segment_attempts=1)
    assert not _carry(ToyRobot(), cfg, sinking=True)[0]


@dataclasses.dataclass
class _TurningBase(ToyRobot):
    """A base pose (x, y, yaw) in the world; base actions are body-frame steps (turn first, small)."""

    base: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))

    def observe(self, dense: bool = False) -> Any:
        return dataclasses.replace(super().observe(dense), base_pose=self.base.copy())

    def act(self, action: Action) -> ActionOutcome:
        if action.moves_base:
            dx, dy, dyaw = action.base_twist
            c, s = np.cos(self.base[2]), np.sin(self.base[2])
            self.base = self.base + np.array([c * dx - s * dy, s * dx + c * dy, dyaw])
            return ActionOutcome(action, 0.5, 0.0, 0.0, self.held_mode >= 0)
        return super().act(action)


def test_the_step_forward_after_a_turning_drive_goes_back_along_the_old_heading() -> None:
    robot = _TurningBase()

    class TurnBlockedAtTheTable(ToyRisk):
        def risks(self, obs: Any, actions: np.ndarray) -> np.ndarray:
            out = super().risks(obs, actions)
            out[:, 1] = np.where((robot.base[0] > -0.02) & (actions[:, 8] != 0.0), 0.9, 0.0)
            return out

    goal = PredicateSuccess({"turn": lambda: robot.base[2] > 1.4})
    seg = SegmentGoal("turn", "navigation", actions=(Action.base(0.0, 0.0, np.pi / 2),))
    trace = Trace()
    ex = Explorer(robot, TurnBlockedAtTheTable(robot), goal, ExplorationConfig(), trace=trace, seed=0)
    assert ex.run([seg]).success
    assert [e["step"] for e in trace.of_type("drive_base")] == ["back_off", "return"]
    np.testing.assert_allclose(robot.base[:2], [0.0, 0.0], atol=0.02)  # where it stood, not 14 cm off


def test_a_step_forward_that_breaks_the_drives_goal_is_undone() -> None:
    robot = _NextToTable()
    # the goal holds only while the base stands back from the table (x < -0.05) and has moved sideways
    goal = PredicateSuccess({"go": lambda: robot.base[1] >= 0.15 and robot.base[0] < -0.05})
    seg = SegmentGoal("go", "navigation", actions=(Action.base(0.0, 0.1), Action.base(0.0, 0.1)))
    trace = Trace()
    ex = Explorer(robot, _TableRisk(robot), goal, ExplorationConfig(), trace=trace, seed=1)
    assert ex.run([seg]).success
    back = trace.of_type("drive_base")[-1]
    assert back["step"] == "return" and back["undone"] and robot.base[0] < -0.05


def _grid(lo: list[float], hi: list[float], n: int = 4) -> np.ndarray:
    """(n^3, 3) points filling the box ``lo``..``hi``."""
    axes = [np.linspace(a, b, n) for a, b in zip(lo, hi, strict=True)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


@dataclasses.dataclass
class _Carrier(ToyRobot):
    """Holds a 5 cm cube 5 cm under the tool; sees it (body 5), a target box's rim (geom 9) at
    ``target`` and optionally a wall (geom 10) in the dense view. A collision is the item's box (not only
    the tool) entering a wall."""

    target: np.ndarray = dataclasses.field(default_factory=lambda: np.array([0.6, 0.0, 0.5]))
    wall: tuple[list[float], list[float]] | None = None
    show_item: bool = True

    def __post_init__(self) -> None:
        if self.wall is not None:
            self.walls = [(np.array(self.wall[0]), np.array(self.wall[1]))]

    def item(self) -> np.ndarray:
        return self.pos - np.array([0.0, 0.0, 0.05])

    def act(self, action: Action) -> ActionOutcome:
        out = super().act(action)
        c = self.item()
        if any(bool(np.all(c + 0.025 >= lo) and np.all(c - 0.025 <= hi)) for lo, hi in self.walls):
            self.collisions += 1
        return out

    def observe(self, dense: bool = False) -> Any:
        obs = super().observe(dense)
        c = self.item()
        parts = [(_grid(list(self.target - 0.1), list(self.target + [0.1, 0.1, 0.0])), 8, 9)]
        if self.show_item:
            parts.append((_grid(list(c - 0.025), list(c + 0.025)), 5, 4))
        if self.wall is not None:
            parts.append((_grid(*self.wall, n=12), 8, 10))  # dense: 4 cm apart, as a wall's face is seen
        pts = np.concatenate([p for p, _, _ in parts]).astype(np.float32)
        seg = np.concatenate([np.full(len(p), b) for p, b, _ in parts]).astype(np.int32)
        geoms = np.concatenate([np.full(len(p), g) for p, _, g in parts]).astype(np.int32)
        return dataclasses.replace(obs, raw_points=pts, raw_segmentation=seg, raw_geoms=geoms)


_HUMAN_OFFSET = np.array([0.03, -0.02, 0.1])  # where the human let go, from the target's centre


def _place_segment() -> SegmentGoal:
    """The human moved 3 cm forward, lowered 5 cm and let go at ``_HUMAN_OFFSET`` from the target."""
    return SegmentGoal(
        "place",
        "manipulation",
        actions=(Action.ee([0.03, 0.0, 0.0]), Action.ee([0.0, 0.0, -0.05]), Action.open_gripper()),
        human_place_offset=_HUMAN_OFFSET,
        carried_body=5,
        place_ref_geoms=(9,),
    )


def _place(robot: _Carrier, config: ExplorationConfig, risk: ToyRisk | None = None) -> tuple[bool, Trace]:
    """``_place_segment`` with the item held; it holds if the item is let go within 2 cm (x, y) of
    where the human's was."""
    robot.gripper_closed = True
    goal_xy = robot.target[:2] + _HUMAN_OFFSET[:2]

    def placed() -> bool:
        return not robot.gripper_closed and bool(np.linalg.norm(robot.item()[:2] - goal_xy) < 0.02)

    trace = Trace()
    ex = Explorer(
        robot, risk or ToyRisk(robot), PredicateSuccess({"place": placed}), config, trace=trace, seed=3
    )
    return ex.run([_place_segment()]).success, trace


ONE = ExplorationConfig(max_segment_attempts=1)


def test_a_place_first_moves_the_carried_object_to_the_humans_offset_from_the_target() -> None:
    ok, trace = _place(_Carrier(pos=np.array([0.4, -0.1, 0.7])), ONE)
    assert ok
    (ev,) = trace.of_type("place_align")
    # the target's centre plus the human's offset, less the item's centre and the 3 cm the actions move
    np.testing.assert_allclose(ev["dxy"], [0.6 + 0.03 - 0.4 - 0.03, 0.0 - 0.02 + 0.1], atol=1e-6)
    assert ev["steps"] == 3 and ev["rise"] == 0.0  # 0.224 m in steps of at most 8 cm, nothing in the way
    off = dataclasses.replace(ONE, place_align=False)
    assert not _place(_Carrier(pos=np.array([0.4, -0.1, 0.7])), off)[0]


WALL = ([0.48, -0.05, 0.3], [0.52, 0.05, 0.67])  # its top 4.5 cm above the item's bottom (0.625 m)


def test_the_alignment_rises_over_what_it_would_sweep_and_comes_back_down() -> None:
    robot = _Carrier(pos=np.array([0.4, 0.0, 0.7]), wall=WALL)
    ok, trace = _place(robot, ONE)
    assert ok and robot.collisions == 0
    (ev,) = trace.of_type("place_align")
    assert ev["rise"] == pytest.approx(0.67 + 0.03 - 0.625)  # over the wall with the clearance
    dz = [e["action"][2] for e in trace.of_type("execute")]
    assert dz[0] > 0 and sum(dz) == pytest.approx(-0.05)  # up first, back down: the human's lowering left
    low = _Carrier(pos=np.array([0.4, 0.0, 0.7]), wall=WALL)
    _place(low, dataclasses.replace(ONE, place_align_clearance=0.0, place_align_max_rise=0.0))
    assert low.collisions > 0  # without the rise the item's box goes through the wall


def test_a_wall_taller_than_the_item_raises_it_further_or_is_not_crossed() -> None:
    tall = ([0.48, -0.05, 0.3], [0.52, 0.05, 0.74])  # above the item's top (0.675 m) too
    robot = _Carrier(pos=np.array([0.4, 0.0, 0.7]), wall=tall)
    ok, trace = _place(robot, ONE)
    (ev,) = trace.of_type("place_align")
    assert ok and robot.collisions == 0 and ev["rise"] == pytest.approx(0.74 + 0.03 - 0.625)
    _, trace = _place(
        _Carrier(pos=np.array([0.4, 0.0, 0.7]), wall=tall), dataclasses.replace(ONE, place_align_max_rise=0.1)
    )
    assert trace.of_type("place_align")[0]["skipped"] == "rise"


@dataclasses.dataclass
class _HeadCarrier(_Carrier):
    """A carrier whose held item is seen only with the head turned to the tool (it hangs beside the
    default view); the camera sits 1.2 m above the base's origin."""

    pan: float = 0.0
    looks: list[tuple[float, float | None]] = dataclasses.field(default_factory=list)

    def look(self, pan: float = 0.0, tilt: float | None = None, duration: float = 0.4) -> None:
        self.pan = pan
        self.looks.append((pan, tilt))

    def observe(self, dense: bool = False) -> Any:
        self.show_item = self.pan != 0.0
        return dataclasses.replace(super().observe(dense), viewpoint=np.array([0.0, 0.0, 1.2]))


def test_a_held_object_out_of_view_is_looked_at_for_the_alignment() -> None:
    robot = _HeadCarrier(pos=np.array([0.4, -0.1, 0.7]))
    ok, trace = _place(robot, ONE)
    assert ok
    (look,) = trace.of_type("look")
    assert look["reason"] == "held object"
    assert look["pans"][0] == pytest.approx(np.arctan2(-0.1, 0.4))  # towards the tool
    assert look["tilt"] == pytest.approx(np.arctan2(0.7 - 1.2, np.hypot(0.4, 0.1)))  # down to it
    assert robot.looks[-1] == (0.0, None) and robot.pan == 0.0  # back to the default view
    (ev,) = trace.of_type("place_align")
    np.testing.assert_allclose(ev["dxy"], [0.6 + 0.03 - 0.4 - 0.03, 0.0 - 0.02 + 0.1], atol=1e-6)
    off = dataclasses.replace(ONE, place_align_look=False)
    _, trace = _place(_HeadCarrier(pos=np.array([0.4, -0.1, 0.7])), off)
    assert not trace.of_type("look") and trace.of_type("place_align")[0]["skipped"] == "not seen"


def test_no_alignment_without_the_item_in_view_or_for_a_correction_out_of_range() -> None:
    _, trace = _place(_Carrier(pos=np.array([0.4, -0.1, 0.7]), show_item=False), ONE)
    (ev,) = trace.of_type("place_align")
    assert ev["skipped"] == "not seen" and ev["points"][0] == 0
    _, trace = _place(_Carrier(pos=np.array([0.6, -0.05, 0.7])), ONE)
    assert trace.of_type("place_align")[0]["skipped"] == "size"  # 4 cm: within the search's own noise
    _, trace = _place(_Carrier(pos=np.array([0.0, -0.1, 0.7])), ONE)
    assert trace.of_type("place_align")[0]["skipped"] == "size"  # 64 cm: a misdetection, not a misplacement
    with pytest.raises(ValueError, match="place_align_step"):
        ExplorationConfig(place_align_step=0.0)
    with pytest.raises(ValueError, match="place_align_tolerance"):
        ExplorationConfig(place_align_tolerance=0.0)
    with pytest.raises(ValueError, match="place_align_budget"):
        ExplorationConfig(place_align_budget=-1)


def test_the_aligned_attempt_can_be_given_a_smaller_budget() -> None:
    for budget, want in ((0, 50), (5, 5)):
        robot = _Carrier(pos=np.array([0.4, -0.1, 0.7]))
        robot.gripper_closed = True
        trace = Trace()
        cfg = dataclasses.replace(ONE, place_align_budget=budget)
        never = PredicateSuccess({"place": lambda: False})  # each attempt explores until its budget is spent
        ex = Explorer(robot, ToyRisk(robot), never, cfg, trace=trace, seed=3)
        ex.run([_place_segment()])
        fallback = next(e["t"] for e in trace.of_type("place_align") if e.get("fallback"))
        explored = [e for e in trace.of_type("execute") if e["t"] < fallback and not e["inverse"]]
        assert len(explored) <= want and (budget == 0 or len(explored) == want)


def test_a_failed_aligned_place_falls_back_to_the_same_samples_unaligned() -> None:
    class Sideways(ToyRisk):  # the tool may not go 1 cm sideways: the alignment cannot be executed
        def risks(self, obs: Any, actions: np.ndarray) -> np.ndarray:
            out = super().risks(obs, actions)
            out[np.abs(self.robot.pos[1] + actions[:, 1] + 0.1) > 0.01, 0] = 0.9
            return out

    runs = []
    for align in (True, False):
        robot = _Carrier(pos=np.array([0.4, -0.1, 0.7]))
        _, trace = _place(robot, dataclasses.replace(ONE, place_align=align), Sideways(robot))
        runs.append((trace, robot.pos.copy()))
    (aligned, pos_a), (plain, pos_p) = runs
    events = aligned.of_type("place_align")
    assert [e.get("fallback") for e in events] == [None, True]
    after = [e for e in aligned.of_type("candidates") if e["t"] > events[1]["t"]]
    # the unaligned samples are the ones drawn without the alignment
    assert after[0]["candidates"] == plain.of_type("candidates")[0]["candidates"]
    np.testing.assert_allclose(pos_a, pos_p)  # and both end undone back where they began


def test_a_dead_end_reached_again_by_another_branch_is_not_searched_again() -> None:
    """Depth 2 is reached at the tool's start position by two branches (+0.1 then -0.1, and +0.05 then
    -0.05); below it the step sideways is safe and everything after it runs into a wall. With the memory
    the second arrival backs off at once: the step sideways and its undo are saved."""
    seqs = np.zeros((2, 4, 10))
    seqs[:, 0, 0] = (0.1, 0.05)
    seqs[:, 1, 0] = (-0.1, -0.05)
    seqs[:, 2, 1] = 0.1
    seqs[:, 3, 0] = 0.3  # into the wall from wherever depth 3 is

    def run(remember: bool) -> tuple[int, Trace]:
        robot = ToyRobot(walls=[(np.array([0.2, 0.05, -1.0]), np.array([0.4, 0.15, 1.0]))])
        goal = PredicateSuccess({"reach": lambda: robot.pos[0] >= 1.0})  # never
        seg = SegmentGoal("reach", "manipulation", sampler=lambda rng, m: seqs.copy())  # per attempt
        trace = Trace()
        cfg = ExplorationConfig(remember_dead_ends=remember)
        res = Explorer(robot, ToyRisk(robot), goal, cfg, trace=trace).run([seg])
        assert not res.success and robot.collisions == 0
        np.testing.assert_allclose(robot.pos, 0.0, atol=1e-12)  # all undone
        return res.actions_executed, trace

    without, _ = run(False)
    with_memory, trace = run(True)
    skipped = [e["reason"] for e in trace.of_type("backtrack")].count("known dead end")
    attempts = len(trace.of_type("segment"))
    assert skipped == attempts >= 1  # once per attempt: each attempt's samples are its own
    assert without - with_memory == 2 * skipped


def _dead_end_skips(trace: Trace) -> int:
    return [e["reason"] for e in trace.of_type("backtrack")].count("known dead end")


def test_the_dead_end_tolerance_decides_whether_a_state_a_few_cm_off_is_searched_again() -> None:
    """The second sample steps 2.5 cm sideways first, and from there the straight path passes beside the
    wall the first one hits. Within a 3 cm tolerance (the default) its depth 1 counts as the first one's
    dead end and the search gives up on it (the trade-off the docs measure); with 1 cm it is searched
    and the goal found. Without the memory it is found too."""
    seqs = np.zeros((2, 3, 10))
    seqs[:, :, 0] = 0.1
    seqs[1, 0, 1] = 0.025
    for remember, tol, found in ((False, 0.03, True), (True, 0.01, True), (True, 0.03, False)):
        robot = ToyRobot(walls=[(np.array([0.25, -0.05, -1.0]), np.array([0.35, 0.01, 1.0]))])
        goal = PredicateSuccess({"reach": lambda robot=robot: robot.pos[0] >= 0.29})
        seg = SegmentGoal("reach", "manipulation", sampler=lambda rng, m: seqs.copy())
        trace = Trace()
        cfg = ExplorationConfig(remember_dead_ends=remember, dead_end_tolerance=tol)
        res = Explorer(robot, ToyRisk(robot), goal, cfg, trace=trace).run([seg])
        assert res.success is found and robot.collisions == 0
        assert (_dead_end_skips(trace) > 0) is not found
    with pytest.raises(ValueError, match="dead_end_tolerance"):
        ExplorationConfig(dead_end_tolerance=-0.01)


def test_the_memory_holds_for_one_search_even_with_one_sample_array_for_everything() -> None:
    """A sampler that hands back the same array every time (the contract allows it): a segment's second
    attempt and a second segment search afresh, each from depth 0, instead of failing at once."""
    seqs = np.zeros((1, 2, 10))
    seqs[0, 0, 0], seqs[0, 1, 0] = 0.1, -0.1  # out and back: ends where it began
    robot = ToyRobot()
    calls = {"b": 0}

    def b_holds() -> bool:  # segment b's goal holds at its second attempt's end
        calls["b"] += 1
        return calls["b"] >= 2

    goal = PredicateSuccess({"a": lambda: float(robot.pos[0]) >= 1.0, "b": b_holds})
    trace = Trace()
    ex = Explorer(robot, ToyRisk(robot), goal, ExplorationConfig(), trace=trace)
    res = ex.run(
        [
            SegmentGoal("b", "manipulation", sampler=lambda rng, m: seqs),
            SegmentGoal("a", "manipulation", sampler=lambda rng, m: seqs),
        ]
    )
    assert _dead_end_skips(trace) == 0
    roots = [e for e in trace.of_type("candidates") if e["depth"] == 0]
    assert len(roots) >= 3  # b twice (it fails once), then a: each search started at its root
    assert res.segments[0].success


@dataclasses.dataclass
class _ShortArm(ToyRobot):
    """A tool (``pos``, base frame) on an arm whose one joint follows the tool's x and ends at 0.1, on a
    base (x, y, yaw) with odometry that steps straight (no turn in these tests): a drawer pushed to
    world x 0.25 needs the base to come closer."""

    base: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))

    def observe(self, dense: bool = False) -> Any:
        return dataclasses.replace(super().observe(dense), base_pose=self.base.copy())

    def act(self, action: Action) -> ActionOutcome:
        self.base = se2_compose(self.base, se2_exp(np.asarray(action.base_twist)))
        return super().act(action)

    def plan_motion(self, action: Action) -> MotionPlan:
        x = np.array([[self.pos[0]], [self.pos[0] + action.ee_translation[0]]])
        return MotionPlan(x, np.array([[-1.0, 0.1]]), ("reach",), 0.0)

    def joint_state(self) -> JointState:
        return JointState(("reach",), self.pos[:1].copy(), np.zeros(1), limits=np.array([[-1.0, 0.1]]))

    @property
    def world_x(self) -> float:
        return float(self.base[0] + self.pos[0])


def _push(assist: bool, handle: bool = True, closed: bool = True) -> tuple[_ShortArm, bool, Trace]:
    robot = _ShortArm(gripper_closed=closed)  # closed on the drawer's handle
    goal = PredicateSuccess({"push": lambda: robot.world_x >= 0.24})
    push = SegmentGoal("push", "manipulation", actions=tuple(Action.ee([0.05, 0.0, 0.0]) for _ in range(5)))
    cfg = ExplorationConfig(base_assist=assist, max_segment_attempts=1)
    trace = Trace()
    ex = Explorer(robot, ToyRisk(robot), goal, cfg, trace=trace, seed=0)
    ex._handle_held = handle  # as if the grasp before took the drawer's handle (``_hold_mode``)
    ok = ex.run([push]).success
    return robot, ok, trace


def test_a_hand_motion_the_arm_cannot_make_is_made_by_the_base() -> None:
    robot, ok, trace = _push(assist=True)
    assert ok and robot.world_x >= 0.24
    assert robot.pos[0] < 0.1 - 0.03 + 1e-9  # the arm never entered its limit zone (0.02 + 0.01)
    executed = [e["action"] for e in trace.of_type("execute") if not e["inverse"]]
    twins = [a for a in executed if a[6] != 0.0]
    marked = [c for e in trace.of_type("candidates") for c in e["candidates"] if c.get("base_assist")]
    assert marked and all(c["action"][6] != 0.0 and "kinematic" not in c for c in marked)
    assert twins and all(a[0] == 0.0 and a[1] == 0.0 and a[8] == 0.0 for a in twins)  # a straight step
    # the steps the arm can make stay arm steps
    arm_only = [a for a in executed if a[6] == 0.0]
    assert arm_only and all(a[6:9] == [0.0, 0.0, 0.0] for a in arm_only)
    # off; no handle grasped (a place); the handle let go of (the hand open)
    for assist, handle, closed in ((False, True, True), (True, False, True), (True, True, False)):
        off, ok_off, _ = _push(assist=assist, handle=handle, closed=closed)
        assert not ok_off and off.world_x < 0.1
    for bad in (-0.01, float("nan")):
        with pytest.raises(ValueError, match="base_assist_min"):
            ExplorationConfig(base_assist_min=bad)


class _FingersAtTheTable(_NextToTable):
    """A hand over a table's edge while the base stands at it (x > -0.02): any sideways drive there
    drags the fingers along the edge, which the wrist feels (F/T bin 5) until the base is back."""

    def observe(self, dense: bool = False) -> Any:
        touching = self.base[0] > -0.02 and abs(self.base[1]) > 1e-9
        return dataclasses.replace(super().observe(dense), ft_bin=5 if touching else 0)


def test_a_drive_that_drags_the_hand_is_not_resampled_from_the_same_place() -> None:
    for stop, dragged in ((True, 1), (False, 3)):
        robot = _FingersAtTheTable()
        goal = PredicateSuccess({"go": lambda robot=robot: robot.base[1] >= 0.15})
        seg = SegmentGoal("go", "navigation", actions=(Action.base(0.0, 0.1), Action.base(0.0, 0.1)))
        trace = Trace()
        cfg = ExplorationConfig(drive_contact_stop=stop)
        assert Explorer(robot, ToyRisk(robot), goal, cfg, trace=trace, seed=1).run([seg]).success
        reasons = [e["reason"] for e in trace.of_type("backtrack")]
        assert sum(r.startswith("sensed failure: wrist wrench") for r in reasons) == dragged
        assert ("hand contact while driving" in reasons) is stop
        assert robot.base[0] < -0.02  # the retry from the step back got there, clear of the edge


@dataclasses.dataclass
class _WristAtItsEnd(ToyRobot):
    """The tool's approach (z) along the base's +x, and a wrist joint (range [-1, 1] rad) that turning
    the tool about its own y axis (the base's y here) moves rad for rad; letting go of the handle leaves
    it 5 mm from its upper end (the door pulled it there). It can plan its motions."""

    wrist: float = 0.5

    def ee_pose(self) -> np.ndarray:
        return np.r_[self.pos, np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0]

    def act(self, action: Action) -> ActionOutcome:
        if action.is_gripper and action.gripper_command > 0:
            self.wrist = 0.995
        self.wrist += float(action.vector[4])
        return super().act(action)

    def plan_motion(self, action: Action) -> MotionPlan:
        path = np.array([[self.wrist], [self.wrist + float(action.vector[4])]])
        return MotionPlan(path, np.array([[-1.0, 1.0]]), ("wrist",), 0.0)

    def joint_state(self) -> JointState:
        return JointState(("wrist",), np.array([self.wrist]), np.zeros(1), limits=np.array([[-1.0, 1.0]]))


class _PostureRisk(ToyRisk):
    """The toy's risk, plus a joint-limit head that scores every arm motion 0.9 while the wrist is near
    its end (it sees the hand, not the joints)."""

    def risks(self, obs: Any, actions: np.ndarray) -> np.ndarray:
        out = super().risks(obs, actions)
        if self.robot.wrist > 0.9:  # type: ignore[attr-defined]
            out[np.any(np.asarray(actions)[:, :6] != 0.0, axis=1), 2] = 0.9
        return out


def _let_go_and_drive(
    config: ExplorationConfig, robot: _WristAtItsEnd | None = None, risk: type[_PostureRisk] = _PostureRisk
) -> tuple[_WristAtItsEnd, Trace]:
    """Let go of a handle (as if grasped before) and drive; ``robot`` defaults to a fresh wrist toy,
    scored by ``risk``."""
    robot = robot or _WristAtItsEnd()
    goal = PredicateSuccess({"open": lambda: True, "go": lambda: True})
    segs = [
        SegmentGoal("open", "manipulation", actions=(Action.ee([0, 0, 0.01]), Action.open_gripper())),
        SegmentGoal("go", "navigation", actions=(Action.base(0.1),)),
    ]
    trace = Trace()
    ex = Explorer(robot, risk(robot), goal, dataclasses.replace(config, sigma=0.0), trace=trace)
    ex._handle_held = True  # as if the grasp before took the handle (``_hold_mode``)
    assert ex.run(segs).success
    return robot, trace


def test_a_back_out_the_wrist_cannot_make_straight_is_made_with_the_tool_turned() -> None:
    robot, trace = _let_go_and_drive(ExplorationConfig())
    steps = trace.of_type("drive_hand")
    assert [(e["step"], e["executed"]) for e in steps] == [("back_out", False), ("back_out", True)]
    assert "kinematic" in steps[0] and "wrist" in steps[0]["kinematic"]  # resting in its limit zone
    # the first turn that moves the wrist away from its end: about the tool's y, -0.3 rad; the
    # joint-limit head's 0.9 is not read for it (the plan clears it)
    np.testing.assert_allclose(steps[1]["turn"], [0.0, -0.3, 0.0], atol=1e-9)
    assert steps[1]["risks"][2] == 0.0 and steps[1]["q_safe"] == 0.0
    np.testing.assert_allclose(robot.pos, [-0.12, 0.0, 0.01], atol=1e-9)  # backed out along +x's reverse
    assert robot.wrist == pytest.approx(0.695)
    # turned off: the refused back-out is all there is
    _, trace = _let_go_and_drive(ExplorationConfig(hand_step_turns=()))
    assert [(e["step"], e["executed"]) for e in trace.of_type("drive_hand")] == [("back_out", False)]
    # a step the safety model refuses (here: without the robot's plans, the head's 0.9) is not turned
    _, trace = _let_go_and_drive(ExplorationConfig(kinematic_check=False))
    steps = trace.of_type("drive_hand")
    assert [(e["step"], e["executed"]) for e in steps] == [("back_out", False)]
    assert "kinematic" not in steps[0] and "turned" not in steps[0]


def test_hand_step_turns_are_checked() -> None:
    for bad in ({"hand_step_turns": (0.7,)}, {"hand_step_turns": (0.0,)}, {"hand_step_tries": 0}):
        with pytest.raises(ValueError, match="hand_step_turns"):
            ExplorationConfig(**bad)  # type: ignore[arg-type]


def test_a_grasp_rise_refused_straight_is_made_with_the_tool_turned() -> None:
    """``_turned_rise``: the straight rise is vetoed (the wrist rests at its end); the first turned rise
    the plan clears runs and clears the refusal; under a ceiling none runs and the refusal stays."""
    rise = Action.ee([0.0, 0.0, 0.05])
    robot = _WristAtItsEnd(wrist=0.995)
    ex = Explorer(robot, _PostureRisk(robot), None, ExplorationConfig())  # type: ignore[arg-type]
    ev: dict[str, Any] = {"result": ""}
    assert not ex._checked(rise, "rise before the transit", ev) and "vetoed" in ev["result"]
    assert ex._turned_rise(rise, ev)
    assert ev["result"] == "" and np.allclose(ev["rise_turn"], [0.0, -0.3, 0.0])
    np.testing.assert_allclose(robot.pos, [0.0, 0.0, 0.05], atol=1e-9)
    assert len(ex.stack) == 1  # one undoable action

    class _Ceiling(_PostureRisk):
        def risks(self, obs: Any, actions: np.ndarray) -> np.ndarray:
            out = super().risks(obs, actions)
            out[np.asarray(actions)[:, 2] > 0, 0] = 0.9
            return out

    robot = _WristAtItsEnd(wrist=0.995)
    ex = Explorer(robot, _Ceiling(robot), None, ExplorationConfig())  # type: ignore[arg-type]
    ev = {"result": "rise before the transit vetoed by the kinematic check"}
    assert not ex._turned_rise(rise, ev)
    assert ev["result"].startswith("rise before the transit vetoed") and "rise_turn" not in ev
    assert not ex.stack and robot.pos[2] == 0.0


def test_a_turned_hand_step_sensed_failing_is_undone_and_the_next_is_scored_afresh() -> None:
    @dataclasses.dataclass
    class _Misplanned(_WristAtItsEnd):  # a 0.3 rad turn drives the wrist the other way (the plan errs)
        def act(self, action: Action) -> ActionOutcome:
            if abs(abs(float(action.vector[4])) - 0.3) < 1e-9:
                self.wrist -= 2 * float(action.vector[4])
            return super().act(action)

    robot, trace = _let_go_and_drive(ExplorationConfig(hand_step_turns=(0.3, 0.6)), _Misplanned())
    steps = [(e["step"], e["executed"], "sensed" in e) for e in trace.of_type("drive_hand")]
    assert steps == [("back_out", False, False), ("back_out", False, True), ("back_out", True, False)]
    turns = [e["turn"] for e in trace.of_type("drive_hand")[1:]]
    np.testing.assert_allclose(turns, [[0.0, -0.3, 0.0], [0.0, -0.6, 0.0]], atol=1e-9)
    assert robot.wrist == pytest.approx(0.395)  # the failed turn was undone before the next ran


def test_a_vetoed_hand_step_whose_turns_are_all_unsafe_is_noted_and_not_made() -> None:
    class _NoTurns(_PostureRisk):  # every turn of the tool predicted to hit something
        def risks(self, obs: Any, actions: np.ndarray) -> np.ndarray:
            out = super().risks(obs, actions)
            out[np.any(np.asarray(actions)[:, 3:6] != 0.0, axis=1), 0] = 0.9
            return out

    robot, trace = _let_go_and_drive(ExplorationConfig(), risk=_NoTurns)  # the drive goes on without it
    steps = trace.of_type("drive_hand")
    assert [(e["step"], e["executed"]) for e in steps] == [("back_out", False)]
    assert "kinematic" in steps[0] and steps[0]["turned"] == "none safe (lowest Q_safe 0.90)"
    np.testing.assert_allclose(robot.pos[:2], [0.0, 0.0], atol=1e-9)  # the hand never moved back


@dataclasses.dataclass
class _SlidingPackage(ToyRobot):
    """A toy whose package (seen as a few labelled points around ``package``, world frame; the base
    moves by its twists, no turn) lands 0.2 m to the left when mode 0 lets it go: what a release the
    backtrack cannot undo does to it."""

    base: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    package: np.ndarray = dataclasses.field(default_factory=lambda: np.array([2.0, 0.0, 0.0]))

    def observe(self, dense: bool = False) -> Any:
        pts = self.package - np.r_[self.base[:2], 0.0] + np.array([[0.0, 0, 0], [0.02, 0, 0], [0, 0.02, 0]])
        seg = np.full(3, 7, dtype=np.int32)
        return dataclasses.replace(super().observe(dense), raw_points=pts, raw_segmentation=seg)

    def act(self, action: Action) -> ActionOutcome:
        if action.is_gripper and action.gripper_command > 0 and self.held_mode == 0:
            self.package = self.package + np.array([0.0, 0.2, 0.0])
        self.base = self.base + np.asarray(action.base_twist)
        return super().act(action)


def _regrasp(config: ExplorationConfig) -> tuple[_SlidingPackage, bool, Trace]:
    robot = _SlidingPackage()
    res, trace = _grasp_then_lift(robot, config)
    return robot, res.success, trace


def test_a_target_moved_before_the_next_grasp_mode_is_followed_by_the_base() -> None:
    robot, ok, trace = _regrasp(ExplorationConfig())
    assert ok and robot.held_mode == 1
    modes = trace.of_type("grasp_mode")
    assert "follow" not in modes[0] and "base_move" not in modes[0]
    np.testing.assert_allclose(modes[1]["follow"], [0.0, 0.2], atol=1e-9)
    np.testing.assert_allclose(modes[1]["base_move"], [0.0, 0.2, 0.0], atol=1e-9)
    np.testing.assert_allclose(robot.base, [0.0, 0.2, 0.0], atol=1e-9)
    # off, or a move under the threshold: the next mode is planned from where the robot stands
    for cfg in (
        ExplorationConfig(regrasp_follow=False),
        ExplorationConfig(regrasp_follow_min=0.25, regrasp_follow_max=0.3),
    ):
        robot, ok, trace = _regrasp(cfg)
        assert ok and "follow" not in trace.of_type("grasp_mode")[1]
        np.testing.assert_allclose(robot.base, 0.0, atol=1e-9)


def test_regrasp_follow_settings_are_checked() -> None:
    for bad in (
        {"regrasp_follow_min": 0.0},
        {"regrasp_follow_min": 0.5},
        {"regrasp_follow_max": 1.5},
    ):
        with pytest.raises(ValueError, match="regrasp_follow"):
            ExplorationConfig(**bad)  # type: ignore[arg-type]
