"""The main job runs end to end on the shipped checkpoint and writes its trace and Rerun file."""

from pathlib import Path

from safemimic.cli.main import main
from safemimic.exploration.trace import Trace


def test_demo_end_to_end(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["demo", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "boxing / safemimic" in out and "final success" in out
    trace = Trace.load(tmp_path / "trace.json")
    assert trace.of_type("execute") and trace.of_type("grasp_mode")
    assert (tmp_path / "demo.rrd").stat().st_size > 10_000


def test_run_rejects_unknown_task(capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["run", "--task", "juggling"]) == 2
    assert "unknown task" in capsys.readouterr().err


def test_run_with_the_safety_model_writes_a_trace(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """`safemimic run` loads the shipped SQF (and its calibration flag) for the methods that use it."""
    out = tmp_path / "trace.json"
    args = ["run", "--task", "boxing", "--method", "direct_sqf", "--seed", "3", "--trace", str(out)]
    assert main([*args, "--sqf-calibration", "prior"]) == 0
    assert "boxing / direct_sqf / seed 3" in capsys.readouterr().out
    assert Trace.load(out).of_type("segment")


def test_run_rejects_bad_variants_with_one_line(capsys) -> None:  # type: ignore[no-untyped-def]
    for extra, why in (
        (["--style", "nostyle"], "unknown style"),
        (["--layout", "bookshelf"], "has no layouts"),
    ):
        assert main(["run", "--task", "boxing", *extra]) == 2
        assert why in capsys.readouterr().err
    assert main(["run", "--task", "shelving", "--layout", "nolayout"]) == 2
    assert "unknown layout" in capsys.readouterr().err


def test_a_bad_odds_cap_is_refused_before_anything_runs(capsys) -> None:  # type: ignore[no-untyped-def]
    for verb in (["run", "--task", "boxing"], ["benchmark", "--tasks", "boxing", "--methods", "safemimic"]):
        assert main([*verb, "--sqf-calibration", "capped", "--sqf-odds-cap", "0.5"]) == 2
        assert "odds cap must be >= 1" in capsys.readouterr().err


def test_load_risk_reads_the_shipped_checkpoint_capped() -> None:
    import numpy as np

    from safemimic.evaluation.risk_loader import load_risk
    from safemimic.safety.calibration import PriorCorrected

    risk = load_risk(calibration="capped", cap=5.0)
    assert isinstance(risk, PriorCorrected)
    assert np.all(risk.ratio >= 1.0) and risk.ratio.max() > 1.0  # the rare modes are read at the cap
    np.testing.assert_allclose(load_risk(calibration="capped", cap=np.inf).ratio, 1.0)


def test_benchmark_refuses_zero_workers(capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["benchmark", "--tasks", "boxing", "--methods", "direct_no_sqf", "--workers", "0"]) == 2
    assert "--workers must be at least 1" in capsys.readouterr().err
