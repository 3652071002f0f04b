"""Trace -> records: forward / inverse cancellation, grasp backtracks, storage, the recorder."""

from pathlib import Path

import numpy as np
import pytest

from safemimic.exploration import ExplorationConfig, Explorer, PredicateSuccess, SegmentGoal, Trace
from safemimic.exploration.explorer import ExplorationResult
from safemimic.memory.dataset import (
    Capture,
    SegmentStartRecorder,
    extract_segments,
    first_success,
    load_records,
    records_from_trace,
    save_records,
    segment_text,
    segment_texts,
)
from safemimic.memory.experiment import (
    exploration_by_segment,
    grasp_executions_by_segment,
    reached_segments,
    target_exploration,
)
from safemimic.world.action import Action
from tests.exploration.toy import ToyGrasps, ToyRisk, ToyRobot


def a(*v: float) -> list[float]:
    x = [0.0] * 10
    x[: len(v)] = v
    return x


def neg(v: list[float]) -> list[float]:
    return [-x for x in v]


GRIP_OPEN, GRIP_CLOSE = a(0, 0, 0, 0, 0, 0, 0, 0, 0, 1), a(0, 0, 0, 0, 0, 0, 0, 0, 0, -1)
P0 = [0.5, 0.0, 0.7, 1.0, 0.0, 0.0, 0.0]
P1 = [0.5, 0.1, 0.8, 0.0, 1.0, 0.0, 0.0]


def hand_trace() -> Trace:
    """nav (one step backtracked), grasp mode 0, manip fails -> back to the grasp, mode 1, manip succeeds."""
    t = Trace(meta={"task": "toy"})

    def ex(seg: int, action: list[float] | None, inverse: bool = False, kind: str = "action") -> None:
        t.add("execute", segment=seg, kind=kind, action=action, inverse=inverse, q_safe=None, ee=None)

    a1, a2, a3 = a(0, 0, 0, 0, 0, 0, 0.3), a(0, 0, 0, 0, 0, 0, 0.2, 0.1), a(0, 0, 0, 0, 0, 0, 0.25, -0.1)
    t.add("candidates", segment=0, depth=0, candidates=[])
    ex(0, a1)
    t.add("candidates", segment=0, depth=1, candidates=[])
    ex(0, a2)
    t.add("backtrack", segment=0, to="step", reason="no safe continuation")
    ex(0, neg(a2), inverse=True)
    ex(0, a3)
    t.add("segment", segment=0, name="0:navigate_to(box)", success=True, actions=4)
    t.add("grasp_mode", segment=1, mode=0, pose=P0, approach=[1, 0, 0], result="holding")
    ex(1, None, kind="joints")
    approach = a(0.12)
    ex(1, approach)
    ex(1, GRIP_CLOSE)
    b1, b2, b3 = a(0, 0, 0.1), a(0.02, 0, 0.1), a(0, 0.03, 0.05, 0.1)
    t.add("candidates", segment=2, depth=0, candidates=[])
    ex(2, b1)
    t.add("segment", segment=2, name="2:pick(box)", success=False, actions=1)
    t.add("backtrack", segment=2, to="grasp", reason="back to 1:grasp(box)")
    ex(1, neg(b1), inverse=True)
    ex(1, neg(GRIP_CLOSE), inverse=True)
    ex(1, neg(approach), inverse=True)
    ex(1, None, inverse=True, kind="joints")
    t.add("grasp_mode", segment=1, mode=1, pose=P1, approach=[0, 0, -1], result="holding")
    ex(1, None, kind="joints")
    ex(1, approach)
    ex(1, GRIP_CLOSE)
    t.add("candidates", segment=2, depth=0, candidates=[])
    ex(2, b2)
    t.add("candidates", segment=2, depth=1, candidates=[])
    ex(2, b3)
    t.add("segment", segment=2, name="2:pick(box)", success=True, actions=2)
    return t


def test_extraction_cancels_undone_steps_and_grasps() -> None:
    found = extract_segments(hand_trace())
    assert [(i, s.kind, s.success) for i, s in found.items()] == [
        (0, "motion", True),
        (1, "grasp", True),
        (2, "motion", True),
    ]
    np.testing.assert_allclose(found[0].actions[:, 6:8], [[0.3, 0.0], [0.25, -0.1]])  # a2 was undone
    assert found[1].grasp is not None
    np.testing.assert_allclose(found[1].grasp, P1)  # mode 0 was undone by the backtrack to the grasp
    np.testing.assert_allclose(found[2].actions[:, 0:4], [[0.02, 0, 0.1, 0], [0, 0.03, 0.05, 0.1]])
    assert exploration_by_segment(hand_trace()) == {0: 3, 2: 3}  # forward safe_explore steps only
    # each grasp attempt's transit, approach and close; the unwind of mode 0 does not count
    assert grasp_executions_by_segment(hand_trace()) == {1: 6}
    assert reached_segments(hand_trace()) == {0, 1, 2}
    kinds = ["navigation", "grasping", "manipulation"]
    # the grasp target's cost: both attempts (3 motions each) and the pick's 3 explored actions
    cost = target_exploration(hand_trace(), 1, [1, 2], kinds)
    assert (cost.grasp, cost.motion, cost.success) == (6, 3, True)
    assert cost.floor == 3 + 2  # mode 1's transit, approach and close, and the pick's two kept steps
    # a later backtrack to the grasp and a missed retry add nothing: the count stops at first success
    t = hand_trace()
    t.add("backtrack", segment=3, to="grasp", reason="back to 1:grasp(box)")
    t.add("grasp_mode", segment=1, mode=2, pose=P0, approach=[1, 0, 0], result="missed")
    t.add("execute", segment=1, kind="joints", action=None, inverse=False, q_safe=None, ee=None)
    assert target_exploration(t, 1, [1, 2], kinds) == cost
    assert grasp_executions_by_segment(t) == {1: 7}
    # a trajectory target: the pick's 3 explored actions, of which the 2 of the last attempt were kept
    traj = target_exploration(hand_trace(), 2, [2], kinds)
    assert (traj.grasp, traj.motion, traj.floor, traj.success) == (0, 3, 2, True)
    # never held: no floor; the whole run is counted
    cut = hand_trace()
    cut.events = cut.events[:-1]  # without the pick's final success
    never = target_exploration(cut, 1, [1, 2], kinds)
    assert (never.success, never.floor, never.grasp, never.motion) == (False, None, 6, 3)
    with pytest.raises(ValueError, match="not in its scope"):
        target_exploration(hand_trace(), 1, [2], kinds)


def test_first_success_events_end_where_the_success_is_proven() -> None:
    t = hand_trace()
    kinds = ["navigation", "grasping", "manipulation"]
    last = len(t.events)  # the pick's success is the last event
    pick = first_success(t, 2, kinds)
    assert pick is not None and pick.events == last and pick.segment.success
    grasp = first_success(t, 1, kinds)  # the grasp is proven by the same lift (mode 1's attempt)
    assert grasp is not None and grasp.events == last
    assert grasp.started == max(e["t"] for e in t.events if e["type"] == "grasp_mode")
    # with nothing to prove it, a grasp holds at its grasp_mode event; its motions follow that event
    bare = first_success(t, 1, None)
    k = next(i for i, e in enumerate(t.events) if e["type"] == "grasp_mode")
    assert bare is not None and bare.events == k + 4  # the event and the transit, approach and close
    assert first_success(t.events[:k], 1, None) is None
    as_dict = first_success({"events": t.events}, 2, kinds)  # a trace loaded from JSON
    assert as_dict is not None and (as_dict.events, as_dict.started) == (pick.events, pick.started)
    with pytest.raises(ValueError, match="'events' list"):
        first_success({"t": t.events}, 2, kinds)


def test_success_undone_later_is_not_a_success_and_bad_inverse_raises() -> None:
    t = hand_trace()
    t.events = [e for e in t.events if e["t"] <= 19]  # stop right after the unwind of the first grasp
    found = extract_segments(t)
    assert found[0].success and not found[1].success and not found[2].success
    bad = hand_trace()
    bad.events[5]["action"] = a(0.1)  # the inverse no longer undoes the step before it
    with pytest.raises(ValueError, match="does not undo"):
        extract_segments(bad)


def toy_grasp_and_lift() -> tuple[ExplorationResult, Trace, SegmentStartRecorder, list[SegmentGoal]]:
    """A real Explorer run on the toy: grasp mode 0 fails, mode 1 holds, then the lift succeeds."""
    robot = ToyRobot()
    goal = PredicateSuccess(
        {"0:grasp(x)": lambda: robot.held_mode >= 0, "1:lift(x)": lambda: robot.pos[2] >= 0.09}
    )
    goals = [
        SegmentGoal("0:grasp(x)", "grasping", target_body=7, human_approach=np.array([1.0, 0, 0])),
        SegmentGoal("1:lift(x)", "manipulation", actions=(Action.ee([0, 0, 0.1]),)),
    ]
    rec = SegmentStartRecorder()
    goals = rec.wrap_goals(goals)
    trace = Trace()
    ex = Explorer(robot, ToyRisk(robot, forbid_mode=0), goal, ExplorationConfig(), trace=trace, recorder=rec)
    ex.grasp_sampler = ToyGrasps()  # type: ignore[assignment]
    return ex.run(goals), trace, rec, goals


def test_records_from_explorer_run_roundtrip(tmp_path: Path) -> None:
    """A real Explorer run on the toy: grasp mode 0 fails, mode 1 succeeds; records and counts agree."""
    res, trace, rec, goals = toy_grasp_and_lift()
    assert res.success and sorted(rec.observations) == [0, 1]
    assert sum(exploration_by_segment(trace).values()) == res.explored_actions
    texts = segment_texts("toy", [g.name for g in goals])
    assert texts == ["toy: grasp(x)", "toy: lift(x)"] and segment_text("", "3:a") == "a"
    recs = records_from_trace(trace, rec.observations, texts, kinds=[g.kind for g in goals], num_points=16)
    assert [r.kind for r in recs] == ["grasp", "motion"]
    assert recs[0].grasp is not None and abs(recs[0].grasp[0] - 0.1) < 1e-9  # mode 1 (x encodes the mode)
    np.testing.assert_allclose(recs[1].actions[-1, :3], [0, 0, 0.1])
    trace.save(tmp_path / "t.json")
    again = records_from_trace(Trace.load(tmp_path / "t.json"), rec.observations, texts, num_points=16)
    assert len(again) == 2
    save_records(tmp_path / "r.npz", recs)
    back = load_records(tmp_path / "r.npz")
    assert [r.text for r in back] == texts and back[0].grasp is not None and back[1].grasp is None
    np.testing.assert_allclose(back[1].actions, recs[1].actions)
    with pytest.raises(ValueError, match="no observation was captured"):
        records_from_trace(trace, {}, texts)
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=r"not a .npz records file \(not a zip archive\)"):
        load_records(tmp_path / "bad.npz")


def test_a_success_undone_later_is_recorded_from_its_own_attempt() -> None:
    """A grasp and lift that succeeded, then were unwound by a later backtrack (a failed carry, say):
    with the recorder's history the records are those of the moment it held, with that attempt's cloud."""
    import dataclasses

    res, trace, rec, goals = toy_grasp_and_lift()
    assert res.success
    texts, kinds = segment_texts("toy", [g.name for g in goals]), [g.kind for g in goals]
    held = records_from_trace(trace, rec.observations, texts, kinds=kinds, num_points=16)
    assert [r.kind for r in held] == ["grasp", "motion"]
    # a later backtrack unwinds the lift and the grasp, then the grasp segment starts again elsewhere
    start = max(e["t"] for e in trace.events if e["type"] == "grasp_mode")
    forward = [e for e in trace.events if e["type"] == "execute" and e["t"] > start and not e["inverse"]]
    trace.add("backtrack", segment=1, to="grasp", reason="back to 0:grasp(x)")
    for e in reversed(forward):
        act = None if e["action"] is None else neg(e["action"])
        trace.add(
            "execute", segment=e["segment"], kind=e["kind"], action=act, inverse=True, q_safe=None, ee=None
        )
    later = dataclasses.replace(rec.observations[0], points=rec.observations[0].points + 5.0)
    rec.on_event(trace.events[-1])
    goals[0].grasp_prior(later)  # type: ignore[misc]  # the grasp segment's next start sees another cloud
    assert records_from_trace(trace, rec.observations, texts, kinds=kinds, num_points=16) == []
    # an earlier capture of each segment too (tagged before everything), with a cloud of its own
    for entries in rec.history.values():
        first_obs = entries[0].observation
        entries.insert(0, Capture(-5, dataclasses.replace(first_obs, points=first_obs.points - 7.0)))
    again = records_from_trace(
        trace, rec.observations, texts, kinds=kinds, num_points=16, history=rec.history
    )
    assert [r.kind for r in again] == ["grasp", "motion"]
    for a_, b_ in zip(held, again, strict=True):
        # the attempt's own start: neither the earlier capture (-7) nor the later view (+5)
        np.testing.assert_array_equal(a_.cloud, b_.cloud)
        np.testing.assert_allclose(a_.actions, b_.actions)
    assert again[0].grasp is not None and held[0].grasp is not None
    np.testing.assert_allclose(again[0].grasp, held[0].grasp)
