"""The robot's action: one vector type for arm, base and gripper, with an exact inverse.

Layout of the (10,) action vector ``a``:

==========  =====  ==========================================================================
slice       unit   meaning
==========  =====  ==========================================================================
``a[0:3]``  m      end-effector translation, expressed in the robot base frame
``a[3:6]``  rad    end-effector rotation vector (axis * angle), base frame, applied on the left
``a[6:9]``  m, rad base body twist (dx, dy, dyaw), integrated over the action (an arc)
``a[9]``    --     gripper: +1 open, -1 close, 0 leave as is
==========  =====  ==========================================================================

Why these semantics: the inverse of every action is ``-a``, exactly. The end-effector target is
``(p + dp, exp(dr) R)`` whose inverse is ``(p, R)``; the base follows the constant body twist
``exp(xi)``, and ``exp(-xi) = exp(xi)^-1``; open undoes close. Gripper commands cannot be mixed with
motion in one action (the order of the two would make ``-a`` inexact), so :func:`Action.validate`
rejects them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

ACTION_DIM = 10
MAX_EE_TRANSLATION = 0.15  # m per action (paper, Appendix A: deltas in [0.0, 0.15])
MAX_EE_ROTATION = 0.6  # rad per action; not in the paper, keeps one IK step well-posed.
MAX_BASE_TRANSLATION = 1.0  # m per action; not in the paper (relative base commands).
MAX_BASE_ROTATION = np.pi / 2  # rad per action; not in the paper.


def clip_to_limits(v: np.ndarray) -> np.ndarray:
    """(10,) float64 copy of ``v`` with each motion part scaled back onto the per-action limits
    (:meth:`Action.validate` allows 1e-9 for rounding). The gripper entry is kept."""
    v = np.array(v, dtype=np.float64).reshape(-1)
    for sl, lim in (
        (slice(0, 3), MAX_EE_TRANSLATION),
        (slice(3, 6), MAX_EE_ROTATION),
        (slice(6, 8), MAX_BASE_TRANSLATION),
    ):
        n = float(np.linalg.norm(v[sl]))
        if n > lim:
            v[sl] *= lim / n
    v[8] = float(np.clip(v[8], -MAX_BASE_ROTATION, MAX_BASE_ROTATION))
    return v


class InvalidActionError(ValueError):
    """An action vector that the robot cannot execute; the message says what to change."""


@dataclass(frozen=True)
class Action:
    """One robot action. Build with the classmethods; ``vector`` is the (10,) float64 layout above."""

    vector: np.ndarray = field(default_factory=lambda: np.zeros(ACTION_DIM))

    def __post_init__(self) -> None:
        v = np.asarray(self.vector, dtype=np.float64).reshape(-1).copy()
        if v.shape != (ACTION_DIM,):
            raise InvalidActionError(f"an action has {ACTION_DIM} numbers, got shape {v.shape}")
        v.setflags(write=False)
        object.__setattr__(self, "vector", v)

    # -- constructors -------------------------------------------------------------------------
    @classmethod
    def ee(
        cls, translation: np.ndarray | list[float], rotation: np.ndarray | list[float] | None = None
    ) -> Action:
        """End-effector delta: translation (3,) m and optional rotation vector (3,) rad, base frame."""
        v = np.zeros(ACTION_DIM)
        v[0:3] = translation
        if rotation is not None:
            v[3:6] = rotation
        return cls(v)

    @classmethod
    def base(cls, dx: float, dy: float = 0.0, dyaw: float = 0.0) -> Action:
        """Base motion: body twist (dx, dy in m, dyaw in rad) integrated over the action."""
        v = np.zeros(ACTION_DIM)
        v[6:9] = (dx, dy, dyaw)
        return cls(v)

    @classmethod
    def gripper(cls, open_: bool) -> Action:
        v = np.zeros(ACTION_DIM)
        v[9] = 1.0 if open_ else -1.0
        return cls(v)

    @classmethod
    def open_gripper(cls) -> Action:
        return cls.gripper(True)

    @classmethod
    def close_gripper(cls) -> Action:
        return cls.gripper(False)

    # -- views ----------------------------------------------------------------------------------
    @property
    def ee_translation(self) -> np.ndarray:
        return self.vector[0:3]

    @property
    def ee_rotation(self) -> np.ndarray:
        return self.vector[3:6]

    @property
    def base_twist(self) -> np.ndarray:
        return self.vector[6:9]

    @property
    def gripper_command(self) -> float:
        return float(self.vector[9])

    @property
    def moves_arm(self) -> bool:
        return bool(np.any(self.vector[0:6] != 0.0))

    @property
    def moves_base(self) -> bool:
        return bool(np.any(self.vector[6:9] != 0.0))

    @property
    def is_gripper(self) -> bool:
        return self.vector[9] != 0.0

    def inverse(self) -> Action:
        """The action that undoes this one: ``-a``."""
        return Action(-self.vector)

    def __neg__(self) -> Action:
        return self.inverse()

    def validate(self) -> Action:
        """Raise :class:`InvalidActionError` with what to fix if the robot cannot execute this action."""
        v = self.vector
        if not np.all(np.isfinite(v)):
            raise InvalidActionError(f"action has non-finite entries: {v.tolist()}")
        if self.is_gripper and (self.moves_arm or self.moves_base):
            raise InvalidActionError("a gripper command cannot be combined with motion; send two actions")
        if self.is_gripper and abs(v[9]) != 1.0:
            raise InvalidActionError(f"gripper command must be +1 (open) or -1 (close), got {v[9]}")
        t = float(np.linalg.norm(v[0:3]))
        if t > MAX_EE_TRANSLATION + 1e-9:
            raise InvalidActionError(
                f"end-effector translation {t:.3f} m exceeds {MAX_EE_TRANSLATION} m; "
                "split it into smaller actions"
            )
        r = float(np.linalg.norm(v[3:6]))
        if r > MAX_EE_ROTATION + 1e-9:
            raise InvalidActionError(f"end-effector rotation {r:.3f} rad exceeds {MAX_EE_ROTATION} rad")
        bt = float(np.linalg.norm(v[6:8]))
        if bt > MAX_BASE_TRANSLATION + 1e-9:
            raise InvalidActionError(
                f"base translation {bt:.3f} m exceeds {MAX_BASE_TRANSLATION} m per action"
            )
        if abs(v[8]) > MAX_BASE_ROTATION + 1e-9:
            raise InvalidActionError(f"base rotation {v[8]:.3f} rad exceeds {MAX_BASE_ROTATION:.3f} rad")
        return self
