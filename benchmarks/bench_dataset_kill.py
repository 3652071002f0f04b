"""Kill-safety of the safety dataset writer: SIGKILL a process appending synthetic episodes at random
times, reopen the file, count the kills that damaged committed rows (the writer salvages those files and
drops the episodes after the damage) and the file's size per episode.

    .venv/bin/python benchmarks/bench_dataset_kill.py [--kills 60] [--seed 0] [--legacy]

``--legacy`` writes files as before FILE_SPACE_STRATEGY (HDF5's default free-space reuse, "fsm", and
chunks of 32 clouds / 1024 rows). Prints ``kills``, ``damaged_kills``, ``lost_episodes``,
``committed_episodes`` and ``kib_per_episode``.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import random
import signal
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import h5py

from safemimic.safety.dataset import SafetyDatasetWriter

CHILD = """
import random, sys
import safemimic.safety.dataset as d
if sys.argv[2] == "legacy":
    d.FILE_SPACE_STRATEGY, d.POINTS_CHUNK, d.ROW_CHUNK = "fsm", 32, 1024
from safemimic.safety.synthetic import synthetic_episode
rng = random.Random(int(sys.argv[3]))
with d.SafetyDatasetWriter(sys.argv[1], num_points=1024) as w:
    for seed in range(2000):  # bounded: the parent kills it within seconds
        w.write_episode(synthetic_episode(seed, rng.randint(5, 60), 1024))
"""


def _die_with_parent() -> None:
    """In the child (Linux): SIGKILL when the benchmark dies, so no writer outlives it (an orphaned loop
    once filled 45 GB of /tmp)."""
    with contextlib.suppress(OSError):  # not glibc: the child is still bounded to 2,000 episodes
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kills", type=int, default=60)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--legacy", action="store_true", help="the writer's file layout before 2026-12-13")
    args = parser.parse_args()
    rng = random.Random(args.seed)
    kills = damaged = lost = committed = 0
    size = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.kills):
            path = Path(tmp) / f"k{i}.h5"
            mode = "legacy" if args.legacy else "current"
            cmd = [sys.executable, "-c", CHILD, str(path), mode, str(args.seed + i)]
            proc = subprocess.Popen(cmd, preexec_fn=_die_with_parent)
            try:
                deadline = time.time() + 60
                while time.time() < deadline and not path.exists():  # the writer locks it: no peeking
                    time.sleep(0.01)
                time.sleep(rng.uniform(0.3, 3.0))  # some episodes in; most of the time is spent writing
            finally:
                proc.send_signal(signal.SIGKILL)
                proc.wait(timeout=30)
            with h5py.File(path, "r") as f:
                if "num_episodes" not in f.attrs:  # killed before the schema was written
                    continue
                done = int(f.attrs["num_episodes"])
            size += path.stat().st_size / max(done, 1)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                with SafetyDatasetWriter(path, num_points=1024) as w:
                    kept = w.num_episodes
            kills += 1
            committed += done
            if kept < done:
                damaged += 1
                lost += done - kept
    print(f"kills: {kills}")
    print(f"damaged_kills: {damaged}")
    print(f"lost_episodes: {lost}")
    print(f"committed_episodes: {committed}")
    print(f"kib_per_episode: {size / max(kills, 1) / 1024:.1f}")


if __name__ == "__main__":
    main()
