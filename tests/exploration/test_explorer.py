"""Explorer helpers: grasp-mode bookkeeping."""

from __future__ import annotations

import dataclasses

import numpy as np

from safemimic.exploration.explorer import _repeats
from safemimic.exploration.grasp_modes import GraspCandidate
from safemimic.world.observation import Observation


def test_a_grasp_is_not_tried_twice() -> None:
    """Re-detected modes are matched to the planned ones; a grasp already executed is never picked again."""
    side = GraspCandidate(pose=np.array([0.5, 0.0, 0.7, 0.5, 0.5, 0.5, 0.5]), score=1.0)
    down = GraspCandidate(pose=np.array([0.5, 0.0, 0.7, 0.0, 1.0, 0.0, 0.0]), score=1.0)
    near = GraspCandidate(pose=np.array([0.51, 0.0, 0.7, 0.5, 0.5, 0.5, 0.5]), score=0.5)
    assert not _repeats(side, [])
    assert _repeats(near, [side]) and not _repeats(down, [side])


def test_tie_order_axioms() -> None:
    from safemimic.exploration.explorer import tie_order

    rng = np.random.default_rng(0)
    q, near = rng.uniform(0, 1, 12), rng.uniform(0, 1, 12)
    for tie in (0.0, 0.1, 0.3):
        order = tie_order(q, near, tie)
        assert sorted(order.tolist()) == list(range(12))  # a permutation
        for k, i in enumerate(order):  # each pick is within ``tie`` of the lowest risk left
            assert q[i] <= q[order[k:]].min() + tie + 1e-12
    np.testing.assert_array_equal(tie_order(q, near, 0.0), np.argsort(q))  # no tie: a plain risk sort
    np.testing.assert_array_equal(tie_order(q, near, 1.0), np.argsort(near))  # all equal: nearest first


class _SweepRobot:
    """Joints move the hand along base x (tool x = q[0]); the cloud is a single point."""

    def __init__(self, point: tuple[float, float, float]) -> None:
        self.point = np.array([point], dtype=np.float32)
        self.joint_command = np.zeros(8)

    def tool_pose(self, q: np.ndarray) -> np.ndarray:
        return np.array([q[0], 0.0, 1.0, 1.0, 0.0, 0.0, 0.0])  # tool frame = base frame

    def observe(self, dense: bool = False) -> Observation:
        return Observation(
            points=self.point,
            points_valid=1,
            ee_pose=self.tool_pose(self.joint_command),
            gripper_opening=0.09,
            wrench=np.zeros(6),
            ft_bin=0,
            joint_positions=self.joint_command.copy(),
            base_pose=np.zeros(3),
            time=0.0,
            raw_points=self.point,
        )


def test_transit_sweep_is_checked_against_the_cloud() -> None:
    """A point on the hand's path blocks the transit; one it starts at (contact it leaves) or one off the
    path does not; one where the path ends does."""
    from safemimic.exploration.explorer import Explorer
    from safemimic.exploration.risk import ZeroRisk

    goal = np.r_[0.5, np.zeros(7)]

    def blocked(point: tuple[float, float, float]) -> bool:
        ex = Explorer(_SweepRobot(point), ZeroRisk(), None)  # type: ignore[arg-type]
        return ex._transit_blocked(goal)

    assert blocked((0.25, 0.05, 1.0))  # a finger sweeps through it half-way
    assert blocked((0.5, 0.0, 0.85))  # the palm ends on it
    assert not blocked((0.0, 0.0, 0.85))  # the palm starts on it and leaves it
    assert not blocked((0.25, 0.3, 1.0))  # off the path


def test_cartesian_transit_goes_in_checked_steps_and_stops_at_a_wall() -> None:
    """The straight-line transit reaches its goal in SQF-checked end-effector steps of at most
    ``cartesian_step``; a step the safety model flags stops it (nothing is executed past it)."""
    from safemimic.exploration.explorer import Explorer
    from tests.exploration.toy import ToyRisk, ToyRobot

    goal = np.array([0.3, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    robot = ToyRobot()
    ex = Explorer(robot, ToyRisk(robot), None)  # type: ignore[arg-type]
    ev: dict[str, object] = {}
    assert ex._cartesian_transit(goal, ev) and ev["transit"] == "cartesian"
    np.testing.assert_allclose(robot.pos, goal[:3], atol=1e-9)
    assert len(ex.stack) == 4  # ceil(0.3 / 0.08) steps, each undoable

    walled = ToyRobot(walls=[(np.array([0.15, -1.0, -1.0]), np.array([0.2, 1.0, 1.0]))])
    ex = Explorer(walled, ToyRisk(walled), None)  # type: ignore[arg-type]
    ev = {}
    assert not ex._cartesian_transit(goal, ev)
    assert "predicted unsafe" in str(ev["result"]) and walled.collisions == 0


class _BranchRobot(_SweepRobot):
    """IK with two branches: the grasp pose (tool z = 1) keeps its joint margin only in branch +1; a
    transit pose (back along the approach, z < 1) is solvable in either, except the first transit in
    branch +1 when ``first_transit_in_branch`` is False; the random restarts land in branch -1 (q[1]
    holds the branch)."""

    def __init__(self, grasp_reachable: bool = True, first_transit_in_branch: bool = True) -> None:
        super().__init__((9.0, 9.0, 9.0))  # nothing in the way
        self.grasp_reachable = grasp_reachable
        self.first_transit_in_branch = first_transit_in_branch

    def solve_ee(self, pose, num_seeds=24, seed=0, min_margin=0.0, posture_weight=0.01, q_start=None):  # type: ignore[no-untyped-def]
        from safemimic.world.control.ik import IKResult

        z = float(pose[2])
        branch = float(q_start[1]) if q_start is not None else -1.0
        if abs(z - 1.0) < 1e-9:
            if not self.grasp_reachable:
                return None
            branch = 1.0
        elif branch > 0 and not self.first_transit_in_branch and abs(z - (1.0 - 0.22)) < 1e-9:
            return None
        return IKResult(np.r_[z, branch, np.zeros(6)], 0.0, 0.0, 0)


def test_the_transit_posture_is_planned_in_the_grasp_postures_branch() -> None:
    """The grasp posture is solved first (with the margin) and every transit is tried in its IK branch
    before any is planned alone; a grasp pose with no posture keeping the margin falls back to the
    transit planned alone; ``plan_from_grasp_posture=False`` (the default) always plans it alone."""
    from safemimic.exploration import ExplorationConfig
    from safemimic.exploration.explorer import Explorer
    from safemimic.exploration.risk import ZeroRisk

    g = GraspCandidate(pose=np.array([0.5, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0]), score=1.0)  # approach +z
    cfg = ExplorationConfig(grasp_base_offsets=(), plan_from_grasp_posture=True)

    def plan(robot: _BranchRobot, config: ExplorationConfig = cfg) -> tuple[np.ndarray, tuple[float, float]]:
        sol, _, _, transit = Explorer(robot, ZeroRisk(), None, config)._reach_grasp(g)  # type: ignore[arg-type]
        assert sol is not None
        return np.asarray(sol.q), transit

    q, transit = plan(_BranchRobot())
    assert q[1] == 1.0 and transit == (cfg.transit_distance, 0.0)  # the first transit, in branch
    q, transit = plan(_BranchRobot(first_transit_in_branch=False))
    assert q[1] == 1.0 and transit == (cfg.transit_distance, cfg.transit_lift)  # the next one, in branch
    q, _ = plan(_BranchRobot(grasp_reachable=False))
    assert q[1] == -1.0  # planned alone
    q, _ = plan(_BranchRobot(), dataclasses.replace(cfg, plan_from_grasp_posture=False))
    assert q[1] == -1.0
