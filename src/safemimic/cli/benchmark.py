"""``safemimic benchmark``: SafeMimic and the baselines over tasks and trials (paper Sec. IV)."""

from __future__ import annotations

import argparse
import functools
import sys
import time
from pathlib import Path

from safemimic.cli.options import (
    METHOD_NAMES,
    add_safety_arguments,
    dataclass_overrides,
    out_dir_error,
    seed_int,
)
from safemimic.evaluation.risk_loader import calibration_error

HELP = (
    "Run SafeMimic and the baselines over tasks x methods x trials; write results.json/.md and success.png."
)


def _csv(value: str) -> list[str]:
    return [v.strip() for v in value.split(",") if v.strip()]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--tasks", default="all", help="comma-separated task names or 'all'")
    parser.add_argument(
        "--methods",
        default="all",
        help=f"comma-separated methods or 'all' ({', '.join(METHOD_NAMES)}; the IL two need policies in "
        "runs/il: README, IL baselines); also, by name only, the diagnostic safemimic_oracle (Algorithm 1 "
        "with the simulator's own outcomes as risks: an upper bound, not a method; it ignores --ckpt), e.g. "
        "'all,safemimic_oracle'",
    )
    parser.add_argument("--trials", type=int, default=5, help="trials per task and method (paper: 5)")
    parser.add_argument("--seed", type=seed_int, default=0, help="first seed; trial k uses seed + k")
    parser.add_argument("--out", type=Path, default=Path("runs/benchmark"))
    parser.add_argument(
        "--workers",
        type=int,
        default=1,
        help="trials run in this many processes, each with 1 torch thread (same results; 2 on 2 cores)",
    )
    add_safety_arguments(parser)
    parser.add_argument(
        "--exploration",
        default=None,
        metavar="JSON",
        help="ExplorationConfig fields to change, for an ablation, e.g. '{\"risk_tie\": 0.05}' "
        "(safemimic/exploration/config.py; results.json records them)",
    )
    parser.add_argument(
        "--experiment",
        default="tasks",
        choices=["tasks", "users-envs"],
        help="tasks: the seven tasks; users-envs: shelving from 3 demonstrators and in 3 layouts (paper Q4)",
    )


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from safemimic.evaluation.benchmark import BenchmarkConfig, run_benchmark, write_outputs
    from safemimic.evaluation.methods import KNOWN_METHODS, METHODS
    from safemimic.evaluation.risk_loader import load_risk
    from safemimic.safety.checkpoint import CheckpointError
    from safemimic.tasks.registry import TASKS

    tasks = list(TASKS) if args.tasks == "all" else _csv(args.tasks)
    methods: list[str] = []
    for m in _csv(args.methods):  # "all" is the paper's six, and may be named beside a diagnostic
        methods += [x for x in (METHODS if m == "all" else (m,)) if x not in methods]
    bad = [t for t in tasks if t not in TASKS] + [m for m in methods if m not in KNOWN_METHODS]
    if bad:
        print(
            f"safemimic benchmark: unknown task/method {bad}; tasks: {list(TASKS)}, "
            f"methods: {list(KNOWN_METHODS)}",
            file=sys.stderr,
        )
        return 2
    if args.trials < 1 or args.workers < 1:
        print("safemimic benchmark: --trials and --workers must be at least 1", file=sys.stderr)
        return 2
    if not tasks or not methods:
        print(
            "safemimic benchmark: --tasks and --methods need at least one name each (or all)", file=sys.stderr
        )
        return 2
    from safemimic.exploration.config import ExplorationConfig

    try:
        exploration = dataclass_overrides(ExplorationConfig, args.exploration, "--exploration")
    except (ValueError, TypeError) as exc:
        print(f"safemimic benchmark: {exc}", file=sys.stderr)
        return 2
    bad_out = calibration_error(args.sqf_calibration, args.sqf_odds_cap) or out_dir_error(args.out)
    if bad_out:  # before the trials, not after them
        print(f"safemimic benchmark: {bad_out}", file=sys.stderr)
        return 2
    try:
        risk = load_risk(
            args.ckpt,
            calibration=args.sqf_calibration,
            cap=args.sqf_odds_cap,
        )
    except (CheckpointError, ValueError) as exc:
        print(f"safemimic benchmark: {exc}", file=sys.stderr)
        return 2
    variants: tuple[tuple[str, str | None], ...] = (("default", None),)
    if args.experiment == "users-envs":  # the 3 demonstrators in the default layout, then the 3 layouts
        from safemimic.tasks.base import STYLES
        from safemimic.tasks.shelving import LAYOUTS

        tasks = ["shelving"]
        variants = tuple((s, None) for s in STYLES) + tuple(("default", lay) for lay in LAYOUTS)
    cfg = BenchmarkConfig(
        tasks=tuple(tasks),
        methods=tuple(methods),
        trials=args.trials,
        seed=args.seed,
        out=args.out,
        variants=variants,
        workers=args.workers,
        exploration=exploration,
    )
    make_risk = functools.partial(
        load_risk, args.ckpt, threads=1, calibration=args.sqf_calibration, cap=args.sqf_odds_cap
    )
    total = len(tasks) * len(methods) * args.trials * len(variants)
    bar = tqdm(total=total, unit="trial", dynamic_ncols=True)
    t0 = time.perf_counter()
    results = run_benchmark(
        cfg, risk, progress=bar.set_description, on_trial=lambda r: bar.update(1), make_risk=make_risk
    )
    bar.close()
    write_outputs(results, args.out)
    print(
        f"wrote {args.out}/results.json, results.md, success.png in {(time.perf_counter() - t0) / 60:.1f} min"
    )
    for m, o in results["overall"].items():
        if o:
            print(
                f"  {m:16s} final success {100 * o['final_success']:5.1f} %  unsafe-action rate "
                f"{100 * o['unsafe_action_rate']:5.2f} %  interventions {o['interventions']:.0f}"
            )
    return 0
