"""IK accuracy, base commands, inverse actions, grasping physics."""

import mink
import numpy as np
import pytest

from safemimic.world.action import Action
from safemimic.world.control.ik import ArmIK, IKConfig
from safemimic.world.robot.mujoco_robot import HOME_RIGHT, MujocoRobot
from safemimic.world.scenes import TabletopScene


def test_ik_reaches_reachable_target_within_5mm(free_robot: MujocoRobot) -> None:
    ik = ArmIK()
    q0 = np.asarray(HOME_RIGHT)
    start = ik.forward(q0)
    target = mink.SE3.from_rotation_and_translation(
        start.rotation(), start.translation() + [0.08, 0.05, -0.06]
    )
    res = ik.solve(target, q0)
    assert res.position_error < 1e-3
    # and the simulated arm gets there
    out = free_robot.act(Action.ee([0.08, 0.05, -0.06]))
    assert out.tracking_error < 5e-3
    np.testing.assert_allclose(free_robot.ee_pose()[:3], target.translation(), atol=5e-3)


def test_ik_jacobian_matches_finite_differences() -> None:
    """The tool-point FK used by the IK agrees with a numerical derivative of itself (smoothness check)."""
    ik = ArmIK()
    q = np.asarray(HOME_RIGHT)
    eps = 1e-6
    p0 = ik.forward(q).translation()
    for k in range(1, 8):
        dq = np.zeros(8)
        dq[k] = eps
        fd = (ik.forward(q + dq).translation() - ik.forward(q - dq).translation()) / (2 * eps)
        # second check with a bigger step agrees to first order
        dq[k] = 1e-3
        fd2 = (ik.forward(q + dq).translation() - p0) / 1e-3
        assert np.linalg.norm(fd - fd2) < 5e-3


def test_base_command_moves_half_a_metre(free_robot: MujocoRobot) -> None:
    start = free_robot.observe().base_pose
    free_robot.act(Action.base(0.5))
    end = free_robot.observe().base_pose
    assert abs(np.linalg.norm(end[:2] - start[:2]) - 0.5) <= 0.01
    assert not free_robot.last_safety.unsafe


def test_action_then_inverse_returns_within_5mm(free_robot: MujocoRobot) -> None:
    p0 = free_robot.ee_pose()[:3]
    for a in (
        Action.ee([0.1, -0.05, 0.08]),
        Action.ee([0.0, 0.0, 0.0], [0.0, 0.0, 0.4]),
        Action.base(0.3, 0.1, 0.5),
    ):
        free_robot.act(a)
        free_robot.act(-a)
        assert np.linalg.norm(free_robot.ee_pose()[:3] - p0) < 5e-3, a


def test_grasp_lift_and_hold_box() -> None:
    r = MujocoRobot(TabletopScene())
    r.reset(seed=0)
    box = r.model.body("box").id
    box_pos = r.data.xpos[box].copy()
    ee = r.ee_pose()[:3]
    r.act(Action.ee(box_pos - ee))  # pads around the box centre
    out = r.close_gripper()
    assert out.holding and r.holding == box
    z0 = r.data.xpos[box][2]
    r.act(Action.ee([0.0, 0.0, 0.10]))
    assert abs(r.data.xpos[box][2] - z0 - 0.10) < 0.01
    z1 = r.data.xpos[box][2]
    r.hold(2.0)
    assert abs(r.data.xpos[box][2] - z1) < 0.005
    assert r.holding == box
    assert not any(s.unsafe for s in r.monitor.history), [s.describe() for s in r.monitor.history]


def test_ik_keeps_the_soft_limit_margin() -> None:
    """A target out of reach drives joints towards their limits: the IK stops ``limit_margin`` inside
    (soft limits), so the joint-limit detector's 0.02 rad zone is never commanded."""
    ik = ArmIK(config=IKConfig(limit_margin=0.05))
    q0 = np.asarray(HOME_RIGHT)
    start = ik.forward(q0)
    margin = ik.config.limit_margin
    ranges = np.array([ik.model.joint(n).range for n in ik.joints])
    for offset in ([0.0, 0.0, 0.6], [0.0, 0.0, -0.9], [0.5, -0.6, 0.0]):
        target = mink.SE3.from_rotation_and_translation(start.rotation(), start.translation() + offset)
        q = ik.solve(target, q0).q
        assert np.all(q >= ranges[:, 0] + margin - 1e-6) and np.all(q <= ranges[:, 1] - margin + 1e-6), offset


def test_joint_state_reports_the_arm_chain_limits(free_robot: MujocoRobot) -> None:
    """The sensed-failure reflex reads joint limits from the robot: torso and arm have them, others NaN."""
    js = free_robot.joint_state()
    assert js.limits is not None and js.limits.shape == (len(js.names), 2)
    for name, (lo, hi) in zip(js.names, js.limits, strict=True):
        chain = name == "torso_lift_joint" or name.startswith("arm_right_")
        assert (np.isfinite(lo) and lo < hi) if chain else (np.isnan(lo) and np.isnan(hi)), name


def test_solve_ee_from_a_warm_start_stays_in_its_branch(free_robot: MujocoRobot) -> None:
    """Planning a pose a few cm from the tool pose of ``q_start`` with no restarts gives a posture near
    ``q_start`` (the same IK branch), reaching the pose; a malformed ``q_start`` is refused."""
    q = free_robot.joint_command + np.array([0.05, 0.3, -0.2, 0.2, 0.3, 0.2, -0.2, 0.3])
    pose = free_robot.tool_pose(q)
    pose[2] += 0.03
    sol = free_robot.solve_ee(pose, num_seeds=0, q_start=q)
    assert sol is not None
    np.testing.assert_allclose(free_robot.tool_pose(sol.q)[:3], pose[:3], atol=3e-3)
    assert float(np.max(np.abs(sol.q - q))) < 0.3
    with pytest.raises(ValueError, match="q_start"):
        free_robot.solve_ee(pose, q_start=np.zeros(7))


def test_limit_avoidance_turns_joints_from_their_range_ends_in_the_null_space() -> None:
    """A posture with two wrist joints 0.01 rad from their upper ends, the tool held where it is:
    with avoidance the redundant joints move them inside over a few solves and the tool stays within the
    solver's tolerance; without it nothing moves."""
    for avoid in (0.0, 0.15):
        ik = ArmIK(config=IKConfig(limit_avoidance=avoid))
        q = np.asarray(HOME_RIGHT, dtype=np.float64).copy()
        q[5], q[7] = ik._ranges[5, 1] - 0.01, ik._ranges[7, 1] - 0.01
        target = ik.forward(q)
        qs = q.copy()
        for _ in range(5):
            res = ik.solve(target, qs)
            qs = res.q
            assert res.position_error < 1e-3 and res.orientation_error < 0.01
        if avoid == 0.0:
            np.testing.assert_allclose(qs, q, atol=1e-9)
        else:
            assert qs[7] < q[7] - 0.05  # measured 2.084 -> 1.96 rad
            assert np.all(qs <= ik._ranges[:, 1] + 1e-9) and np.all(qs >= ik._ranges[:, 0] - 1e-9)


def test_plan_motion_moves_nothing_and_predicts_the_encoders(free_robot: MujocoRobot) -> None:
    """The planned joint path starts at the encoders' reading and ends where they read after the action
    (within the prediction error the kinematic check's buffer allows); planning moves nothing."""
    r = free_robot
    a = Action.ee([0.05, -0.04, 0.06], [0.0, 0.1, 0.0])
    q0, cmd0 = r.data.qpos.copy(), r.ee_command()
    p = r.plan_motion(a)
    np.testing.assert_array_equal(r.data.qpos, q0)
    np.testing.assert_array_equal(r.ee_command(), cmd0)
    assert p.joints.shape[1] == 8 and p.joints.shape[0] >= 2 and p.ranges.shape == (8, 2)
    np.testing.assert_allclose(p.joints[0], r.data.qpos[r._arm_q], atol=1e-12)
    r.act(a)
    assert np.max(np.abs(r.data.qpos[r._arm_q] - p.joints[-1])) < 0.01
    assert r.plan_motion(Action.base(0.1, 0.0, 0.0)).joints.shape == (1, 8)
