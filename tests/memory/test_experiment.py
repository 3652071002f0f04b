"""The Q3 harness end to end on a toy backend: initial runs -> records -> memory -> evaluation -> figure."""

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from safemimic.exploration import ExplorationConfig, Explorer, PredicateSuccess, SegmentGoal, Trace
from safemimic.memory.augment import AugmentConfig
from safemimic.memory.experiment import ExperimentConfig, Perturbation, Target, run_experiment
from safemimic.memory.model import HashEncoder, MemoryConfig
from safemimic.memory.train import MemoryTrainConfig
from safemimic.world.action import Action
from tests.exploration.toy import ToyGrasps, ToyRisk, ToyRobot


@dataclass
class ToyTrial:
    robot: ToyRobot
    goals: list[SegmentGoal]
    success: PredicateSuccess
    perturbation: Perturbation | None = None


@dataclass
class ToyResult:
    final_success: bool
    explored_actions: int


@dataclass
class ToyBackend:
    """Grasp modes 0 and 1 move freely but never lift (the goal needs mode 2): without memory the
    explorer spends its budget on modes 0 and 1 first."""

    config: ExplorationConfig = field(
        default_factory=lambda: ExplorationConfig(num_samples=3, max_actions_per_mode=8)
    )
    runs: list[tuple[str, int, bool]] = field(default_factory=list)

    def prepare(self, task: str, seed: int, perturbation: Perturbation | None) -> ToyTrial:
        robot = ToyRobot()
        goal = PredicateSuccess(
            {
                "0:reach_for_and_grasp(x)": lambda: robot.held_mode >= 0,
                "1:pick(x)": lambda: robot.held_mode == 2 and robot.pos[2] > 0.05,
            }
        )
        goals = [
            SegmentGoal("0:reach_for_and_grasp(x)", "grasping", target_body=7),
            SegmentGoal(
                "1:pick(x)", "manipulation", actions=tuple(Action.ee([0, 0, 0.03]) for _ in range(3))
            ),
        ]
        return ToyTrial(robot, goals, goal, perturbation)

    def verbs(self, trial: Any) -> list[str]:
        return ["reach_for_and_grasp", "pick"]

    def run(self, trial: Any, seed: int, recorder: Any) -> tuple[ToyResult, Trace]:
        trace = Trace()
        ex = Explorer(
            trial.robot,
            ToyRisk(trial.robot),
            trial.success,
            self.config,
            seed=seed,
            trace=trace,
            recorder=recorder,
        )
        ex.grasp_sampler = ToyGrasps()  # type: ignore[assignment]
        res = ex.run(trial.goals)
        self.runs.append(("run", seed, trial.goals[0].grasp_prior is not None))
        return ToyResult(res.success, res.explored_actions), trace


def test_experiment_harness_on_a_toy(tmp_path: Path) -> None:
    cfg = ExperimentConfig(
        targets=(Target("toy", "toy\npick", "pick", "grasp"),),
        initial_trials=1,
        eval_trials=2,
        snap_grasps=False,
        model=MemoryConfig(num_points=8, point_widths=(16, 32), text_width=16, head_widths=(64,), horizon=4),
        train=MemoryTrainConfig(steps=150, lr=3e-3, batch_size=2, augment=AugmentConfig(0.0, 0.0, 0.0)),
    )
    backend = ToyBackend()
    results = run_experiment(cfg, backend, HashEncoder(), tmp_path)
    for f in ("records.npz", "memory.pt", "results.json", "fig7_memory.png", "initial/toy_s0.json"):
        assert (tmp_path / f).is_file(), f
    # the grasp and the post-grasp motion it led (the memory predicts both)
    assert results["initial_runs"][0]["records"] == ["toy: reach_for_and_grasp(x)", "toy: pick(x)"]
    cell = results["summary"]["toy pick"]
    assert cell["without"]["trials"] == 2 and cell["with"]["memory_used"] == 2
    assert cell["with"]["final_success"] == 1.0
    assert cell["with"]["mean"] < cell["without"]["mean"]  # the learned grasp (mode 2) is tried first
    assert cell["reduction"] > 0.5
    assert cell["paired_trials"] == 2 and cell["with"]["reached"] == [True, True]
    assert cell["with"]["scope_success"] == 1.0
    # failed grasp modes cost robot motions, which the counts include
    assert sum(cell["without"]["grasp_executions"]) > sum(cell["with"]["grasp_executions"])
    assert json.loads((tmp_path / "results.json").read_text())["summary"] == results["summary"]
    assert np.isfinite(cell["without"]["std"])


def test_sim_backend_serves_an_explorer_only() -> None:
    from safemimic.memory.experiment import SimBackend

    assert SimBackend(None, method="explore_no_sqf").method == "explore_no_sqf"
    with pytest.raises(ValueError, match="serves an explorer"):
        SimBackend(None, method="direct_sqf")


def test_scope_ends_at_navigation_and_unreached_trials_are_not_paired() -> None:
    from safemimic.memory.experiment import summarize, target_segments

    verbs = ["navigate_to", "reach_for_and_grasp", "pick", "navigate_with", "place"]
    kinds = ["navigation", "grasping", "manipulation", "navigation", "manipulation"]
    assert target_segments(Target("b", "b", "pick", "grasp"), verbs, kinds) == (1, [1, 2])
    assert target_segments(Target("b", "b", "pick", "trajectory"), verbs, kinds) == (2, [2])
    with pytest.raises(ValueError, match="no 'open' segment"):
        target_segments(Target("b", "b", "open", "grasp"), verbs, kinds)

    def row(seed: int, memory: bool, explored: int, reached: bool = True) -> dict[str, Any]:
        return {
            "target": "b",
            "seed": seed,
            "memory": memory,
            "explored": explored,
            "reached": reached,
            "final_success": False,
        }

    rows = [row(0, False, 10), row(0, True, 4), row(1, False, 0, reached=False), row(1, True, 30)]
    cell = summarize(rows, [Target("b", "b", "pick", "grasp")])["b"]
    assert cell["paired_trials"] == 1 and cell["without"]["mean"] == 10 and cell["with"]["mean"] == 4
    assert cell["with"]["explored"] == [4, 30] and cell["without"]["reached"] == [True, False]
    assert abs(cell["reduction"] - 0.6) < 1e-12
    # rows of an older results file say nothing of reaching or success: unknown, not "no"
    old = [{k: v for k, v in r.items() if k != "reached"} for r in rows]
    cell = summarize(old, [Target("b", "b", "pick", "grasp")])["b"]
    assert cell["paired_trials"] == 2 and cell["with"]["reached"] == [None, None]
    assert cell["with"]["scope_success"] is None and cell["with"]["grasp_executions"] == [None, None]
