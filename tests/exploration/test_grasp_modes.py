"""Grasp candidates from object clouds: local (GPD-style) grasps, their geometry, and the grasp twin."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from safemimic.exploration.explorer import Explorer, SegmentGoal, flipped
from safemimic.exploration.grasp_modes import (
    GraspCandidate,
    GraspModeSampler,
    GraspSamplerConfig,
    quat_from_axes,
)
from safemimic.exploration.success import PredicateSuccess
from safemimic.world.action import Action
from safemimic.world.observation import Observation

TARGET, TABLE = 5, 1


def _box_surface(
    centre: tuple[float, float, float], half: tuple[float, float, float], step: float
) -> np.ndarray:
    """(P, 3) points on the five visible faces of a box (no bottom)."""
    c, h = np.asarray(centre), np.asarray(half)
    out = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            if axis == 2 and sign < 0:
                continue
            others = [a for a in range(3) if a != axis]
            u = np.arange(-h[others[0]], h[others[0]] + 1e-9, step)
            v = np.arange(-h[others[1]], h[others[1]] + 1e-9, step)
            uu, vv = np.meshgrid(u, v)
            p = np.zeros((uu.size, 3))
            p[:, others[0]], p[:, others[1]] = uu.ravel(), vv.ravel()
            p[:, axis] = sign * h[axis]
            out.append(p + c)
    return np.concatenate(out)


def _pot(centre: tuple[float, float], radius: float, z0: float, height: float) -> np.ndarray:
    """(P, 3) an open pot: the wall (inner and outer faces 5 mm apart) and the bottom."""
    ang = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    zs = np.arange(z0, z0 + height + 1e-9, 0.01)
    wall = [
        np.stack([centre[0] + r * np.cos(a), centre[1] + r * np.sin(a), z], axis=-1)
        for r in (radius, radius - 0.005)
        for a, z in [np.meshgrid(ang, zs)]
    ]
    rr, aa = np.meshgrid(np.arange(0.0, radius, 0.01), ang)
    bottom = np.stack([centre[0] + rr * np.cos(aa), centre[1] + rr * np.sin(aa), np.full_like(rr, z0)], -1)
    return np.concatenate([w.reshape(-1, 3) for w in wall] + [bottom.reshape(-1, 3)])


def _table(z: float) -> np.ndarray:
    xs, ys = np.meshgrid(np.arange(0.3, 1.0, 0.02), np.arange(-0.5, 0.5, 0.02))
    return np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, z)], axis=-1)


def _obs(obj: np.ndarray, scene: np.ndarray) -> Observation:
    pts = np.concatenate([obj, scene]).astype(np.float32)
    seg = np.r_[np.full(len(obj), TARGET), np.full(len(scene), TABLE)].astype(np.int32)
    return Observation(
        points=pts,
        points_valid=len(pts),
        ee_pose=np.r_[0.5, 0.0, 0.9, 1.0, 0.0, 0.0, 0.0],
        gripper_opening=0.09,
        wrench=np.zeros(6),
        ft_bin=0,
        joint_positions=np.zeros(8),
        base_pose=np.zeros(3),
        time=0.0,
        segmentation=seg,
        raw_points=pts,
        raw_segmentation=seg,
    )


def _width_and_inside(g: GraspCandidate, obj: np.ndarray) -> tuple[float, int]:
    """Extent of the object between the pads (along the closing axis) and how many points are there."""
    rel = (obj - g.pose[:3]) @ g.rotation
    between = (np.abs(rel[:, 0]) < 0.02) & (np.abs(rel[:, 1]) < 0.05) & (np.abs(rel[:, 2]) < 0.025)
    w = float(np.ptp(rel[between, 1])) if between.any() else 0.0
    return w, int(between.sum())


def test_small_box_grasps_are_centred_and_fit_the_opening() -> None:
    box = _box_surface((0.6, 0.0, 0.65), (0.025, 0.025, 0.05), 0.005)
    cands = GraspModeSampler().candidates(_obs(box, _table(0.6)), TARGET)
    assert len(cands) > 10
    for g in cands:
        w, n = _width_and_inside(g, box)
        assert n >= 3 and w <= 0.08 + 1e-6
        assert np.all(np.abs(g.pose[:2] - [0.6, 0.0]) < 0.035)  # the pads close on the box itself
        assert g.pose[2] > 0.6 + 0.015  # nothing below the table top (the pads are 3 cm wide)


def test_pot_wider_than_the_opening_has_rim_grasps() -> None:
    """A 16 cm pot does not fit the 8 cm opening; its wall does (local grasps, not whole-object ones)."""
    pot = _pot((0.65, 0.0), 0.08, 0.65, 0.1)
    cands = GraspModeSampler().candidates(_obs(pot, _table(0.65)), TARGET)
    top_down = [g for g in cands if g.approach[2] < -0.9]
    assert top_down, "expected top-down grasps on the rim"
    radial = []
    for g in top_down:
        r = np.linalg.norm(g.pose[:2] - [0.65, 0.0])
        assert abs(r - 0.08) < 0.02  # on the wall
        w, n = _width_and_inside(g, pot)
        assert n >= 3 and w <= 0.08 + 1e-6
        radial.append(abs(g.closing @ np.r_[(g.pose[:2] - [0.65, 0.0]) / r, 0.0]))
    assert max(radial) > 0.95  # some close straight across the wall


def test_box_wider_than_the_opening_everywhere_has_no_grasp() -> None:
    big = _box_surface((0.65, 0.0, 0.71), (0.1, 0.1, 0.1), 0.01)
    assert GraspModeSampler().candidates(_obs(big, _table(0.61)), TARGET) == []


def test_modes_put_the_human_like_grasp_first() -> None:
    box = _box_surface((0.6, 0.0, 0.65), (0.025, 0.025, 0.05), 0.005)
    human = np.array([0.0, 0.0, -1.0])
    modes = GraspModeSampler().modes(_obs(box, _table(0.6)), TARGET, human, k=3)
    assert len(modes) == 3
    assert modes[0].approach @ human > 0.95


def test_modes_come_from_the_kept_candidates_unless_none_is_kept() -> None:
    """With a reachability filter that keeps only horizontal approaches every mode is horizontal, and
    the human's top-down grasp is represented by the closest kept one; one that keeps none is ignored."""
    box = _box_surface((0.6, 0.0, 0.65), (0.025, 0.025, 0.05), 0.005)
    obs, human = _obs(box, _table(0.6)), np.array([0.0, 0.0, -1.0])
    modes = GraspModeSampler().modes(obs, TARGET, human, k=3, keep=lambda g: abs(g.approach[2]) < 0.5)
    assert len(modes) == 3 and all(abs(g.approach[2]) < 0.5 for g in modes)
    unfiltered = GraspModeSampler().modes(obs, TARGET, human, k=3)
    assert [
        g.pose.tolist() for g in GraspModeSampler().modes(obs, TARGET, human, k=3, keep=lambda g: False)
    ] == [g.pose.tolist() for g in unfiltered]


def _tool(approach: np.ndarray, score: float) -> GraspCandidate:
    """A candidate at a fixed point with the tool's z along ``approach`` (3,), closing axis horizontal."""
    z = approach / np.linalg.norm(approach)
    y = np.cross([0.0, 0.0, 1.0], z) if abs(z[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    y /= np.linalg.norm(y)
    return GraspCandidate(np.r_[0.6, 0.0, 0.65, quat_from_axes(np.cross(y, z), y, z)], score)


def test_a_mode_is_represented_from_its_core_not_its_border() -> None:
    """Three tight clusters of approaches (top-down, frontal, from the left) and one high-scoring
    candidate between the frontal and the left ones: the frontal mode is represented by a frontal
    candidate (its core), not by that border candidate, which would put two modes side by side; with
    ``mode_core`` 1 (the default) the whole cluster is searched."""
    rng = np.random.default_rng(0)

    def cluster(a: list[float], n: int, score: float) -> list[GraspCandidate]:
        return [_tool(np.asarray(a) + rng.normal(0.0, 0.03, 3), score + 0.01 * i) for i in range(n)]

    cands = (
        cluster([0.0, 0.0, -1.0], 8, 1.0)
        + cluster([1.0, 0.0, -0.2], 8, 0.8)
        + cluster([0.1, 1.0, -0.2], 8, 1.2)
        + [_tool(np.array([0.75, 0.66, -0.15]), 2.0)]  # between the frontal and the left clusters
    )

    class Fixed(GraspModeSampler):
        def candidates(self, obs: Observation, body: int, geom: int = -1) -> list[GraspCandidate]:
            return cands

    obs = _obs(_box_surface((0.6, 0.0, 0.65), (0.025, 0.025, 0.05), 0.01), _table(0.6))
    cored = Fixed(GraspSamplerConfig(mode_core=0.5)).modes(obs, TARGET, None, k=3)
    front = [g for g in cored if g.approach[0] > 0.9]
    assert len(cored) == 3 and len(front) == 1
    assert (
        min(
            float(np.arccos(np.clip(a.approach @ b.approach, -1, 1)))
            for a, b in [(cored[0], cored[1]), (cored[0], cored[2]), (cored[1], cored[2])]
        )
        > 0.8
    )
    whole = Fixed().modes(obs, TARGET, None, k=3)
    assert any(abs(g.score - 2.0) < 1e-9 for g in whole)  # the border candidate wins its whole cluster
    assert not any(abs(g.score - 2.0) < 1e-9 for g in cored)
    with pytest.raises(ValueError, match="mode_core"):
        GraspSamplerConfig(mode_core=0.0)


def test_flipped_grasp_is_the_same_parallel_jaw_grasp() -> None:
    g = GraspCandidate(np.r_[0.6, 0.1, 0.7, 0.5, 0.5, -0.5, 0.5], 1.0)
    f = GraspCandidate(flipped(g.pose), 1.0)
    np.testing.assert_allclose(f.pose[:3], g.pose[:3])
    np.testing.assert_allclose(f.approach, g.approach, atol=1e-12)
    np.testing.assert_allclose(f.closing, -g.closing, atol=1e-12)
    np.testing.assert_allclose(GraspCandidate(flipped(f.pose), 1.0).rotation, g.rotation, atol=1e-12)


def test_head_pans_to_find_a_target_out_of_view() -> None:
    """The robot 0.65 m from the package, turned 0.55 rad left: the default view misses it; the grasp
    view pans the head and merges, then looks ahead again."""
    from safemimic.tasks import make_task

    task = make_task("boxing")
    robot = task.make_robot(0)
    for a in (Action.base(0.5, 0.0, 0.0), Action.base(0.45, 0.0, 0.0), Action.base(0.0, 0.0, 0.55)):
        robot.act(a)
    body = int(robot.model.body("package").id)
    seg = SegmentGoal("grasp", "grasping", target_body=body)
    ex = Explorer(robot, None, PredicateSuccess({}))
    before = ex._target_points(robot.observe(dense=True), seg)
    merged = ex._grasp_view(seg)
    assert before < ex.config.min_target_points
    assert ex._target_points(merged, seg) >= ex.config.min_target_points
    assert any(e["type"] == "look" for e in ex.trace.events)
    pan = robot.data.qpos[robot.model.joint("head_1_joint").qposadr[0]]
    assert abs(pan) < 0.05


def test_pads_never_land_on_the_object() -> None:
    """Every object point within the fingers' reach of a grasp lies between the open pads (a window
    around the seed that cuts the box off at one side used to put a pad on its top edge)."""
    box = _box_surface((0.6, 0.0, 0.65), (0.025, 0.025, 0.05), 0.004)
    cands = GraspModeSampler().candidates(_obs(box, _table(0.6)), TARGET)
    assert cands
    for g in cands:
        rel = (box - g.pose[:3]) @ g.rotation
        slab = (np.abs(rel[:, 0]) < 0.02) & (np.abs(rel[:, 2]) < 0.025) & (np.abs(rel[:, 1]) < 0.06)
        assert np.abs(rel[slab, 1]).max() < 0.045  # the pads' inner faces open to +-0.045 m


def test_a_palm_under_a_seen_surface_hits_it_once_thickened() -> None:
    """A table top seen from above, 2 cm above the palm: the seen points miss the palm, the 4 cm of
    solid assumed behind them (along the view rays, downwards) do not."""
    from safemimic.exploration.grasp_modes import GraspSamplerConfig, hand_hits, thicken

    c = GraspSamplerConfig()
    pose = np.r_[0.5, 0.0, 0.8, 1.0, 0.0, 0.0, 0.0]  # tool z along base z: the palm is 12.5-19 cm below
    palm_top = 0.8 - 0.125
    xs, ys = np.meshgrid(np.arange(0.47, 0.53, 0.01), np.arange(-0.03, 0.031, 0.01))  # clear of the fingers
    top = np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, palm_top + 0.02)], axis=-1)
    assert not hand_hits(top, pose, c, 0.0)
    assert hand_hits(thicken(top, np.array([0.5, 0.0, 1.5]), 0.04, 0.01), pose, c, 0.0)


def test_thicken_adds_points_behind_along_the_view_ray() -> None:
    from safemimic.exploration.grasp_modes import thicken, voxel_thin

    pts = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]])
    out = thicken(pts, np.zeros(3), 0.04, 0.01)
    assert out.shape == (10, 3)
    np.testing.assert_allclose(out[-2:], [[1.04, 0.0, 0.0], [0.0, 2.04, 0.0]])
    dense = np.array([[0.001, 0.001, 0.001], [0.002, 0.003, 0.004], [0.5, 0.5, 0.5]])
    assert voxel_thin(dense, 0.01).shape == (2, 3)


def test_hand_hits_fingers_palm_and_wrist_not_the_space_between_the_pads() -> None:
    from safemimic.exploration.grasp_modes import GraspSamplerConfig, hand_hits

    c = GraspSamplerConfig()
    pose = np.r_[0.5, 0.1, 0.8, 1.0, 0.0, 0.0, 0.0]  # tool frame = base frame, shifted
    at = lambda x, y, z: np.array([[0.5 + x, 0.1 + y, 0.8 + z]])  # noqa: E731
    assert not hand_hits(at(0.0, 0.0, 0.0), pose, c, 0.0)  # between the pads: where the object goes
    assert hand_hits(at(0.0, 0.05, 0.0), pose, c, 0.0)  # a finger pad
    assert hand_hits(at(0.0, 0.0, -0.15), pose, c, 0.0)  # the palm
    assert hand_hits(at(0.0, 0.0, -0.22), pose, c, 0.0)  # the wrist
    assert not hand_hits(at(0.0, 0.0, 0.1), pose, c, 0.0)  # ahead of the fingertips
    assert not hand_hits(at(0.07, 0.0, -0.15), pose, c, 0.0)
    assert hand_hits(at(0.045, 0.0, -0.15), pose, c, 0.015)  # within the clearance of the palm


def _front_bar(step: float = 0.007) -> np.ndarray:
    """(P, 3) the seen front half of a 2.4 cm bar along y at (0.7, 0, 0.8), one point per ``step`` m like
    the dense depth grid at 0.8 m: a cross-section of four points, too few for its normals."""
    zs = np.arange(-0.012 + step / 2, 0.012, step)  # rays from the front: evenly spaced in height
    ys = np.arange(-0.12, 0.12 + 1e-9, step)
    zz, yy = np.meshgrid(zs, ys)
    x = 0.7 - np.sqrt(0.012**2 - zz**2)
    return np.stack([x, yy, 0.8 + zz], axis=-1).reshape(-1, 3)


def test_a_thin_handle_bar_has_grasps_across_it_only_as_a_part() -> None:
    bar = _front_bar()
    obs = _obs(bar, _table(0.55))
    geoms = np.where(obs.raw_segmentation == TARGET, 7, 0).astype(np.int32)
    obs = dataclasses.replace(obs, raw_geoms=geoms)

    def across(cands: list[GraspCandidate]) -> list[GraspCandidate]:  # approach +x, fingers above/below
        return [g for g in cands if g.approach[0] > 0.9 and abs(g.closing[2]) > 0.9]

    as_part = GraspModeSampler().candidates(obs, TARGET, target_geom=7)
    assert across(as_part)
    for g in across(as_part):
        assert abs(g.pose[2] - 0.8) < 0.01 and abs(g.pose[0] - 0.7) < 0.015  # centred on the bar
    # The antipodal test alone (a whole object, or the rule off) finds none across the bar.
    assert not across(GraspModeSampler().candidates(obs, TARGET))
    off = GraspModeSampler(GraspSamplerConfig(enclosed_depth=0.0))
    assert not across(off.candidates(obs, TARGET, target_geom=7))
