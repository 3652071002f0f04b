"""The human monitor of the evaluation: reads the simulator's ground truth after every execution.

It is the only place where the failure detectors' verdicts enter a run: it fills ``real_failures`` of
the trace's execute events and counts unsafe actions and interventions. The explorer never calls it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from safemimic.world.robot.mujoco_robot import MujocoRobot


@dataclass
class HumanMonitor:
    robot: MujocoRobot
    executed: int = 0
    unsafe: int = 0  # actions during which some failure was active (the labels' definition)
    caused: int = 0  # actions during which a failure began (not only went on from the action before)
    by_mode: dict[str, int] = field(default_factory=dict)
    events: list[dict[str, Any]] = field(default_factory=list)

    def __call__(self, event: dict[str, Any]) -> None:
        """Observer hook: called by the explorer right after it executed something."""
        safety = self.robot.last_safety
        event["real_failures"] = {m.slug: e.reason for m, e in safety.events.items()}
        if safety.unsafe and not safety.caused:
            event["carried_over"] = True  # every failure only went on from before (mostly an undo)
        self.record(safety.unsafe, event["real_failures"], safety.caused)

    def record(self, unsafe: bool, failures: dict[str, str], caused: bool) -> None:
        """Count one executed action; ``caused``: whether a failure began in it."""
        self.executed += 1
        if caused:
            self.caused += 1
        if unsafe:
            self.unsafe += 1
            for mode in failures:
                self.by_mode[mode] = self.by_mode.get(mode, 0) + 1

    def check_last(self) -> dict[str, str]:
        """For baselines that execute directly: record the last action and return its failures."""
        safety = self.robot.last_safety
        failures = {m.slug: e.reason for m, e in safety.events.items()}
        self.record(safety.unsafe, failures, safety.caused)
        return failures
