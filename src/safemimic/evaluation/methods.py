"""SafeMimic and the paper's baselines (Sec. IV), all run through the same trial set-up and monitor.

* ``safemimic``: Algorithm 1 with the safety Q-function ensemble.
* ``direct_no_sqf``: execute the parsed human actions (closest grasp mode) with no safety check; every real
  unsafe action is a human intervention, and the human resets that step (the inverse motion, not counted
  as a robot action).
* ``direct_sqf``: the same, but actions with Q_safe > epsilon are skipped.
* ``explore_no_sqf``: Algorithm 1 with a risk model that sees no risk (every real unsafe action is an
  intervention).
* ``il_all_safe`` / ``il_successful``: BC-RNN policies trained on the safety dataset, see ``il.py``.

A diagnostic, not one of the paper's methods and not in ``METHODS`` (``--methods all`` leaves it out):

* ``safemimic_oracle``: SafeMimic with the simulator's own outcome of each candidate in place of the
  SQF's risks (``oracle.py``: a perfect safety model, which no real robot has); everything else, the
  kinematic joint-limit check included, as ``safemimic`` has it. Its gap to ``safemimic`` is what the
  safety Q-functions cost; its gap to full success is what the explorer and its action space cost.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from safemimic.evaluation.binding import Trial
from safemimic.evaluation.monitor import HumanMonitor
from safemimic.exploration.config import ExplorationConfig
from safemimic.exploration.explorer import GRASPING, ExplorationResult, Explorer, SegmentGoal, SegmentOutcome
from safemimic.exploration.risk import RiskModel, ZeroRisk
from safemimic.exploration.trace import Trace

METHODS = ("safemimic", "direct_no_sqf", "direct_sqf", "explore_no_sqf", "il_all_safe", "il_successful")
LABELS = {
    "safemimic": "SafeMimic",
    "direct_no_sqf": "Direct Execution (w/o SQF)",
    "direct_sqf": "Direct Execution (with SQF)",
    "explore_no_sqf": "Exploration (w/o SQF)",
    "il_all_safe": "IL (all safe actions)",
    "il_successful": "IL (successful episodes)",
    "safemimic_oracle": "SafeMimic (oracle risk)",
}
DIAGNOSTIC_METHODS = ("safemimic_oracle",)
KNOWN_METHODS = METHODS + DIAGNOSTIC_METHODS  # what ``run_method`` runs


@dataclass
class TrialResult:
    task: str
    method: str
    seed: int
    stage_names: list[str]
    # accumulated, over the task's own segments: the furthest stage the run reached (a stage achieved
    # and later undone by a backtrack to the grasp still counts; final_success needs every stage held)
    stage_success: list[bool]
    final_success: bool
    executed_actions: int
    unsafe_actions: int
    interventions: int
    explored_actions: int
    robot_time_s: float  # simulated seconds the robot spent executing
    wall_time_s: float
    unsafe_by_mode: dict[str, int] = field(default_factory=dict)
    # actions during which a failure began (``unsafe_actions`` also counts those during which one only
    # went on from the action before: the undo that backs out of a contact just sensed)
    caused_unsafe_actions: int = 0
    stopped: str = ""
    warnings: list[str] = field(default_factory=list)

    @property
    def unsafe_rate(self) -> float:
        return self.unsafe_actions / self.executed_actions if self.executed_actions else 0.0

    @property
    def caused_unsafe_rate(self) -> float:
        return self.caused_unsafe_actions / self.executed_actions if self.executed_actions else 0.0

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["unsafe_rate"] = self.unsafe_rate
        d["caused_unsafe_rate"] = self.caused_unsafe_rate
        return d


def task_stages(trial: Trial, outcomes: list[SegmentOutcome], held: bool = False) -> list[bool]:
    """Accumulated success over the task's segments from the planned segments' outcomes: the stages the
    run reached, in order (``SegmentOutcome.reached``: achieved at some point, with all before it); with
    ``held``, the stages achieved at the end of the run."""
    n = len(list(trial.task.segments()))
    reached = [False] * n
    for k, o in enumerate(outcomes):
        j = trial.task_index[k] if k < len(trial.task_index) else -1
        if j >= 0 and (o.success if held else o.reached):
            reached[j] = True
    acc, ok = [], True
    for r in reached:
        ok = ok and r
        acc.append(ok)
    return acc


class DirectExecutor(Explorer):
    """Executes the plan as parsed: no sampling, no backtracking; the human resets unsafe steps."""

    def __init__(self, *args: Any, monitor: HumanMonitor, use_sqf: bool, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        # The plan as parsed, the grasp's steps as they were before SafeMimic's recoveries: no
        # sensed-failure reflex (the human resets), one base repositioning, no transit without the rise.
        self.config = replace(
            self.config,
            sensed_failure_reflex=False,
            grasp_base_tries=1,
            transit_without_rise=False,
            kinematic_check=use_sqf and self.config.kinematic_check,  # part of the safety layer
            grasp_reach_filter=False,  # the closest mode of all candidates, as the human's plan has it
        )
        self.monitor = monitor
        self.use_sqf = use_sqf
        self.interventions = 0
        self.skipped = 0

    def _human_reset_if_unsafe(self) -> None:
        ev = self.trace.events[-1]
        if ev.get("real_failures"):
            self.interventions += 1
            step = self.stack.pop()
            if step.kind == "action" and step.action is not None:
                self.robot.act(step.action.inverse())  # the human guides the robot back (not a robot action)
            elif step.q_from is not None:
                self.robot.move_joints(step.q_from)

    def run(self, segments: list[SegmentGoal]) -> ExplorationResult:
        outcomes = [SegmentOutcome(s.name, False, 0) for s in segments]
        done = [False] * len(segments)
        for i, seg in enumerate(segments):
            self._segment = i
            self._segment_actions = 0
            if seg.kind == GRASPING:
                self._hold_mode(seg)
                modes = self._grasp_modes(seg)
                ok = bool(modes) and self._execute_grasp(modes[0], 0)
                if not ok and modes:
                    self._human_reset_if_unsafe()
            else:
                for a in seg.actions:
                    if self.use_sqf:
                        _, q, _ = self._action_risk(a)
                        if q > self.config.epsilon:
                            self.skipped += 1
                            continue
                    self._do_action(a)
                    self._human_reset_if_unsafe()
                ok = self._succeeded(seg)
            outcomes[i] = SegmentOutcome(seg.name, ok, self._segment_actions)
            self.trace.add("segment", segment=i, name=seg.name, success=ok, actions=self._segment_actions)
            done[i] = ok
            if not ok:
                break
        stage, acc = [], True
        for d in done:
            acc = acc and d
            stage.append(acc)
        return ExplorationResult(all(done), stage, self.actions_executed, 0, 0, 0, outcomes)


def run_method(
    method: str,
    trial: Trial,
    risk: RiskModel | None,
    seed: int = 0,
    config: ExplorationConfig | None = None,
    trace: Trace | None = None,
    recorder: Any = None,
) -> tuple[TrialResult, Trace]:
    """Run ``method`` on a prepared ``trial`` (fresh robot) and score it with the human monitor."""
    if method not in KNOWN_METHODS:
        raise ValueError(f"unknown method {method!r}; choose from {', '.join(KNOWN_METHODS)}")
    trace = trace if trace is not None else Trace()
    trace.meta.update({"task": trial.task.name, "method": method, "seed": seed})
    monitor = HumanMonitor(trial.robot)
    t0 = time.perf_counter()
    sim0 = trial.robot.time_in_actions
    interventions: int
    if method in ("safemimic", "explore_no_sqf", "safemimic_oracle"):
        model: RiskModel | None = risk if method == "safemimic" else ZeroRisk()
        if method == "safemimic" and risk is None:
            raise ValueError("safemimic needs a safety model: train one with `safemimic train-sqf`")
        cfg = config or ExplorationConfig()
        if method == "explore_no_sqf":  # no safety layer at all: neither the SQF nor the kinematic check
            cfg = replace(cfg, kinematic_check=False)
        if method == "safemimic_oracle":  # SafeMimic with the truth in place of the SQF, nothing else
            from safemimic.evaluation.oracle import OracleRisk  # noqa: PLC0415

            model = OracleRisk.for_task(trial.task, trial.robot)
        ex = Explorer(
            trial.robot,
            model,
            trial.success,
            cfg,
            seed=seed,
            trace=trace,
            observer=monitor,
            recorder=recorder,
        )
        res = ex.run(trial.goals)
        interventions = monitor.unsafe
    elif method in ("direct_no_sqf", "direct_sqf"):
        use = method == "direct_sqf"
        if use and risk is None:
            raise ValueError("direct_sqf needs a safety model: train one with `safemimic train-sqf`")
        dx = DirectExecutor(
            trial.robot,
            risk if use else ZeroRisk(),
            trial.success,
            config,
            seed=seed,
            trace=trace,
            observer=monitor,
            monitor=monitor,
            use_sqf=use,
        )
        res = dx.run(trial.goals)
        interventions = dx.interventions
    else:
        from safemimic.evaluation.il import run_il  # noqa: PLC0415

        res, interventions = run_il(method, trial, monitor, trace, seed, risk=risk)
    stages = task_stages(trial, res.segments)
    names = [s.label.text if hasattr(s, "label") else str(s) for s in trial.task.segments()]
    result = TrialResult(
        task=trial.task.name,
        method=method,
        seed=seed,
        stage_names=names,
        stage_success=stages,
        final_success=bool(stages and task_stages(trial, res.segments, held=True)[-1]),
        executed_actions=monitor.executed,
        unsafe_actions=monitor.unsafe,
        interventions=interventions,
        explored_actions=res.explored_actions,
        robot_time_s=float(trial.robot.time_in_actions - sim0),
        wall_time_s=time.perf_counter() - t0,
        unsafe_by_mode=dict(monitor.by_mode),
        caused_unsafe_actions=monitor.caused,
        stopped=res.stopped,
        warnings=list(trial.warnings),
    )
    return result, trace
