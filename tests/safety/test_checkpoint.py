"""Checkpoints: round trip, architecture mismatch, corrupt and foreign files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from safemimic.safety import checkpoint as ck
from safemimic.safety.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from safemimic.safety.model import SafetyEnsemble
from safemimic.safety.train import TrainConfig
from tests.safety.helpers import make_observation, tiny_config


@pytest.fixture
def saved(tmp_path: Path) -> tuple[Path, SafetyEnsemble]:
    torch.manual_seed(0)
    ens = SafetyEnsemble(tiny_config()).eval()
    path = save_checkpoint(
        tmp_path / "sqf.pt", ens, TrainConfig(epochs=3), {"note": "test", "losses": [1.0, 0.5]}
    )
    return path, ens


def _rewrite(path: Path, **changes: object) -> None:
    payload = torch.load(path, weights_only=True)
    payload.update(changes)
    torch.save(payload, path)


def test_roundtrip(saved: tuple[Path, SafetyEnsemble]) -> None:
    path, ens = saved
    loaded = load_checkpoint(path)
    obs = make_observation()
    acts = np.random.default_rng(0).uniform(-0.1, 0.1, (4, 10))
    np.testing.assert_array_equal(loaded.ensemble.risks(obs, acts), ens.risks(obs, acts))
    assert loaded.model_config == ens.config
    assert loaded.train_config == TrainConfig(epochs=3)
    assert loaded.metadata == {"note": "test", "losses": [1.0, 0.5]}
    assert loaded.architecture_hash == ck.architecture_hash(ens)
    assert not loaded.ensemble.training
    assert not any(p.name.startswith(".") for p in path.parent.iterdir())  # no temporary left


def test_architecture_hash_depends_on_config_and_shapes() -> None:
    a = ck.architecture_hash(SafetyEnsemble(tiny_config()))
    assert a == ck.architecture_hash(SafetyEnsemble(tiny_config()))  # not on the weights
    assert a != ck.architecture_hash(SafetyEnsemble(tiny_config(head_mlp=(16,))))


def test_hash_mismatch_says_retrain(
    saved: tuple[Path, SafetyEnsemble], monkeypatch: pytest.MonkeyPatch
) -> None:
    path, _ = saved
    # The network code changed since training: the same config now builds another architecture.
    monkeypatch.setattr(ck, "architecture_hash", lambda ensemble: "0123456789abcdef")
    with pytest.raises(CheckpointError, match="network changed since training.*safemimic train-sqf"):
        load_checkpoint(path)


def test_stored_hash_or_config_mismatch(saved: tuple[Path, SafetyEnsemble]) -> None:
    path, _ = saved
    _rewrite(path, architecture_hash="ffffffffffffffff")
    with pytest.raises(CheckpointError, match="architecture hash ffffffffffffffff"):
        load_checkpoint(path)
    payload = torch.load(path, weights_only=True)
    payload["model_config"]["sa3_mlp"] = [8]
    torch.save(payload, path)
    with pytest.raises(CheckpointError, match=r"unknown fields \['sa3_mlp'\].*train-sqf"):
        load_checkpoint(path)


def test_failure_mode_mismatch(saved: tuple[Path, SafetyEnsemble]) -> None:
    path, _ = saved
    _rewrite(path, failure_modes=["arm_collision"])
    with pytest.raises(CheckpointError, match="failure modes"):
        load_checkpoint(path)


def test_non_finite_weights(saved: tuple[Path, SafetyEnsemble]) -> None:
    path, _ = saved
    payload = torch.load(path, weights_only=True)
    name = next(iter(payload["state_dict"]))
    payload["state_dict"][name] = torch.full_like(payload["state_dict"][name], float("nan"))
    torch.save(payload, path)
    with pytest.raises(CheckpointError, match="non-finite"):
        load_checkpoint(path)


def test_corrupt_truncated_and_foreign_files(saved: tuple[Path, SafetyEnsemble], tmp_path: Path) -> None:
    path, _ = saved
    data = path.read_bytes()
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="truncated or corrupt.*train-sqf"):
        load_checkpoint(truncated)
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"\x00\x01not a checkpoint" * 10)
    with pytest.raises(CheckpointError, match="truncated or corrupt"):
        load_checkpoint(garbage)
    tensor = tmp_path / "tensor.pt"
    torch.save(torch.zeros(3), tensor)
    with pytest.raises(CheckpointError, match="not a safemimic safety Q-function checkpoint"):
        load_checkpoint(tensor)
    obj = tmp_path / "object.pt"
    torch.save({"format": ck.CHECKPOINT_FORMAT, "x": Path("/")}, obj)  # a pickled Python object
    with pytest.raises(CheckpointError, match="safe loading refuses"):
        load_checkpoint(obj)
    with pytest.raises(CheckpointError, match="no such checkpoint"):
        load_checkpoint(tmp_path / "missing.pt")
    _rewrite(path, format_version=99)
    with pytest.raises(CheckpointError, match="format_version 99"):
        load_checkpoint(path)
