"""Paper Q3 / Fig. 7: does the policy memory reduce exploration in later attempts?

1. **Initial runs** (:func:`collect_records`): SafeMimic on each task, a :class:`SegmentStartRecorder`
   capturing the observation at every segment start; the successful target segments become records.
2. **Training** (:func:`train_from_records`): the memory on those records (with augmentation).
3. **Evaluation** (:func:`evaluate`): per task and trial, a random perturbation (object position, if
   the task config has the field, and the robot's start pose: small base offset and yaw, so the robot
   sees the scene from another viewpoint after the navigation segments); SafeMimic is run on the same
   perturbed set-up without and with the memory, and each target's cost is counted
   (:func:`target_exploration`): the forward motions of its grasp attempts plus its exploratory actions
   (forward actions tried by ``safe_explore``, as ``ExplorationResult.explored_actions``), until the
   target first held.

Targets (the paper's): the pick grasps of boxing, shelving and refrigerating, the opening (handle) grasps
of refrigerating and store_in_drawer, and the full drawer-opening trajectory of store_in_drawer. A grasp
target's scope is the grasp and its post-grasp scope (the manipulation segments up to the next grasping or
navigation segment: the lift, the pull), where a wrong grasp shows; a trajectory target's scope is its
segment. The memory learns every segment of a scope.

The pipeline is reached through a :class:`Backend` (``prepare`` / ``verbs`` / ``run``): :class:`SimBackend`
uses ``safemimic.evaluation``; tests use a toy backend.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from safemimic.exploration.config import ExplorationConfig
from safemimic.exploration.explorer import GRASPING
from safemimic.exploration.grasp_modes import GraspModeSampler
from safemimic.exploration.trace import Trace
from safemimic.memory.dataset import (
    GRASP,
    MemoryRecord,
    SegmentStartRecorder,
    TraceLike,
    first_success,
    post_grasp_scope,
    records_from_trace,
    segment_texts,
    trace_events,
)
from safemimic.memory.model import MemoryConfig, TextEmbedder, TextEncoder
from safemimic.memory.policy import PolicyMemory, apply_memory
from safemimic.memory.train import MemoryTrainConfig, save_memory, train_memory

GRASP_TARGET, TRAJECTORY_TARGET = "grasp", "trajectory"


@dataclass(frozen=True)
class Target:
    """A learned segment: ``learn="grasp"``: the grasp right before the first ``verb`` segment of the task;
    ``learn="trajectory"``: the first ``verb`` segment itself (its whole action sequence)."""

    task: str
    label: str  # the plot's label (may hold a line break)
    verb: str
    learn: str

    @property
    def key(self) -> str:
        """The target's name in results (the label on one line), e.g. ``"boxing pick"``."""
        return self.label.replace("\n", " ")


Q3_TARGETS: tuple[Target, ...] = (
    Target("boxing", "boxing\npick", "pick", GRASP_TARGET),
    Target("shelving", "shelving\npick", "pick", GRASP_TARGET),
    Target("refrigerating", "refrigerating\npick", "pick", GRASP_TARGET),
    Target("refrigerating", "refrigerating\nopen", "open", GRASP_TARGET),
    Target("store_in_drawer", "store_in_drawer\nopen", "open", GRASP_TARGET),
    Target("store_in_drawer", "store_in_drawer\nopen trajectory", "open", TRAJECTORY_TARGET),
)

# Config field holding the position (world x, y) of the object to pick, per task (randomized if present).
OBJECT_FIELDS: dict[str, str] = {
    "boxing": "package_xy",
    "shelving": "item_xy",
    "refrigerating": "item_xy",
    "store_in_drawer": "item_xy",
}


@dataclass(frozen=True)
class Perturbation:
    """World-frame changes of one evaluation trial."""

    base: tuple[float, float, float] = (0.0, 0.0, 0.0)  # robot start offset: dx, dy (m), dyaw (rad)
    object_xy: tuple[float, float] = (0.0, 0.0)  # offset of the object to pick, m


@dataclass(frozen=True)
class ExperimentConfig:
    targets: tuple[Target, ...] = Q3_TARGETS
    initial_trials: int = 1  # SafeMimic runs per task whose successes train the memory
    eval_trials: int = 3  # paper: three evaluation trials per task
    seed: int = 0  # initial run k uses seed + k
    eval_seed: int = 100  # evaluation trial k uses eval_seed + k (perturbation and explorer seed)
    max_base_offset: float = 0.1  # m (uniform in x and y)
    max_base_yaw: float = 0.15  # rad
    max_object_offset: float = 0.03  # m; the object must stay reachable on its table
    sigma: float = 0.05  # std around the memory's predicted sequence (paper's exploration sigma)
    snap_grasps: bool = True  # the memory picks the closest grasp of the grasp generator (Alg. 1's G.pop)
    model: MemoryConfig = field(default_factory=MemoryConfig)
    train: MemoryTrainConfig = field(default_factory=MemoryTrainConfig)
    exploration: ExplorationConfig = field(default_factory=ExplorationConfig)

    @property
    def tasks(self) -> list[str]:
        return list(dict.fromkeys(t.task for t in self.targets))

    def perturbation(self, seed: int) -> Perturbation:
        rng = np.random.default_rng(seed)
        b, y, o = self.max_base_offset, self.max_base_yaw, self.max_object_offset
        return Perturbation(
            base=(float(rng.uniform(-b, b)), float(rng.uniform(-b, b)), float(rng.uniform(-y, y))),
            object_xy=(float(rng.uniform(-o, o)), float(rng.uniform(-o, o))),
        )


class Backend(Protocol):
    """How the experiment reaches the pipeline. A trial has ``goals`` (list of SegmentGoal, assignable),
    and ``robot`` (with ``observe()``)."""

    def prepare(self, task: str, seed: int, perturbation: Perturbation | None) -> Any: ...

    def verbs(self, trial: Any) -> list[str]:
        """Each planned segment's verb (e.g. ``reach_for_and_grasp``), in the order of ``trial.goals``."""
        ...

    def run(self, trial: Any, seed: int, recorder: Any) -> tuple[Any, Trace]:
        """Run SafeMimic; returns (a result with ``final_success``, the trace)."""
        ...


# -- counting -------------------------------------------------------------------------------------------


def explored_executions(trace: TraceLike) -> list[Mapping[str, Any]]:
    """The execute events that :func:`exploration_by_segment` counts: forward ``action`` executions after
    a ``candidates`` event and before the next ``grasp_mode`` / ``segment`` / ``drive_hand`` /
    ``release`` event (grasp executions, a drive's hand lift and lower, a late release and inverses do
    not count)."""
    out = []
    exploring = False
    for ev in trace_events(trace):
        typ = ev.get("type")
        if typ == "candidates":
            exploring = True
        elif typ in ("grasp_mode", "segment", "drive_hand", "release"):
            exploring = False  # (a drive's hand lift / lower is not explored)
        elif typ == "execute" and exploring and ev.get("kind") == "action" and not ev.get("inverse"):
            out.append(ev)
    return out


def exploration_by_segment(trace: TraceLike) -> dict[int, int]:
    """Forward actions executed by ``safe_explore`` per segment (their sum is the run's
    ``explored_actions``; which ones: :func:`explored_executions`)."""
    out: dict[int, int] = {}
    for ev in explored_executions(trace):
        s = int(ev["segment"])
        out[s] = out.get(s, 0) + 1
    return out


def grasp_executions_by_segment(trace: TraceLike) -> dict[int, int]:
    """Forward executions of grasp attempts per grasping segment: every motion of the attempt (opening
    the gripper, a rise, the transit, the approach steps, the close, any base repositioning) after each
    ``grasp_mode`` event, until the next ``candidates`` / ``segment`` / ``grasp_mode`` / ``drive_hand`` /
    ``release`` / ``backtrack`` event. A mode vetoed before moving executes nothing; undo motions
    (inverse executions) do not count. These are the motions a wrong grasp costs before the post-grasp
    segments show it, which :func:`exploration_by_segment` leaves out."""
    out: dict[int, int] = {}
    current = -1
    for ev in trace_events(trace):
        typ = ev.get("type")
        if typ == "grasp_mode":
            current = int(ev["segment"])
        elif typ in ("candidates", "segment", "drive_hand", "release", "backtrack"):
            current = -1
        elif typ == "execute" and current == int(ev["segment"]) and not ev.get("inverse"):
            out[current] = out.get(current, 0) + 1
    return out


def reached_segments(trace: TraceLike) -> set[int]:
    """Segments the run started: a grasping segment with a ``grasp_mode`` event, a motion segment with
    a ``candidates`` event (a segment never reached has no exploration to compare)."""
    return {
        int(ev["segment"]) for ev in trace_events(trace) if ev.get("type") in ("grasp_mode", "candidates")
    }


@dataclass(frozen=True)
class TargetExploration:
    """What a target cost in one run (see :func:`target_exploration`)."""

    motion: int  # exploratory actions of the scope's motion segments
    grasp: int  # forward executions of the scope's grasp attempts
    success: bool  # the learned segment held at some point
    # what the succeeding attempt itself cost in this run (None: no success): the held grasp's
    # executions and the scope's explored actions that were kept; ``explored - floor`` is the search
    # spent on attempts that failed or were undone. A shorter successful sequence lowers it too.
    floor: int | None = None

    @property
    def explored(self) -> int:
        """Grasp executions plus exploratory actions: the target's whole cost."""
        return self.motion + self.grasp


def target_exploration(
    trace: TraceLike, index: int, scope: Sequence[int], kinds: Sequence[str]
) -> TargetExploration:
    """The exploration of ``scope`` until learned segment ``index`` first held (a grasp: with its
    post-grasp scope; a lift undone later by a backtrack to the grasp still counts as held), or over the
    whole run if it never did. A later segment's failure that sends the explorer back to the grasp is
    that segment's search, not this target's.

    Raises:
        ValueError: ``index`` is not in ``scope`` (``target_segments`` gives both)."""
    if index not in scope:
        raise ValueError(f"the learned segment {index} is not in its scope {list(scope)}")
    events = trace_events(trace)
    first = first_success(events, index, kinds)
    upto = events if first is None else events[: first.events]
    counts, grasping = exploration_by_segment(upto), grasp_executions_by_segment(upto)
    floor = None
    if first is not None:  # the held attempt's grasp motions and the kept explored actions
        explored_t = {int(ev["t"]) for ev in explored_executions(upto)}
        floor = 0
        for j in scope:
            seg = first.state.get(j)
            if seg is None:
                continue
            if seg.kind == GRASP:
                held = [
                    k
                    for k, ev in enumerate(upto)
                    if ev.get("type") == "grasp_mode"
                    and int(ev["segment"]) == j
                    and ev.get("result") == "holding"
                ]
                if held:
                    floor += grasp_executions_by_segment(upto[held[-1] :]).get(j, 0)
            else:
                floor += sum(t in explored_t for t in seg.times)
    return TargetExploration(
        motion=int(sum(counts.get(j, 0) for j in scope)),
        grasp=int(sum(grasping.get(j, 0) for j in scope)),
        success=first is not None,
        floor=floor,
    )


def target_segments(target: Target, verbs: Sequence[str], kinds: Sequence[str]) -> tuple[int, list[int]]:
    """(the learned segment's index, the indices whose exploration is counted) for ``target``: a
    trajectory target counts its segment; a grasp target its grasp and the grasp's post-grasp scope
    (:func:`~safemimic.memory.dataset.post_grasp_scope`: the manipulation segments up to the next
    grasping or navigation segment).

    Raises:
        ValueError: the plan has no such segment (a parsing error or a task without it)."""
    try:
        v = verbs.index(target.verb)
    except ValueError:
        raise ValueError(
            f"{target.task}: the plan has no {target.verb!r} segment (verbs: {list(verbs)})"
        ) from None
    if target.learn == TRAJECTORY_TARGET:
        return v, [v]
    g = next((j for j in range(v - 1, -1, -1) if kinds[j] == GRASPING), -1)
    if g < 0:
        raise ValueError(f"{target.task}: no grasping segment before the {target.verb!r} segment")
    return g, [g, *post_grasp_scope(kinds, g)]


def _kinds(trial: Any) -> list[str]:
    return [g.kind for g in trial.goals]


def _texts(task: str, trial: Any) -> list[str]:
    return segment_texts(task, [g.name for g in trial.goals])


# -- phases ---------------------------------------------------------------------------------------------


def collect_records(
    config: ExperimentConfig,
    backend: Backend,
    out: Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> tuple[list[MemoryRecord], list[dict[str, Any]]]:
    """Initial SafeMimic runs; returns the target records of their successes and a summary per run.
    Traces are written to ``out/initial/`` if ``out`` is given."""
    records: list[MemoryRecord] = []
    runs: list[dict[str, Any]] = []
    for task in config.tasks:
        targets = [t for t in config.targets if t.task == task]
        for k in range(config.initial_trials):
            seed = config.seed + k
            if progress is not None:
                progress(f"initial {task} seed {seed}")
            trial = backend.prepare(task, seed, None)
            recorder = SegmentStartRecorder()
            trial.goals = recorder.wrap_goals(trial.goals)
            result, trace = backend.run(trial, seed, recorder)
            verbs, kinds, texts = backend.verbs(trial), _kinds(trial), _texts(task, trial)
            wanted, errors = [], []
            for t in targets:
                try:
                    wanted += target_segments(t, verbs, kinds)[1]  # a grasp and the motions it leads
                except ValueError as exc:
                    errors.append(str(exc))
            new = records_from_trace(
                trace,
                recorder.observations,
                texts,
                segments=wanted,
                kinds=kinds,
                source=f"{task}/seed{seed}",
                history=recorder.history,
            )
            records += new
            runs.append(
                {
                    "task": task,
                    "seed": seed,
                    "final_success": bool(getattr(result, "final_success", False)),
                    "records": [r.text for r in new],
                    "errors": errors,
                }
            )
            if out is not None:
                (out / "initial").mkdir(parents=True, exist_ok=True)
                trace.save(out / "initial" / f"{task}_s{seed}.json")
    return records, runs


def train_from_records(
    records: Sequence[MemoryRecord],
    encoder: TextEncoder,
    path: Path,
    config: ExperimentConfig,
    progress: bool = True,
) -> PolicyMemory:
    """Train on ``records``, save the checkpoint to ``path`` and load it back as a :class:`PolicyMemory`."""
    embedder = TextEmbedder(encoder)
    net, history = train_memory(records, embedder, config.model, config.train, progress=progress)
    texts = {r.text: r.kind for r in records}
    save_memory(
        path,
        net,
        texts,
        embedder,
        config.train,
        metadata={"records": len(records), "final_loss": history[-1]["loss"] if history else None},
    )
    return PolicyMemory.load(path, seed=config.train.seed)


def evaluate(
    config: ExperimentConfig,
    backend: Backend,
    memory: PolicyMemory | None,
    out: Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """Per task, trial and condition (without / with memory): the exploration of each target."""
    rows: list[dict[str, Any]] = []
    snap = GraspModeSampler() if config.snap_grasps else None
    for task in config.tasks:
        targets = [t for t in config.targets if t.task == task]
        for k in range(config.eval_trials):
            seed = config.eval_seed + k
            pert = config.perturbation(seed)
            for use in (False, True):
                if progress is not None:
                    progress(
                        f"eval {task} trial {k + 1}/{config.eval_trials} "
                        f"{'with' if use else 'without'} memory"
                    )
                trial = backend.prepare(task, seed, pert)
                verbs, kinds = backend.verbs(trial), _kinds(trial)
                scopes: dict[str, tuple[int, list[int]]] = {}
                for t in targets:
                    try:
                        scopes[t.label] = target_segments(t, verbs, kinds)
                    except ValueError:
                        continue
                learned = sorted({j for s in scopes.values() for j in s[1]})  # grasps and what they lead
                if use:
                    trial.goals = apply_memory(
                        trial.goals,
                        memory,
                        trial.robot.observe,
                        texts=_texts(task, trial),
                        sigma=config.sigma,
                        snap_to=snap,
                        only=learned,
                    )
                hooked = [
                    i for i, g in enumerate(trial.goals) if g.sampler is not None or g.grasp_prior is not None
                ]
                result, trace = backend.run(trial, seed, None)
                reached = reached_segments(trace)
                total = int(  # the whole run's cost, the same for every target of the task
                    sum(exploration_by_segment(trace).values())
                    + sum(grasp_executions_by_segment(trace).values())
                )
                if out is not None:
                    (out / "eval").mkdir(parents=True, exist_ok=True)
                    trace.save(out / "eval" / f"{task}_s{seed}_{'memory' if use else 'human'}.json")
                for t in targets:
                    if t.label not in scopes:
                        rows.append(
                            {
                                "task": task,
                                "target": t.key,
                                "seed": seed,
                                "memory": use,
                                "error": "no segment",
                            }
                        )
                        continue
                    idx, scope = scopes[t.label]
                    count = target_exploration(trace, idx, scope, kinds)
                    rows.append(
                        {
                            "task": task,
                            "target": t.key,
                            "learn": t.learn,
                            "seed": seed,
                            "memory": use,
                            "memory_used": idx in hooked,
                            "reached": idx in reached,
                            "explored": count.explored,
                            "explored_motion": count.motion,
                            "grasp_executions": count.grasp,
                            "scope_success": count.success,
                            "floor": count.floor,
                            "explored_total": total,
                            "final_success": bool(getattr(result, "final_success", False)),
                            "perturbation": asdict(pert),
                            "object_moved": bool(getattr(trial, "object_moved", False)),
                        }
                    )
    return rows


def _mean_known(values: Sequence[Any]) -> float | None:
    known = [float(v) for v in values if v is not None]
    return float(np.mean(known)) if known else None


def summarize(rows: Sequence[dict[str, Any]], targets: Sequence[Target]) -> dict[str, Any]:
    """Per target: the exploration without and with memory, its reduction, and success rates.

    Means and the reduction are over the *paired* trials: those whose learned segment both conditions
    reached (a run stopped earlier, e.g. by a failed navigation, has no exploration of it to compare;
    counting it as 0 would reward the condition that got less far). ``explored`` lists every trial and
    ``reached`` whether each reached the segment; a trial counts only if both conditions did
    (``paired_trials``). ``scope_success``: the learned segment held at some point (the "no loss of
    success" check); ``final_success``: the task's. Rows written before these fields existed say
    nothing of them: their entries are None (and such a trial is paired, as it was then)."""
    out: dict[str, Any] = {}
    for t in targets:
        cell: dict[str, Any] = {"task": t.task, "learn": t.learn}
        by: dict[bool, dict[int, dict[str, Any]]] = {False: {}, True: {}}
        for r in rows:
            if r["target"] == t.key and "explored" in r:
                by[bool(r["memory"])][int(r["seed"])] = r
        paired = sorted(
            k
            for k in by[False]
            if k in by[True] and by[False][k].get("reached", True) and by[True][k].get("reached", True)
        )
        for use, key in ((False, "without"), (True, "with")):
            rs = [by[use][k] for k in sorted(by[use])]
            vals = [by[use][k]["explored"] for k in paired]
            cell[key] = {
                "trials": len(rs),
                "explored": [r["explored"] for r in rs],
                "reached": [r.get("reached") for r in rs],
                "explored_motion": [r.get("explored_motion") for r in rs],
                "grasp_executions": [r.get("grasp_executions") for r in rs],
                "floor": [r.get("floor") for r in rs],
                "mean": float(np.mean(vals)) if vals else None,
                "std": float(np.std(vals)) if vals else None,
                "scope_success": _mean_known([r.get("scope_success") for r in rs]),
                "final_success": float(np.mean([r["final_success"] for r in rs])) if rs else None,
                "memory_used": int(sum(r.get("memory_used", False) for r in rs)),
            }
        cell["paired_trials"] = len(paired)
        a, b = cell["without"]["mean"], cell["with"]["mean"]
        # reduction = 1 - with / without: positive = fewer actions with memory (the plot and the README
        # show the change, -reduction: -24 % = 24 % fewer)
        cell["reduction"] = (1.0 - b / a) if a and b is not None else None
        out[t.key] = cell
    return out


def plot(summary: dict[str, Any], path: Path) -> Path:
    """Grouped bars like the paper's Fig. 7: explored actions without (left) and with (right) memory."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(summary)
    x = np.arange(len(labels))
    w = 0.38
    fig, ax = plt.subplots(figsize=(max(6.0, 1.5 * len(labels)), 3.6))
    for off, key, colour, name in (
        (-w / 2, "without", "#9e9e9e", "without memory"),
        (w / 2, "with", "#2e7d32", "with memory"),
    ):
        means = [summary[k][key]["mean"] or 0.0 for k in labels]
        stds = [summary[k][key]["std"] or 0.0 for k in labels]
        ax.bar(x + off, means, w, yerr=stds, color=colour, label=name, capsize=3)
        for i, k in enumerate(labels):
            cell = summary[k][key]  # dots: the trials that reached the segment (bars: paired means)
            vals = [v for v, r in zip(cell["explored"], cell["reached"], strict=True) if r is not False]
            ax.scatter(np.full(len(vals), x[i] + off), vals, s=10, color="k", zorder=3)
    highest = 1.0
    for i, k in enumerate(labels):
        cells = (summary[k]["without"], summary[k]["with"])
        top = max([c["mean"] or 0.0 for c in cells] + [max(c["explored"], default=0) for c in cells])
        highest = max(highest, top)
        r = summary[k]["reduction"]
        if summary[k].get("paired_trials") == 0:
            note = "not reached"
        elif not cells[1].get("memory_used"):
            note = "no record"
        elif r is None:
            note = ""
        else:  # the change with memory: -24% = 24 % fewer
            change = round(-100 * r)
            note = f"{change:+d}%" if change else "0%"
        if note:
            ax.text(x[i], top * 1.04 + 0.5, note, ha="center", fontsize=8)
    ax.set_ylim(0.0, highest * 1.18 + 1.0)  # room for the labels inside the axes
    ax.set_xticks(x)
    ax.set_xticklabels([k.replace(" ", "\n", 1) for k in labels], fontsize=8)
    ax.set_ylabel("explored actions + grasp motions")
    ax.set_title("Exploration until each target first held, without and with policy memory", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def write_results(
    out: Path,
    config: ExperimentConfig,
    rows: list[dict[str, Any]],
    initial: list[dict[str, Any]] | None = None,
    run: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Write ``out/results.json`` and ``out/fig7_memory.png``. ``run`` says where the figures came from
    (the memory checkpoint, the method, the safety checkpoint...); it is stored as ``results["run"]``."""
    summary = summarize(rows, config.targets)
    cfg: dict[str, Any] = {
        "targets": [asdict(t) for t in config.targets],
        "eval_trials": config.eval_trials,
        "eval_seed": config.eval_seed,
        "max_base_offset": config.max_base_offset,
        "max_base_yaw": config.max_base_yaw,
        "max_object_offset": config.max_object_offset,
        "sigma": config.sigma,
        "snap_grasps": config.snap_grasps,
    }
    if initial:  # the initial runs were made here (not for an eval of an existing memory)
        cfg.update(initial_trials=config.initial_trials, seed=config.seed)
    results: dict[str, Any] = {"config": cfg, "run": dict(run or {})}
    if initial:
        results["initial_runs"] = initial
    results.update(summary=summary, trials=rows)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(results, indent=2))
    plot(summary, out / "fig7_memory.png")
    return results


def run_experiment(
    config: ExperimentConfig,
    backend: Backend,
    encoder: TextEncoder,
    out: Path,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """All three phases; writes ``out/records.npz``, ``out/memory.pt``, ``out/results.json`` and
    ``out/fig7_memory.png``."""
    from safemimic.memory.dataset import save_records  # noqa: PLC0415

    t0 = time.perf_counter()
    records, initial = collect_records(config, backend, out, progress)
    if not records:
        raise RuntimeError(
            "no target segment succeeded in the initial runs, so there is nothing to learn; run more initial "
            "trials (--initial-trials) or check the tasks with `safemimic run`"
        )
    save_records(out / "records.npz", records)
    memory = train_from_records(records, encoder, out / "memory.pt", config, progress=progress is not None)
    rows = evaluate(config, backend, memory, out, progress)
    results = write_results(out, config, rows, initial)
    results["wall_time_s"] = time.perf_counter() - t0
    (out / "results.json").write_text(json.dumps(results, indent=2))
    return results


# -- the simulator backend ------------------------------------------------------------------------------


EXPLORERS = ("safemimic", "explore_no_sqf")  # the methods a memory can serve (Algorithm 1 with / without SQF)


class SimBackend:
    """``safemimic.evaluation``: ``prepare_trial`` + ``run_method(method, ...)`` (``safemimic`` by default;
    ``explore_no_sqf`` runs Algorithm 1 without a safety model, ``risk`` unused).

    A perturbation rebuilds the task with the object moved (``OBJECT_FIELDS``; tasks without the field
    keep it, and the trial's ``object_moved`` says so) and the robot's start pose offset, and binds the
    original plan (the human demonstration is not re-recorded: the robot faces a changed scene with the
    human's plan, as in the paper)."""

    def __init__(
        self,
        risk: Any,
        exploration: ExplorationConfig | None = None,
        cache: Path | None = None,
        method: str = "safemimic",
    ) -> None:
        if method not in EXPLORERS:
            raise ValueError(f"the memory serves an explorer: safemimic or explore_no_sqf, not {method!r}")
        self.method = method
        self.risk = risk
        self.exploration = exploration
        self.cache = cache

    def prepare(self, task: str, seed: int, perturbation: Perturbation | None) -> Any:
        from safemimic.evaluation.binding import DEFAULT_CACHE, Trial, bind, prepare_trial  # noqa: PLC0415

        trial = prepare_trial(task, seed, cache=self.cache or DEFAULT_CACHE)
        trial.object_moved = False  # type: ignore[attr-defined]
        if perturbation is None:
            return trial
        t = trial.task
        moved = False
        fld = OBJECT_FIELDS.get(task)
        if fld is not None and hasattr(t.config, fld):
            x, y = getattr(t.config, fld)
            dx, dy = perturbation.object_xy
            t = type(t)(replace(t.config, **{fld: (x + dx, y + dy)}))
            moved = True
        robot = t.make_robot(seed=seed)
        scene = robot.world.scene
        sx, sy, syaw = scene.robot_start
        bx, by, byaw = perturbation.base
        scene.robot_start = (sx + bx, sy + by, syaw + byaw)
        t.reset(robot, seed)
        goals, success, index, warnings = bind(trial.plan, t, robot)
        new = Trial(t, robot, trial.plan, goals, success, index, trial.warnings + warnings)
        new.object_moved = moved  # type: ignore[attr-defined]
        return new

    def verbs(self, trial: Any) -> list[str]:
        return [str(ps.segment.label.verb.value) for ps in trial.plan.segments]

    def run(self, trial: Any, seed: int, recorder: Any) -> tuple[Any, Trace]:
        from safemimic.evaluation.methods import run_method  # noqa: PLC0415

        return run_method(
            self.method, trial, self.risk, seed=seed, config=self.exploration, recorder=recorder
        )
