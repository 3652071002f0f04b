from __future__ import annotations

from safemimic.video.accuracy import CONDITIONS, evaluate, robustness_cases, score_segments, task_demo_cases
from safemimic.video.segment import Label, ParsedSegment, SegmentType, Verb
from safemimic.video.synthetic import generate_demo

NAV = Label(Verb.NAVIGATE_TO, ("cup",))
GRASP = Label(Verb.REACH_FOR_AND_GRASP, ("cup",))


def _s(label: Label, a: int, b: int) -> ParsedSegment:
    return ParsedSegment(label.segment_type, label, a, b)


def test_score_segments_checks_labels_and_boundaries() -> None:
    truth = [_s(NAV, 0, 100), _s(GRASP, 100, 150)]
    res, extra = score_segments([_s(NAV, 5, 95), _s(GRASP, 95, 150)], truth, 10)
    assert [r.correct for r in res] == [True, True] and extra == 0
    res, _ = score_segments([_s(NAV, 30, 95), _s(GRASP, 95, 150)], truth, 10)
    assert not res[0].correct and "start off by +30" in res[0].reason
    wrong = _s(Label(Verb.NAVIGATE_TO, ("sink",)), 0, 100)
    res, extra = score_segments([wrong, _s(GRASP, 100, 150), _s(NAV, 150, 160)], truth, 10)
    assert "objects" in res[0].reason and res[1].correct and extra == 1
    res, _ = score_segments([], truth, 10)
    assert [r.reason for r in res] == ["missing", "missing"]
    assert ParsedSegment(SegmentType.GRASPING, GRASP, 0, 1).type is SegmentType.GRASPING


def test_evaluate_accepts_tracks_pairs_and_cases() -> None:
    t = generate_demo("boxing", "steady", seed=0)
    assert t.ground_truth is not None
    table = evaluate([t, (t, t.ground_truth)])
    assert table.rows[0].tracks == 2 and table.percent() == 100.0
    cases = robustness_cases(trials_per_level=1, seed=1)
    assert len(cases) == sum(len(v) for v in CONDITIONS.values())
    table = evaluate(cases)
    text = table.format()
    for factor in CONDITIONS:
        assert factor in text
    assert table.tolerance_frames == 15 and 0.0 <= table.percent() <= 100.0
    assert {r["factor"] for r in table.to_dict()["totals"]} == set(CONDITIONS)


def test_task_demo_cases_cover_every_level_with_motion_ground_truth() -> None:
    cases = task_demo_cases(trials_per_level=1, seed=0, tasks=("fill_pot",))
    assert len(cases) == sum(len(v) for v in CONDITIONS.values())
    assert all(c.name.startswith("fill_pot/") for c in cases)
    camera = [c for c in cases if c.factor == "camera angle"]
    assert any(abs(c.track.hip[0, 3]) > 1e-3 or abs(c.track.hip[0, 0]) > 0.2 for c in camera)
    table = evaluate(cases)
    assert {r.level for r in table.rows} == {lv for v in CONDITIONS.values() for lv in v}
    assert table.percent() >= 90.0, table.failures
