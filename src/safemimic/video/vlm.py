"""VLM labelling through any OpenAI-compatible chat-completions endpoint (paper: GPT-4o).

Configuration comes from :class:`VLMConfig` or the environment:

=============================  ==============================================================
``SAFEMIMIC_VLM_BASE_URL``     e.g. ``https://api.openai.com/v1`` or ``http://127.0.0.1:8000/v1``
``SAFEMIMIC_VLM_MODEL``        e.g. ``gpt-4o``
``SAFEMIMIC_VLM_API_KEY``      optional for local servers
=============================  ==============================================================

Keyframes of the track travel as base64 PNG (or JPEG) data URLs. The model must answer with one
JSON object; answers are validated against the action vocabulary and the detected object names, and
a malformed or invalid answer is retried (with the error shown to the model) a bounded number of
times, as are timeouts and transient HTTP errors; after that :class:`VLMError` says what failed.
Nothing is contacted unless a VLM labeller is used.
"""

from __future__ import annotations

import base64
import io
import json
import os
import re
import struct
import time
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal, TypeVar

import numpy as np

from safemimic.video.consistency import CONSISTENCY_SUFFIX, RuleBasedConsistency
from safemimic.video.labelers import ParseContext, SegmentCandidate
from safemimic.video.segment import (
    VERB_SPECS,
    Label,
    LabelError,
    ParsedSegment,
    SegmentType,
    Verb,
    verbs_of_type,
)

ENV_BASE_URL = "SAFEMIMIC_VLM_BASE_URL"
ENV_MODEL = "SAFEMIMIC_VLM_MODEL"
ENV_API_KEY = "SAFEMIMIC_VLM_API_KEY"

T = TypeVar("T")

_VERB_HELP: dict[Verb, str] = {
    Verb.NAVIGATE_TO: "the person walks to an object or place",
    Verb.NAVIGATE_WITH: "the person walks while carrying object 1 to object 2",
    Verb.REACH_FOR_AND_GRASP: "the hand moves to an object and closes on it (or on its handle)",
    Verb.PICK: "the grasped object is lifted",
    Verb.PLACE: "the held object 1 is put in or on object 2 and released",
    Verb.OPEN: "an articulated object (drawer, door, fridge, oven) is opened",
    Verb.CLOSE: "an articulated object is closed",
    Verb.WIPE: "surface object 1 is wiped with the held tool object 2",
}


class VLMError(RuntimeError):
    """The VLM could not be reached or kept answering wrongly; the message lists every attempt."""


@dataclass(frozen=True)
class VLMConfig:
    """How to reach the VLM.

    Attributes:
        base_url: OpenAI-compatible API root (``.../v1``).
        model: model name (paper: GPT-4o).
        api_key: key; local servers usually accept any value.
        timeout_s: per-request timeout.
        max_retries: retries after the first attempt (timeouts, connection and 5xx/429 errors,
            malformed or invalid answers).
        retry_backoff_s: wait before retry k is ``k * retry_backoff_s``.
        temperature: sampling temperature (0 for repeatable labels).
        max_tokens: answer budget.
        max_images: keyframes per request.
        image_format: ``png`` (no dependency) or ``jpeg`` (needs Pillow).
        json_mode: ask for ``response_format={"type": "json_object"}``; turn off for servers that
            reject it (the answer is parsed as JSON either way).
    """

    base_url: str | None = None
    model: str | None = None
    api_key: str | None = None
    timeout_s: float = 30.0
    max_retries: int = 2
    retry_backoff_s: float = 1.0
    temperature: float = 0.0
    max_tokens: int = 300
    max_images: int = 4
    image_format: Literal["png", "jpeg"] = "png"
    json_mode: bool = True

    @classmethod
    def from_env(cls, **overrides: Any) -> VLMConfig:
        """Config from ``SAFEMIMIC_VLM_*`` environment variables; keyword arguments win."""
        base = cls(
            base_url=os.environ.get(ENV_BASE_URL) or None,
            model=os.environ.get(ENV_MODEL) or None,
            api_key=os.environ.get(ENV_API_KEY) or None,
        )
        return replace(base, **overrides)

    def check(self) -> VLMConfig:
        """Raise :class:`VLMError` saying what to set if the endpoint or model is missing."""
        if not self.base_url:
            raise VLMError(
                f"no VLM endpoint: set {ENV_BASE_URL} (e.g. http://127.0.0.1:8000/v1) or VLMConfig.base_url"
            )
        if not self.model:
            raise VLMError(f"no VLM model: set {ENV_MODEL} (e.g. gpt-4o) or VLMConfig.model")
        if self.max_retries < 0 or self.timeout_s <= 0:
            raise VLMError("VLMConfig needs max_retries >= 0 and timeout_s > 0")
        if self.image_format not in ("png", "jpeg"):
            raise VLMError(f"image_format must be 'png' or 'jpeg', got {self.image_format!r}")
        return self


# -------------------------------------------------------------------------------------------------
# images
# -------------------------------------------------------------------------------------------------
def encode_png(rgb: np.ndarray) -> bytes:
    """PNG bytes of an (H, W, 3) uint8 image (stdlib zlib, no imaging library)."""
    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"expected an (H, W, 3) uint8 image, got shape {rgb.shape}")
    h, w, _ = rgb.shape
    raw = np.concatenate([np.zeros((h, 1), dtype=np.uint8), rgb.reshape(h, w * 3)], axis=1).tobytes()

    def chunk(tag: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
        )

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(raw, 6))
        + chunk(b"IEND", b"")
    )


def image_data_url(rgb: np.ndarray, fmt: str = "png") -> str:
    """``data:image/...;base64,...`` URL of an (H, W, 3) uint8 image."""
    if fmt == "jpeg":
        try:
            from PIL import Image
        except ImportError as exc:  # pragma: no cover - Pillow ships with matplotlib here
            raise VLMError("image_format 'jpeg' needs Pillow; use 'png'") from exc
        buf = io.BytesIO()
        Image.fromarray(np.asarray(rgb, dtype=np.uint8)).save(buf, format="JPEG", quality=90)
        data, mime = buf.getvalue(), "image/jpeg"
    else:
        data, mime = encode_png(rgb), "image/png"
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def select_keyframes(ctx: ParseContext, start: int, end: int, count: int) -> list[tuple[int, np.ndarray]]:
    """Up to ``count`` (frame, image) keyframes within ``[start, end]``, evenly spread.

    With none inside, the keyframe nearest to the middle of the range; none if the track has none.
    """
    kf, ki = ctx.track.keyframes, ctx.track.keyframe_indices
    if kf is None or ki is None or len(ki) == 0 or count <= 0:
        return []
    inside = np.flatnonzero((ki >= start) & (ki <= end))
    if len(inside) == 0:
        inside = np.array([int(np.argmin(np.abs(ki - (start + end) / 2)))])
    if len(inside) > count:
        inside = inside[np.round(np.linspace(0, len(inside) - 1, count)).astype(int)]
    return [(int(ki[i]), kf[i]) for i in inside]


# -------------------------------------------------------------------------------------------------
# client
# -------------------------------------------------------------------------------------------------
_FENCE = re.compile(r"^```(?:json)?\s*|\s*```$", re.IGNORECASE)


def parse_json_answer(text: str | None) -> dict[str, Any]:
    """The JSON object in a model answer (code fences tolerated); ValueError if there is none."""
    if text is None or not text.strip():
        raise ValueError("the answer is empty")
    t = _FENCE.sub("", text.strip())
    try:
        obj = json.loads(t)
    except json.JSONDecodeError:
        a, b = t.find("{"), t.rfind("}")
        if a < 0 or b <= a:
            raise ValueError(f"the answer is not JSON: {text[:120]!r}") from None
        try:
            obj = json.loads(t[a : b + 1])
        except json.JSONDecodeError as exc:
            raise ValueError(f"the answer is not valid JSON ({exc.msg}): {text[:120]!r}") from None
    if not isinstance(obj, dict):
        raise ValueError(f"the answer must be a JSON object, got {type(obj).__name__}")
    return obj


class VLMClient:
    """Chat-completions client with JSON answers, validation, timeouts and bounded retries."""

    def __init__(self, config: VLMConfig | None = None) -> None:
        self.config = (config or VLMConfig.from_env()).check()
        import openai  # imported here: parsing offline never needs it

        self._openai = openai
        self._client = openai.OpenAI(
            base_url=self.config.base_url,
            api_key=self.config.api_key or "not-needed",
            timeout=self.config.timeout_s,
            max_retries=0,  # retries are ours, so that malformed answers count too
        )

    def ask_json(
        self,
        system: str,
        text: str,
        images: Sequence[np.ndarray] = (),
        validate: Callable[[dict[str, Any]], T] | None = None,
    ) -> T | dict[str, Any]:
        """Send one prompt (+ images), return ``validate(answer_json)`` (or the JSON object).

        ``validate`` raises ValueError (or LabelError) on a wrong answer; the error is shown to the
        model on the next attempt. Raises :class:`VLMError` after ``1 + max_retries`` failures.
        """
        cfg = self.config
        content: list[dict[str, Any]] = [{"type": "text", "text": text}]
        for img in list(images)[: cfg.max_images]:
            content.append({"type": "image_url", "image_url": {"url": image_data_url(img, cfg.image_format)}})
        messages: list[dict[str, Any]] = [
            {"role": "system", "content": system},
            {"role": "user", "content": content},
        ]
        errors: list[str] = []
        oa = self._openai
        for attempt in range(cfg.max_retries + 1):
            if attempt and cfg.retry_backoff_s > 0:
                time.sleep(attempt * cfg.retry_backoff_s)
            kwargs: dict[str, Any] = {
                "model": cfg.model,
                "messages": messages,
                "temperature": cfg.temperature,
                "max_tokens": cfg.max_tokens,
            }
            if cfg.json_mode:
                kwargs["response_format"] = {"type": "json_object"}
            try:
                resp = self._client.chat.completions.create(**kwargs)
            except oa.APITimeoutError:
                errors.append(f"attempt {attempt + 1}: timed out after {cfg.timeout_s} s")
                continue
            except oa.APIConnectionError as exc:
                errors.append(f"attempt {attempt + 1}: cannot connect to {cfg.base_url} ({exc})")
                continue
            except oa.APIStatusError as exc:
                errors.append(f"attempt {attempt + 1}: HTTP {exc.status_code} from {cfg.base_url}")
                if exc.status_code < 500 and exc.status_code != 429:
                    break  # a client error will not fix itself
                continue
            try:
                choices = getattr(resp, "choices", None)
                if not choices:
                    raise ValueError("the response has no choices")
                answer = parse_json_answer(choices[0].message.content)
                return validate(answer) if validate is not None else answer
            except (ValueError, LabelError, KeyError, TypeError) as exc:
                errors.append(f"attempt {attempt + 1}: malformed answer: {exc}")
                messages = messages[:2] + [
                    {"role": "assistant", "content": _content_text(resp)},
                    {
                        "role": "user",
                        "content": f"That answer is invalid: {exc}. Reply with the JSON object only.",
                    },
                ]
        raise VLMError(
            f"VLM {cfg.model!r} at {cfg.base_url} gave no valid answer after {len(errors)} attempt(s): "
            + "; ".join(errors)
        )


def _content_text(resp: Any) -> str:
    try:
        return str(resp.choices[0].message.content or "")
    except (AttributeError, IndexError, TypeError):
        return ""


# -------------------------------------------------------------------------------------------------
# labeller and consistency
# -------------------------------------------------------------------------------------------------
SYSTEM_PROMPT = (
    "You annotate segments of a third-person video of a person doing a household task, so that a "
    "mobile robot can imitate it. Classify what happens with the given action vocabulary and the "
    "given object names only. Reply with a single JSON object and nothing else."
)


def _vocabulary(verbs: Sequence[Verb]) -> str:
    return "\n".join(f"- {v.value}: {VERB_SPECS[v].template} ({_VERB_HELP[v]})" for v in verbs)


def _objects_text(ctx: ParseContext) -> str:
    t = ctx.track
    return ", ".join(
        f"{n} ({c}{', articulated' if a else ''})"
        for n, c, a in zip(t.object_names, t.object_categories, t.object_articulated.tolist(), strict=True)
    )


def validate_label(answer: dict[str, Any], segment_type: SegmentType, names: Sequence[str]) -> Label:
    """A :class:`Label` from a VLM answer ``{"verb": ..., "objects": [...]}``; ValueError if invalid."""
    allowed = verbs_of_type(segment_type)
    verb = str(answer.get("verb", "")).strip().lower()
    if verb not in {v.value for v in allowed}:
        raise ValueError(
            f"verb {answer.get('verb')!r} is not allowed for a {segment_type.value} segment; "
            f"choose one of {[v.value for v in allowed]}"
        )
    objects = answer.get("objects")
    if isinstance(objects, str):
        objects = [objects]
    if not isinstance(objects, list) or not all(isinstance(o, str) for o in objects):
        raise ValueError(f"'objects' must be a list of object names, got {objects!r}")
    unknown = [o for o in objects if o not in names]
    if unknown:
        raise ValueError(f"unknown object(s) {unknown}; use only these names: {list(names)}")
    return Label(Verb(verb), tuple(objects))


class VLMLabeler:
    """Labels each segment by asking the VLM with its keyframes and a short tracker summary."""

    name = "vlm"

    def __init__(self, client: VLMClient | None = None, keyframes_per_segment: int = 3) -> None:
        self.client = client or VLMClient()
        self.keyframes_per_segment = keyframes_per_segment

    def prompt(self, ctx: ParseContext, c: SegmentCandidate) -> str:
        """The user text for candidate ``c`` (the images are sent alongside)."""
        t = ctx.track
        verbs = verbs_of_type(c.type)
        e = min(c.end_frame, t.num_frames - 1)
        hip0, hip1 = t.hip[c.start_frame], t.hip[e]
        held = "nothing" if c.held_object is None else ctx.name(c.held_object)
        frames = [f for f, _ in select_keyframes(ctx, c.start_frame, e, self.keyframes_per_segment)]
        lines = [
            f"Segment frames {c.start_frame}-{c.end_frame} "
            f"({t.timestamps[c.start_frame]:.1f}-{t.timestamps[e]:.1f} s), segment type: {c.type.value}.",
            "Possible actions for this segment type (choose exactly one):",
            _vocabulary(verbs),
            f"Detected objects (use these exact names): {_objects_text(ctx)}.",
            f"Tracker summary: the hip moved {np.linalg.norm(hip1[:2] - hip0[:2]):.2f} m and turned "
            f"{np.degrees(abs(hip1[3] - hip0[3])):.0f} deg; the hand holds or touches: {held}; "
            f"grasp at start: {c.starts_with_grasp}; release at end: {c.ends_with_release}.",
            (
                f"The images are keyframes {frames} of this segment, in time order."
                if frames
                else "No images."
            ),
            'Answer format: {"verb": "<action>", "objects": ["<name>", ...]} with the objects in the '
            "order of the action's template.",
        ]
        return "\n".join(lines)

    def label(self, context: ParseContext, candidate: SegmentCandidate) -> Label:
        images = [
            img
            for _, img in select_keyframes(
                context, candidate.start_frame, candidate.end_frame, self.keyframes_per_segment
            )
        ]
        names = context.track.object_names
        out = self.client.ask_json(
            SYSTEM_PROMPT,
            self.prompt(context, candidate),
            images,
            validate=lambda a: validate_label(a, candidate.type, names),
        )
        assert isinstance(out, Label)
        return out


class VLMConsistency:
    """The paper's backward correction: re-prompt the VLM with all labels in order and video frames.

    The answer ``{"labels": [{"verb": ..., "objects": [...]}, ...]}`` must keep the number of segments
    and each segment's type. With ``then_rules`` the rule-based pass runs afterwards as a safety net.
    """

    name = "vlm"

    def __init__(self, client: VLMClient | None = None, max_images: int = 6, then_rules: bool = True) -> None:
        self.client = client or VLMClient()
        self.max_images = max_images
        self.then_rules = then_rules

    def prompt(self, ctx: ParseContext, segments: Sequence[ParsedSegment]) -> str:
        listing = "\n".join(
            f"{i}. [{s.type.value}] frames {s.start_frame}-{s.end_frame}: {s.label.text}"
            for i, s in enumerate(segments)
        )
        return "\n".join(
            [
                "These labels were given to consecutive segments of one video, independently:",
                listing,
                f"Detected objects (use these exact names): {_objects_text(ctx)}.",
                "Correct inconsistencies between consecutive actions and objects: a navigation goes to the "
                "object of the next action; the object carried or placed is the one that was picked; keep "
                "each segment's type. Possible actions:",
                _vocabulary(list(Verb)),
                'Answer format: {"labels": [{"verb": "<action>", "objects": ["<name>", ...]}, ...]} '
                f"with exactly {len(segments)} entries in the same order.",
            ]
        )

    def apply(self, context: ParseContext, segments: Sequence[ParsedSegment]) -> list[ParsedSegment]:
        segs = list(segments)
        if not segs:
            return segs
        names = context.track.object_names
        images = [
            img for _, img in select_keyframes(context, 0, context.track.num_frames - 1, self.max_images)
        ]

        def validate(answer: dict[str, Any]) -> list[Label]:
            labels = answer.get("labels")
            if not isinstance(labels, list) or len(labels) != len(segs):
                raise ValueError(f"'labels' must be a list of {len(segs)} entries, got {labels!r:.200}")
            return [validate_label(lab, s.type, names) for lab, s in zip(labels, segs, strict=True)]

        labels = self.client.ask_json(SYSTEM_PROMPT, self.prompt(context, segs), images, validate=validate)
        assert isinstance(labels, list)
        out = [
            s if lab == s.label else s.with_label(lab, source=s.source + CONSISTENCY_SUFFIX)
            for s, lab in zip(segs, labels, strict=True)
        ]
        if self.then_rules:
            out = RuleBasedConsistency().apply(context, out)
        return out
