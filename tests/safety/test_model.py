"""Safety Q-function model: shapes, encode-once == re-encode, determinism, geometry."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from safemimic.safety.model import (
    SafetyEnsemble,
    SafetyModelConfig,
    SafetyQFunction,
    ball_query,
    farthest_point_sample,
    fill_padding,
    group_points,
)
from safemimic.world.action import ACTION_DIM
from safemimic.world.failure_mode import NUM_FAILURE_MODES
from tests.safety.helpers import NUM_POINTS, make_observation, tiny_config


def _ensemble(config: SafetyModelConfig, seed: int = 0) -> SafetyEnsemble:
    torch.manual_seed(seed)
    return SafetyEnsemble(config).eval()


def _actions(m: int, seed: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-0.15, 0.15, size=(m, ACTION_DIM)).astype(np.float32)


def test_shapes_and_ranges(tiny: SafetyModelConfig) -> None:
    ens = _ensemble(tiny)
    obs = make_observation()
    r = ens.risks(obs, _actions(5))
    assert r.shape == (5, NUM_FAILURE_MODES) and r.dtype == np.float32
    assert np.all((r >= 0) & (r <= 1))
    q = ens.q_safe(obs, _actions(5))
    assert q.shape == (5,)
    np.testing.assert_allclose(q, r.max(axis=1))
    assert ens.risks(obs, np.zeros((0, ACTION_DIM))).shape == (0, NUM_FAILURE_MODES)
    assert ens.q_safe(obs, np.zeros((0, ACTION_DIM))).shape == (0,)

    b = 3
    pts = np.stack([make_observation(s).points for s in range(b)])
    prop = np.stack([make_observation(s).proprio() for s in range(b)])
    rb = ens.risks_batch(pts, prop, _actions(b))
    assert rb.shape == (b, NUM_FAILURE_MODES)

    g = group_points(pts, tiny)
    assert g.sa1_offsets.shape == (b, 16, 8, 3)
    assert g.sa2_index.shape == (b, 8, 8) and g.sa2_xyz.shape == (b, 8, 3)
    logits = ens.logits(g, torch.from_numpy(prop), torch.from_numpy(_actions(b)))
    assert logits.shape == (b, NUM_FAILURE_MODES, 2)


def test_encode_once_equals_reencode(tiny: SafetyModelConfig) -> None:
    ens = _ensemble(tiny)
    obs = make_observation(3)
    acts = _actions(12)
    np.testing.assert_allclose(ens.risks(obs, acts), ens.risks_reencode(obs, acts), rtol=0, atol=1e-6)


def test_batched_heads_equal_each_network_alone(tiny: SafetyModelConfig) -> None:
    """The stacked pass over K networks gives what each SafetyQFunction computes on its own."""
    ens = _ensemble(tiny)
    obs = make_observation(4)
    acts = torch.from_numpy(_actions(6))
    g = group_points(obs.points[None], tiny)
    prop = torch.from_numpy(obs.proprio()[None])
    idx = torch.zeros(6, dtype=torch.long)
    with torch.inference_mode():
        together = ens.logits(g, prop, acts, idx)  # (M, K, 2)
        for k, head in enumerate(ens.heads):
            assert isinstance(head, SafetyQFunction)
            torch.testing.assert_close(head(g, prop, acts, idx), together[:, k], rtol=0, atol=1e-6)


def test_one_action_per_state_matches_per_observation(tiny: SafetyModelConfig) -> None:
    ens = _ensemble(tiny)
    obs = [make_observation(s) for s in range(3)]
    acts = _actions(3)
    rb = ens.risks_batch(np.stack([o.points for o in obs]), np.stack([o.proprio() for o in obs]), acts)
    for i, o in enumerate(obs):
        np.testing.assert_allclose(rb[i], ens.risks(o, acts[i : i + 1])[0], atol=1e-6)


def test_determinism_with_seed(tiny: SafetyModelConfig) -> None:
    obs, acts = make_observation(), _actions(4)
    a, b, c = _ensemble(tiny, 7), _ensemble(tiny, 7), _ensemble(tiny, 8)
    np.testing.assert_array_equal(a.risks(obs, acts), b.risks(obs, acts))
    assert not np.allclose(a.risks(obs, acts), c.risks(obs, acts))
    np.testing.assert_array_equal(a.risks(obs, acts), a.risks(obs, acts))  # no hidden state


def test_heads_are_independent_networks(tiny: SafetyModelConfig) -> None:
    """A loss on head 0 only produces gradients in head 0 (the joint training relies on it)."""
    ens = _ensemble(tiny).train()
    obs = make_observation()
    g = group_points(obs.points[None], tiny)
    logits = ens.logits(g, torch.from_numpy(obs.proprio()[None]), torch.from_numpy(_actions(1)))
    logits[:, 0].sum().backward()
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in ens.heads[0].parameters())
    for head in list(ens.heads)[1:]:
        assert all(p.grad is None or p.grad.abs().sum() == 0 for p in head.parameters())


def test_padding_is_ignored(tiny: SafetyModelConfig) -> None:
    ens = _ensemble(tiny)
    obs = make_observation(valid=40)
    acts = _actions(3)
    other = obs.points.copy()
    other[40:] = 123.0  # garbage beyond points_valid
    obs2 = dataclasses.replace(obs, points=other)
    np.testing.assert_allclose(ens.risks(obs, acts), ens.risks(obs2, acts), atol=1e-6)
    empty = dataclasses.replace(obs, points_valid=0)
    assert np.all(np.isfinite(ens.risks(empty, acts)))
    filled = fill_padding(other[None], np.array([40]))[0]
    np.testing.assert_array_equal(filled[40:], other[: NUM_POINTS - 40])  # cyclic copies of the valid points


def test_bad_inputs_are_explained(tiny: SafetyModelConfig) -> None:
    ens = _ensemble(tiny)
    obs = make_observation()
    with pytest.raises(ValueError, match=r"actions must have shape \(m, 10\)"):
        ens.risks(obs, np.zeros((3, 7)))
    with pytest.raises(ValueError, match="NaN"):
        ens.risks(obs, np.full((1, ACTION_DIM), np.nan))
    with pytest.raises(ValueError, match="at least 16 points"):
        group_points(np.zeros((1, 10, 3)), tiny)
    bad = obs.points.copy()
    bad[0, 0] = np.inf
    with pytest.raises(ValueError, match="NaN or inf"):
        ens.risks(dataclasses.replace(obs, points=bad), _actions(1))
    with pytest.raises(ValueError, match="sa2_centroids"):
        tiny_config(sa2_centroids=32)
    with pytest.raises(ValueError, match="head_mlp"):
        tiny_config(head_mlp=())


def test_farthest_point_sample() -> None:
    pts = np.array([[0, 0, 0], [0.1, 0, 0], [5, 0, 0], [2.5, 0, 0], [0, 3, 0]], dtype=np.float32)
    idx = farthest_point_sample(pts, 3)
    assert idx.tolist() == [0, 2, 4]  # start at 0, then the farthest, then the farthest from both
    rng = np.random.default_rng(0)
    cloud = rng.normal(size=(NUM_POINTS, 3)).astype(np.float32)
    np.testing.assert_array_equal(farthest_point_sample(cloud, 16), farthest_point_sample(cloud, 16))
    assert len(set(farthest_point_sample(cloud, 16).tolist())) == 16


def test_ball_query_nearest_within_radius() -> None:
    pts = torch.tensor([[[0.0, 0, 0], [0.05, 0, 0], [0.3, 0, 0], [1.0, 0, 0]]])  # (1, 4, 3)
    centroids = pts[:, :1]  # the first point
    idx = ball_query(pts, centroids, radius=0.1, k=3)
    assert idx.tolist() == [[[0, 1, 0]]]  # two points in range, the third slot repeats the nearest
    idx = ball_query(pts, centroids, radius=0.5, k=3)
    assert idx.tolist() == [[[0, 1, 2]]]


def test_max_pool_gradient_matches_amax() -> None:
    from safemimic.safety.model import _max_pool

    x = torch.randn(2, 3, 5, 4, dtype=torch.float64, requires_grad=True)  # continuous: no ties
    g = torch.randn(2, 3, 4, dtype=torch.float64)
    (_max_pool(x, dim=2) * g).sum().backward()
    assert x.grad is not None
    ours = x.grad.clone()
    x.grad = None
    (x.amax(dim=2) * g).sum().backward()
    torch.testing.assert_close(ours, x.grad)
    with torch.no_grad():
        torch.testing.assert_close(_max_pool(x, dim=2), x.amax(dim=2))
