"""Training: loss goes down, held-out AUROC on a learnable synthetic rule, determinism, weights."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from torch.nn import functional as F

from safemimic.safety.dataset import SafetyDataset
from safemimic.safety.metrics import auroc, ensemble_metrics
from safemimic.safety.synthetic import FORWARD
from safemimic.safety.train import (
    TrainConfig,
    class_weights,
    evaluate_losses,
    mode_losses,
    predict_dataset,
    train_ensemble,
)
from tests.safety.helpers import tiny_config, write_synthetic

HELDOUT = 0.25


def test_training_learns_the_synthetic_rules(synthetic_h5: Path) -> None:
    train = SafetyDataset(synthetic_h5, "train", HELDOUT)
    held = SafetyDataset(synthetic_h5, "heldout", HELDOUT)
    result = train_ensemble(train, TrainConfig(epochs=10, batch_size=16), tiny_config(), progress=False)
    total = result.train_losses.sum(axis=1)
    assert result.train_losses.shape == (10, 6) and total[-1] < 0.25 * total[0]
    assert result.heldout_losses.shape == (0, 6)
    risks = predict_dataset(result.ensemble, held)
    metrics = ensemble_metrics(risks, held.labels)
    for mode in ("arm_collision", "base_collision", "force_torque", "any"):
        assert metrics[mode].auroc > 0.9, (mode, metrics[mode])
    # Among forward arm motions an arm collision depends only on the wall distance, which only the
    # cloud shows: a model ignoring the cloud would score 0.5 there.
    forward = held.action[:, 0] > FORWARD
    assert auroc(risks[forward, 0], held.labels[forward, 0]) > 0.75
    assert np.isnan(metrics["joint_limit"].auroc)  # never happens in these scenes
    assert result.pairs_per_second > 0


def test_training_is_deterministic(tmp_path: Path) -> None:
    path = write_synthetic(tmp_path / "d.h5", range(6), pairs=4)
    data, held = SafetyDataset(path, "train", 0.3), SafetyDataset(path, "heldout", 0.3)
    cfg = TrainConfig(epochs=2, batch_size=8, seed=3, jitter_std=0.005)
    a = train_ensemble(data, cfg, tiny_config(), held, progress=False)
    b = train_ensemble(data, cfg, tiny_config(), held, progress=False)
    np.testing.assert_array_equal(a.train_losses, b.train_losses)
    assert a.heldout_losses.shape == (2, 6)
    np.testing.assert_array_equal(a.heldout_losses, b.heldout_losses)
    for (na, pa), (_, pb) in zip(
        a.ensemble.state_dict().items(), b.ensemble.state_dict().items(), strict=True
    ):
        assert torch.equal(pa, pb), na
    c = train_ensemble(data, TrainConfig(epochs=2, batch_size=8, seed=4), tiny_config(), progress=False)
    assert not np.array_equal(a.train_losses, c.train_losses)


def test_class_weights() -> None:
    w = class_weights(np.array([0.5, 0.1, 0.0, 1.0, 0.001]), max_ratio=50.0)
    np.testing.assert_allclose(w[0], [1.0, 1.0])
    np.testing.assert_allclose(w[1], [0.5 / 0.9, 5.0])  # mean weight 0.9 * 0.556 + 0.1 * 5 = 1
    np.testing.assert_allclose(w[2], [1.0, 1.0])  # nothing to balance
    np.testing.assert_allclose(w[3], [1.0, 1.0])
    assert w[4, 1] / w[4, 0] == pytest.approx(50.0)  # capped
    assert 0.001 * w[4, 1] + 0.999 * w[4, 0] == pytest.approx(1.0)
    np.testing.assert_array_equal(class_weights(np.array([0.1]), enabled=False), [[1.0, 1.0]])


def test_mode_losses_are_per_mode_weighted_cross_entropy() -> None:
    g = torch.Generator().manual_seed(0)
    logits = torch.randn(5, 3, 2, generator=g)
    labels = torch.randint(0, 2, (5, 3), generator=g)
    weights = torch.tensor([[1.0, 1.0], [0.5, 3.0], [2.0, 0.25]])
    got = mode_losses(logits, labels, weights)
    for k in range(3):
        ce = F.cross_entropy(logits[:, k], labels[:, k], reduction="none")
        torch.testing.assert_close(got[k], (weights[k][labels[:, k]] * ce).mean())


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("lr", 0.0, "lr"),
        ("batch_size", 0, "batch_size"),
        ("epochs", 0, "epochs"),
        ("jitter_std", -1.0, "jitter"),
    ],
)
def test_train_config_validation(field: str, value: float, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        TrainConfig(**{field: value})  # type: ignore[arg-type]


def test_keep_best_returns_the_lowest_heldout_epoch(tmp_path: Path) -> None:
    path = write_synthetic(tmp_path / "d.h5", range(6), pairs=4)
    data, held = SafetyDataset(path, "train", 0.3), SafetyDataset(path, "heldout", 0.3)
    cfg = TrainConfig(epochs=4, batch_size=8, seed=3, lr=0.05, keep_best=True)  # a large lr: losses jump
    res = train_ensemble(data, cfg, tiny_config(), held, progress=False)
    per_epoch = res.heldout_losses.sum(axis=1)
    assert int(np.argmin(per_epoch)) < cfg.epochs - 1  # the premise: the last epoch is not the best
    final = evaluate_losses(res.ensemble, held, res.class_weights).sum()
    np.testing.assert_allclose(final, per_epoch.min(), rtol=1e-5)


def test_train_from_files_pools_files_and_fine_tunes(tmp_path: Path) -> None:
    from safemimic.safety.checkpoint import load_checkpoint
    from safemimic.safety.dataset import SafetyDatasetError
    from safemimic.safety.train import train_from_file

    a = write_synthetic(tmp_path / "a.h5", range(0, 6), pairs=4)
    b = write_synthetic(tmp_path / "b.h5", range(100, 104), pairs=4)
    cfg = TrainConfig(epochs=1, batch_size=8, heldout_fraction=0.3)
    first = train_from_file(a, tmp_path / "a.pt", cfg, tiny_config(), progress=False)
    both = train_from_file([a, b], tmp_path / "ab.pt", cfg, tiny_config(), progress=False)
    assert both.train_pairs + both.heldout_pairs == 40
    assert first.train_pairs + first.heldout_pairs == 24
    # Fine-tuning starts from the checkpoint's weights: with lr -> 0 nothing moves.
    tuned = train_from_file(
        [a, b],
        tmp_path / "t.pt",
        TrainConfig(epochs=1, batch_size=8, lr=1e-12),
        progress=False,
        init=tmp_path / "a.pt",
    )
    start, end = load_checkpoint(tmp_path / "a.pt"), load_checkpoint(tuned.checkpoint)
    assert end.model_config == start.model_config
    for (name, pa), (_, pb) in zip(
        start.ensemble.state_dict().items(), end.ensemble.state_dict().items(), strict=True
    ):
        torch.testing.assert_close(pa, pb, atol=1e-6, rtol=0, msg=name)
    assert end.metadata["init"].endswith("a.pt") and len(end.metadata["data"]) == 2
    with pytest.raises(SafetyDatasetError, match="differs from the architecture"):
        train_from_file(
            a, tmp_path / "x.pt", cfg, tiny_config(head_mlp=(8,)), progress=False, init=tmp_path / "a.pt"
        )
    with pytest.raises(SafetyDatasetError, match="two of the files"):
        train_from_file([a, a], tmp_path / "y.pt", cfg, tiny_config(), progress=False)


def test_pooled_files_of_one_episode_each_train_without_a_heldout_split(tmp_path: Path) -> None:
    from safemimic.safety.train import train_from_file

    a = write_synthetic(tmp_path / "a.h5", [0], pairs=4)
    b = write_synthetic(tmp_path / "b.h5", [1], pairs=4)
    cfg = TrainConfig(epochs=1, batch_size=8, heldout_fraction=0.01)  # neither file holds a held-out episode
    done = train_from_file([a, b], tmp_path / "x.pt", cfg, tiny_config(), progress=False)
    assert done.heldout_pairs == 0 and done.train_pairs == 8


def test_fine_tuning_some_modes_keeps_the_other_networks(tmp_path: Path) -> None:
    """``modes``: only the named networks move; the others keep their weights and the class weights they
    were trained with (the prior correction reads them); without an initial ensemble it is refused."""
    from safemimic.safety.checkpoint import load_checkpoint
    from safemimic.safety.dataset import SafetyDatasetError, failure_mode_names
    from safemimic.safety.train import train_from_file

    a = write_synthetic(tmp_path / "a.h5", range(0, 6), pairs=4)
    b = write_synthetic(tmp_path / "b.h5", range(200, 206), pairs=4)
    cfg = TrainConfig(epochs=1, batch_size=8, heldout_fraction=0.3)
    train_from_file(a, tmp_path / "a.pt", cfg, tiny_config(), progress=False)
    modes = ("force_torque", "grasp_loss")
    tuned = train_from_file(
        b,
        tmp_path / "t.pt",
        TrainConfig(epochs=1, batch_size=8, lr=1e-2, modes=modes),
        progress=False,
        init=tmp_path / "a.pt",
    )
    start, end = load_checkpoint(tmp_path / "a.pt"), load_checkpoint(tuned.checkpoint)
    names = failure_mode_names()
    for i, name in enumerate(names):
        moved = any(
            not torch.equal(p, q)
            for p, q in zip(
                start.ensemble.heads[i].parameters(), end.ensemble.heads[i].parameters(), strict=True
            )
        )
        assert moved == (name in modes), name
        w0, w1 = np.asarray(start.metadata["class_weights"][i]), np.asarray(end.metadata["class_weights"][i])
        if name not in modes:
            np.testing.assert_allclose(w1, w0)
    assert all(p.requires_grad for p in end.ensemble.parameters())
    with pytest.raises(SafetyDatasetError, match="give --init"):
        train_from_file(
            b, tmp_path / "x.pt", TrainConfig(epochs=1, modes=modes), tiny_config(), progress=False
        )
    with pytest.raises(ValueError, match="unknown failure modes"):
        TrainConfig(modes=("collision",))


def test_a_file_can_lend_only_some_scene_families(tmp_path: Path) -> None:
    """``PATH@FAMILY,...`` takes only those families' episodes of that file (an older collector's
    articulated episodes left out while its other families are kept)."""
    from safemimic.safety.dataset import SafetyDatasetError
    from safemimic.safety.train import split_data_spec, train_from_file

    assert split_data_spec("runs/d.h5") == (Path("runs/d.h5"), None)
    assert split_data_spec("runs/d.h5@pick_place, carry") == (Path("runs/d.h5"), ("pick_place", "carry"))
    assert split_data_spec(Path("odd@name.h5")) == (Path("odd@name.h5"), None)
    with pytest.raises(SafetyDatasetError, match="PATH@FAMILY"):
        split_data_spec("runs/d.h5@")
    a = write_synthetic(tmp_path / "a.h5", range(0, 6), pairs=4, family="articulated")
    b = write_synthetic(tmp_path / "b.h5", range(100, 104), pairs=4, family="carry")
    cfg = TrainConfig(epochs=1, batch_size=8, heldout_fraction=0.3)
    done = train_from_file([f"{a}@carry", b], tmp_path / "x.pt", cfg, tiny_config(), progress=False)
    assert done.train_pairs + done.heldout_pairs == 16  # only b's four episodes
    with pytest.raises(SafetyDatasetError, match="unknown scene families"):
        train_from_file([f"{a}@drawers", b], tmp_path / "y.pt", cfg, tiny_config(), progress=False)
    from safemimic.safety.checkpoint import load_checkpoint

    assert load_checkpoint(done.checkpoint).metadata["data_families"] == [["carry"], None]
    # a file whose name holds an @ is still one file
    odd = write_synthetic(tmp_path / "odd@2.h5", range(200, 204), pairs=4, family="carry")
    assert split_data_spec(str(odd)) == (odd, None)
    # one kept episode: trained on whole (nothing to hold out), not "no pairs to train on"
    mixed = write_synthetic(tmp_path / "m.h5", [300], pairs=4, family="carry")
    write_synthetic(mixed, range(301, 306), pairs=4, family="navigation")  # appended to the same file
    one = train_from_file(f"{mixed}@carry", tmp_path / "o.pt", cfg, tiny_config(), progress=False)
    assert one.train_pairs == 4 and one.heldout_pairs == 0


def test_training_refuses_task_scene_transitions(tmp_path: Path) -> None:
    """The safety models never train on the evaluation task scenes: a file with task-scene episodes is
    refused (whole, or named after @), its training families may still be taken."""
    from safemimic.safety.dataset import SafetyDatasetError
    from safemimic.safety.train import train_from_file

    path = write_synthetic(tmp_path / "t.h5", range(0, 4), pairs=4, family="carry")
    write_synthetic(path, range(10, 12), pairs=4, family="task:boxing")
    cfg = TrainConfig(epochs=1, batch_size=8, heldout_fraction=0.3)
    with pytest.raises(SafetyDatasetError, match=f"take only its training families: {path}@carry"):
        train_from_file(path, tmp_path / "a.pt", cfg, tiny_config(), progress=False)
    only = write_synthetic(tmp_path / "only.h5", range(20, 22), pairs=4, family="task:shelving")
    with pytest.raises(SafetyDatasetError, match="holds no training family"):
        train_from_file(only, tmp_path / "a.pt", cfg, tiny_config(), progress=False)
    with pytest.raises(SafetyDatasetError, match="evaluation only"):
        train_from_file(f"{path}@carry,task:boxing", tmp_path / "b.pt", cfg, tiny_config(), progress=False)
    assert not (tmp_path / "a.pt").exists() and not (tmp_path / "b.pt").exists()
    done = train_from_file(f"{path}@carry", tmp_path / "c.pt", cfg, tiny_config(), progress=False)
    assert done.train_pairs + done.heldout_pairs == 16
