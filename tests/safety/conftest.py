"""Fixtures of the safety tests."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
import torch

from safemimic.safety.model import SafetyModelConfig
from tests.safety.helpers import tiny_config, write_synthetic


@pytest.fixture(autouse=True)
def one_thread() -> Iterator[None]:
    """One torch thread: deterministic sums, and no stalls on a shared 2-core machine."""
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


@pytest.fixture
def tiny() -> SafetyModelConfig:
    return tiny_config()


@pytest.fixture(scope="session")
def synthetic_h5(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """80 episodes x 8 pairs of the wall scenes (safemimic.safety.synthetic), 64 points each."""
    return write_synthetic(tmp_path_factory.mktemp("safety") / "synthetic.h5", range(80))
