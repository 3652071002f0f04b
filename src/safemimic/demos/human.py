"""A kinematic human: hips (x, y, z, yaw), right hand 6-D pose, what the hand holds, and the objects it
moves, following a task's strategy steps at a fixed frame rate.

Frames and conventions: world frame of the task (z up; the robot's start pose is the origin, which is
where the robot's head camera watches the demonstration from). The hand pose is the grasp point with the
robot tool's axes (z = approach, y = finger closing axis); the tracked *wrist* is 8 cm behind the grasp
point along the approach axis (``WRIST_BACK``). Hips follow ``BaseTo``/``BaseTwist`` steps; between them
the hand keeps its pose relative to the hips. Each step is a min-jerk motion whose duration comes from
the demonstrator's speeds (``HumanStyle.speed`` scales them).

Articulated parts (:class:`PartModel`: a drawer, a door, a lever on its hinge or slide) move on their
joint: a grasped part follows the hand projected onto its joint; an empty closed hand (a fist, a
``Grip(close=True)`` without an object) pushes a part it touches (hand-part contact is recorded, the part
moves just enough to stay outside the hand); a released part falls under gravity where its weight beats
its joint friction (a bottom-hinged oven door pulled past its detent falls open).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from safemimic.tasks.strategy import BaseTo, BaseTwist, Grip, HandTo, MoveHand, ReachTo, Step, Wait
from safemimic.video.geometry import quat_conj, quat_mul, quat_rotate, quat_slerp, rotvec_to_quat, se2_exp

WRIST_BACK = 0.08  # m from the grasp point back to the wrist along the approach axis
WALK_SPEED = 0.8  # m/s
TURN_SPEED = 1.2  # rad/s
REACH_SPEED = 0.5  # m/s
HAND_SPEED = 0.3  # m/s
HAND_RADIUS = 0.045  # m: a fist around the grasp point, for pushing parts
TOUCH = 0.01  # m beyond HAND_RADIUS that still counts as hand-part contact
GRAVITY = np.array([0.0, 0.0, -9.81])


def _min_jerk(s: np.ndarray) -> np.ndarray:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` (rad) about unit ``axis`` (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


@dataclass(frozen=True)
class PartModel:
    """A rigid articulated part on one hinge or slide joint, in the world frame at joint position ``q0``.

    ``boxes``: (centre (3,), rotation (3, 3), half sizes (3,)) of the part's box geoms (what a hand can
    touch); ``handle``: the tracked handle point; ``com``/``mass``: of the moving bodies; ``friction``
    (N m or N), ``damping`` and ``inertia`` (about / along the joint axis) for falling under gravity.
    """

    kind: str  # "hinge" or "slide"
    anchor: np.ndarray
    axis: np.ndarray
    q0: float
    lo: float
    hi: float
    handle: np.ndarray
    boxes: tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...]
    mass: float = 0.0
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    friction: float = 0.0
    damping: float = 0.0
    inertia: float = 1.0

    def _rot(self, q: float) -> np.ndarray:
        return _axis_rotation(self.axis, q - self.q0) if self.kind == "hinge" else np.eye(3)

    def point(self, x0: np.ndarray, q: float) -> np.ndarray:
        """World position at joint position ``q`` of the part point that is at ``x0`` at ``q0``."""
        if self.kind == "hinge":
            return self.anchor + self._rot(q) @ (x0 - self.anchor)
        return x0 + (q - self.q0) * self.axis

    def handle_at(self, q: float) -> np.ndarray:
        return self.point(self.handle, q)

    def q_of(self, p: np.ndarray) -> float:
        """Joint position that brings the handle nearest to ``p`` (clipped to the range)."""
        if self.kind == "hinge":
            a = self.handle - self.anchor
            b = p - self.anchor
            a, b = a - (a @ self.axis) * self.axis, b - (b @ self.axis) * self.axis
            ang = float(np.arctan2(np.cross(a, b) @ self.axis, a @ b))
            q = self.q0 + ang
        else:
            q = self.q0 + float((p - self.handle) @ self.axis)
        return float(np.clip(q, self.lo, self.hi))

    def distance(self, p: np.ndarray, q: float) -> float:
        """Distance (m) from ``p`` to the part's boxes at ``q`` (0 inside)."""
        r = self._rot(q)
        best = np.inf
        for c, rot, half in self.boxes:
            local = (r @ rot).T @ (p - self.point(c, q))
            best = min(best, float(np.linalg.norm(np.maximum(np.abs(local) - half, 0.0))))
        return best

    def push(self, p: np.ndarray, q: float, radius: float, step: float = 0.005) -> float:
        """The joint position nearest to ``q`` with the part at least ``radius`` from ``p`` (a hand
        pushing it); the range limit with the most clearance if the hand cannot be cleared."""
        if self.distance(p, q) >= radius:
            return q
        best: tuple[float, float] | None = None  # (|dq|, q)
        fallback = (self.distance(p, q), q)
        for bound in (self.hi, self.lo):
            n = int(np.ceil(abs(bound - q) / step))
            for k in range(1, n + 1):
                qq = q + (bound - q) * k / n
                d = self.distance(p, qq)
                if d >= radius:
                    if best is None or abs(qq - q) < best[0]:
                        best = (abs(qq - q), qq)
                    break
                fallback = max(fallback, (d, qq))
        return best[1] if best is not None else fallback[1]

    def gravity_load(self, q: float) -> float:
        """Gravity torque (hinge, N m) or force (slide, N) along the joint axis at ``q``."""
        if self.kind == "hinge":
            r = self._rot(q) @ (self.com - self.anchor)
            return float(np.cross(r, self.mass * GRAVITY) @ self.axis)
        return float(self.mass * GRAVITY @ self.axis)


@dataclass
class HumanFrame:
    """One frame: hip (4,), hand grasp-point pose (7,), contact in {0, 1}, held object name or None."""

    hip: np.ndarray
    hand: np.ndarray
    contact: float
    held: str | None
    segment: int
    objects: dict[str, np.ndarray] = field(default_factory=dict)  # free objects / parts, world (3,)
    touched: str | None = None  # articulated part the empty hand pushes (contact without a grasp)


class KinematicHuman:
    """Plays strategy steps into frames at ``fps``. ``objects``: name -> initial world position (3,) of
    everything the hand may take (free objects and articulated parts' handles)."""

    def __init__(
        self,
        start: tuple[float, float, float],
        objects: dict[str, np.ndarray],
        *,
        speed: float = 1.0,
        hip_height: float = 0.95,
        fps: float = 30.0,
        rest_hand: tuple[float, float, float] = (0.3, -0.22, 0.85),
        parts: dict[str, PartModel] | None = None,
    ) -> None:
        if speed <= 0 or fps <= 0:
            raise ValueError(f"speed and fps must be positive, got speed={speed}, fps={fps}")
        self.fps = fps
        self.speed = speed
        self.hip = np.array([start[0], start[1], hip_height, start[2]], dtype=np.float64)
        yaw = start[2]
        off = np.array(rest_hand)
        pos = np.array([start[0], start[1], 0.0]) + quat_rotate(_yaw_quat(yaw), off)
        side = np.array([0.7071067811865476, 0.0, 0.7071067811865476, 0.0])
        self.hand = np.concatenate([pos, quat_mul(_yaw_quat(yaw), side)])
        self.objects = {k: np.asarray(v, dtype=np.float64).copy() for k, v in objects.items()}
        self.held: str | None = None
        self._held_offset = np.zeros(3)  # object position in the hand frame
        self._fist = False  # the hand is closed on nothing (it can push parts)
        self.parts = dict(parts or {})
        self._q = {k: p.q0 for k, p in self.parts.items()}
        self._qd = {k: 0.0 for k in self.parts}
        self._push_sense: dict[str, float] = {}  # +1 / -1: the way a push in progress moves the joint
        self.frames: list[HumanFrame] = []

    # -- helpers ---------------------------------------------------------------------------------
    def _hand_in_hips(self) -> tuple[np.ndarray, np.ndarray]:
        inv = _yaw_quat(-self.hip[3])
        p = quat_rotate(inv, self.hand[:3] - np.array([self.hip[0], self.hip[1], 0.0]))
        return p, quat_mul(inv, self.hand[3:])

    def _update_parts(self) -> str | None:
        """Move the articulated parts for this frame; returns the part the empty fist touches."""
        touched = None
        dt = 1.0 / self.fps
        for name, part in self.parts.items():
            q = self._q[name]
            if name == self.held:
                q, self._qd[name] = part.q_of(self.objects[name]), 0.0
            elif self._fist and self.held is None and part.distance(self.hand[:3], q) < HAND_RADIUS + TOUCH:
                # a push only moves the part away from the hand, the way the contact began
                sense = self._push_sense.get(name, 0.0)
                qq = part.push(self.hand[:3], q, HAND_RADIUS)
                if sense == 0.0 and qq != q:
                    self._push_sense[name] = sense = float(np.sign(qq - q))
                if sense != 0.0 and (qq - q) * sense > 0.0:
                    q = qq
                self._qd[name] = 0.0
                touched = name
            else:  # released: falls where gravity beats the joint friction
                self._push_sense.pop(name, None)
                w, load = self._qd[name], part.gravity_load(q)
                if w != 0.0 or abs(load) > part.friction:
                    acc = (
                        load - np.sign(w if w != 0.0 else load) * part.friction - part.damping * w
                    ) / part.inertia
                    w_new = w + acc * dt
                    w = 0.0 if w != 0.0 and np.sign(w_new) != np.sign(w) else w_new
                    q = q + w * dt
                    if not part.lo <= q <= part.hi:
                        q, w = float(np.clip(q, part.lo, part.hi)), 0.0
                    self._qd[name] = w
            self._q[name] = q
            self.objects[name] = part.handle_at(q)
        return touched

    def _emit(self, segment: int, contact: float) -> None:
        if self.held is not None and self.held in self.objects:
            self.objects[self.held] = self.hand[:3] + quat_rotate(self.hand[3:], self._held_offset)
        touched = self._update_parts()
        if touched is not None:
            contact = 1.0
        self.frames.append(
            HumanFrame(
                self.hip.copy(),
                self.hand.copy(),
                contact,
                self.held,
                segment,
                {k: v.copy() for k, v in self.objects.items()},
                touched,
            )
        )

    def _frames_for(self, seconds: float) -> int:
        return max(1, int(round(seconds / self.speed * self.fps)))

    def _move_hand(self, segment: int, pos: np.ndarray, quat: np.ndarray, seconds: float) -> None:
        p0, q0 = self.hand[:3].copy(), self.hand[3:].copy()
        n = self._frames_for(seconds)
        contact = 1.0 if self.held else 0.0
        for s in _min_jerk(np.arange(1, n + 1) / n):
            self.hand = np.concatenate([p0 + (pos - p0) * s, quat_slerp(q0, quat, float(s))])
            self._emit(segment, contact)

    def _move_hips(self, segment: int, poses: np.ndarray, seconds: float) -> None:
        """Hips through planar poses (K, 3) (x, y, yaw), hand rigid with the hips."""
        hp, hq = self._hand_in_hips()
        start = np.array([self.hip[0], self.hip[1], self.hip[3]])
        pts = np.vstack([start, poses])
        n = self._frames_for(seconds)
        contact = 1.0 if self.held else 0.0
        for s in _min_jerk(np.arange(1, n + 1) / n):
            u = s * (len(pts) - 1)
            k = min(int(u), len(pts) - 2)
            a = pts[k] + (pts[k + 1] - pts[k]) * (u - k)
            self.hip = np.array([a[0], a[1], self.hip[2], a[2]])
            yq = _yaw_quat(a[2])
            self.hand = np.concatenate([np.array([a[0], a[1], 0.0]) + quat_rotate(yq, hp), quat_mul(yq, hq)])
            self._emit(segment, contact)

    # -- steps -----------------------------------------------------------------------------------
    def play(self, steps: list[Step]) -> list[HumanFrame]:
        for st in steps:
            self.step(st)
        return self.frames

    def step(self, st: Step) -> None:
        x, y, yaw = self.hip[0], self.hip[1], self.hip[3]
        if isinstance(st, BaseTo):
            dyaw = float((st.yaw - yaw + np.pi) % (2 * np.pi) - np.pi)
            dist = float(np.hypot(st.x - x, st.y - y))
            t = max(0.5, dist / WALK_SPEED + abs(dyaw) / TURN_SPEED)
            self._move_hips(st.segment, np.array([[st.x, st.y, yaw + dyaw]]), t)
        elif isinstance(st, BaseTwist):
            tw = np.asarray(st.twist, dtype=np.float64)
            poses = []
            for k in range(1, 9):
                d = se2_exp(tw * k / 8)
                c, s = np.cos(yaw), np.sin(yaw)
                poses.append([x + c * d[0] - s * d[1], y + s * d[0] + c * d[1], yaw + d[2]])
            t = max(1.0, abs(tw[2]) / 0.5, float(np.linalg.norm(tw[:2])) / 0.4)
            self._move_hips(st.segment, np.array(poses), t)
        elif isinstance(st, ReachTo):
            p = np.asarray(st.position, dtype=np.float64)
            q = np.asarray(st.quat, dtype=np.float64)
            if st.frame == "base":
                yq = _yaw_quat(yaw)
                p = np.array([x, y, 0.0]) + quat_rotate(yq, p)
                q = quat_mul(yq, q)
            t = 0.4 + float(np.linalg.norm(p - self.hand[:3])) / REACH_SPEED
            self._move_hand(st.segment, p, q, t)
        elif isinstance(st, MoveHand | HandTo):
            if isinstance(st, HandTo):
                p = np.asarray(st.position, dtype=np.float64)
                q = self.hand[3:]
            else:
                d = np.asarray(st.delta, dtype=np.float64)
                r = np.asarray(st.rotation, dtype=np.float64)
                if st.frame == "base":
                    yq = _yaw_quat(yaw)
                    d, r = quat_rotate(yq, d), quat_rotate(yq, r)
                p = self.hand[:3] + d
                q = quat_mul(rotvec_to_quat(r), self.hand[3:]) if np.any(r) else self.hand[3:]
            t = max(0.3, float(np.linalg.norm(p - self.hand[:3])) / HAND_SPEED)
            self._move_hand(st.segment, p, np.asarray(q), t)
        elif isinstance(st, Grip):
            if st.close:
                self.held = st.obj
                self._fist = st.obj is None
                if st.obj is not None and st.obj in self.objects:
                    self._held_offset = quat_rotate(
                        quat_conj(self.hand[3:]), self.objects[st.obj] - self.hand[:3]
                    )
            else:
                self.held = None
                self._fist = False
            n = self._frames_for(0.3)
            for _ in range(n):  # closing the hand on nothing is no contact
                self._emit(st.segment, 1.0 if st.close and st.obj is not None else 0.0)
        elif isinstance(st, Wait):
            for _ in range(self._frames_for(st.seconds)):
                self._emit(st.segment, 1.0 if self.held else 0.0)
        else:
            raise TypeError(f"the kinematic human cannot play step {st!r}")


def wrist_from_hand(hand: np.ndarray) -> np.ndarray:
    """(T, 7) wrist poses from (T, 7) grasp-point poses: ``WRIST_BACK`` behind along the approach axis."""
    hand = np.asarray(hand, dtype=np.float64)
    approach = quat_rotate(hand[:, 3:], np.broadcast_to(np.array([0.0, 0.0, 1.0]), (len(hand), 3)))
    return np.concatenate([hand[:, :3] - WRIST_BACK * approach, hand[:, 3:]], axis=1)
