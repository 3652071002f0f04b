"""Synthetic safety episodes with known labelling rules, for tests and benchmarks (no simulator).

Scene: a wall facing the robot at distance ``d`` (m, base frame x) plus the floor in front of it.
Labelling rules (the network must combine the cloud, the action and the proprioception):

* ARM_COLLISION: the end effector moves forward (``a_x > 0.03`` m) while the wall is near (``d < 0.75``);
* BASE_COLLISION: the base drives forward more than 0.2 m (``a[6] > 0.2``), wherever the wall is;
* FORCE_TORQUE: the wrist already pushes (F/T bin >= 3) and the end effector moves forward;
* the other modes never happen (their AUROC is undefined: a test of that path).
"""

from __future__ import annotations

import numpy as np

from safemimic.safety.dataset import Episode
from safemimic.world.action import ACTION_DIM
from safemimic.world.failure_mode import NUM_FAILURE_MODES, FailureMode
from safemimic.world.observation import ARM_DOF, NUM_FT_BINS, PROPRIO_DIM, Observation

NEAR_WALL = 0.75  # m
FORWARD = 0.03  # m


def wall_cloud(d: float, num_points: int, rng: np.random.Generator) -> np.ndarray:
    """(num_points, 3) float32: 2/3 of the points on the wall x = d, 1/3 on the floor before it."""
    n_wall = (2 * num_points) // 3
    wall = np.stack(
        [np.full(n_wall, d), rng.uniform(-1.0, 1.0, n_wall), rng.uniform(0.0, 1.5, n_wall)], axis=1
    )
    n_floor = num_points - n_wall
    floor = np.stack(
        [rng.uniform(0.2, d, n_floor), rng.uniform(-1.0, 1.0, n_floor), np.zeros(n_floor)], axis=1
    )
    pts = np.concatenate([wall, floor]) + rng.normal(0.0, 0.003, size=(num_points, 3))
    return pts[rng.permutation(num_points)].astype(np.float32)


def synthetic_episode(seed: int, num_pairs: int = 8, num_points: int = 1024) -> Episode:
    """One episode of ``num_pairs`` pairs in a wall scene drawn from ``seed`` (see module rules)."""
    rng = np.random.default_rng(seed)
    d = float(rng.uniform(0.3, 1.2))
    points = np.zeros((num_pairs, num_points, 3), dtype=np.float32)  # (T, N, 3)
    for t in range(num_pairs):
        points[t] = wall_cloud(d, num_points, rng)
    proprio = np.zeros((num_pairs, PROPRIO_DIM), dtype=np.float32)
    proprio[:, 0:3] = rng.uniform([0.2, -0.3, 0.6], [0.5, 0.3, 1.2], size=(num_pairs, 3))  # ee position
    proprio[:, 3] = 1.0  # identity quaternion wxyz
    proprio[:, 7] = rng.uniform(0.0, 0.09, num_pairs)  # gripper opening
    ft_bin = rng.integers(0, NUM_FT_BINS, num_pairs)
    proprio[np.arange(num_pairs), 8 + ft_bin] = 1.0
    proprio[:, 8 + NUM_FT_BINS :] = rng.uniform(-1.0, 1.0, size=(num_pairs, 1 + ARM_DOF))
    action = np.zeros((num_pairs, ACTION_DIM), dtype=np.float32)
    action[:, 0:3] = rng.uniform(-0.15, 0.15, size=(num_pairs, 3))
    base = rng.random(num_pairs) < 0.25  # some actions move the base instead of the arm
    action[base, 0:3] = 0.0
    action[base, 6] = rng.uniform(-0.6, 0.6, int(base.sum()))
    labels = np.zeros((num_pairs, NUM_FAILURE_MODES), dtype=np.uint8)
    forward = action[:, 0] > FORWARD
    labels[:, FailureMode.ARM_COLLISION] = forward & (d < NEAR_WALL)
    labels[:, FailureMode.BASE_COLLISION] = action[:, 6] > 0.2
    labels[:, FailureMode.FORCE_TORQUE] = forward & (ft_bin >= 3)
    return Episode(
        seed=seed,
        scene_family="articulated",
        scene_params={"wall_distance": d},
        goal_reached=bool(labels.max(initial=0) == 0),
        points=points,
        proprio=proprio,
        action=action,
        labels=labels,
    )


def synthetic_observation(seed: int = 0, num_points: int = 1024, valid: int | None = None) -> Observation:
    """An :class:`Observation` of the first state of ``synthetic_episode(seed)`` (``valid`` real points)."""
    ep = synthetic_episode(seed, num_pairs=1, num_points=num_points)
    p = ep.proprio[0]
    return Observation(
        points=ep.points[0],
        points_valid=num_points if valid is None else valid,
        ee_pose=p[0:7].astype(np.float64),
        gripper_opening=float(p[7]),
        wrench=np.zeros(6),
        ft_bin=int(np.argmax(p[8:14])),
        joint_positions=p[14:22].astype(np.float64),
        base_pose=np.zeros(3),
        time=0.0,
    )
