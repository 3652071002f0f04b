"""``safemimic memory``: bad input is one line on stderr and exit 2; train from records works."""

from pathlib import Path

import numpy as np
import pytest

from safemimic.cli.main import main
from safemimic.memory.dataset import MemoryRecord, save_records
from safemimic.memory.policy import PolicyMemory


@pytest.mark.parametrize(
    "argv, message",
    [
        (["memory"], "choose a subcommand"),
        (["memory", "train"], "needs --records"),
        (["memory", "train", "--records", "absent.npz"], "no such records file"),
        (["memory", "eval", "--memory", "absent.pt"], "no such memory checkpoint"),
        (["memory", "eval", "--memory", "absent.pt", "--tasks", "cooking"], "no Q3 targets"),
        (["memory", "eval", "--memory", "m.pt", "--trials", "0"], "at least 1"),
    ],
)
def test_bad_input_exits_2(argv: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_train_from_records(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cloud = np.random.default_rng(0).normal(size=(32, 3)).astype(np.float32)
    rec = MemoryRecord(
        cloud, "t: reach_for_and_grasp(a)", "grasp", np.r_[0.5, 0, 0.7, 1, 0, 0, 0], np.zeros((0, 10))
    )
    save_records(tmp_path / "r.npz", [rec])
    argv = [
        "memory",
        "train",
        "--records",
        str(tmp_path / "r.npz"),
        "--out",
        str(tmp_path / "m"),
        "--steps",
        "3",
        "--text-encoder",
        "hash",
        "--horizon",
        "2",
    ]
    assert main(argv) == 0
    assert PolicyMemory.load(tmp_path / "m" / "memory.pt").knows("t: reach_for_and_grasp(a)", "grasp")
    assert main([*argv[:-4], "--text-encoder", "bert"]) == 2
