"""Save and load a trained safety Q-function ensemble.

A checkpoint is ``torch.save`` of a plain dict (read back with ``torch.load(weights_only=True)``, which
cannot run code from the file)::

    format            "safemimic-sqf-ensemble"
    format_version    1
    architecture_hash hash of the SafetyModelConfig, parameter names and shapes
    model_config      dict of SafetyModelConfig fields
    train_config      dict of TrainConfig fields, or None
    failure_modes     FailureMode slugs, one per network, in order
    state_dict        SafetyEnsemble.state_dict()
    code_version      safemimic version that wrote it
    torch_version     torch version that wrote it
    metadata          free dict of plain values (losses, data file, metrics...)

Loading rebuilds the ensemble from ``model_config`` with the current code and compares its
architecture hash with the stored one: a mismatch means the code's network changed since training,
and the checkpoint must be retrained (``safemimic train-sqf``).
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any, NamedTuple

import torch

from safemimic.safety.dataset import code_version, failure_mode_names
from safemimic.safety.model import SafetyEnsemble, SafetyModelConfig
from safemimic.safety.train import TrainConfig

CHECKPOINT_FORMAT = "safemimic-sqf-ensemble"
CHECKPOINT_VERSION = 1
_RETRAIN = "retrain it with `safemimic train-sqf --data D.h5 --out C.pt`"


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used; the message says what is wrong and what to do."""


class LoadedCheckpoint(NamedTuple):
    """What :func:`load_checkpoint` returns (the ensemble is in eval mode)."""

    ensemble: SafetyEnsemble
    model_config: SafetyModelConfig
    train_config: TrainConfig | None  # None if absent or written by an incompatible TrainConfig
    train_config_dict: dict[str, Any] | None  # as stored
    architecture_hash: str
    metadata: dict[str, Any]
    code_version: str


def _short(exc: BaseException) -> str:
    """One line of a (often long, multi-line) torch.load error."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    text = lines[0] if lines else type(exc).__name__
    for i, line in enumerate(lines):
        if "WeightsUnpickler error:" in line:  # the useful part follows the marker, maybe on the next line
            rest = line.split("WeightsUnpickler error:", 1)[1].strip()
            text = rest or (lines[i + 1] if i + 1 < len(lines) else line)
            break
    return (text[:200] + "...") if len(text) > 200 else text


def architecture_hash(ensemble: SafetyEnsemble) -> str:
    """16 hex digits: SHA-256 of the model config and of every parameter's name and shape."""
    parts = [json.dumps(asdict(ensemble.config), sort_keys=True)]
    parts += [f"{name}:{tuple(t.shape)}" for name, t in ensemble.state_dict().items()]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]


def _plain(value: Any, where: str) -> Any:
    """Check that ``value`` is made of what ``weights_only`` loading accepts (and JSON would)."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, list | tuple):
        return [_plain(v, where) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v, where) for k, v in value.items()}
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return _plain(value.tolist(), where)
    raise TypeError(f"{where}: {type(value).__name__} cannot be stored in a checkpoint; use plain values")


def save_checkpoint(
    path: str | Path,
    ensemble: SafetyEnsemble,
    train_config: TrainConfig | None = None,
    metadata: dict[str, Any] | None = None,
) -> Path:
    """Write ``ensemble`` to ``path`` atomically (a temporary file, then a rename); return the path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "format": CHECKPOINT_FORMAT,
        "format_version": CHECKPOINT_VERSION,
        "architecture_hash": architecture_hash(ensemble),
        "model_config": _plain(asdict(ensemble.config), "model_config"),
        "train_config": None if train_config is None else _plain(asdict(train_config), "train_config"),
        "failure_modes": failure_mode_names(),
        "state_dict": {k: v.detach().cpu().clone() for k, v in ensemble.state_dict().items()},
        "code_version": code_version(),
        "torch_version": str(torch.__version__),  # a TorchVersion object would not load safely
        "metadata": _plain(metadata or {}, "metadata"),
    }
    return atomic_torch_save(payload, out)


def atomic_torch_save(payload: dict[str, Any], out: Path) -> Path:
    """``torch.save`` to a temporary file beside ``out``, then rename: a crash never leaves half a file."""
    tmp = out.with_name(f".{out.name}.tmp{os.getpid()}")
    try:
        torch.save(payload, tmp)
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return out


def load_checkpoint(path: str | Path, map_location: str | torch.device = "cpu") -> LoadedCheckpoint:
    """Load an ensemble saved by :func:`save_checkpoint`.

    Raises:
        CheckpointError: missing, truncated, corrupt or foreign file; a checkpoint of another format
            version, failure-mode list or network architecture than the current code.
    """
    p = Path(path)
    if not p.is_file():
        what = " is a folder, not a checkpoint file" if p.is_dir() else ": no such checkpoint file"
        raise CheckpointError(f"{p}{what}; {_RETRAIN}")
    try:
        payload = torch.load(p, map_location=map_location, weights_only=True)
    except pickle.UnpicklingError as exc:
        if "Unsupported global" in str(exc):
            raise CheckpointError(
                f"{p}: not a safemimic checkpoint: it holds Python objects that safe loading refuses "
                f"({_short(exc)}); {_RETRAIN}"
            ) from exc
        raise CheckpointError(
            f"{p}: unreadable checkpoint, truncated or corrupt ({_short(exc)}); copy it again or {_RETRAIN}"
        ) from exc
    except Exception as exc:  # any deserialisation failure (a text file can end in IndexError, KeyError,
        # struct.error inside torch's legacy loader) means the same to the user: not a readable checkpoint
        raise CheckpointError(
            f"{p}: unreadable checkpoint, truncated or corrupt ({_short(exc)}); copy it again or {_RETRAIN}"
        ) from exc
    if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(
            f"{p}: not a safemimic safety Q-function checkpoint (no format tag); {_RETRAIN}"
        )
    version = payload.get("format_version")
    if version != CHECKPOINT_VERSION:
        raise CheckpointError(
            f"{p}: checkpoint format_version {version}, this code reads {CHECKPOINT_VERSION}; {_RETRAIN}"
        )
    missing = [
        k for k in ("architecture_hash", "model_config", "failure_modes", "state_dict") if k not in payload
    ]
    if missing:
        raise CheckpointError(f"{p}: checkpoint lacks {missing}; the file is damaged -- {_RETRAIN}")
    if list(payload["failure_modes"]) != failure_mode_names():
        raise CheckpointError(
            f"{p}: trained for failure modes {list(payload['failure_modes'])}, this code has "
            f"{failure_mode_names()}; {_RETRAIN}"
        )
    stored_cfg = payload["model_config"]
    known = {f.name for f in fields(SafetyModelConfig)}
    if not isinstance(stored_cfg, dict) or set(stored_cfg) != known:
        extra = sorted(set(stored_cfg) - known) if isinstance(stored_cfg, dict) else []
        lacking = sorted(known - set(stored_cfg)) if isinstance(stored_cfg, dict) else []
        raise CheckpointError(
            f"{p}: its SafetyModelConfig does not match this code's (unknown fields {extra}, missing "
            f"{lacking}): the architecture changed since training; {_RETRAIN}"
        )
    try:
        model_config = SafetyModelConfig(**stored_cfg)
        ensemble = SafetyEnsemble(model_config)
    except (TypeError, ValueError) as exc:
        raise CheckpointError(f"{p}: invalid model_config ({exc}); {_RETRAIN}") from exc
    current = architecture_hash(ensemble)
    if current != payload["architecture_hash"]:
        raise CheckpointError(
            f"{p}: architecture hash {payload['architecture_hash']} was trained, but this code builds "
            f"{current} from the same config -- the network changed since training; {_RETRAIN}"
        )
    state = payload["state_dict"]
    try:
        ensemble.load_state_dict(state, strict=True)
    except (RuntimeError, TypeError, AttributeError) as exc:
        raise CheckpointError(f"{p}: weights do not fit the network ({exc}); {_RETRAIN}") from exc
    bad = [k for k, v in state.items() if not bool(torch.isfinite(v).all())]
    if bad:
        raise CheckpointError(f"{p}: non-finite weights in {bad[:3]} (diverged training?); {_RETRAIN}")
    ensemble.to(map_location).eval()

    tc_dict = payload.get("train_config")
    train_config: TrainConfig | None = None
    if isinstance(tc_dict, dict):
        try:
            # stored as plain lists: the config's tuple fields (``modes``) become tuples again
            fields_: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in tc_dict.items()}
            train_config = TrainConfig(**fields_)
        except (TypeError, ValueError):
            train_config = None  # written by another TrainConfig; the raw dict is still returned
    meta = payload.get("metadata") or {}
    return LoadedCheckpoint(
        ensemble=ensemble,
        model_config=model_config,
        train_config=train_config,
        train_config_dict=tc_dict if isinstance(tc_dict, dict) else None,
        architecture_hash=current,
        metadata=meta if isinstance(meta, dict) else {},
        code_version=str(payload.get("code_version", "unknown")),
    )
