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


def test_an_odds_cap_without_the_capped_reading_is_refused(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """``raw`` and ``prior`` never read the cap: giving one is a mistake to name, not to ignore."""
    verbs = (
        ["run", "--task", "boxing"],
        ["benchmark", "--tasks", "boxing", "--methods", "safemimic"],
        ["demo", "--out", str(tmp_path / "demo")],
    )
    for verb in verbs:
        for calibration in ([], ["--sqf-calibration", "prior"]):
            assert main([*verb, *calibration, "--sqf-odds-cap", "3"]) == 2
            assert "add --sqf-calibration capped" in capsys.readouterr().err
    assert not (tmp_path / "demo").exists()  # refused before the demo made anything


def test_load_risk_reads_the_shipped_checkpoint_capped() -> None:
    import numpy as np

    from safemimic.evaluation.risk_loader import load_risk
    from safemimic.safety.calibration import PriorCorrected

    risk = load_risk(calibration="capped", cap=5.0)
    assert isinstance(risk, PriorCorrected)
    assert np.all(risk.ratio >= 1.0) and risk.ratio.max() > 1.0  # the rare modes are read at the cap
    np.testing.assert_allclose(load_risk(calibration="capped", cap=np.inf).ratio, 1.0)
    np.testing.assert_allclose(load_risk(calibration="capped").ratio, risk.ratio)  # the default cap is 5


def test_benchmark_refuses_zero_workers(capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["benchmark", "--tasks", "boxing", "--methods", "direct_no_sqf", "--workers", "0"]) == 2
    assert "--workers must be at least 1" in capsys.readouterr().err


def test_run_takes_a_policy_memory(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """`safemimic run --memory`: the segments the memory knows use it; bad memories are one-line errors."""
    import json

    import numpy as np

    from safemimic.memory.dataset import MemoryRecord
    from safemimic.memory.experiment import ExperimentConfig, train_from_records
    from safemimic.memory.model import HashEncoder, MemoryConfig
    from safemimic.memory.train import MemoryTrainConfig

    cloud = np.random.default_rng(0).normal(size=(64, 3)).astype(np.float32)
    rec = MemoryRecord(
        cloud,
        "boxing: reach_for_and_grasp(package)",
        "grasp",
        np.r_[0.5, -0.2, 0.65, 1, 0, 0, 0],
        np.zeros((0, 10)),
    )
    cfg = ExperimentConfig(
        model=MemoryConfig(num_points=16, point_widths=(16,), text_width=8, head_widths=(16,), horizon=2),
        train=MemoryTrainConfig(steps=2),
    )
    train_from_records([rec], HashEncoder(), tmp_path / "m.pt", cfg, progress=False)
    args = ["run", "--task", "boxing", "--method", "explore_no_sqf", "--seed", "3", "--memory"]
    assert main([*args, str(tmp_path / "m.pt"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["memory_segments"] == ["1:reach_for_and_grasp(package)"]
    for argv, why in (
        ([*args, str(tmp_path / "absent.pt")], "no such memory checkpoint"),
        (
            ["run", "--task", "boxing", "--method", "direct_sqf", "--memory", str(tmp_path / "m.pt")],
            "serves an explorer",
        ),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert why in err and len(err.splitlines()) == 1
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    assert main([*args, str(tmp_path / "bad.pt")]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
