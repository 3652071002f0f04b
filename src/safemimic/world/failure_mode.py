"""The failure modes that SafeMimic predicts (safety Q-functions) and detects (simulator monitor)."""

from __future__ import annotations

from enum import IntEnum


class FailureMode(IntEnum):
    """One per safety Q-function; the integer is the column in label arrays of shape (P, K)."""

    ARM_COLLISION = 0
    BASE_COLLISION = 1
    JOINT_LIMIT = 2
    FORCE_TORQUE = 3
    GRASP_LOSS = 4  # grasp lost while manipulating an articulated object
    OBJECT_DROP = 5

    @property
    def slug(self) -> str:
        return self.name.lower()


NUM_FAILURE_MODES = len(FailureMode)  # K = 6
