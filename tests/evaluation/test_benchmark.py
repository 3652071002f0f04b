"""A one-trial benchmark smoke run writes the results files with the paper's metrics."""

import json
from pathlib import Path

from safemimic.evaluation.benchmark import BenchmarkConfig, run_benchmark, write_outputs


def test_one_trial_benchmark(tmp_path: Path) -> None:
    cfg = BenchmarkConfig(
        tasks=("boxing",), methods=("direct_no_sqf",), trials=1, seed=7, cache=tmp_path / "demos"
    )
    results = run_benchmark(cfg, risk=None)
    write_outputs(results, tmp_path / "out")
    data = json.loads((tmp_path / "out" / "results.json").read_text())
    cell = data["cells"]["boxing"]["direct_no_sqf"]
    for key in (
        "accumulated_success",
        "final_success",
        "executed_actions",
        "unsafe_actions",
        "unsafe_action_rate",
        "caused_unsafe_actions",
        "caused_unsafe_rate",
        "interventions",
        "exploration_count",
        "robot_time_s",
        "wall_time_s",
    ):
        assert key in cell
    assert len(cell["accumulated_success"]) == len(cell["stage_names"]) == 5
    assert cell["executed_actions"] > 0
    assert (tmp_path / "out" / "success.png").stat().st_size > 1000
    assert "Final success" in (tmp_path / "out" / "results.md").read_text()
    assert 0 <= cell["caused_unsafe_actions"] <= cell["unsafe_actions"]
    assert data["overall"]["direct_no_sqf"]["caused_unsafe_rate"] is not None
    assert data["config"]["exploration_overrides"] == {}  # the defaults: nothing ablated
    # results written before failure onsets were recorded: the column reads unknown, not 0
    from safemimic.evaluation.benchmark import markdown, overall

    old = {t: {m: {k: v for k, v in c.items() if not k.startswith("caused")} for m, c in ms.items()}
           for t, ms in data["cells"].items()}  # fmt: skip
    assert overall(old, "direct_no_sqf")["caused_unsafe_rate"] is None
    table = markdown({**data, "cells": old, "overall": {"direct_no_sqf": overall(old, "direct_no_sqf")}})
    assert "| Direct Execution (w/o SQF) | " in table and " | - | " in table


def _no_risk() -> None:
    """The safety model of a worker that runs only baselines without one."""
    return None


def test_parallel_benchmark_gives_the_sequential_results(tmp_path: Path) -> None:
    """Two worker processes give every trial's figures the sequential run gives, in the same order."""
    import dataclasses

    cfg = BenchmarkConfig(
        tasks=("boxing",), methods=("direct_no_sqf",), trials=2, seed=7, cache=tmp_path / "demos"
    )
    seq = run_benchmark(cfg, risk=None)
    par = run_benchmark(dataclasses.replace(cfg, workers=2), risk=None, make_risk=_no_risk)
    drop = ("wall_time_s",)
    strip = [[{k: v for k, v in t.items() if k not in drop} for t in r["trials"]] for r in (seq, par)]
    assert strip[0] == strip[1]
    assert [t["seed"] for t in par["trials"]] == [7, 8]
    assert par["config"]["workers"] == 2


def test_benchmark_config_errors() -> None:
    import pytest

    with pytest.raises(ValueError, match="workers"):
        BenchmarkConfig(tasks=("boxing",), workers=0)
    cfg = BenchmarkConfig(tasks=("boxing",), methods=("direct_no_sqf",), trials=1, workers=2)
    with pytest.raises(ValueError, match="make_risk"):
        run_benchmark(cfg, risk=None)


def test_an_il_baseline_that_does_not_apply_ends_its_cell() -> None:
    """Once a trial of a cell does not count (an IL baseline on a task without Place / Open / Close),
    neither do the cell's later trials, whichever path ran them (here trial 2 of 3 does not apply)."""
    from safemimic.evaluation.benchmark import _cells, _jobs
    from safemimic.evaluation.methods import TrialResult

    cfg = BenchmarkConfig(tasks=("boxing",), methods=("il_all_safe", "direct_no_sqf"), trials=3, seed=0)
    jobs = _jobs(cfg)

    def result(seed: int) -> TrialResult:
        return TrialResult("boxing", "x", seed, ["a"], [True], True, 1, 0, 0, 0, 0.0, 0.0)

    done = [(result(j.seed), not (j.method == "il_all_safe" and j.k == 1)) for j in jobs]
    cells = _cells(jobs, done)
    assert [r.seed for r in cells["boxing"]["il_all_safe"]] == [0]
    assert [r.seed for r in cells["boxing"]["direct_no_sqf"]] == [0, 1, 2]


def test_the_benchmark_cli_takes_exploration_overrides_and_refuses_bad_ones(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    from safemimic.cli.main import main

    base = ["benchmark", "--tasks", "boxing", "--methods", "direct_no_sqf", "--out", str(tmp_path / "b")]
    assert main([*base, "--exploration", '{"risk_tye": 0.05}']) == 2
    assert "unknown fields ['risk_tye']" in capsys.readouterr().err
    assert main([*base, "--exploration", '{"risk_tie": "wide"}']) == 2
    assert "risk_tie must be a number" in capsys.readouterr().err
    # a good one reaches the config that results.json records (as the overrides, nothing else)
    from safemimic.cli.options import dataclass_overrides
    from safemimic.evaluation.benchmark import _overrides
    from safemimic.exploration.config import ExplorationConfig

    cfg = dataclass_overrides(
        ExplorationConfig, '{"risk_tie": 0.05, "hand_step_turns": [0.2]}', "--exploration"
    )
    assert _overrides(cfg, ExplorationConfig()) == {"risk_tie": 0.05, "hand_step_turns": (0.2,)}
