"""Safety-evaluation transitions recorded along the explorer's decisions (``evaluation/transitions.py``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from safemimic.evaluation.transitions import TransitionRecorder, record_explore_transitions, transition_seed
from safemimic.exploration.config import ExplorationConfig


@dataclass
class _Safety:
    mode: int = -1

    def labels(self) -> np.ndarray:
        v = np.zeros(6, dtype=np.uint8)
        if self.mode >= 0:
            v[self.mode] = 1
        return v


@dataclass
class _Robot:
    last_safety: _Safety = field(default_factory=_Safety)


@dataclass
class _Obs:
    tag: float
    points_valid: int = 4

    @property
    def points(self) -> np.ndarray:
        return np.full((4, 3), self.tag, dtype=np.float32)

    def proprio(self) -> np.ndarray:
        return np.full(22, self.tag, dtype=np.float32)


@dataclass
class _Inner:
    seen: list[str] = field(default_factory=list)

    def on_candidates(self, event: dict[str, Any], obs: Any) -> None:
        self.seen.append("candidates")

    def on_event(self, event: dict[str, Any]) -> None:
        self.seen.append(event["type"])


def _act(k: float) -> list[float]:
    return [k, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]


def _cands(depth: int, *ks: float) -> dict[str, Any]:
    return {"type": "candidates", "depth": depth, "candidates": [{"action": _act(k)} for k in ks]}


def _exec(k: float, inverse: bool = False, kind: str = "action") -> dict[str, Any]:
    return {"type": "execute", "kind": kind, "action": _act(-k if inverse else k), "inverse": inverse}


def test_recorder_keeps_each_executed_candidate_with_the_state_it_was_scored_in() -> None:
    robot, inner = _Robot(), _Inner()
    rec = TransitionRecorder(robot, inner)
    rec.on_candidates(_cands(0, 0.01, 0.02), _Obs(0.0))
    robot.last_safety = _Safety(mode=0)
    rec.on_event(_exec(0.01))  # depth 0, arm collision
    rec.on_candidates(_cands(1, 0.03, 0.04), _Obs(1.0))
    robot.last_safety = _Safety()
    rec.on_event(_exec(0.03))  # depth 1
    rec.on_event(_exec(0.03, inverse=True))  # the undo: not a decision
    robot.last_safety = _Safety(mode=3)
    rec.on_event(_exec(0.04))  # depth 1 again, after the undo
    rec.on_event(_exec(0.04, inverse=True))
    rec.on_event(_exec(0.01, inverse=True))
    robot.last_safety = _Safety()
    rec.on_event(_exec(0.02))  # back at depth 0: scored on the first observation
    rec.on_event(_exec(0.05))  # no candidate (a drive's hand lift): not recorded
    rec.on_event({"type": "execute", "kind": "joints", "action": None, "inverse": False})  # a transit
    assert len(rec) == 4
    ep = rec.pairs.episode(7, "task:boxing", {}, False, 4)
    assert ep["action"][:, 0].tolist() == pytest.approx([0.01, 0.03, 0.04, 0.02])
    assert ep["points"][:, 0, 0].tolist() == [0.0, 1.0, 1.0, 0.0]
    assert ep["proprio"][:, 0].tolist() == [0.0, 1.0, 1.0, 0.0]
    assert ep["labels"][:, 0].tolist() == [1, 0, 0, 0] and ep["labels"][:, 3].tolist() == [0, 0, 1, 0]
    assert inner.seen.count("candidates") == 2 and inner.seen.count("execute") == 9


def test_a_new_search_at_a_depth_forgets_the_deeper_ones() -> None:
    rec = TransitionRecorder(_Robot())
    rec.on_candidates(_cands(0, 0.01), _Obs(0.0))
    rec.on_candidates(_cands(1, 0.02), _Obs(1.0))
    rec.on_candidates(_cands(0, 0.03), _Obs(2.0))  # the segment's next attempt starts over
    rec.on_event(_exec(0.02))  # belonged to the forgotten depth-1 search
    rec.on_event(_exec(0.03))
    assert len(rec) == 1
    assert rec.pairs.episode(1, "task:boxing", {}, False, 4)["points"][0, 0, 0] == 2.0


def test_record_writes_one_resumable_episode_per_trial(tmp_path: Path) -> None:
    from safemimic.safety.dataset import SafetyDataset, read_scene_families

    out = tmp_path / "explore.h5"
    seen: list[tuple[str, int, int]] = []
    cfg = ExplorationConfig(max_total_actions=6)  # a few decisions are enough here
    s = record_explore_transitions(out, ["boxing"], [0], config=cfg, progress=lambda *a: seen.append(a))
    assert s.new_episodes == 1 and s.num_episodes == 1 and 1 <= s.num_pairs <= 6
    assert seen == [("boxing", 0, s.num_pairs)]
    assert read_scene_families(out) == {"task:boxing"}
    data = SafetyDataset(out)
    assert len(data) == s.num_pairs and data.labels.shape == (s.num_pairs, 6)
    again = record_explore_transitions(out, ["boxing"], [0], config=cfg)
    assert again.new_episodes == 0 and again.skipped_episodes == 1 and again.num_pairs == s.num_pairs
    assert transition_seed("boxing", 0) != transition_seed("shelving", 0) != transition_seed("boxing", 1)


def test_record_refuses_bad_input(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="choose from explore_no_sqf, safemimic"):
        record_explore_transitions(tmp_path / "a.h5", ["boxing"], [0], method="direct_sqf")
    with pytest.raises(ValueError, match="needs a safety model"):
        record_explore_transitions(tmp_path / "a.h5", ["boxing"], [0], method="safemimic")
    with pytest.raises(ValueError, match="at least one task"):
        record_explore_transitions(tmp_path / "a.h5", [], [0])
    assert not (tmp_path / "a.h5").exists()


def test_cli_task_source_needs_task_scenes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from safemimic.cli.main import main

    assert main(["collect", "--out", str(tmp_path / "x.h5"), "--task-source", "exploration"]) == 2
    assert "add --task-scenes" in capsys.readouterr().err
    args = ["collect", "--out", str(tmp_path / "x.h5"), "--task-scenes", "--task-source", "exploration"]
    assert main([*args, "--tasks", "boxen"]) == 2
    assert "unknown tasks ['boxen']" in capsys.readouterr().err
    assert not (tmp_path / "x.h5").exists()
