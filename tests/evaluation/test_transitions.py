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
    carried: bool = False  # the failure only went on from the action before

    @property
    def caused(self) -> bool:
        return self.mode >= 0 and not self.carried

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


def _cands(depth: int, *ks: float, segment: int = 0) -> dict[str, Any]:
    return {
        "type": "candidates",
        "segment": segment,
        "depth": depth,
        "candidates": [{"action": _act(k)} for k in ks],
    }


def _exec(
    k: float, depth: int | None = None, inverse: bool = False, kind: str = "action", segment: int = 0
) -> dict[str, Any]:
    ev = {"type": "execute", "segment": segment, "kind": kind, "action": _act(-k if inverse else k)}
    ev["inverse"] = inverse
    if depth is not None:
        ev["depth"] = depth
    return ev


def test_recorder_keeps_each_executed_candidate_with_the_state_it_was_scored_in() -> None:
    robot, inner = _Robot(), _Inner()
    rec = TransitionRecorder(robot, inner)
    rec.on_candidates(_cands(0, 0.01, 0.02), _Obs(0.0))
    robot.last_safety = _Safety(mode=0)
    rec.on_event(_exec(0.01, 0))  # depth 0, arm collision
    rec.on_candidates(_cands(1, 0.03, 0.04), _Obs(1.0))
    robot.last_safety = _Safety()
    rec.on_event(_exec(0.03, 1))  # depth 1
    rec.on_event(_exec(0.03, inverse=True))  # the undo: not a decision
    robot.last_safety = _Safety(mode=3, carried=True)
    rec.on_event(_exec(0.04, 1))  # depth 1 again, after the undo: its second candidate
    rec.on_event(_exec(0.04, inverse=True))
    rec.on_event(_exec(0.01, inverse=True))
    robot.last_safety = _Safety()
    rec.on_event(_exec(0.02, 0))  # back at depth 0: scored on the first observation
    rec.on_event(_exec(0.05))  # outside the search (a drive's hand lift): no depth, not recorded
    rec.on_event(_exec(0.04))  # a release repeating a candidate's vector, outside the search: not either
    rec.on_event({"type": "execute", "segment": 0, "kind": "joints", "action": None, "inverse": False})
    assert len(rec) == 4
    ep = rec.pairs.episode(7, "task:boxing", {}, False, 4)
    assert ep["action"][:, 0].tolist() == pytest.approx([0.01, 0.03, 0.04, 0.02])
    assert ep["points"][:, 0, 0].tolist() == [0.0, 1.0, 1.0, 0.0]
    assert ep["proprio"][:, 0].tolist() == [0.0, 1.0, 1.0, 0.0]
    assert ep["labels"][:, 0].tolist() == [1, 0, 0, 0] and ep["labels"][:, 3].tolist() == [0, 0, 1, 0]
    assert rec.sibling == [0, 0, 1, 1]
    assert rec.caused == [True, False, False, False]
    assert inner.seen.count("candidates") == 2 and inner.seen.count("execute") == 10


def test_the_search_step_is_matched_by_segment_and_depth() -> None:
    """A candidate repeating another step's vector is stored with its own step's observation; a new
    search at a step replaces that step's candidates."""
    rec = TransitionRecorder(_Robot())
    rec.on_candidates(_cands(0, 0.01, 0.02), _Obs(0.0))
    rec.on_candidates(_cands(1, 0.02), _Obs(1.0))
    rec.on_event(_exec(0.02, 0))  # the same vector as depth 1's: depth 0's state
    rec.on_candidates(_cands(0, 0.03, segment=1), _Obs(2.0))
    rec.on_event(_exec(0.01, 0, segment=1))  # segment 1's depth 0 never offered it
    rec.on_event(_exec(0.03, 0, segment=1))
    rec.on_candidates(_cands(0, 0.04, segment=1), _Obs(3.0))  # that step searched again
    rec.on_event(_exec(0.03, 0, segment=1))
    rec.on_event(_exec(0.04, 0, segment=1))
    ep = rec.pairs.episode(1, "task:boxing", {}, False, 4)
    assert ep["points"][:, 0, 0].tolist() == [0.0, 2.0, 3.0]
    assert ep["action"][:, 0].tolist() == pytest.approx([0.02, 0.03, 0.04])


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
    assert transition_seed("boxing", 0) != transition_seed("boxing", 0, "safemimic")
    params = data.scene_params[0]
    assert params["source"] == "exploration" and params["method"] == "explore_no_sqf"
    assert len(params["sibling"]) == len(params["caused"]) == s.num_pairs and params["sibling"][0] == 0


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
    assert main(["collect", "--out", str(tmp_path / "x.h5"), "--task-scenes", "--trials", "3"]) == 2
    assert "--trials only apply with --task-scenes --task-source exploration" in capsys.readouterr().err
    args = ["collect", "--out", str(tmp_path / "x.h5"), "--task-scenes", "--task-source", "exploration"]
    assert main([*args, "--tasks", "boxen"]) == 2
    assert "unknown tasks ['boxen']" in capsys.readouterr().err
    assert main([*args, "--workers", "1"]) == 2
    assert "drop --workers" in capsys.readouterr().err
    assert not (tmp_path / "x.h5").exists()
