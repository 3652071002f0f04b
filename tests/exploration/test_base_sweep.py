"""The geometric base sweep: its arc, its verdicts, the seen map's frames, and the explorer using it."""

from __future__ import annotations

import numpy as np
import pytest

from safemimic.exploration.base_sweep import (
    BaseSweepCheck,
    SeenMap,
    arc_centres,
    swept_hand_hits,
    swept_region,
)
from safemimic.exploration.config import ExplorationConfig
from safemimic.exploration.explorer import Explorer, SegmentGoal, _Step
from safemimic.exploration.success import PredicateSuccess
from safemimic.exploration.trace import Trace
from safemimic.world.action import Action
from safemimic.world.observation import Observation
from safemimic.world.robot.interface import ActionOutcome
from tests.exploration.toy import ToyRobot

SWEEP = BaseSweepCheck(radius=0.27, clearance=0.05, view_half_angle=np.deg2rad(30.0))


def integrated(twist: np.ndarray, n: int = 2000) -> np.ndarray:
    """(2,) end of the constant body twist by composing ``n`` small straight steps."""
    x = np.zeros(3)
    for _ in range(n):
        c, s = np.cos(x[2]), np.sin(x[2])
        dx, dy = twist[0] / n, twist[1] / n
        x += (c * dx - s * dy, s * dx + c * dy, twist[2] / n)
    return x[:2]


@pytest.mark.parametrize("twist", [(0.3, 0.0, 0.0), (0.2, 0.1, 0.8), (-0.1, 0.25, -1.2), (0.0, 0.0, 1.0)])
def test_the_arc_ends_where_small_steps_of_the_same_twist_do(twist: tuple[float, float, float]) -> None:
    t = np.array(twist)
    c = arc_centres(t, 16)
    assert c.shape == (17, 2)
    np.testing.assert_allclose(c[0], 0.0)
    np.testing.assert_allclose(c[-1], integrated(t), atol=1e-3)


def test_a_wall_ahead_is_clear_far_off_in_between_near_and_blocked_when_driven_into() -> None:
    wall = np.array([[1.0, y] for y in np.linspace(-1, 1, 41)])  # (41, 2) a wall 1 m ahead
    far = SWEEP.check(wall, Action.base(0.3))
    assert far.answerable and far.verdict == "clear"
    assert far.distance == pytest.approx(1.0 - 0.3 - 0.27)
    assert SWEEP.check(wall, Action.base(0.7)).verdict == ""  # 3 cm: under the clearance
    assert SWEEP.check(wall, Action.base(0.8)).verdict == "blocked"


def test_only_points_from_the_floor_to_the_top_count_as_columns() -> None:
    pts = np.array([[0.5, 0.0, 0.005], [0.5, 0.0, 0.8], [0.5, 0.0, 2.0]])
    np.testing.assert_allclose(SWEEP.columns(pts), [[0.5, 0.0]])  # the floor and the ceiling are not


def test_a_motion_out_of_view_is_not_answered_and_a_turn_on_the_spot_is() -> None:
    wall = np.array([[0.0, 0.6]])
    assert not SWEEP.check(wall, Action.base(0.0, 0.3)).answerable  # sideways: the camera looks ahead
    assert not SWEEP.check(wall, Action.base(-0.1)).answerable  # back
    assert not SWEEP.check(wall, Action.ee([0.05, 0.0, 0.0]).vector + Action.base(0.1).vector).answerable
    turn = SWEEP.check(wall, Action.base(0.0, 0.0, 1.0))
    assert turn.answerable and turn.verdict == "clear"  # a round footprint sweeps nothing new
    assert SWEEP.check(wall, Action.ee([0.05, 0.0, 0.0])).verdict == "clear"  # the base stands


def test_any_direction_is_answered_with_a_half_angle_of_pi() -> None:
    sweep = BaseSweepCheck(radius=0.27, clearance=0.05, view_half_angle=np.pi)
    wall = np.array([[0.0, 0.6]])
    assert sweep.check(wall, Action.base(0.0, 0.4)).verdict == "blocked"
    assert sweep.check(wall, Action.base(0.0, -0.3)).verdict == "clear"


def test_bad_parameters_say_what_to_fix() -> None:
    with pytest.raises(ValueError, match="radius > 0"):
        BaseSweepCheck(radius=0.0, clearance=0.05, view_half_angle=1.0)


def test_a_view_marks_its_wedge_and_a_sweep_region_covers_footprint_and_hand() -> None:
    m = SeenMap(voxel=0.04)
    m.mark_viewed(np.array([1.0, 0.0, np.pi / 2]), np.zeros(2))  # looking along world +y
    assert m.all_viewed(np.array([[1.0, 0.0], [1.9, 0.1]]), np.array([1.0, 0.0, np.pi / 2]))
    assert not m.all_viewed(np.array([[0.0, 1.0]]), np.array([1.0, 0.0, np.pi / 2]))  # beside it
    assert not m.all_viewed(np.array([[0.1, 0.0]]), np.array([1.0, 0.0, np.pi / 2]))  # nearer than 0.3 m
    region = swept_region(np.array([0.3, 0.0, 0.0]), 0.3, np.array([0.6, -0.2]))
    assert np.all(np.linalg.norm(region, axis=1) > 0.3)  # where the robot stands is known free
    assert region[:, 0].max() == pytest.approx(0.6 + 0.3 + 0.12, abs=0.05)  # the hand, carried 0.3 m
    assert region[:, 1].min() == pytest.approx(-0.32, abs=0.01)  # the hand's square reaches past it


def test_a_hand_carried_along_meets_a_post_and_leaving_a_contact_is_not_meeting() -> None:
    post = np.array([[0.9, 0.0, 0.6]])

    def hits(p: np.ndarray, pose: np.ndarray) -> bool:  # a 5 cm ball about the tool point
        return bool(np.any(np.linalg.norm(p - pose[:3], axis=1) < 0.05))

    ee = np.array([0.5, 0.0, 0.6, 1.0, 0.0, 0.0, 0.0])
    assert swept_hand_hits(post, ee, np.array([0.5, 0.0, 0.0]), hits)
    assert not swept_hand_hits(post, ee, np.array([0.3, 0.0, 0.0]), hits)
    at_post = np.array([[0.5, 0.0, 0.6]])
    assert swept_hand_hits(at_post, ee, np.array([-0.2, 0.0, 0.0]), hits)
    assert not swept_hand_hits(at_post, ee, np.array([-0.2, 0.0, 0.0]), hits, leaving=True)


def test_the_seen_map_gives_back_what_it_saw_in_the_frame_of_a_moved_base() -> None:
    m = SeenMap(voxel=0.01)
    pose_a = np.array([1.0, -0.5, 0.4])
    pts = np.array([[0.8, 0.1], [1.2, -0.3]])  # (2, 2) seen from pose_a, its base frame
    m.add(np.column_stack([pts, [0.5, 0.5]]), pose_a)
    m.add(np.column_stack([pts, [0.5, 0.5]]), pose_a)  # seen again: the same cells
    assert len(m) == 2
    pose_b = np.array([1.3, 0.2, -0.7])
    # the same points in pose_b's frame, by way of the world
    ca, sa = np.cos(pose_a[2]), np.sin(pose_a[2])
    world = pts @ np.array([[ca, sa], [-sa, ca]]) + pose_a[:2]
    cb, sb = np.cos(pose_b[2]), np.sin(pose_b[2])
    expect = (world - pose_b[:2]) @ np.array([[cb, -sb], [sb, cb]])
    got = m.points(pose_b)[:, :2]
    for p in expect:
        assert np.min(np.linalg.norm(got - p, axis=1)) < 0.01
    assert SeenMap().points(pose_b).shape == (0, 3)


class _BaseToy(ToyRobot):
    """A toy whose base drives (odometry in ``base``) in front of a wall 1.2 m ahead of where it starts
    (seen as points at 0.5 m height), the camera above the base's centre looking ahead."""

    def __init__(self) -> None:
        super().__init__()
        self.base = np.zeros(3)
        self.wall = np.array([[1.2, y, 0.5] for y in np.linspace(-1.0, 1.0, 21)])  # (21, 3) world

    def observe(self, dense: bool = False) -> Observation:
        c, s = np.cos(self.base[2]), np.sin(self.base[2])
        pts = ((self.wall[:, :2] - self.base[:2]) @ np.array([[c, -s], [s, c]])).astype(np.float32)
        pts = np.column_stack([pts, self.wall[:, 2]]).astype(np.float32)
        ee = np.r_[self.pos, 1.0, 0.0, 0.0, 0.0]
        return Observation(
            pts,
            len(pts),
            ee,
            0.09,
            np.zeros(6),
            0,
            self.joints.copy(),
            self.base.copy(),
            0.0,
            viewpoint=np.array([0.0, 0.0, 1.2]),
        )

    def act(self, action: Action) -> ActionOutcome:
        if action.moves_base:
            dx, dy, dw = action.base_twist
            c, s = np.cos(self.base[2]), np.sin(self.base[2])
            self.base = self.base + (c * dx - s * dy, s * dx + c * dy, dw)
            return ActionOutcome(action, 0.5, 0.0, 0.0, False)
        return super().act(action)


class _WaryOfTheBase:
    """A learned base-collision head that scores every base motion 0.9."""

    def risks(self, obs: object, actions: np.ndarray) -> np.ndarray:
        out = np.zeros((len(actions), 6))
        out[:, 1] = 0.9
        return out


def _drive(step: tuple[float, float], sweep: bool) -> tuple[bool, _BaseToy, Trace]:
    robot = _BaseToy()
    seqs = np.zeros((1, 2, 10))
    seqs[0, :, 6:8] = step
    goal = PredicateSuccess({"drive": lambda: float(np.hypot(*robot.base[:2])) >= 0.39})
    seg = SegmentGoal("drive", "navigation", sampler=lambda rng, m: seqs)
    trace = Trace()
    cfg = ExplorationConfig(base_sweep=sweep, kinematic_check=False)
    ex = Explorer(robot, _WaryOfTheBase(), goal, cfg, trace=trace)
    _seen_from_behind(ex)
    return ex.run([seg]).success, robot, trace


def _seen_from_behind(ex: Explorer) -> None:
    """As if the robot had driven in from 1 m back looking ahead: the camera never sees beside itself."""
    if ex._sweep is None:  # base_sweep off: no map
        return
    for x in np.linspace(-1.0, 0.0, 6):
        ex._sweep[1].mark_viewed(np.array([x, 0.0, 0.0]), np.zeros(2))


def test_a_clear_drive_where_the_camera_looked_replaces_the_wary_head() -> None:
    assert _drive((0.2, 0.0), sweep=False)[0] is False  # every candidate 0.9: filtered
    ok, robot, trace = _drive((0.2, 0.0), sweep=True)
    assert ok and robot.base[0] == pytest.approx(0.4)
    risks = [c["risks"][1] for e in trace.of_type("candidates") for c in e["candidates"]]
    assert risks == [0.0, 0.0]


def test_a_drive_beside_the_base_where_no_view_looked_keeps_the_head() -> None:
    ok, robot, _ = _drive((0.0, 0.2), sweep=True)
    assert not ok and robot.base[1] == pytest.approx(0.0)


def test_a_drive_near_a_seen_wall_keeps_the_head_and_one_clear_of_it_does_not() -> None:
    robot = _BaseToy()
    cfg = ExplorationConfig(base_sweep=True)
    ex = Explorer(robot, _WaryOfTheBase(), PredicateSuccess({}), cfg, trace=Trace())
    _seen_from_behind(ex)
    actions = np.stack([Action.base(1.0).vector, Action.base(0.3).vector])
    risks, _ = ex._risks(robot.observe(), actions)
    assert risks[:, 1].tolist() == [0.9, 0.0]  # into the wall; 1.2 - 0.3 - 0.27 clear of it
    robot.gripper_closed = True  # a closed hand holds something: the head's
    ex.stack.append(_Step("action", action=Action.close_gripper()))
    assert ex._risks(robot.observe(), actions)[0][:, 1].tolist() == [0.9, 0.9]


def test_bad_sweep_settings_say_what_to_fix() -> None:
    with pytest.raises(ValueError, match="base_sweep_viewed"):
        ExplorationConfig(base_sweep_viewed=1.5)
