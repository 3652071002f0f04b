"""The robot's initial plan translated from a parsed human video.

A :class:`Plan` is an ordered tuple of :class:`PlannedSegment` s: the parsed segment, the robot
:class:`~safemimic.world.action.Action` s that imitate the human motion, the human grasp (for
grasping segments, used for grasp matching) and a :class:`SuccessSpec` naming the semantic goal that
the task code binds to a simulator predicate.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from safemimic.video.segment import Label, ParsedSegment, Verb
from safemimic.world.action import Action


@dataclass(frozen=True)
class SuccessSpec:
    """Name of a segment's success check: a verb and its objects, e.g. ``place(cup, shelf)``.

    The task code maps it to a predicate of the simulator state; nothing here evaluates it.
    """

    verb: Verb
    objects: tuple[str, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "verb", Verb(self.verb))
        object.__setattr__(self, "objects", tuple(str(o) for o in self.objects))

    @classmethod
    def from_label(cls, label: Label) -> SuccessSpec:
        return cls(label.verb, label.objects)

    @property
    def name(self) -> str:
        return f"{self.verb.value}({', '.join(self.objects)})"

    def __str__(self) -> str:
        return self.name


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class HumanGrasp:
    """The human's grasp at contact onset, for matching robot grasp candidates.

    Body frame B: origin on the floor under the hip, x = facing direction, y left, z up (like the
    robot base frame).

    Attributes:
        frame: track frame of the contact onset.
        object: name of the grasped object.
        wrist_pose_body: (7,) wrist position (m) and quaternion wxyz in B.
        object_position_body: (3,) grasped point of the object in B: the part (handle) of an
            articulated object if detected, else the object's position.
    """

    frame: int
    object: str
    wrist_pose_body: np.ndarray
    object_position_body: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "wrist_pose_body", _ro(self.wrist_pose_body))
        object.__setattr__(self, "object_position_body", _ro(self.object_position_body))

    @property
    def wrist_relative_to_object(self) -> np.ndarray:
        """(3,) wrist position minus the object's grasped point, B axes (the approach offset)."""
        return self.wrist_pose_body[:3] - self.object_position_body

    @property
    def approach_direction(self) -> np.ndarray:
        """(3,) unit vector from the wrist toward the object in B (zero if they coincide)."""
        d = -self.wrist_relative_to_object
        n = float(np.linalg.norm(d))
        return d / n if n > 1e-9 else np.zeros(3)

    def to_dict(self) -> dict[str, Any]:
        return {
            "frame": self.frame,
            "object": self.object,
            "wrist_pose_body": self.wrist_pose_body.tolist(),
            "object_position_body": self.object_position_body.tolist(),
        }


@dataclass(frozen=True, eq=False)
class PlannedSegment:
    """One segment of the plan.

    Attributes:
        segment: the parsed segment (type, label, frames).
        actions: robot actions in order; base twists for navigation, end-effector deltas in the robot
            base frame for grasping / manipulation, then a gripper command where the human's contact
            starts (close) or ends (open).
        success: the semantic goal to check after the segment.
        human_grasp: for grasping segments, the human grasp at contact onset.
        wrist_start_body: for grasping / manipulation segments, (7,) the human wrist pose (position
            m, quaternion wxyz) in the body frame B at the segment's first frame: its height is
            measured from the floor like the robot's base frame (the explorer matches a carried
            object's height to it, ``ExplorationConfig.carry_height_match``).
        place_offset_body: for a place segment, (3,) the carried object's position minus the place
            target's reference point (its moving part, a drawer's handle, if the target is articulated;
            else the centre of its detected box) where the human let go (the median over the segment's
            last frames), in B at the segment's first frame, m (the explorer first moves the robot's
            carried object so that the segment's actions end at the same offset,
            ``ExplorationConfig.place_align``). None where the track does not show both.
    """

    segment: ParsedSegment
    actions: tuple[Action, ...]
    success: SuccessSpec
    human_grasp: HumanGrasp | None = None
    wrist_start_body: np.ndarray | None = None
    place_offset_body: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.wrist_start_body is not None:
            w = _ro(self.wrist_start_body)
            if w.shape != (7,) or not np.all(np.isfinite(w)):
                raise ValueError(f"wrist_start_body must be 7 finite numbers (xyz + wxyz), got {w!r}")
            object.__setattr__(self, "wrist_start_body", w)
        if self.place_offset_body is not None:
            o = _ro(self.place_offset_body)
            if o.shape != (3,) or not np.all(np.isfinite(o)):
                raise ValueError(f"place_offset_body must be 3 finite numbers (m), got {o!r}")
            object.__setattr__(self, "place_offset_body", o)

    @property
    def num_actions(self) -> int:
        return len(self.actions)

    def total_ee_translation(self) -> np.ndarray:
        """(3,) sum of the end-effector translations of the segment (base frame)."""
        if not self.actions:
            return np.zeros(3)
        return np.sum([a.ee_translation for a in self.actions], axis=0)

    def to_dict(self) -> dict[str, Any]:
        d = self.segment.to_dict()
        d["num_actions"] = self.num_actions
        d["success"] = self.success.name
        d["human_grasp"] = None if self.human_grasp is None else self.human_grasp.to_dict()
        d["wrist_start_body"] = None if self.wrist_start_body is None else self.wrist_start_body.tolist()
        d["place_offset_body"] = None if self.place_offset_body is None else self.place_offset_body.tolist()
        return d


@dataclass(frozen=True, eq=False)
class Plan:
    """The translated plan: ordered planned segments and where they came from."""

    segments: tuple[PlannedSegment, ...]
    fps: float
    source: str = ""
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def actions(self) -> tuple[Action, ...]:
        """All actions of all segments, in order."""
        return tuple(a for s in self.segments for a in s.actions)

    @property
    def num_actions(self) -> int:
        return sum(s.num_actions for s in self.segments)

    def __len__(self) -> int:
        return len(self.segments)

    def to_dict(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "fps": self.fps,
            "num_actions": self.num_actions,
            "segments": [s.to_dict() for s in self.segments],
        }
