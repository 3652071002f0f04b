"""``safemimic memory``: train the policy memory and evaluate it (paper Q3, Fig. 7).

* ``safemimic memory train --records R.npz --out runs/memory``: train on stored records;
* ``safemimic memory train --tasks boxing,shelving --out runs/memory``: first run SafeMimic on the tasks
  (initial runs), keep the successes of the Q3 target segments as records, then train;
* ``safemimic memory eval --memory runs/memory/memory.pt --out runs/memory [--json]``: perturbed trials
  without and with the memory; writes ``results.json`` and ``fig7_memory.png``.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

from safemimic.cli.options import out_dir_error, seed_int

HELP = "Train the policy memory on SafeMimic's successes, or evaluate it (exploration with / without)."


def _csv(value: str) -> list[str]:
    return [v.strip() for v in value.split(",") if v.strip()]


METHOD_HELP = (
    "the explorer the memory serves: safemimic (the paper) or explore_no_sqf (Algorithm 1 with no safety "
    "model: measures the memory's effect on the search alone)"
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from safemimic.memory.experiment import EXPLORERS  # the verb needs torch anyway

    sub = parser.add_subparsers(dest="action", metavar="{train,eval}")
    t = sub.add_parser("train", help="train the memory (from records, or from new initial SafeMimic runs)")
    t.add_argument("--records", type=Path, nargs="*", default=[], help="records .npz files to train on")
    t.add_argument("--tasks", default="", help="comma-separated tasks for initial runs, or 'q3' (paper's)")
    t.add_argument("--initial-trials", type=int, default=1, help="initial SafeMimic runs per task")
    t.add_argument("--seed", type=seed_int, default=0)
    t.add_argument("--steps", type=int, default=None, help="gradient steps (default: MemoryTrainConfig)")
    t.add_argument("--horizon", type=int, default=None, help="longest predicted action sequence")
    t.add_argument("--text-encoder", default="minilm", help="minilm (all-MiniLM-L6-v2) | hash (smoke runs)")
    t.add_argument("--ckpt", type=Path, default=None, help="safety checkpoint for the initial runs")
    t.add_argument("--method", default="safemimic", choices=EXPLORERS, help=METHOD_HELP)
    t.add_argument("--out", type=Path, default=Path("runs/memory"))
    e = sub.add_parser("eval", help="perturbed trials without and with the memory (Fig. 7)")
    e.add_argument(
        "--memory",
        type=Path,
        required=True,
        help="memory checkpoint: DIR/memory.pt of `memory train --out DIR`, or DIR",
    )
    e.add_argument("--tasks", default="q3", help="comma-separated tasks, or 'q3' (the paper's targets)")
    e.add_argument("--trials", type=int, default=3, help="evaluation trials per task (paper: 3)")
    e.add_argument("--seed", type=seed_int, default=100, help="trial k uses seed + k")
    e.add_argument("--no-snap", action="store_true", help="use the raw predicted grasp, not the closest mode")
    e.add_argument("--ckpt", type=Path, default=None, help="safety checkpoint (default: the shipped one)")
    e.add_argument("--method", default="safemimic", choices=EXPLORERS, help=METHOD_HELP)
    e.add_argument("--out", type=Path, default=Path("runs/memory"))
    e.add_argument("--json", action="store_true", help="print the summary as JSON")


def _fail(msg: str) -> int:
    print(f"safemimic memory: {msg}", file=sys.stderr)
    return 2


def _targets(tasks: str) -> tuple[tuple, str]:
    from safemimic.memory.experiment import Q3_TARGETS

    if tasks in ("", "q3", "all"):
        return Q3_TARGETS, ""
    names = _csv(tasks)
    known = sorted({t.task for t in Q3_TARGETS})
    bad = [n for n in names if n not in known]
    if bad:
        return (), f"no Q3 targets for tasks {bad}; choose from {known}"
    return tuple(t for t in Q3_TARGETS if t.task in names), ""


def _check_tasks(targets: tuple) -> str:
    try:
        from safemimic.tasks.registry import TASKS
    except ImportError as exc:
        return f"the task registry is not available ({exc}); train from --records instead"
    missing = sorted({t.task for t in targets if t.task not in TASKS})
    return f"tasks {missing} are not registered; known: {list(TASKS)}" if missing else ""


def _risk(ckpt: Path | None, method: str = "safemimic") -> tuple[object, str]:
    from safemimic.evaluation.risk_loader import load_risk
    from safemimic.safety.checkpoint import CheckpointError

    if method == "explore_no_sqf":
        return None, ""
    try:
        return load_risk(ckpt), ""
    except CheckpointError as exc:
        return None, str(exc)


def _train(args: argparse.Namespace) -> int:
    from safemimic.memory.dataset import load_records, save_records
    from safemimic.memory.experiment import ExperimentConfig, SimBackend, collect_records, train_from_records
    from safemimic.memory.model import MemoryConfig
    from safemimic.memory.policy import load_text_encoder
    from safemimic.memory.train import MemoryTrainConfig

    if not args.records and not args.tasks:
        return _fail("train needs --records R.npz or --tasks T1,T2 (initial SafeMimic runs)")
    if args.initial_trials < 1 or (args.steps is not None and args.steps < 1):
        return _fail("--initial-trials and --steps must be at least 1")
    if args.horizon is not None and args.horizon < 1:
        return _fail(f"--horizon must be at least 1, got {args.horizon}")
    bad = out_dir_error(args.out)
    if bad:
        return _fail(bad)
    try:
        encoder = load_text_encoder(args.text_encoder)
    except ValueError as exc:
        return _fail(str(exc))
    model = MemoryConfig() if args.horizon is None else replace(MemoryConfig(), horizon=args.horizon)
    tc = MemoryTrainConfig(seed=args.seed)
    if args.steps is not None:
        tc = replace(tc, steps=args.steps)
    records = []
    for p in args.records:
        try:
            records += load_records(p)
        except ValueError as exc:
            return _fail(str(exc))
    targets, err = _targets(args.tasks) if args.tasks else ((), "")
    cfg = ExperimentConfig(
        targets=targets or ExperimentConfig().targets,
        initial_trials=args.initial_trials,
        seed=args.seed,
        model=model,
        train=tc,
    )
    if args.tasks:
        err = err or _check_tasks(targets)
        if err:
            return _fail(err)
        risk, err = _risk(args.ckpt, args.method)
        if err:
            return _fail(err)
        new, runs = collect_records(
            cfg, SimBackend(risk, method=args.method), args.out, progress=lambda s: print(s, file=sys.stderr)
        )
        records += new
        for r in runs:
            print(
                f"  {r['task']} seed {r['seed']}: task completed {r['final_success']}; records of the "
                f"target segments that succeeded: {r['records'] or 'none'}"
            )
    if not records:
        return _fail("no records to train on: no target segment succeeded; run more --initial-trials")
    args.out.mkdir(parents=True, exist_ok=True)
    save_records(args.out / "records.npz", records)
    mem = train_from_records(records, encoder, args.out / "memory.pt", cfg)
    print(f"wrote {args.out / 'memory.pt'} ({len(records)} records; knows {sorted(mem.texts)})")
    return 0


def _eval(args: argparse.Namespace) -> int:
    from safemimic.memory.experiment import ExperimentConfig, SimBackend, evaluate, write_results
    from safemimic.memory.policy import PolicyMemory
    from safemimic.memory.train import MemoryCheckpointError

    if args.trials < 1:
        return _fail("--trials must be at least 1")
    bad = out_dir_error(args.out)
    if bad:
        return _fail(bad)
    targets, err = _targets(args.tasks)
    if err:
        return _fail(err)
    try:
        memory = PolicyMemory.load(args.memory)
    except MemoryCheckpointError as exc:
        return _fail(str(exc))
    err = _check_tasks(targets)
    if err:
        return _fail(err)
    risk, err = _risk(args.ckpt, args.method)
    if err:
        return _fail(err)
    cfg = ExperimentConfig(
        targets=targets, eval_trials=args.trials, eval_seed=args.seed, snap_grasps=not args.no_snap
    )
    backend = SimBackend(risk, method=args.method)
    rows = evaluate(cfg, backend, memory, args.out, progress=lambda s: print(s, file=sys.stderr))
    run = {
        "memory": str(args.memory),
        "memory_metadata": memory.metadata,
        "method": args.method,
        "safety_checkpoint": "not used" if args.method == "explore_no_sqf" else str(args.ckpt or "shipped"),
        "tasks": args.tasks,
    }
    results = write_results(args.out, cfg, rows, run=run)
    if args.json:
        print(json.dumps(results["summary"], indent=2))
    else:
        for label, c in results["summary"].items():
            red, n = c["reduction"], c["paired_trials"]
            if not n:
                print(f"  {label:36s} no trial reached it in both conditions")
                continue
            change = 0 if red is None else round(-100 * red)
            head = f"  {label:36s} explored without {c['without']['mean']:.1f}, with {c['with']['mean']:.1f}"
            tail = f"change {change:+d} %" if change else "no change"
            print(f"{head}  ({tail}) over {n} paired trials")
        print(f"wrote {args.out / 'results.json'} and {args.out / 'fig7_memory.png'}")
    return 0


def run(args: argparse.Namespace) -> int:
    if args.action == "train":
        return _train(args)
    if args.action == "eval":
        return _eval(args)
    return _fail("choose a subcommand: train or eval (see safemimic memory --help)")
