"""``safemimic run``: SafeMimic (or a baseline) on one task, with a trace and optionally a Rerun file."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from safemimic.cli.options import METHOD_NAMES, add_safety_arguments, out_file_error, seed_int
from safemimic.evaluation.risk_loader import calibration_error

HELP = "Run SafeMimic (or a baseline) on one task: parse its demonstration, adapt, report."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", required=True, help="task name (see `safemimic tasks`)")
    parser.add_argument(
        "--method",
        default="safemimic",
        help=f"{' | '.join(METHOD_NAMES)} (the IL two need policies in runs/il: README, IL baselines); "
        "or the diagnostic safemimic_oracle (the simulator's own outcomes as risks: an upper bound)",
    )
    parser.add_argument("--seed", type=seed_int, default=0)
    parser.add_argument("--style", default="default", help="demonstrator style")
    parser.add_argument("--layout", default=None, help="environment layout (shelving)")
    add_safety_arguments(parser)
    parser.add_argument("--trace", type=Path, default=None, help="write the exploration trace (JSON) here")
    parser.add_argument("--rerun", type=Path, default=None, help="write a Rerun recording (.rrd) here")
    parser.add_argument(
        "--memory",
        type=Path,
        default=None,
        help="policy memory checkpoint (`safemimic memory train --out DIR`: DIR/memory.pt, or DIR); the "
        "segments it knows take their grasp and actions from it (safemimic and explore_no_sqf only)",
    )
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    from safemimic.evaluation.binding import prepare_trial
    from safemimic.evaluation.il import ILCheckpointError
    from safemimic.evaluation.methods import KNOWN_METHODS, run_method
    from safemimic.evaluation.risk_loader import load_risk
    from safemimic.exploration.trace import Trace
    from safemimic.safety.checkpoint import CheckpointError
    from safemimic.tasks.registry import variant_error

    err: str | None = variant_error(args.task, args.style, args.layout)
    err = err or calibration_error(args.sqf_calibration, args.sqf_odds_cap)
    if err:
        print(f"safemimic run: {err}", file=sys.stderr)
        return 2
    if args.method not in KNOWN_METHODS:
        print(
            f"safemimic run: unknown method {args.method!r}; choose from {', '.join(KNOWN_METHODS)}",
            file=sys.stderr,
        )
        return 2
    for flag, path in (("--trace", args.trace), ("--rerun", args.rerun)):
        bad = out_file_error(path, flag, overwrite=True) if path is not None else None
        if bad:  # before the run, not after it
            print(f"safemimic run: {bad}", file=sys.stderr)
            return 2
    memory = None
    memory_path = getattr(args, "memory", None)  # (callers building a Namespace may leave it out)
    if memory_path is not None:
        from safemimic.memory.experiment import EXPLORERS
        from safemimic.memory.policy import MemoryCheckpointError, PolicyMemory

        if args.method not in EXPLORERS:
            print(
                f"safemimic run: --memory serves an explorer ({' or '.join(EXPLORERS)}), not {args.method}",
                file=sys.stderr,
            )
            return 2
        try:
            memory = PolicyMemory.load(memory_path, seed=args.seed)
        except MemoryCheckpointError as exc:
            print(f"safemimic run: {exc}", file=sys.stderr)
            return 2
    risk = None
    if args.method in ("safemimic", "direct_sqf", "il_all_safe", "il_successful"):
        try:
            risk = load_risk(
                args.ckpt,
                calibration=args.sqf_calibration,
                cap=args.sqf_odds_cap,
            )
        except (CheckpointError, ValueError) as exc:
            print(f"safemimic run: {exc}", file=sys.stderr)
            return 2
    trial = prepare_trial(args.task, args.seed, style=args.style, layout=args.layout)
    remembered: list[str] = []
    if memory is not None:
        from safemimic.exploration.grasp_modes import GraspModeSampler
        from safemimic.memory.policy import apply_memory

        before = list(trial.goals)
        trial.goals = apply_memory(
            trial.goals, memory, trial.robot.observe, task=args.task, snap_to=GraspModeSampler()
        )
        remembered = [g.name for g, old in zip(trial.goals, before, strict=True) if g is not old]
    trace = Trace()
    recorder = None
    if args.rerun is not None:
        from safemimic.exploration.rerun_recorder import RerunRecorder

        recorder = RerunRecorder(args.rerun)
    try:
        result, trace = run_method(args.method, trial, risk, seed=args.seed, trace=trace, recorder=recorder)
    except ILCheckpointError as exc:
        print(f"safemimic run: {exc}", file=sys.stderr)
        return 2
    if recorder is not None:
        recorder.close()
    if args.trace is not None:
        trace.save(args.trace)
    if args.json:
        out = result.to_dict()
        if memory is not None:
            out["memory_segments"] = remembered
        print(json.dumps(out, indent=2))
    else:
        print(f"{args.task} / {args.method} / seed {args.seed}: final success {result.final_success}")
        if memory is not None:
            known = ", ".join(remembered) or "no segment of this task (all follow the human)"
            print(f"  from the memory: {known}")
        for name, ok in zip(result.stage_names, result.stage_success, strict=True):
            print(f"  {'ok ' if ok else '-- '} {name}")
        print(
            f"  executed {result.executed_actions} actions, unsafe {result.unsafe_actions} "
            f"({100 * result.unsafe_rate:.1f} %; a failure began in {result.caused_unsafe_actions}), "
            f"explored {result.explored_actions}, "
            f"robot time {result.robot_time_s:.0f} s, wall {result.wall_time_s:.0f} s"
        )
        for w in result.warnings:
            print(f"  warning: {w}")
        if result.stopped:
            print(f"  stopped: {result.stopped}")
    return 0
