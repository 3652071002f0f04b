"""The data-collection simulator: the deployment robot plus snapshot/restore of the whole simulator.

Only data collection for the safety Q-functions (in randomized training scenes) may use this; the
explorer is given a :class:`MujocoRobot`, which cannot restore state, so it backtracks by moving.
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import numpy as np

from safemimic.world.failure_mode import FailureMode
from safemimic.world.robot.mujoco_robot import MujocoRobot


@dataclass(frozen=True)
class SimSnapshot:
    qpos: np.ndarray
    qvel: np.ndarray
    act: np.ndarray
    ctrl: np.ndarray
    time: float
    q_cmd: np.ndarray
    base_cmd: np.ndarray
    ee_cmd: np.ndarray  # (7,) wxyz + xyz of the commanded tool pose
    grasp_body: int
    grasp_articulated: bool
    # The wrist F/T sensor as the robot last read it (6,) and its moving-average filter: without them a
    # restored state reported the F/T bin of whichever branch ran last, and the next action started with
    # an unfiltered sensor (spikier labels than the deployment robot's, which never restores). The
    # solver's warm start (nv,): ``mj_forward`` does not reset it, so without it a branch started from
    # the last sibling's. Not kept: how long a held body has been out of pad contact (restarts at 0: a
    # few substeps' more grace).
    wrench: np.ndarray
    ft_filter: tuple[np.ndarray, np.ndarray, int]
    qacc_warmstart: np.ndarray
    # Whether the gripper was commanded open: the arm's admittance runs only while it is closed, and a
    # branch that opened the hand must not leave the restored (holding) state stiff.
    gripper_open: bool = True
    compliant: bool = False
    # The failure modes active at the last substep (the monitor's onsets are relative to them).
    active_failures: frozenset[FailureMode] = frozenset()
    # The admittance's joint bounds (8,) each, as ``set_compliance`` last set them (None: leave the
    # restoring simulator's own).
    comply_bounds: tuple[np.ndarray, np.ndarray] | None = None


def snapshot_of(robot: MujocoRobot) -> SimSnapshot:
    """The whole simulator state of ``robot`` (read only: nothing moves or changes). A deployment robot
    can be read this way but never restored; only a :class:`TrainingSim` restores a snapshot."""
    d = robot.data
    return SimSnapshot(
        qpos=d.qpos.copy(),
        qvel=d.qvel.copy(),
        act=d.act.copy(),
        ctrl=d.ctrl.copy(),
        time=float(d.time),
        q_cmd=robot._q_cmd.copy(),
        base_cmd=robot._base_cmd.copy(),
        ee_cmd=robot._ee_cmd.wxyz_xyz.copy(),
        grasp_body=robot.monitor.grasp.body,
        grasp_articulated=robot.monitor.grasp.articulated,
        wrench=robot.monitor.wrench.copy(),
        ft_filter=robot.monitor.ft.filter_state(),
        qacc_warmstart=d.qacc_warmstart.copy(),
        gripper_open=robot._gripper_open,
        compliant=robot._compliant,
        active_failures=robot.monitor.active_failures,
        comply_bounds=(robot._comply_lo.copy(), robot._comply_hi.copy()),
    )


class TrainingSim(MujocoRobot):
    def snapshot(self) -> SimSnapshot:
        return snapshot_of(self)

    def restore(self, snap: SimSnapshot) -> None:
        import mujoco

        d = self.data
        d.qpos[:], d.qvel[:], d.ctrl[:] = snap.qpos, snap.qvel, snap.ctrl
        if d.act.size:
            d.act[:] = snap.act
        d.time = snap.time
        self._q_cmd, self._base_cmd = snap.q_cmd.copy(), snap.base_cmd.copy()
        self._ee_cmd = mink.SE3(snap.ee_cmd.copy())
        self.monitor.on_gripper_opened()
        self.monitor.grasp.body, self.monitor.grasp.articulated = snap.grasp_body, snap.grasp_articulated
        self.monitor.ft.set_filter_state(snap.ft_filter)
        self.monitor.wrench = snap.wrench.copy()
        self.monitor.active_failures = snap.active_failures
        d.qacc_warmstart[:] = snap.qacc_warmstart
        self._gripper_open = snap.gripper_open
        self._compliant = snap.compliant
        if snap.comply_bounds is not None:
            self._comply_lo, self._comply_hi = (b.copy() for b in snap.comply_bounds)
        self._comp[:] = 0.0  # snapshots are taken between actions, where the yield is absorbed
        mujoco.mj_forward(self.model, d)
