"""Training the policy memory on successful records, and its checkpoint.

Loss per record (masked by what the record has):
* grasp records: ``|p - p*|^2`` (m) + ``|r6 - r6*|^2`` on the 6-D rotation representation;
* motion records: MSE of the actions in ``ACTION_SCALE`` units over the valid steps;
* every record: binary cross-entropy of the step validity (step t < length), the length prediction.
Each sample is augmented (:mod:`safemimic.memory.augment`) and its cloud subsampled to
``MemoryConfig.num_points``. Adam, batch size 16 and learning rate 1e-3 as the paper's SQFs (Table of
hyperparameters); the paper gives none for the memory.

Checkpoint: ``torch.save`` of a plain dict (read with ``weights_only=True``)::

    format "safemimic-policy-memory", format_version 1, architecture_hash, model_config, train_config,
    state_dict, texts (the known segment texts), text_kinds (grasp | motion per text),
    text_embeddings (len(texts), text_dim), text_encoder (its name), metadata
"""

from __future__ import annotations

import hashlib
import json
import pickle
import warnings
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from safemimic.memory.augment import AugmentConfig, augment, quat_to_matrix
from safemimic.memory.dataset import GRASP, MemoryRecord
from safemimic.memory.model import ACTION_SCALE, MemoryConfig, MemoryNet, TextEmbedder, matrix_to_rot6d
from safemimic.safety.checkpoint import atomic_torch_save

CHECKPOINT_FORMAT = "safemimic-policy-memory"
CHECKPOINT_VERSION = 1
_RETRAIN = "retrain it with `safemimic memory train --records R.npz --out DIR` (it writes DIR/memory.pt)"


class MemoryCheckpointError(RuntimeError):
    """A memory checkpoint that cannot be used; the message says what is wrong and what to do."""


@dataclass(frozen=True)
class MemoryTrainConfig:
    steps: int = 1500  # gradient steps (a few hundred records: each seen ~100 times, each time augmented)
    batch_size: int = 16  # paper (SQFs)
    lr: float = 1e-3  # paper (SQFs)
    weight_decay: float = 0.0
    seed: int = 0
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    rotation_weight: float = 0.5  # weight of the 6-D rotation loss against the position loss (m^2)
    position_weight: float = 10.0  # positions are in m; errors of cm must matter
    validity_weight: float = 0.2


@dataclass
class Batch:
    points: torch.Tensor  # (B, N, 3)
    text: torch.Tensor  # (B, text_dim)
    grasp_position: torch.Tensor  # (B, 3)
    grasp_rot6d: torch.Tensor  # (B, 6)
    has_grasp: torch.Tensor  # (B,) float 0 / 1
    actions: torch.Tensor  # (B, T, 10) in ACTION_SCALE units
    valid: torch.Tensor  # (B, T) float 0 / 1


def subsample(cloud: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) random points of ``cloud`` (M, 3), with repetition only if M < n."""
    idx = rng.choice(cloud.shape[0], size=n, replace=cloud.shape[0] < n)
    return cloud[idx]


def make_batch(
    records: Sequence[MemoryRecord],
    embeddings: np.ndarray,
    config: MemoryConfig,
    rng: np.random.Generator,
    augment_config: AugmentConfig | None,
) -> Batch:
    """Targets of ``records`` (each augmented with a fresh random transform unless ``augment_config`` is
    None); ``embeddings`` (B, text_dim) are the records' text embeddings."""
    B, T, N = len(records), config.horizon, config.num_points
    pts = np.zeros((B, N, 3), dtype=np.float32)
    gp = np.zeros((B, 3), dtype=np.float32)
    gr = np.zeros((B, 6), dtype=np.float32)
    has = np.zeros(B, dtype=np.float32)
    acts = np.zeros((B, T, 10), dtype=np.float32)
    valid = np.zeros((B, T), dtype=np.float32)
    for b, r in enumerate(records):
        cloud, grasp, actions = r.cloud, r.grasp, r.actions
        if augment_config is not None:
            cloud, grasp, actions = augment(augment_config.sample(rng), cloud, grasp, actions)
        pts[b] = subsample(cloud, N, rng)
        if r.kind == GRASP and grasp is not None:
            has[b] = 1.0
            gp[b] = grasp[:3]
            gr[b] = matrix_to_rot6d(quat_to_matrix(grasp[3:]))
        n = min(actions.shape[0], T)
        acts[b, :n] = actions[:n] / ACTION_SCALE
        valid[b, :n] = 1.0
    return Batch(*(torch.from_numpy(x) for x in (pts, embeddings, gp, gr, has, acts, valid)))


def memory_loss(net: MemoryNet, batch: Batch, tc: MemoryTrainConfig) -> tuple[torch.Tensor, dict[str, float]]:
    out = net(batch.points, batch.text)
    g = batch.has_grasp  # (B,)
    ng = g.sum().clamp(min=1.0)
    pos = (((out.grasp_position - batch.grasp_position) ** 2).sum(-1) * g).sum() / ng
    rot = (((out.grasp_rot6d - batch.grasp_rot6d) ** 2).sum(-1) * g).sum() / ng
    v = batch.valid  # (B, T)
    act = (((out.actions - batch.actions) ** 2).mean(-1) * v).sum() / v.sum().clamp(min=1.0)
    val = F.binary_cross_entropy_with_logits(out.valid_logits, v)
    loss = tc.position_weight * pos + tc.rotation_weight * rot + act + tc.validity_weight * val
    parts = {"loss": loss, "pos": pos, "rot": rot, "act": act, "val": val}
    return loss, {k: float(v.detach()) for k, v in parts.items()}


def check_records(records: Sequence[MemoryRecord], config: MemoryConfig) -> None:
    """Raise ValueError if the records cannot train this config; warn about truncated sequences."""
    if not records:
        raise ValueError("no records to train on: run SafeMimic first and keep its successful segments")
    long = [r.text for r in records if r.actions.shape[0] > config.horizon]
    if long:
        warnings.warn(
            f"{len(long)} records have more than horizon={config.horizon} actions (e.g. {long[0]!r}); "
            "they are "
            "truncated: raise MemoryConfig.horizon to learn them whole",
            stacklevel=2,
        )
    kinds: dict[str, set[str]] = {}
    for r in records:
        kinds.setdefault(r.text, set()).add(r.kind)
    mixed = [t for t, k in kinds.items() if len(k) > 1]
    if mixed:
        raise ValueError(f"texts {mixed} label both grasp and motion records; give each segment its own text")


def train_memory(
    records: Sequence[MemoryRecord],
    embedder: TextEmbedder,
    config: MemoryConfig | None = None,
    train_config: MemoryTrainConfig | None = None,
    progress: bool = True,
    on_step: Callable[[int, dict[str, float]], None] | None = None,
) -> tuple[MemoryNet, list[dict[str, float]]]:
    """Train a :class:`MemoryNet` on ``records``; returns it (eval mode) and the per-step losses."""
    config = config or MemoryConfig()
    tc = train_config or MemoryTrainConfig()
    check_records(records, config)
    if embedder.dim != config.text_dim:
        raise ValueError(
            f"the text encoder gives {embedder.dim}-d embeddings, the config wants {config.text_dim}"
        )
    torch.manual_seed(tc.seed)
    rng = np.random.default_rng(tc.seed)
    emb = embedder([r.text for r in records])  # (R, text_dim), computed once per distinct text
    net = MemoryNet(config)
    opt = torch.optim.Adam(net.parameters(), lr=tc.lr, weight_decay=tc.weight_decay)
    history: list[dict[str, float]] = []
    bar = tqdm(range(tc.steps), desc="memory", unit="step", disable=not progress, dynamic_ncols=True)
    net.train()
    for step in bar:
        idx = rng.integers(0, len(records), size=min(tc.batch_size, max(len(records), 1)))
        batch = make_batch([records[i] for i in idx], emb[idx], config, rng, tc.augment)
        loss, parts = memory_loss(net, batch, tc)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        history.append(parts)
        if step % 50 == 0:
            bar.set_postfix(loss=f"{parts['loss']:.4f}")
        if on_step is not None:
            on_step(step, parts)
    net.eval()
    return net, history


# -- checkpoint -----------------------------------------------------------------------------------------


def architecture_hash(net: MemoryNet) -> str:
    """16 hex digits over the config and every parameter's name and shape."""
    parts = [json.dumps(asdict(net.config), sort_keys=True)]
    parts += [f"{k}:{tuple(v.shape)}" for k, v in net.state_dict().items()]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]


def _plain(value: Any) -> Any:
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if hasattr(value, "tolist"):
        return _plain(value.tolist())
    raise TypeError(f"{type(value).__name__} cannot be stored in a memory checkpoint; use plain values")


def save_memory(
    path: str | Path,
    net: MemoryNet,
    texts: dict[str, str],
    embedder: TextEmbedder,
    train_config: MemoryTrainConfig | None = None,
    metadata: dict[str, Any] | None = None,
) -> Path:
    """Write the memory atomically. ``texts``: each known segment text -> ``grasp`` | ``motion``."""
    names = sorted(texts)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "format": CHECKPOINT_FORMAT,
        "format_version": CHECKPOINT_VERSION,
        "architecture_hash": architecture_hash(net),
        "model_config": _plain(asdict(net.config)),
        "train_config": None if train_config is None else _plain(asdict(train_config)),
        "state_dict": {k: v.detach().cpu().clone() for k, v in net.state_dict().items()},
        "texts": names,
        "text_kinds": [texts[t] for t in names],
        "text_embeddings": torch.from_numpy(embedder(names).astype(np.float32)),
        "text_encoder": str(getattr(embedder.encoder, "name", type(embedder.encoder).__name__)),
        "metadata": _plain(metadata or {}),
    }
    return atomic_torch_save(payload, out)


class LoadedMemory(NamedTuple):
    net: MemoryNet  # eval mode
    config: MemoryConfig
    texts: dict[str, str]  # text -> grasp | motion
    embeddings: dict[str, np.ndarray]  # text -> (text_dim,)
    text_encoder: str
    metadata: dict[str, Any]


def _config_from(d: Any, p: Path) -> MemoryConfig:
    known = {f.name for f in fields(MemoryConfig)}
    if not isinstance(d, dict) or set(d) != known:
        got = sorted(d) if isinstance(d, dict) else type(d).__name__
        raise MemoryCheckpointError(
            f"{p}: its MemoryConfig fields {got} differ from this code's {sorted(known)}: the architecture "
            f"changed since training; {_RETRAIN}"
        )
    d = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
    try:
        return MemoryConfig(**d)
    except (TypeError, ValueError) as exc:
        raise MemoryCheckpointError(f"{p}: invalid model_config ({exc}); {_RETRAIN}") from exc


def checkpoint_file(path: str | Path) -> Path:
    """``path`` itself, or ``path/memory.pt`` where ``path`` is the directory ``memory train --out`` wrote."""
    p = Path(path)
    return p / "memory.pt" if p.is_dir() and (p / "memory.pt").is_file() else p


def load_memory(path: str | Path) -> LoadedMemory:
    """Load a checkpoint written by :func:`save_memory` (CPU).

    Raises:
        MemoryCheckpointError: missing, corrupt or foreign file, another format version, or a network the
            current code no longer builds from the stored config.
    """
    p = checkpoint_file(path)
    if not p.is_file():
        where = " (a directory without memory.pt: give DIR/memory.pt)" if p.is_dir() else ""
        raise MemoryCheckpointError(f"{p}: no such memory checkpoint{where}; {_RETRAIN}")
    if not zipfile.is_zipfile(p):  # torch.save writes a zip archive
        raise MemoryCheckpointError(
            f"{p}: not a memory checkpoint (no torch archive: another kind of file, or truncated or "
            f"corrupt); give the memory.pt that `safemimic memory train` wrote, or {_RETRAIN}"
        )
    with zipfile.ZipFile(p) as z:
        if not any(n.endswith("data.pkl") for n in z.namelist()):
            raise MemoryCheckpointError(
                f"{p}: a zip archive with no torch checkpoint in it (a records .npz?); give the memory.pt "
                "that `safemimic memory train` wrote next to records.npz"
            )
    try:
        payload = torch.load(p, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError, OSError, ValueError, zipfile.BadZipFile) as exc:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0][:200]
        raise MemoryCheckpointError(
            f"{p}: unreadable memory checkpoint, truncated or corrupt ({first}); {_RETRAIN}"
        ) from exc
    if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
        raise MemoryCheckpointError(
            f"{p}: not a safemimic policy-memory checkpoint (no format tag); {_RETRAIN}"
        )
    if payload.get("format_version") != CHECKPOINT_VERSION:
        raise MemoryCheckpointError(
            f"{p}: format_version {payload.get('format_version')}, this code reads "
            f"{CHECKPOINT_VERSION}; {_RETRAIN}"
        )
    need = ("architecture_hash", "model_config", "state_dict", "texts", "text_kinds", "text_embeddings")
    missing = [k for k in need if k not in payload]
    if missing:
        raise MemoryCheckpointError(f"{p}: checkpoint lacks {missing}; the file is damaged -- {_RETRAIN}")
    config = _config_from(payload["model_config"], p)
    net = MemoryNet(config)
    current = architecture_hash(net)
    if current != payload["architecture_hash"]:
        raise MemoryCheckpointError(
            f"{p}: trained with architecture {payload['architecture_hash']}, this code builds {current} "
            "from the "
            f"same config -- the network changed since training; {_RETRAIN}"
        )
    try:
        net.load_state_dict(payload["state_dict"], strict=True)
    except (RuntimeError, TypeError, AttributeError) as exc:
        raise MemoryCheckpointError(f"{p}: weights do not fit the network ({exc}); {_RETRAIN}") from exc
    if not all(bool(torch.isfinite(v).all()) for v in payload["state_dict"].values()):
        raise MemoryCheckpointError(f"{p}: non-finite weights (diverged training?); {_RETRAIN}")
    texts, kinds = list(payload["texts"]), list(payload["text_kinds"])
    emb = payload["text_embeddings"].numpy()
    if len(texts) != len(kinds) or emb.shape != (len(texts), config.text_dim):
        raise MemoryCheckpointError(f"{p}: text table inconsistent with the network; {_RETRAIN}")
    net.eval()
    meta = payload.get("metadata") or {}
    return LoadedMemory(
        net=net,
        config=config,
        texts=dict(zip(texts, kinds, strict=True)),
        embeddings={t: emb[i] for i, t in enumerate(texts)},
        text_encoder=str(payload.get("text_encoder", "unknown")),
        metadata=meta if isinstance(meta, dict) else {},
    )
