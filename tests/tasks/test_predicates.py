"""Predicates read the simulator state; the ink tracker erases only within its force band."""

import mujoco
import numpy as np

from safemimic.tasks import make_task
from safemimic.tasks.predicates import InRegion, JointAbove, JointOpened
from safemimic.tasks.scenes.whiteboard import InkConfig


def test_joint_predicates_follow_the_joint():
    task = make_task("fill_pot")
    robot = task.make_robot(0)
    m, d = robot.model, robot.data
    on = JointAbove("counter_faucet_joint", 0.45)
    half = JointOpened("counter_faucet_joint", 0.5)
    assert not on(m, d) and not half(m, d)
    d.qpos[m.joint("counter_faucet_joint").qposadr[0]] = 0.6
    assert on(m, d) and half(m, d)


def test_in_region_and_release():
    task = make_task("boxing")
    robot = task.make_robot(0)
    c = task.config
    box = InRegion(
        "package",
        (c.package_xy[0] - 0.05, c.package_xy[1] - 0.05, 0.0),
        (c.package_xy[0] + 0.05, c.package_xy[1] + 0.05, 1.0),
        released=True,
    )
    assert box.check(robot)


def test_ink_erased_only_in_the_force_band():
    task = make_task("erase_whiteboard")
    robot = task.make_robot(0)
    tr = task.ink_tracker(robot)
    m, d = robot.model, robot.data
    assert tr.fraction_erased == 0.0
    ink: InkConfig = task.config.ink
    # put the eraser against the board over the ink and press it with an external force
    e = m.body("eraser").id
    adr = m.jnt_qposadr[m.body_jntadr[e]]
    y, z = np.mean(ink.region_y), np.mean(ink.region_z)
    d.qpos[adr : adr + 7] = [task.config.board_face_x - task.config.eraser_half[0] - 0.001, y, z, 1, 0, 0, 0]
    d.qvel[m.jnt_dofadr[m.body_jntadr[e]] :][:6] = 0
    mujoco.mj_forward(m, d)
    for force, expect in ((200.0, False), (10.0, True)):
        for k in range(120):
            if k == 80:
                tr.reset()  # count only once the contact force has settled
            d.xfrc_applied[e] = [force, 0, 0.98, 0, 0, 0]  # push into the board, cancel gravity
            mujoco.mj_step(m, d)
            tr.step(d)
        assert (tr.fraction_erased > 0) is expect, (force, tr.last_force)
