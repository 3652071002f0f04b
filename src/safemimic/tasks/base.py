"""The task interface: a scene, ordered segments with success predicates, an embodiment gap, and
the human's strategy next to robot-feasible ones.

Each task is one small file (mujoco_playground style): a frozen config from ``default_config()``, a
scene built in code, ``segments()`` in the paper's vocabulary (``safemimic.video.segment``), and
scripted strategies (``safemimic.tasks.strategy``). The robot starts at the world origin facing +x, 1-2 m
from the first object, so every task begins with a navigation segment.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

from safemimic.tasks.predicates import Predicate
from safemimic.tasks.scenes.common import HomeScene, SceneObject
from safemimic.tasks.strategy import Step
from safemimic.video.segment import Label, SegmentType, Verb
from safemimic.world.failure_mode import FailureMode
from safemimic.world.robot.mujoco_robot import MujocoRobot, RobotConfig


@dataclass(frozen=True)
class Segment:
    """One segment of a task: a verb with its objects (``Label``) and its success predicate."""

    verb: Verb
    objects: tuple[str, ...]
    predicate: Predicate

    @property
    def label(self) -> Label:
        return Label(self.verb, self.objects)

    @property
    def type(self) -> SegmentType:
        return self.verb.segment_type

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": self.type.value,
            "verb": self.verb.value,
            "objects": list(self.objects),
            "label": self.label.text,
            "success": self.predicate.describe(),
        }


@dataclass(frozen=True)
class EmbodimentGap:
    """Why the human strategy fails for TIAGo++: the segment where it fails, the detector expected to
    fire (``None`` where the failure is the segment's predicate, not a safety event), and the adaptation."""

    segment: int
    expected: tuple[FailureMode, ...]
    description: str
    adaptation: str


@dataclass(frozen=True)
class HumanStyle:
    """A demonstrator: ``speed`` scales motion speed, ``reach`` shifts where they stand (m further from
    the object, negative closer), ``grasp_height`` shifts their grasp point on objects (m)."""

    name: str = "default"
    speed: float = 1.0
    reach: float = 0.0
    grasp_height: float = 0.0
    hip_height: float = 0.95  # m


STYLES: dict[str, HumanStyle] = {
    "default": HumanStyle(),
    "hasty_tall": HumanStyle("hasty_tall", speed=1.5, reach=0.04, grasp_height=0.01, hip_height=1.02),
    "slow_short": HumanStyle("slow_short", speed=0.7, reach=-0.03, grasp_height=-0.01, hip_height=0.88),
}


class Task(ABC):
    """A multi-step mobile-manipulation task. Subclasses set ``name``, ``gap`` and implement the rest."""

    name: ClassVar[str]
    gap: ClassVar[EmbodimentGap]

    def __init__(self, config: Any = None) -> None:
        self.config = config if config is not None else self.default_config()

    @classmethod
    @abstractmethod
    def default_config(cls) -> Any:
        """The frozen dataclass config of the task."""

    @abstractmethod
    def build_scene(self) -> HomeScene:
        """A fresh scene of this task."""

    @abstractmethod
    def segments(self) -> tuple[Segment, ...]:
        """The ordered segments with their success predicates."""

    @abstractmethod
    def human_strategy(self, style: HumanStyle | None = None) -> list[Step]:
        """What the human does, in robot terms (base poses = hips, tool poses = the human's grasps)."""

    @abstractmethod
    def feasible_strategies(self) -> list[list[Step]]:
        """At least one scripted strategy with which TIAGo++ completes the task safely."""

    # -- running ---------------------------------------------------------------------------------
    def make_robot(self, seed: int = 0, config: RobotConfig | None = None) -> MujocoRobot:
        """A reset deployment robot in this task's scene (with the task's trackers attached)."""
        scene = self.build_scene()
        robot = MujocoRobot(scene, config=config, seed=seed)
        self.attach(robot)
        self.reset(robot, seed)
        return robot

    def attach(self, robot: MujocoRobot) -> None:  # noqa: B027 - optional hook
        """Attach per-substep trackers (e.g. the whiteboard ink) to ``robot``."""

    def reset(self, robot: MujocoRobot, seed: int | None = None) -> None:
        """Reset the robot (its reset folds the left arm behind the torso) and the task's trackers."""
        robot.reset(seed)
        self.reset_trackers(robot)

    def reset_trackers(self, robot: MujocoRobot) -> None:  # noqa: B027 - optional hook
        """Reset task trackers after ``robot.reset``."""

    def segment_success(self, robot: MujocoRobot) -> list[bool]:
        """Every segment's predicate on the current state (earlier ones may no longer hold)."""
        return [s.predicate.check(robot) for s in self.segments()]

    def success(self, robot: MujocoRobot) -> bool:
        """Task success: the last segment's predicate and the last ``place`` segment's predicate hold now
        (so that closing an empty drawer, or turning on the faucet over an empty sink, does not count)."""
        segs = self.segments()
        places = [s for s in segs if s.verb is Verb.PLACE]
        final = [segs[-1]] + ([places[-1]] if places and places[-1] is not segs[-1] else [])
        return all(s.predicate.check(robot) for s in final)

    def scene_objects(self) -> list[SceneObject]:
        """The semantic objects of the scene (built once to read them)."""
        from safemimic.world.model import build_world

        scene = self.build_scene()
        build_world(scene)
        return scene.objects

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "doc": (type(self).__doc__ or "").strip().split("\n")[0],
            "segments": [s.to_dict() for s in self.segments()],
            "gap": {
                "segment": self.gap.segment,
                "expected": [m.slug for m in self.gap.expected],
                "description": self.gap.description,
                "adaptation": self.gap.adaptation,
            },
        }
