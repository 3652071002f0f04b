"""Undo the class weighting's prior shift, so that Q_safe is a probability the threshold can mean.

Training with class weights (w_neg, w_pos) per mode multiplies the odds the network learns by
``w_pos / w_neg`` (the weighted loss is the unweighted loss of a data set with that many more positives).
``PriorCorrected`` divides the odds back: p = p' / (p' + r (1 - p')) with r = w_pos / w_neg. The weighted
model stays the better ranker (its AUROC is unchanged by this monotone map); the correction only moves
the operating point at epsilon = 0.7 back to the data's base rates.

``cap``: read the network as if it had been trained with each mode's odds ratio capped at ``cap``
(inverse-frequency weights are often capped for rare classes): the odds are divided by
``r / clip(r, 1 / cap, cap)``, so a mode weighted within ``[1 / cap, cap]`` keeps its raw output and a
rare one (grasp loss and object drop, r ~ 50 in the shipped checkpoint) is read at ``cap`` instead.
``cap=1`` is the full prior correction, ``cap=inf`` the raw output.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from safemimic.world.observation import Observation


def correct(p: np.ndarray, ratio: np.ndarray) -> np.ndarray:
    """(..., K) probabilities with per-mode odds divided by ``ratio`` (K,)."""
    p = np.clip(np.asarray(p, dtype=np.float64), 1e-9, 1 - 1e-9)
    return p / (p + np.asarray(ratio, dtype=np.float64) * (1.0 - p))


def odds_cap_error(cap: float) -> str | None:
    """Why ``cap`` is no odds cap (None: it is one, >= 1; NaN is not)."""
    if cap >= 1.0:
        return None
    return (
        f"the odds cap must be >= 1 (1: full prior correction, inf: raw; --sqf-odds-cap on the "
        f"command line), got {cap!r}"
    )


class PriorCorrected:
    """Wraps a ``SafetyEnsemble``: ``risks(obs, actions) -> (m, K)`` with the class-weight shift undone."""

    def __init__(self, ensemble: Any, class_weights: Any, cap: float = 1.0) -> None:
        w = np.asarray(class_weights, dtype=np.float64)  # (K, 2): weight of the safe, unsafe class
        if w.ndim != 2 or w.shape[1] != 2 or np.any(w <= 0):
            raise ValueError(f"class_weights must be (K, 2) positive weights, got {w!r}")
        bad = odds_cap_error(cap)
        if bad:
            raise ValueError(bad)
        self.ensemble = ensemble
        trained = w[:, 1] / w[:, 0]  # (K,) the odds ratio each mode was trained with
        # (K,) what is divided out: all of it beyond [1/cap, cap] (a mode whose positives were the
        # majority has a ratio below 1)
        self.ratio = trained / np.clip(trained, 1.0 / cap, cap)

    def risks(self, obs: Observation, actions: np.ndarray) -> np.ndarray:
        return correct(self.ensemble.risks(obs, actions), self.ratio)

    def q_safe(self, obs: Observation, actions: np.ndarray) -> np.ndarray:
        return self.risks(obs, actions).max(axis=1)
