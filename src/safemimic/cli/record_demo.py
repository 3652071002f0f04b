"""``safemimic record-demo``: a simulated human performs a task; write the human track (HDF5)."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from safemimic.cli.options import out_file_error, seed_int

HELP = "perform a task with a kinematic human and write a human track file (with ground-truth segments)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", required=True, help="task name (see `safemimic tasks`)")
    parser.add_argument("--seed", type=seed_int, default=0, help="seed of the tracker noise")
    parser.add_argument("--out", required=True, help="output .h5 path")
    parser.add_argument("--style", default="default", help="demonstrator: default, hasty_tall, slow_short")
    parser.add_argument("--layout", default=None, help="shelving only: sink_shelf, bookshelf, side_shelf")
    parser.add_argument(
        "--keyframes", type=int, default=0, help="RGB keyframes to render (needs MUJOCO_GL=egl)"
    )
    parser.add_argument("--clean", action="store_true", help="no tracker noise")
    parser.add_argument("--overwrite", action="store_true", help="replace --out if it exists")


def run(args: argparse.Namespace) -> int:
    from safemimic.demos.generator import DemoConfig, write_demo
    from safemimic.tasks.registry import TASKS, make_task, variant_error
    from safemimic.video.track import TrackNoise

    err = variant_error(args.task, args.style, args.layout)
    if err:
        print(f"safemimic record-demo: {err}", file=sys.stderr)
        return 2
    if args.keyframes < 0:
        print(f"safemimic record-demo: --keyframes must be >= 0, got {args.keyframes}", file=sys.stderr)
        return 2
    bad = out_file_error(Path(args.out), overwrite=getattr(args, "overwrite", False))
    if bad:
        print(f"safemimic record-demo: {bad}", file=sys.stderr)
        return 2
    config = TASKS[args.task].default_config()
    if args.layout is not None:
        config = dataclasses.replace(config, layout=args.layout)
    demo = DemoConfig(style=args.style, keyframes=args.keyframes)
    if args.clean:
        demo = dataclasses.replace(demo, noise=TrackNoise())
    path = write_demo(make_task(args.task, config), args.out, seed=args.seed, config=demo)
    print(f"wrote {path}")
    return 0
