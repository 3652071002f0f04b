"""Training data of the policy memory: successful segments of exploration traces.

A :class:`MemoryRecord` is one successful segment: the point cloud the robot saw when the segment
started, the segment's text, and what succeeded: the grasp pose (grasping segments) or the executed
actions that were not undone (navigation / manipulation segments).

Traces (``Trace.save``) hold no clouds, so the caller captures observations during the run with a
:class:`SegmentStartRecorder` (pass it as the explorer's ``recorder``, and wrap the goals with
:meth:`SegmentStartRecorder.wrap_goals` so grasping segments are seen too), then builds records with
:func:`records_from_trace`. Records are stored in an ``.npz`` file (:func:`save_records`).
"""

from __future__ import annotations

import json
import re
import zipfile
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from safemimic.exploration.explorer import GRASPING, NAVIGATION, SegmentGoal
from safemimic.exploration.grasp_modes import GraspCandidate
from safemimic.exploration.trace import Trace
from safemimic.world.observation import Observation

RECORDS_FORMAT = "safemimic-memory-records"
RECORDS_VERSION = 1
RECORD_POINTS = 1024  # points stored per record (resampled from the valid points of the observation)
GRASP, MOTION = "grasp", "motion"

_INDEX = re.compile(r"^\s*\d+\s*:\s*")


def segment_text(task: str, goal_name: str) -> str:
    """The language description the memory is keyed by: ``"<task>: <goal>"`` without the segment index,
    e.g. ``segment_text("boxing", "1:reach_for_and_grasp(package)")``
    -> ``"boxing: reach_for_and_grasp(package)"``."""
    goal = _INDEX.sub("", goal_name).strip()
    return f"{task}: {goal}" if task else goal


def segment_texts(task: str, names: Sequence[str]) -> list[str]:
    """:func:`segment_text` of each name; a goal repeated in a task gets `` #2``, `` #3``... appended."""
    seen: dict[str, int] = {}
    out = []
    for n in names:
        t = segment_text(task, n)
        seen[t] = seen.get(t, 0) + 1
        out.append(t if seen[t] == 1 else f"{t} #{seen[t]}")
    return out


@dataclass(frozen=True)
class MemoryRecord:
    """One successful segment. Frames: robot base frame at the segment start.

    Attributes:
        cloud: (N, 3) float32 scene points, m.
        text: the segment's description (:func:`segment_text`).
        kind: ``grasp`` (``grasp`` set) or ``motion`` (``actions`` set).
        grasp: (7,) tool pose of the grasp that held (xyz, quaternion wxyz), or None.
        actions: (T, 10) the segment's executed actions that were not undone, in order (T may be 0).
        source: where it came from (trace file / task / seed), for people.
    """

    cloud: np.ndarray
    text: str
    kind: str
    grasp: np.ndarray | None
    actions: np.ndarray
    source: str = ""

    def __post_init__(self) -> None:
        cloud = np.asarray(self.cloud, dtype=np.float32)
        if cloud.ndim != 2 or cloud.shape[1] != 3 or cloud.shape[0] < 1:
            raise ValueError(f"a record's cloud is (N, 3) with N >= 1, got {cloud.shape}")
        if self.kind not in (GRASP, MOTION):
            raise ValueError(f"record kind is {GRASP!r} or {MOTION!r}, got {self.kind!r}")
        if self.kind == GRASP and self.grasp is None:
            raise ValueError("a grasp record needs its grasp pose (7,)")
        grasp = None if self.grasp is None else np.asarray(self.grasp, dtype=np.float64).reshape(7)
        actions = np.asarray(self.actions, dtype=np.float64).reshape(-1, 10)
        object.__setattr__(self, "cloud", cloud)
        object.__setattr__(self, "grasp", grasp)
        object.__setattr__(self, "actions", actions)


# -- trace -> what succeeded ----------------------------------------------------------------------------


@dataclass
class SegmentSuccess:
    """What a trace says about one segment at the end of the run."""

    index: int
    kind: str  # GRASP | MOTION
    success: bool
    grasp: np.ndarray | None = None  # (7,) the grasp in effect at the end
    actions: np.ndarray = field(default_factory=lambda: np.zeros((0, 10)))  # (T, 10) not undone
    times: tuple[int, ...] = ()  # (T,) trace time ``t`` of each action's execute event


TraceLike = Trace | Mapping[str, Any] | Sequence[Mapping[str, Any]]


def trace_events(trace: TraceLike) -> list[Mapping[str, Any]]:
    """The events of a :class:`Trace`, of a trace dict (``{"events": [...]}``, as saved) or of a list."""
    if isinstance(trace, Trace):
        return list(trace.events)
    if isinstance(trace, Mapping):
        if "events" not in trace:
            raise ValueError(f"a trace dict has an 'events' list; got keys {sorted(trace)}")
        return list(trace["events"])
    return list(trace)


def extract_segments(trace: TraceLike) -> dict[int, SegmentSuccess]:
    """Per segment index: its final success and its surviving actions / grasp.

    Walks the execute events like the explorer's stack: a forward execution is pushed; an inverse one
    pops the last forward execution (it must be in the same segment and be its exact inverse); so steps
    undone by single-step backtracking and by backtracks to a grasp disappear. A motion segment's
    success is its last ``segment`` event; a grasping segment succeeded if its last ``grasp_mode``
    event held and the grasp was not undone afterwards.

    Raises:
        ValueError: the events are inconsistent (an inverse with nothing to undo, or not the inverse of
            the last step), which means the trace is damaged or not from :class:`Explorer`.
    """
    ((_, state),) = deque(_replay(trace_events(trace)), maxlen=1)  # the walk's last item: the whole trace
    return state()


def _replay(
    events: Sequence[Mapping[str, Any]],
) -> Iterator[tuple[int, Callable[[], dict[int, SegmentSuccess]]]]:
    """The walk of :func:`extract_segments`, one pass: after each ``segment`` / ``grasp_mode`` event
    ``k`` it yields ``(k, state)``, where ``state()`` is what :func:`extract_segments` would say of
    ``events[: k + 1]`` (call it before advancing); then ``(len(events), state)`` for the whole list."""
    stack: list[tuple[int, str, np.ndarray | None, int]] = []  # (segment, kind, action, event t)
    last_motion: dict[int, bool] = {}
    grasp_pose: dict[int, np.ndarray | None] = {}
    grasp_mark: dict[int, int] = {}  # stack length when the holding grasp's close completed

    def state() -> dict[int, SegmentSuccess]:
        out: dict[int, SegmentSuccess] = {}
        for i, ok in last_motion.items():
            kept = [(a, t) for s, k, a, t in stack if s == i and k == "action" and a is not None]
            out[i] = SegmentSuccess(
                i,
                MOTION,
                ok,
                actions=np.asarray([a for a, _ in kept]).reshape(-1, 10),
                times=tuple(int(t) for _, t in kept),
            )
        for i, pose in grasp_pose.items():
            out[i] = SegmentSuccess(i, GRASP, pose is not None and i in grasp_mark, grasp=pose)
        return dict(sorted(out.items()))

    for n, ev in enumerate(events):
        typ, seg = ev.get("type"), int(ev.get("segment", -1))
        if typ == "grasp_mode":
            ok = ev.get("result") == "holding"
            grasp_pose[seg] = np.asarray(ev["pose"], dtype=np.float64) if ok else None
            if ok:
                grasp_mark[seg] = len(stack)  # its executions (open, move, approach, close) follow
            yield n, state
        elif typ == "segment":
            last_motion[seg] = bool(ev.get("success"))
            yield n, state
        elif typ == "execute":
            action = None if ev.get("action") is None else np.asarray(ev["action"], dtype=np.float64)
            if not ev.get("inverse"):
                stack.append((seg, str(ev.get("kind")), action, ev["t"]))
                continue
            if not stack:
                raise ValueError(f"trace event {ev.get('t')}: an inverse execution with nothing to undo")
            s_seg, s_kind, s_act, _ = stack.pop()
            if s_kind != ev.get("kind") or (
                s_act is not None and action is not None and not np.allclose(s_act, -action, atol=1e-9)
            ):
                raise ValueError(
                    f"trace event {ev.get('t')}: inverse {ev.get('kind')} {action} does not undo the last "
                    f"step ({s_kind} {s_act} of segment {s_seg}); the trace is damaged"
                )
            for (
                k
            ) in last_motion:  # a reached segment whose steps (or earlier ones) are undone no longer holds
                if k >= s_seg:
                    last_motion[k] = False
            for g, mark in list(grasp_mark.items()):
                if len(stack) <= mark:  # unwound to before the grasp's executions: the grasp was undone
                    grasp_pose[g] = None
                    del grasp_mark[g]
    yield len(events), state


def post_grasp_scope(kinds: Sequence[str], grasp_index: int) -> list[int]:
    """Indices of the manipulation segments that follow grasp ``grasp_index`` up to (not including) the
    next grasping or navigation segment: where a wrong grasp shows (the pick's lift, the handle's pull).
    ``kinds`` holds each segment's ``SegmentGoal.kind``.

    A drive with the object (``navigate_with``) ends the scope: what follows it (a place) is tested by
    the carry and the place as much as by the grasp, and a grasp target counting it would charge the
    memory for getting further (``runs/memory9``: boxing's memory run reached the place, 26 of its 39
    actions, where the run without memory stopped at the drive)."""
    out = []
    for j in range(grasp_index + 1, len(kinds)):
        if kinds[j] in (GRASPING, NAVIGATION):
            break
        out.append(j)
    return out


# -- capturing observations during a run ----------------------------------------------------------------


class Capture(NamedTuple):
    """One observation a :class:`SegmentStartRecorder` kept."""

    t: int  # trace time of the last event seen when it was captured (-1: before any)
    observation: Observation  # what the robot saw then (points in the robot base frame at that moment)


class SegmentStartRecorder:
    """Explorer ``recorder`` keeping the observation at the start of each segment's latest attempt.

    Motion segments: the observation of the ``candidates`` event at depth 0 (the explorer passes it
    before executing anything in that attempt). Grasping segments: the explorer has no recorder callback
    before a grasp, so :meth:`wrap_goals` wraps each grasping goal's ``grasp_prior`` to capture the
    observation the explorer hands it at the segment start (the wrapped prior is still used).

    ``observations`` holds each segment's latest start observation; ``history`` every attempt's, tagged
    with the trace time ``t`` of the last event seen at capture, so :func:`records_from_trace` can take
    the start of an attempt that succeeded and was undone later (a lift whose carry then failed).

    ``inner`` (e.g. a ``RerunRecorder``) receives every callback too.
    """

    def __init__(self, inner: Any = None) -> None:
        self.inner = inner
        self.observations: dict[int, Observation] = {}
        self.history: dict[int, list[Capture]] = {}
        self._t = -1  # trace time of the last event seen

    def _keep(self, segment: int, obs: Observation) -> None:
        self.observations[segment] = obs
        # records use the downsampled cloud only: the history drops a dense grasp view's full-resolution
        # points (10^4-10^5 per view), which would otherwise pile up over a run's attempts
        lean = replace(obs, raw_points=None, raw_segmentation=None, raw_geoms=None)
        self.history.setdefault(segment, []).append(Capture(self._t, lean))

    def on_candidates(self, event: dict[str, Any], obs: Observation) -> None:
        self._t = int(event.get("t", self._t))
        if int(event.get("depth", -1)) == 0:
            self._keep(int(event["segment"]), obs)
        if self.inner is not None:
            self.inner.on_candidates(event, obs)

    def on_event(self, event: dict[str, Any]) -> None:
        self._t = int(event.get("t", self._t))
        if self.inner is not None:
            self.inner.on_event(event)

    def wrap_goals(self, goals: Sequence[SegmentGoal]) -> list[SegmentGoal]:
        """Goals whose grasping segments report their start observation to this recorder."""
        out = []
        for i, g in enumerate(goals):
            out.append(replace(g, grasp_prior=self._capture(i, g.grasp_prior)) if g.kind == GRASPING else g)
        return out

    def _capture(
        self, index: int, prior: Callable[[Any], GraspCandidate | None] | None
    ) -> Callable[[Any], GraspCandidate | None]:
        def grasp_prior(obs: Any) -> GraspCandidate | None:
            self._keep(index, obs)
            return prior(obs) if prior is not None else None

        return grasp_prior


def cloud_of(obs: Observation, num_points: int = RECORD_POINTS, seed: int = 0) -> np.ndarray:
    """(num_points, 3) float32: the observation's valid points, subsampled or repeated (seeded)."""
    n = max(int(obs.points_valid), 0)
    pts = np.asarray(obs.points[:n], dtype=np.float32)
    if n == 0:
        raise ValueError("the observation has no valid points: the memory needs a point cloud")
    rng = np.random.default_rng(seed)
    idx = rng.choice(n, size=num_points, replace=n < num_points)
    return pts[idx]


def _start_time(events: Sequence[Mapping[str, Any]], index: int, kind: str) -> int:
    """Trace time at which the last attempt of segment ``index`` in ``events`` started: its holding
    ``grasp_mode`` event (grasps) or its depth-0 ``candidates`` event (motions); -1 if none."""
    for ev in reversed(events):
        if int(ev.get("segment", -1)) != index:
            continue
        if kind == GRASP and ev.get("type") == "grasp_mode" and ev.get("result") == "holding":
            return int(ev["t"])
        if kind == MOTION and ev.get("type") == "candidates" and int(ev.get("depth", -1)) == 0:
            return int(ev["t"])
    return -1


def _observation_before(history: Sequence[Capture], t: int, kind: str) -> Observation | None:
    """The latest captured observation of an attempt that started at trace time ``t``: a grasp's is
    captured before its ``grasp_mode`` events (tag < t), a motion's at its ``candidates`` event (tag = t)."""
    ok = [obs for tag, obs in history if (tag < t if kind == GRASP else tag <= t)]
    return ok[-1] if ok else None


def _holds(i: int, state: Mapping[int, SegmentSuccess], kinds: Sequence[str] | None) -> bool:
    """Segment ``i`` succeeded in ``state``; a grasp (with ``kinds``) only with its post-grasp scope."""
    if i not in state or not state[i].success:
        return False
    if state[i].kind == GRASP and kinds is not None:
        return all(j in state and state[j].success for j in post_grasp_scope(kinds, i))
    return True


@dataclass(frozen=True)
class FirstSuccess:
    """The first moment a segment held (see :func:`first_success`)."""

    segment: SegmentSuccess  # what held then (grasp pose / surviving actions)
    state: Mapping[int, SegmentSuccess]  # every segment's state at that moment
    started: int  # trace time at which that attempt started (its grasp_mode / depth-0 candidates event)
    events: int  # how many trace events lead up to it, the attempt's own executions included


def first_success(trace: TraceLike, index: int, kinds: Sequence[str] | None = None) -> FirstSuccess | None:
    """The first moment segment ``index`` held (a grasp, given ``kinds``: with its post-grasp scope),
    even if it was undone later, or None if it never did.

    A grasp with nothing to prove it (an empty scope, or no ``kinds``) holds at its ``grasp_mode``
    event, whose motions (transit, approach, close) are traced after it; ``events`` then runs to the end
    of those executions."""
    events = trace_events(trace)
    for k, snapshot in _replay(events):  # one pass: the state after each segment / grasp_mode event
        if k == len(events):
            break
        state = snapshot()
        if _holds(index, state, kinds):
            prefix = events[: k + 1]
            end = k + 1
            if events[k].get("type") == "grasp_mode":
                while end < len(events) and events[end].get("type") in ("execute", "look"):
                    end += 1
            seg = state[index]
            return FirstSuccess(seg, state, _start_time(prefix, index, seg.kind), end)
    return None


def records_from_trace(
    trace: Trace | Mapping[str, Any],
    observations: Mapping[int, Observation],
    texts: Sequence[str],
    segments: Iterable[int] | None = None,
    kinds: Sequence[str] | None = None,
    num_points: int = RECORD_POINTS,
    seed: int = 0,
    source: str = "",
    history: Mapping[int, Sequence[Capture]] | None = None,
) -> list[MemoryRecord]:
    """Records of the successful segments of ``trace``.

    Args:
        observations: segment index -> observation at its start (from a :class:`SegmentStartRecorder`).
        texts: each segment's text (``segment_texts(task, [g.name for g in goals])``).
        segments: only these indices (default: every successful segment).
        kinds: each segment's ``SegmentGoal.kind``; when given, a grasp counts as successful only if every
            segment of its post-grasp scope (:func:`post_grasp_scope`) succeeded, i.e. the grasp led on.
        history: every attempt's start observation (``SegmentStartRecorder.history``). When given, a
            segment that succeeded (a grasp: with its post-grasp scope) and was undone later, e.g. by a
            backtrack to the grasp after a failed carry, is recorded as it was when it first succeeded,
            with the observation of that attempt's start.
    Raises:
        ValueError: a wanted successful segment has no observation (capture it with the recorder).
    """
    events = trace_events(trace)
    found = extract_segments({"events": events})
    wanted = set(found) if segments is None else set(segments)
    chosen: dict[int, tuple[SegmentSuccess, Observation | None]] = {}
    for i in sorted(wanted):
        if i in chosen:
            continue
        if _holds(i, found, kinds):
            chosen[i] = (found[i], observations.get(i))
        elif history is not None and i in history:
            first = first_success(events, i, kinds)
            if first is None:
                continue
            # a grasp's scope motions come from the same moment (the lift that proved this grasp)
            scope = post_grasp_scope(kinds, i) if first.segment.kind == GRASP and kinds is not None else []
            prefix = events[: first.events]
            for j in [i, *scope]:
                if j != i and (j not in wanted or j in chosen or j not in history):
                    continue
                seg = first.state[j]
                started = first.started if j == i else _start_time(prefix, j, seg.kind)
                obs = _observation_before(history[j], started, seg.kind)
                if obs is not None:  # (none captured: a salvage, so no record rather than an error)
                    chosen[j] = (seg, obs)
    out: list[MemoryRecord] = []
    for i, (s, obs) in sorted(chosen.items()):
        if i >= len(texts):
            raise ValueError(f"segment {i} has no text: pass one text per segment ({len(texts)} given)")
        if obs is None:
            raise ValueError(
                f"segment {i} ({texts[i]}) succeeded but no observation was captured at its start; pass a "
                "SegmentStartRecorder as the explorer's recorder and run recorder.wrap_goals(goals)"
            )
        out.append(
            MemoryRecord(
                cloud=cloud_of(obs, num_points, seed + i),
                text=texts[i],
                kind=s.kind,
                grasp=s.grasp if s.kind == GRASP else None,
                actions=s.actions if s.kind == MOTION else np.zeros((0, 10)),
                source=source,
            )
        )
    return out


# -- storage ------------------------------------------------------------------------------------------


def save_records(path: str | Path, records: Sequence[MemoryRecord]) -> Path:
    """Write ``records`` to an ``.npz`` file (no pickles; clouds must share one point count)."""
    if not records:
        raise ValueError("no records to save: no segment of the traces succeeded")
    n = {r.cloud.shape[0] for r in records}
    if len(n) != 1:
        raise ValueError(
            f"records have clouds of different sizes {sorted(n)}; build them with one num_points"
        )
    t_max = max(r.actions.shape[0] for r in records)
    actions = np.zeros((len(records), max(t_max, 1), 10), dtype=np.float64)
    for k, r in enumerate(records):
        actions[k, : r.actions.shape[0]] = r.actions
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("wb") as f:
        np.savez_compressed(
            f,
            meta=np.array(json.dumps({"format": RECORDS_FORMAT, "version": RECORDS_VERSION})),
            clouds=np.stack([r.cloud for r in records]).astype(np.float32),
            texts=np.array([r.text for r in records]),
            kinds=np.array([r.kind for r in records]),
            grasps=np.stack([r.grasp if r.grasp is not None else np.full(7, np.nan) for r in records]),
            actions=actions,
            lengths=np.array([r.actions.shape[0] for r in records], dtype=np.int64),
            sources=np.array([r.source for r in records]),
        )
    return out


def load_records(path: str | Path) -> list[MemoryRecord]:
    """Read records written by :func:`save_records`.

    Raises:
        ValueError: missing, unreadable or foreign file, or inconsistent arrays (what to fix is said)."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(
            f"{p}: no such records file; `safemimic memory train --tasks T --out DIR` writes one "
            "(DIR/records.npz) from initial runs"
        )
    if not zipfile.is_zipfile(p):  # an .npz is a zip archive; np.load's own message talks of pickles
        raise ValueError(f"{p}: not a .npz records file (not a zip archive); give DIR/records.npz of a run")
    try:
        with np.load(p, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError) as exc:
        raise ValueError(f"{p}: not a readable .npz records file ({exc})") from exc
    need = ("meta", "clouds", "texts", "kinds", "grasps", "actions", "lengths")
    missing = [k for k in need if k not in data]
    if missing:
        raise ValueError(f"{p}: not a safemimic memory records file (lacks {missing})")
    meta = json.loads(str(data["meta"]))
    if meta.get("format") != RECORDS_FORMAT or meta.get("version") != RECORDS_VERSION:
        raise ValueError(
            f"{p}: records of format {meta}, this code reads {RECORDS_FORMAT} v{RECORDS_VERSION}"
        )
    r = len(data["texts"])
    if any(len(data[k]) != r for k in need[1:]):
        raise ValueError(f"{p}: arrays of different lengths; the file is damaged, rebuild it")
    sources = data.get("sources", np.array([""] * r))
    out = []
    for k in range(r):
        kind = str(data["kinds"][k])
        g = data["grasps"][k]
        out.append(
            MemoryRecord(
                cloud=data["clouds"][k],
                text=str(data["texts"][k]),
                kind=kind,
                grasp=None if kind != GRASP or np.isnan(g).any() else g,
                actions=data["actions"][k, : int(data["lengths"][k])],
                source=str(sources[k]),
            )
        )
    return out
