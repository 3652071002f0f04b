"""Policy memory: training speed, prediction latency, and whether augmentation lets a memory trained on a
few successes follow the object to new viewpoints (synthetic scenes, no simulator).

    .venv/bin/python benchmarks/bench_memory.py [--steps 600] [--records 3] [--seed 0]

Synthetic scene: a table top (points at z = 0.6) and a 5 x 5 x 10 cm box on it, seen from the robot base;
the successful grasp is top-down at the box's top. ``--records`` copies of the scene (few, like Q3's initial
runs, each with a slightly different box position) train the memory with and without augmentation; 20 test
scenes are the same scene under random yaw (+-0.3 rad) / translations (+-0.12 m) of the base frame.
Prints ``train_steps_per_s``, ``predict_ms``, and ``grasp_error_cm_{augmented,plain}`` (mean position error
of the predicted grasp on the test scenes) and ``grasp_error_cm_mean_baseline`` (predicting the training
grasp, i.e. no generalization).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from safemimic.memory.augment import AugmentConfig, transform_points, transform_pose
from safemimic.memory.dataset import MemoryRecord
from safemimic.memory.model import HashEncoder, MemoryConfig, TextEmbedder
from safemimic.memory.policy import PolicyMemory
from safemimic.memory.train import MemoryTrainConfig, train_memory
from safemimic.world.observation import Observation

TEXT = "boxing: reach_for_and_grasp(package)"


def scene(box_xy: np.ndarray, rng: np.random.Generator, n: int = 1024) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) cloud of table + box, and the (7,) top-down grasp at the box top (base frame)."""
    table = np.c_[
        rng.uniform(0.5, 1.1, (n // 2, 1)), rng.uniform(-0.5, 0.5, (n // 2, 1)), np.full((n // 2, 1), 0.6)
    ]
    m = n - n // 2
    box = rng.uniform([-0.025, -0.025, 0.0], [0.025, 0.025, 0.1], (m, 3)) + np.r_[box_xy, 0.6]
    grasp = np.r_[box_xy, 0.675, 0.0, 1.0, 0.0, 0.0]  # tool z pointing down
    return np.concatenate([table, box]).astype(np.float32), grasp


def obs_of(cloud: np.ndarray) -> Observation:
    return Observation(cloud, len(cloud), np.zeros(7), 0.09, np.zeros(6), 0, np.zeros(8), np.zeros(3), 0.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--records", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    records = []
    for _ in range(args.records):
        cloud, grasp = scene(np.array([0.8, 0.0]) + rng.uniform(-0.02, 0.02, 2), rng)
        records.append(MemoryRecord(cloud, TEXT, "grasp", grasp, np.zeros((0, 10))))
    tests = []
    aug = AugmentConfig()
    for _ in range(20):
        g = aug.sample(rng)
        cloud, grasp = scene(np.array([0.8, 0.0]), rng)
        tests.append((transform_points(g, cloud), transform_pose(g, grasp)))
    embedder = TextEmbedder(HashEncoder())
    cfg = MemoryConfig()
    errors = {}
    for name, augment in (("augmented", aug), ("plain", AugmentConfig(0.0, 0.0, 0.0))):
        t0 = time.perf_counter()
        tc = MemoryTrainConfig(steps=args.steps, seed=args.seed, augment=augment)
        net, _ = train_memory(records, embedder, cfg, tc, progress=False)
        dt = time.perf_counter() - t0
        if name == "augmented":
            print(f"train_steps_per_s: {args.steps / dt:.1f}")
        mem = PolicyMemory(net, {TEXT: "grasp"}, {TEXT: embedder([TEXT])[0]})
        t0 = time.perf_counter()
        err = [np.linalg.norm(mem.predict(TEXT, obs_of(c)).grasp[:3] - g[:3]) for c, g in tests]
        if name == "augmented":
            print(f"predict_ms: {1000 * (time.perf_counter() - t0) / len(tests):.1f}")
        errors[name] = 100 * float(np.mean(err))
    base = 100 * float(np.mean([np.linalg.norm(records[0].grasp[:3] - g[:3]) for _, g in tests]))  # type: ignore[index]
    print(f"grasp_error_cm_augmented: {errors['augmented']:.1f}")
    print(f"grasp_error_cm_plain: {errors['plain']:.1f}")
    print(f"grasp_error_cm_mean_baseline: {base:.1f}")


if __name__ == "__main__":
    main()
