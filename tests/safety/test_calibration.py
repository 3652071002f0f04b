"""Reading the class-weighted safety outputs: the prior correction and its capped form."""

import numpy as np
import pytest

from safemimic.safety.calibration import PriorCorrected, correct


class _Fixed:
    def __init__(self, p: np.ndarray) -> None:
        self.p = p

    def risks(self, obs: object, actions: np.ndarray) -> np.ndarray:
        return np.repeat(self.p[None], len(actions), axis=0)


def _odds(p: np.ndarray) -> np.ndarray:
    return p / (1.0 - p)


def test_correction_divides_the_odds_and_keeps_the_order() -> None:
    p = np.linspace(0.01, 0.99, 50)[:, None]
    for r in (1.0, 3.0, 50.0):
        q = correct(p, np.array([r]))
        np.testing.assert_allclose(_odds(q), _odds(p) / r, rtol=1e-9)
        assert np.all(np.diff(q[:, 0]) > 0)  # monotone: the ranking (AUROC) is unchanged
    np.testing.assert_allclose(correct(p, np.array([1.0])), p)


def test_the_cap_undoes_only_the_weighting_above_it() -> None:
    # odds ratios the modes were trained with: 2, 5, 50
    weights = np.array([[0.5, 1.0], [0.5, 2.5], [0.5, 25.0]])
    raw = np.array([0.77, 0.77, 0.77])
    capped = PriorCorrected(_Fixed(raw), weights, cap=5.0).risks(None, np.zeros((2, 10)))
    assert capped.shape == (2, 3)
    np.testing.assert_allclose(capped[0, :2], raw[:2])  # weighted at or below the cap: raw
    np.testing.assert_allclose(_odds(capped[0, 2]), _odds(raw[2]) / 10.0)  # 50 read as 5
    full = PriorCorrected(_Fixed(raw), weights).risks(None, np.zeros((1, 10)))
    np.testing.assert_allclose(_odds(full[0]), _odds(raw) / np.array([2.0, 5.0, 50.0]))
    never = PriorCorrected(_Fixed(raw), weights, cap=np.inf).risks(None, np.zeros((1, 10)))
    np.testing.assert_allclose(never[0], raw)


def test_a_cap_below_one_is_refused() -> None:
    with pytest.raises(ValueError, match="odds cap must be >= 1"):
        PriorCorrected(_Fixed(np.zeros(1)), np.array([[1.0, 2.0]]), cap=0.5)


def test_a_mode_weighted_below_one_is_corrected_fully_by_prior_and_kept_by_a_cap() -> None:
    """A mode whose positives were the majority was trained with an odds ratio below 1: ``prior`` divides it
    out (multiplies the odds back up), ``capped`` keeps it while it lies within [1 / cap, cap]."""
    weights = np.array([[2.0, 1.0]])  # ratio 0.5
    raw = np.array([0.4])
    full = PriorCorrected(_Fixed(raw), weights).risks(None, np.zeros((1, 10)))
    np.testing.assert_allclose(_odds(full[0]), _odds(raw) / 0.5)
    kept = PriorCorrected(_Fixed(raw), weights, cap=5.0).risks(None, np.zeros((1, 10)))
    np.testing.assert_allclose(kept[0], raw)
