"""SafeMimic's safe and autonomous exploration: the paper's Algorithm 1.

For each segment in turn: a grasping segment executes the grasp mode closest to the human's (or the
policy memory's prediction), and keeps the others; a navigation or manipulation segment samples ``m``
action sequences around the human motion, tau_j ~ N(tau_human, sigma), and runs ``safe_explore``:
drop first actions with Q_safe > epsilon, sort the rest by Q_safe ascending, execute one, recurse on
the next step, and if that fails backtrack one step by executing the inverse action, then try the
next. After ``max_actions_per_mode`` actions without success, everything since the last grasping
segment is undone by executing inverses (the robot moves back; nothing restores a simulator state) and
the next grasp mode is tried. Success of a segment is checked with its semantic goal through a
``SuccessDetector``.

The explorer sees observations and risks only. Real failures are recorded by whoever passes
``observer`` (the evaluation's human monitor), which is called with each execution event.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from safemimic.exploration.base_sweep import BaseSweepCheck, SeenMap, swept_hand_hits, swept_region
from safemimic.exploration.config import ExplorationConfig
from safemimic.exploration.grasp_modes import (
    GraspCandidate,
    GraspModeSampler,
    GraspSamplerConfig,
    hand_hits,
    pose_distance_matrix,
    thicken,
    voxel_thin,
)
from safemimic.exploration.kinematic_check import KinematicCheck, limit_entry
from safemimic.exploration.risk import RiskModel, ZeroRisk
from safemimic.exploration.success import SuccessDetector, ready_name
from safemimic.exploration.trace import Trace
from safemimic.world.action import (
    ACTION_DIM,
    Action,
    clip_to_limits,
)
from safemimic.world.failure_mode import FailureMode
from safemimic.world.frames import quat_to_matrix
from safemimic.world.observation import Observation
from safemimic.world.robot.figures import load_figures
from safemimic.world.robot.interface import JointState, MotionPlan, Robot

NAVIGATION, GRASPING, MANIPULATION = "navigation", "grasping", "manipulation"
# The heads read for opening the gripper on a handle (``Explorer._q_safe``): all but these two.
_Scored = tuple[np.ndarray, float, str]  # one action's (per-mode risks (K,), Q_safe, kinematic veto or "")
_READ_LETTING_GO = [int(m) for m in FailureMode if m not in (FailureMode.GRASP_LOSS, FailureMode.OBJECT_DROP)]


@dataclass(frozen=True)
class SegmentGoal:
    """One segment as the explorer needs it.

    Attributes:
        name: the semantic goal checked by the success detector, e.g. ``place(item, box)``.
        kind: ``navigation`` | ``grasping`` | ``manipulation``.
        actions: the human motion translated to the robot (base twists / end-effector deltas / gripper
            commands); for grasping segments it is not executed (the grasp mode is).
        target_body: grasping: id of the object to grasp, as the robot's perception labels it.
        human_approach: grasping: (3,) the human's approach direction in the robot base frame.
        sampler: optional ``(rng, m) -> (m, T, 10)`` replacing the Gaussian around the human (the
            policy memory's predictions).
        grasp_prior: optional ``(obs) -> GraspCandidate | None`` (the policy memory's grasp).
        human_start_height: grasping / manipulation: the human wrist's height (m, above the floor, as
            the robot base frame's z) at the segment's start, or None.
        human_grasp_height: grasping: the human wrist's height at contact onset, or None.
        human_place_offset: a place: (3,) the human's carried object minus the target's reference point
            where the human let go, in the human's body frame at the segment's start (m), taken as the
            robot's base frame (as every translated hand delta is: the robot faces the way the human
            did), or None (``PlannedSegment.place_offset_body``).
        carried_body: a place: id of the carried object as the robot's perception labels it (-1: none).
        place_ref_geoms: a place: ids of the geoms the target's reference point is seen on (its handle
            if articulated, else what a detector's box of it covers).
    """

    name: str
    kind: str
    actions: tuple[Action, ...] = ()
    target_body: int = -1
    target_geom: int = -1  # grasping an articulated object: its handle geom (-1: the whole body)
    human_approach: np.ndarray | None = None
    sampler: Callable[[np.random.Generator, int], np.ndarray] | None = None
    grasp_prior: Callable[[Any], GraspCandidate | None] | None = None
    human_start_height: float | None = None
    human_grasp_height: float | None = None
    human_place_offset: np.ndarray | None = None
    carried_body: int = -1
    place_ref_geoms: tuple[int, ...] = ()


@dataclass
class SegmentOutcome:
    name: str
    success: bool  # achieved at the end of the run
    actions: int  # executed in this segment's final attempt, inverses included
    grasp_mode: int = -1
    # achieved at some point of the run (with every segment before it): a later segment's backtrack to
    # the grasp may have undone it since
    reached: bool = False

    def __post_init__(self) -> None:
        self.reached = self.reached or self.success


@dataclass
class ExplorationResult:
    success: bool
    stage_success: list[bool]  # per segment: completed, in order
    actions_executed: int  # every executed action, inverses and joint moves included
    backtracks: int  # single-step inverse actions
    grasp_switches: int
    explored_actions: int  # forward actions tried during exploration (the paper's exploration count)
    segments: list[SegmentOutcome] = field(default_factory=list)
    stopped: str = ""  # why the run ended early, if it did


@dataclass
class _Step:
    kind: str  # "action" | "joints"
    action: Action | None = None
    q_from: np.ndarray | None = None
    q_to: np.ndarray | None = None


@dataclass
class _GraspContext:
    index: int
    modes: list[GraspCandidate]
    mark: int  # stack length before this grasp segment executed anything
    executed: list[GraspCandidate] = field(default_factory=list)  # the grasps tried so far
    centre: np.ndarray | None = None  # (3,) the target's seen points' centroid (base frame) at detection

    @property
    def tried(self) -> int:
        return len(self.executed)


REPEAT_DISTANCE = 0.3  # pose distance (``pose_distance_matrix`` units) under which two grasps are one


def _repeats(g: GraspCandidate, tried: list[GraspCandidate]) -> bool:
    """Whether ``g`` is (nearly) a grasp in ``tried``: the same mode would be executed twice."""
    if not tried:
        return False
    return bool(np.min(pose_distance_matrix([g, *tried])[0, 1:]) < REPEAT_DISTANCE)


class _Abort(Exception):
    """The segment's action budget is spent: unwind to the last grasp."""


class _Stop(Exception):
    """The run's hard cap on actions is reached."""


def flipped(pose: np.ndarray) -> np.ndarray:
    """(7,) the grasp ``pose`` turned by pi about its approach (tool z): the same parallel-jaw grasp."""
    q = np.zeros(4)
    mujoco.mju_mulQuat(q, np.asarray(pose[3:], dtype=np.float64), np.array([0.0, 0.0, 0.0, 1.0]))
    return np.concatenate([pose[:3], q])


def sample_around(actions: tuple[Action, ...], m: int, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """(m, T, 10): the human sequence plus N(0, sigma) on the motion entries it uses.

    The first sample is the human sequence itself; gripper commands are kept as they are; noise goes only
    on the parts an action moves (arm or base), so a base action stays a base action."""
    base = np.stack([a.vector for a in actions]) if actions else np.zeros((0, ACTION_DIM))
    out = np.repeat(base[None], m, axis=0)
    if base.shape[0] == 0:
        return out
    mask = np.zeros_like(base)
    for t, a in enumerate(actions):
        if a.moves_arm:
            mask[t, 0:6] = 1.0
            if not np.any(a.ee_rotation):
                mask[t, 3:6] = 0.0
        if a.moves_base:
            mask[t, 6:9] = 1.0
    noise = rng.normal(0.0, sigma, size=out.shape) * mask[None]
    noise[0] = 0.0
    out = out + noise
    for j in range(m):
        for t in range(base.shape[0]):
            out[j, t] = clip_to_limits(out[j, t])
    return out


def merged_views(views: list[Observation]) -> Observation:
    """The first of ``views`` with the raw (dense) points, bodies and geoms of all of them concatenated
    (all in the base frame: the head turns, the base does not); a raw array is None if any view lacks
    it."""

    def cat(name: str) -> np.ndarray | None:
        parts = [getattr(v, name) for v in views]
        return None if any(p is None for p in parts) else np.concatenate(parts)

    return dataclasses.replace(
        views[0],
        raw_points=cat("raw_points"),
        raw_segmentation=cat("raw_segmentation"),
        raw_geoms=cat("raw_geoms"),
    )


def _state_key(obs: Any) -> np.ndarray:
    """(6,) where the robot is for the sensed-failure memory: base x, y, yaw and the tool position (base
    frame); zeros for what a (stub) observation does not report."""
    base, ee = getattr(obs, "base_pose", None), getattr(obs, "ee_pose", None)
    b = np.zeros(3) if base is None else np.asarray(base, dtype=np.float64).reshape(-1)[:3]
    tool = np.zeros(3) if ee is None else np.asarray(ee, dtype=np.float64).reshape(-1)[:3]
    return np.concatenate([b, tool])


def _states_near(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    """Whether the (6,) ``_state_key`` states are within ``tol`` of each other: in one norm over the base's
    x, y (m) and yaw (rad), and in another over the tool position (m)."""
    return bool(np.linalg.norm(a[:3] - b[:3]) <= tol and np.linalg.norm(a[3:] - b[3:]) <= tol)


def _tool_quat(obs: Any) -> np.ndarray:
    """(4,) the tool's orientation (wxyz, base frame) in ``obs``; identity where it reports none."""
    ee = getattr(obs, "ee_pose", None)
    if ee is None or len(np.asarray(ee).reshape(-1)) < 7:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.array(np.asarray(ee, dtype=np.float64).reshape(-1)[3:7])  # a copy


def tie_order(q: np.ndarray, near: np.ndarray, tie: float) -> np.ndarray:
    """Indices of candidates, lowest risk ``q`` (C,) first, where every candidate within ``tie`` of the
    lowest risk left counts as equal and the one ``near`` (C,) the human's action goes first."""
    left = list(np.argsort(q, kind="stable"))
    out = []
    while left:
        lo = q[left[0]]
        equal = [i for i in left if q[i] <= lo + tie]
        pick = min(equal, key=lambda i: (near[i], q[i]))
        out.append(pick)
        left.remove(pick)
    return np.asarray(out, dtype=np.int64)


class Explorer:
    """Runs Algorithm 1 over a list of :class:`SegmentGoal` on a :class:`Robot`."""

    def __init__(
        self,
        robot: Robot,
        risk: RiskModel | None,
        success: SuccessDetector,
        config: ExplorationConfig | None = None,
        seed: int = 0,
        trace: Trace | None = None,
        observer: Callable[[dict[str, Any]], None] | None = None,
        grasp_sampler: GraspModeSampler | None = None,
        recorder: Any = None,
    ) -> None:
        self.robot = robot
        self.risk: RiskModel = risk if risk is not None else ZeroRisk()
        self.success = success
        self.config = config or ExplorationConfig()
        self.rng = np.random.default_rng(seed)
        self._align_rng = np.random.default_rng([seed, 1])  # place alignment's noise: ``rng`` as without it
        self.trace = trace if trace is not None else Trace()
        self.observer = observer
        # the sampler checks the sweep from where the approach starts: the transit point
        self.grasp_sampler = grasp_sampler or GraspModeSampler(
            GraspSamplerConfig(pregrasp_distance=self.config.transit_distance)
        )
        self.recorder = recorder  # optional visualiser: on_candidates(event, obs), on_event(event)
        self.stack: list[_Step] = []
        self.actions_executed = 0
        self.backtracks = 0
        self.grasp_switches = 0
        self.explored = 0
        self._segment = -1
        self._budget_used = 0
        self._budget = self.config.max_actions_per_mode  # of the search under way (an aligned place: less)
        self._segment_actions = 0
        # (grasp epoch, state (6,), action (10,)) of every explored action the reflex undid
        self._sensed: list[tuple[int, np.ndarray, np.ndarray]] = []
        # (sample set, its depth, grasp epoch, retry's leaf or not, state (6,), tool quaternion (4,), F/T
        # bin and gripper opening) of every failed safe_explore of the present search (reset at its start)
        self._dead: list[tuple[np.ndarray, int, int, bool, np.ndarray, np.ndarray, int, float]] = []
        self._grasp_epoch = 0  # grasp attempts so far: a remembered failure holds for one grasp only
        self._sensed_kind = ""  # what the last sensed failure was: "joint_limit", "blocked", "force_torque"
        self._twin_retry: GraspCandidate | None = None  # set by _execute_grasp, see _try_grasp_modes
        self._reach_offset = 0  # set by _reach_grasp: where the next base offset search begins
        self._handle_held = False  # the last grasp segment took a handle (``_hold_mode``)
        self._grasp_heights: tuple[float, float] | None = None  # (robot tool z, human wrist z) at the grasp
        # (3,) tool position (base frame) at a segment's start, (T+1, 3) the planned steps' cumulative
        # displacement from there, (3,) 1 on the axes tracked; see _path_tracked (only with a free object
        # in the hand, so never in a base-assisted segment, whose base moves)
        self._path_ref: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        # what ends a drive's search instead of its goal check (``_backed_off_retry``: the step forward)
        self._drive_end: Callable[[SegmentGoal], bool] | None = None
        self._kinematic = KinematicCheck(robot)
        # the base sweep and its map of the run's views, built only with ``base_sweep``
        self._sweep: tuple[BaseSweepCheck, SeenMap] | None = None
        if self.config.base_sweep:
            fig = load_figures()  # TIAGo's footprint and camera (the world's robot; see base_sweep.py)
            check = BaseSweepCheck(
                radius=fig.base_footprint_radius,
                clearance=self.config.base_sweep_clearance,
                view_half_angle=np.pi,  # any direction: the map's viewed cells answer where it may look
                z_max=self.config.base_sweep_max_height,
            )
            seen = SeenMap(  # every view's points and wedge so far, odometry frame
                half_angle=float(np.deg2rad(fig.camera_fov_deg[0])) / 2.0,
                near=fig.camera_depth_range[0],
                far=fig.camera_depth_range[1],
            )
            self._sweep = (check, seen)

    # -- primitive steps ----------------------------------------------------------------------------
    def _record(
        self, kind: str, action: Action | None, inverse: bool, q_safe: float | None, depth: int | None = None
    ) -> None:
        self.actions_executed += 1
        self._segment_actions += 1
        obs_ee = self.robot.ee_pose()[:3].tolist() if hasattr(self.robot, "ee_pose") else None
        ev = self.trace.add(
            "execute",
            segment=self._segment,
            kind=kind,
            action=None if action is None else action.vector.tolist(),
            inverse=inverse,
            q_safe=q_safe,
            ee=obs_ee,
            real_failures={},
            **({} if depth is None else {"depth": depth}),
        )
        if self.observer is not None:
            self.observer(ev)
        if self.recorder is not None:
            self.recorder.on_event(ev)
        if self.actions_executed >= self.config.max_total_actions:
            raise _Stop(f"reached the cap of {self.config.max_total_actions} actions")

    def _do_action(
        self, a: Action, q_safe: float | None = None, count: bool = True, depth: int | None = None
    ) -> Any:
        """Execute ``a`` and push it on the undo stack; ``depth``: the candidate search's step it was
        chosen at (in the trace's execute event; None for the actions outside the search)."""
        q_from = None
        if self.config.undo_joint_space and a.moves_arm and not a.moves_base:
            q_now = getattr(self.robot, "joint_command", None)
            q_from = None if q_now is None else np.asarray(q_now, dtype=np.float64).copy()
        out = self.robot.act(a)
        self.stack.append(_Step("action", action=a, q_from=q_from))
        if count:
            self._budget_used += 1
        self._record("action", a, False, q_safe, depth)
        return out

    def _do_joints(self, q: np.ndarray) -> Any:
        q_from = self.robot.joint_command
        out = self.robot.move_joints(q)
        self.stack.append(_Step("joints", q_from=q_from, q_to=np.asarray(q).copy()))
        self._record("joints", None, False, None)
        return out

    def _undo_last(self, count: bool = True) -> None:
        step = self.stack.pop()
        if step.kind == "action" and step.q_from is not None:  # undo_joint_space
            self.robot.move_joints(step.q_from)
            self._record("joints", None, True, None)
        elif step.kind == "action":
            assert step.action is not None
            self.robot.act(step.action.inverse())
            self._record("action", step.action.inverse(), True, None)
        else:
            assert step.q_from is not None
            self.robot.move_joints(step.q_from)
            self._record("joints", None, True, None)
        self.backtracks += 1
        if count:
            self._budget_used += 1

    def _unwind(self, mark: int) -> None:
        while len(self.stack) > mark:
            self._undo_last(count=False)

    def _sensed_failure(self, out: Any, before: JointState | None = None) -> str:
        """What the robot's own sensors say went wrong in the action that gave ``out`` ("" if nothing,
        or if the reflex is off): a blocked motion, a wrench over the F/T limit, or a torso/arm joint
        driven to within ``sensed_joint_margin`` of its range end, or (``sensed_joint_rest``) left there
        by an arm motion that did not move it out by more than 1 mm (compared with ``before``, the joint
        state before the action: an action moving a joint out of the zone is not undone). Never the
        simulator's failure detectors."""
        c = self.config
        self._sensed_kind = ""
        if not c.sensed_failure_reflex:
            return ""
        if before is not None and before.limits is not None:
            after = self.robot.joint_state()
            lim = before.limits
            if after.positions.shape == before.positions.shape and lim.shape == (len(before.names), 2):
                # the kinematic check's rule on the encoders' path (before, after): moved towards the
                # end by > 1 mm (controller sag at a resting posture is no motion), or
                # (sensed_joint_rest) still there without having moved out by > 1 mm (an arm motion
                # only: a gripper command or a drive cannot move the arm out of it)
                sensed = MotionPlan(np.stack([before.positions, after.positions]), lim, after.names, 0.0)
                act = getattr(out, "action", None)
                rests = c.sensed_joint_rest and act is not None and act.moves_arm
                m = c.sensed_joint_margin
                k = limit_entry(sensed, m, m if rests else -np.inf)
                if k >= 0:
                    self._sensed_kind = "joint_limit"
                    return f"{after.names[k]} {sensed.gaps()[-1, k]:.3f} from its limit"
        track = float(getattr(out, "tracking_error", 0.0))
        ik = float(getattr(out, "ik_error", 0.0))
        if track > ik + c.blocked_tolerance:
            self._sensed_kind = "blocked"
            return f"motion blocked: tracking error {track:.3f} m (IK residual {ik:.3f} m)"
        ft_bin = getattr(self.robot.observe(), "ft_bin", 0)
        if int(ft_bin) >= c.sensed_ft_bin:
            self._sensed_kind = "force_torque"
            return f"wrist wrench in F/T bin {int(ft_bin)}"
        return ""

    def _release_refused(self, seg: SegmentGoal, action: np.ndarray) -> bool:
        """Whether the (10,) ``action`` lets go of a carried object where the success detector says the
        segment's goal would not be reached (``ExplorationConfig.release_check``)."""
        if not (self.config.release_check and seg.kind == MANIPULATION and action[9] > 0):
            return False
        if not self._holding_free_object():
            return False
        name = ready_name(seg.name)
        knows = getattr(self.success, "knows", None)
        if knows is not None and not knows(name):
            return False
        return not bool(self.success.check(name, self.robot))

    def _sensed_before(self, state: np.ndarray, action: np.ndarray) -> bool:
        """Whether ``action`` (10,) from ``state`` (6,) repeats one the reflex undid, with this grasp."""
        c = self.config
        if not (c.sensed_failure_reflex and c.remember_sensed_failures):
            return False
        for epoch, s, a in self._sensed:
            if epoch != self._grasp_epoch:
                continue
            near = _states_near(s, state, c.sensed_state_tolerance)
            if near and np.linalg.norm(a - action) <= c.sensed_action_tolerance:
                return True
        return False

    def _succeeded(self, seg: SegmentGoal) -> bool:
        return bool(self.success.check(seg.name, self.robot))

    # -- safe_explore ---------------------------------------------------------------------------------
    def _safe_explore(self, samples: np.ndarray, t: int, seg: SegmentGoal) -> bool:
        """Algorithm 1's recursive procedure on the (m, T, 10) samples from step ``t``."""
        if t >= samples.shape[1]:
            return self._succeeded(seg) if self._drive_end is None else self._drive_end(seg)
        obs = self.robot.observe()
        state = _state_key(obs)
        felt = (_tool_quat(obs), int(getattr(obs, "ft_bin", 0)), float(getattr(obs, "gripper_opening", 0.0)))
        if self._dead_end(samples, t, state, *felt):
            self.trace.add("backtrack", segment=self._segment, to="step", reason="known dead end")
            return False
        step = self._path_tracked(samples[:, t], t)  # (m, 10)
        _, first = np.unique(step, axis=0, return_index=True)
        cands = step[np.sort(first)]  # identical candidates (gripper steps) once, sample order kept
        risks, vetoes = self._risks(obs, cands)  # (m, K), m reasons ("" where none)
        # Lowest risk first; risks within ``risk_tie`` of each other count as equal and the candidate
        # nearer the human's action (sample 0) goes first, so a safe path stays close to the demonstration
        # (a base-assisted twin is as near as the arm motion it stands for: both move the hand the same).
        near = np.linalg.norm(cands - step[0], axis=1)
        twinned: set[int] = set()
        if seg.kind == MANIPULATION and self.config.base_assist and self._handle_held:
            cands, risks, vetoes, twinned = self._base_assisted(obs, cands, risks, vetoes)
        known = [self._sensed_before(state, c) for c in cands]
        q = self._q_safe(risks, cands)
        order = tie_order(q, near, self.config.risk_tie)
        eps = self.config.epsilon
        ev_c = self.trace.add(
            "candidates",
            segment=self._segment,
            depth=t,
            candidates=[
                {
                    "action": cands[i].tolist(),
                    "risks": risks[i].tolist(),
                    "q_safe": float(q[i]),
                    "filtered": bool(q[i] > eps),
                    "sensed_before": known[i],
                    **({"kinematic": vetoes[i]} if vetoes[i] else {}),
                    **({"base_assist": True} if i in twinned else {}),
                }
                for i in order
            ],
        )
        if self.recorder is not None:
            self.recorder.on_candidates(ev_c, obs)
        for pos, i in enumerate(order):
            if q[i] > eps:
                continue  # filtered (the tie order is not a strict risk sort: a safe one may follow)
            if known[i]:
                continue  # sensed failing from here before (see ExplorationConfig)
            if self._release_refused(seg, cands[i]):
                ev_c["candidates"][pos]["release_refused"] = True  # the object is not over its target
                continue
            if self._budget_used >= self._budget:
                raise _Abort()
            self.explored += 1
            reads = getattr(self.robot, "joint_state", None)  # a stub robot may have no encoders
            before = reads() if self.config.sensed_failure_reflex and reads is not None else None
            out = self._do_action(Action(cands[i]), float(q[i]), depth=t)
            sensed = self._sensed_failure(out, before)
            felt_contact = self._sensed_kind == "force_torque"
            if sensed and seg.kind == MANIPULATION and self._succeeded(seg):
                return True  # blocked where the goal holds (a drawer pushed shut)
            if sensed:
                self._sensed.append((self._grasp_epoch, state, cands[i].copy()))
                self.trace.add(
                    "backtrack", segment=self._segment, to="step", reason=f"sensed failure: {sensed}"
                )
                self._undo_last()
                if seg.kind == NAVIGATION and felt_contact and self.config.drive_contact_stop:
                    # the hand met something while driving: its siblings (the same motion, resampled)
                    # would drag it along the same edge, and each undo drags it back
                    self.trace.add(
                        "backtrack", segment=self._segment, to="step", reason="hand contact while driving"
                    )
                    break
                continue  # (stopping where a base backed off to, if "near the goal" held there, left
                # the robot short of where the human stood: boxing, seed 103, then missed the box)
            early = self.config.check_success_every_action and seg.kind == MANIPULATION
            if early and self._succeeded(seg):
                return True
            if self._safe_explore(samples, t + 1, seg):
                return True
            if seg.kind == MANIPULATION and t + 1 < samples.shape[1] and self._succeeded(seg):
                # Nothing safe is left of the trajectory but its goal already holds (the package let go
                # in the box, only the retreat filtered): keep it rather than undo it (not in the
                # pseudocode, which would undo a success here). Not for navigation: "near the box"
                # holds 20 cm short of where the human stood, and the place from there misses the box.
                return True
            self.trace.add("backtrack", segment=self._segment, to="step", reason="no safe continuation")
            self._undo_last()
        if self.config.remember_dead_ends:
            self._dead.append((samples, t, self._grasp_epoch, self._drive_end is not None, state, *felt))
        return False

    def _dead_end(
        self,
        samples: np.ndarray,
        t: int,
        state: np.ndarray,
        quat: np.ndarray,
        ft_bin: int,
        opening: float,
    ) -> bool:
        """Whether depth ``t`` of ``samples`` already failed in this search from a state within
        ``dead_end_tolerance`` of ``state`` (6,) (in one norm over the base's x, y in m and yaw in rad, in
        another over the tool position in m; the tool's turn from ``quat``, wxyz, in rad; the gripper's
        ``opening`` in m), in the same F/T bin, with this grasp attempt and the same kind of leaf
        (``remember_dead_ends``)."""
        c = self.config
        if not c.remember_dead_ends:
            return False
        retry = self._drive_end is not None
        tol = c.dead_end_tolerance
        for seqs, depth, epoch, leaf, s, q, b, w in self._dead:
            if (
                seqs is not samples
                or depth != t
                or epoch != self._grasp_epoch
                or leaf != retry
                or b != ft_bin
            ):
                continue
            turn = 2.0 * float(np.arccos(min(1.0, abs(float(np.dot(q, quat))))))  # rad between the tools
            if _states_near(s, state, tol) and turn <= tol and abs(w - opening) <= tol:
                return True
        return False

    def _explore_segment(self, seg: SegmentGoal, after_arm: bool = False) -> bool:
        """One segment's ``safe_explore``; ``after_arm``: the arm was used since the last drive (a
        navigation segment then lifts the hand first, see ``ExplorationConfig.drive_hand_lift``, or, after
        letting go of a handle, backs it out along its approach, ``handle_back_out``; an open hand whose
        lift is refused backs out first, ``release_back_out``). A failed drive
        is retried once from a step back (``drive_back_off``), then undoes the lift, back-out and step
        back with its own steps. A manipulation segment carrying an object first raises it to the
        human's height (``carry_height_match``) and, in a place, first tries moving it to where the
        human's was relative to the target (``place_align``). A segment with a policy-memory ``sampler``
        samples around the memory's prediction and gets neither."""
        m, sigma = self.config.num_samples, self.config.sigma
        try:
            if seg.sampler is not None:
                samples = np.asarray(seg.sampler(self.rng, m), dtype=np.float64)
                return self._explore_samples(seg, samples, after_arm)
            planned = self._height_matched(seg)  # (the rise steps, then the human's)
            samples = sample_around(planned, m, sigma, self.rng)
            k = len(planned) - len(seg.actions)
            align = self._place_alignment(seg, float(sum(a.ee_translation[2] for a in planned[:k])))
            if align:
                # The aligned place first: the same samples with the alignment steps (own noise stream)
                # after the rise. Where it fails (its steps predicted unsafe, nothing safe after them,
                # or its action budget spent), the same samples without them, with a budget of their
                # own, from the state the aligned attempt undid its way back to.
                steps = sample_around(align, m, sigma, self._align_rng)  # (m, A, 10)
                aligned = np.concatenate([samples[:, :k], steps, samples[:, k:]], axis=1)
                plain_ref = self._path_ref
                # the aligned sequence's whole path is tracked: the lowest-risk picks move less than
                # planned (boxing seed 106: 7 of the 21 cm forward left out, and the descent hit the wall)
                self._set_path_ref((*planned[:k], *align, *seg.actions), np.ones(3))
                mark = len(self.stack)
                self._budget = self.config.place_align_budget or self.config.max_actions_per_mode
                try:
                    if self._explore_samples(seg, aligned, after_arm):
                        return True
                except _Abort:
                    self.trace.add(
                        "backtrack",
                        segment=self._segment,
                        to="segment",
                        reason="aligned place: action budget spent",
                    )
                    self._unwind(mark)
                finally:
                    self._budget = self.config.max_actions_per_mode
                self._path_ref = plain_ref
                self.trace.add("place_align", segment=self._segment, fallback=True)
            return self._explore_samples(seg, samples, after_arm)
        finally:
            self._path_ref = None

    def _explore_samples(self, seg: SegmentGoal, samples: np.ndarray, after_arm: bool) -> bool:
        """``_explore_segment`` on its (m, T, 10) ``samples``."""
        if samples.shape[1] == 0:
            return self._succeeded(seg)
        self._budget_used = 0
        lift = self.config.drive_hand_lift
        mark = len(self.stack)
        lifted = backed = False
        if seg.kind == NAVIGATION and after_arm and self._handle_held and not self._gripper_closed():
            back = self._back_out()
            if back is not None:
                backed = self._hand_step(back, "back_out")  # stays back after a successful drive
        elif seg.kind == NAVIGATION and after_arm and lift > 0:
            lifted = self._hand_step(Action.ee([0.0, 0.0, lift]), "lift")
            if not lifted and self.config.release_back_out and not self._gripper_closed():
                # an open hand that may not rise (fill_pot seed 100: a finger against the counter's
                # front edge after letting the saucepan go, F/T 0.81 for the lift, 0.87-0.92 for every
                # drive) first backs out along its approach, as after letting go of a handle
                back = self._back_out()
                if back is not None and self._hand_step(back, "back_out"):
                    backed = True
                    lifted = self._hand_step(Action.ee([0.0, 0.0, lift]), "lift")
        self._dead = []  # the dead-end memory holds for one search of one sample set
        ok = self._safe_explore(samples, 0, seg)  # on _Abort the caller unwinds the lift too
        stepped = False
        if not ok and seg.kind == NAVIGATION and self.config.drive_back_off > 0:
            obs = self.robot.observe()
            if self._may_back_off(obs):
                # No safe way along the drive (the base's footprint is wider than the human's: it
                # stands where the human did, next to the table): step back from what is ahead, retry.
                stepped, ok = self._backed_off_retry(samples, seg, self._base_yaw(obs))
        if ok and seg.kind == MANIPULATION:
            self._release_if_planned(seg)
        if ok and lifted:
            self._hand_step(Action.ee([0.0, 0.0, -lift]), "lower")  # kept up if predicted unsafe
        elif not ok and (lifted or backed or stepped):
            self._unwind(mark)  # only the lift / back-out / base step back is left: a failed safe_explore
            # undid its own steps
        # (a successful drive keeps its back-out; until 2026-12-13 this branch also ran after a
        # successful drive with a back-out and undid the drive itself, so store_in_drawer and load_oven
        # drove back to the opened door and found no item to grasp)
        return ok

    def _may_back_off(self, obs: Any) -> bool:
        """Whether a failed drive may step back (``drive_back_off``) from where ``obs`` was taken: no
        handle held in a closed hand, and the wrist senses nothing pushing the hand (F/T bin <=
        ``drive_back_off_max_ft_bin``; a hand against the counter would be dragged along its edge:
        fill_pot seed 100)."""
        if self._handle_held and self._gripper_closed():
            return False
        return int(getattr(obs, "ft_bin", 0)) <= self.config.drive_back_off_max_ft_bin

    def _backed_off_retry(self, samples: np.ndarray, seg: SegmentGoal, yaw0: float) -> tuple[bool, bool]:
        """The base steps ``drive_back_off`` straight back (SQF-checked) and the drive's ``safe_explore``
        runs again. Each of its sequences ends with the base stepping the same distance forward along the
        heading it had when it stepped back (in the present base frame: a turn in the drive is accounted
        for) where that is predicted safe, and the goal is checked there; where it does not hold there
        the step is undone (``undone`` in its event) and the goal is checked where the base stood back.
        So a short drive whose goal holds only once the base is forward again (fill_pot's 29 cm to the
        faucet) can succeed. A step forward the reflex sensed failing (blocked, F/T or a joint limit) is not
        tried again in the same retry (fill_pot seed 105: the hand against the counter, blocked at every
        sequence's end, 50 unsafe actions). The steps forward and their undos are not counted in the
        segment's action budget (at most two per sequence, which costs at least two counted actions).
        Returns (stepped back, drive achieved); the caller unwinds the step back when the retry fails.
        ``yaw0``: the base's odometry yaw now (rad)."""
        d = self.config.drive_back_off
        if not self._traced_step(Action.base(-d, 0.0, 0.0), "drive_base", step="back_off"):
            return False, False

        sensed = [False]  # a step forward felt blocked once is not tried again in this retry

        def forward_then_goal(goal: SegmentGoal) -> bool:
            if sensed[0]:
                return self._succeeded(goal)
            turn = yaw0 - self._base_yaw(self.robot.observe())
            forward = Action.base(d * np.cos(turn), d * np.sin(turn), 0.0)
            event = len(self.trace.events)  # _traced_step adds its drive_base event first
            if self._traced_step(forward, "drive_base", step="return"):
                if self._succeeded(goal):
                    return True
                # "near the goal" may hold only where the base stood back
                self._undo_last(count=False)
                self.trace.events[event]["undone"] = True
            sensed[0] = "sensed" in self.trace.events[event]
            return self._succeeded(goal)

        self._drive_end = forward_then_goal
        self._dead = []  # (the first search's dead ends end with another leaf)
        try:
            return True, self._safe_explore(samples, 0, seg)
        finally:
            self._drive_end = None

    @staticmethod
    def _base_yaw(obs: Any) -> float:
        """The base's odometry yaw (rad) in ``obs``, 0 for a robot that reports none."""
        pose = getattr(obs, "base_pose", None)
        return 0.0 if pose is None else float(np.asarray(pose, dtype=np.float64).reshape(-1)[2])

    def _note_grasp(self, seg: SegmentGoal) -> None:
        """Remember the tool's and the human wrist's heights at the grasp that just held (for
        ``_height_matched``); None where either is unknown (a stub robot, a plan without the human's)."""
        pose = getattr(self.robot, "ee_pose", None)
        if pose is None or seg.human_grasp_height is None:
            self._grasp_heights = None
            return
        self._grasp_heights = (float(pose()[2]), seg.human_grasp_height)

    def _height_matched(self, seg: SegmentGoal) -> tuple[Action, ...]:
        """``seg.actions``, after vertical tool steps that raise a carried object to the height the
        human's was at when this segment began (``ExplorationConfig.carry_height_match``).

        The human's hand rose ``h_start - h_grasp`` since its grasp; the robot's tool ``z - z_grasp``
        (both above the floor, so the base's pose does not enter and grasp offsets cancel). The
        lowest-risk-first search lifts less than the human (the pick's steps nearest to not moving
        score lowest), and the segment's deltas, made for the human's height, then place the item
        under the shelf board (shelving, seed 100: 17 cm short). Only for a manipulation segment with
        a free object in a closed hand, and only upwards: an object held higher than the human's is
        left for the segment to lower (boxing, seed 101: lowering first hit the box's wall). The steps
        are sampled, SQF-checked and undone like the rest; the segment's candidates then follow the
        human's height profile (``_path_tracked``)."""
        c = self.config
        heights = self._grasp_heights
        pose = getattr(self.robot, "ee_pose", None)
        if (
            not c.carry_height_match
            or seg.kind != MANIPULATION
            or heights is None
            or pose is None
            or seg.human_start_height is None
            or not self._holding_free_object()
        ):
            return seg.actions
        z = float(pose()[2])
        dz = (seg.human_start_height - heights[1]) - (z - heights[0])
        if dz <= c.carry_height_tolerance:
            return seg.actions  # high enough: lowering first would put a package into the box's wall
        k = int(np.ceil(dz / c.carry_height_step - 1e-9))
        self.trace.add("carry_height", segment=self._segment, dz=float(dz), steps=k)
        actions = (*[Action.ee([0.0, 0.0, dz / k]) for _ in range(k)], *seg.actions)
        if c.carry_height_track:
            self._set_path_ref(actions, np.array([0.0, 0.0, 1.0]))
        return actions

    def _set_path_ref(self, actions: tuple[Action, ...], axes: np.ndarray) -> None:
        """``_path_ref``: the tool's position now, where ``actions`` put it step by step, and the (3,)
        ``axes`` (1 / 0) that ``_path_tracked`` holds to it."""
        pose = getattr(self.robot, "ee_pose", None)
        if pose is None:
            return
        steps = np.array([a.ee_translation for a in actions]).reshape(-1, 3)  # (T, 3)
        cum = np.concatenate([np.zeros((1, 3)), np.cumsum(steps, axis=0)])  # (T+1, 3)
        self._path_ref = (np.asarray(pose()[:3], dtype=np.float64), cum, np.asarray(axes, dtype=np.float64))

    def _place_alignment(self, seg: SegmentGoal, raised: float = 0.0) -> tuple[Action, ...]:
        """Tool steps that move a carried object so that the segment's actions let it go where the
        human's was let go relative to the place target (``ExplorationConfig.place_align``), or ``()``;
        ``raised``: m the steps before these (``carry_height_match``) lift it first.

        Both are seen in the dense view: the carried object's points (``seg.carried_body``) and the
        target's reference points (``seg.place_ref_geoms``), each as the centre of their box (base
        frame). Their offset plus the actions' translations (the object moves with the tool) is compared
        with the human's at the release (``seg.human_place_offset``, body frame ~ base frame). The
        steps are horizontal (the height is ``carry_height_match``'s), between a rise and an equal
        descent where anything seen under the object's top along the way (the box's wall) reaches
        above its bottom less ``place_align_clearance``. Nothing where either is barely seen, the
        correction is under ``place_align_tolerance`` or over ``place_align_max`` (a misdetection,
        not a misplacement), or it needs a rise over ``place_align_max_rise``, or no free object is
        held."""
        c = self.config
        if (
            not c.place_align
            or seg.kind != MANIPULATION
            or seg.human_place_offset is None
            or seg.carried_body < 0
            or not seg.place_ref_geoms
            or not self._holding_free_object()
        ):
            return ()
        obs = self.robot.observe(dense=True)
        seen = obs.raw_segmentation
        if seen is not None and int(np.sum(seen == seg.carried_body)) < c.place_align_min_points:
            obs = self._look_at_hand(obs)  # (boxing seed 114: the package right of the view)
        if obs.raw_points is None or obs.raw_segmentation is None or obs.raw_geoms is None:
            return ()
        item = obs.raw_points[obs.raw_segmentation == seg.carried_body]  # (P_i, 3) base frame
        ref = obs.raw_points[np.isin(obs.raw_geoms, np.asarray(seg.place_ref_geoms))]  # (P_r, 3)
        if len(item) < c.place_align_min_points or len(ref) < c.place_align_min_points:
            self.trace.add(
                "place_align", segment=self._segment, skipped="not seen", points=[len(item), len(ref)]
            )
            return ()

        def centre(p: np.ndarray) -> np.ndarray:
            return (p.min(axis=0) + p.max(axis=0)) / 2.0

        moved = np.sum([a.ee_translation for a in seg.actions], axis=0) if seg.actions else np.zeros(3)
        d = np.asarray(seg.human_place_offset, dtype=np.float64) - (centre(item) - centre(ref)) - moved
        d[2] = 0.0
        n = float(np.linalg.norm(d))
        if n < c.place_align_tolerance or n > c.place_align_max:
            self.trace.add("place_align", segment=self._segment, skipped="size", dxy=d[:2].tolist())
            return ()
        # What the object's box, grown by the clearance, sweeps on its way (an axis-aligned hull of
        # its start and end), under its top: the highest such point must stay under its bottom.
        lo, hi = item.min(axis=0), item.max(axis=0)
        lo[2] += raised
        hi[2] += raised
        g = c.place_align_clearance
        a_lo = np.minimum(lo[:2], lo[:2] + d[:2]) - g
        a_hi = np.maximum(hi[:2], hi[:2] + d[:2]) + g
        rest = obs.raw_points[obs.raw_segmentation != seg.carried_body]  # (P, 3)
        z = rest[np.all((rest[:, :2] >= a_lo) & (rest[:, :2] <= a_hi), axis=1), 2]  # (S,) in the way
        # Raised by ``rise``, the object spans lo + rise .. hi + rise: whatever is swept under its top
        # then must stay ``g`` under its bottom. A fixed point: a wall taller than the object raises it
        # further (until over ``place_align_max_rise``); a ceiling above it counts only once reached.
        rise = 0.0
        for _ in range(16):
            under = z[z < hi[2] + rise]
            need = max(float(under.max() + g - lo[2]), 0.0) if under.size else 0.0
            if need <= rise + 1e-6 or need > c.place_align_max_rise:
                rise = max(rise, need)
                break
            rise = need
        if rise > c.place_align_max_rise:
            self.trace.add(
                "place_align", segment=self._segment, skipped="rise", dxy=d[:2].tolist(), rise=rise
            )
            return ()
        k = int(np.ceil(n / c.place_align_step - 1e-9))
        up = int(np.ceil(rise / c.place_align_step - 1e-9)) if rise > 1e-3 else 0
        self.trace.add("place_align", segment=self._segment, dxy=d[:2].tolist(), steps=k, rise=rise)
        vert = [Action.ee([0.0, 0.0, rise / up]) for _ in range(up)]
        lower = [Action.ee([0.0, 0.0, -rise / up]) for _ in range(up)]
        return (*vert, *[Action.ee(d / k) for _ in range(k)], *lower)

    def _look_at_hand(self, obs: Observation) -> Observation:
        """``obs`` (dense) with the raw points of a second view, the head turned to the tool (where a
        held object hangs outside the default view), merged in (both in the base frame); the head then
        returns to the default view (trace event ``look``). ``obs`` itself for a robot without a pan head
        or a view without the raw arrays (``ExplorationConfig.place_align_look``)."""
        look, pose = getattr(self.robot, "look", None), getattr(self.robot, "ee_pose", None)
        if (
            not self.config.place_align_look
            or look is None
            or pose is None
            or obs.viewpoint is None
            or obs.raw_points is None
            or obs.raw_segmentation is None
            or obs.raw_geoms is None
        ):
            return obs
        d = np.asarray(pose()[:3], dtype=np.float64) - np.asarray(obs.viewpoint, dtype=np.float64)  # (3,)
        pan, tilt = float(np.arctan2(d[1], d[0])), float(np.arctan2(d[2], np.hypot(d[0], d[1])))
        look(pan, tilt)
        try:
            view = self.robot.observe(dense=True)
        finally:
            look()  # the safety model was trained on the default view
        self.trace.add("look", segment=self._segment, pans=[pan], tilt=tilt, reason="held object")
        if view.raw_points is None or view.raw_segmentation is None or view.raw_geoms is None:
            return obs
        return merged_views([obs, view])

    def _path_tracked(self, step: np.ndarray, t: int) -> np.ndarray:
        """(m, 10) the candidates of depth ``t`` with the tool's error to the planned path (``_path_ref``:
        where the segment's planned sequence, from the segment's start, puts the tool after ``t``
        steps), on the tracked axes, added to their translation: the height in a height-matched
        segment (``carry_height_track``), every axis in an aligned place (``place_align``). Arm
        actions only, clipped to the limits. Unchanged elsewhere."""
        ref = self._path_ref
        pose = getattr(self.robot, "ee_pose", None)
        if ref is None or pose is None:
            return step
        err = (ref[0] + ref[1][t] - np.asarray(pose()[:3], dtype=np.float64)) * ref[2]  # (3,)
        arm = np.any(step[:, 0:6] != 0.0, axis=1)
        if float(np.linalg.norm(err)) < 1e-3 or not np.any(arm):
            return step
        out = step.copy()
        out[arm, 0:3] += err
        for j in np.flatnonzero(arm):
            out[j] = clip_to_limits(out[j])
        return out

    def _base_assisted(
        self, obs: Observation, cands: np.ndarray, risks: np.ndarray, vetoes: list[str]
    ) -> tuple[np.ndarray, np.ndarray, list[str], set[int]]:
        """The (m, 10) ``cands`` with each arm candidate the kinematic check vetoed, whose hand moves at
        least ``base_assist_min`` horizontally and which moves no base, replaced by its whole-body twin
        (the base makes that horizontal translation, the arm the rest: ``ExplorationConfig.base_assist``)
        where the check passes the twin; their (m, K) ``risks`` and ``vetoes`` to match, and the rows
        replaced. (The arm's part is applied in the base frame, which a straight step does not turn, and
        its rotation about the tool point, so the hand ends where the arm candidate would put it.)"""
        c = self.config
        rows = [
            i
            for i, v in enumerate(vetoes)
            if v
            and not np.any(cands[i, 6:9] != 0.0)
            and float(np.linalg.norm(cands[i, 0:2])) >= c.base_assist_min
        ]
        if not rows or not self._gripper_closed():  # (an open hand has let go of the handle)
            return cands, risks, vetoes, set()
        twins = cands[rows].copy()
        twins[:, 6:8] = twins[:, 0:2]  # the base's body twist: a straight step, no turn
        twins[:, 0:2] = 0.0
        twins = np.array([clip_to_limits(t) for t in twins])
        t_risks, t_vetoes = self._risks(obs, twins)
        cands, risks, vetoes = cands.copy(), risks.copy(), list(vetoes)
        replaced = set()
        for k, i in enumerate(rows):
            if not t_vetoes[k]:
                cands[i], risks[i], vetoes[i] = twins[k], t_risks[k], ""
                replaced.add(i)
        return cands, risks, vetoes, replaced

    def _release_if_planned(self, seg: SegmentGoal) -> None:
        """A manipulation segment whose plan ends with the human letting go (open, close, place) but
        whose goal held before that step (a pull blocked where the drawer is open, a retreat filtered
        after the goal held) still lets go: otherwise the next drive pulls the handle along (store_in_drawer,
        seed 100: 2.5x the F/T limit and the grip torn off). SQF-checked and traced (``release``); one
        predicted unsafe is not executed (the segment still counts as achieved, and the next segment's
        candidates are scored with the hand still closed)."""
        if not seg.actions:
            return
        last = seg.actions[-1]
        if not (last.is_gripper and last.gripper_command > 0) or not self._gripper_closed():
            return
        self._traced_step(last, "release")

    def _holding_free_object(self) -> bool:
        """Whether the hand is closed on a free object (the last grasp took no handle)."""
        return not self._handle_held and self._gripper_closed()

    def _gripper_closed(self) -> bool:
        """Whether the last gripper command still in effect (on the undo stack) closed the gripper; with
        none there, whether the gripper reads narrower than ``released_opening``."""
        for step in reversed(self.stack):
            if step.kind == "action" and step.action is not None and step.action.is_gripper:
                return step.action.gripper_command < 0
        return float(self.robot.observe().gripper_opening) < self.config.released_opening

    def _back_out(self) -> Action | None:
        """The hand's motion ``handle_back_out`` m back along its approach (tool z, base frame), or None
        when turned off or the robot reports no tool pose (a minimal stub)."""
        d = self.config.handle_back_out
        pose = getattr(self.robot, "ee_pose", None)
        if d <= 0 or pose is None:
            return None
        return Action.ee(-d * quat_to_matrix(pose()[3:])[:, 2])

    def _hand_step(self, a: Action, what: str) -> bool:
        """Execute the drive's hand lift/lower/back-out ``a`` unless the SQF predicts it unsafe; traced.
        Where the kinematic check vetoes a lift or back-out with the hand open (a joint resting at or
        running into its limit), the same translation with the tool turned (``hand_step_turns``) is
        tried: see :meth:`_turned_hand_step`. A step the safety model refuses is not turned: that
        refusal is about contact, not posture, and reading the plan instead of the joint-limit head
        there (as a turned step does) let drives go on that lost the grasp after them (measured: 4 / 35
        instead of 5 / 35 on the unseen seeds, store_in_drawer seed 302; docs/exploration.md)."""
        event = len(self.trace.events)  # _traced_step adds its event first
        if self._traced_step(a, "drive_hand", step=what):
            return True
        refused = self.trace.events[event]
        if what == "lower" or "kinematic" not in refused or not self.config.hand_step_turns:
            return False  # (a lowering refused on arrival leaves the hand up, as before)
        return not self._gripper_closed() and self._turned_hand_step(a, what, refused)

    def _turned_hand_step(self, a: Action, what: str, refused: dict[str, Any]) -> bool:
        """The hand step ``a`` again with the tool turned (:meth:`_turned_variant`): after an opening the
        wrist can rest at its range's end (load_oven: arm_right_5 / arm_right_6 within 6 mm of their
        limits with the door lowered), so no straight back-out or lift clears the kinematic check while
        the open fingers still touch the door, and the drive then drags them along it. Up to
        ``hand_step_tries`` turned steps run, each the safest of those not yet tried, scored afresh from
        where the last one left the robot (one sensed failing is undone), until one is done; each is
        traced like the step, with ``turn`` (the rotation vector, base frame). Where none scores at or
        under epsilon, the ``refused`` step's event gets ``turned`` (the lowest Q_safe)."""
        tried: set[int] = set()
        for _ in range(self.config.hand_step_tries):
            pick, lowest = self._turned_variant(a, tried)
            if pick is None:
                if not tried and np.isfinite(lowest):
                    refused["turned"] = f"none safe (lowest Q_safe {lowest:.2f})"
                return False
            k, turned, scored, turn = pick
            tried.add(k)
            if self._traced_step(turned, "drive_hand", scored, step=what, turn=turn.tolist()):
                return True
        return False

    def _turned_variant(
        self, a: Action, skip: set[int]
    ) -> tuple[tuple[int, Action, _Scored, np.ndarray] | None, float]:
        """The safest of ``a``'s translation with the tool turned about one of its own axes by one of
        ``hand_step_turns`` (rad, both signs; the variants numbered in that order, those in ``skip``
        left out), all scored in one batch from the present state: (its number, the action, its
        (risks (K,), Q_safe, veto), its rotation vector (3,) in the base frame), or None if none scores
        at or under epsilon; and the lowest Q_safe (inf where nothing was scored). Where the robot plans
        its arm motions (``kinematic_check``) and the plan also reads resting joints
        (``sensed_joint_rest``), the joint-limit head is not read for a variant the plan clears: the plan
        predicts its joint path, clearing it means any joint resting in its limit zone moves out, and the
        head, which sees no joints, scored every step from such a posture 0.8-1.0 (load_oven seed 108;
        :meth:`_risks` with ``plan_replaces_head``). (Every variant turns the tool, so every one is
        planned.)"""
        pose = getattr(self.robot, "ee_pose", None)
        c = self.config
        if pose is None or not c.hand_step_turns:
            return None, float("inf")
        axes = quat_to_matrix(pose()[3:])  # (3, 3) tool axes as columns, base frame
        turns = [s * t * axes[:, k] for k in range(3) for t in c.hand_step_turns for s in (1, -1)]
        cands = np.stack([Action.ee(a.ee_translation, r).vector for r in turns])  # (n, 10)
        risks, vetoes = self._risks(self.robot.observe(), cands, plan_replaces_head=True)  # (n, K)
        q = self._q_safe(risks, cands)  # (n,)
        left = [int(i) for i in np.argsort(q, kind="stable") if int(i) not in skip]
        if not left:
            return None, float("inf")
        i = left[0]
        if q[i] > c.epsilon:
            return None, float(q[i])
        return (i, Action(cands[i]), (risks[i], float(q[i]), vetoes[i]), turns[i]), float(q[i])

    def _traced_step(self, a: Action, event: str, scored: _Scored | None = None, **fields: Any) -> bool:
        """Execute the single action ``a`` (not counted as explored) unless the SQF predicts it unsafe;
        a trace ``event`` with ``fields``, the per-mode risks, Q_safe and whether it was executed. An
        executed motion the sensed-failure reflex flags is undone at once (``sensed`` in the event,
        ``executed`` set back to False) and counts as not done; a gripper command (the late release) is
        not read by the reflex: undoing a release would close the hand on the handle again. ``scored``:
        the (risks (K,), Q_safe, veto) the caller already computed for ``a`` in this state."""
        risks, risk, veto = self._action_risk(a) if scored is None else scored
        ok = risk <= self.config.epsilon
        ev = self.trace.add(
            event, segment=self._segment, **fields, risks=risks.tolist(), q_safe=risk, executed=ok
        )
        if veto:
            ev["kinematic"] = veto
        if ok and a.is_gripper:
            self._do_action(a, risk, count=False)
        elif ok:
            sensed = self._reflexive(a, risk)
            if sensed:
                ev["sensed"], ev["executed"] = sensed, False
                self._undo_last(count=False)
                return False
        return ok

    def _reflexive(self, a: Action, risk: float) -> str:
        """Execute ``a`` (not counted as explored) and return what the robot's own sensors say went wrong
        in it ("" if nothing; see :meth:`_sensed_failure`). The caller decides how to undo it."""
        reads = getattr(self.robot, "joint_state", None)  # a stub robot may have no encoders
        before = reads() if self.config.sensed_failure_reflex and reads is not None else None
        out = self._do_action(a, risk, count=False)
        return self._sensed_failure(out, before)

    # -- grasping -------------------------------------------------------------------------------------
    def _grasp_modes(self, seg: SegmentGoal, obs: Observation | None = None) -> list[GraspCandidate]:
        """The grasp modes of ``seg``'s target seen in ``obs`` (default: a fresh :meth:`_grasp_view`)."""
        obs = obs if obs is not None else self._grasp_view(seg)
        keep = self._reachable if self.config.grasp_reach_filter else None
        modes = self.grasp_sampler.modes(
            obs, seg.target_body, seg.human_approach, self.config.num_grasp_modes, seg.target_geom, keep
        )
        if seg.grasp_prior is not None:
            prior = seg.grasp_prior(obs)
            if prior is not None:
                modes = [prior] + modes
        return modes

    def _reachable(self, g: GraspCandidate) -> bool:
        """Whether the arm reaches grasp ``g`` (or its half-turn twin) from where the base stands, with
        ``grasp_joint_margin``: IK from the present posture and two random restarts (~70 ms), so a few
        reachable grasps may be missed; a robot without a solver reaches everything."""
        solve = getattr(self.robot, "solve_ee", None)
        if solve is None:
            return True
        margin = self.config.grasp_joint_margin
        return any(solve(p, num_seeds=2, min_margin=margin) is not None for p in (g.pose, flipped(g.pose)))

    def _grasp_view(self, seg: SegmentGoal) -> Observation:
        """A dense observation for grasp detection; if the target is barely in view, the head pans over
        ``look_pans`` and the views' raw points (all in the base frame) are merged, then the head returns
        to the default view. The merged observation keeps the default view's ``viewpoint``: the panned
        camera sits a few cm from it (the pan turns the head about its own axis), so the grasp sampler's
        thickening of the panned views' points runs along rays a few degrees off."""
        obs = self.robot.observe(dense=True)
        look = getattr(self.robot, "look", None)  # a robot without a pan head (a toy) keeps one view
        if look is None or obs.raw_points is None or obs.raw_segmentation is None:
            return obs
        if self._target_points(obs, seg) >= self.config.min_target_points:
            return obs
        views = [obs]
        for pan in self.config.look_pans:
            look(pan)
            views.append(self.robot.observe(dense=True))
        look()
        self.trace.add("look", segment=self._segment, pans=list(self.config.look_pans))
        return merged_views(views)

    @staticmethod
    def _target_mask(obs: Observation, seg: SegmentGoal) -> np.ndarray | None:
        """(P,) bool: which raw points of ``obs`` are the target's part (``target_geom``, where the
        observation labels geoms) or the target body; None if the observation carries no such labels."""
        if seg.target_geom >= 0 and obs.raw_geoms is not None:
            return np.asarray(obs.raw_geoms == seg.target_geom)
        if obs.raw_segmentation is not None:
            return np.asarray(obs.raw_segmentation == seg.target_body)
        return None

    @classmethod
    def _target_points(cls, obs: Observation, seg: SegmentGoal) -> int:
        mask = cls._target_mask(obs, seg)
        assert mask is not None
        return int(np.count_nonzero(mask))

    @classmethod
    def _target_centre(cls, obs: Observation, seg: SegmentGoal) -> np.ndarray | None:
        """(3,) centroid (base frame) of the target's (or its part's) points in the dense ``obs``, None
        if it has none or the observation carries no labels."""
        mask = cls._target_mask(obs, seg)
        if obs.raw_points is None or mask is None or not np.any(mask):
            return None
        return np.asarray(obs.raw_points, dtype=np.float64)[mask].mean(axis=0)

    def _transits(self) -> list[tuple[float, float]]:
        """(distance back along the approach, lift above it) of the transit pose, preferred first."""
        c = self.config
        return [(c.transit_distance, 0.0), (c.transit_distance, c.transit_lift), (c.pregrasp_distance, 0.0)]

    def _reach_grasp(
        self,
        g: GraspCandidate,
        twins: bool = True,
        first_offset: int = 0,
        follow: np.ndarray | None = None,
    ) -> tuple[Any, np.ndarray | None, np.ndarray, tuple[float, float]]:
        """IK for the transit posture of ``g``, moving the base a little if the arm alone cannot reach it.

        Returns (IK solution or None, base twist to execute first or None, grasp pose (7,) in the base
        frame after that base motion, the transit (distance back along the approach, lift) it reaches).
        Transits are tried in :meth:`_transits` order, first in the IK branch of a grasp posture that
        keeps ``grasp_joint_margin`` (``plan_from_grasp_posture``); base offsets nearest first (mobile
        manipulation: the robot steps back or sideways to fit a grasp mode, as a person would). With
        ``twins=False`` only ``g.pose`` itself is planned, not its half-turn twin. ``first_offset``
        counts places to stand: 0 is where the robot is, k >= 1 is ``grasp_base_offsets[k - 1]``; the
        search starts there (``follow`` (2,) m, base frame: first the base moved by that much, the
        target's displacement since it was first seen, ``regrasp_follow``; then the search from where the
        robot is), and ``_reach_offset`` is set to the place after the one returned (to go
        on from there; past the end when nothing or the current place was returned)."""
        c = self.config

        def solve(
            cand: GraspCandidate, seeds: int, transits: list[tuple[float, float]], check: bool = False
        ) -> tuple[Any, tuple[float, float], bool, bool]:
            # ``check``: a transit whose joint sweep meets the cloud gives way to the next one; if all do,
            # the first reachable one is kept, marked blocked (the execution rises or goes in a straight
            # line). With ``plan_from_grasp_posture`` (off by default) every transit is first planned in
            # the grasp posture's IK branch, then, if none is reachable and clear there, alone.
            # Returns (IK solution or None, transit, blocked, planned in the grasp's branch).
            fallback: tuple[Any, tuple[float, float], bool, bool] = (None, (0.0, 0.0), False, False)
            passes: list[np.ndarray | None] = [None]
            if c.plan_from_grasp_posture:
                at_grasp = self.robot.solve_ee(
                    cand.pose,
                    num_seeds=seeds,
                    min_margin=c.grasp_joint_margin,
                    posture_weight=c.transit_posture_weight,
                )
                if at_grasp is not None:
                    passes.insert(0, np.asarray(at_grasp.q))
            for q_branch in passes:
                for d, lift in transits:
                    target = cand.pregrasp(d)
                    target[2] += lift
                    sol = self.robot.solve_ee(
                        target,
                        num_seeds=seeds if q_branch is None else 0,
                        min_margin=c.grasp_joint_margin,
                        posture_weight=c.transit_posture_weight,
                        q_start=q_branch,
                    )
                    if sol is None:
                        continue
                    if not check or not self._transit_blocked(np.asarray(sol.q)):
                        return sol, (d, lift), False, q_branch is not None
                    if fallback[0] is None:
                        fallback = (sol, (d, lift), True, q_branch is not None)
            return fallback

        def best(
            pose: np.ndarray, seeds: int, transits: list[tuple[float, float]], check: bool = False
        ) -> tuple[Any, np.ndarray, tuple[float, float]]:
            # A parallel-jaw grasp is the same grasp turned half a turn about its approach: take the twin
            # whose posture is nearer the current one (no needless wrist roll sweeping the fingers around),
            # (with ``plan_from_grasp_posture``) one planned in its grasp posture's branch before one
            # planned alone, then a twin with a clear sweep before a blocked one.
            found = []
            for p in (pose, flipped(pose)) if twins else (pose,):
                sol, transit, blocked, in_branch = solve(GraspCandidate(p, g.score), seeds, transits, check)
                if sol is not None:
                    found.append(
                        (blocked, not in_branch, float(np.linalg.norm(sol.q - q_now)), sol, p, transit)
                    )
            if not found:
                return None, pose, (0.0, 0.0)
            _, _, _, sol, p, transit = min(found, key=lambda f: (f[1], f[0], f[2]))
            return sol, p, transit

        q_now = self.robot.joint_command
        self._reach_offset = len(c.grasp_base_offsets)
        if follow is not None:
            moved = g.pose.copy()
            moved[:2] = moved[:2] - follow  # the grasp seen from the base moved with the target
            # (no sweep check: the cloud is seen from where the base stands; the execution checks the
            # sweep after the move, as for the offsets below)
            sol, pose, transit = best(moved, 12, self._transits())
            if sol is not None:
                self._reach_offset = 0  # refused: the usual search, from where the robot stands
                return sol, np.array([follow[0], follow[1], 0.0]), pose, transit
        if first_offset == 0:
            sol, pose, transit = best(g.pose, 12, self._transits(), check=True)
            if sol is not None:
                return sol, None, pose, transit
        for k in range(max(first_offset - 1, 0), len(c.grasp_base_offsets)):
            dx, dy = c.grasp_base_offsets[k]
            moved = g.pose.copy()
            moved[:2] = moved[:2] - np.array([dx, dy])  # the grasp seen from the shifted base (no yaw)
            sol, pose, transit = best(moved, 4, self._transits()[::2])  # fewer IK solves per offset
            if sol is not None:
                self._reach_offset = k + 2
                return sol, np.array([dx, dy, 0.0]), pose, transit
        return None, None, g.pose, (0.0, 0.0)

    def _cartesian_transit(self, goal: np.ndarray, ev: dict[str, Any]) -> bool:
        """Move the tool to ``goal`` (7,) along the straight line in position and the geodesic in
        orientation, as end-effector actions of at most ``cartesian_step`` m / ``cartesian_turn`` rad,
        each checked by the SQF, after checking the poses against the cloud like a joint sweep. False (the
        reason in ``ev``) if the path meets the cloud, a step is predicted unsafe, or the tool ends more
        than 2 cm from ``goal`` (the differential IK could not follow)."""
        from scipy.spatial.transform import Rotation  # noqa: PLC0415

        c = self.config
        # from the commanded pose: arm actions are relative to it (the measured one sags by ~mm)
        now = np.asarray(self.robot.tool_pose(self.robot.joint_command), dtype=np.float64)
        r_now = Rotation.from_quat(now[[4, 5, 6, 3]])
        turn = (Rotation.from_quat(goal[[4, 5, 6, 3]]) * r_now.inv()).as_rotvec()  # base frame
        shift = goal[:3] - now[:3]
        n = max(
            1,
            int(
                np.ceil(
                    max(np.linalg.norm(shift) / c.cartesian_step, np.linalg.norm(turn) / c.cartesian_turn)
                )
            ),
        )
        poses = []
        for k in range(n + 1):
            r = Rotation.from_rotvec(turn * k / n) * r_now
            q = r.as_quat()
            poses.append(np.r_[now[:3] + shift * k / n, q[3], q[:3]])
        if self._poses_blocked(poses):
            ev["result"] = "transit sweep meets the point cloud"
            return False
        for k in range(n):
            if not self._checked(Action.ee(shift / n, turn / n), f"transit step {k + 1}/{n}", ev):
                return False
        if float(np.linalg.norm(self.robot.observe().ee_pose[:3] - goal[:3])) > 0.02:
            ev["result"] = "transit pose not reached"
            return False
        ev["transit"] = "cartesian"
        return True

    def _poses_blocked(self, poses: list[np.ndarray]) -> bool:
        """Whether the open hand at ``poses`` (each (7,), in order along a path) meets a fresh dense cloud
        (thickened behind seen surfaces); a stretch in contact at the start is skipped, the end is not."""
        obs = self.robot.observe(dense=True)
        pts = obs.raw_points if obs.raw_points is not None else obs.points[: max(obs.points_valid, 0)]
        if pts is None or len(pts) == 0:
            return False
        sc = getattr(self.grasp_sampler, "config", None) or GraspSamplerConfig()  # its hand geometry
        pts = voxel_thin(np.asarray(pts, dtype=np.float64), sc.scene_voxel)
        if obs.viewpoint is not None and sc.surface_thickness > 0:
            pts = thicken(pts, obs.viewpoint, sc.surface_thickness, sc.thickness_step)
        clear_yet = False
        for k, pose in enumerate(poses):
            hit = hand_hits(pts, pose, sc, sc.hand_clearance)
            if hit and (clear_yet or k == len(poses) - 1):
                return True
            clear_yet = clear_yet or not hit
        return False

    def _transit_blocked(self, q_goal: np.ndarray) -> bool:
        """Whether the open hand, moved along the straight joint path from the current command to
        ``q_goal`` (8,), meets a point of a fresh dense cloud (see
        :meth:`_poses_blocked`): its tool pose by forward kinematics every ``transit_check_step`` rad."""
        fk = getattr(self.robot, "tool_pose", None)
        if not self.config.transit_check or fk is None:
            return False
        q0 = np.asarray(self.robot.joint_command, dtype=np.float64)
        n = max(2, int(np.ceil(float(np.max(np.abs(q_goal - q0))) / self.config.transit_check_step)) + 1)
        return self._poses_blocked([np.asarray(fk(q0 + s * (q_goal - q0))) for s in np.linspace(0.0, 1.0, n)])

    def _action_risk(self, a: Action) -> tuple[np.ndarray, float, str]:
        """The per-mode risks (K,) of the single action ``a`` from the current state (the SQF's, with the
        kinematic check applied: :meth:`_risks`), Q_safe, and the check's veto ("" if none)."""
        risks, vetoes = self._risks(self.robot.observe(), a.vector[None])
        return risks[0], float(self._q_safe(risks, a.vector[None])[0]), vetoes[0]

    def _risks(
        self, obs: Observation, actions: np.ndarray, plan_replaces_head: bool = False
    ) -> tuple[np.ndarray, list[str]]:
        """(m, K) per-mode risks of the (m, 10) ``actions`` and why the kinematic check vetoes each ("" if
        it does not). The SQF's risks, except in the joint-limit column of the arm motions the robot can
        plan (``ExplorationConfig.kinematic_check``): 1 where the planned joint path enters a limit zone;
        with ``kinematic_replaces_head``, or with ``plan_replaces_head`` where the check also reads
        resting joints (``sensed_joint_rest``; the turned hand steps), 0 where it does not (the
        joint-limit failure is the robot's own kinematics, which the plan predicts; the learned head sees
        no joint positions)."""
        risks = np.asarray(self.risk.risks(obs, actions), dtype=np.float64)  # (m, K)
        vetoes = [""] * len(actions)
        c = self.config
        if self._sweep is not None and risks.shape[1] == len(FailureMode):
            self._base_swept(obs, actions, risks, *self._sweep)
        if not (c.kinematic_check and self._kinematic.available) or risks.shape[1] != len(FailureMode):
            return risks, vetoes
        jl = int(FailureMode.JOINT_LIMIT)
        # moving joints: the reflex's zone plus the prediction's error; resting ones (the reflex's
        # sensed_joint_rest) the zone itself: a joint the motion does not move is read, not predicted
        zone = c.sensed_joint_margin + c.kinematic_buffer
        rest = c.sensed_joint_margin if c.sensed_joint_rest else -np.inf
        replace = c.kinematic_replaces_head or (plan_replaces_head and c.sensed_joint_rest)
        for i, a in enumerate(actions):
            act = Action(np.asarray(a, dtype=np.float64))
            if not act.moves_arm:
                continue
            vetoes[i] = self._kinematic.veto(act, zone, rest)
            if vetoes[i]:
                risks[i, jl] = 1.0
            elif replace:
                risks[i, jl] = 0.0
        return risks, vetoes

    def _base_swept(
        self,
        obs: Observation,
        actions: np.ndarray,
        risks: np.ndarray,
        sweep: BaseSweepCheck,
        seen_map: SeenMap,
    ) -> None:
        """``base_sweep``: the base-collision column of ``risks`` (m, K) set to 0, in place, for each pure
        base motion of ``actions`` (m, 10) whose round footprint, carried along the motion's arc, stays
        ``base_sweep_clearance`` clear of every view's columns so far, whose open hand, carried along
        and grown by the clearance, meets none of their points, and whose swept ground some view looked
        at (at least ``base_sweep_viewed`` of its cells; ``base_sweep.py``). The head's risk elsewhere.
        Only with the hand open: a closed hand holds something whose points it would meet. Pure base
        motions only: for an arm motion the head's base risk also stands for the arm's contacts
        (boxing seed 106: read as 0 there, the fingers hit the box's wall 28 times). Every call adds
        the view to the map."""
        c = self.config
        pts = np.asarray(obs.points, dtype=np.float64)[: int(obs.points_valid)]  # (P, 3) base frame
        odom = getattr(obs, "base_pose", None)
        if odom is None:
            return
        seen_map.add(pts, odom)
        if obs.viewpoint is not None:
            seen_map.mark_viewed(odom, np.asarray(obs.viewpoint)[:2])
        base = [Action(np.asarray(a, dtype=np.float64)) for a in actions]
        moving = [i for i, a in enumerate(base) if a.moves_base and not a.moves_arm]
        if not moving or self._gripper_closed():
            return
        seen = seen_map.points(odom)  # (P', 3) every view so far, present base frame
        cols = sweep.columns(seen)  # (P'', 2)
        sc = getattr(self.grasp_sampler, "config", None) or GraspSamplerConfig()  # its hand geometry
        ee = np.asarray(obs.ee_pose, dtype=np.float64)
        near = seen[np.linalg.norm(seen[:, :2] - ee[:2], axis=1) < 1.5]  # what the hand may reach
        r = sweep.radius + c.base_sweep_clearance

        def hits(p: np.ndarray, pose: np.ndarray) -> bool:
            return hand_hits(p, pose, sc, c.base_sweep_clearance)

        bc = int(FailureMode.BASE_COLLISION)
        for i in moving:
            tw = base[i].base_twist
            if (
                sweep.check(cols, base[i]).verdict == "clear"
                and seen_map.viewed_fraction(swept_region(tw, r, ee[:2]), odom) >= c.base_sweep_viewed
                and not swept_hand_hits(near, ee, tw, hits)
            ):
                risks[i, bc] = 0.0

    def _q_safe(self, risks: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """(m,) Q_safe of (m, K) per-mode ``risks`` for (m, 10) ``actions``: the max over the modes, except
        that opening the gripper on a handle (the hold mode of the last grasp segment) cannot drop an
        object or lose a grasp it means to end, so the grasp-loss and object-drop heads are not read for
        it (their failure modes are a held object falling and a handle slipping out during the motion).
        Without this the late release after load_oven's opening scored 0.81 (object drop, seed 100), the
        hand stayed on the handle, every drive that followed was filtered and the backtrack to the grasp
        undid the opened door."""
        if risks.size == 0:
            return np.zeros(len(actions))
        q = risks.max(axis=1)
        if self._handle_held and risks.shape[1] == len(FailureMode):
            letting_go = actions[:, 9] > 0  # the gripper entry: +1 opens
            if letting_go.any():
                q[letting_go] = risks[letting_go][:, _READ_LETTING_GO].max(axis=1)
        return q

    def _checked(self, a: Action, what: str, ev: dict[str, Any], scored: _Scored | None = None) -> bool:
        """Execute ``a`` unless the SQF predicts it unsafe (then note ``what`` in the grasp event);
        ``scored``: the (risks (K,), Q_safe, veto) the caller already computed for ``a`` here."""
        self._sensed_kind = ""
        ev.pop("risks", None)  # only the step predicted unsafe leaves its risks in the event
        ev.pop("vetoed", None)  # only the step vetoed leaves its veto
        risks, risk, veto = self._action_risk(a) if scored is None else scored
        if veto:
            ev["result"] = f"{what} vetoed by the kinematic check ({veto})"
            ev["vetoed"] = veto  # nothing executed (unlike a sensed failure)
            return False
        if risk > self.config.epsilon:
            ev["result"] = f"{what} predicted unsafe (Q_safe {risk:.2f})"
            ev["risks"] = risks.tolist()  # per mode, of the step predicted unsafe
            return False
        sensed = self._reflexive(a, risk)
        if sensed:
            ev["result"] = f"{what} sensed failing ({sensed})"  # the caller unwinds it with the rest
            return False
        return True

    def _execute_grasp(
        self, g: GraspCandidate, mode: int, twins: bool = True, follow: np.ndarray | None = None
    ) -> bool:
        """Transit to a pose clear of the object (a joint move whose sweep is checked against the cloud;
        if blocked, an SQF-checked rise first, then the joint move or, still blocked, a straight-line
        end-effector path), then SQF-checked end-effector actions down the lift and along the approach,
        then close the gripper. False if unreachable, blocked or predicted unsafe (the reason in the
        trace event's ``result``, the transit kind in ``transit``); the caller unwinds what was
        executed. Any of these steps the sensed-failure reflex flags ends the attempt too. A base
        repositioning predicted unsafe or sensed failing (undone) gives way to the next base offset that
        reaches the grasp, up to ``grasp_base_tries`` repositionings; a rise predicted unsafe gives way to
        the straight-line transit from where the hand is (``transit_without_rise``), and where that fails
        too, with ``turned_grasp_rise``, to a rise with the tool turned from where the rise was refused.
        If the descent or approach drove a joint into its limit (sensed, or vetoed by the kinematic check),
        ``_twin_retry`` is set to the grasp's half-turn twin, which turns the wrist the other way (not
        with ``twins=False``, which plans ``g.pose`` only). ``follow`` (2,): the target's displacement
        since it was first seen (:meth:`_reach_grasp`)."""
        self._grasp_epoch += 1
        self._twin_retry = None
        ev = self.trace.add(
            "grasp_mode",
            segment=self._segment,
            mode=mode,
            pose=g.pose.tolist(),
            approach=g.approach.tolist(),
            result="",
        )
        if not twins:
            ev["twin_retry"] = True
        obs = self.robot.observe()
        if obs.gripper_opening < self.config.released_opening:
            self._do_action(Action.open_gripper(), count=False)
        sol, base_move, pose, (dist, lift) = self._reach_grasp(g, twins, follow=follow)
        if follow is not None:
            ev["follow"] = [float(follow[0]), float(follow[1])]
        if sol is None:
            ev["result"] = "unreachable"
            return False
        refused = 0
        while base_move is not None:
            if self._checked(Action.base(*base_move), "base repositioning", ev):
                ev["base_move"] = base_move.tolist()
                break
            # predicted unsafe or sensed blocked: the next base offset that reaches the grasp, if any
            if self._sensed_kind:
                self._undo_last(count=False)
            refused += 1
            ev["base_moves_refused"] = refused
            if refused >= self.config.grasp_base_tries:
                return False
            sol, base_move, pose, (dist, lift) = self._reach_grasp(g, twins, self._reach_offset)
            if sol is None:
                ev["result"] += f"; no other base offset reaches it ({refused} refused)"
                return False
        ev["result"] = ""
        twin = GraspCandidate(flipped(g.pose) if np.allclose(pose[3:], g.pose[3:]) else g.pose, g.score)
        g = GraspCandidate(pose, g.score)
        if self._transit_blocked(sol.q):
            rise = Action.ee(np.array([0.0, 0.0, self.config.transit_clear_lift]))
            risen = self._checked(rise, "rise before the transit", ev)
            if not risen:
                # no rise: the straight line in the tool's pose space from here, if its sweep is clear
                if self._sensed_kind or not self.config.transit_without_rise:
                    return False
                why = ev["result"]
                mark = len(self.stack)
                if self._cartesian_transit(np.asarray(self.robot.tool_pose(sol.q)), ev):
                    ev["result"] = ""
                elif self._sensed_kind or not self.config.turned_grasp_rise:
                    ev["result"] = f"{why}; {ev['result']}"
                    return False
                else:
                    # neither: back to where the rise was refused, and the rise with the tool turned
                    self._unwind(mark)
                    ev["result"] = f"{why}; {ev['result']}"
                    risen = self._turned_rise(rise, ev)
                    if not risen:
                        return False  # (one sensed failing is unwound by the caller with the rest)
            if risen and self._transit_blocked(sol.q):
                # A joint path that turns the wrist dips the hand (up to 25 cm, boxing): go in a
                # straight line in the tool's pose space instead, as SQF-checked actions.
                if not self._cartesian_transit(np.asarray(self.robot.tool_pose(sol.q)), ev):
                    return False
                ev["transit"] = "rise, cartesian"
            elif risen:
                self._do_joints(sol.q)
                ev["transit"] = "rise, joint"
        else:
            self._do_joints(sol.q)
            ev["transit"] = "joint"
        steps = [Action.ee(np.array([0.0, 0.0, -lift]))] if lift > 0 else []
        n = max(1, int(np.ceil(dist / self.config.approach_step - 1e-9)))
        steps += [Action.ee(g.approach * (dist / n))] * n
        for k, a in enumerate(steps):
            what = "descent" if lift > 0 and k == 0 else f"approach step {k + 1 - (lift > 0)}/{n}"
            if not self._checked(a, what, ev):
                if twins and (self._sensed_kind == "joint_limit" or "vetoed" in ev):
                    self._twin_retry = twin
                return False
        out = self._do_action(Action.close_gripper(), count=False)
        ok = bool(getattr(out, "holding", False))
        ev["result"] = "holding" if ok else "missed"
        return ok

    def _turned_rise(self, rise: Action, ev: dict[str, Any]) -> bool:
        """The grasp's rise before its transit, refused straight and with no straight-line transit from
        where the hand is either, tried once with the tool turned (the safest turned rise,
        :meth:`_turned_variant`; ``turned_grasp_rise``): after an opening's pull the elbow or the wrist
        rests near its limit (store_in_drawer 103: arm_right_4 0.013 from it) and every straight rise is
        vetoed. If it runs, the refusal is cleared from ``ev`` and ``rise_turn`` noted; if none is safe,
        ``rise_turned`` notes the lowest Q_safe; one sensed failing ends the attempt (``_sensed_kind``
        set: the caller unwinds it with the rest, as after a straight rise)."""
        refusal = ev["result"]
        pick, lowest = self._turned_variant(rise, set())
        if pick is None:
            if np.isfinite(lowest):
                ev["rise_turned"] = f"none safe (lowest Q_safe {lowest:.2f})"
            return False
        _, turned, scored, turn = pick
        if self._checked(turned, "turned rise before the transit", ev, scored):
            ev["result"], ev["rise_turn"] = "", turn.tolist()
            return True
        if not self._sensed_kind:
            ev["result"] = refusal
        return False

    def _hold_mode(self, seg: SegmentGoal) -> None:
        """A handle (``target_geom`` >= 0) is held with the wrist admittance, an object stiffly (see
        ``ComplianceConfig``); set at every grasp segment, it lasts until the next one."""
        self._handle_held = seg.target_geom >= 0
        set_compliance = getattr(self.robot, "set_compliance", None)  # a toy robot has no controller modes
        if set_compliance is not None:
            set_compliance(self._handle_held)

    def _next_grasp(self, ctx: _GraspContext, seg: SegmentGoal) -> bool:
        """Execute the next untried grasp mode of ``ctx`` (:meth:`_try_grasp_modes`); a grasp that holds
        has its heights noted for ``_height_matched`` (:meth:`_note_grasp`)."""
        ok = self._try_grasp_modes(ctx, seg)
        if ok:
            self._note_grasp(seg)
        return ok

    def _try_grasp_modes(self, ctx: _GraspContext, seg: SegmentGoal) -> bool:
        """The modes of ``ctx`` in order until one holds; on a second visit the modes are re-detected
        from a fresh observation (the object may have moved) and matched to the planned ones by approach."""
        while ctx.modes:
            planned = ctx.modes.pop(0)
            g = planned
            follow = None
            if ctx.tried > 0:
                # The fresh candidate nearest the planned mode (the modes' pose distance), never one
                # that repeats a grasp already tried (two planned modes could both be nearest to it).
                obs = self._grasp_view(seg)
                fresh = [f for f in self._grasp_modes(seg, obs) if not _repeats(f, ctx.executed)]
                if fresh:
                    g = fresh[int(np.argmin(pose_distance_matrix([planned, *fresh])[0, 1:]))]
                    follow = self._follow(ctx, seg, obs)  # (a planned pose is where the object was)
                elif _repeats(planned, ctx.executed):
                    continue  # nothing new to try for this mode
                self.grasp_switches += 1
            mode = ctx.tried
            ctx.executed.append(g)
            if self._execute_grasp(g, mode, follow=follow):
                return True
            self._unwind(ctx.mark)
            twin = self._twin_retry
            if twin is not None:  # the wrist ran into its limit: the same grasp turned half a turn
                if self._execute_grasp(twin, mode, twins=False, follow=follow):
                    return True
                self._unwind(ctx.mark)
        return False

    def _follow(self, ctx: _GraspContext, seg: SegmentGoal, obs: Observation) -> np.ndarray | None:
        """(2,) m, base frame: how far the target object has moved since ``ctx`` first saw it (its
        points' centroid in ``obs``), if at least ``regrasp_follow_min`` and at most
        ``regrasp_follow_max`` (``regrasp_follow``); None otherwise, for a handle (a part, whose
        mechanism moved it), or if either view has none of its points."""
        c = self.config
        if not c.regrasp_follow or seg.target_geom >= 0:  # a handle moves with its mechanism: not followed
            return None
        now = self._target_centre(obs, seg)
        if ctx.centre is None or now is None:
            return None
        d = (now - ctx.centre)[:2]
        return d if c.regrasp_follow_min <= float(np.linalg.norm(d)) <= c.regrasp_follow_max else None

    # -- the run --------------------------------------------------------------------------------------
    def run(self, segments: list[SegmentGoal]) -> ExplorationResult:
        n = len(segments)
        done = [False] * n
        outcomes: list[SegmentOutcome] = [SegmentOutcome(s.name, False, 0) for s in segments]
        grasp: _GraspContext | None = None
        reached = [False] * n  # segments achieved at some point (in order: all before were achieved then)
        attempts = [0] * n
        i = 0
        stopped = ""
        try:
            while i < n:
                seg = segments[i]
                self._segment = i
                self._segment_actions = 0
                if seg.kind == GRASPING:
                    self._hold_mode(seg)
                    view = self._grasp_view(seg)
                    ctx = _GraspContext(
                        index=i,
                        modes=self._grasp_modes(seg, view),
                        mark=len(self.stack),
                        centre=self._target_centre(view, seg),
                    )
                    if not self._next_grasp(ctx, seg):
                        stopped = f"no grasp mode of {seg.name} worked"
                        break
                    grasp = ctx
                    done[i] = reached[i] = True
                    outcomes[i] = SegmentOutcome(seg.name, True, self._segment_actions, ctx.tried - 1)
                    i += 1
                    continue
                mark = len(self.stack)
                try:
                    ok = self._explore_segment(seg, after_arm=i > 0 and segments[i - 1].kind != NAVIGATION)
                except _Abort:
                    ok = False
                    self.trace.add("backtrack", segment=i, to="segment", reason="action budget spent")
                    self._unwind(mark)
                outcomes[i] = SegmentOutcome(seg.name, ok, self._segment_actions)
                self.trace.add("segment", segment=i, name=seg.name, success=ok, actions=self._segment_actions)
                if ok:
                    done[i] = reached[i] = True
                    i += 1
                    continue
                if grasp is not None and grasp.modes:
                    self.trace.add(
                        "backtrack", segment=i, to="grasp", reason=f"back to {segments[grasp.index].name}"
                    )
                    self._segment = grasp.index
                    self._unwind(grasp.mark)
                    for k in range(grasp.index, n):  # undone by the unwind: no longer achieved
                        done[k] = False
                        outcomes[k].success = False
                    self._hold_mode(segments[grasp.index])
                    if not self._next_grasp(grasp, segments[grasp.index]):
                        stopped = f"no grasp mode of {segments[grasp.index].name} worked"
                        break
                    done[grasp.index] = True
                    outcomes[grasp.index] = SegmentOutcome(
                        segments[grasp.index].name, True, 0, grasp.tried - 1
                    )
                    i = grasp.index + 1
                    continue
                attempts[i] += 1
                if attempts[i] >= self.config.max_segment_attempts:
                    stopped = f"{seg.name} not achieved after {attempts[i]} attempts"
                    break
        except _Stop as exc:
            stopped = str(exc)
        stage = []
        ok_so_far = True
        for d in done:
            ok_so_far = ok_so_far and d
            stage.append(ok_so_far)
        for o, r in zip(outcomes, reached, strict=True):
            o.reached = o.reached or r
        return ExplorationResult(
            success=all(done),
            stage_success=stage,
            actions_executed=self.actions_executed,
            backtracks=self.backtracks,
            grasp_switches=self.grasp_switches,
            explored_actions=self.explored,
            segments=outcomes,
            stopped=stopped,
        )
