"""The detector base class and the per-substep context shared by all detectors."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import mujoco
import numpy as np

from safemimic.world.failure_mode import FailureMode
from safemimic.world.model import GeomIndex


@dataclass
class GraspState:
    """What the gripper holds. ``body`` is a body id or -1; ``articulated`` if it is part of a mechanism."""

    body: int = -1
    articulated: bool = False
    lost_steps: int = 0  # consecutive substeps without pad contact on the held body
    lost: bool = False  # set on the substep the grasp is declared lost


@dataclass
class StepContext:
    """One physics substep as the detectors see it. ``contact_geoms`` is (ncon, 2) geom ids."""

    model: mujoco.MjModel
    data: mujoco.MjData
    geoms: GeomIndex
    contact_geoms: np.ndarray
    wrench: np.ndarray  # (6,) filtered, tool-compensated wrist wrench
    ft_ratio: float  # max(|F| / F_limit, |T| / T_limit)
    grasp: GraspState
    joint_names: list[str]  # (8,) torso + active arm
    joint_qpos_ids: np.ndarray  # (8,)
    joint_ranges: np.ndarray  # (8, 2)
    joint_is_slide: np.ndarray  # (8,) bool
    robot_contact: bool = True  # False when no contact involves the robot (contact checks skip work)
    _robot_env: tuple[np.ndarray, np.ndarray] | None = None

    def robot_env_contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """(robot geom ids, environment geom ids) of contacts between the robot and anything else."""
        if self._robot_env is None:
            g = self.contact_geoms
            if g.shape[0] == 0:
                e = np.zeros(0, dtype=np.int64)
                self._robot_env = (e, e)
            else:
                r = self.geoms.robot
                r1, r2 = r[g[:, 0]], r[g[:, 1]]
                mixed = r1 ^ r2
                self._robot_env = (
                    np.where(r1, g[:, 0], g[:, 1])[mixed],
                    np.where(r1, g[:, 1], g[:, 0])[mixed],
                )
        return self._robot_env

    def geom_name(self, i: int) -> str:
        return self.model.geom(int(i)).name or f"geom {int(i)}"


class FailureDetector(ABC):
    """Fires (returns a human-readable reason) when the state at this substep is unsafe."""

    mode: ClassVar[FailureMode]

    def reset(self) -> None:  # noqa: B027 - optional hook
        """Forget any state kept between substeps."""

    @abstractmethod
    def check(self, ctx: StepContext) -> str | None:
        """``None`` when safe, else why it is unsafe."""
