"""The benchmark: tasks x methods x trials, with the paper's metrics, tables and accumulated-success plot.

``run_benchmark`` writes ``DIR/results.json`` (per task and method: accumulated success per stage, final
success, executed / unsafe actions, unsafe-action rate, interventions, exploration count, simulated robot
time, wall time; and every trial), ``DIR/results.md`` (tables like the paper's) and ``DIR/success.png``
(accumulated success per stage, one panel per task, like the paper's Fig. 4).
"""

from __future__ import annotations

import dataclasses
import json
import multiprocessing
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from safemimic.evaluation.binding import DEFAULT_CACHE, prepare_trial
from safemimic.evaluation.methods import LABELS, METHODS, TrialResult, run_method
from safemimic.exploration.config import ExplorationConfig
from safemimic.exploration.risk import RiskModel


@dataclass(frozen=True)
class BenchmarkConfig:
    tasks: tuple[str, ...]
    methods: tuple[str, ...] = METHODS
    trials: int = 5  # the paper's five trials per task
    seed: int = 0
    out: Path = Path("runs/benchmark")
    cache: Path = DEFAULT_CACHE
    exploration: ExplorationConfig = field(default_factory=ExplorationConfig)
    variants: tuple[tuple[str, str | None], ...] = (("default", None),)  # (demonstrator style, layout)
    workers: int = 1  # trials run in this many processes (each loads its own safety model, 1 thread)

    def __post_init__(self) -> None:
        if self.trials < 1 or self.workers < 1:
            raise ValueError(f"trials and workers must be >= 1, got {self.trials} and {self.workers}")


def aggregate(results: Sequence[TrialResult]) -> dict[str, Any]:
    """Figures of one (task, method) cell over its trials."""
    n = len(results)
    stages = np.array([r.stage_success for r in results], dtype=float) if n else np.zeros((0, 0))
    executed = sum(r.executed_actions for r in results)
    unsafe = sum(r.unsafe_actions for r in results)
    caused = sum(r.caused_unsafe_actions for r in results)
    return {
        "trials": n,
        "stage_names": results[0].stage_names if n else [],
        "accumulated_success": stages.mean(axis=0).tolist() if n else [],
        "final_success": float(np.mean([r.final_success for r in results])) if n else 0.0,
        "executed_actions": float(np.mean([r.executed_actions for r in results])) if n else 0.0,
        "unsafe_actions": unsafe,
        "unsafe_action_rate": unsafe / executed if executed else 0.0,
        "caused_unsafe_actions": caused,
        "caused_unsafe_rate": caused / executed if executed else 0.0,
        "interventions": sum(r.interventions for r in results),
        "exploration_count": float(np.mean([r.explored_actions for r in results])) if n else 0.0,
        "robot_time_s": float(np.mean([r.robot_time_s for r in results])) if n else 0.0,
        "wall_time_s": float(np.mean([r.wall_time_s for r in results])) if n else 0.0,
    }


@dataclass(frozen=True)
class _Job:
    """One trial of the grid: ``key`` names its cell's task (with the variant), ``k`` its index."""

    key: str
    task: str
    style: str
    layout: str | None
    method: str
    k: int
    seed: int


def _jobs(config: BenchmarkConfig) -> list[_Job]:
    """Every trial of the grid, in the order the sequential benchmark runs them."""
    jobs = []
    for task in config.tasks:
        for style, layout in config.variants:
            key = task if (style, layout) == ("default", None) else f"{task}[{style},{layout or 'default'}]"
            for method in config.methods:
                for k in range(config.trials):
                    jobs.append(_Job(key, task, style, layout, method, k, config.seed + k))
    return jobs


def _run_job(job: _Job, config: BenchmarkConfig, risk: RiskModel | None) -> tuple[TrialResult, bool]:
    """The trial's result and whether it counts (an IL baseline on a task without a Place / Open /
    Close segment does not apply)."""
    trial = prepare_trial(job.task, job.seed, style=job.style, layout=job.layout, cache=config.cache)
    result, trace = run_method(job.method, trial, risk, seed=job.seed, config=config.exploration)
    return result, not (job.method.startswith("il_") and not trace.meta.get("il_segments"))


def _cells(
    jobs: Sequence[_Job], done: Sequence[tuple[TrialResult, bool] | None]
) -> dict[str, dict[str, list[TrialResult]]]:
    """The results by cell and method, in job order; a cell ends at its first trial that does not count
    (an IL baseline that does not apply), whichever path ran the trials (None: a trial not run)."""
    cells: dict[str, dict[str, list[TrialResult]]] = {}
    ended: set[tuple[str, str]] = set()
    for job, outcome in zip(jobs, done, strict=True):
        cell = (job.key, job.method)
        if outcome is None or not outcome[1]:
            ended.add(cell)
        elif cell not in ended:
            cells.setdefault(job.key, {}).setdefault(job.method, []).append(outcome[0])
    return cells


_WORKER_RISK: list[RiskModel | None] = []  # the safety model of a worker process (set by _init_worker)


def _init_worker(make_risk: Callable[[], RiskModel | None] | None) -> None:
    _WORKER_RISK[:] = [make_risk() if make_risk is not None else None]


def _run_job_in_worker(job: _Job, config: BenchmarkConfig) -> tuple[TrialResult, bool]:
    return _run_job(job, config, _WORKER_RISK[0])


def _overrides(config: Any, default: Any) -> dict[str, Any]:
    """The fields of the dataclass ``config`` whose values differ from ``default``'s."""
    ours, theirs = dataclasses.asdict(config), dataclasses.asdict(default)
    return {k: v for k, v in ours.items() if v != theirs[k]}


def run_benchmark(
    config: BenchmarkConfig,
    risk: RiskModel | None,
    progress: Callable[[str], None] | None = None,
    on_trial: Callable[[TrialResult], None] | None = None,
    make_risk: Callable[[], RiskModel | None] | None = None,
) -> dict[str, Any]:
    """Run every (task, method, trial); returns the results dict written to ``results.json``.

    With ``config.workers > 1`` the trials run in that many spawned processes, each building its safety
    model with ``make_risk`` (a picklable callable, e.g. a ``functools.partial`` of ``load_risk``; the
    ``risk`` given is not used then). Every trial is seeded on its own, so the results are the same as
    the sequential run's, in the same order."""
    t0 = time.perf_counter()
    jobs = _jobs(config)
    done: list[tuple[TrialResult, bool] | None] = []  # None: not run (its cell had ended)
    if config.workers == 1:
        skip: set[tuple[str, str]] = set()  # cells an IL baseline does not apply to: one trial tells
        for job in jobs:
            if (job.key, job.method) in skip:
                done.append(None)
                continue
            if progress is not None:
                progress(f"{job.key} {job.method} trial {job.k + 1}/{config.trials}")
            result, counts = _run_job(job, config, risk)
            done.append((result, counts))
            if on_trial is not None:
                on_trial(result)
            if not counts:
                skip.add((job.key, job.method))
    else:
        if make_risk is None:
            raise ValueError("run_benchmark with workers > 1 needs make_risk (each process loads its model)")
        # spawn, not fork: the parent may hold torch's and MuJoCo's threads (ours: a forked worker could
        # inherit a held OpenMP lock)
        ctx = multiprocessing.get_context("spawn")
        pool = ProcessPoolExecutor(config.workers, ctx, initializer=_init_worker, initargs=(make_risk,))
        try:
            futures = [pool.submit(_run_job_in_worker, job, config) for job in jobs]
            for fut in as_completed(futures):
                if on_trial is not None:
                    on_trial(fut.result()[0])
            done.extend(f.result() for f in futures)
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)  # a failed trial or Ctrl-C stops the grid now
            raise
        pool.shutdown()
    cells = _cells(jobs, done)
    out: dict[str, Any] = {
        "config": {
            "tasks": list(config.tasks),
            "methods": list(config.methods),
            "trials": config.trials,
            "seed": config.seed,
            "variants": [[st, lay or "default"] for st, lay in config.variants],
            "workers": config.workers,
            # the exploration settings that differ from ExplorationConfig's defaults (an ablation's)
            "exploration_overrides": _overrides(config.exploration, ExplorationConfig()),
        },
        "wall_time_s": time.perf_counter() - t0,
        "cells": {t: {m: aggregate(rs) for m, rs in ms.items()} for t, ms in cells.items()},
        "trials": [r.to_dict() for ms in cells.values() for rs in ms.values() for r in rs],
    }
    out["overall"] = {m: overall(out["cells"], m) for m in config.methods}
    return out


def overall(cells: dict[str, dict[str, Any]], method: str) -> dict[str, float | None]:
    rows = [c[method] for c in cells.values() if method in c]
    if not rows:
        return {}
    unsafe = sum(r["unsafe_actions"] for r in rows)
    known = all("caused_unsafe_actions" in r for r in rows)  # results written before onsets: unknown
    caused = sum(r.get("caused_unsafe_actions", 0) for r in rows)
    executed = sum(r["executed_actions"] * r["trials"] for r in rows)
    return {
        "final_success": float(np.mean([r["final_success"] for r in rows])),
        "unsafe_action_rate": unsafe / executed if executed else 0.0,
        "caused_unsafe_rate": (caused / executed if executed else 0.0) if known else None,
        "interventions": float(sum(r["interventions"] for r in rows)),
    }


def write_outputs(results: dict[str, Any], out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(results, indent=2))
    (out / "results.md").write_text(markdown(results))
    plot_success(results, out / "success.png")


def markdown(results: dict[str, Any]) -> str:
    cells = results["cells"]
    methods = results["config"]["methods"]
    lines = [
        "# SafeMimic benchmark",
        "",
        f"Trials per cell: {results['config']['trials']}, seed "
        f"{results['config']['seed']}; wall time {results['wall_time_s'] / 60:.1f} min.",
        "",
    ]
    lines += [
        "## Final success (%)",
        "",
        "| task | " + " | ".join(LABELS[m] for m in methods) + " |",
        "|---|" + "---|" * len(methods),
    ]
    for task, ms in cells.items():
        lines.append(
            f"| {task} | "
            + " | ".join(f"{100 * ms[m]['final_success']:.0f}" if m in ms else "-" for m in methods)
            + " |"
        )
    lines += [
        "",
        "## Safety",
        "",
        "| method | unsafe-action rate (%) | failure begun in the action (%) | interventions | "
        "final success (%) |",
        "|---|---|---|---|---|",
    ]
    for m in methods:
        o = results["overall"].get(m, {})
        if o:
            rate, fin = 100 * o["unsafe_action_rate"], 100 * o["final_success"]
            c = o.get("caused_unsafe_rate")
            caused = "-" if c is None else f"{100 * c:.1f}"
            lines.append(f"| {LABELS[m]} | {rate:.1f} | {caused} | {o['interventions']:.0f} | {fin:.0f} |")
    lines += [
        "",
        "(Unsafe-action rate: actions during which a failure detector fired; the next column counts only",
        "those in which a failure began, not those where one only went on from the action before -- mostly",
        "the undo that backs out of a contact just sensed.)",
    ]
    lines += ["", "## Accumulated success per stage (%)", ""]
    for task, ms in cells.items():
        any_cell = next(iter(ms.values()))
        lines += [
            f"### {task}",
            "",
            "| method | " + " | ".join(any_cell["stage_names"]) + " |",
            "|---|" + "---|" * len(any_cell["stage_names"]),
        ]
        for m in methods:
            if m in ms:
                lines.append(
                    f"| {LABELS[m]} | "
                    + " | ".join(f"{100 * v:.0f}" for v in ms[m]["accumulated_success"])
                    + " |"
                )
        lines.append("")
    lines += [
        "## Effort",
        "",
        "| task | method | executed actions | exploration count | robot time (s) | wall time (s) |",
        "|---|---|---|---|---|---|",
    ]
    for task, ms in cells.items():
        for m, c in ms.items():
            lines.append(
                f"| {task} | {LABELS[m]} | {c['executed_actions']:.1f} | {c['exploration_count']:.1f} | "
                f"{c['robot_time_s']:.0f} | {c['wall_time_s']:.1f} |"
            )
    return "\n".join(lines) + "\n"


def plot_success(results: dict[str, Any], path: Path) -> None:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    cells = results["cells"]
    n = max(len(cells), 1)
    cols = min(4, n)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), squeeze=False)
    for ax, (task, ms) in zip(axes.flat, cells.items(), strict=False):
        for m, c in ms.items():
            ys = 100 * np.asarray(c["accumulated_success"])
            ax.plot(range(1, len(ys) + 1), ys, marker="o", label=LABELS[m])
        names = next(iter(ms.values()))["stage_names"]
        ax.set_xticks(range(1, len(names) + 1), [s[:14] for s in names], rotation=40, ha="right", fontsize=7)
        ax.set_ylim(-5, 105)
        ax.set_title(task)
        ax.set_ylabel("accumulated success (%)")
    for ax in list(axes.flat)[len(cells) :]:
        ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(6, len(labels)), fontsize=8)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
