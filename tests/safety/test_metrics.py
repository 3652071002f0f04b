"""Metrics against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from safemimic.safety.metrics import (
    ANY_FAILURE,
    auroc,
    average_ranks,
    binary_metrics,
    ensemble_metrics,
    metrics_table,
)
from safemimic.world.failure_mode import FailureMode


def test_auroc_axioms() -> None:
    y = [0, 0, 1, 1, 0, 1]
    s = [0.1, 0.2, 0.8, 0.9, 0.3, 0.7]
    assert auroc(s, y) == 1.0  # perfect
    assert auroc([-v for v in s], y) == 0.0  # reversed
    assert auroc([0.5] * 6, y) == 0.5  # constant: every pair is a tie


def test_auroc_hand_computed() -> None:
    # Positives 0.35, 0.8; negatives 0.1, 0.4: pairs won 1 + 0 + 1 + 1 = 3 of 4.
    assert auroc([0.1, 0.4, 0.35, 0.8], [0, 0, 1, 1]) == pytest.approx(0.75)
    # With a tie: positives 0.5, 0.9; negatives 0.5, 0.2: 0.5 (tie) + 1 + 1 + 1 = 3.5 of 4.
    assert auroc([0.5, 0.5, 0.2, 0.9], [1, 0, 0, 1]) == pytest.approx(0.875)


def test_auroc_matches_pairwise_definition() -> None:
    rng = np.random.default_rng(0)
    s = rng.integers(0, 5, 200) / 4.0  # many ties
    y = rng.integers(0, 2, 200)
    pos, neg = s[y == 1], s[y == 0]
    brute = ((pos[:, None] > neg[None]).sum() + 0.5 * (pos[:, None] == neg[None]).sum()) / (
        len(pos) * len(neg)
    )
    assert auroc(s, y) == pytest.approx(brute)


def test_average_ranks() -> None:
    np.testing.assert_array_equal(average_ranks(np.array([3.0, 1.0, 3.0, 2.0])), [3.5, 1.0, 3.5, 2.0])


def test_one_class_is_nan_with_a_note() -> None:
    assert math.isnan(auroc([0.1, 0.9], [0, 0]))
    assert math.isnan(auroc([0.1, 0.9], [1, 1]))
    m = binary_metrics([0.1, 0.9], [0, 0])
    assert math.isnan(m.auroc) and math.isnan(m.recall) and math.isnan(m.false_negative_rate)
    assert any("no failures" in n for n in m.notes)
    assert m.to_json()["auroc"] is None


def test_threshold_metrics_hand_computed() -> None:
    scores = [0.9, 0.8, 0.7, 0.2, 0.75, 0.1]  # 0.7 itself is "safe": unsafe means > epsilon
    labels = [1, 1, 1, 1, 0, 0]
    m = binary_metrics(scores, labels, threshold=0.7)
    assert (m.tp, m.fp, m.fn, m.tn) == (2, 1, 2, 1)
    assert m.precision == pytest.approx(2 / 3)
    assert m.recall == pytest.approx(0.5)
    assert m.false_negative_rate == pytest.approx(0.5)
    assert m.accuracy == pytest.approx(0.5)
    quiet = binary_metrics([0.1, 0.2], [1, 0])
    assert math.isnan(quiet.precision) and quiet.false_negative_rate == 1.0


def test_ensemble_metrics_keys_and_any() -> None:
    k = len(FailureMode)
    risks = np.zeros((4, k))
    labels = np.zeros((4, k), dtype=np.uint8)
    risks[0, FailureMode.ARM_COLLISION] = 0.9
    labels[0, FailureMode.ARM_COLLISION] = 1
    labels[1, FailureMode.OBJECT_DROP] = 1  # missed
    out = ensemble_metrics(risks, labels)
    assert list(out) == [m.slug for m in FailureMode] + [ANY_FAILURE]
    assert out["arm_collision"].recall == 1.0
    assert out["object_drop"].false_negative_rate == 1.0
    assert (out[ANY_FAILURE].tp, out[ANY_FAILURE].fn) == (1, 1)
    assert "arm_collision" in metrics_table(out)


def test_bad_inputs() -> None:
    with pytest.raises(ValueError, match="0 \\(safe\\) or 1"):
        auroc([0.1, 0.2], [0, 2])
    with pytest.raises(ValueError, match="2 scores but 3 labels"):
        auroc([0.1, 0.2], [0, 1, 1])
    with pytest.raises(ValueError, match="NaN"):
        binary_metrics([math.nan], [1])
