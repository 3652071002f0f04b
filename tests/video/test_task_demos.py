"""The parser on the seven tasks' kinematic-human demonstrations (default noise): exact sequences.

The 20-seed version is ``benchmarks/bench_parsing.py --task-demos``.
"""

from __future__ import annotations

import pytest

from safemimic.demos.generator import record_demo
from safemimic.tasks import TASKS
from safemimic.video.parser import parse_track


@pytest.mark.parametrize("name", sorted(TASKS))
def test_task_demo_sequences_match_ground_truth(name):
    for seed in (0, 1, 2):
        tr = record_demo(name, seed)
        assert tr.ground_truth is not None
        got = [(s.type, s.label.text) for s in parse_track(tr)]
        want = [(s.type, s.label.text) for s in tr.ground_truth]
        assert got == want, f"{name} seed {seed}"
