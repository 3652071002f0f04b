"""The augmentation moves the cloud and the targets consistently (exact maths)."""

import numpy as np

from safemimic.memory.augment import (
    AugmentConfig,
    Transform,
    augment,
    matrix_to_quat,
    quat_to_matrix,
    transform_actions,
    transform_points,
    transform_pose,
)
from safemimic.world.robot.mujoco_robot import se2_exp


def rotvec_matrix(r: np.ndarray) -> np.ndarray:
    """Rodrigues' formula."""
    th = float(np.linalg.norm(r))
    k = np.asarray(r, dtype=np.float64) / max(th, 1e-12)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(th) * kx + (1 - np.cos(th)) * kx @ kx


def _record(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    cloud = rng.normal(size=(50, 3)).astype(np.float32)
    q = rng.normal(size=4)
    grasp = np.r_[rng.normal(size=3), q / np.linalg.norm(q)]
    actions = rng.normal(scale=0.05, size=(6, 10))
    actions[:, 9] = [0, 0, -1, 0, 1, 0]
    return cloud, grasp, actions


def test_augment_then_unaugment_is_identity() -> None:
    rng = np.random.default_rng(0)
    cloud, grasp, actions = _record(rng)
    for _ in range(5):
        g = AugmentConfig(max_yaw=np.pi).sample(rng)
        c2, g2, a2 = augment(g, cloud, grasp, actions)
        c3, g3, a3 = augment(g.inverse(), c2, g2, a2)
        np.testing.assert_allclose(c3, cloud, atol=1e-5)
        assert g3 is not None
        np.testing.assert_allclose(g3[:3], grasp[:3], atol=1e-9)
        np.testing.assert_allclose(quat_to_matrix(g3[3:]), quat_to_matrix(grasp[3:]), atol=1e-9)
        np.testing.assert_allclose(a3, actions, atol=1e-12)
        np.testing.assert_array_equal(a2[:, 9], actions[:, 9])  # gripper untouched


def test_composition_and_quaternions() -> None:
    rng = np.random.default_rng(1)
    a, b = Transform(0.3, rng.normal(size=3)), Transform(-1.1, rng.normal(size=3))
    p = rng.normal(size=(10, 3))
    np.testing.assert_allclose(transform_points(a.compose(b), p), transform_points(a, transform_points(b, p)))
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        q2 = matrix_to_quat(quat_to_matrix(q))
        assert min(np.linalg.norm(q2 - q), np.linalg.norm(q2 + q)) < 1e-9


def test_grasp_keeps_its_relation_to_the_cloud() -> None:
    """The grasp seen from the object's points is the same before and after the transform."""
    rng = np.random.default_rng(2)
    cloud, grasp, _ = _record(rng)
    g = Transform(0.7, np.array([0.1, -0.05, 0.02]))
    c2 = transform_points(g, cloud.astype(np.float64))
    g2 = transform_pose(g, grasp)
    r, r2 = quat_to_matrix(grasp[3:]), quat_to_matrix(g2[3:])
    # object points in the grasp's tool frame are unchanged
    np.testing.assert_allclose((cloud - grasp[:3]) @ r, (c2 - g2[:3]) @ r2, atol=1e-6)


def test_post_grasp_deltas_integrate_to_the_moved_path() -> None:
    rng = np.random.default_rng(3)
    _, grasp, actions = _record(rng)
    g = Transform(-0.4, np.array([0.05, 0.1, 0.0]))
    path = grasp[:3] + np.cumsum(actions[:, 0:3], axis=0)  # tool positions after each action
    moved = transform_pose(g, grasp)[:3] + np.cumsum(transform_actions(g, actions)[:, 0:3], axis=0)
    np.testing.assert_allclose(moved, transform_points(g, path), atol=1e-12)
    # rotation vectors: the left-applied rotation maps the moved tool orientation like the original
    r0 = quat_to_matrix(grasp[3:])
    a2 = transform_actions(g, actions)
    np.testing.assert_allclose(
        g.rotation @ rotvec_matrix(actions[0, 3:6]) @ r0,
        rotvec_matrix(a2[0, 3:6]) @ (g.rotation @ r0),
        atol=1e-12,
    )


def test_base_twist_displacement_rotates_with_the_frame() -> None:
    rng = np.random.default_rng(4)
    g = Transform(0.9, np.zeros(3))
    for _ in range(5):
        a = np.zeros((1, 10))
        a[0, 6:9] = rng.normal(size=3) * [0.3, 0.3, 0.5]
        a2 = transform_actions(g, a)
        assert a2[0, 8] == a[0, 8]
        np.testing.assert_allclose(
            se2_exp(a2[0, 6:9])[:2], g.rotation[:2, :2] @ se2_exp(a[0, 6:9])[:2], atol=1e-12
        )
