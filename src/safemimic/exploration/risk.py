"""What the explorer asks about safety: per-mode failure probabilities of candidate actions."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from safemimic.world.failure_mode import NUM_FAILURE_MODES
from safemimic.world.observation import Observation


class RiskModel(Protocol):
    def risks(self, obs: Observation, actions: np.ndarray) -> np.ndarray:
        """(m, K) probabilities that each of the (m, 10) ``actions`` from ``obs`` leads to each failure."""
        ...


class ZeroRisk:
    """No safety model: every action looks safe (the "without SQF" baselines)."""

    def risks(self, obs: Observation, actions: np.ndarray) -> np.ndarray:
        return np.zeros((np.asarray(actions).shape[0], NUM_FAILURE_MODES))
