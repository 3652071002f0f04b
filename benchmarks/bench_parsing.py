"""Parsing accuracy under the paper's robustness conditions (Appendix, "Robustness of the Human Video
Parsing Module"): camera angles, lighting and clutter -> percent of correctly identified segments.

Runs on synthetic ``shelving`` demonstrations (:mod:`safemimic.video.synthetic`) by default; the
simulated task demonstrations reuse :func:`safemimic.video.accuracy.evaluate` the same way.

    .venv/bin/python benchmarks/bench_parsing.py [--trials 10] [--seed 0] [--task shelving] [--json]
"""

from __future__ import annotations

import argparse
import json
import time

from safemimic.video.accuracy import evaluate, robustness_cases
from safemimic.video.parser import HumanVideoParser
from safemimic.video.synthetic import TASKS

PAPER = {"camera angle": 86.0, "lighting": 100.0, "clutter": 88.0}  # real videos, GPT-4o labels


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=10, help="demonstrations per condition level")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--task", choices=TASKS, default="shelving")
    ap.add_argument("--tolerance-s", type=float, default=0.5, help="boundary tolerance in seconds")
    ap.add_argument("--json", action="store_true", help="print the table as JSON")
    args = ap.parse_args()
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
