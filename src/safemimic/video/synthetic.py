"""Synthetic human demonstrations with ground truth, for tests and the parsing-accuracy harness.

A kinematic human (hip pose + right wrist) performs a scripted task in a small seeded layout; every
scripted action is recorded as a ground-truth :class:`~safemimic.video.segment.ParsedSegment`, and
the clean track can be corrupted with :class:`~safemimic.video.track.TrackNoise`. Tasks:

* ``shelving`` (paper's robustness test): walk to a table, reach for and grasp a cup, pick it,
  carry it to a shelf (a sink stands next to it) and place it on the shelf.
* ``boxing``: pick a cup from a table and place it in a box on the same table (no walking between).
* ``store_in_drawer``: open a drawer (a sink stands next to it), pick a cup from a table, place it in
  the drawer, close the drawer.
* ``erase_whiteboard``: pick an eraser from a table, wipe the whiteboard with it, place it in the tray.

Everything is in the world frame W (floor, z up). Motions use minimum-jerk profiles; walking has a
trapezoidal speed with smooth ramps, hip bob and sway, and arm swing. This is not a physics model:
it exists to exercise the parser with known segments.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from safemimic.video.geometry import (
    quat_from_yaw,
    quat_mul,
    quat_normalize,
    quat_slerp,
    rot_z,
    rotvec_to_quat,
    wrap_angle,
)
from safemimic.video.segment import Label, ParsedSegment, Verb
from safemimic.video.track import HumanTrack, TrackNoise


@dataclass(frozen=True)
class DemonstratorStyle:
    """How a demonstrator moves. Speeds in m/s and rad/s, durations in s, lengths in m."""

    name: str
    walk_speed: float
    turn_speed: float
    accel_time: float
    reach_time: float
    manipulation_time: float
    pause: float
    sway: float
    lean: float
    hip_height: float
    arm_swing: float


STYLES: dict[str, DemonstratorStyle] = {
    "steady": DemonstratorStyle("steady", 0.9, 1.5, 0.5, 1.2, 1.0, 0.5, 0.005, 0.04, 0.95, 0.05),
    "brisk": DemonstratorStyle("brisk", 1.3, 2.2, 0.4, 0.8, 0.7, 0.2, 0.004, 0.03, 1.00, 0.08),
    "hesitant": DemonstratorStyle("hesitant", 0.6, 1.0, 0.6, 1.7, 1.4, 1.0, 0.010, 0.06, 0.90, 0.03),
}

TASKS: tuple[str, ...] = ("shelving", "boxing", "store_in_drawer", "erase_whiteboard")

_REST = np.array([0.15, -0.22, 0.80])  # wrist at rest in the body frame (floor origin under the hip)
_CARRY = np.array([0.32, -0.15, 0.95])  # wrist carrying an object in the body frame
_REST_Q = rotvec_to_quat(np.array([0.0, 0.4, 0.0]))  # wrist orientation at rest, body frame
_SIDE_Q = rotvec_to_quat(np.array([np.pi / 2, 0.0, 0.0]))  # side grasp, body frame
_HANDLE_Q = rotvec_to_quat(np.array([0.0, 0.0, 0.0]))


def _min_jerk(n: int) -> np.ndarray:
    """(n,) minimum-jerk fraction from just above 0 to exactly 1."""
    tau = np.arange(1, n + 1) / n
    return 10 * tau**3 - 15 * tau**4 + 6 * tau**5


def _trapezoid(distance: float, speed: float, ramp: float, fps: float) -> np.ndarray:
    """(n,) fraction of ``distance`` covered per frame: trapezoidal speed, cosine ramps of ``ramp`` s."""
    v = min(speed, distance / max(ramp, 1e-6))
    duration = distance / max(v, 1e-9) + ramp
    n = max(2, int(round(duration * fps)))
    t = np.arange(1, n + 1) / fps
    up = np.clip(t / ramp, 0, 1)
    down = np.clip((duration - t) / ramp, 0, 1)
    sp = 0.5 * (1 - np.cos(np.pi * np.minimum(up, down)))
    sp[-1] = max(sp[-1], 1e-9)
    travelled = np.cumsum(sp)
    return travelled / travelled[-1]


@dataclass
class _Obj:
    name: str
    category: str
    center: np.ndarray
    size: np.ndarray
    yaw: float = 0.0  # local +x = front (outward normal)
    articulated: bool = False
    part: np.ndarray | None = None  # closed part position
    opening: float = 0.0

    @property
    def front(self) -> np.ndarray:
        return np.array([np.cos(self.yaw), np.sin(self.yaw), 0.0])

    @property
    def side(self) -> np.ndarray:
        return np.array([-np.sin(self.yaw), np.cos(self.yaw), 0.0])

    def aabb(self) -> np.ndarray:
        c, s = abs(np.cos(self.yaw)), abs(np.sin(self.yaw))
        sx, sy, sz = self.size
        return np.array([c * sx + s * sy, s * sx + c * sy, sz])

    def local(self, x: float, y: float, z: float) -> np.ndarray:
        """A point given in the object's frame (x front, y left, z up from its center)."""
        return self.center + x * self.front + y * self.side + np.array([0.0, 0.0, z])

    def part_position(self, opening: float | np.ndarray) -> np.ndarray:
        assert self.part is not None
        return self.part + np.multiply.outer(np.asarray(opening), self.front)


@dataclass
class _Performer:
    """Appends frames of a scripted human; keeps the ground-truth segments."""

    objects: list[_Obj]
    style: DemonstratorStyle
    fps: float
    x: float
    y: float
    yaw: float
    rng: np.random.Generator
    lean: float = 0.0
    held: int | None = None
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    hip: list[np.ndarray] = field(default_factory=list)
    wpos: list[np.ndarray] = field(default_factory=list)
    wquat: list[np.ndarray] = field(default_factory=list)
    contact: list[np.ndarray] = field(default_factory=list)
    cobj: list[np.ndarray] = field(default_factory=list)
    opos: list[np.ndarray] = field(default_factory=list)
    ppos: list[np.ndarray] = field(default_factory=list)
    gt: list[ParsedSegment] = field(default_factory=list)
    frame: int = 0
    wrist: np.ndarray = field(default_factory=lambda: np.zeros(3))
    quat: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))

    def __post_init__(self) -> None:
        self.wrist = self.body_to_world(_REST)
        self.quat = quat_mul(quat_from_yaw(self.yaw), _REST_Q)

    # -- frames ----------------------------------------------------------------------------------
    def index(self, name: str) -> int:
        return [o.name for o in self.objects].index(name)

    def body_to_world(
        self, p: np.ndarray, yaw: float | np.ndarray | None = None, xy: np.ndarray | None = None
    ) -> np.ndarray:
        yaw = self.yaw if yaw is None else yaw
        base = np.array([self.x, self.y]) if xy is None else xy
        out = rot_z(yaw, np.broadcast_to(p, np.broadcast_shapes(np.shape(p), np.shape(yaw) + (3,))).copy())
        out[..., :2] += base
        return out

    def steps(self, seconds: float) -> int:
        return max(2, int(round(seconds * self.fps)))

    def _append(
        self,
        hip: np.ndarray,
        wpos: np.ndarray,
        wquat: np.ndarray,
        opening: np.ndarray | None = None,
    ) -> None:
        n = hip.shape[0]
        m = len(self.objects)
        pos = np.repeat(np.stack([o.center for o in self.objects])[:, None, :], n, axis=1)
        parts = np.full((m, n, 3), np.nan)
        for i, o in enumerate(self.objects):
            if o.part is not None:
                parts[i] = o.part_position(np.full(n, o.opening))
        held = self.held
        if held is not None and not self.objects[held].articulated:
            pos[held] = wpos + self.offset
        if held is not None and opening is not None:
            parts[held] = self.objects[held].part_position(opening)
        self.hip.append(hip)
        self.wpos.append(wpos)
        self.wquat.append(quat_normalize(wquat))
        self.contact.append(np.full(n, 1.0 if held is not None else 0.0))
        self.cobj.append(np.full(n, -1 if held is None else held, dtype=np.int32))
        self.opos.append(pos)
        self.ppos.append(parts)
        # state after the block (the body pose x, y, yaw is set by the primitives that move it)
        self.wrist = wpos[-1].copy()
        self.quat = quat_normalize(wquat[-1])
        if held is not None and not self.objects[held].articulated:
            self.objects[held].center = pos[held, -1].copy()
        if held is not None and opening is not None:
            self.objects[held].opening = float(opening[-1])
        self.frame += n

    def _hip(self, n: int, lean: np.ndarray | float | None = None) -> np.ndarray:
        lean_a = np.full(n, self.lean) if lean is None else np.broadcast_to(lean, (n,))
        t = (self.frame + np.arange(n)) / self.fps
        sway = self.style.sway * np.sin(2 * np.pi * 0.35 * t)
        h = np.empty((n, 4))
        h[:, 0] = self.x + lean_a * np.cos(self.yaw) - sway * np.sin(self.yaw)
        h[:, 1] = self.y + lean_a * np.sin(self.yaw) + sway * np.cos(self.yaw)
        h[:, 2] = self.style.hip_height - 0.3 * lean_a
        h[:, 3] = self.yaw
        return h

    # -- primitives ------------------------------------------------------------------------------
    def idle(self, seconds: float) -> None:
        n = self.steps(seconds)
        self._append(self._hip(n), np.repeat(self.wrist[None], n, 0), np.repeat(self.quat[None], n, 0))

    def move_wrist(
        self,
        target: np.ndarray,
        seconds: float,
        quat: np.ndarray | None = None,
        arc: float = 0.0,
        lean_to: float | None = None,
    ) -> None:
        n = self.steps(seconds)
        s = _min_jerk(n)
        start = self.wrist.copy()
        w = start + s[:, None] * (target - start)
        w[:, 2] += arc * np.sin(np.pi * s)
        q = np.repeat(self.quat[None], n, 0) if quat is None else quat_slerp(self.quat, quat, s)
        lean = None
        if lean_to is not None:
            lean = self.lean + s * (lean_to - self.lean)
        hip = self._hip(n, lean)
        if lean_to is not None:
            self.lean = lean_to
        self._append(hip, w, q)

    def turn(self, to_yaw: float) -> None:
        d = float(wrap_angle(to_yaw - self.yaw))
        if abs(d) < 1e-6:
            return
        frac = _trapezoid(abs(d), self.style.turn_speed, self.style.accel_time, self.fps)
        n = frac.shape[0]
        yaw = self.yaw + frac * d
        wb = rot_z(-self.yaw, self.wrist - np.array([self.x, self.y, 0.0]))
        qb = quat_mul(quat_from_yaw(-self.yaw), self.quat)
        hip = self._hip(n)
        hip[:, 3] = yaw
        hip[:, 0] = self.x + self.lean * np.cos(yaw)
        hip[:, 1] = self.y + self.lean * np.sin(yaw)
        w = self.body_to_world(wb, yaw)
        q = quat_mul(quat_from_yaw(yaw), qb)
        self._append(hip, w, q)
        self.yaw = float(wrap_angle(to_yaw))

    def walk(self, goal_xy: np.ndarray, goal_yaw: float) -> None:
        st = self.style
        delta = np.asarray(goal_xy, dtype=float) - np.array([self.x, self.y])
        dist = float(np.linalg.norm(delta))
        heading = float(np.arctan2(delta[1], delta[0])) if dist > 1e-6 else self.yaw
        if abs(wrap_angle(heading - self.yaw)) > 0.35 and dist > 0.3:
            self.turn(heading)
        frac = _trapezoid(dist, st.walk_speed, st.accel_time, self.fps)
        n = frac.shape[0]
        v = min(st.walk_speed, dist / max(st.accel_time, 1e-6))
        speed = np.diff(np.concatenate([[0.0], frac])) * dist * self.fps
        start_xy = np.array([self.x, self.y])
        xy = start_xy[None] + frac[:, None] * delta[None]
        blend = np.clip((frac - 0.55) / 0.45, 0, 1)
        blend = blend * blend * (3 - 2 * blend)
        yaw0 = self.yaw
        dyaw_start = float(wrap_angle(heading - yaw0))
        yaw = yaw0 + dyaw_start * np.clip(frac / 0.2, 0, 1) + blend * float(wrap_angle(goal_yaw - heading))
        step_f = 1.8
        gait = speed / max(v, 1e-9)
        tt = (self.frame + np.arange(n)) / self.fps
        bob = 0.015 * np.sin(2 * np.pi * step_f * tt) * gait
        lateral = 0.02 * np.sin(np.pi * step_f * tt) * gait
        hip = np.empty((n, 4))
        hip[:, 0] = xy[:, 0] - lateral * np.sin(yaw) + self.lean * np.cos(yaw)
        hip[:, 1] = xy[:, 1] + lateral * np.cos(yaw) + self.lean * np.sin(yaw)
        hip[:, 2] = st.hip_height + bob
        hip[:, 3] = yaw
        wb = rot_z(-yaw0, self.wrist - np.array([self.x, self.y, 0.0]))
        qb = quat_mul(quat_from_yaw(-yaw0), self.quat)
        swing = 0.0 if self.held is not None else st.arm_swing
        wb_t = np.repeat(wb[None], n, 0)
        wb_t[:, 0] += swing * np.sin(np.pi * step_f * tt) * gait
        wb_t[:, 2] += 0.5 * bob
        w = rot_z(yaw, wb_t)
        w[:, :2] += xy
        q = quat_mul(quat_from_yaw(yaw), qb)
        self._append(hip, w, q)
        self.x, self.y, self.yaw = float(goal_xy[0]), float(goal_xy[1]), float(hip[-1, 3])

    def oscillate(self, axis: np.ndarray, amplitude: float, strokes: int, period: float) -> None:
        n = self.steps(strokes * period)
        t = np.arange(1, n + 1) / self.fps
        w = self.wrist[None] + np.outer(amplitude * np.sin(2 * np.pi * t / period), axis)
        self._append(self._hip(n), w, np.repeat(self.quat[None], n, 0))

    def pull(self, distance: float, seconds: float) -> None:
        assert self.held is not None
        obj = self.objects[self.held]
        n = self.steps(seconds)
        s = _min_jerk(n)
        opening = obj.opening + s * distance
        w = self.wrist[None] + np.outer(s * distance, obj.front)
        lean = self.lean - 0.15 * s * distance  # the body follows the pull a little
        hip = self._hip(n, lean)
        self.lean = float(lean[-1])
        self._append(hip, w, np.repeat(self.quat[None], n, 0), opening=opening)

    def grasp(self, name: str) -> None:
        self.held = self.index(name)
        obj = self.objects[self.held]
        self.offset = obj.center - self.wrist if not obj.articulated else np.zeros(3)

    def release(self) -> None:
        self.held = None

    # -- ground-truth actions --------------------------------------------------------------------
    def record(self, label: Label, action: Callable[[], None]) -> None:
        start = self.frame
        held = None if self.held is None else self.objects[self.held].name
        action()
        if label.verb is Verb.REACH_FOR_AND_GRASP:
            held = label.objects[0]
        self.gt.append(
            ParsedSegment(
                label.segment_type, label, start, self.frame, source="ground_truth", contact_object=held
            )
        )

    def approach(self, point: np.ndarray, front_yaw: float, standoff: float) -> tuple[np.ndarray, float]:
        """Standing pose facing ``point`` from the side ``front_yaw`` points to, ``standoff`` m away."""
        f = np.array([np.cos(front_yaw), np.sin(front_yaw)])
        return point[:2] + standoff * f, float(wrap_angle(front_yaw + np.pi))

    def navigate(self, label: Label, point: np.ndarray, front_yaw: float, standoff: float = 0.55) -> None:
        xy, yaw = self.approach(point, front_yaw, standoff)
        self.record(label, lambda: self.walk(xy, yaw))

    def pause(self) -> None:
        """A short random standstill; it belongs to the stationary segment it starts."""
        self.idle(self.style.pause * self.rng.uniform(0.3, 1.0))

    def reach_and_grasp(self, name: str, point: np.ndarray, quat_body: np.ndarray = _SIDE_Q) -> None:
        q = quat_mul(quat_from_yaw(self.yaw), quat_body)

        def act() -> None:
            self.pause()
            self.move_wrist(point, self.style.reach_time, q, arc=0.06, lean_to=self.style.lean)

        self.record(Label(Verb.REACH_FOR_AND_GRASP, (name,)), act)
        self.grasp(name)

    def pick(self, name: str, lift: float = 0.12, carry: bool = True) -> None:
        mt = self.style.manipulation_time

        def act() -> None:
            self.move_wrist(self.wrist + np.array([0, 0, lift]), 0.6 * mt)
            if carry:
                self.move_wrist(self.body_to_world(_CARRY), 0.8 * mt, lean_to=0.0)
                self.idle(self.style.pause * self.rng.uniform(0.2, 0.6))

        self.record(Label(Verb.PICK, (name,)), act)

    def place(self, name: str, receptacle: str, point: np.ndarray, pause: bool = True) -> None:
        """Move the held object's center to ``point`` and let go."""
        mt = self.style.manipulation_time

        def act() -> None:
            if pause:
                self.pause()
            target = point - self.offset
            self.move_wrist(target + np.array([0, 0, 0.08]), 1.0 * mt, arc=0.05, lean_to=self.style.lean)
            self.move_wrist(target, 0.5 * mt)

        self.record(Label(Verb.PLACE, (name, receptacle)), act)
        self.release()

    def retract(self) -> None:
        self.move_wrist(self.body_to_world(_REST), 1.0 * self.style.manipulation_time, lean_to=0.0)

    def articulate(self, name: str, distance: float) -> None:
        verb = Verb.OPEN if distance > 0 else Verb.CLOSE
        self.record(Label(verb, (name,)), lambda: self.pull(distance, 1.3 * self.style.manipulation_time))
        self.release()

    def wipe(self, surface: str, tool: str, contact_point: np.ndarray, axis: np.ndarray) -> None:
        def act() -> None:
            self.pause()
            self.move_wrist(
                contact_point - self.offset, 0.9 * self.style.manipulation_time, lean_to=self.style.lean
            )
            self.oscillate(axis, 0.18, 3, 0.9 * self.style.manipulation_time)

        self.record(Label(Verb.WIPE, (surface, tool)), act)

    # -- result ----------------------------------------------------------------------------------
    def track(self, metadata: dict[str, str | int | float | bool]) -> HumanTrack:
        hip = np.concatenate(self.hip)
        n = hip.shape[0]
        return HumanTrack(
            timestamps=np.arange(n) / self.fps,
            hip=hip,
            wrist=np.concatenate([np.concatenate(self.wpos), np.concatenate(self.wquat)], axis=1),
            contact=np.concatenate(self.contact),
            contact_object=np.concatenate(self.cobj),
            object_names=tuple(o.name for o in self.objects),
            object_categories=tuple(o.category for o in self.objects),
            object_articulated=np.array([o.articulated for o in self.objects]),
            object_positions=np.concatenate(self.opos, axis=1),
            object_part_positions=np.concatenate(self.ppos, axis=1),
            object_extents=np.stack([o.aabb() for o in self.objects]),
            fps=self.fps,
            metadata=metadata,
            ground_truth=tuple(self.gt),
        )


# -------------------------------------------------------------------------------------------------
# scenes and scripts
# -------------------------------------------------------------------------------------------------
def _table(rng: np.random.Generator, center_xy: np.ndarray, yaw: float, name: str = "table") -> _Obj:
    return _Obj(name, "table", np.array([center_xy[0], center_xy[1], 0.375]), np.array([0.7, 1.2, 0.75]), yaw)


def _on_table(table: _Obj, rng: np.random.Generator, name: str, category: str, height: float = 0.10) -> _Obj:
    p = table.local(0.35 - rng.uniform(0.10, 0.18), rng.uniform(-0.35, 0.35), 0.375 + height / 2)
    return _Obj(name, category, p, np.array([0.08, 0.08, height]), table.yaw)


def _place_far(
    rng: np.random.Generator, origin: np.ndarray, lo: float, hi: float
) -> tuple[np.ndarray, float]:
    """A point ``lo``-``hi`` m from ``origin`` and a front yaw facing roughly back toward it."""
    bearing = rng.uniform(-np.pi, np.pi)
    r = rng.uniform(lo, hi)
    p = origin + r * np.array([np.cos(bearing), np.sin(bearing)])
    return p, float(wrap_angle(bearing + np.pi + rng.uniform(-0.5, 0.5)))


def _start(rng: np.random.Generator, near: np.ndarray) -> tuple[float, float, float]:
    p, _ = _place_far(rng, near, 2.0, 3.0)
    return float(p[0]), float(p[1]), float(rng.uniform(-np.pi, np.pi))


def _script_shelving(p: _Performer, rng: np.random.Generator) -> None:
    table, cup, shelf = p.objects[0], p.objects[1], p.objects[2]
    p.idle(0.5)
    p.navigate(Label(Verb.NAVIGATE_TO, ("cup",)), cup.center, table.yaw)
    p.reach_and_grasp("cup", cup.center + 0.05 * table.front)
    p.pick("cup")
    target = shelf.local(0.05, rng.uniform(-0.2, 0.2), 0.3 + cup.size[2] / 2)
    p.navigate(Label(Verb.NAVIGATE_WITH, ("cup", "shelf")), target, shelf.yaw, standoff=0.6)
    p.place("cup", "shelf", target)
    p.retract()
    p.idle(0.6)


def _scene_shelving(rng: np.random.Generator) -> tuple[list[_Obj], tuple[float, float, float]]:
    table = _table(rng, rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi))
    cup = _on_table(table, rng, "cup", "cup")
    sp, syaw = _place_far(rng, table.center[:2], 2.5, 4.0)
    shelf = _Obj("shelf", "shelf", np.array([sp[0], sp[1], 0.8]), np.array([0.3, 0.8, 1.6]), syaw)
    side = 1.0 if rng.random() < 0.5 else -1.0
    sink_c = shelf.local(0.1, side * 0.75, 0.0)
    sink = _Obj("sink", "sink", np.array([sink_c[0], sink_c[1], 0.45]), np.array([0.5, 0.6, 0.9]), syaw)
    return [table, cup, shelf, sink], _start(rng, table.center[:2])


def _script_boxing(p: _Performer, rng: np.random.Generator) -> None:
    table, cup, box = p.objects[0], p.objects[1], p.objects[2]
    p.idle(0.5)
    p.navigate(Label(Verb.NAVIGATE_TO, ("cup",)), cup.center, table.yaw)
    p.reach_and_grasp("cup", cup.center + 0.05 * table.front)
    p.pick("cup", lift=0.15, carry=False)
    target = box.center + np.array([0.0, 0.0, -box.size[2] / 2 + cup.size[2] / 2 + 0.01])
    p.place("cup", "box", target, pause=False)  # the place starts where the transport starts
    p.retract()
    p.idle(0.6)


def _scene_boxing(rng: np.random.Generator) -> tuple[list[_Obj], tuple[float, float, float]]:
    table = _table(rng, rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi))
    lat = rng.uniform(-0.3, 0.3)
    cup = _Obj("cup", "cup", table.local(0.2, lat, 0.375 + 0.05), np.array([0.08, 0.08, 0.10]), table.yaw)
    off = 0.3 if lat < 0 else -0.3
    box = _Obj(
        "box", "box", table.local(0.05, lat + off, 0.375 + 0.075), np.array([0.25, 0.25, 0.15]), table.yaw
    )
    return [table, cup, box], _start(rng, table.center[:2])


def _script_drawer(p: _Performer, rng: np.random.Generator) -> None:
    table, cup, drawer = p.objects[0], p.objects[1], p.objects[2]
    assert drawer.part is not None
    p.idle(0.5)
    p.navigate(Label(Verb.NAVIGATE_TO, ("drawer",)), drawer.part, drawer.yaw, standoff=0.6)
    p.reach_and_grasp("drawer", drawer.part_position(0.0), _HANDLE_Q)
    p.articulate("drawer", 0.3)
    p.retract()
    p.idle(0.3)
    p.navigate(Label(Verb.NAVIGATE_TO, ("cup",)), cup.center, table.yaw)
    p.reach_and_grasp("cup", cup.center + 0.05 * table.front)
    p.pick("cup")
    inside = drawer.local(0.3 - 0.02, 0.0, 0.05) + np.array([0, 0, 0.0])
    p.navigate(
        Label(Verb.NAVIGATE_WITH, ("cup", "drawer")), drawer.part_position(0.3), drawer.yaw, standoff=0.5
    )
    p.place("cup", "drawer", inside)
    handle = drawer.part_position(drawer.opening)
    p.reach_and_grasp("drawer", handle, _HANDLE_Q)
    p.articulate("drawer", -0.3)
    p.retract()
    p.idle(0.6)


def _scene_drawer(rng: np.random.Generator) -> tuple[list[_Obj], tuple[float, float, float]]:
    table = _table(rng, rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi))
    cup = _on_table(table, rng, "cup", "cup")
    dp, dyaw = _place_far(rng, table.center[:2], 2.5, 3.5)
    drawer = _Obj(
        "drawer", "drawer", np.array([dp[0], dp[1], 0.45]), np.array([0.5, 0.6, 0.9]), dyaw, articulated=True
    )
    drawer.part = drawer.local(0.28, 0.0, 0.25)
    sink_c = drawer.local(0.0, 0.7 if rng.random() < 0.5 else -0.7, 0.0)
    sink = _Obj("sink", "sink", np.array([sink_c[0], sink_c[1], 0.45]), np.array([0.5, 0.6, 0.9]), dyaw)
    return [table, cup, drawer, sink], _start(rng, table.center[:2])


def _script_whiteboard(p: _Performer, rng: np.random.Generator) -> None:
    table, eraser, board, tray = p.objects[0], p.objects[1], p.objects[2], p.objects[3]
    p.idle(0.5)
    p.navigate(Label(Verb.NAVIGATE_TO, ("eraser",)), eraser.center, table.yaw)
    p.reach_and_grasp("eraser", eraser.center + 0.04 * table.front)
    p.pick("eraser")
    spot = board.local(0.05, rng.uniform(-0.2, 0.2), rng.uniform(-0.1, 0.2))
    p.navigate(Label(Verb.NAVIGATE_WITH, ("eraser", "whiteboard")), spot, board.yaw, standoff=0.55)
    p.wipe("whiteboard", "eraser", spot, board.side)
    p.place("eraser", "tray", tray.center + np.array([0, 0, 0.03]))
    p.retract()
    p.idle(0.6)


def _scene_whiteboard(rng: np.random.Generator) -> tuple[list[_Obj], tuple[float, float, float]]:
    table = _table(rng, rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi))
    eraser = _on_table(table, rng, "eraser", "eraser", height=0.05)
    bp, byaw = _place_far(rng, table.center[:2], 2.5, 3.5)
    board = _Obj("whiteboard", "whiteboard", np.array([bp[0], bp[1], 1.4]), np.array([0.04, 1.4, 0.9]), byaw)
    tray_c = board.local(0.06, 0.0, -0.5)
    tray = _Obj("tray", "tray", tray_c, np.array([0.1, 1.0, 0.04]), byaw)
    return [table, eraser, board, tray], _start(rng, table.center[:2])


_SCENARIOS: dict[
    str,
    tuple[
        Callable[[np.random.Generator], tuple[list[_Obj], tuple[float, float, float]]],
        Callable[[_Performer, np.random.Generator], None],
    ],
] = {
    "shelving": (_scene_shelving, _script_shelving),
    "boxing": (_scene_boxing, _script_boxing),
    "store_in_drawer": (_scene_drawer, _script_drawer),
    "erase_whiteboard": (_scene_whiteboard, _script_whiteboard),
}


def transform_track(track: HumanTrack, yaw: float, offset: tuple[float, float] | np.ndarray) -> HumanTrack:
    """The same demonstration seen in another floor frame: rotate W by ``yaw`` about z, then shift.

    Models a different camera placement. Extents become the axis-aligned box of the rotated box.
    """
    off = np.array([offset[0], offset[1], 0.0])
    hip = track.hip.copy()
    hip[:, :3] = rot_z(yaw, hip[:, :3]) + off
    hip[:, 3] = wrap_angle(hip[:, 3] + yaw)
    wrist = track.wrist.copy()
    wrist[:, :3] = rot_z(yaw, wrist[:, :3]) + off
    wrist[:, 3:] = quat_mul(quat_from_yaw(yaw), wrist[:, 3:])
    pos = rot_z(yaw, track.object_positions) + off
    parts = None if track.object_part_positions is None else rot_z(yaw, track.object_part_positions) + off
    ext = track.object_extents
    if ext is not None:
        c, s = abs(np.cos(yaw)), abs(np.sin(yaw))
        ext = np.stack([c * ext[:, 0] + s * ext[:, 1], s * ext[:, 0] + c * ext[:, 1], ext[:, 2]], axis=1)
    return track.replace(
        hip=hip, wrist=wrist, object_positions=pos, object_part_positions=parts, object_extents=ext
    )


def render_keyframes(track: HumanTrack, every_s: float, size: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """Schematic top-down RGB keyframes (K, size, size, 3) uint8 and their frame indices (K,).

    Objects are grey squares, the hip a blue dot, the wrist red (green while in contact). Enough for
    wiring tests of image-based labellers; not a photo.
    """
    step = max(1, int(round(every_s * track.fps)))
    idx = np.arange(0, track.num_frames, step)
    pts = np.concatenate(
        [track.hip[:, :2], track.wrist[:, :2], np.nan_to_num(track.object_positions[:, :, :2].reshape(-1, 2))]
    )
    lo = pts.min(axis=0) - 0.5
    span = float(max(np.max(pts.max(axis=0) + 0.5 - lo), 1e-3))

    def pix(xy: np.ndarray) -> tuple[int, int]:
        u = np.clip(((xy - lo) / span * (size - 1)).astype(int), 0, size - 1)
        return int(size - 1 - u[1]), int(u[0])

    imgs = np.full((len(idx), size, size, 3), 230, dtype=np.uint8)
    for k, f in enumerate(idx):
        for i in range(track.num_objects):
            p = track.object_positions[i, f, :2]
            if np.all(np.isfinite(p)):
                r, c = pix(p)
                imgs[k, max(0, r - 2) : r + 3, max(0, c - 2) : c + 3] = (90 + 20 * (i % 5), 90, 90)
        r, c = pix(track.hip[f, :2])
        imgs[k, max(0, r - 1) : r + 2, max(0, c - 1) : c + 2] = (30, 60, 220)
        r, c = pix(track.wrist[f, :2])
        imgs[k, r, c] = (40, 200, 40) if track.contact[f] > 0.5 else (220, 40, 40)
    return imgs, idx.astype(np.int64)


def generate_demo(
    task: str = "shelving",
    style: str | DemonstratorStyle = "steady",
    seed: int = 0,
    noise: TrackNoise | None = None,
    camera_yaw: float = 0.0,
    camera_offset: tuple[float, float] = (0.0, 0.0),
    fps: float = 30.0,
    keyframe_every_s: float | None = None,
) -> HumanTrack:
    """One synthetic demonstration with its ground truth in ``track.ground_truth``.

    Args:
        task: one of :data:`TASKS`.
        style: a name in :data:`STYLES` or a :class:`DemonstratorStyle`.
        seed: layout, pauses and (``seed + 1``) the noise draw.
        noise: tracker-like corruption (clean if None).
        camera_yaw, camera_offset: a different floor frame (see :func:`transform_track`).
        fps: frame rate.
        keyframe_every_s: add schematic keyframes at this interval (see :func:`render_keyframes`).
    """
    if task not in _SCENARIOS:
        raise ValueError(f"unknown synthetic task {task!r}; choose one of {list(TASKS)}")
    st = STYLES[style] if isinstance(style, str) else style
    rng = np.random.default_rng(seed)
    scene_fn, script = _SCENARIOS[task]
    objects, (x, y, yaw) = scene_fn(rng)
    p = _Performer(objects=objects, style=st, fps=fps, x=x, y=y, yaw=yaw, rng=rng)
    script(p, rng)
    meta: dict[str, str | int | float | bool] = {
        "task": task,
        "style": st.name,
        "layout": f"{task}/seed{seed}",
        "seed": int(seed),
        "generator": "safemimic.video.synthetic",
        "camera_yaw": float(camera_yaw),
    }
    track = p.track(meta)
    if camera_yaw or camera_offset[0] or camera_offset[1]:
        track = transform_track(track, camera_yaw, camera_offset)
    if noise is not None:
        track = noise.apply(track, seed + 1)
    if keyframe_every_s:
        imgs, idx = render_keyframes(track, keyframe_every_s)
        track = track.replace(keyframes=imgs, keyframe_indices=idx)
    return track
