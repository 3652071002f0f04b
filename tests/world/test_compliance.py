"""The wrist admittance (``ComplianceConfig``): it yields to a wrench a held handle's mechanism resists,
still follows the mechanism, and changes nothing while the gripper is open or compliance is off."""

from __future__ import annotations

import numpy as np

from safemimic.world.action import Action
from safemimic.world.robot.mujoco_robot import MujocoRobot
from safemimic.world.robot.training_sim import TrainingSim

from .conftest import SlipperyHandleScene, make_robot


def _holding_handle(compliant: bool) -> MujocoRobot:
    r = make_robot(SlipperyHandleScene(handle_friction=1.0))  # a panel sliding along x, a grippy handle
    r.set_compliance(compliant)
    r.act(Action.ee(r.data.geom("panel_handle").xpos - r.ee_pose()[:3]))
    r.close_gripper()
    assert r.holding == r.model.body("panel").id
    return r


def test_compliance_is_off_until_asked() -> None:
    r = make_robot(None)
    assert not r.compliant
    r.set_compliance(True)
    assert r.compliant
    r.reset(seed=0)
    assert not r.compliant


def test_a_held_handle_pushed_across_its_slide_yields() -> None:
    lateral = Action.ee([0.0, 0.05, 0.0])  # 5 cm across the panel's slide axis
    out = {}
    for on in (False, True):
        r = _holding_handle(on)
        y0 = r.ee_pose()[1]
        r.act(lateral)
        out[on] = (r.ft.ratio(r.monitor.wrench), r.ee_pose()[1] - y0)
    (stiff_ratio, stiff_dy), (soft_ratio, soft_dy) = out[False], out[True]
    assert soft_ratio < 0.5 * stiff_ratio  # measured 0.22 vs 0.75 of the F/T limit
    assert soft_dy < 0.5 * stiff_dy  # the hand gave way (1.1 vs 3.3 cm)


def test_a_compliant_hand_still_pulls_the_slide() -> None:
    r = _holding_handle(True)
    x0 = r.data.joint("panel_slide").qpos[0]
    r.act(Action.ee([-0.05, 0.0, 0.0]))  # along the slide
    assert r.data.joint("panel_slide").qpos[0] - x0 < -0.04
    assert r.holding == r.model.body("panel").id
    assert not r.last_safety.unsafe


def test_an_open_gripper_moves_the_same_with_or_without_compliance() -> None:
    poses = []
    for on in (False, True):
        r = make_robot(None)
        r.set_compliance(on)
        r.act(Action.ee([0.05, -0.03, 0.04], [0.0, 0.1, 0.0]))
        poses.append(r.ee_pose())
    np.testing.assert_allclose(poses[0], poses[1], atol=1e-9)


def test_the_yield_becomes_the_command_and_is_reported() -> None:
    r = _holding_handle(True)
    out = r.act(Action.ee([0.0, 0.05, 0.0]))
    assert out.yielded > 0.01  # the hand gave way by centimetres
    np.testing.assert_allclose(r.data.ctrl[r._arm_act], r.joint_command, atol=1e-12)
    np.testing.assert_allclose(r.tool_pose(r.joint_command)[:3], r._ee_cmd.translation(), atol=1e-9)
    assert out.tracking_error < 0.01  # measured against where the arm gave way
    stiff = _holding_handle(False).act(Action.ee([0.0, 0.05, 0.0]))
    assert stiff.yielded == 0.0


def test_snapshot_restore_keeps_the_held_compliant_state() -> None:
    """Holding the handle compliantly, snapshot; a branch that opens the hand and turns compliance off;
    restored, the hand is closed on the handle again and yields as before."""
    sim = TrainingSim(SlipperyHandleScene(handle_friction=1.0))
    sim.reset(seed=0)
    sim.set_compliance(True)
    sim.act(Action.ee(sim.data.geom("panel_handle").xpos - sim.ee_pose()[:3]))
    sim.close_gripper()
    snap = sim.snapshot()
    first = sim.act(Action.ee([0.0, 0.05, 0.0])).yielded
    sim.restore(snap)
    sim.open_gripper()
    sim.set_compliance(False)
    sim.restore(snap)
    assert sim.compliant and not sim._gripper_open
    again = sim.act(Action.ee([0.0, 0.05, 0.0])).yielded
    assert again > 0.01 and abs(again - first) < 0.005
