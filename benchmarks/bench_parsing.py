"""Parsing accuracy under the paper's robustness conditions (Appendix, "Robustness of the Human Video
Parsing Module"): camera angles, lighting and clutter -> percent of correctly identified segments.

Runs on synthetic ``shelving`` demonstrations (:mod:`safemimic.video.synthetic`) by default; the
simulated task demonstrations reuse :func:`safemimic.video.accuracy.evaluate` the same way.

    .venv/bin/python benchmarks/bench_parsing.py [--trials 10] [--seed 0] [--task shelving] [--json]
    .venv/bin/python benchmarks/bench_parsing.py --task-demos [--seeds 20] [--trials 2] [--json]

``--task-demos`` parses the kinematic-human demonstrations of the seven evaluation tasks
(:func:`safemimic.demos.generator.record_demo`): per task, the number of seeds whose parsed sequence
(type, verb, objects) equals the ground truth at the default noise, then the same robustness table
as for the synthetic demonstrations over every task (:func:`safemimic.video.accuracy.task_demo_cases`:
``--trials`` demonstrations per task and condition level), and its per-task breakdown.
"""

from __future__ import annotations

import argparse
import json
import time

from safemimic.video.accuracy import evaluate, robustness_cases, task_demo_cases
from safemimic.video.parser import HumanVideoParser
from safemimic.video.synthetic import TASKS

PAPER = {"camera angle": 86.0, "lighting": 100.0, "clutter": 88.0}  # real videos, GPT-4o labels


def task_demos(seeds: int, trials: int, seed: int, tolerance_s: float, as_json: bool) -> None:
    """Print the ``--task-demos`` tables (see the module docstring)."""
    from safemimic.demos.generator import record_demo  # noqa: PLC0415 - needs mujoco
    from safemimic.tasks import TASKS as TASK_NAMES  # noqa: PLC0415
    from safemimic.video.parser import parse_track  # noqa: PLC0415

    t0 = time.perf_counter()
    exact: dict[str, int] = {}
    for name in TASK_NAMES:
        ok = 0
        for s in range(seeds):
            tr = record_demo(name, s)
            gt = [(g.type, g.label) for g in tr.ground_truth or ()]
            ok += [(p.type, p.label) for p in parse_track(tr)] == gt
        exact[name] = ok
    t1 = time.perf_counter()
    cases = task_demo_cases(trials, seed, TASK_NAMES)
    parser = HumanVideoParser()
    table = evaluate(cases, parser, tolerance_s)
    per_task = {
        name: evaluate([c for c in cases if c.name.startswith(name + "/")], parser, tolerance_s)
        for name in TASK_NAMES
    }
    t2 = time.perf_counter()
    if as_json:
        out = {
            "exact_sequences": {k: {"correct": v, "seeds": seeds} for k, v in exact.items()},
            "all_tasks": table.to_dict(),
            "per_task": {k: t.to_dict() for k, t in per_task.items()},
            "paper": PAPER,
        }
        print(json.dumps(out, indent=2))
        return
    print(
        "task demonstrations: exact segment sequence (type, verb, objects), "
        f"seeds 0-{seeds - 1}, default noise"
    )
    for name, ok in exact.items():
        print(f"  {name:<17} {ok:>2}/{seeds}")
    print(
        f"\nparsing accuracy, the {len(TASK_NAMES)} tasks' demonstrations, geometric labeller, "
        f"{trials} trials per task and level, seed {seed}"
    )
    print(table.format())
    print("paper (real videos, VLM): " + ", ".join(f"{k} {v:.0f} %" for k, v in PAPER.items()))
    levels = [r.level for r in table.rows]
    print("\n% correct per task and level")
    print(f"{'task':<17} " + " ".join(f"{lv[:9]:>9}" for lv in levels))
    for name, t in per_task.items():
        pct = {r.level: r.percent for r in t.rows}
        print(f"{name:<17} " + " ".join(f"{pct[lv]:9.1f}" for lv in levels))
    if table.failures:
        print(f"\n{len(table.failures)} wrong segments, e.g.:")
        for case, label, reason in table.failures[:10]:
            print(f"  {case}: {label}: {reason}")
    print(f"\nexact sequences in {t1 - t0:.1f} s, {len(cases)} condition tracks in {t2 - t1:.1f} s")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--trials",
        type=int,
        default=None,
        dest="trials_given",
        help="demonstrations per condition level (per task with --task-demos); default 10 (2 per task)",
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--task", choices=TASKS, default="shelving")
    ap.add_argument("--tolerance-s", type=float, default=0.5, help="boundary tolerance in seconds")
    ap.add_argument("--json", action="store_true", help="print the table as JSON")
    ap.add_argument("--task-demos", action="store_true", help="the seven tasks' demonstrations instead")
    ap.add_argument("--seeds", type=int, default=20, help="--task-demos: seeds for the exact-sequence rate")
    args = ap.parse_args()
    if args.task_demos:
        trials = 2 if args.trials_given is None else args.trials_given
        task_demos(args.seeds, trials, args.seed, args.tolerance_s, args.json)
        return 0
    t0 = time.perf_counter()
    trials = 10 if args.trials_given is None else args.trials_given
    cases = robustness_cases(trials, args.seed, args.task)
    t1 = time.perf_counter()
    table = evaluate(cases, HumanVideoParser(), args.tolerance_s)
    t2 = time.perf_counter()
    if args.json:
        print(json.dumps({**table.to_dict(), "paper": PAPER}, indent=2))
        return 0
    print(f"parsing accuracy, synthetic '{args.task}' demonstrations, geometric labeller, seed {args.seed}")
    print(table.format())
    print("paper (real videos, VLM): " + ", ".join(f"{k} {v:.0f} %" for k, v in PAPER.items()))
    print(f"{len(cases)} tracks: generated in {t1 - t0:.2f} s, parsed and scored in {t2 - t1:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
