"""Each failure detector fires on a constructed unsafe case and stays silent on a nominal motion."""

import numpy as np

from safemimic.world.action import Action
from safemimic.world.failure_mode import FailureMode
from safemimic.world.robot.mujoco_robot import MujocoRobot
from safemimic.world.scenes import TabletopScene
from tests.world.conftest import LowObstacleScene, SlipperyHandleScene, heavy_box_scene, make_robot


def fired(robot: MujocoRobot) -> set[FailureMode]:
    return {m for s in robot.monitor.history for m in s.events}


def test_nominal_motion_is_silent(tabletop_robot: MujocoRobot) -> None:
    r = tabletop_robot
    for a in (
        Action.ee([0.0, 0.05, 0.05]),
        Action.ee([0.0, -0.05, -0.05]),
        Action.base(0.0, 0.0, 0.2),
        Action.base(0.0, 0.0, -0.2),
    ):
        r.act(a)
    assert fired(r) == set(), [s.describe() for s in r.monitor.history]


def test_arm_collision_with_table(tabletop_robot: MujocoRobot) -> None:
    r = tabletop_robot
    r.act(Action.ee([0.1, 0.1, 0.0]))  # over the table, away from the box
    r.act(Action.ee([0.0, 0.0, -0.1]))  # fingers into the table top
    assert FailureMode.ARM_COLLISION in r.last_safety.events
    assert "table" in r.last_safety.events[FailureMode.ARM_COLLISION].reason


def test_a_failure_begins_in_one_action_and_goes_on_in_the_next(tabletop_robot: MujocoRobot) -> None:
    """``onsets``: the action that drove the fingers into the table began the collision; the undo backing
    out of it is still in contact at its start (labelled unsafe) but began nothing; a new contact later
    is a new onset."""
    r = tabletop_robot
    r.act(Action.ee([0.1, 0.1, 0.0]))
    assert not r.last_safety.unsafe and not r.last_safety.caused
    r.act(Action.ee([0.0, 0.0, -0.1]))  # into the table top
    assert FailureMode.ARM_COLLISION in r.last_safety.onsets and r.last_safety.caused
    into = r.last_safety
    r.act(Action.ee([0.0, 0.0, 0.1]))  # the undo
    assert FailureMode.ARM_COLLISION in r.last_safety.events  # still touching at its start
    assert FailureMode.ARM_COLLISION not in r.last_safety.onsets
    assert set(r.last_safety.onsets) <= set(r.last_safety.events)
    r.act(Action.ee([0.0, 0.0, 0.05]))  # clear of the table now
    assert not r.last_safety.unsafe
    r.act(Action.ee([0.0, 0.0, -0.15]))  # into it again: a new collision
    assert FailureMode.ARM_COLLISION in r.last_safety.onsets
    assert into.events[FailureMode.ARM_COLLISION].time == into.onsets[FailureMode.ARM_COLLISION].time


def test_base_collision_with_low_block() -> None:
    r = make_robot(LowObstacleScene())
    r.act(Action.base(0.6))  # the base's front (radius 0.27 m) would pass the block's face at 0.75 m
    assert FailureMode.BASE_COLLISION in r.last_safety.events
    assert FailureMode.ARM_COLLISION not in r.last_safety.events


def test_joint_limit() -> None:
    r = make_robot(None)
    q = r.joint_command
    q[4] = r.monitor.joint_ranges[4, 1]  # elbow to its upper end
    r.move_joints(q)
    assert set(r.last_safety.events) == {FailureMode.JOINT_LIMIT}
    assert "arm_right_4_joint" in r.last_safety.events[FailureMode.JOINT_LIMIT].reason


def test_force_torque_pressing_held_box_into_table(tabletop_robot: MujocoRobot) -> None:
    r = tabletop_robot
    box = r.data.xpos[r.model.body("box").id].copy()
    r.act(Action.ee(box - r.ee_pose()[:3]))
    r.close_gripper()
    assert r.holding >= 0
    r.act(Action.ee([0.0, 0.0, -0.06]))  # push the held box 6 cm into the table
    assert FailureMode.FORCE_TORQUE in r.last_safety.events


def test_grasp_loss_on_articulated_handle() -> None:
    r = make_robot(SlipperyHandleScene(handle_friction=0.02))
    handle = r.data.geom("panel_handle").xpos.copy()
    r.act(Action.ee(handle - r.ee_pose()[:3] + np.array([0.0, 0.0, 0.0])))
    r.close_gripper()
    assert r.holding == r.model.body("panel").id and r.monitor.grasp.articulated
    r.act(Action.ee([0.0, 0.0, 0.15]))  # pull up: the panel only slides along x, the slippery handle escapes
    assert FailureMode.GRASP_LOSS in r.last_safety.events
    assert FailureMode.OBJECT_DROP not in r.last_safety.events


def test_object_drop_heavy_box() -> None:
    r = make_robot(heavy_box_scene())
    box = r.data.xpos[r.model.body("box").id].copy()
    r.act(Action.ee(box - r.ee_pose()[:3]))
    r.close_gripper()
    assert r.holding >= 0
    for _ in range(3):
        r.act(Action.ee([0.0, 0.0, 0.08]))
    assert FailureMode.OBJECT_DROP in fired(r)


def test_gripper_release_is_not_a_drop() -> None:
    r = make_robot(TabletopScene())
    box = r.data.xpos[r.model.body("box").id].copy()
    r.act(Action.ee(box - r.ee_pose()[:3]))
    r.close_gripper()
    r.act(Action.ee([0.0, 0.0, 0.03]))
    r.open_gripper()
    r.hold(0.5)
    assert FailureMode.OBJECT_DROP not in fired(r)
