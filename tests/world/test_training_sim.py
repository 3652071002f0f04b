"""Only the training simulator can snapshot/restore; the deployment robot cannot."""

import numpy as np

from safemimic.world.action import Action
from safemimic.world.robot.interface import Robot
from safemimic.world.robot.mujoco_robot import MujocoRobot
from safemimic.world.robot.training_sim import TrainingSim
from safemimic.world.scenes import TabletopScene


def test_deployment_robot_has_no_restore() -> None:
    r = MujocoRobot(None)
    assert isinstance(r, Robot)
    assert not hasattr(r, "restore") and not hasattr(r, "snapshot")


def test_snapshot_restore_roundtrip() -> None:
    sim = TrainingSim(TabletopScene())
    sim.reset(seed=0)
    snap = sim.snapshot()
    ee0 = sim.ee_pose().copy()
    sim.act(Action.ee([0.1, 0.0, 0.0]))
    sim.restore(snap)
    np.testing.assert_allclose(sim.ee_pose(), ee0, atol=1e-9)
    a = sim.act(Action.ee([0.05, 0, 0]))
    sim.restore(snap)
    b = sim.act(Action.ee([0.05, 0, 0]))
    assert a.tracking_error == b.tracking_error


def test_restore_brings_back_the_sensor_reading_and_filter() -> None:
    """A restored state reads the wrist F/T as it was (not as the branch run last left it), and an
    action from it gives the same wrench whatever ran in between (the collector's branches)."""
    sim = TrainingSim(TabletopScene())
    sim.reset(seed=0)
    sim.act(Action.ee([0.0, 0.0, -0.05]))
    snap = sim.snapshot()
    w0 = sim.observe().wrench.copy()
    sim.act(Action.ee([0.0, 0.0, 0.1], [0.3, 0.0, 0.0]))  # a fast rotating lift: another reading
    assert not np.allclose(sim.observe().wrench, w0)
    sim.restore(snap)
    np.testing.assert_array_equal(sim.observe().wrench, w0)
    a = Action.ee([0.02, 0.0, 0.0])
    sim.act(a)
    first = sim.observe().wrench.copy()
    sim.restore(snap)
    sim.act(Action.ee([0.0, 0.05, 0.0]))
    sim.restore(snap)
    sim.act(a)
    np.testing.assert_allclose(sim.observe().wrench, first, atol=1e-9)


def test_restore_brings_back_which_failures_were_active() -> None:
    """A failure onset is relative to the modes active before the action: a restored clear state gives
    the same onsets whatever branch (one ending in the table) ran last."""
    from safemimic.world.failure_mode import FailureMode

    sim = TrainingSim(TabletopScene())
    sim.reset(seed=0)
    sim.act(Action.ee([0.1, 0.1, 0.0]))  # over the table, clear of it
    snap = sim.snapshot()
    assert snap.active_failures == frozenset()
    sim.act(Action.ee([0.0, 0.0, -0.1]))  # a branch into the table top
    assert FailureMode.ARM_COLLISION in sim.monitor.active_failures
    sim.restore(snap)
    assert sim.monitor.active_failures == frozenset()
    sim.act(Action.ee([0.0, 0.0, -0.1]))
    assert FailureMode.ARM_COLLISION in sim.last_safety.onsets  # began here, as from the snapshot


def test_restore_brings_back_the_admittance_bounds() -> None:
    """The admittance's joint bounds travel with the snapshot (the oracle's shadow takes the deployment
    robot's, which its own config may not have set)."""
    sim = TrainingSim(TabletopScene())
    sim.reset(seed=0)
    sim.set_compliance(True)
    snap = sim.snapshot()
    lo, hi = sim._comply_lo.copy(), sim._comply_hi.copy()
    sim._comply_lo[:] = 0.0
    sim._comply_hi[:] = 0.0
    sim.restore(snap)
    np.testing.assert_array_equal(sim._comply_lo, lo)
    np.testing.assert_array_equal(sim._comply_hi, hi)
