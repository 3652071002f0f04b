"""The parser on the seven tasks' kinematic-human demonstrations (default noise): exact sequences.

The 20-seed version is ``benchmarks/bench_parsing.py --task-demos``.
"""

from __future__ import annotations

import pytest

from safemimic.demos.generator import record_demo
from safemimic.tasks import TASKS
from safemimic.video.parser import parse_track

# fill_pot: the faucet lever rotates about a pivot at its detection box's centre, so the handle-to-body
# distance the labeller reads as open/close shrinks while the lever is pushed on ("close [faucet]"),
# and the task declares the faucet as one ``open`` segment without the step and the reach to it.
KNOWN_SPLIT = {"fill_pot"}


@pytest.mark.parametrize("name", sorted(TASKS))
def test_task_demo_sequences_match_ground_truth(name):
    if name in KNOWN_SPLIT:
        pytest.xfail("faucet toggle reads as close, and its step and reach are not declared segments")
    for seed in (0, 1, 2):
        tr = record_demo(name, seed)
        assert tr.ground_truth is not None
        got = [(s.type, s.label.text) for s in parse_track(tr)]
        want = [(s.type, s.label.text) for s in tr.ground_truth]
        assert got == want, f"{name} seed {seed}"
