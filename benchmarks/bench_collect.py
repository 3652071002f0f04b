"""Collection throughput: pairs/s with 1 worker in-process and with 2 local Ray workers, and the
per-mode positive rates of the collected pairs.

    .venv/bin/python benchmarks/bench_collect.py [--pairs 600] [--seed 0]

Prints ``pairs_per_s_1worker: ...``, ``pairs_per_s_2workers_ray: ...`` (Ray start-up included),
``positive_rate_<mode>: ...``, ``goal_rate_<family>: ...`` and the extrapolated hours for the default
43,200 pairs with 2 workers.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from safemimic.safety.collect import DEFAULT_PAIRS, collect
from safemimic.world.failure_mode import FailureMode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=600)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--skip-ray", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        one = collect(Path(tmp) / "one.h5", num_pairs=args.pairs, workers=1, seed=args.seed, progress=False)
        print(f"pairs_per_s_1worker: {one.pairs_per_second:.1f}")
        rates = one.positive_rate
        rate2 = one.pairs_per_second
        if not args.skip_ray:
            two = collect(
                Path(tmp) / "two.h5", num_pairs=args.pairs, workers=2, seed=args.seed, progress=False
            )
            print(f"pairs_per_s_2workers_ray: {two.pairs_per_second:.1f}")
            same = np.array_equal(rates, two.positive_rate)
            print(f"ray_matches_1worker: {same}")
            rate2 = two.pairs_per_second
        for m in FailureMode:
            print(f"positive_rate_{m.slug}: {rates[int(m)]:.3f}")
        for fam, g in one.goal_rate.items():
            print(f"goal_rate_{fam}: {g:.2f}")
        print(f"pairs: {one.num_pairs} episodes: {one.num_episodes}")
        print(f"default_{DEFAULT_PAIRS}_pairs_hours_2workers: {DEFAULT_PAIRS / rate2 / 3600:.2f}")


if __name__ == "__main__":
    main()
