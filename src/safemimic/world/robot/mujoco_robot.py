"""The simulated deployment robot: TIAGo++ in a MuJoCo scene behind the ``Robot`` interface.

Each action runs as a short controlled motion over many physics substeps (2 ms each): the arm follows
joint targets from IK at Cartesian waypoints with a minimum-jerk time scaling, the base follows the
constant-twist arc of its command, the fingers ramp to open/closed. The ``monitor`` (ground truth of the
failure modes) checks every substep; its record is for data labels and metrics, not for the explorer.
This class has no snapshot/restore on purpose: see ``TrainingSim`` for the data-collection simulator.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mink
import mujoco
import numpy as np

from safemimic.world.action import Action
from safemimic.world.control.ik import ArmIK, IKConfig, IKResult
from safemimic.world.failures.monitor import ActionSafety, Monitor, MonitorConfig
from safemimic.world.frames import base_rotation, world_to_base
from safemimic.world.model import WorldConfig, WorldModel, build_world
from safemimic.world.observation import Observation
from safemimic.world.robot.interface import ActionOutcome, JointState, MotionPlan
from safemimic.world.scenes.scene import Scene
from safemimic.world.sensors.force_torque import ForceTorqueConfig, WristForceTorque
from safemimic.world.sensors.point_cloud import DepthCamera, PointCloudConfig

# Postures (torso lift m, then arm joints 1..7 rad). HOME_RIGHT holds the tool 0.55 m ahead of the base at
# 0.85 m height, approach forward, found by IK from random seeds well inside the joint ranges.
HOME_RIGHT = (0.25, 0.6227, 1.0573, 1.5696, 2.0383, 0.8870, 0.9315, 1.0590)
# Left arm folded down beside and behind the torso: every left-arm geom stays behind x = 0 and within
# y = 0.28 m, so it never meets the furniture the right arm works at (found by a random search for the
# smallest forward extent without contacts).
TUCK_LEFT = (-1.0618, 0.8913, 3.7289, 1.2108, -0.7193, -0.8211, 0.6882)
HEAD_TILT = -0.8  # rad, looks down at the manipulation area (21-71 deg below the horizon)


@dataclass(frozen=True)
class ActionConfig:
    arm_duration: float = 0.4  # s of motion for an end-effector action (<= 0.15 m)
    settle: float = 0.1  # s held at the final target after every action
    waypoint_spacing: float = 0.03  # m between IK waypoints along the straight line
    waypoint_rotation: float = 0.15  # rad between IK waypoints
    base_speed: float = 0.5  # m/s for base motions (min duration 0.5 s)
    base_yaw_speed: float = 1.0  # rad/s
    gripper_duration: float = 0.4  # s


@dataclass(frozen=True)
class ComplianceConfig:
    """Wrist force-torque admittance while the gripper is closed on an articulated object's handle.

    A stiff position-controlled arm holding a drawer's handle turns every centimetre the commanded path
    leaves the drawer's axis into force (5 cm off: over the 50 N / 8 N m limits); a real arm opening doors
    runs an admittance controller on its wrist sensor and yields. Each substep the part of the sensed
    wrench beyond a dead band moves the arm's joint targets so the sensor point gives way along it
    (velocity = excess / damping, mapped to torso + arm joints by damped least squares). It runs while
    the gripper is closed (and while it opens) after ``MujocoRobot.set_compliance(True)`` (the skill
    holding a handle asks for it, as a real robot switches controllers per skill; a carried object's
    weight is not compensated, so it stays off for pick and place). Measured at store_in_drawer seed
    100's first four held states, 44 samples N(human step, 0.05): 36 broke the F/T limit stiff, 7 with
    it. Not in the paper (its robot's controller is not described); ``enabled=False`` keeps the arm stiff
    whatever is asked."""

    enabled: bool = True
    force_deadband: float = 10.0  # N
    torque_deadband: float = 1.5  # N m
    force_damping: float = 100.0  # N s/m: yields 0.2 m/s at 30 N (an action moves the hand <= 0.375 m/s)
    torque_damping: float = 8.0  # N m s/rad
    max_speed: float = 0.3  # m/s of yield at most
    max_turn: float = 1.0  # rad/s
    dls_damping: float = 0.05  # damped least-squares regularizer
    joint_margin: float = 0.05  # rad (m for the torso: a tenth) the yield keeps from a range end, unless
    # the command itself is nearer (the joint-limit detector's zone is 0.02 rad / 2 mm)


@dataclass(frozen=True)
class RobotConfig:
    world: WorldConfig = field(default_factory=WorldConfig)
    actions: ActionConfig = field(default_factory=ActionConfig)
    ik: IKConfig = field(default_factory=IKConfig)
    camera: PointCloudConfig = field(default_factory=PointCloudConfig)
    force_torque: ForceTorqueConfig = field(default_factory=ForceTorqueConfig)
    monitor: MonitorConfig = field(default_factory=MonitorConfig)
    compliance: ComplianceConfig = field(default_factory=ComplianceConfig)
    home: tuple[float, ...] = HOME_RIGHT


def _min_jerk(s: np.ndarray) -> np.ndarray:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def se2_exp(twist: np.ndarray) -> np.ndarray:
    """(dx, dy, dyaw) displacement in the start frame after following body twist ``twist`` (3,) for 1 s."""
    vx, vy, w = twist
    if abs(w) < 1e-9:
        return np.array([vx, vy, 0.0])
    s, c = np.sin(w), np.cos(w)
    return np.array([(s * vx - (1 - c) * vy) / w, ((1 - c) * vx + s * vy) / w, w])


class MujocoRobot:
    """TIAGo++ in a scene. ``reset`` before use; ``act`` executes one :class:`Action`."""

    def __init__(self, scene: Scene | None = None, config: RobotConfig | None = None, seed: int = 0) -> None:
        self.config = c = config or RobotConfig()
        if c.world.arm != "right":
            raise NotImplementedError(
                "MujocoRobot drives the right arm (HOME_RIGHT / TUCK_LEFT postures); a left-arm mode "
                "needs its own postures"
            )
        self.world: WorldModel = build_world(scene, c.world, seed=seed)
        self.model = self.world.model
        self.data = mujoco.MjData(self.model)
        arm = c.world.arm
        self.arm = arm
        self.ik = ArmIK(c.world, c.ik)
        self.camera = DepthCamera(self.model, c.camera)
        self.ft = WristForceTorque(self.model, arm, c.force_torque)
        self.monitor = Monitor(self.world, self.ft, c.monitor)
        m = self.model
        self._arm_act = np.array([m.actuator(n).id for n in self.world.arm_joints])
        self._arm_q = self.world.joint_qpos_ids(self.world.arm_joints)
        self._base_q = self.world.joint_qpos_ids(["base_x", "base_y", "base_yaw"])
        self._base_act = np.array([m.actuator(n).id for n in ("base_x", "base_y", "base_yaw")])
        fingers = [f"gripper_{arm}_left_finger_joint", f"gripper_{arm}_right_finger_joint"]
        self._finger_act = np.array([m.actuator(n).id for n in fingers])
        self._finger_q = self.world.joint_qpos_ids(fingers)
        self._finger_open = float(m.actuator_ctrlrange[self._finger_act[0], 1])
        self._finger_closed = float(m.actuator_ctrlrange[self._finger_act[0], 0])
        self._site = m.site(f"gripper_{arm}_grasping_frame").id
        self._ft_site = m.site(f"wrist_{arm}_ft_site").id
        self._arm_dof = np.array([m.joint(n).dofadr[0] for n in self.world.arm_joints])
        self._comp = np.zeros(len(self.world.arm_joints))  # (8,) joint-target offset the admittance added
        self._jac = np.zeros((6, m.nv))
        self._compliant = False  # set_compliance: the admittance runs while this and the gripper is closed
        self._comply_lo, self._comply_hi = self.monitor.joint_ranges.T.copy()  # (8,) each, set_compliance
        self._rng = np.random.default_rng(seed)
        self._q_cmd = np.asarray(c.home, dtype=np.float64)
        self._base_cmd = np.zeros(3)
        self._ee_cmd: mink.SE3 = self.ik.forward(self._q_cmd)
        self._gripper_open = True
        self.time_in_actions = 0.0

    # -- state ------------------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> Observation:
        """Robot at the scene's start pose in its home posture, gripper open, objects where built."""
        m, d = self.model, self.data
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        mujoco.mj_resetData(m, d)
        self._base_cmd = np.asarray(self.world.scene.robot_start, dtype=np.float64)
        d.qpos[self._base_q] = self._base_cmd
        d.ctrl[self._base_act] = self._base_cmd
        self._q_cmd = np.asarray(self.config.home, dtype=np.float64)
        d.qpos[self._arm_q] = self._q_cmd
        d.ctrl[self._arm_act] = self._q_cmd
        self._comp[:] = 0.0
        self._compliant = False
        other = "left" if self.arm == "right" else "right"
        for i, q in enumerate(TUCK_LEFT, start=1):
            j = f"arm_{other}_{i}_joint"
            d.qpos[m.joint(j).qposadr[0]] = q
            d.ctrl[m.actuator(j).id] = q
        d.qpos[m.joint("head_2_joint").qposadr[0]] = HEAD_TILT
        d.ctrl[m.actuator("head_2_joint").id] = HEAD_TILT
        for side in ("left", "right"):
            for f in ("left", "right"):
                j = f"gripper_{side}_{f}_finger_joint"
                d.qpos[m.joint(j).qposadr[0]] = self._finger_open
                d.ctrl[m.actuator(j).id] = self._finger_open
        self._ee_cmd = self.ik.forward(self._q_cmd)
        self._gripper_open = True
        mujoco.mj_forward(m, d)
        self.monitor.reset()
        self.monitor.enabled = False
        self._run(int(0.2 / m.opt.timestep))  # let contacts settle before anything counts
        self.monitor.enabled = True
        self.monitor.reset()
        self.time_in_actions = 0.0
        return self.observe()

    def observe(self, dense: bool = False) -> Observation:
        """Sense. ``dense``: also the camera's denser depth grid (``PointCloudConfig.dense_factor`` per
        axis) in ``raw_points`` (for grasp detection)."""
        m, d = self.model, self.data
        cloud = self.camera.capture(m, d, self.world.scene.workspace, self._rng, dense=dense)
        return Observation(
            points=cloud.points,
            points_valid=cloud.valid,
            ee_pose=self.ee_pose(),
            gripper_opening=float(d.qpos[self._finger_q].sum()),
            wrench=self.monitor.wrench.copy(),
            ft_bin=self.ft.bin(self.monitor.wrench),
            joint_positions=d.qpos[self._arm_q].copy(),
            base_pose=d.qpos[self._base_q].copy(),
            time=float(d.time),
            segmentation=cloud.bodies,
            raw_points=cloud.raw_points,
            raw_segmentation=cloud.raw_bodies,
            raw_geoms=cloud.raw_geoms,
            viewpoint=cloud.viewpoint,
        )

    def ee_pose(self) -> np.ndarray:
        """(7,) measured tool pose in the base frame: position, quaternion wxyz."""
        d = self.data
        base = d.qpos[self._base_q]
        p = world_to_base(d.site_xpos[self._site], base)
        r = base_rotation(float(base[2])).T @ d.site_xmat[self._site].reshape(3, 3)
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, r.reshape(-1))
        return np.concatenate([p, q])

    def ee_command(self) -> np.ndarray:
        """(7,) the commanded tool pose in the base frame (what the next arm action is relative to)."""
        return np.concatenate([self._ee_cmd.translation(), self._ee_cmd.rotation().wxyz])

    def joint_state(self) -> JointState:
        m, d = self.model, self.data
        names = tuple(m.joint(i).name for i in range(m.njnt) if m.jnt_type[i] != mujoco.mjtJoint.mjJNT_FREE)
        qa = np.array([m.joint(n).qposadr[0] for n in names])
        va = np.array([m.joint(n).dofadr[0] for n in names])
        limits = np.full((len(names), 2), np.nan)
        index = {n: i for i, n in enumerate(names)}
        limits[[index[n] for n in self.world.arm_joints]] = self.monitor.joint_ranges  # same order
        return JointState(
            names=names, positions=d.qpos[qa].copy(), velocities=d.qvel[va].copy(), limits=limits
        )

    @property
    def holding(self) -> int:
        """Body id held by the gripper per the grasp tracker, -1 if none."""
        return self.monitor.grasp.body

    @property
    def last_safety(self) -> ActionSafety:
        """Ground truth of the last action (for labels and metrics, not for the explorer)."""
        return self.monitor.history[-1] if self.monitor.history else ActionSafety()

    # -- actions ----------------------------------------------------------------------------------
    def open_gripper(self) -> ActionOutcome:
        return self.act(Action.open_gripper())

    def close_gripper(self) -> ActionOutcome:
        return self.act(Action.close_gripper())

    def act(self, action: Action) -> ActionOutcome:
        """Execute ``action`` (validated first; an invalid one raises and moves nothing)."""
        action.validate()
        self.monitor.begin()
        t0 = self.data.time
        ik_err = 0.0
        if action.is_gripper:
            yielded = self._do_gripper(action.gripper_command > 0)
            err = 0.0
        else:
            ik_err, yielded = self._do_motion(action)
            err = self._tracking_error(action)
        self.monitor.end()
        dur = float(self.data.time - t0)
        self.time_in_actions += dur
        return ActionOutcome(
            action=action,
            duration=dur,
            ik_error=ik_err,
            tracking_error=err,
            holding=self.monitor.grasp.body >= 0,
            yielded=yielded,
        )

    def solve_ee(
        self,
        pose: np.ndarray,
        num_seeds: int = 24,
        seed: int = 0,
        min_margin: float = 0.0,
        posture_weight: float = 0.01,
        q_start: np.ndarray | None = None,
    ) -> IKResult | None:
        """Joint targets (torso + arm) that put the tool at ``pose`` (7,) = position, quaternion wxyz in
        the base frame: warm start from ``q_start`` (8,) (default: the current command), then
        ``num_seeds`` random restarts; among converged solutions that keep ``min_margin`` (rad, m) from
        every range end, the one farthest from joint limits (capped at 0.3 rad) minus ``posture_weight``
        x the distance (rad) from the warm start: raise it to prefer short joint-space sweeps over wide
        joint margins. With ``num_seeds=0`` the solution stays in the warm start's IK branch.
        ``None`` if no restart converges (the pose is out of reach)."""
        pose = np.asarray(pose, dtype=np.float64)
        if pose.shape != (7,) or not np.all(np.isfinite(pose)):
            raise ValueError(f"pose must be 7 finite numbers (xyz + quaternion wxyz), got {pose!r}")
        if q_start is not None:
            q_start = np.asarray(q_start, dtype=np.float64)
            if q_start.shape != (8,) or not np.all(np.isfinite(q_start)):
                raise ValueError(
                    f"q_start must be 8 finite joint positions (torso + 7 arm joints), got {q_start!r}"
                )
        target = mink.SE3(np.concatenate([pose[3:] / np.linalg.norm(pose[3:]), pose[:3]]))
        rng = np.random.default_rng(seed)
        lo, hi = self.monitor.joint_ranges[:, 0], self.monitor.joint_ranges[:, 1]
        warm = self._q_cmd.copy() if q_start is None else q_start.copy()
        starts = [warm] + [rng.uniform(lo, hi) for _ in range(num_seeds)]
        best: tuple[float, IKResult] | None = None
        for q0 in starts:
            res = self.ik.solve(target, q0, avoid_limits=False)
            if res.position_error > 2e-3 or res.orientation_error > 0.02:
                continue
            gaps = np.minimum(res.q - lo, hi - res.q)
            if float(np.min(gaps)) < min_margin:
                continue
            margin = float(np.min(gaps[1:]))  # the score looks at the arm joints
            score = min(margin, 0.3) - posture_weight * float(np.linalg.norm(res.q - warm))
            if best is None or score > best[0]:
                best = (score, res)
        return None if best is None else best[1]

    def tool_pose(self, q: np.ndarray) -> np.ndarray:
        """(7,) tool pose (position, quaternion wxyz) in the base frame for torso + arm joints ``q`` (8,):
        forward kinematics, nothing moves."""
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (8,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be 8 finite joint positions (torso + 7 arm joints), got {q!r}")
        t = self.ik.forward(q)
        return np.concatenate([t.translation(), t.rotation().wxyz])

    def move_joints(self, q: np.ndarray, speed: float = 0.8) -> ActionOutcome:
        """Joint-space motion of torso + arm to ``q`` (8,) at up to ``speed`` rad/s (min 0.5 s).

        Used to reach a pre-grasp posture planned by :meth:`solve_ee`; its inverse is ``move_joints`` back
        to the posture it started from (``joint_command`` before the call)."""
        q = np.asarray(q, dtype=np.float64)
        lo, hi = self.monitor.joint_ranges[:, 0], self.monitor.joint_ranges[:, 1]
        if q.shape != (8,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be 8 finite joint positions (torso + 7 arm joints), got {q!r}")
        if np.any(q < lo - 1e-6) or np.any(q > hi + 1e-6):
            raise ValueError(f"q {np.round(q, 3).tolist()} is outside the joint ranges")
        m, d = self.model, self.data
        self.monitor.begin()
        t0 = d.time
        start = self._q_cmd.copy()
        dur = max(0.5, float(np.max(np.abs(q - start))) / speed)
        n = max(1, int(round(dur / m.opt.timestep)))
        for s in _min_jerk(np.arange(1, n + 1) / n):
            self._step(start + (q - start) * s)
        self._q_cmd = q.copy()
        self._ee_cmd = self.ik.forward(q)
        self._run(int(round(self.config.actions.settle / m.opt.timestep)))
        yielded = self._absorb_compliance()
        self.monitor.end()
        dur_s = float(d.time - t0)
        self.time_in_actions += dur_s
        err = float(np.linalg.norm(self.ee_pose()[:3] - self._ee_cmd.translation()))
        return ActionOutcome(
            action=Action(),
            duration=dur_s,
            ik_error=0.0,
            tracking_error=err,
            holding=self.holding >= 0,
            yielded=yielded,
        )

    @property
    def joint_command(self) -> np.ndarray:
        """(8,) commanded torso + arm joint positions."""
        return self._q_cmd.copy()

    def look(self, pan: float = 0.0, tilt: float | None = None, duration: float = 0.4) -> None:
        """Point the head camera: ``pan`` (rad, + = left) and ``tilt`` (rad, - = down; None: the default
        HEAD_TILT), in ``duration`` s.

        A sensing motion (the head carries only the camera): it changes what ``observe`` sees, not the
        arm, base or objects. ``look()`` returns to the default view the safety model was trained on."""
        values = (pan, duration) if tilt is None else (pan, tilt, duration)
        if not all(np.isfinite(v) for v in values) or duration < 0:
            raise ValueError(f"look needs finite angles and a non-negative duration, got {values}")
        m, d = self.model, self.data
        jp, jt = m.joint("head_1_joint"), m.joint("head_2_joint")
        pan = float(np.clip(pan, *m.jnt_range[jp.id]))
        tilt = float(np.clip(HEAD_TILT if tilt is None else tilt, *m.jnt_range[jt.id]))
        d.ctrl[m.actuator("head_1_joint").id] = pan
        d.ctrl[m.actuator("head_2_joint").id] = tilt
        self.monitor.begin()
        self._run(int(round(duration / m.opt.timestep)))
        self._absorb_compliance()
        self.monitor.end()
        self.time_in_actions += duration

    def set_compliance(self, on: bool) -> None:
        """Ask for the wrist admittance (:class:`ComplianceConfig`) whenever the gripper is closed from now
        on (True: holding a handle), or for the stiff arm (False). Takes effect at the next substep; the
        yield's joint margins are read from ``config.compliance`` here (``config`` may have been replaced
        since construction), not at every substep."""
        self._compliant = bool(on)
        ranges = self.monitor.joint_ranges  # (8, 2)
        margin = np.full(len(ranges), self.config.compliance.joint_margin)
        margin[0] *= 0.1  # the torso lift is a slide (m)
        self._comply_lo, self._comply_hi = ranges[:, 0] + margin, ranges[:, 1] - margin

    @property
    def compliant(self) -> bool:
        return self._compliant

    def hold(self, seconds: float) -> None:
        if not np.isfinite(seconds) or seconds < 0:
            raise ValueError(f"hold needs a finite, non-negative duration, got {seconds}")
        self.monitor.begin()
        self._run(int(round(seconds / self.model.opt.timestep)))
        self._absorb_compliance()
        self.monitor.end()

    def _tracking_error(self, action: Action) -> float:
        if action.moves_arm:
            return float(np.linalg.norm(self.ee_pose()[:3] - self._ee_cmd.translation()))
        if action.moves_base:
            return float(np.linalg.norm(self.data.qpos[self._base_q][:2] - self._base_cmd[:2]))
        return 0.0

    def _run(self, n: int) -> None:
        for _ in range(n):
            self._step(None)

    def _step(self, arm_target: np.ndarray | None) -> None:
        """One physics substep; ``arm_target`` (8,) the torso + arm joint targets (None: unchanged), with
        the admittance's offset added while the gripper is closed."""
        d = self.data
        comply = self._compliant and not self._gripper_open and self.config.compliance.enabled
        if arm_target is not None or comply or self._comp.any():
            nominal = arm_target if arm_target is not None else d.ctrl[self._arm_act] - self._comp
            if comply:
                self._comply(nominal)
            d.ctrl[self._arm_act] = nominal + self._comp
        mujoco.mj_step(self.model, d)
        self.monitor.step(d)

    def _comply(self, q_nom: np.ndarray) -> None:
        """Admittance: move ``_comp`` so the F/T sensor point yields to the sensed wrench's excess over the
        dead band (velocity excess / damping, one substep of it), by damped least squares on the torso +
        arm Jacobian of the sensor site (world frame)."""
        c = self.config.compliance
        m, d = self.model, self.data
        w = self.monitor.wrench  # (6,) filtered, in the sensor frame
        rot = d.site_xmat[self._ft_site].reshape(3, 3)
        f, t = rot @ w[:3], rot @ w[3:]
        fn, tn = float(np.linalg.norm(f)), float(np.linalg.norm(t))
        if fn <= c.force_deadband and tn <= c.torque_deadband:
            return
        v = np.zeros(6)
        if fn > c.force_deadband:
            v[:3] = -f / fn * min((fn - c.force_deadband) / c.force_damping, c.max_speed)
        if tn > c.torque_deadband:
            v[3:] = -t / tn * min((tn - c.torque_deadband) / c.torque_damping, c.max_turn)
        mujoco.mj_jacSite(m, d, self._jac[:3], self._jac[3:], self._ft_site)
        jac = self._jac[:, self._arm_dof]  # (6, 8)
        dq = jac.T @ np.linalg.solve(jac @ jac.T + c.dls_damping**2 * np.eye(6), v * m.opt.timestep)
        lo, hi = self._comply_lo, self._comply_hi
        self._comp = np.clip(q_nom + self._comp + dq, np.minimum(lo, q_nom), np.maximum(hi, q_nom)) - q_nom

    def _absorb_compliance(self) -> float:
        """End of an action: what the admittance yielded becomes the command (the arm stays where it gave
        way; the next action starts there). Returns how far that moved the commanded tool position (m)."""
        if not self._comp.any():
            return 0.0
        lo, hi = self.monitor.joint_ranges[:, 0], self.monitor.joint_ranges[:, 1]
        before = self._ee_cmd.translation()
        self._q_cmd = np.clip(self._q_cmd + self._comp, lo, hi)
        self._comp[:] = 0.0
        self.data.ctrl[self._arm_act] = self._q_cmd
        self._ee_cmd = self.ik.forward(self._q_cmd)
        return float(np.linalg.norm(self._ee_cmd.translation() - before))

    def _do_gripper(self, open_: bool) -> float:
        """Ramp the fingers open or closed; returns what the admittance yielded meanwhile (m)."""
        ac = self.config.actions
        m, d = self.model, self.data
        start = float(d.ctrl[self._finger_act[0]])
        goal = self._finger_open if open_ else self._finger_closed
        if open_:
            self.monitor.on_gripper_opened()
        n = max(1, int(round(ac.gripper_duration / m.opt.timestep)))
        s = _min_jerk(np.arange(1, n + 1) / n)
        for si in s:
            d.ctrl[self._finger_act] = start + (goal - start) * si
            self._step(None)
        self._run(int(round(ac.settle / m.opt.timestep)))
        yielded = self._absorb_compliance()
        self._gripper_open = open_
        if not open_:
            self.monitor.on_gripper_closed(d)
        return yielded

    def plan_motion(self, action: Action) -> MotionPlan:
        """The joint path the controller would command for ``action`` from here, nothing moves: the
        same IK waypoints as :meth:`act`, shifted by the present tracking offset (measured minus
        commanded joints: gravity sag, a held load), so they predict what the encoders will read. A base
        or gripper action moves no arm joint: one waypoint, the present posture."""
        action.validate()
        if action.moves_arm:
            qs, err, _ = self._plan_waypoints(action)
        else:
            qs, err = [self._q_cmd.copy()], 0.0
        offset = self.data.qpos[self._arm_q] - self._q_cmd  # (8,)
        return MotionPlan(
            joints=np.stack(qs) + offset,
            ranges=self.monitor.joint_ranges.copy(),
            names=tuple(self.world.arm_joints),
            ik_error=float(err),
        )

    def _plan_waypoints(self, action: Action) -> tuple[list[np.ndarray], float, mink.SE3]:
        """IK waypoints (each (8,)) from the present command along ``action``'s straight tool path, the
        final IK residual (m) and the commanded tool pose at the end; pure (nothing moves)."""
        ac = self.config.actions
        start = self._ee_cmd
        dp, dr = action.ee_translation, action.ee_rotation
        n = int(
            max(
                1,
                np.ceil(
                    max(np.linalg.norm(dp) / ac.waypoint_spacing, np.linalg.norm(dr) / ac.waypoint_rotation)
                ),
            )
        )
        qs = [self._q_cmd.copy()]
        q = self._q_cmd.copy()
        err = 0.0
        rot = start.rotation()
        for k in range(1, n + 1):
            f = k / n
            target = mink.SE3.from_rotation_and_translation(
                mink.SO3.exp(dr * f) @ rot, start.translation() + dp * f
            )
            res = self.ik.solve(target, q)
            q = res.q
            qs.append(q.copy())
            err = res.position_error
        end = mink.SE3.from_rotation_and_translation(mink.SO3.exp(dr) @ rot, start.translation() + dp)
        return qs, err, end

    def _arm_waypoints(self, action: Action) -> tuple[list[np.ndarray], float]:
        qs, err, self._ee_cmd = self._plan_waypoints(action)
        return qs, err

    def _do_motion(self, action: Action) -> tuple[float, float]:
        """Run an arm and/or base motion; returns (IK residual m, what the admittance yielded m)."""
        ac = self.config.actions
        m, d = self.model, self.data
        dt = m.opt.timestep
        ik_err = 0.0
        qs: list[np.ndarray] = [self._q_cmd]
        if action.moves_arm:
            qs, ik_err = self._arm_waypoints(action)
        dur = ac.arm_duration if action.moves_arm else 0.0
        base0 = self._base_cmd.copy()
        twist = action.base_twist.copy()
        if action.moves_base:
            dur = max(dur, 0.5, np.linalg.norm(twist[:2]) / ac.base_speed, abs(twist[2]) / ac.base_yaw_speed)
        n = max(1, int(round(dur / dt)))
        s_all = _min_jerk(np.arange(1, n + 1) / n)
        path = np.stack(qs)  # (W+1, 8)
        segs = len(qs) - 1
        c0, s0 = np.cos(base0[2]), np.sin(base0[2])
        for s in s_all:
            if segs > 0:
                u = s * segs
                k = min(int(u), segs - 1)
                arm_target: np.ndarray | None = path[k] + (u - k) * (path[k + 1] - path[k])
            else:
                arm_target = None
            if action.moves_base:
                dx, dy, dyaw = se2_exp(twist * s)
                d.ctrl[self._base_act] = base0 + np.array([c0 * dx - s0 * dy, s0 * dx + c0 * dy, dyaw])
            self._step(arm_target)
        self._q_cmd = path[-1].copy()
        if action.moves_base:
            dx, dy, dyaw = se2_exp(twist)
            self._base_cmd = base0 + np.array([c0 * dx - s0 * dy, s0 * dx + c0 * dy, dyaw])
            d.ctrl[self._base_act] = self._base_cmd
        self._run(int(round(ac.settle / dt)))
        return ik_err, self._absorb_compliance()
