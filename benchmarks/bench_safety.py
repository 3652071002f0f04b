"""Benchmark of the safety Q-function ensemble: decision latency, encode-once speed-up, training speed.

    python benchmarks/bench_safety.py [--threads 2] [--decisions 50] [--candidates 20]

One *decision* is what SafeMimic does before each action: score m candidate actions from one
observation with the K = 6 networks and take ``Q_safe = max`` (``SafetyEnsemble.q_safe``), grouping of
the cloud included. Targets: median <= 15 ms for m = 20, N = 1024 on 2 CPU threads; >= 10x faster than
re-encoding the cloud per candidate. Prints plain ``key: value`` lines. Untrained weights (the speed
does not depend on them); synthetic wall scenes (``safemimic.safety.synthetic``).
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from safemimic.safety.dataset import SafetyDataset, SafetyDatasetWriter
from safemimic.safety.model import SafetyEnsemble, SafetyModelConfig, group_points
from safemimic.safety.synthetic import synthetic_episode, synthetic_observation
from safemimic.safety.train import TrainConfig, train_ensemble
from safemimic.world.observation import Observation


def observation(seed: int, num_points: int) -> Observation:
    return synthetic_observation(seed, num_points)


def timings(fn: Callable[[int], object], n: int, warmup: int = 3) -> np.ndarray:
    """Seconds of ``fn(i)`` for i in range(n), after ``warmup`` untimed calls."""
    for i in range(warmup):
        fn(i)
    out = np.zeros(n)
    for i in range(n):
        t0 = time.perf_counter()
        fn(i)
        out[i] = time.perf_counter() - t0
    return out


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--decisions", type=int, default=50)
    parser.add_argument("--candidates", type=int, default=20)
    parser.add_argument("--points", type=int, default=1024)
    parser.add_argument("--reencode-decisions", type=int, default=5)
    parser.add_argument("--train-pairs", type=int, default=256)
    parser.add_argument("--train-batch-sizes", default="16,64", help="comma-separated batch sizes")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    config = SafetyModelConfig()
    ensemble = SafetyEnsemble(config).eval()
    rng = np.random.default_rng(args.seed)
    obs = [observation(args.seed + i, args.points) for i in range(10)]
    actions = [rng.uniform(-0.1, 0.1, size=(args.candidates, 10)).astype(np.float32) for _ in range(10)]

    print(f"cpu: {platform.processor() or platform.machine()}  torch_threads: {torch.get_num_threads()}")
    print(f"torch: {torch.__version__}")
    print(f"model_parameters: {sum(p.numel() for p in ensemble.parameters())}")
    print(f"candidates: {args.candidates}  modes: {config.num_modes}  points: {args.points}")

    once = timings(lambda i: ensemble.q_safe(obs[i % 10], actions[i % 10]), args.decisions)
    print(f"decision_latency_ms_median: {1e3 * np.median(once):.2f}")
    print(f"decision_latency_ms_p90: {1e3 * np.percentile(once, 90):.2f}")

    grouping = timings(
        lambda i: group_points(obs[i % 10].points[None], config, [args.points]), args.decisions
    )
    print(f"grouping_ms_median: {1e3 * np.median(grouping):.2f}")
    g = group_points(obs[0].points[None], config, [args.points])
    prop = torch.from_numpy(obs[0].proprio()[None])
    acts = torch.from_numpy(actions[0])
    zero = torch.zeros(args.candidates, dtype=torch.long)
    with torch.inference_mode():
        nets = timings(lambda i: ensemble.logits(g, prop, acts, zero), args.decisions)
    print(f"networks_ms_median: {1e3 * np.median(nets):.2f}")

    naive = timings(
        lambda i: ensemble.risks_reencode(obs[i % 10], actions[i % 10]), args.reencode_decisions, 1
    )
    print(f"reencode_latency_ms_median: {1e3 * np.median(naive):.2f}")
    print(f"encode_once_speedup: {np.median(naive) / np.median(once):.1f}")

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.h5"
        per_episode = 8
        with SafetyDatasetWriter(path, num_points=args.points) as w:
            for s in range(max(1, args.train_pairs // per_episode)):
                w.write_episode(synthetic_episode(s, per_episode, args.points))
        data = SafetyDataset(path)
        for bs in (int(b) for b in args.train_batch_sizes.split(",") if b):
            result = train_ensemble(data, TrainConfig(epochs=1, batch_size=bs), config, progress=False)
            print(f"train_pairs_per_s_batch{bs}: {result.pairs_per_second:.1f}")


if __name__ == "__main__":
    main()
