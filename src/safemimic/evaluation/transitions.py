"""Safety-evaluation transitions recorded along the explorer's own decisions in the task scenes.

``safemimic collect --task-scenes`` (``safety.collect.collect_task_transitions``) records short random
rollouts from each task's start pose: mostly the arm folding onto the torso and the torso's range ends,
little of what a run meets while grasping, carrying and placing. This module records instead every
action Algorithm 1 decides on while it adapts a task's demonstration: the state the safety model was
shown (cloud + proprioception, the observation of the ``candidates`` event), the executed candidate and
the failure labels the simulator's detectors gave it, on the deployment robot (its physics and depth
noise), with no simulator state restored. With ``explore_no_sqf`` (the default) no safety model steers
the run, so one file evaluates every checkpoint on the same transitions; they are never for training
(``scene_family = "task:<task>"``, ``scene_params["source"] = "exploration"``; ``train-sqf`` refuses
task-scene families).

Only the candidates the search executes are recorded (their execute events name the search step);
the undo of a backtrack, the drive's hand lift, a planned release and the grasp transits (checked one
action at a time, outside the search) are not. A file is one method's: resuming it with another records
that method's trials beside; after a change of the explorer or the tasks, start a new file.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from safemimic.exploration.config import ExplorationConfig
from safemimic.safety.collect import CollectSummary, PairRecorder
from safemimic.world.action import Action

METHODS = ("explore_no_sqf", "safemimic")


def transition_seed(task: str, seed: int, method: str = "explore_no_sqf") -> int:
    """The episode seed of ``method``'s trial of ``task`` seeded ``seed``: a stable 63-bit hash of all
    three (a file resumed with another method records its trials anew)."""
    digest = hashlib.blake2b(
        f"safemimic-explore:{method}:{task}:{int(seed)}".encode(), digest_size=8
    ).digest()
    return int.from_bytes(digest, "big") >> 1


class TransitionRecorder:
    """Explorer recorder (``on_candidates`` / ``on_event``) that keeps one labelled pair per executed
    candidate: the observation its ``candidates`` event was scored on, the action, the robot's failure
    labels for it. A candidate's execute event names its search step (``segment``, ``depth``); actions
    outside the search carry no depth and are not recorded. ``inner`` (e.g. a
    :class:`~safemimic.exploration.rerun_recorder.RerunRecorder`) is still called.

    ``sibling`` (per pair, also in the episode's ``scene_params["sibling"]``): how many candidates of the
    same search step ran before this one (0: the first; later ones start where the undo of the one before
    left the robot, which is the scored state up to what the undo could not restore: a yielded wrist, a
    pushed object, a contact the undo did not clear). ``caused`` (``scene_params["caused"]``): whether a
    failure began in the action (``ActionSafety.caused``), not only went on from the one before."""

    def __init__(self, robot: Any, inner: Any = None) -> None:
        self.robot = robot
        self.inner = inner
        self.pairs = PairRecorder()
        self.sibling: list[int] = []
        self.caused: list[bool] = []
        # (segment, depth) -> (observation, candidate actions, candidates executed so far)
        self._scored: dict[tuple[int, int], tuple[Any, set[tuple[float, ...]], int]] = {}

    def on_candidates(self, event: dict[str, Any], obs: Any) -> None:
        key = (int(event["segment"]), int(event["depth"]))
        self._scored[key] = (obs, {tuple(c["action"]) for c in event["candidates"]}, 0)
        if self.inner is not None:
            self.inner.on_candidates(event, obs)

    def on_event(self, event: dict[str, Any]) -> None:
        if (
            event.get("type") == "execute"
            and event.get("kind") == "action"
            and not event.get("inverse")
            and event.get("depth") is not None
        ):
            key = (int(event["segment"]), int(event["depth"]))
            found = self._scored.get(key)
            action = tuple(event["action"])
            if found is not None and action in found[1]:
                obs, actions, ran = found
                safety = self.robot.last_safety
                self.pairs.add(
                    obs.points,
                    obs.points_valid,
                    obs.proprio(),
                    Action(np.asarray(event["action"], dtype=np.float64)),
                    safety.labels(),
                    len(self.pairs.action),
                )
                self.sibling.append(ran)
                self.caused.append(bool(safety.caused))
                self._scored[key] = (obs, actions, ran + 1)
        if self.inner is not None:
            self.inner.on_event(event)

    def __len__(self) -> int:
        return len(self.pairs.action)


def record_explore_transitions(
    out_path: str | Path,
    tasks: Sequence[str],
    seeds: Sequence[int],
    method: str = "explore_no_sqf",
    make_risk: Callable[[], Any] | None = None,
    progress: Callable[[str, int, int], None] | None = None,
    config: ExplorationConfig | None = None,
) -> CollectSummary:
    """Run ``method`` once per task and seed (``prepare_trial(task, seed)``, the benchmark's trial) and
    append one episode of its scored, executed candidates to the HDF5 safety dataset ``out_path``
    (created or resumed: a trial already in the file is skipped). ``make_risk`` builds the safety
    model ``safemimic`` needs (unused by ``explore_no_sqf``); ``config`` the explorer's (default: the
    benchmark's). ``progress(task, seed, pairs)`` is called after each new trial."""
    from safemimic.evaluation.binding import prepare_trial  # noqa: PLC0415 (imports the tasks)
    from safemimic.evaluation.methods import run_method  # noqa: PLC0415
    from safemimic.safety.dataset import Episode, SafetyDatasetWriter  # noqa: PLC0415

    if method not in METHODS:
        raise ValueError(f"unknown method {method!r} for these transitions; choose from {', '.join(METHODS)}")
    if not tasks or not seeds:
        raise ValueError("give at least one task and one seed")
    if method == "safemimic" and make_risk is None:
        raise ValueError("safemimic needs a safety model: pass make_risk")
    risk = make_risk() if method == "safemimic" and make_risk is not None else None
    path = Path(out_path)
    t0 = time.perf_counter()
    new_pairs = new_eps = skipped = 0
    with SafetyDatasetWriter(path) as writer:
        for task in tasks:
            for seed in seeds:
                s = transition_seed(task, seed, method)
                if writer.has_episode(s):
                    skipped += 1
                    continue
                trial = prepare_trial(task, int(seed))
                rec = TransitionRecorder(trial.robot)
                result, _ = run_method(method, trial, risk, seed=int(seed), config=config, recorder=rec)
                num_points = trial.robot.camera.config.num_points
                params = {
                    "task": task,
                    "trial_seed": int(seed),
                    "method": method,
                    "source": "exploration",
                    "sibling": rec.sibling,
                    "caused": rec.caused,
                }
                ep = Episode(**rec.pairs.episode(s, f"task:{task}", params, result.final_success, num_points))
                writer.write_episode(ep)
                new_pairs += len(rec)
                new_eps += 1
                if progress is not None:
                    progress(task, int(seed), len(rec))
    return CollectSummary.of_file(path, new_pairs, new_eps, skipped, time.perf_counter() - t0)


__all__ = ["METHODS", "TransitionRecorder", "record_explore_transitions", "transition_seed"]
