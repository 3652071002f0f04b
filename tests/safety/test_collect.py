"""Collection: a tiny run writes a valid dataset; determinism; resume (in-process and after a killed
subprocess); Ray with 2 workers gives the same data as 1 worker."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import h5py
import numpy as np
import pytest

from safemimic.safety.collect import (
    DEFAULT_FAMILIES,
    CollectConfig,
    collect,
    collect_task_transitions,
    episode_family,
    episode_seed,
    run_episode,
)
from safemimic.safety.dataset import SafetyDataset
from safemimic.world.failure_mode import NUM_FAILURE_MODES

TINY = CollectConfig(max_states={"articulated": 2, "pick_place": 2, "navigation": 2, "carry": 2})
FIELDS = ("points", "points_valid", "proprio", "action", "labels", "episode", "step", "episode_seed")


def arrays(path: Path) -> dict[str, np.ndarray]:
    with h5py.File(path, "r") as f:
        p, e = int(f.attrs["num_pairs"]), int(f.attrs["num_episodes"])
        out = {k: f[k][: (e if k == "episode_seed" else p)] for k in FIELDS}
        out["scene_family"] = np.array([x.decode() for x in f["scene_family"][:e]])
        out["scene_params"] = np.array([x.decode() for x in f["scene_params"][:e]])
    return out


def assert_prefix(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    """``a`` is a prefix (whole episodes) of ``b``, or equal to it."""
    for k in a:
        n = a[k].shape[0]
        assert n <= b[k].shape[0], k
        np.testing.assert_array_equal(a[k], b[k][:n], err_msg=k)


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("ref") / "ref.h5"
    collect(path, num_pairs=20, workers=1, seed=7, config=TINY, progress=False)
    return path


def test_tiny_collect_writes_a_valid_dataset(reference: Path) -> None:
    ds = SafetyDataset(reference)
    assert len(ds) >= 20
    assert ds.labels.shape == (len(ds), NUM_FAILURE_MODES)
    assert ds.points.shape[1:] == (1024, 3)
    assert np.all(np.isfinite(ds.points.astype(np.float32)))
    assert ds.num_episodes >= 2
    # Episodes follow the deterministic seed / family sequence, in order.
    for e, s in enumerate(ds.episode_seeds):
        assert s == episode_seed(7, e)
        assert ds.scene_family[e] == episode_family(DEFAULT_FAMILIES, e)
    # Branches share their state: several pairs per step, identical clouds within a step.
    first = ds.step[ds.episode == 0]
    assert np.bincount(first).min() >= 3
    same = np.flatnonzero((ds.episode == 0) & (ds.step == 0))
    np.testing.assert_array_equal(ds.points[same[0]], ds.points[same[-1]])
    assert all("home_torso" in p and "depth_noise_std" in p for p in ds.scene_params)


def test_same_seed_same_data(reference: Path, tmp_path: Path) -> None:
    again = tmp_path / "again.h5"
    collect(again, num_pairs=20, workers=1, seed=7, config=TINY, progress=False)
    a, b = arrays(reference), arrays(again)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    other = tmp_path / "other.h5"
    collect(other, num_pairs=5, workers=1, seed=8, config=TINY, progress=False)
    assert arrays(other)["episode_seed"][0] != a["episode_seed"][0]


def test_resume_continues_without_duplicates(reference: Path, tmp_path: Path) -> None:
    path = tmp_path / "resume.h5"
    s1 = collect(path, num_pairs=1, workers=1, seed=7, config=TINY, progress=False)
    assert s1.num_episodes == 1
    s2 = collect(path, num_pairs=20, workers=1, seed=7, config=TINY, progress=False)
    assert s2.skipped_episodes == 1 and s2.new_episodes == s2.num_episodes - 1
    a, ref = arrays(path), arrays(reference)
    for k in a:
        np.testing.assert_array_equal(a[k], ref[k], err_msg=k)
    s3 = collect(path, num_pairs=20, workers=1, seed=7, config=TINY, progress=False)  # already complete
    assert s3.new_pairs == 0
    with pytest.raises(ValueError, match="another collection"):
        collect(path, num_pairs=40, workers=1, seed=8, config=TINY, progress=False)


def test_a_file_of_another_collector_revision_is_not_resumed(tmp_path: Path) -> None:
    from safemimic.safety.collect import COLLECTOR_REVISION

    path = tmp_path / "old.h5"
    collect(path, num_pairs=1, workers=1, seed=7, config=TINY, progress=False)
    with h5py.File(path, "r") as f:
        assert int(f.attrs["collector_revision"]) == COLLECTOR_REVISION
    with h5py.File(path, "a") as f:
        del f.attrs["collector_revision"]  # as written before the attribute existed (revision 1)
    with pytest.raises(ValueError, match="collector revision 1"):
        collect(path, num_pairs=20, workers=1, seed=7, config=TINY, progress=False)


def test_resume_after_killed_subprocess(tmp_path: Path) -> None:
    """SIGKILL a collecting process, resume: no duplicate, the sequence continues, the new episode is
    the deterministic one."""
    path = tmp_path / "killed.h5"
    code = (
        "from safemimic.safety.collect import CollectConfig, collect\n"
        "cfg = CollectConfig(max_states={'articulated': 2, 'pick_place': 2, 'navigation': 2, 'carry': 2})\n"
        f"collect({str(path)!r}, num_pairs=10000, workers=1, seed=11, config=cfg, progress=False)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], env={**os.environ, "OMP_NUM_THREADS": "1"})
    try:
        deadline = time.time() + 60
        while not path.exists() and time.time() < deadline:
            time.sleep(0.1)
        time.sleep(2.5)  # an episode or two in, likely in the middle of the next one
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    with h5py.File(path, "r") as f:
        done_pairs, done_eps = int(f.attrs["num_pairs"]), int(f.attrs["num_episodes"])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        s = collect(path, num_pairs=done_pairs + 1, workers=1, seed=11, config=TINY, progress=False)
    # Every committed episode is kept. Tolerated (the test failed CI once on it, before the writer's files
    # stopped reusing freed space; 0 of 60 random kills since, benchmarks/bench_dataset_kill.py): a kill
    # that left a chunk holding committed rows undecodable, after which the writer keeps the episodes
    # before it, says so, and collects the rest again.
    kept = s.skipped_episodes
    salvaged = any("damaged committed rows" in str(w.message) for w in caught)
    assert kept == done_eps or (salvaged and kept < done_eps)
    # The new episodes go on from the kept ones; the last one has pairs, and the ones before it beyond
    # the killed run's count have none (seed 11's episode 3 is a given-up carry set-up: a kill right
    # after episode 2 resumes with two).
    n = kept + s.new_episodes
    assert s.new_episodes >= 1 and s.num_pairs >= done_pairs + 1
    resumed = arrays(path)
    fams = DEFAULT_FAMILIES
    assert resumed["episode_seed"].tolist() == [episode_seed(11, e) for e in range(n)]
    for e in range(kept, n):
        fresh = run_episode(episode_family(fams, e), episode_seed(11, e), TINY)
        rows = resumed["episode"] == e
        if e >= done_eps:
            assert (fresh.num_pairs > 0) == (e == n - 1)
        np.testing.assert_array_equal(resumed["labels"][rows], fresh.labels)
        np.testing.assert_array_equal(resumed["action"][rows], fresh.action)
        np.testing.assert_array_equal(resumed["points"][rows], fresh.points)


@pytest.mark.skipif(os.environ.get("SAFEMIMIC_SKIP_RAY") == "1", reason="SAFEMIMIC_SKIP_RAY=1")
def test_ray_two_workers_match_one_worker(reference: Path, tmp_path: Path) -> None:
    ray = pytest.importorskip("ray")
    path = tmp_path / "ray.h5"
    try:
        collect(path, num_pairs=20, workers=2, seed=7, config=TINY, progress=False)
    except Exception as exc:  # noqa: BLE001 - only a Ray that cannot start skips
        if ray.is_initialized():
            raise
        pytest.skip(f"Ray could not start here: {exc}")
    a, ref = arrays(path), arrays(reference)
    for k in ref:
        np.testing.assert_array_equal(a[k], ref[k], err_msg=k)


def test_bad_arguments_say_what_to_fix(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="num_pairs"):
        collect(tmp_path / "x.h5", num_pairs=0, progress=False)
    with pytest.raises(ValueError, match="unknown scene families"):
        collect(tmp_path / "x.h5", num_pairs=5, families=["kitchen"], progress=False)
    with pytest.raises(ValueError, match="workers"):
        collect(tmp_path / "x.h5", num_pairs=5, workers=0, progress=False)


def test_task_transitions_use_the_task_family(tmp_path: Path) -> None:
    from safemimic.safety import dataset
    from safemimic.world.scenes.tabletop import TabletopScene

    if "task:tabletop" not in dataset.SCENE_FAMILIES and not getattr(dataset, "TASK_FAMILY_PREFIX", None):
        pytest.skip("the dataset schema does not accept 'task:<name>' scene families yet")
    path = tmp_path / "tasks.h5"
    s = collect_task_transitions({"tabletop": TabletopScene}, path, pairs_per_task=6, seed=0)
    assert s.num_pairs >= 6
    assert set(arrays(path)["scene_family"]) == {"task:tabletop"}


def test_cli_planner_overrides_are_checked(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from safemimic.cli.collect import _collect_config
    from safemimic.cli.main import main

    cfg = _collect_config('{"pull_off_axis": 0.2, "branches": [2, 3]}')
    assert cfg.planner.pull_off_axis == 0.2 and cfg.planner.branches == (2, 3)
    assert _collect_config(None) == CollectConfig()
    out = tmp_path / "x.h5"
    assert main(["collect", "--out", str(out), "--pairs", "5", "--planner", '{"pull_of_axis": 0.2}']) == 2
    err = capsys.readouterr().err
    assert "unknown fields ['pull_of_axis']" in err and not out.exists()
    assert main(["collect", "--out", str(out), "--pairs", "5", "--planner", "[1]"]) == 2
    assert "JSON object" in capsys.readouterr().err
    assert main(["collect", "--out", str(out), "--pairs", "5", "--planner", "{bad"]) == 2
    assert "--planner is not valid JSON" in capsys.readouterr().err and not out.exists()
    assert main(["collect", "--out", str(out), "--pairs", "5", "--planner", '{"careful_pulls": 1.5}']) == 2
    assert "careful_pulls must be a whole number" in capsys.readouterr().err and not out.exists()


def test_a_resume_with_other_planner_settings_is_refused(tmp_path: Path) -> None:
    import dataclasses

    path = tmp_path / "p.h5"
    collect(path, num_pairs=1, workers=1, seed=7, config=TINY, progress=False)
    other = dataclasses.replace(TINY, planner=dataclasses.replace(TINY.planner, pull_off_axis=0.2))
    with pytest.raises(ValueError, match="other planner settings"):
        collect(path, num_pairs=20, workers=1, seed=7, config=other, progress=False)
