"""The trace schema: event types, required fields, save/load and clear errors."""

from pathlib import Path

import numpy as np
import pytest

from safemimic.exploration import ExplorationConfig, Explorer, PredicateSuccess, SegmentGoal, Trace
from safemimic.exploration.trace import EVENT_TYPES
from safemimic.world.action import Action
from tests.exploration.toy import ToyGrasps, ToyRisk, ToyRobot

REQUIRED = {
    "candidates": {"segment", "depth", "candidates"},
    "execute": {"segment", "kind", "action", "inverse", "q_safe", "ee", "real_failures"},
    "backtrack": {"segment", "to", "reason"},
    "grasp_mode": {"segment", "mode", "pose", "approach", "result"},
    "segment": {"segment", "name", "success", "actions"},
}


def test_trace_schema_roundtrip(tmp_path: Path) -> None:
    robot = ToyRobot(walls=[(np.array([0.15, -0.05, -1.0]), np.array([0.25, 0.05, 1.0]))])
    goal = PredicateSuccess({"grasp": lambda: robot.held_mode >= 0, "reach": lambda: robot.pos[0] >= 0.19})
    segs = [
        SegmentGoal("grasp", "grasping", target_body=7),
        SegmentGoal("reach", "manipulation", actions=(Action.ee([0.1, 0, 0]), Action.ee([0.1, 0, 0]))),
    ]
    trace = Trace(meta={"task": "toy"})
    ex = Explorer(robot, ToyRisk(robot), goal, ExplorationConfig(num_samples=6), seed=3, trace=trace)
    ex.grasp_sampler = ToyGrasps()  # type: ignore[assignment]
    ex.run(segs)
    seen = {e["type"] for e in trace.events}
    assert {"candidates", "execute", "grasp_mode", "segment"} <= seen <= set(EVENT_TYPES)
    for e in trace.events:
        assert REQUIRED[e["type"]] <= set(e), e
    for e in trace.of_type("candidates"):
        for c in e["candidates"]:
            assert len(c["action"]) == 10 and len(c["risks"]) == 6 and c["filtered"] == (c["q_safe"] > 0.7)
    path = tmp_path / "t.json"
    trace.save(path)
    back = Trace.load(path)
    assert back.events == trace.events and back.meta == {"task": "toy"}


def test_bad_trace_files(tmp_path: Path) -> None:
    p = tmp_path / "x.json"
    p.write_text("{not json")
    with pytest.raises(ValueError, match="not a readable trace"):
        Trace.load(p)
    p.write_text('{"version": 99, "events": []}')
    with pytest.raises(ValueError, match="version"):
        Trace.load(p)
    with pytest.raises(ValueError, match="unknown trace event"):
        Trace().add("teleport")
