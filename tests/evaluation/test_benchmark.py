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
