"""``safemimic eval-sqf``: metrics of a trained safety Q-function ensemble on a safety dataset.

Example::

    safemimic eval-sqf --ckpt runs/sqf.pt --data runs/safety.h5            # held-out split of training
    safemimic eval-sqf --ckpt runs/sqf.pt --data runs/task_scenes.h5 --split all --json

Per failure mode: AUROC, precision, recall and false-negative rate at the threshold (paper: 0.7), plus
``any``: ``Q_safe = max`` over modes against "some failure happened".
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

HELP = "evaluate a safety Q-function checkpoint on a safety dataset (AUROC, precision, recall, FNR per mode)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--ckpt", required=True, type=Path, help="checkpoint from `safemimic train-sqf`")
    parser.add_argument("--data", required=True, type=Path, help="safety dataset (.h5)")
    parser.add_argument(
        "--split",
        choices=("heldout", "train", "all"),
        default="heldout",
        help="which episodes: the held-out split used in training (default), its train split, or all "
        "(use all for a dataset the ensemble was not trained on)",
    )
    parser.add_argument(
        "--heldout-fraction", type=float, default=None, help="override the split (default: the checkpoint's)"
    )
    parser.add_argument("--split-seed", type=int, default=None, help="override the split seed")
    parser.add_argument("--threshold", type=float, default=None, help="epsilon: unsafe if risk > it (0.7)")
    parser.add_argument("--batch-size", type=int, default=64, help="pairs per inference batch")
    parser.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    parser.add_argument("--json", action="store_true", help="print the metrics as JSON")
    parser.add_argument(
        "--by-family",
        action="store_true",
        help="also the metrics of each scene family (a training family, or task:<name>) on its own",
    )


def _fail(message: str) -> int:
    print(f"safemimic eval-sqf: {message}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    import numpy as np
    import torch

    from safemimic.safety.checkpoint import CheckpointError, load_checkpoint
    from safemimic.safety.dataset import SafetyDataset, SafetyDatasetError
    from safemimic.safety.metrics import SQF_THRESHOLD, ModeMetrics, ensemble_metrics, metrics_table
    from safemimic.safety.train import TrainConfig, predict_dataset

    threshold = SQF_THRESHOLD if args.threshold is None else float(args.threshold)
    if not 0.0 <= threshold <= 1.0:
        return _fail(f"--threshold must lie in [0, 1], got {threshold}")
    if args.batch_size < 1:
        return _fail("--batch-size must be >= 1")
    if args.threads is not None:
        if args.threads < 1:
            return _fail("--threads must be >= 1")
        torch.set_num_threads(args.threads)
    try:
        ckpt = load_checkpoint(args.ckpt)
    except CheckpointError as exc:
        return _fail(str(exc))
    tc = ckpt.train_config or TrainConfig()
    fraction = tc.heldout_fraction if args.heldout_fraction is None else args.heldout_fraction
    split_seed = tc.split_seed if args.split_seed is None else args.split_seed
    try:
        if Path(args.data).is_dir():
            raise SafetyDatasetError(f"{args.data} is a folder; give a dataset file (.h5)")
        if not Path(args.data).is_file():
            raise SafetyDatasetError(f"{args.data}: no such file")
        if args.split != "all" and fraction <= 0:
            raise SafetyDatasetError(
                "the checkpoint was trained without a held-out split; use --split all or --heldout-fraction"
            )
        data = SafetyDataset(args.data, args.split, fraction, split_seed)
        if data.num_points < ckpt.model_config.min_points:
            raise SafetyDatasetError(
                f"{args.data}: clouds of {data.num_points} points, the model needs "
                f">= {ckpt.model_config.min_points}"
            )
    except (SafetyDatasetError, ValueError) as exc:
        return _fail(str(exc))
    if len(data) == 0:
        return _fail(f"{args.data}: the {args.split} split has no pairs")
    trained_on = ckpt.metadata.get("data")  # one path, or a list of the pooled files
    files = [trained_on] if isinstance(trained_on, str) else list(trained_on or [])
    if args.split != "all" and files and Path(args.data).resolve() not in {Path(f) for f in files}:
        print(
            f"safemimic eval-sqf: note: the ensemble was trained on {trained_on}; for another file the "
            f"{args.split!r} split is just a subset of it -- --split all evaluates all of it",
            file=sys.stderr,
        )

    risks = predict_dataset(ckpt.ensemble, data, batch_size=args.batch_size)  # (P, K)
    metrics = ensemble_metrics(risks, data.labels, threshold)
    by_family: dict[str, tuple[int, dict[str, ModeMetrics]]] = {}  # family -> (pairs, metrics)
    if args.by_family:
        pair_family = np.asarray(data.scene_family)[data.episode]  # (P,)
        for fam in sorted(set(pair_family.tolist())):
            rows = pair_family == fam
            by_family[fam] = (
                int(np.count_nonzero(rows)),
                ensemble_metrics(risks[rows], data.labels[rows], threshold),
            )
    if args.json:
        report: dict[str, Any] = {
            "checkpoint": str(args.ckpt),
            "architecture_hash": ckpt.architecture_hash,
            "data": str(args.data),
            "split": args.split,
            "heldout_fraction": fraction,
            "split_seed": split_seed,
            "num_pairs": len(data),
            "num_episodes": data.num_episodes,
            "threshold": threshold,
            "modes": {k: m.to_json() for k, m in metrics.items()},
        }
        if args.by_family:
            report["families"] = {
                fam: {"num_pairs": n, "modes": {k: m.to_json() for k, m in fm.items()}}
                for fam, (n, fm) in by_family.items()
            }
        print(json.dumps(report, indent=2))
    else:
        print(f"{args.ckpt} on {args.data} ({args.split}: {len(data)} pairs, {data.num_episodes} episodes)")
        print(f"threshold {threshold}: unsafe when risk > threshold")
        print(metrics_table(metrics))
        for fam, (n, fm) in by_family.items():
            print(f"\n{fam} ({n} pairs)")
            print(metrics_table(fm))
    return 0
