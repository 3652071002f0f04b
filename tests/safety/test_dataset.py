"""Safety dataset: write, append, resume, split and schema validation."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch

from safemimic.safety.dataset import (
    FILE_SPACE_STRATEGY,
    FORMAT_VERSION,
    POINTS_CHUNK,
    DuplicateEpisodeError,
    SafetyDataset,
    SafetyDatasetError,
    SafetyDatasetWriter,
    heldout_mask,
    read_episode_seeds,
)
from safemimic.safety.synthetic import synthetic_episode
from safemimic.world.failure_mode import FailureMode
from tests.safety.helpers import NUM_POINTS, write_synthetic


def test_roundtrip(tmp_path: Path) -> None:
    path = tmp_path / "d.h5"
    eps = [synthetic_episode(s, pairs, NUM_POINTS) for s, pairs in ((10, 5), (11, 0), (12, 3))]
    eps[2] = dataclasses.replace(eps[2], points_valid=np.array([NUM_POINTS, 30, 0]), step=np.array([0, 2, 4]))
    with SafetyDatasetWriter(path, num_points=NUM_POINTS) as w:
        assert [w.write_episode(e) for e in eps] == [0, 1, 2]
        assert w.episode_seeds == {10, 11, 12} and w.num_pairs == 8
    ds = SafetyDataset(path)
    assert len(ds) == 8 and ds.num_episodes == 3
    np.testing.assert_allclose(ds.points[:5], eps[0].points, atol=2e-3)  # float16 storage
    np.testing.assert_array_equal(ds.action[5:], eps[2].action)
    np.testing.assert_array_equal(ds.labels[:5], eps[0].labels)
    np.testing.assert_array_equal(ds.points_valid, [NUM_POINTS] * 6 + [30, 0])
    np.testing.assert_array_equal(ds.step, [0, 1, 2, 3, 4, 0, 2, 4])
    np.testing.assert_array_equal(ds.episode, [0] * 5 + [2] * 3)
    assert ds.scene_params[0] == {"wall_distance": pytest.approx(eps[0].scene_params["wall_distance"])}
    assert ds.goal_reached.tolist() == [e.goal_reached for e in eps]
    assert ds.attrs["format_version"] == FORMAT_VERSION and ds.attrs["num_points"] == NUM_POINTS
    assert ds.attrs["failure_modes"] == [m.slug for m in FailureMode]
    assert "code_version" in ds.attrs
    item = ds[0]
    assert item["points"].dtype == torch.float32 and item["points"].shape == (NUM_POINTS, 3)
    assert item["labels"].dtype == torch.int64 and item["labels"].shape == (len(FailureMode),)
    assert item["proprio"].shape == (22,) and item["action"].shape == (10,)
    with h5py.File(path) as f:
        assert f["points"].dtype == np.float16 and f["points"].compression == "gzip"
        assert f["points"].chunks is not None
        assert json.loads(f["scene_params"][0]) == eps[0].scene_params


def test_append_and_resume(tmp_path: Path) -> None:
    path = write_synthetic(tmp_path / "d.h5", [1, 2])
    assert read_episode_seeds(path) == {1, 2}
    with SafetyDatasetWriter(path, num_points=NUM_POINTS) as w:  # a resumed collector
        todo = [s for s in range(5) if not w.has_episode(s)]
        assert todo == [0, 3, 4]
        for s in todo:
            w.write_episode(synthetic_episode(s, 4, NUM_POINTS))
        with pytest.raises(DuplicateEpisodeError, match="seed 3 is already in the file"):
            w.write_episode(synthetic_episode(3, 4, NUM_POINTS))
    ds = SafetyDataset(path)
    assert sorted(ds.episode_seeds.tolist()) == [0, 1, 2, 3, 4] and len(ds) == 2 * 8 + 3 * 4
    with pytest.raises(SafetyDatasetError, match="clouds of 64 points"):
        SafetyDatasetWriter(path, num_points=128)


def test_interrupted_write_leaves_no_half_episode(tmp_path: Path) -> None:
    path = write_synthetic(tmp_path / "d.h5", [1])
    # Simulate a collector killed in the middle of write_episode: pair rows written, counters not.
    with h5py.File(path, "a") as f:
        for name in ("points", "proprio", "action", "labels", "episode", "step", "points_valid"):
            f[name].resize(f[name].shape[0] + 3, axis=0)
    ds = SafetyDataset(path)  # readers trust the commit counters
    assert len(ds) == 8 and ds.num_episodes == 1
    with (
        pytest.warns(UserWarning, match="an episode whose write was interrupted"),
        SafetyDatasetWriter(path, num_points=NUM_POINTS) as w,
    ):
        assert w.episode_seeds == {1}
        w.write_episode(synthetic_episode(2, 4, NUM_POINTS))
    with h5py.File(path) as f:
        assert f["points"].shape[0] == 12 and f.attrs["num_pairs"] == 12


def test_a_write_killed_inside_a_compressed_chunk_is_salvaged(tmp_path: Path) -> None:
    # A process SIGKILLed while HDF5 rewrote the last `points` chunk, which also held committed rows, left
    # that chunk undecodable in files whose freed space HDF5 reused (before FILE_SPACE_STRATEGY "none";
    # such files exist); emulate it by overwriting the chunk's bytes, then resume.
    pairs = POINTS_CHUNK // 2 + 1  # the last chunk holds the end of episode 5 and all of episode 6
    path = write_synthetic(tmp_path / "d.h5", [1, 2, 3, 4, 5, 6], pairs=pairs)
    last = (6 * pairs - 1) // POINTS_CHUNK * POINTS_CHUNK
    assert 4 * pairs < last < 5 * pairs
    with h5py.File(path) as f:
        info = f["points"].id.get_chunk_info_by_coord((last, 0, 0))
    with open(path, "r+b") as raw:
        raw.seek(info.byte_offset)
        raw.write(b"\x00" * info.size)
    with (
        pytest.warns(UserWarning, match="kept the first 4 of 6 episodes"),
        SafetyDatasetWriter(path, num_points=NUM_POINTS) as w,
    ):
        assert w.episode_seeds == {1, 2, 3, 4}  # 5 and 6 are collected again
        for seed in (5, 6):
            w.write_episode(synthetic_episode(seed, pairs, NUM_POINTS))
    ds = SafetyDataset(path)
    assert sorted(ds.episode_seeds.tolist()) == [1, 2, 3, 4, 5, 6] and len(ds) == 6 * pairs
    assert not path.with_name(path.name + ".salvage").exists()
    with h5py.File(path) as f:  # the salvaged copy is a new file: it does not reuse freed space either
        assert f.id.get_create_plist().get_file_space_strategy()[0] == h5py.h5f.FSPACE_STRATEGY_NONE


def test_appends_never_write_a_chunk_where_another_chunk_was(tmp_path: Path) -> None:
    """The kill-safety of FILE_SPACE_STRATEGY as a property of the file: over many appends of uneven
    episodes (and a reopen), no chunk of any dataset is ever written into bytes that another chunk (or
    an older copy of another chunk) occupied -- which is what a kill before HDF5 flushed its chunk index
    turned into undecodable committed rows. A chunk rewritten in place at its own address, same size,
    is one whole write and allowed."""
    path = tmp_path / "d.h5"
    seen: dict[tuple[str, int], set[tuple[int, int]]] = {}  # (dataset, chunk offset) -> (address, size)
    rng = np.random.default_rng(0)
    seed = 0
    for _ in range(2):  # a second writer appends to the file the first one closed
        with SafetyDatasetWriter(path, num_points=NUM_POINTS) as w:
            for _ in range(20):
                w.write_episode(synthetic_episode(seed, int(rng.integers(1, 40)), NUM_POINTS))
                seed += 1
                for name, ds in w._file.items():  # the writer's own handle (HDF5 allows one per process)
                    for i in range(ds.id.get_num_chunks()):
                        info = ds.id.get_chunk_info(i)
                        seen.setdefault((name, int(info.chunk_offset[0])), set()).add(
                            (int(info.byte_offset), int(info.size))
                        )
    extents = [(key, a, n) for key, spots in seen.items() for a, n in spots]
    for i, (key, a, n) in enumerate(extents):
        for other, b, m in extents[i + 1 :]:
            if other != key:
                assert a + n <= b or b + m <= a, f"{key} at {a}+{n} overlaps {other} at {b}+{m}"
    with h5py.File(path) as f:
        assert FILE_SPACE_STRATEGY == "none"
        assert f.id.get_create_plist().get_file_space_strategy()[0] == h5py.h5f.FSPACE_STRATEGY_NONE


def test_a_creation_stub_is_made_again_other_files_are_not_touched(tmp_path: Path) -> None:
    full = write_synthetic(tmp_path / "full.h5", [1])
    cases = (
        ("empty.h5", b"", "an empty file was replaced"),
        ("stub.h5", full.read_bytes()[:104], "an unreadable 104-byte HDF5 stub"),
    )
    for name, content, said in cases:  # (tmp_path holds this test's name: match the message's words)
        path = tmp_path / name
        path.write_bytes(content)
        with pytest.warns(UserWarning, match=said), SafetyDatasetWriter(path, num_points=NUM_POINTS) as w:
            w.write_episode(synthetic_episode(2, 3, NUM_POINTS))
        assert len(SafetyDataset(path)) == 3
    text = tmp_path / "notes.h5"
    text.write_text("not a dataset")
    with pytest.raises(SafetyDatasetError, match="not a readable HDF5 file"):
        SafetyDatasetWriter(text, num_points=NUM_POINTS)
    assert text.read_text() == "not a dataset"  # loses nothing
    other = tmp_path / "other.h5"
    h5py.File(other, "w").close()  # an empty HDF5 file with HDF5's default strategy
    with (
        pytest.warns(UserWarning, match="an empty HDF5 file whose layout reused freed space"),
        SafetyDatasetWriter(other, num_points=NUM_POINTS) as w,
    ):
        w.write_episode(synthetic_episode(3, 2, NUM_POINTS))
    with h5py.File(other) as f:
        assert f.id.get_create_plist().get_file_space_strategy()[0] == h5py.h5f.FSPACE_STRATEGY_NONE


def test_failed_write_changes_nothing(tmp_path: Path) -> None:
    path = write_synthetic(tmp_path / "d.h5", [1])
    bad = dataclasses.replace(synthetic_episode(2, 4, NUM_POINTS), labels=np.zeros((4, 5), np.uint8))
    with SafetyDatasetWriter(path, num_points=NUM_POINTS) as w:
        with pytest.raises(SafetyDatasetError, match=r"labels has shape \(4, 5\), expected \(4, 6\)"):
            w.write_episode(bad)
        with pytest.raises(SafetyDatasetError, match="scene_family"):
            w.write_episode(dataclasses.replace(synthetic_episode(3, 2, NUM_POINTS), scene_family="kitchen"))
        with pytest.raises(SafetyDatasetError, match="labels must be 0 or 1"):
            ep = synthetic_episode(4, 2, NUM_POINTS)
            w.write_episode(dataclasses.replace(ep, labels=ep.labels * 2 + 2))
        with pytest.raises(SafetyDatasetError, match="JSON"):
            w.write_episode(
                dataclasses.replace(synthetic_episode(5, 2, NUM_POINTS), scene_params={"x": object()})
            )
        assert w.episode_seeds == {1} and w.num_pairs == 8
    assert len(SafetyDataset(path)) == 8


def test_split_by_episode_is_stable_under_append(tmp_path: Path) -> None:
    path = write_synthetic(tmp_path / "d.h5", range(20), pairs=2)
    train = SafetyDataset(path, "train", heldout_fraction=0.3, split_seed=5)
    held = SafetyDataset(path, "heldout", heldout_fraction=0.3, split_seed=5)
    assert set(train.episode_seeds) & set(held.episode_seeds) == set()
    assert set(train.episode_seeds) | set(held.episode_seeds) == set(range(20))
    assert len(train) + len(held) == 40 and held.num_episodes > 0
    with SafetyDatasetWriter(path, num_points=NUM_POINTS) as w:
        for s in range(20, 30):
            w.write_episode(synthetic_episode(s, 2, NUM_POINTS))
    held2 = SafetyDataset(path, "heldout", heldout_fraction=0.3, split_seed=5)
    assert set(held.episode_seeds) == set(held2.episode_seeds) & set(range(20))
    other = SafetyDataset(path, "heldout", heldout_fraction=0.3, split_seed=6)
    assert set(other.episode_seeds) != set(held2.episode_seeds)
    # Tiny files still get one episode on each side.
    assert heldout_mask([7, 8], 0.01, 0).sum() == 1 and heldout_mask([7, 8], 0.99, 0).sum() == 1
    single = write_synthetic(tmp_path / "one.h5", [3])
    with pytest.raises(SafetyDatasetError, match="no held-out episode.*--split all"):
        SafetyDataset(single, "heldout")


def test_family_filter(tmp_path: Path) -> None:
    path = tmp_path / "d.h5"
    with SafetyDatasetWriter(path, num_points=NUM_POINTS) as w:
        w.write_episode(synthetic_episode(1, 2, NUM_POINTS))
        w.write_episode(dataclasses.replace(synthetic_episode(2, 3, NUM_POINTS), scene_family="navigation"))
        w.write_episode(dataclasses.replace(synthetic_episode(3, 4, NUM_POINTS), scene_family="task:boxing"))
        with pytest.raises(SafetyDatasetError, match="task:<name>"):
            w.write_episode(dataclasses.replace(synthetic_episode(4, 1, NUM_POINTS), scene_family="task:"))
    assert len(SafetyDataset(path, scene_families=["navigation"])) == 3
    assert len(SafetyDataset(path, scene_families=["task:boxing"])) == 4
    assert SafetyDataset(path).scene_family.tolist() == ["articulated", "navigation", "task:boxing"]
    with pytest.raises(ValueError, match="unknown scene families"):
        SafetyDataset(path, scene_families=["kitchen"])


def _damage(path: Path, action: str) -> None:
    with h5py.File(path, "a") as f:
        if action == "drop_labels":
            del f["labels"]
        elif action == "labels_shape":
            del f["labels"]
            f.create_dataset("labels", data=np.zeros((8, 5), np.uint8), maxshape=(None, 5))
        elif action == "proprio_dtype":
            data = f["proprio"][:]
            del f["proprio"]
            f.create_dataset("proprio", data=data.astype(np.float64))
        elif action == "modes":
            f.attrs["failure_modes"] = np.array(list(reversed([m.slug for m in FailureMode])), dtype=object)
        elif action == "version":
            f.attrs["format_version"] = FORMAT_VERSION + 1
        elif action == "counters":
            f.attrs["num_pairs"] = 100


@pytest.mark.parametrize(
    ("action", "message"),
    [
        ("drop_labels", r"missing dataset 'labels', expected \(P, 6\) uint8"),
        ("labels_shape", r"dataset 'labels' has shape \(8, 5\), expected \(P, 6\)"),
        ("proprio_dtype", r"dataset 'proprio' has dtype float64, expected \(P, 22\) float32"),
        ("modes", "label columns are .* FailureMode order"),
        ("version", "newer than this code reads"),
        ("counters", "has 8 rows but the file records 100"),
    ],
)
def test_schema_errors_name_the_problem(tmp_path: Path, action: str, message: str) -> None:
    path = write_synthetic(tmp_path / "d.h5", [1])
    _damage(path, action)
    with pytest.raises(SafetyDatasetError, match=message):
        SafetyDataset(path)


def test_not_a_dataset(tmp_path: Path) -> None:
    with pytest.raises(SafetyDatasetError, match="no such file"):
        SafetyDataset(tmp_path / "missing.h5")
    text = tmp_path / "notes.h5"
    text.write_text("hello")
    with pytest.raises(SafetyDatasetError, match="not a readable HDF5 file"):
        SafetyDataset(text)
    with pytest.raises(SafetyDatasetError, match="not a readable HDF5 file"):
        SafetyDatasetWriter(text)  # never clobbers a foreign file
    assert text.read_text() == "hello"
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = np.zeros(3)
    with pytest.raises(SafetyDatasetError, match="missing root attribute 'format_version'"):
        SafetyDataset(other)


def test_concat_pools_splits_in_order(tmp_path: Path) -> None:
    a = write_synthetic(tmp_path / "a.h5", range(0, 3), pairs=2)
    b = write_synthetic(tmp_path / "b.h5", range(10, 12), pairs=3)
    da, db = SafetyDataset(a), SafetyDataset(b)
    both = SafetyDataset.concat([da, db])
    assert len(both) == 12 and both.num_episodes == 5
    np.testing.assert_array_equal(both.labels, np.concatenate([da.labels, db.labels]))
    np.testing.assert_array_equal(both.episode, [0, 0, 1, 1, 2, 2, 3, 3, 3, 4, 4, 4])
    assert both.paths == (a, b) and "a.h5 + " in repr(both)
    with pytest.raises(SafetyDatasetError, match="two of the files"):
        SafetyDataset.concat([da, da])
    with pytest.raises(SafetyDatasetError, match="at least one"):
        SafetyDataset.concat([])
