"""Segment success from its semantic goal: a simulator predicate by default, or a VLM.

``SuccessDetector.check(name, robot)`` answers whether the goal called ``name`` (e.g.
``place(item, box)``) holds now. ``ready_name(name)`` names the question asked before letting go of a
carried object in a place: would opening the gripper now reach the goal (the object over or in its
target)? A detector says with ``knows`` whether it can answer a name. ``PredicateSuccess`` maps names
to callables of the simulator state (the default in simulation); ``VLMSuccessDetector`` asks an
OpenAI-compatible VLM about the head-camera image through the same client as the VLM labeller.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

READY_SUFFIX = " [letting go now]"


def ready_name(name: str) -> str:
    """The name of the pre-release question for goal ``name``."""
    return name + READY_SUFFIX


class SuccessDetector(Protocol):
    def check(self, name: str, robot: Any) -> bool:
        """Whether the semantic goal ``name`` holds in the robot's current situation."""
        ...


class PredicateSuccess:
    """Success from simulator predicates: ``predicates[name]() -> bool``."""

    def __init__(self, predicates: dict[str, Callable[[], bool]]) -> None:
        self.predicates = dict(predicates)

    def knows(self, name: str) -> bool:
        """Whether there is a predicate for ``name``."""
        return name in self.predicates

    def check(self, name: str, robot: Any) -> bool:
        if name not in self.predicates:
            raise KeyError(f"no success predicate for goal {name!r}; known: {sorted(self.predicates)}")
        return bool(self.predicates[name]())


class VLMSuccessDetector:
    """Asks a VLM whether the goal is achieved, through the labeller's OpenAI-compatible client.

    ``render(robot) -> (H, W, 3) uint8`` gives the head-camera image. The client
    (``safemimic.video.vlm.VLMClient``: base URL / model / key from ``VLMConfig`` or the
    ``SAFEMIMIC_VLM_*`` variables, timeouts, bounded retries, answers validated) must answer JSON
    ``{"success": true|false}``; after the retries it raises ``VLMError``.
    """

    SYSTEM = (
        "You verify a robot's progress from its head camera. Answer only with JSON "
        '{"success": true} or {"success": false}.'
    )

    def __init__(self, render: Callable[[Any], Any], config: Any = None) -> None:
        from safemimic.video.vlm import VLMClient, VLMConfig  # noqa: PLC0415 - needs openai

        self.client = VLMClient(config if config is not None else VLMConfig.from_env())
        self.render = render

    @staticmethod
    def _validate(answer: dict[str, Any]) -> bool:
        if not isinstance(answer.get("success"), bool):
            raise ValueError(f'the answer needs a boolean "success", got {answer!r}')
        return bool(answer["success"])

    def knows(self, name: str) -> bool:
        """Any goal can be asked about, the pre-release question of a place included."""
        return True

    def check(self, name: str, robot: Any) -> bool:
        if name.endswith(READY_SUFFIX):
            goal = name[: -len(READY_SUFFIX)]
            text = (
                f"The robot holds an object for the goal '{goal}'. Would opening the gripper now "
                "achieve it (is the object in, or just above, its target)?"
            )
        else:
            text = f"Has the robot achieved the goal '{name}'?"
        return bool(self.client.ask_json(self.SYSTEM, text, [self.render(robot)], self._validate))
