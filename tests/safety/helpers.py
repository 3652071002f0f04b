"""Helpers of the safety tests: a tiny model config, observations and small synthetic datasets."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from safemimic.safety.dataset import SafetyDatasetWriter
from safemimic.safety.model import SafetyModelConfig
from safemimic.safety.synthetic import synthetic_episode, synthetic_observation
from safemimic.world.observation import Observation

NUM_POINTS = 64  # tiny clouds: the tests check logic, not capacity

TINY: dict[str, object] = dict(
    sa1_centroids=16,
    sa1_radius=0.3,
    sa1_neighbours=8,
    sa1_mlp=(16, 16),
    sa2_centroids=8,
    sa2_radius=0.6,
    sa2_neighbours=8,
    sa2_mlp=(16, 16),
    global_mlp=(32,),
    action_mlp=(16, 16, 16, 16),
    proprio_mlp=(16, 16, 16, 16),
    head_mlp=(32,),
    local_neighbours=8,
    local_mlp=(16,),
)


def tiny_config(**overrides: object) -> SafetyModelConfig:
    return SafetyModelConfig(**{**TINY, **overrides})  # type: ignore[arg-type]


def make_observation(seed: int = 0, num_points: int = NUM_POINTS, valid: int | None = None) -> Observation:
    """An Observation of a synthetic wall scene."""
    return synthetic_observation(seed, num_points, valid)


def write_synthetic(
    path: Path,
    seeds: range | list[int],
    pairs: int = 8,
    num_points: int = NUM_POINTS,
    family: str | None = None,
) -> Path:
    """Synthetic episodes (their own scene family unless ``family`` relabels them)."""
    with SafetyDatasetWriter(path, num_points=num_points) as w:
        for s in seeds:
            ep = synthetic_episode(s, pairs, num_points)
            w.write_episode(ep if family is None else dataclasses.replace(ep, scene_family=family))
    return path
