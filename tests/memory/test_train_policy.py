"""Tiny train -> checkpoint -> predict; the explorer hooks; fall back to the human where nothing is known."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from safemimic.exploration.explorer import SegmentGoal
from safemimic.memory.augment import AugmentConfig, quat_to_matrix
from safemimic.memory.dataset import MemoryRecord
from safemimic.memory.model import HashEncoder, MemoryConfig, TextEmbedder
from safemimic.memory.policy import PolicyMemory, UnknownSegmentError, apply_memory
from safemimic.memory.train import MemoryCheckpointError, MemoryTrainConfig, save_memory, train_memory
from safemimic.world.action import Action
from safemimic.world.observation import Observation

TINY = MemoryConfig(num_points=32, point_widths=(16, 32), text_width=16, head_widths=(64,), horizon=4)
GRASP_POSE = np.array([0.6, -0.2, 0.75, 0.0, 1.0, 0.0, 0.0])  # approach straight down
OPEN = np.array([[-0.05, 0.0, 0.0] + [0.0] * 7, [-0.05, -0.02, 0.0] + [0.0] * 7])


def obs_of(cloud: np.ndarray) -> Observation:
    n = len(cloud)
    return Observation(
        cloud.astype(np.float32),
        n,
        np.r_[0.5, 0, 1, 1, 0, 0, 0],
        0.09,
        np.zeros(6),
        0,
        np.zeros(8),
        np.zeros(3),
        0.0,
    )


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, np.ndarray]:
    cloud = (
        np.random.default_rng(0).uniform([0.4, -0.5, 0.6], [1.0, 0.5, 0.9], size=(64, 3)).astype(np.float32)
    )
    records = [
        MemoryRecord(cloud, "t: reach_for_and_grasp(a)", "grasp", GRASP_POSE, np.zeros((0, 10))),
        MemoryRecord(cloud, "t: open(a)", "motion", None, OPEN),
    ]
    embedder = TextEmbedder(HashEncoder())
    tc = MemoryTrainConfig(steps=250, lr=3e-3, batch_size=4, augment=AugmentConfig(0.0, 0.0, 0.0))
    net, hist = train_memory(records, embedder, TINY, tc, progress=False)
    assert hist[-1]["loss"] < 0.1 * hist[0]["loss"]
    path = tmp_path_factory.mktemp("mem") / "memory.pt"
    save_memory(path, net, {r.text: r.kind for r in records}, embedder, tc, {"note": "test"})
    return path, cloud


def test_tiny_train_then_predict(trained: tuple[Path, np.ndarray]) -> None:
    path, cloud = trained
    mem = PolicyMemory.load(path)
    assert mem.knows("t: open(a)", "motion") and not mem.knows("t: open(a)", "grasp")
    pred = mem.predict("t: reach_for_and_grasp(a)", obs_of(cloud))
    assert np.linalg.norm(pred.grasp[:3] - GRASP_POSE[:3]) < 0.03
    assert np.abs(quat_to_matrix(pred.grasp[3:]) - quat_to_matrix(GRASP_POSE[3:])).max() < 0.2
    assert len(pred.actions) == 0  # a grasp record has no actions
    seq = mem.predict("t: open(a)", obs_of(cloud)).actions
    assert seq.shape == (2, 10)
    np.testing.assert_allclose(seq[:, :3], OPEN[:, :3], atol=0.015)
    # the hooks
    g = mem.grasp_prior("t: reach_for_and_grasp(a)")(obs_of(cloud))
    assert g is not None and np.linalg.norm(g.pose[:3] - GRASP_POSE[:3]) < 0.03
    s = mem.sampler("t: open(a)", lambda: obs_of(cloud), sigma=0.05)(np.random.default_rng(0), 5)
    assert s.shape == (5, 2, 10)
    np.testing.assert_allclose(s[0], seq)  # first sample = the prediction
    assert not np.allclose(s[1], seq)


def test_missing_memory_falls_back_to_the_human(trained: tuple[Path, np.ndarray], tmp_path: Path) -> None:
    path, cloud = trained
    human = (Action.ee([0.0, 0.0, 0.1]),)
    goals = [
        SegmentGoal("0:reach_for_and_grasp(a)", "grasping", target_body=3),
        SegmentGoal("1:open(a)", "manipulation", actions=human),
        SegmentGoal("2:place(a, b)", "manipulation", actions=human),  # unknown to the memory
    ]
    assert apply_memory(goals, None, None, task="t") == goals  # no checkpoint
    assert PolicyMemory.load_or_none(tmp_path / "absent.pt") is None
    mem = PolicyMemory.load(path)
    new = apply_memory(goals, mem, lambda: obs_of(cloud), task="t")
    assert new[0].grasp_prior is not None and new[1].sampler is not None
    assert new[2] == goals[2]  # unknown segment text: unchanged, the explorer samples around the human
    other = apply_memory(goals, mem, lambda: obs_of(cloud), task="another_task")
    assert other == goals
    # no observation provider: motion segments are left to the human
    assert apply_memory(goals, mem, None, task="t")[1] == goals[1]
    with pytest.raises(UnknownSegmentError, match="knows no segment"):
        mem.grasp_prior("t: place(a, b)")


def test_checkpoint_errors(trained: tuple[Path, np.ndarray], tmp_path: Path) -> None:
    path, _ = trained
    with pytest.raises(MemoryCheckpointError, match="no such memory checkpoint"):
        PolicyMemory.load(tmp_path / "nope.pt")
    bad = tmp_path / "bad.pt"
    bad.write_bytes(path.read_bytes()[:300])
    with pytest.raises(MemoryCheckpointError, match="truncated or corrupt"):
        PolicyMemory.load(bad)
    np.savez(tmp_path / "records.npz", a=np.zeros(3))  # a zip archive, but of arrays
    with pytest.raises(MemoryCheckpointError, match="no torch checkpoint in it"):
        PolicyMemory.load(tmp_path / "records.npz")
    assert PolicyMemory.load(path.parent).texts == PolicyMemory.load(path).texts  # the --out directory
    (tmp_path / "empty").mkdir()
    with pytest.raises(MemoryCheckpointError, match="a directory without memory.pt"):
        PolicyMemory.load(tmp_path / "empty")
    payload = torch.load(path, weights_only=True)
    payload["model_config"] = dict(payload["model_config"], horizon=5)
    torch.save(payload, tmp_path / "mismatch.pt")
    with pytest.raises(MemoryCheckpointError, match="architecture"):
        PolicyMemory.load(tmp_path / "mismatch.pt")
    payload["model_config"] = {"foo": 1}
    torch.save(payload, tmp_path / "fields.pt")
    with pytest.raises(MemoryCheckpointError, match="MemoryConfig fields"):
        PolicyMemory.load(tmp_path / "fields.pt")
    torch.save({"format": "other"}, tmp_path / "foreign.pt")
    with pytest.raises(MemoryCheckpointError, match="not a safemimic policy-memory"):
        PolicyMemory.load(tmp_path / "foreign.pt")
    assert replace(TINY, horizon=4) == TINY
