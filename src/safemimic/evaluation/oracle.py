"""A privileged risk model for diagnosis: the simulator's own answer to "would this action fail?".

``OracleRisk`` scores each candidate by executing it in a shadow copy of the deployment world
(:class:`~safemimic.world.robot.training_sim.TrainingSim` on the same scene, physics and seed), started
from the deployment robot's present state, and reading the failure detectors: risk 1 for every mode
that fired during the action, 0 otherwise. The deployment robot is only read, never restored or moved;
the explorer still backtracks on it by executing inverse actions.

Not kept from the robot: how long a held body has been out of pad contact (the shadow restarts that
count at 0, as every :class:`TrainingSim` restore does: a slip begun in the last 30 ms shows an action
later). The labels are one action's outcome: the oracle knows no more than a perfect one-step safety
model (not whether a safe step leads to a dead end), and the explorer's kinematic check still overrides
its joint-limit column where it vetoes.

This is an upper bound on the safety model, not a method: no real robot has it. The benchmark's
``safemimic_oracle`` runs Algorithm 1 with it, so that a run tells how much of SafeMimic's shortfall
the safety Q-functions cause (perfect one-step failure labels) and how much the explorer and its
action space cause (what even those cannot get past).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from safemimic.world.action import Action, InvalidActionError
from safemimic.world.failure_mode import NUM_FAILURE_MODES
from safemimic.world.observation import Observation
from safemimic.world.robot.mujoco_robot import MujocoRobot
from safemimic.world.robot.training_sim import TrainingSim, snapshot_of

# Model arrays that must agree between the deployment world and its shadow (the scene's randomized
# physics and layout): a shadow built from another seed or scene would answer for another world.
_CHECKED = ("body_mass", "body_pos", "geom_size", "geom_pos", "geom_friction", "dof_damping", "jnt_range")


class ShadowMismatchError(ValueError):
    """The shadow simulator's model differs from the deployment robot's."""


def check_same_world(a: Any, b: Any) -> None:
    """Raise :class:`ShadowMismatchError` unless the MjModels ``a`` and ``b`` have the same sizes, the
    same time step and the same values in ``_CHECKED``."""
    scalars = {n: (getattr(a, n), getattr(b, n)) for n in ("nq", "nv", "nbody", "ngeom", "njnt", "nu")}
    scalars["timestep"] = (a.opt.timestep, b.opt.timestep)
    bad = [f"{n} ({y} vs {x})" for n, (x, y) in scalars.items() if x != y]
    bad += [n for n in _CHECKED if not np.array_equal(getattr(a, n), getattr(b, n))]
    if bad:
        raise ShadowMismatchError(
            f"shadow world differs from the deployment world in {', '.join(bad)}: build it from the same "
            "scene, robot config and seed"
        )


class OracleRisk:
    """(m, K) 0/1 risks of candidate actions from the deployment robot's present state (ground truth).

    ``robot`` is the deployment robot the explorer drives; ``shadow`` a :class:`TrainingSim` of the same
    world (:meth:`for_task` builds one). Each call executes every candidate once in the shadow
    (``m`` actions of simulated time), so it is slower than the SQF by the physics' cost.
    """

    def __init__(self, robot: MujocoRobot, shadow: TrainingSim) -> None:
        check_same_world(robot.model, shadow.model)
        if shadow.config != robot.config:
            raise ShadowMismatchError(
                "shadow robot config differs from the deployment robot's (controller, monitor or sensor "
                "settings): build it from the same scene, robot config and seed"
            )
        self.robot = robot
        self.shadow = shadow
        self.calls = 0
        self.simulated = 0  # candidate actions executed in the shadow

    @classmethod
    def for_task(cls, task: Any, robot: MujocoRobot) -> OracleRisk:
        """The oracle of ``robot``, a deployment robot made by ``task.make_robot`` (same scene build,
        robot config and seed)."""
        shadow = TrainingSim(task.build_scene(), config=robot.config, seed=int(robot.world.seed))
        shadow.reset()
        return cls(robot, shadow)

    def risks(self, obs: Observation, actions: np.ndarray) -> np.ndarray:
        """(m, K) risks of the (m, 10) ``actions`` from the robot's present state; ``obs`` must be an
        observation of that state (its time), since only the present can be simulated."""
        acts = np.atleast_2d(np.asarray(actions, dtype=np.float64))
        robot = self.robot
        if abs(float(obs.time) - float(robot.data.time)) > 1e-9:
            raise ValueError(
                f"OracleRisk scores actions from the robot's present state only; the observation is from "
                f"t = {obs.time:.3f} s and the robot is at t = {robot.data.time:.3f} s: observe again"
            )
        snap = snapshot_of(robot)
        out = np.zeros((len(acts), NUM_FAILURE_MODES))
        sim = self.shadow
        for i, a in enumerate(acts):
            sim.restore(snap)
            sim.monitor.history.clear()  # the shadow keeps no record across calls
            try:
                sim.act(Action(a))
            except InvalidActionError:  # the robot would refuse it: never a safe choice
                out[i] = 1.0
                continue
            out[i] = sim.last_safety.labels()
        self.calls += 1
        self.simulated += len(acts)
        return out


class AuditedRisk:
    """A risk model that answers with ``model`` (the SQF) and records, for every call, the oracle's
    truth for the same candidates: what the explorer asked, what the SQF said and what would have
    happened. ``calls`` holds one ``(sqf (m, K), truth (m, K), task)`` per call; ``metrics`` scores them
    (the SQF's raw outputs: the explorer's kinematic check, applied after, is not part of them).
    """

    def __init__(self, model: Any, oracle: OracleRisk, task: str = "") -> None:
        self.model = model
        self.oracle = oracle
        self.task = task
        self.calls: list[tuple[np.ndarray, np.ndarray, str]] = []

    def risks(self, obs: Observation, actions: np.ndarray) -> np.ndarray:
        r = np.asarray(self.model.risks(obs, actions), dtype=np.float64)  # (m, K)
        self.calls.append((r.copy(), self.oracle.risks(obs, actions), self.task))
        return r


def decision_audit(
    calls: list[tuple[np.ndarray, np.ndarray, str]], epsilon: float | None = None
) -> dict[str, Any]:
    """What the SQF's filter did to the explorer's candidate sets (``AuditedRisk.calls``), against the
    truth: per-mode metrics over every candidate (``safety.metrics.ensemble_metrics`` at ``epsilon``,
    default ``ExplorationConfig().epsilon``), and per call the two mistakes that change a decision -- a
    *false dead end* (the truth has a safe candidate, the SQF filters all of them: the explorer backtracks
    for nothing) and a *passed failure* (the lowest-Q_safe candidate the filter keeps fails). The raw
    filter only: the explorer's tie order among close risks and its kinematic check, applied after, are
    not part of it."""
    from safemimic.exploration.config import ExplorationConfig  # noqa: PLC0415
    from safemimic.safety.metrics import ensemble_metrics  # noqa: PLC0415

    eps = ExplorationConfig().epsilon if epsilon is None else float(epsilon)
    calls = [c for c in calls if len(c[0])]
    if not calls:
        raise ValueError("no audited calls with candidates: run the explorer with an AuditedRisk first")
    sqf = np.concatenate([c[0] for c in calls])  # (P, K)
    truth = np.concatenate([c[1] for c in calls])  # (P, K)
    dead = passed = safe_exists = 0
    for r, y, _ in calls:
        q = r.max(axis=1)  # (m,) the SQF's Q_safe
        bad = y.max(axis=1) > 0  # (m,) the truth: any failure
        kept = q <= eps
        if (~bad).any():
            safe_exists += 1
            if not (kept & ~bad).any():
                dead += 1
        if kept.any() and bad[int(np.argmin(np.where(kept, q, np.inf)))]:
            passed += 1
    return {
        "calls": len(calls),
        "candidates": int(sqf.shape[0]),
        "truly_unsafe_share": float((truth.max(axis=1) > 0).mean()),
        "calls_with_a_safe_candidate": safe_exists,
        "false_dead_ends": dead,
        "passed_failures": passed,
        "metrics": {k: v.to_json() for k, v in ensemble_metrics(sqf, truth, eps).items()},
    }
