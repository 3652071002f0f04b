"""The exploration trace: every candidate with its per-mode risks, every execution, backtrack, grasp-mode
switch and (recorded by the evaluation, not seen by the explorer) every real failure.

Schema (``TRACE_VERSION``): a JSON object ``{"version", "meta", "events": [...]}``; each event has
``type`` and ``t`` (index) and, by type:

* ``candidates``: ``segment``, ``depth``, ``candidates``: list of ``{"action": [10], "risks": [K],
  "q_safe": float, "filtered": bool, "sensed_before": bool}`` (sorted as explored: lowest risk first;
  ``sensed_before``: skipped, it was sensed failing from this state before);
* ``execute``: ``segment``, ``kind`` (``action`` | ``joints`` | ``grasp``), ``action`` ([10] or null),
  ``inverse`` (bool: a backtrack step), ``q_safe`` (float or null), ``ee`` ([3] base frame),
  ``base`` ([3] world), ``real_failures`` ({mode: reason}, filled in by the evaluation's observer, which also
  sets ``carried_over`` True where every failure only went on from the action before), and ``depth``
  (int) for a candidate chosen by the search at that step (absent for the actions outside it);
* ``backtrack``: ``segment``, ``to`` (``step`` | ``segment`` | ``grasp``), ``reason`` ("no safe
  continuation", "sensed failure: ..." for the sensed-failure reflex, "known dead end" where the same
  depth already failed from this state, ...);
* ``grasp_mode``: ``segment``, ``mode`` (index), ``pose`` ([7]), ``approach`` ([3]), ``result``, and
  where they apply ``base_move`` ([3] body twist made first) and ``follow`` ([2] m, base frame: how far
  the object had moved since it was first seen, ``regrasp_follow``; recorded whether or not the
  move was made);
* ``segment``: ``segment``, ``name``, ``success`` (bool), ``actions`` (executed in the segment);
* ``look``: ``segment``, ``pans`` (head pan angles, rad, scanned for grasp detection), or ``pans``,
  ``tilt`` and ``reason`` "held object" (the head turned to the tool for a place's alignment);
* ``drive_hand``: ``segment``, ``step`` (``lift`` before a drive that follows arm work, ``lower`` after
  it, ``back_out`` along the approach first after letting go of a handle, or of an object where the
  lift was refused), ``risks`` ([K]), ``q_safe``, ``executed`` (False: predicted unsafe, skipped);
* ``release``: ``segment``, ``risks`` ([K]), ``q_safe``, ``executed``: the planned release of a
  manipulation segment whose goal held before the plan's last step (the gripper opened then);
* ``carry_height``: ``segment``, ``dz`` (m), ``steps``: vertical tool steps put before a manipulation
  segment's actions to bring a carried object to the human's height (``carry_height_match``);
* ``place_align``: ``segment``, and ``dxy`` (m, base frame) and ``steps``: horizontal tool steps put
  before a place segment's actions to bring the carried object to the human's offset from the target
  (``place_align``), with ``rise`` (m, up before them and down after); or ``skipped`` ("not seen" with
  ``points``, "size" with ``dxy``, "rise" with ``dxy`` and ``rise``); or ``fallback``: the aligned
  sequence failed and the human's unaligned one follows;
* ``drive_base``: ``segment``, ``step`` (``back_off`` | ``return``), ``risks``, ``q_safe``,
  ``executed`` and optionally ``sensed`` / ``kinematic`` (as ``drive_hand``), ``undone`` (the drive's
  goal did not hold after the return, so it was taken back): the base's step back before retrying a
  failed drive and its step forward at the end of each of the retry's sequences (``drive_back_off``;
  several per retry).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

TRACE_VERSION = 1
EVENT_TYPES = (
    "candidates",
    "execute",
    "backtrack",
    "grasp_mode",
    "segment",
    "look",
    "drive_hand",
    "release",
    "carry_height",
    "place_align",
    "drive_base",
)


@dataclass
class Trace:
    meta: dict[str, Any] = field(default_factory=dict)
    events: list[dict[str, Any]] = field(default_factory=list)

    def add(self, type_: str, **fields: Any) -> dict[str, Any]:
        if type_ not in EVENT_TYPES:
            raise ValueError(f"unknown trace event type {type_!r}; one of {EVENT_TYPES}")
        ev = {"type": type_, "t": len(self.events), **fields}
        self.events.append(ev)
        return ev

    def of_type(self, type_: str) -> list[dict[str, Any]]:
        return [e for e in self.events if e["type"] == type_]

    def to_dict(self) -> dict[str, Any]:
        return {"version": TRACE_VERSION, "meta": self.meta, "events": self.events}

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict()))

    @classmethod
    def load(cls, path: str | Path) -> Trace:
        try:
            d = json.loads(Path(path).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise ValueError(f"{path}: not a readable trace file ({exc})") from exc
        if not isinstance(d, dict) or d.get("version") != TRACE_VERSION or "events" not in d:
            raise ValueError(f"{path}: not a safemimic trace of version {TRACE_VERSION}")
        return cls(meta=d.get("meta", {}), events=list(d["events"]))
