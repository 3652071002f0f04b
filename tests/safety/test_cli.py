"""``safemimic train-sqf`` and ``safemimic eval-sqf`` end to end on a tiny model, and their errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from safemimic.cli.main import main
from safemimic.safety.checkpoint import load_checkpoint
from tests.safety.helpers import TINY, write_synthetic

TINY_JSON = json.dumps(TINY)


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_synthetic(tmp_path_factory.mktemp("cli") / "d.h5", range(12), pairs=4)


def test_train_then_eval(data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ckpt = tmp_path / "out" / "sqf.pt"
    args = ["train-sqf", "--data", str(data), "--out", str(ckpt), "--epochs", "2", "--batch-size", "8"]
    args += ["--heldout-fraction", "0.25", "--model-config", TINY_JSON, "--no-progress", "--seed", "1"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "epoch   2" in out and "held-out metrics" in out and f"wrote {ckpt}" in out
    loaded = load_checkpoint(ckpt)
    assert loaded.train_config is not None and loaded.train_config.epochs == 2
    assert len(loaded.metadata["train_losses"]) == 2

    assert main(["eval-sqf", "--ckpt", str(ckpt), "--data", str(data), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["split"] == "heldout" and report["threshold"] == 0.7
    assert set(report["modes"]) == {"arm_collision", "base_collision", "joint_limit", "force_torque",
                                    "grasp_loss", "object_drop", "any"}  # fmt: skip
    assert report["modes"]["joint_limit"]["auroc"] is None  # undefined, JSON null
    assert report["num_pairs"] < 48  # the held-out episodes only

    assert main(["eval-sqf", "--ckpt", str(ckpt), "--data", str(data), "--split", "all"]) == 0
    text = capsys.readouterr().out
    assert "48 pairs" in text and "arm_collision" in text

    mixed = write_synthetic(tmp_path / "mixed.h5", range(100, 103), pairs=4, family="task:boxing")
    write_synthetic(mixed, range(103, 105), pairs=4, family="task:shelving")
    args = ["eval-sqf", "--ckpt", str(ckpt), "--data", str(mixed), "--split", "all", "--by-family"]
    assert main([*args, "--json"]) == 0
    fams = json.loads(capsys.readouterr().out)["families"]
    assert {f: v["num_pairs"] for f, v in fams.items()} == {"task:boxing": 12, "task:shelving": 8}
    assert set(fams["task:boxing"]["modes"]) == set(report["modes"])
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "task:boxing (12 pairs)" in text and "task:shelving (8 pairs)" in text


def test_train_json(data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ckpt = tmp_path / "sqf.pt"
    args = ["train-sqf", "--data", str(data), "--out", str(ckpt), "--epochs", "1", "--json", "--no-progress"]
    assert main([*args, "--model-config", TINY_JSON]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["train_pairs"] + summary["heldout_pairs"] == 48
    assert len(summary["train_losses"]) == 1 and "any" in summary["heldout_metrics"]
    assert load_checkpoint(ckpt).metadata["heldout_used"] is True


def test_fine_tune_on_two_files_then_eval(
    data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    more = write_synthetic(tmp_path / "more.h5", range(50, 54), pairs=4)
    base, tuned = tmp_path / "base.pt", tmp_path / "tuned.pt"
    common = ["--epochs", "1", "--batch-size", "8", "--no-progress"]
    assert (
        main(["train-sqf", "--data", str(data), "--out", str(base), "--model-config", TINY_JSON, *common])
        == 0
    )
    args = ["train-sqf", "--data", str(data), str(more), "--init", str(base), "--out", str(tuned), *common]
    assert main(args) == 0
    assert "fine-tuning" in capsys.readouterr().out
    meta = load_checkpoint(tuned).metadata
    assert meta["init"] == str(base.resolve()) and len(meta["data"]) == 2
    assert main(["eval-sqf", "--ckpt", str(tuned), "--data", str(more)]) == 0  # a pooled file: no note
    assert "note:" not in capsys.readouterr().err
    assert main([*args[: -len(common)], "--model-config", TINY_JSON, *common]) == 2
    assert "cannot change the architecture" in _err(capsys)


def _err(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


def test_bad_inputs_exit_2(data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = str(tmp_path / "c.pt")
    assert main(["train-sqf", "--data", str(tmp_path / "missing.h5"), "--out", out]) == 2
    assert "no such file" in _err(capsys)
    assert main(["train-sqf", "--data", str(data), "--out", out, "--epochs", "0"]) == 2
    assert "epochs must be >= 1" in _err(capsys)
    assert main(["train-sqf", "--data", str(data), "--out", out, "--model-config", "{bad"]) == 2
    _err(capsys)
    assert main(["train-sqf", "--data", str(data), "--out", out, "--model-config", '{"width": 3}']) == 2
    assert "unknown fields ['width']" in _err(capsys)
    assert main(["train-sqf", "--data", str(data), "--out", str(tmp_path)]) == 2
    assert "is a directory" in _err(capsys)
    not_h5 = tmp_path / "x.h5"
    not_h5.write_text("no")
    assert main(["train-sqf", "--data", str(not_h5), "--out", out]) == 2
    assert "not a readable HDF5 file" in _err(capsys)
    # The default model samples 128 centroids: these 64-point clouds are too small for it.
    assert main(["train-sqf", "--data", str(data), "--out", out]) == 2
    assert "needs >= 128" in _err(capsys)

    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(b"PK\x03\x04 truncated")
    assert main(["eval-sqf", "--ckpt", str(corrupt), "--data", str(data)]) == 2
    assert "train-sqf" in _err(capsys)
    assert main(["eval-sqf", "--ckpt", str(tmp_path / "none.pt"), "--data", str(data)]) == 2
    assert "no such checkpoint" in _err(capsys)


def test_train_sqf_never_writes_over_its_input_or_an_existing_file(
    data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = data.read_bytes()
    common = ["--epochs", "1", "--batch-size", "8", "--model-config", TINY_JSON, "--no-progress"]
    assert main(["train-sqf", "--data", str(data), "--out", str(data), "--overwrite", *common]) == 2
    assert "also an input" in _err(capsys)
    assert data.read_bytes() == before
    mine = tmp_path / "mine.pt"
    mine.write_text("precious")
    assert main(["train-sqf", "--data", str(data), "--out", str(mine), *common]) == 2
    assert "exists" in _err(capsys) and mine.read_text() == "precious"
    assert main(["train-sqf", "--data", str(data), "--out", str(mine), "--overwrite", *common]) == 0
    load_checkpoint(mine)


def test_a_text_file_as_checkpoint_is_a_clear_error(tmp_path: Path) -> None:
    from safemimic.safety.checkpoint import CheckpointError

    for text in ("abc", "hello", "j", "K"):  # each once ended in a different exception inside torch.load
        p = tmp_path / "s.pt"
        p.write_text(text)
        with pytest.raises(CheckpointError, match="unreadable checkpoint"):
            load_checkpoint(p)
