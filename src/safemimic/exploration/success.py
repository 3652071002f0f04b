"""Segment success from its semantic goal: a simulator predicate by default, or a VLM.

``SuccessDetector.check(name, robot)`` answers whether the goal called ``name`` (e.g.
``place(item, box)``) holds now. ``PredicateSuccess`` maps names to callables of the simulator state (the
default in simulation); ``VLMSuccessDetector`` asks an OpenAI-compatible VLM about the head-camera image.
"""

from __future__ import annotations

import base64
import io
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol


class SuccessDetector(Protocol):
    def check(self, name: str, robot: Any) -> bool:
        """Whether the semantic goal ``name`` holds in the robot's current situation."""
        ...


class PredicateSuccess:
    """Success from simulator predicates: ``predicates[name]() -> bool``."""

    def __init__(self, predicates: dict[str, Callable[[], bool]]) -> None:
        self.predicates = dict(predicates)

    def check(self, name: str, robot: Any) -> bool:
        if name not in self.predicates:
            raise KeyError(f"no success predicate for goal {name!r}; known: {sorted(self.predicates)}")
        return bool(self.predicates[name]())


class SuccessDetectorError(RuntimeError):
    """The VLM success detector could not get a valid answer."""


@dataclass(frozen=True)
class VLMSuccessConfig:
    base_url: str | None = None  # default: $SAFEMIMIC_VLM_BASE_URL
    model: str | None = None  # default: $SAFEMIMIC_VLM_MODEL
    api_key: str | None = None  # default: $SAFEMIMIC_VLM_API_KEY
    timeout: float = 30.0  # s per request
    retries: int = 2
    image_size: tuple[int, int] = (320, 240)


class VLMSuccessDetector:
    """Asks a VLM behind an OpenAI-compatible chat-completions API whether the goal is achieved.

    The image comes from ``render(robot) -> (H, W, 3) uint8`` (the head camera). The answer must be JSON
    ``{"success": true|false}``; anything else is retried, then raises :class:`SuccessDetectorError`.
    """

    def __init__(self, render: Callable[[Any], Any], config: VLMSuccessConfig | None = None) -> None:
        from openai import OpenAI  # noqa: PLC0415 - optional at import time

        self.config = c = config or VLMSuccessConfig()
        base_url = c.base_url or os.environ.get("SAFEMIMIC_VLM_BASE_URL")
        model = c.model or os.environ.get("SAFEMIMIC_VLM_MODEL")
        if not base_url or not model:
            raise SuccessDetectorError(
                "the VLM success detector needs a base URL and a model: set SAFEMIMIC_VLM_BASE_URL and "
                "SAFEMIMIC_VLM_MODEL (or VLMSuccessConfig)"
            )
        self.model = model
        self.client = OpenAI(
            base_url=base_url,
            api_key=c.api_key or os.environ.get("SAFEMIMIC_VLM_API_KEY", "none"),
            timeout=c.timeout,
            max_retries=0,
        )
        self.render = render

    def _image_url(self, robot: Any) -> str:
        import matplotlib.image  # noqa: PLC0415

        buf = io.BytesIO()
        matplotlib.image.imsave(buf, self.render(robot), format="png")
        return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode()

    def check(self, name: str, robot: Any) -> bool:
        prompt = (
            f"You see a robot's head camera. Has the robot achieved the goal '{name}'? "
            'Answer only with JSON: {"success": true} or {"success": false}.'
        )
        content: list[dict[str, Any]] = [
            {"type": "text", "text": prompt},
            {"type": "image_url", "image_url": {"url": self._image_url(robot)}},
        ]
        last: Exception | None = None
        for _ in range(self.config.retries + 1):
            try:
                messages: Any = [{"role": "user", "content": content}]
                resp = self.client.chat.completions.create(model=self.model, messages=messages, temperature=0)
                text = (resp.choices[0].message.content or "").strip()
                start, end = text.find("{"), text.rfind("}")
                answer = json.loads(text[start : end + 1])
                if isinstance(answer.get("success"), bool):
                    return bool(answer["success"])
                last = ValueError(f"answer has no boolean 'success': {text!r}")
            except Exception as exc:  # timeouts, HTTP errors, malformed JSON: retry
                last = exc
        raise SuccessDetectorError(f"VLM success check for {name!r} failed after retries: {last}")
