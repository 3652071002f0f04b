"""Action-conditioned local geometry of the safety model: rotations, the base arc, the local groups."""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from safemimic.safety.model import (
    EMPTY_CLOUD_POINT,
    SafetyEnsemble,
    SafetyModelConfig,
    base_motion,
    group_points,
    local_groups,
    quat_to_matrix,
    rotvec_to_matrix,
)
from safemimic.world.action import ACTION_DIM
from safemimic.world.observation import PROPRIO_DIM
from tests.safety.helpers import make_observation, tiny_config


def test_rotations_match_scipy() -> None:
    r = Rotation.random(8, random_state=0)
    wxyz = np.roll(r.as_quat(), 1, axis=1)  # scipy is x y z w
    np.testing.assert_allclose(quat_to_matrix(torch.tensor(wxyz)).numpy(), r.as_matrix(), atol=1e-12)
    v = np.random.default_rng(0).normal(size=(8, 3))
    v[0] *= 1e-9  # the small-angle branch
    np.testing.assert_allclose(
        rotvec_to_matrix(torch.tensor(v)).numpy(), Rotation.from_rotvec(v).as_matrix(), atol=1e-12
    )


def test_base_motion_integrates_the_twist() -> None:
    """Closed form against Euler integration of the constant body twist (axiom: exp of the twist)."""
    for twist in ((0.3, -0.1, 0.8), (0.5, 0.0, 1e-8), (0.0, 0.2, -1.2)):
        t, yaw = base_motion(torch.tensor([twist], dtype=torch.float64))
        x = y = th = 0.0
        n = 20000
        for _ in range(n):
            vx, vy, w = (c / n for c in twist)
            x += vx * np.cos(th) - vy * np.sin(th)
            y += vx * np.sin(th) + vy * np.cos(th)
            th += w
        np.testing.assert_allclose(t[0].numpy(), [x, y], atol=1e-4)
        assert abs(float(yaw[0]) - th) < 1e-9


def _proprio(ee_pos: tuple[float, float, float], quat: np.ndarray | None = None) -> torch.Tensor:
    p = torch.zeros(1, PROPRIO_DIM, dtype=torch.float64)
    p[0, :3] = torch.tensor(ee_pos)
    p[0, 3:7] = torch.tensor([1.0, 0, 0, 0] if quat is None else quat)
    return p


def test_hand_group_sees_the_point_at_the_target() -> None:
    cfg = SafetyModelConfig(local_neighbours=4)
    pts = torch.tensor(
        [[[0.7, 0.0, 0.8], [0.6, 0.3, 0.8], [2.0, 2.0, 0.1], [0.5, -0.5, 0.2], [1.0, 0.0, 0.0]]],
        dtype=torch.float64,
    )
    quat = np.roll(Rotation.from_euler("y", 0.7).as_quat(), 1)
    prop = _proprio((0.6, 0.0, 0.8), quat)
    a = torch.zeros(1, ACTION_DIM, dtype=torch.float64)
    a[0, 0] = 0.1  # hand moves 10 cm forward, onto the first point
    a[0, 5] = 0.3
    hand, _ = local_groups(pts, prop, a, torch.zeros(1, dtype=torch.long), cfg)  # (1, 4, 7)
    nearest = hand[0, torch.argmin(hand[0, :, 6])] * cfg.local_ee_scale
    np.testing.assert_allclose(nearest[3:6].numpy(), 0.0, atol=1e-6)  # at the hand's end point
    r0 = Rotation.from_quat(np.roll(quat, -1)).as_matrix()
    np.testing.assert_allclose(nearest[0:3].numpy(), r0.T @ [0.1, 0.0, 0.0], atol=1e-6)  # start frame
    assert float(nearest[6]) < 1e-6


def test_base_group_follows_the_base_motion() -> None:
    """After driving 1 m forward, a point 1 m ahead is on the base's axis; the features carry both frames."""
    cfg = SafetyModelConfig(local_neighbours=2)
    pts = torch.tensor([[[1.0, 0.0, 0.3], [0.0, 1.5, 0.3], [-2.0, 0.0, 0.3]]], dtype=torch.float64)
    a = torch.zeros(1, ACTION_DIM, dtype=torch.float64)
    a[0, 6] = 1.0
    _, base = local_groups(pts, _proprio((0.6, 0.0, 0.8)), a, torch.zeros(1, dtype=torch.long), cfg)
    first = base[0, torch.argmin(base[0, :, 6])] * cfg.local_base_scale
    np.testing.assert_allclose(first.numpy(), [1.0, 0.0, 0.3, 0.0, 0.0, 0.3, 0.0], atol=1e-12)
    # a quarter turn in place keeps every horizontal distance to the axis
    a = torch.zeros(1, ACTION_DIM, dtype=torch.float64)
    a[0, 8] = np.pi / 2
    _, base = local_groups(pts, _proprio((0.6, 0.0, 0.8)), a, torch.zeros(1, dtype=torch.long), cfg)
    d = np.sort(base[0, :, 6].numpy() * cfg.local_base_scale)
    np.testing.assert_allclose(d, [1.0, 1.5], atol=1e-12)
    np.testing.assert_allclose(
        base[0, torch.argmin(base[0, :, 6]), 3:6].numpy() * 0.5, [0.0, -1.0, 0.3], atol=1e-12
    )


def test_empty_cloud_is_far_from_the_robot() -> None:
    cfg = tiny_config()
    obs = make_observation(valid=0)
    g = group_points(obs.points[None], cfg, [0])
    assert torch.all(g.points == torch.tensor(EMPTY_CLOUD_POINT))
    a = torch.zeros(1, ACTION_DIM)
    hand, base = local_groups(
        g.points, torch.as_tensor(obs.proprio()[None]), a, torch.zeros(1, dtype=torch.long), cfg
    )
    assert (
        float(hand[..., 6].min()) * cfg.local_ee_scale > 5.0
        and float(base[..., 6].min()) * cfg.local_base_scale > 5.0
    )


def test_local_geometry_changes_the_head_input_only_when_enabled() -> None:
    on, off = SafetyEnsemble(tiny_config()), SafetyEnsemble(tiny_config(local_geometry=False))
    names_on = {n for n, _ in on.heads[0].named_parameters()}
    names_off = {n for n, _ in off.heads[0].named_parameters()}
    assert {n.split(".")[0] for n in names_on - names_off} == {"local_hand", "local_base"}
    obs = make_observation()
    acts = np.random.default_rng(0).uniform(-0.1, 0.1, (4, ACTION_DIM)).astype(np.float32)
    for ens in (on, off):
        np.testing.assert_allclose(ens.risks(obs, acts), ens.risks_reencode(obs, acts), atol=1e-6)
