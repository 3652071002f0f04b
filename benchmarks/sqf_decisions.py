"""How the safety checkpoint's filter does on the candidate sets SafeMimic actually scores.

SafeMimic runs as in the benchmark (Algorithm 1 with the checkpoint, raw outputs against epsilon); every
candidate set it scores is also executed in a shadow copy of the task's world (``evaluation.oracle``),
so each candidate gets the simulator's truth: the per-mode metrics on the explorer's own candidates,
filtered ones included (which the recorded transitions of ``collect --task-scenes`` never execute), and
the decisions the filter got wrong: *false dead ends* (a safe candidate existed and the SQF filtered
every safe one) and *passed failures* (the lowest-risk kept candidate fails). Evaluation only, in the
task scenes; nothing here trains.

    .venv/bin/python benchmarks/sqf_decisions.py --tasks all --seeds 100-104 [--workers 2]
        [--ckpt runs/sqf.pt] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from safemimic.evaluation.binding import prepare_trial
from safemimic.evaluation.methods import run_method
from safemimic.evaluation.oracle import AuditedRisk, OracleRisk, decision_audit
from safemimic.evaluation.risk_loader import load_risk
from safemimic.tasks.registry import TASKS

_RISK: list[Any] = []


def _init(ckpt: str | None) -> None:
    _RISK[:] = [load_risk(ckpt, threads=1)]


def _trial(job: tuple[str, int]) -> tuple[list[Any], bool]:
    task, seed = job
    trial = prepare_trial(task, seed)
    audited = AuditedRisk(_RISK[0], OracleRisk.for_task(trial.task, trial.robot), task)
    result, _ = run_method("safemimic", trial, audited, seed=seed)
    return audited.calls, result.final_success


def _r(x: float | None) -> str:
    return "-" if x is None else f"{x:.3f}"


def _seeds(text: str) -> list[int]:
    """``"100"`` or ``"100-104"``; an argparse type, so a bad range is a usage error."""
    lo, _, hi = text.partition("-")
    try:
        seeds = list(range(int(lo), int(hi or lo) + 1))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a seed or a range LO-HI, got {text!r}") from None
    if not seeds:
        raise argparse.ArgumentTypeError(f"empty seed range {text!r}: LO must not exceed HI")
    return seeds


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", default="all", help="comma-separated task names or 'all'")
    p.add_argument("--seeds", type=_seeds, default="100-104", help="a seed or a range LO-HI")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--ckpt", default=None, help="safety checkpoint (default: the shipped one)")
    p.add_argument("--json", default=None, help="also write the figures here")
    a = p.parse_args()
    tasks = list(TASKS) if a.tasks == "all" else a.tasks.split(",")
    unknown = [t for t in tasks if t not in TASKS]
    if unknown:
        p.error(f"unknown tasks {unknown}; choose from {list(TASKS)}")
    if a.workers < 1:
        p.error(f"--workers must be at least 1, got {a.workers}")
    if a.json and not Path(a.json).resolve().parent.is_dir():  # before the run, not after it
        p.error(f"--json {a.json}: its folder does not exist")
    jobs = [(t, s) for t in tasks for s in a.seeds]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(a.workers, initializer=_init, initargs=(a.ckpt,)) as ex:
        out = list(ex.map(_trial, jobs))
    calls = [c for cs, _ in out for c in cs]
    report: dict[str, Any] = {"trials": len(jobs), "successes": sum(ok for _, ok in out)}
    report["all"] = decision_audit(calls)
    for t in tasks:
        mine = [c for c in calls if c[2] == t]
        if mine:
            report[t] = decision_audit(mine)
    minutes = (time.perf_counter() - t0) / 60
    print(f"trials: {len(jobs)} ({report['successes']} successes) in {minutes:.1f} min")
    print("scope | calls | candidates | truly unsafe | false dead ends | passed failures | AUROC / FNR (any)")
    for k in ["all", *tasks]:
        r = report.get(k)
        if r is None:
            continue
        m = r["metrics"]["any"]
        print(
            f"{k} | {r['calls']} | {r['candidates']} | {100 * r['truly_unsafe_share']:.1f} % | "
            f"{r['false_dead_ends']} / {r['calls_with_a_safe_candidate']} | {r['passed_failures']} | "
            f"{_r(m['auroc'])} / {_r(m['false_negative_rate'])}"
        )
    print("mode | AUROC | precision | recall | FNR | positives")
    for name, m in report["all"]["metrics"].items():
        print(
            f"{name} | {m['auroc']} | {m['precision']} | {m['recall']} | {m['false_negative_rate']} | "
            f"{m['num_positive']}"
        )
    if a.json:
        with open(a.json, "w") as f:
            json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
