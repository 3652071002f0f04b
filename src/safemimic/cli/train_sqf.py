"""``safemimic train-sqf``: train the safety Q-function ensemble on a safety dataset (HDF5).

Example::

    safemimic train-sqf --data runs/safety.h5 --out runs/sqf.pt --epochs 20

Prints one line per epoch and the held-out metrics per failure mode, then writes the checkpoint.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

HELP = "train the safety Q-function ensemble (one network per failure mode) on a safety dataset"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from safemimic.safety.train import TrainConfig

    d = TrainConfig()
    parser.add_argument(
        "--data",
        required=True,
        nargs="+",
        metavar="PATH[@FAMILY,...]",
        help="safety dataset(s) (.h5) from `safemimic collect`; several are pooled; PATH@pick_place,carry "
        "takes only those scene families of that file",
    )
    parser.add_argument(
        "--init",
        type=Path,
        default=None,
        metavar="CKPT",
        help="fine-tune this checkpoint instead of training a new ensemble (keeps its architecture)",
    )
    parser.add_argument(
        "--modes",
        nargs="+",
        default=None,
        metavar="MODE",
        help="with --init: train only these failure modes' networks (e.g. force_torque grasp_loss), "
        "keep the others",
    )
    parser.add_argument("--out", required=True, type=Path, help="checkpoint file to write (.pt)")
    parser.add_argument(
        "--epochs", type=int, default=d.epochs, help=f"passes over the data (default {d.epochs})"
    )
    parser.add_argument(
        "--batch-size", type=int, default=d.batch_size, help=f"pairs per step (paper: {d.batch_size})"
    )
    parser.add_argument("--lr", type=float, default=d.lr, help=f"Adam learning rate (paper: {d.lr})")
    parser.add_argument(
        "--seed", type=int, default=d.seed, help="seed of initialisation, batch order, jitter"
    )
    parser.add_argument(
        "--heldout-fraction",
        type=float,
        default=d.heldout_fraction,
        help=f"share of episodes held out for evaluation (default {d.heldout_fraction}; 0: none)",
    )
    parser.add_argument("--split-seed", type=int, default=d.split_seed, help="seed of the episode split")
    parser.add_argument(
        "--no-class-weighting",
        action="store_true",
        help="plain cross-entropy (calibrated, less conservative)",
    )
    parser.add_argument(
        "--jitter", type=float, default=d.jitter_std, help="std of point jitter, m (default 0)"
    )
    parser.add_argument(
        "--keep-best",
        action="store_true",
        help="keep the epoch with the lowest held-out loss, not the last one",
    )
    parser.add_argument(
        "--model-config",
        default=None,
        metavar="JSON",
        help="override SafetyModelConfig fields, e.g. '{\"sa1_centroids\": 64}'",
    )
    parser.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    parser.add_argument("--device", default="cpu", help="torch device, e.g. cpu or cuda (default cpu)")
    parser.add_argument("--overwrite", action="store_true", help="replace --out if it exists")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--json", action="store_true", help="print a JSON summary instead of text")


def _fail(message: str) -> int:
    print(f"safemimic train-sqf: {message}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    import torch

    from safemimic.cli.options import dataclass_overrides, out_file_error
    from safemimic.safety.checkpoint import CheckpointError
    from safemimic.safety.dataset import SafetyDatasetError
    from safemimic.safety.model import SafetyModelConfig
    from safemimic.safety.train import TrainConfig, split_data_spec, train_from_file

    try:
        config = TrainConfig(
            lr=args.lr,
            batch_size=args.batch_size,
            epochs=args.epochs,
            class_weighting=not args.no_class_weighting,
            jitter_std=args.jitter,
            keep_best=args.keep_best,
            heldout_fraction=args.heldout_fraction,
            split_seed=args.split_seed,
            seed=args.seed,
            modes=tuple(args.modes or ()),
        )
        model_config = dataclass_overrides(SafetyModelConfig, args.model_config, "--model-config")
        if args.init is not None and args.model_config and json.loads(args.model_config):
            raise ValueError("--model-config cannot change the architecture of an --init checkpoint")
        device = torch.device(args.device)
        if device.type == "cuda" and not torch.cuda.is_available():
            raise ValueError(f"--device {args.device}: this torch build has no CUDA device; use --device cpu")
        if args.threads is not None:
            if args.threads < 1:
                raise ValueError("--threads must be >= 1")
            torch.set_num_threads(args.threads)
    except (ValueError, TypeError, RuntimeError) as exc:  # json.JSONDecodeError is a ValueError
        return _fail(str(exc))

    out: Path = args.out
    if out.is_dir():
        return _fail(f"--out {out} is a directory; give a file name such as {out / 'sqf.pt'}")
    try:
        inputs = tuple(split_data_spec(d)[0] for d in args.data) + ((args.init,) if args.init else ())
    except SafetyDatasetError as exc:
        return _fail(str(exc))
    bad = out_file_error(out, overwrite=getattr(args, "overwrite", False), inputs=inputs)  # makes its folder
    if bad:
        return _fail(bad)
    try:  # fail now, not after an hour of training
        probe = out.with_name(f".{out.name}.probe")
        probe.touch()
        probe.unlink()
    except OSError as exc:
        return _fail(f"cannot write --out {out}: {exc.strerror or exc}")

    try:
        done = train_from_file(
            args.data,
            out,
            config,
            None if args.init is not None else model_config,
            progress=not args.no_progress,
            device=device,
            log=None if args.json else print,
            init=args.init,
        )
    except (SafetyDatasetError, CheckpointError) as exc:
        return _fail(str(exc))
    if args.json:
        r = done.result
        summary: dict[str, Any] = {
            "data": [str(p) for p in args.data],
            "out": str(done.checkpoint),
            "train_pairs": done.train_pairs,
            "heldout_pairs": done.heldout_pairs,
            "pairs_per_second": r.pairs_per_second,
            "train_losses": r.train_losses.tolist(),
            "heldout_losses": r.heldout_losses.tolist(),
            "heldout_metrics": None
            if done.heldout_metrics is None
            else {k: m.to_json() for k, m in done.heldout_metrics.items()},
        }
        print(json.dumps(summary, indent=2))
    return 0
