"""``safemimic demo`` (``make demo``): the main job on the embedded default.

Records the human demonstration of the default task with the simulated human, parses it, runs SafeMimic
with the shipped safety checkpoint (or, if it is missing, makes a small one on the spot: a short
collection in the training scenes and a few epochs), prints the report and writes a trace and a Rerun
recording under ``--out``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from safemimic.cli.options import add_safety_arguments, out_dir_error, seed_int
from safemimic.evaluation.risk_loader import calibration_error

HELP = "SafeMimic end to end on the default task (parse the demo, adapt safely, report, write a Rerun file)."
DEFAULT_TASK = "boxing"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", default=DEFAULT_TASK)
    parser.add_argument(
        "--seed",
        type=seed_int,
        default=101,
        help="trial seed; 101 is one on which boxing succeeds (it does on 21 of its development seeds "
        "100-129 and 3 of the 5 unseen ones: see the README's figures)",
    )
    parser.add_argument("--out", type=Path, default=Path("runs/demo"))
    add_safety_arguments(parser, calibration="raw")  # the benchmark's reading, the conservative one


def ensure_checkpoint(ckpt: Path | None, out: Path) -> Path | None:
    """The checkpoint to use: the given one, the shipped one, or a small one trained now."""
    from safemimic.evaluation.risk_loader import default_checkpoint_path

    if ckpt is not None:
        return ckpt
    if default_checkpoint_path().is_file():
        return None
    print("no shipped safety checkpoint: collecting a small dataset and training one now (a few minutes)")
    from safemimic.safety.collect import collect
    from safemimic.safety.train import TrainConfig, train_from_file

    data = out / "sqf_small.h5"
    path = out / "sqf_small.pt"
    collect(data, num_pairs=3000, workers=1, seed=0)
    train_from_file(data, path, TrainConfig(epochs=3, batch_size=64, seed=0))
    return path


def run(args: argparse.Namespace) -> int:
    from safemimic.cli import run_task
    from safemimic.tasks.registry import TASKS

    if args.task not in TASKS:
        print(f"safemimic demo: unknown task {args.task!r}; choose from {', '.join(TASKS)}", file=sys.stderr)
        return 2
    # before a checkpoint is made, where none ships
    bad = calibration_error(args.sqf_calibration, args.sqf_odds_cap) or out_dir_error(args.out)
    if bad:
        print(f"safemimic demo: {bad}", file=sys.stderr)
        return 2
    ckpt = ensure_checkpoint(args.ckpt, args.out)
    ns = argparse.Namespace(
        task=args.task,
        method="safemimic",
        seed=args.seed,
        style="default",
        layout=None,
        ckpt=ckpt,
        sqf_calibration=args.sqf_calibration,
        sqf_odds_cap=args.sqf_odds_cap,
        trace=args.out / "trace.json",
        rerun=args.out / "demo.rrd",
        memory=None,
        json=False,
    )
    code = run_task.run(ns)
    if code == 0:
        print(f"trace: {ns.trace}\nrerun recording: {ns.rerun} (open with `rerun {ns.rerun}`)")
    return code
