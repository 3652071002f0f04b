"""Point cloud shape, frame and range; force-torque compensation and bins."""

import numpy as np
import pytest

from safemimic.world.action import Action
from safemimic.world.robot.mujoco_robot import MujocoRobot, RobotConfig
from safemimic.world.scenes import TabletopScene
from safemimic.world.sensors.force_torque import NUM_BINS
from safemimic.world.sensors.point_cloud import PointCloudConfig, downsample


def test_point_cloud_shape_frame_and_range(tabletop_robot: MujocoRobot) -> None:
    obs = tabletop_robot.observe()
    assert obs.points.shape == (1024, 3) and obs.points.dtype == np.float32
    assert obs.points_valid == 1024
    # base frame: the table top (z = 0.72 m) lies 0.55..1.15 m ahead; nothing of the robot is seen
    assert obs.points[:, 0].min() > 0.3
    assert 0.70 < np.median(obs.points[:, 2]) < 0.85
    assert obs.points[:, 2].max() < 0.83  # box top at 0.82 m
    # within the Astra's 2 m range from the camera
    cam = tabletop_robot.data.cam_xpos[tabletop_robot.camera.cam_id]
    assert np.linalg.norm(obs.points - cam, axis=1).max() < 2.0 / np.cos(np.deg2rad(35))


def test_point_cloud_follows_the_base(tabletop_robot: MujocoRobot) -> None:
    before = tabletop_robot.observe().points
    tabletop_robot.act(Action.base(-0.2))
    after = tabletop_robot.observe().points
    # the table's near edge moves 0.2 m further away in the base frame
    assert after[:, 0].min() - before[:, 0].min() == pytest.approx(0.2, abs=0.02)


def test_depth_noise_is_seeded() -> None:
    cfg = RobotConfig(camera=PointCloudConfig(depth_noise_std=0.01))
    a = MujocoRobot(TabletopScene(), cfg).reset(seed=3).points
    b = MujocoRobot(TabletopScene(), cfg).reset(seed=3).points
    c = MujocoRobot(TabletopScene()).reset(seed=3).points
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 1e-4


def test_downsample_pads_and_empty() -> None:
    pts = np.random.default_rng(0).normal(size=(10, 3))
    pc = downsample(pts, 32)
    assert pc.points.shape == (32, 3) and pc.valid == 10
    assert set(map(tuple, pc.points.round(6))) <= set(map(tuple, pts.astype(np.float32).round(6)))
    empty = downsample(np.zeros((0, 3)), 16)
    assert empty.valid == 0 and empty.points.shape == (16, 3)


def test_force_torque_compensated_in_any_orientation(free_robot: MujocoRobot) -> None:
    for rot in ([0.0, 0.5, 0.0], [0.5, 0.0, 0.0]):
        free_robot.act(Action.ee([0.0, 0.0, 0.0], rot))
        free_robot.hold(0.2)
        obs = free_robot.observe()
        assert np.linalg.norm(obs.wrench[:3]) < 1.0
        assert np.linalg.norm(obs.wrench[3:]) < 0.1
        assert obs.ft_bin == 0


def test_force_torque_bins_are_monotone(free_robot: MujocoRobot) -> None:
    ft = free_robot.ft
    lim = ft.config.force_limit
    bins = [ft.bin(np.array([f, 0, 0, 0, 0, 0])) for f in np.linspace(0, 1.5 * lim, 40)]
    assert bins == sorted(bins) and bins[0] == 0 and bins[-1] == NUM_BINS - 1


def test_proprio_layout(free_robot: MujocoRobot) -> None:
    o = free_robot.observe()
    p = o.proprio()
    assert p.shape == (22,)
    np.testing.assert_allclose(p[:7], o.ee_pose, atol=1e-6)
    assert p[8:14].sum() == 1.0
    assert o.gripper_opening == pytest.approx(0.09, abs=2e-3)


def test_look_points_the_head_and_returns(tabletop_robot: MujocoRobot) -> None:
    """The head pans (a sensing motion) and ``look()`` restores the default view; bad angles are refused."""
    pan_q = tabletop_robot.model.joint("head_1_joint").qposadr[0]
    tabletop_robot.look(0.5)
    assert abs(tabletop_robot.data.qpos[pan_q] - 0.5) < 0.05
    tabletop_robot.look()
    assert abs(tabletop_robot.data.qpos[pan_q]) < 0.05
    with pytest.raises(ValueError, match="finite angles"):
        tabletop_robot.look(float("nan"))
