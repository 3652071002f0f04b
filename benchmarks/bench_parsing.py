"""Parsing accuracy under the paper's robustness conditions (Appendix, "Robustness of the Human Video
Parsing Module"): camera angles, lighting and clutter -> percent of correctly identified segments.

Runs on synthetic ``shelving`` demonstrations (:mod:`safemimic.video.synthetic`) by default; the
simulated task demonstrations reuse :func:`safemimic.video.accuracy.evaluate` the same way.

    .venv/bin/python benchmarks/bench_parsing.py [--trials 10] [--seed 0] [--task shelving] [--json]
    .venv/bin/python benchmarks/bench_parsing.py --task-demos [--seeds 20] [--trials 2]

``--task-demos`` parses the kinematic-human demonstrations of the seven evaluation tasks
(:func:`safemimic.demos.generator.record_demo`): per task, the percentage of seeds whose parsed
sequence (type, verb, objects) equals the ground truth at the default noise, and the segment
accuracy under every condition level of :data:`safemimic.video.accuracy.CONDITIONS`.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from typing import Any

from safemimic.video.accuracy import _BASE, CONDITIONS, EvalCase, evaluate, robustness_cases
from safemimic.video.parser import HumanVideoParser
from safemimic.video.synthetic import TASKS

PAPER = {"camera angle": 86.0, "lighting": 100.0, "clutter": 88.0}  # real videos, GPT-4o labels


def task_demos(seeds: int, trials: int, tolerance_s: float) -> None:
    """Print the per-task table of ``--task-demos`` (see the module docstring)."""
    from safemimic.demos.generator import DemoConfig, record_demo  # noqa: PLC0415 - needs mujoco
    from safemimic.tasks import TASKS as TASK_NAMES  # noqa: PLC0415
    from safemimic.video.parser import parse_track  # noqa: PLC0415
    from safemimic.video.track import TrackNoise  # noqa: PLC0415

    levels = [(f, lv) for f, lvs in CONDITIONS.items() for lv in lvs]
    print(
        f"task demonstrations: exact sequence over seeds 0-{seeds - 1} (default noise); "
        f"segment accuracy (%) per condition level, {trials} seeds each"
    )
    head = f"{'task':<17} {'exact':>6} " + " ".join(f"{lv[:9]:>9}" for _, lv in levels)
    print(head)
    t0 = time.perf_counter()
    for name in TASK_NAMES:
        ok = 0
        for seed in range(seeds):
            tr = record_demo(name, seed)
            gt = [(g.type, g.label) for g in tr.ground_truth or ()]
            ok += [(p.type, p.label) for p in parse_track(tr)] == gt
        accs = []
        for factor, level in levels:
            over = CONDITIONS[factor][level]
            params: dict[str, Any] = dict(_BASE)
            params.update({k: v for k, v in over.items() if k != "distractors"})
            params["num_distractors"] = int(over.get("distractors", (2, 2))[1])
            cfg = dataclasses.replace(DemoConfig(), noise=TrackNoise(**params))
            cases = []
            for k in range(trials):
                tr = record_demo(name, 1000 + k, cfg)
                assert tr.ground_truth is not None
                cases.append(EvalCase(tr, tr.ground_truth, factor, level, f"{name}/{level}/{k}"))
            table = evaluate(cases, HumanVideoParser(), tolerance_s)
            accs.append(table.percent())
        print(f"{name:<17} {100.0 * ok / seeds:5.0f}% " + " ".join(f"{a:9.0f}" for a in accs))
    print(f"in {time.perf_counter() - t0:.1f} s")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=10, help="demonstrations per condition level")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--task", choices=TASKS, default="shelving")
    ap.add_argument("--tolerance-s", type=float, default=0.5, help="boundary tolerance in seconds")
    ap.add_argument("--json", action="store_true", help="print the table as JSON")
    ap.add_argument("--task-demos", action="store_true", help="the seven tasks' demonstrations instead")
    ap.add_argument("--seeds", type=int, default=20, help="--task-demos: seeds for the exact-sequence rate")
    args = ap.parse_args()
    if args.task_demos:
        task_demos(args.seeds, min(args.trials, 2) if args.trials == 10 else args.trials, args.tolerance_s)
        return 0
    t0 = time.perf_counter()
    cases = robustness_cases(args.trials, args.seed, args.task)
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
