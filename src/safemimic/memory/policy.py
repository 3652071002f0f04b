"""The policy memory in Algorithm 1: grasp priors and action samplers for the explorer's segments.

``PolicyMemory.load(path)`` reads a checkpoint; ``apply_memory(goals, memory, obs_provider, task)``
returns the goals with ``grasp_prior`` (grasping segments) or ``sampler`` (motion segments) set where the
memory knows the segment's text, and the other goals unchanged (they keep the human's actions, as the
paper's "for the segments that are not learned, we reuse the actions obtained from the human video").
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from safemimic.exploration.explorer import GRASPING, SegmentGoal, sample_around
from safemimic.exploration.grasp_modes import GraspCandidate, GraspModeSampler, pose_distance_matrix
from safemimic.memory.augment import matrix_to_quat
from safemimic.memory.dataset import GRASP, MOTION, cloud_of, segment_texts
from safemimic.memory.model import (
    ACTION_SCALE,
    MemoryConfig,
    MemoryNet,
    TextEmbedder,
    TextEncoder,
    rot6d_to_matrix,
)
from safemimic.memory.train import MemoryCheckpointError, checkpoint_file, load_memory
from safemimic.world.action import Action
from safemimic.world.observation import Observation

ObsLike = Observation | Callable[[], Observation]


class UnknownSegmentError(KeyError):
    """The memory was not trained on this segment text."""


@dataclass(frozen=True)
class Prediction:
    """What the memory predicts for one segment, base frame at the segment start."""

    grasp: np.ndarray  # (7,) tool pose xyz + quaternion wxyz
    actions: np.ndarray  # (L, 10) the valid prefix of the predicted sequence, gripper entries snapped
    valid_prob: np.ndarray  # (T_max,) probability that each step belongs to the sequence


def snap_actions(raw: np.ndarray) -> np.ndarray:
    """(L, 10) predictions -> executable action vectors: gripper entry snapped to -1 / 0 / +1, and a step
    with a gripper command carries no motion (an :class:`Action` cannot mix them)."""
    out = np.array(raw, dtype=np.float64, copy=True)
    g = out[:, 9]
    grip = np.abs(g) > 0.5
    out[:, 9] = np.where(grip, np.sign(g), 0.0)
    out[grip, :9] = 0.0
    return out


class PolicyMemory:
    """A trained memory: ``knows(text)``, ``predict(text, obs)``, and the explorer hooks."""

    def __init__(
        self,
        net: MemoryNet,
        texts: dict[str, str],
        embeddings: dict[str, np.ndarray],
        seed: int = 0,
        metadata: dict[str, Any] | None = None,
    ) -> None:
        self.net = net.eval()
        self.config: MemoryConfig = net.config
        self.texts = dict(texts)  # text -> grasp | motion
        self.embedder = TextEmbedder(_NoEncoder(self.config.text_dim), cache=embeddings)
        self.seed = seed
        self.metadata = dict(metadata or {})

    @classmethod
    def load(cls, path: str | Path, seed: int = 0) -> PolicyMemory:
        """Raises :class:`MemoryCheckpointError` (missing / corrupt / incompatible file)."""
        m = load_memory(path)
        return cls(m.net, m.texts, m.embeddings, seed=seed, metadata=m.metadata)

    @classmethod
    def load_or_none(cls, path: str | Path | None, seed: int = 0) -> PolicyMemory | None:
        """``None`` where there is no checkpoint file (the explorer then follows the human); ``path`` may be
        the file or the directory ``memory train --out`` wrote it to."""
        if path is None or not checkpoint_file(path).is_file():
            return None
        return cls.load(path, seed=seed)

    def knows(self, text: str, kind: str | None = None) -> bool:
        """Whether the memory was trained on segment ``text`` (and, if given, for ``grasp`` / ``motion``)."""
        return text in self.texts and (kind is None or self.texts[text] == kind)

    def _require(self, text: str, kind: str) -> None:
        if not self.knows(text):
            raise UnknownSegmentError(
                f"the memory knows no segment {text!r}; known: {sorted(self.texts)}. Use apply_memory, which "
                "leaves unknown segments to the human"
            )
        if self.texts[text] != kind:
            raise UnknownSegmentError(
                f"the memory learned {text!r} as a {self.texts[text]} segment, not {kind}"
            )

    @torch.no_grad()
    def predict(self, text: str, obs: Observation, seed: int | None = None) -> Prediction:
        """Grasp and action sequence for segment ``text`` seen as ``obs`` (its cloud in the base frame)."""
        if text not in self.texts:
            raise UnknownSegmentError(f"the memory knows no segment {text!r}; known: {sorted(self.texts)}")
        cloud = cloud_of(obs, self.config.num_points, self.seed if seed is None else seed)  # (N, 3)
        points = torch.from_numpy(cloud)[None]  # (1, N, 3)
        emb = torch.from_numpy(self.embedder([text]))  # (1, text_dim)
        out = self.net(points, emb)
        rot = rot6d_to_matrix(out.grasp_rot6d)[0].double().numpy()  # (3, 3)
        pose = np.concatenate([out.grasp_position[0].double().numpy(), matrix_to_quat(rot)])
        prob = torch.sigmoid(out.valid_logits[0]).double().numpy()  # (T,)
        invalid = np.flatnonzero(prob < 0.5)
        length = int(invalid[0]) if invalid.size else len(prob)  # the valid prefix
        acts = out.actions[0].double().numpy()[:length] * ACTION_SCALE  # (L, 10)
        return Prediction(pose, snap_actions(acts), prob)

    def grasp_prior(
        self, text: str, target_body: int = -1, snap_to: GraspModeSampler | None = None
    ) -> Callable[[Any], GraspCandidate | None]:
        """A ``SegmentGoal.grasp_prior``: the memory's grasp for ``text`` in the observation it is given.

        With ``snap_to``, the prediction is replaced by the closest collision-free candidate of that
        sampler for ``target_body`` (the memory then picks among the grasp generator's grasps, as the
        paper's ``G.pop(g_robot)``); with no candidate the raw prediction is used."""
        self._require(text, GRASP)

        def prior(obs: Any) -> GraspCandidate | None:
            pred = GraspCandidate(pose=self.predict(text, obs).grasp, score=1.0)
            if snap_to is None or target_body < 0:
                return pred
            cands = snap_to.candidates(obs, target_body)
            if not cands:
                return pred
            d = pose_distance_matrix([pred, *cands])[0, 1:]
            return cands[int(np.argmin(d))]

        return prior

    def sampler(
        self,
        text: str,
        obs: ObsLike,
        sigma: float = 0.05,
        fallback: Sequence[Action] = (),
    ) -> Callable[[np.random.Generator, int], np.ndarray]:
        """A ``SegmentGoal.sampler``: m sequences ~ N(prediction, sigma), the first the prediction itself.

        ``obs`` is the observation at the segment start, or a callable returning it (called when the
        explorer asks for samples, i.e. at the segment start). If the memory predicts an empty sequence,
        the samples are drawn around ``fallback`` (the human's actions) instead."""
        self._require(text, MOTION)

        def sample(rng: np.random.Generator, m: int) -> np.ndarray:
            o = obs() if callable(obs) else obs
            acts = self.predict(text, o).actions
            seq = tuple(Action(a) for a in acts) if len(acts) else tuple(fallback)
            return sample_around(seq, m, sigma, rng)

        return sample


class _NoEncoder:
    """Encoder of a loaded memory: its texts' embeddings are stored; a new text has none."""

    name = "stored"

    def __init__(self, dim: int) -> None:
        self.dim = dim

    def encode(self, texts: Sequence[str]) -> np.ndarray:
        raise UnknownSegmentError(
            f"no stored embedding for {list(texts)}: the memory was not trained on them"
        )


def apply_memory(
    goals: Sequence[SegmentGoal],
    memory: PolicyMemory | None,
    obs_provider: Callable[[], Observation] | None,
    task: str = "",
    texts: Sequence[str] | None = None,
    sigma: float = 0.05,
    snap_to: GraspModeSampler | None = None,
    only: Sequence[int] | None = None,
) -> list[SegmentGoal]:
    """New goals with the memory's hooks where it knows the segment; the others unchanged.

    Args:
        memory: None (no checkpoint) returns the goals unchanged: the explorer follows the human.
        obs_provider: returns the current observation (e.g. ``robot.observe``); called by a motion
            segment's sampler when the segment starts. None: motion segments are left to the human.
        task: the task name, for the texts (:func:`segment_texts`) unless ``texts`` is given.
        only: restrict to these segment indices.
    """
    goals = list(goals)
    if memory is None:
        return goals
    texts = list(texts) if texts is not None else segment_texts(task, [g.name for g in goals])
    if len(texts) != len(goals):
        raise ValueError(f"{len(texts)} texts for {len(goals)} goals: give one text per goal")
    out = []
    for i, (g, text) in enumerate(zip(goals, texts, strict=True)):
        if only is not None and i not in only:
            out.append(g)
        elif g.kind == GRASPING and memory.knows(text, GRASP):
            out.append(replace(g, grasp_prior=memory.grasp_prior(text, g.target_body, snap_to)))
        elif g.kind != GRASPING and obs_provider is not None and memory.knows(text, MOTION):
            out.append(replace(g, sampler=memory.sampler(text, obs_provider, sigma, fallback=g.actions)))
        else:
            out.append(g)
    return out


def load_text_encoder(name: str) -> TextEncoder:
    """``minilm`` (all-MiniLM-L6-v2, offline) or ``hash`` (no semantics, for smoke runs)."""
    from safemimic.memory.model import HashEncoder, MiniLMEncoder  # noqa: PLC0415

    if name == "minilm":
        return MiniLMEncoder()
    if name == "hash":
        return HashEncoder()
    raise ValueError(f"unknown text encoder {name!r}; choose minilm or hash")


__all__ = [
    "MemoryCheckpointError",
    "PolicyMemory",
    "Prediction",
    "UnknownSegmentError",
    "apply_memory",
    "load_text_encoder",
    "snap_actions",
]
