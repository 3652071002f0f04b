"""``safemimic collect``: safety data in the randomized training scenes (or, with ``--task-scenes``,
evaluation transitions in the task scenes)."""

from __future__ import annotations

import argparse
import socket
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from safemimic.safety.collect import CollectConfig, CollectSummary

HELP = (
    "Collect labelled (point cloud, proprioception, action, failure labels) pairs for the safety "
    "Q-functions in domain-randomized training scenes. Resumes an interrupted --out file."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from safemimic.safety.collect import DEFAULT_FAMILIES, DEFAULT_PAIRS

    parser.add_argument("--out", required=True, type=Path, help="HDF5 dataset to create or resume")
    parser.add_argument(
        "--pairs",
        type=int,
        default=DEFAULT_PAIRS,
        help=f"target number of pairs in the file (default {DEFAULT_PAIRS}, the paper's count); episodes are "
        "written whole, so the file ends with this many or a few more",
    )
    parser.add_argument("--workers", type=int, default=2, help="1: in-process; >= 2: local Ray (default 2)")
    parser.add_argument("--seed", type=int, default=0, help="collection seed (default 0)")
    parser.add_argument("--ray-address", default=None, help="join this Ray cluster instead of a local one")
    parser.add_argument(
        "--families",
        nargs="+",
        default=list(DEFAULT_FAMILIES),
        help=f"scene families, round robin (default: {' '.join(DEFAULT_FAMILIES)})",
    )
    parser.add_argument(
        "--task-scenes",
        action="store_true",
        help="instead: record evaluation transitions in the task scenes (never for training)",
    )
    parser.add_argument("--pairs-per-task", type=int, default=200, help="with --task-scenes (default 200)")
    parser.add_argument(
        "--task-source",
        choices=("random", "exploration"),
        default="random",
        help="with --task-scenes: short random rollouts from each task's start (default), or every "
        "candidate the explorer executes while adapting the task's demonstration",
    )
    parser.add_argument(
        "--trials", type=int, default=None, help="with --task-source exploration: trials per task (default 5)"
    )
    parser.add_argument(
        "--tasks",
        nargs="+",
        default=None,
        help="with --task-source exploration: task names (default: all seven)",
    )
    parser.add_argument(
        "--method",
        default=None,
        help="with --task-source exploration: explore_no_sqf (default: no safety model steers, so the "
        "file evaluates any checkpoint) or safemimic (the shipped checkpoint's own decisions)",
    )
    parser.add_argument(
        "--planner",
        default=None,
        metavar="JSON",
        help="override PlannerConfig fields, e.g. '{\"pull_off_axis\": 0.2}' (resume with the same)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _fail(msg: str) -> int:
    print(f"safemimic collect: {msg}", file=sys.stderr)
    return 2


def ray_address_error(address: str, timeout: float = 5.0) -> str | None:
    """Why ``--ray-address`` cannot be joined (None: something listens there, or Ray finds it: ``auto``).

    Checked with one TCP connection before Ray starts, because ``ray.init`` retries a dead address for
    minutes before it fails. Takes ``HOST:PORT`` (the head's GCS port) or ``ray://HOST:PORT`` (Ray Client).
    """
    if address in ("auto", "local"):
        return None
    host, sep, port = address.split("://", 1)[-1].rpartition(":")
    host = host.strip("[]")  # [::1]:6379
    if not sep or not host or not (port.isascii() and port.isdigit()):
        return f"--ray-address {address!r} is not HOST:PORT, ray://HOST:PORT or auto"
    if not 0 < int(port) < 65536:
        return f"--ray-address {address!r}: port {port} is not in 1-65535"
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except socket.gaierror as exc:
        return f"--ray-address {address}: cannot resolve host {host!r} ({exc.strerror or exc}); check it"
    except OSError as exc:
        return (
            f"--ray-address {address}: nothing answers there ({exc.strerror or exc}); start the cluster "
            "(`ray start --head` prints the address) or leave --ray-address out to collect locally"
        )
    return None


def _task_factories() -> dict:
    """Scene factories of the registered tasks (imported only here, only for --task-scenes)."""
    import importlib

    try:
        registry = importlib.import_module("safemimic.tasks.registry")
    except ModuleNotFoundError as exc:
        raise ValueError("--task-scenes needs safemimic.tasks.registry, which this version lacks") from exc
    factories = getattr(registry, "scene_factories", None)
    if factories is None:
        raise ValueError("safemimic.tasks.registry has no scene_factories(); cannot build the task scenes")
    return dict(factories())


def _explore_transitions(args: argparse.Namespace) -> CollectSummary:
    """``--task-scenes --task-source exploration``: trials ``seed .. seed + trials - 1`` of each task."""
    from safemimic.evaluation.transitions import METHODS, record_explore_transitions
    from safemimic.tasks import TASKS

    trials = 5 if args.trials is None else args.trials
    method = "explore_no_sqf" if args.method is None else args.method
    if trials < 1:
        raise ValueError(f"--trials must be >= 1, got {trials}")
    if method not in METHODS:
        raise ValueError(f"--method {method!r}: choose from {', '.join(METHODS)}")
    tasks = list(TASKS) if args.tasks is None else list(args.tasks)
    unknown = [t for t in tasks if t not in TASKS]
    if unknown:
        raise ValueError(f"unknown tasks {unknown}; choose from {', '.join(TASKS)}")

    def make_risk() -> object:
        from safemimic.evaluation.risk_loader import load_risk
        from safemimic.safety.checkpoint import CheckpointError

        try:
            return load_risk(None)
        except CheckpointError as exc:
            raise ValueError(str(exc)) from None

    def say(task: str, seed: int, pairs: int) -> None:
        if not args.quiet:
            print(f"{task} seed {seed}: {pairs} pairs", flush=True)

    return record_explore_transitions(
        args.out,
        tasks,
        range(args.seed, args.seed + trials),
        method=method,
        make_risk=make_risk,
        progress=say,
    )


def _collect_config(text: str | None) -> CollectConfig:
    """The CollectConfig with ``--planner`` overrides (JSON object of PlannerConfig fields)."""
    from safemimic.cli.options import dataclass_overrides
    from safemimic.safety.collect import CollectConfig
    from safemimic.safety.planner import PlannerConfig

    return CollectConfig(planner=dataclass_overrides(PlannerConfig, text, "--planner"))


def run(args: argparse.Namespace) -> int:
    from safemimic.safety.collect import collect, collect_task_transitions
    from safemimic.safety.dataset import SafetyDatasetError

    if args.pairs < 1:
        return _fail(f"--pairs must be >= 1, got {args.pairs}")
    if args.workers < 1:
        return _fail(f"--workers must be >= 1, got {args.workers}")
    if args.out.exists() and args.out.is_dir():
        return _fail(f"--out {args.out} is a directory; give a .h5 file path")
    if args.task_source != "random" and not args.task_scenes:
        return _fail("--task-source chooses how --task-scenes records; add --task-scenes")
    options = {"--trials": args.trials, "--tasks": args.tasks, "--method": args.method}
    given = [flag for flag, value in options.items() if value is not None]
    if given and args.task_source != "exploration":
        return _fail(f"{' '.join(given)} only apply with --task-scenes --task-source exploration")
    if args.task_source == "exploration" and (args.ray_address or args.workers != 2):
        return _fail("--task-source exploration runs its trials one by one: drop --workers/--ray-address")
    if args.task_scenes and args.planner:
        return _fail("--planner has no effect with --task-scenes (no scripted planner runs there); drop it")
    if args.ray_address is not None and args.task_scenes:
        return _fail("--ray-address applies to the training scenes' collection, not --task-scenes; drop it")
    if args.ray_address is not None:
        bad = ray_address_error(args.ray_address)
        if bad:
            return _fail(bad)
    try:
        config = _collect_config(args.planner)
    except (ValueError, TypeError) as exc:  # json.JSONDecodeError is a ValueError
        return _fail(str(exc))
    try:
        if args.task_scenes and args.task_source == "exploration":
            summary = _explore_transitions(args)
        elif args.task_scenes:
            if args.pairs_per_task < 1:
                return _fail(f"--pairs-per-task must be >= 1, got {args.pairs_per_task}")
            summary = collect_task_transitions(
                _task_factories(), args.out, args.pairs_per_task, seed=args.seed
            )
        else:
            summary = collect(
                args.out,
                num_pairs=args.pairs,
                workers=args.workers,
                seed=args.seed,
                ray_address=args.ray_address,
                families=args.families,
                config=config,
                progress=not args.quiet,
            )
    except (ValueError, SafetyDatasetError) as exc:
        return _fail(str(exc))
    print(
        f"{summary.path}: {summary.num_pairs} pairs in {summary.num_episodes} episodes "
        f"({summary.new_pairs} new, {summary.skipped_episodes} episodes resumed) in {summary.seconds:.1f} s "
        f"= {summary.pairs_per_second:.1f} pairs/s"
    )
    print(f"positive rates: {summary.rates_line()}")
    print("goal reached: " + " ".join(f"{k}={v:.2f}" for k, v in summary.goal_rate.items()))
    return 0
