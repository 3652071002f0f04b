"""Training of the safety Q-function ensemble (paper, Appendix A: Adam, lr 1e-3, batch 16, cross-entropy).

The K networks are trained together, each on its own label column: one forward pass evaluates the K
networks with stacked parameters (see ``SafetyEnsemble``), the loss is the sum of the K per-mode
losses, and since the networks share no parameter each one receives exactly the gradient of its own
loss -- the same updates as K separate trainings that see the same batches (Adam is per-parameter).
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch
from torch.nn import functional as F
from tqdm import tqdm

from safemimic.safety.dataset import (
    SCENE_FAMILIES,
    TASK_FAMILY_PREFIX,
    SafetyBatch,
    SafetyDataset,
    SafetyDatasetError,
    Split,
    failure_mode_names,
    read_episode_seeds,
    read_scene_families,
)
from safemimic.safety.metrics import SQF_THRESHOLD, ModeMetrics, ensemble_metrics, metrics_table
from safemimic.safety.model import PointGrouping, SafetyEnsemble, SafetyModelConfig, group_points


@dataclass(frozen=True)
class TrainConfig:
    """Training hyperparameters; paper values where the paper gives one (Appendix A table)."""

    lr: float = 1e-3  # paper
    batch_size: int = 16  # paper. Larger batches cut the per-step overhead: on a GPU they are much
    # faster per pair; on a 2-core CPU, batch 64 gave only 0.85-1.5x the pairs/s of batch 16.
    epochs: int = 20  # not in the paper
    weight_decay: float = 0.0  # not in the paper (plain Adam)
    # Class weighting (not in the paper): failures are rare, so the positive class of mode i gets weight
    # 0.5 / r_i and the negative 0.5 / (1 - r_i), r_i = positive rate of mode i in the training split
    # (weights average to 1 over the data), with w_pos / w_neg capped at `max_class_weight_ratio`.
    # Weighted models over-estimate the probability of rare failures, i.e. they are conservative at the
    # paper's threshold 0.7; set False to get calibrated probabilities.
    class_weighting: bool = True
    max_class_weight_ratio: float = 50.0
    # Augmentation (not in the paper): Gaussian jitter of the points, std in m. A rotation of the cloud
    # about z is NOT offered: in the base frame it moves the environment relative to the robot while the
    # proprioception (joint positions, ee pose) and the labels (collisions) stay, so it is not
    # label-preserving; rotating everything consistently is the identity in the base frame.
    jitter_std: float = 0.0
    heldout_fraction: float = 0.1  # share of episodes held out for evaluation (not in the paper)
    # Keep the weights of the epoch with the lowest held-out loss instead of the last epoch's (not in the
    # paper; needs a held-out split). Off by default, so the documented runs reproduce; the shipped
    # checkpoint's held-out loss was lowest after epoch 5 of 7 (docs/safety.md).
    keep_best: bool = False
    split_seed: int = 0
    seed: int = 0  # initialisation, batch order and jitter
    # Train only these failure modes' networks (FailureMode slugs), the others are kept as they are:
    # fine-tuning (needs an initial ensemble) one mode's network on data aimed at it, without moving
    # the others (the K networks share no parameter). Empty: all (not in the paper).
    modes: tuple[str, ...] = ()

    @property
    def trained_modes(self) -> np.ndarray:
        """(K,) bool in ``FailureMode`` order: the networks this training updates (``modes`` empty:
        all); the rule ``train_from_file`` checks early and ``train_ensemble`` applies."""
        return np.array([not self.modes or name in self.modes for name in failure_mode_names()])

    def __post_init__(self) -> None:
        known = failure_mode_names()
        unknown = [m for m in self.modes if m not in known]
        if unknown:
            raise ValueError(f"modes: unknown failure modes {unknown}; known: {', '.join(known)}")
        if not (self.lr > 0 and math.isfinite(self.lr)):
            raise ValueError(f"lr must be a positive number, got {self.lr}")
        if self.batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {self.batch_size}")
        if self.epochs < 1:
            raise ValueError(f"epochs must be >= 1, got {self.epochs}")
        if self.weight_decay < 0:
            raise ValueError(f"weight_decay must be >= 0, got {self.weight_decay}")
        if self.max_class_weight_ratio < 1:
            raise ValueError(f"max_class_weight_ratio must be >= 1, got {self.max_class_weight_ratio}")
        if self.jitter_std < 0:
            raise ValueError(f"jitter_std must be >= 0 (metres), got {self.jitter_std}")
        if not 0.0 <= self.heldout_fraction < 1.0:
            raise ValueError(f"heldout_fraction must lie in [0, 1), got {self.heldout_fraction}")


class TrainResult(NamedTuple):
    """What :func:`train_ensemble` returns.

    Attributes:
        ensemble: the trained ensemble, in eval mode.
        train_losses: (epochs, K) mean weighted cross-entropy of each mode over each epoch.
        heldout_losses: (epochs, K) same loss on the held-out split after each epoch; (0, K) without one.
        class_weights: (K, 2) weights of the negative (safe) and positive (failure) class per mode.
        positive_rate: (K,) positive rate per mode in the training split.
        pairs_per_second: training throughput (forward + backward + step, grouping included).
        seconds: wall time of the training loop.
    """

    ensemble: SafetyEnsemble
    train_losses: np.ndarray
    heldout_losses: np.ndarray
    class_weights: np.ndarray
    positive_rate: np.ndarray
    pairs_per_second: float
    seconds: float


def class_weights(positive_rate: np.ndarray, enabled: bool = True, max_ratio: float = 50.0) -> np.ndarray:
    """(K, 2) [w_neg, w_pos] per mode from the positive rates (K,); see ``TrainConfig.class_weighting``.

    Modes with no positive (or no negative) example get [1, 1]: there is nothing to balance.
    """
    r = np.asarray(positive_rate, dtype=np.float64)
    w = np.ones((r.shape[0], 2))
    if not enabled:
        return w
    for k, rk in enumerate(r):
        if not (0.0 < rk < 1.0):
            continue
        w_neg, w_pos = 0.5 / (1.0 - rk), 0.5 / rk
        if max(w_pos / w_neg, w_neg / w_pos) > max_ratio:  # cap the ratio, keep the mean weight 1
            if w_pos > w_neg:
                w_neg = 1.0 / (rk * max_ratio + (1.0 - rk))
                w_pos = max_ratio * w_neg
            else:
                w_pos = 1.0 / (rk + (1.0 - rk) * max_ratio)
                w_neg = max_ratio * w_pos
        w[k] = (w_neg, w_pos)
    return w


def mode_losses(logits: torch.Tensor, labels: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """Mean weighted cross-entropy per mode -> (K,).

    Args:
        logits: (B, K, 2). labels: (B, K) long 0/1. weights: (K, 2) class weights per mode.
    """
    b, k, _ = logits.shape
    ce = F.cross_entropy(logits.reshape(b * k, 2), labels.reshape(b * k), reduction="none").view(b, k)
    w = weights.unsqueeze(0).expand(b, -1, -1).gather(2, labels.unsqueeze(2)).squeeze(2)  # (B, K)
    return (w * ce).mean(dim=0)  # (K,)


class _Prepared(NamedTuple):
    grouping: PointGrouping
    proprio: torch.Tensor  # (B, PROPRIO_DIM)
    action: torch.Tensor  # (B, ACTION_DIM)
    labels: torch.Tensor  # (B, K) long


def _prepare(
    batch: SafetyBatch, ensemble: SafetyEnsemble, rng: np.random.Generator | None, jitter_std: float
) -> _Prepared:
    points = batch.points  # (B, N, 3) float32
    if rng is not None and jitter_std > 0:
        points = points + rng.normal(0.0, jitter_std, size=points.shape).astype(np.float32)
    dev = ensemble.device
    return _Prepared(
        grouping=group_points(points, ensemble.config, batch.points_valid, device=dev),
        proprio=torch.from_numpy(batch.proprio).to(dev),
        action=torch.from_numpy(batch.action).to(dev),
        labels=torch.from_numpy(batch.labels.astype(np.int64)).to(dev),
    )


def _batch_losses(ensemble: SafetyEnsemble, b: _Prepared, weights: torch.Tensor) -> torch.Tensor:
    """(K,) losses of one prepared batch."""
    return mode_losses(ensemble.logits(b.grouping, b.proprio, b.action), b.labels, weights)


def evaluate_losses(
    ensemble: SafetyEnsemble, dataset: SafetyDataset, weights: np.ndarray, batch_size: int = 64
) -> np.ndarray:
    """(K,) mean weighted cross-entropy of each mode over ``dataset``."""
    total = np.zeros(ensemble.config.num_modes)
    w = torch.as_tensor(weights, dtype=torch.float32, device=ensemble.device)
    with torch.inference_mode():
        for start in range(0, len(dataset), batch_size):
            idx = np.arange(start, min(start + batch_size, len(dataset)))
            b = _prepare(dataset.batch(idx), ensemble, None, 0.0)
            total += _batch_losses(ensemble, b, w).cpu().numpy() * idx.shape[0]
    return total / max(len(dataset), 1)


def predict_dataset(ensemble: SafetyEnsemble, dataset: SafetyDataset, batch_size: int = 64) -> np.ndarray:
    """Failure probabilities (P, K) of every pair of ``dataset``."""
    out = np.zeros((len(dataset), ensemble.config.num_modes), dtype=np.float32)
    for start in range(0, len(dataset), batch_size):
        idx = np.arange(start, min(start + batch_size, len(dataset)))
        b = dataset.batch(idx)
        out[idx] = ensemble.risks_batch(b.points, b.proprio, b.action, b.points_valid)
    return out


def train_ensemble(
    train: SafetyDataset,
    config: TrainConfig | None = None,
    model_config: SafetyModelConfig | None = None,
    heldout: SafetyDataset | None = None,
    progress: bool = True,
    device: str | torch.device = "cpu",
    init: SafetyEnsemble | None = None,
    init_class_weights: np.ndarray | None = None,
) -> TrainResult:
    """Train a new :class:`SafetyEnsemble` on ``train`` (or go on training ``init``: fine-tuning);
    deterministic given ``config.seed`` (on the same machine and thread count). With ``config.modes``
    only those networks are trained (``init`` needed); the others keep their weights, and their class
    weights in the result are ``init_class_weights``' (K, 2) rows when given (what they were trained with).

    Args:
        train: training split.
        config: hyperparameters (paper defaults).
        model_config: network sizes.
        heldout: optional held-out split, evaluated after every epoch.
        progress: show a tqdm progress bar.
        device: where to train (the grouping runs on the CPU, the networks there).
        init: an ensemble to start from (its weights are copied; ``model_config`` must be None or
            equal to its config). The optimizer state starts fresh.
    """
    cfg = config or TrainConfig()
    if len(train) == 0:
        raise ValueError(f"{train!r} has no pairs to train on")
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    if init is None:
        ensemble = SafetyEnsemble(model_config or SafetyModelConfig()).to(device)
    else:
        if model_config is not None and model_config != init.config:
            raise ValueError(
                "model_config differs from the initial ensemble's config; leave it out when fine-tuning"
            )
        ensemble = copy.deepcopy(init).to(device)
    k = ensemble.config.num_modes
    if train.labels.shape[1] != k:
        raise ValueError(f"dataset has {train.labels.shape[1]} label columns, the ensemble {k} networks")
    rate = train.positive_rate()
    weights_np = class_weights(rate, cfg.class_weighting, cfg.max_class_weight_ratio)
    trained = cfg.trained_modes  # (K,)
    if not trained.all():
        if init is None:
            raise ValueError(
                "training only some modes' networks (modes) fine-tunes: give an initial ensemble"
            )
        for i in np.flatnonzero(~trained):
            ensemble.heads[int(i)].requires_grad_(False)
        if init_class_weights is not None:
            weights_np[~trained] = np.asarray(init_class_weights, dtype=np.float64)[~trained]
    weights = torch.as_tensor(weights_np, dtype=torch.float32, device=ensemble.device)
    sel = torch.as_tensor(np.flatnonzero(trained), device=ensemble.device)
    # fused: one kernel for all parameters (the K networks have ~40 tensors each); same maths as Adam.
    params = [q for q in ensemble.parameters() if q.requires_grad]
    opt = torch.optim.Adam(params, lr=cfg.lr, weight_decay=cfg.weight_decay, fused=True)

    n = len(train)
    steps = math.ceil(n / cfg.batch_size)
    train_losses = np.zeros((cfg.epochs, k))
    heldout_losses = np.zeros((cfg.epochs if heldout is not None and len(heldout) else 0, k))
    seconds = 0.0
    best: tuple[float, dict[str, torch.Tensor]] | None = None  # (summed held-out loss, weights)
    bar = tqdm(total=cfg.epochs * steps, disable=not progress, unit="batch", desc="train-sqf", leave=False)
    try:
        for epoch in range(cfg.epochs):
            ensemble.train()
            order = rng.permutation(n)
            sums = np.zeros(k)
            t0 = time.perf_counter()
            for s in range(steps):
                idx = order[s * cfg.batch_size : (s + 1) * cfg.batch_size]
                b = _prepare(train.batch(idx), ensemble, rng, cfg.jitter_std)
                losses = _batch_losses(ensemble, b, weights)  # (K,)
                opt.zero_grad(set_to_none=True)
                losses[sel].sum().backward()
                opt.step()
                batch_losses = losses.detach().cpu().numpy()
                sums += batch_losses * idx.shape[0]
                bar.update(1)
                if s % 10 == 0:
                    bar.set_postfix(epoch=epoch + 1, loss=f"{batch_losses.sum():.3f}")
            seconds += time.perf_counter() - t0
            train_losses[epoch] = sums / n
            ensemble.eval()
            if heldout_losses.shape[0]:
                assert heldout is not None
                heldout_losses[epoch] = evaluate_losses(ensemble, heldout, weights_np)
                if cfg.keep_best and (best is None or heldout_losses[epoch].sum() < best[0]):
                    best = (float(heldout_losses[epoch].sum()), copy.deepcopy(ensemble.state_dict()))
    finally:
        bar.close()
        ensemble.requires_grad_(True)  # the kept networks were frozen for the optimizer only
    if best is not None:
        ensemble.load_state_dict(best[1])
    ensemble.eval()
    return TrainResult(
        ensemble=ensemble,
        train_losses=train_losses,
        heldout_losses=heldout_losses,
        class_weights=weights_np,
        positive_rate=rate,
        pairs_per_second=cfg.epochs * n / max(seconds, 1e-9),
        seconds=seconds,
    )


class FileTrainingResult(NamedTuple):
    """What :func:`train_from_file` returns."""

    result: TrainResult
    checkpoint: Path
    train_pairs: int
    heldout_pairs: int  # 0 when nothing was held out
    heldout_metrics: dict[str, ModeMetrics] | None  # per mode at SQF_THRESHOLD, and "any"


def split_data_spec(spec: str | Path) -> tuple[Path, tuple[str, ...] | None]:
    """``PATH`` or ``PATH@FAMILY,FAMILY``: a dataset file and the scene families to take from it (None:
    all), e.g. ``runs/sqf_data3.h5@pick_place,navigation,carry`` leaves out an older collector's
    articulated episodes. A Path, or a string naming an existing file, is taken whole."""
    if isinstance(spec, Path) or "@" not in spec or Path(spec).is_file():
        return Path(spec), None
    path, _, fams = str(spec).rpartition("@")
    families = tuple(f.strip() for f in fams.split(",") if f.strip())
    if not path or not families:
        raise SafetyDatasetError(f"{spec!r}: write PATH or PATH@FAMILY[,FAMILY...]")
    return Path(path), families


def train_from_file(
    data: str | Path | Sequence[str | Path],
    out: str | Path,
    config: TrainConfig | None = None,
    model_config: SafetyModelConfig | None = None,
    *,
    progress: bool = True,
    device: str | torch.device = "cpu",
    log: Callable[[str], None] | None = None,
    init: str | Path | None = None,
) -> FileTrainingResult:
    """Train on safety dataset files and write the checkpoint: what ``safemimic train-sqf`` does.

    ``data`` is one file or several (their pairs are pooled; each is split alike), each optionally with
    the scene families to take from it (:func:`split_data_spec`). The episodes are
    split by ``config.heldout_fraction`` / ``split_seed`` (data with one episode is used whole); the
    held-out split is evaluated after every epoch and at the end, and its metrics are stored in the
    checkpoint's metadata with the losses. ``init``: a checkpoint to fine-tune instead of training a new
    ensemble (its architecture is kept; ``model_config`` must then be None or the same).

    Raises:
        SafetyDatasetError: missing or invalid file, no pairs, clouds too small for the model.
        CheckpointError: an unusable ``init`` checkpoint.
    """
    from safemimic.safety.checkpoint import load_checkpoint, save_checkpoint  # imports this module

    cfg = config or TrainConfig()
    start: SafetyEnsemble | None = None
    start_weights = None
    partial = not cfg.trained_modes.all()
    if partial and init is None:
        raise SafetyDatasetError("training only some modes' networks (--modes) fine-tunes: give --init CKPT")
    if init is not None:
        loaded = load_checkpoint(init)
        if model_config is not None and model_config != loaded.model_config:
            raise SafetyDatasetError(
                f"model_config (--model-config) differs from the architecture of {init}; leave it out "
                "when fine-tuning: the initial checkpoint's architecture is kept"
            )
        start, model_config = loaded.ensemble, None
        start_weights = loaded.metadata.get("class_weights")
        if partial and start_weights is None:
            raise SafetyDatasetError(
                f"{init} stores no class weights, so the networks --modes keeps would lose theirs (the "
                "calibrations read them); fine-tune all modes instead (leave --modes out)"
            )
    mcfg = model_config or (start.config if start is not None else SafetyModelConfig())
    say = log or (lambda _line: None)
    specs = [split_data_spec(x) for x in ([data] if isinstance(data, (str, Path)) else data)]
    paths = [p for p, _ in specs]
    if not paths:
        raise SafetyDatasetError("no dataset given; pass at least one file from `safemimic collect`")
    for path in paths:
        if path.is_dir():
            raise SafetyDatasetError(
                f"{path} is a folder; give a dataset file (.h5) from `safemimic collect`"
            )
        if not path.is_file():
            raise SafetyDatasetError(
                f"{path}: no such file; collect one with `safemimic collect --out {path}`"
            )
    for path, fams in specs:  # the safety models never train on the evaluation task scenes
        taken = set(fams) if fams is not None else read_scene_families(path)
        tasks = sorted(x for x in taken if x.startswith(TASK_FAMILY_PREFIX))
        if tasks:
            keep = sorted(x for x in read_scene_families(path) if x in SCENE_FAMILIES)
            hint = (
                f"take only its training families: {path}@{','.join(keep)}"
                if keep
                else "it holds no training family: collect some with `safemimic collect` (no --task-scenes)"
            )
            raise SafetyDatasetError(
                f"{path}: {', '.join(tasks)} are task-scene transitions, for evaluation only (eval-sqf); "
                + hint
            )
    where = " + ".join(str(p) + (f"@{','.join(f)}" if f else "") for p, f in specs)
    # With a single episode there is nothing to hold out: train on all of it.
    use_heldout = cfg.heldout_fraction > 0 and sum(len(read_episode_seeds(p, f)) for p, f in specs) >= 2
    split: Split = "train" if use_heldout else "all"
    try:
        train = SafetyDataset.concat(
            [SafetyDataset(p, split, cfg.heldout_fraction, cfg.split_seed, f) for p, f in specs]
        )
    except ValueError as exc:  # an unknown family after @
        raise SafetyDatasetError(str(exc)) from None
    heldout = None
    if use_heldout:
        held_parts = []
        for p, f in specs:
            try:
                part = SafetyDataset(p, "heldout", cfg.heldout_fraction, cfg.split_seed, f)
            except SafetyDatasetError:
                if len(specs) == 1 and f is None:
                    raise
                continue
            if len(part):  # the families kept from a file may have no held-out episode
                held_parts.append(part)
        heldout = SafetyDataset.concat(held_parts) if held_parts else None
    if len(train) == 0:
        raise SafetyDatasetError(f"{where}: no pairs to train on")
    if train.num_points < mcfg.min_points:
        raise SafetyDatasetError(
            f"{where}: clouds of {train.num_points} points, the model needs >= {mcfg.min_points} "
            "(sa1_centroids, sa1_neighbours)"
        )
    held = f", held out {len(heldout)} pairs / {heldout.num_episodes} episodes" if heldout else ""
    say(f"train: {len(train)} pairs / {train.num_episodes} episodes{held}")
    say("positive rate per mode: " + " ".join(f"{r:.3f}" for r in train.positive_rate()))

    if start is not None:
        say(f"fine-tuning {init}" + (f", only {', '.join(cfg.modes)}" if cfg.modes else ""))
    result = train_ensemble(
        train,
        cfg,
        None if start is not None else mcfg,
        heldout=heldout,
        progress=progress,
        device=device,
        init=start,
        init_class_weights=None if start_weights is None else np.asarray(start_weights),
    )
    for e, losses in enumerate(result.train_losses):
        line = f"epoch {e + 1:3d}  train loss {losses.sum():.4f}"
        if result.heldout_losses.shape[0]:
            line += f"  held-out loss {result.heldout_losses[e].sum():.4f}"
        say(line)
    say(f"throughput: {result.pairs_per_second:.1f} pairs/s")

    metrics = None
    if heldout is not None:
        metrics = ensemble_metrics(predict_dataset(result.ensemble, heldout), heldout.labels, SQF_THRESHOLD)
        say(f"held-out metrics (threshold {SQF_THRESHOLD}):")
        say(metrics_table(metrics))
    metadata = {
        "data": str(paths[0].resolve()) if len(paths) == 1 else [str(p.resolve()) for p in paths],
        "data_families": [None if f is None else list(f) for _, f in specs],  # per file (PATH@FAMILY)
        "init": None if init is None else str(Path(init).resolve()),
        "data_episodes": int(train.num_episodes + (0 if heldout is None else heldout.num_episodes)),
        "heldout_used": heldout is not None,
        "train_losses": result.train_losses.tolist(),
        "heldout_losses": result.heldout_losses.tolist(),
        "class_weights": result.class_weights.tolist(),
        "positive_rate": np.nan_to_num(result.positive_rate).tolist(),
        "pairs_per_second": float(result.pairs_per_second),
        "heldout_metrics": None if metrics is None else {k: m.to_json() for k, m in metrics.items()},
    }
    written = save_checkpoint(out, result.ensemble.cpu(), cfg, metadata)
    say(f"wrote {written}")
    return FileTrainingResult(
        result=result,
        checkpoint=written,
        train_pairs=len(train),
        heldout_pairs=0 if heldout is None else len(heldout),
        heldout_metrics=metrics,
    )
