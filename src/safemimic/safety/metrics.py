"""Per-failure-mode metrics of safety Q-function predictions (numpy only, no torch).

A prediction is "unsafe" when its failure probability is strictly above the threshold ``epsilon``
(paper: candidates with ``Q_safe > epsilon`` are filtered out, epsilon = 0.7). For safety the number
that matters most is the false-negative rate: the fraction of actions that did lead to a failure but
were predicted safe (they would have been executed).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from safemimic.world.failure_mode import FailureMode

SQF_THRESHOLD = 0.7  # paper, Appendix A table: SQF threshold epsilon
ANY_FAILURE = "any"  # key of the combined entry: Q_safe = max over modes vs "some failure happened"


def _as_binary(labels: np.ndarray | Sequence[int], n: int) -> np.ndarray:
    y = np.asarray(labels).reshape(-1)
    if y.shape[0] != n:
        raise ValueError(f"{n} scores but {y.shape[0]} labels")
    if not np.all((y == 0) | (y == 1)):
        raise ValueError("labels must be 0 (safe) or 1 (failure)")
    return y.astype(bool)


def _as_scores(scores: np.ndarray | Sequence[float]) -> np.ndarray:
    s = np.asarray(scores, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(s)):
        raise ValueError("scores contain NaN or inf")
    return s


def average_ranks(values: np.ndarray) -> np.ndarray:
    """Ranks 1..n of ``values`` (n,), tied values sharing the mean of their ranks -> (n,) float64."""
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    order = np.argsort(v, kind="mergesort")
    sorted_v = v[order]
    # Start index of each run of equal values in sorted order.
    starts = np.flatnonzero(np.r_[True, sorted_v[1:] != sorted_v[:-1]])
    counts = np.diff(np.r_[starts, v.shape[0]])
    mean_rank = starts + (counts + 1) / 2.0  # ranks of a run starting at 0-based s with c ties
    ranks = np.empty_like(v)
    ranks[order] = np.repeat(mean_rank, counts)
    return ranks


def auroc(scores: np.ndarray | Sequence[float], labels: np.ndarray | Sequence[int]) -> float:
    """Area under the ROC curve by the rank (Mann-Whitney U) formula; ties count one half.

    Equals the probability that a random failure scores higher than a random safe pair. Returns NaN
    when the labels hold only one class (the AUROC is undefined); :func:`binary_metrics` says so in
    its notes.
    """
    s = _as_scores(scores)
    y = _as_binary(labels, s.shape[0])
    n_pos = int(y.sum())
    n_neg = int(y.shape[0] - n_pos)
    if n_pos == 0 or n_neg == 0:
        return math.nan
    ranks = average_ranks(s)
    u = ranks[y].sum() - n_pos * (n_pos + 1) / 2.0
    return float(u / (n_pos * n_neg))


def _ratio(num: int, den: int) -> float:
    return num / den if den > 0 else math.nan


@dataclass(frozen=True)
class ModeMetrics:
    """Metrics of one failure mode (or of the combined ``Q_safe``) at a threshold.

    ``precision``, ``recall``, ``false_negative_rate`` and ``auroc`` are NaN where undefined; ``notes``
    says why.
    """

    name: str
    auroc: float
    precision: float  # TP / (TP + FP): of the actions flagged unsafe, how many did fail
    recall: float  # TP / (TP + FN): of the failures, how many were flagged
    false_negative_rate: float  # FN / (TP + FN) = 1 - recall: failures that would have been executed
    accuracy: float
    tp: int
    fp: int
    tn: int
    fn: int
    num_positive: int
    num_negative: int
    threshold: float
    notes: tuple[str, ...] = field(default_factory=tuple)

    def to_json(self) -> dict[str, Any]:
        """Plain dict with NaN replaced by None (JSON has no NaN)."""
        d = asdict(self)
        d["notes"] = list(self.notes)
        return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in d.items()}


def binary_metrics(
    scores: np.ndarray | Sequence[float],
    labels: np.ndarray | Sequence[int],
    threshold: float = SQF_THRESHOLD,
    name: str = "",
) -> ModeMetrics:
    """Metrics of failure probabilities ``scores`` (P,) against 0/1 ``labels`` (P,).

    A pair is predicted unsafe when ``score > threshold``.
    """
    s = _as_scores(scores)
    y = _as_binary(labels, s.shape[0])
    pred = s > threshold
    tp = int(np.sum(pred & y))
    fp = int(np.sum(pred & ~y))
    fn = int(np.sum(~pred & y))
    tn = int(np.sum(~pred & ~y))
    n_pos, n_neg = tp + fn, tn + fp
    notes: list[str] = []
    if s.shape[0] == 0:
        notes.append("no pairs to evaluate")
    elif n_pos == 0:
        notes.append("no failures in these labels: AUROC, recall and false-negative rate are undefined")
    elif n_neg == 0:
        notes.append("every pair is a failure: AUROC is undefined")
    if tp + fp == 0 and s.shape[0] > 0:
        notes.append(f"no pair scored above {threshold}: precision is undefined")
    return ModeMetrics(
        name=name,
        auroc=auroc(s, y.astype(np.uint8)),
        precision=_ratio(tp, tp + fp),
        recall=_ratio(tp, n_pos),
        false_negative_rate=_ratio(fn, n_pos),
        accuracy=_ratio(tp + tn, s.shape[0]),
        tp=tp,
        fp=fp,
        tn=tn,
        fn=fn,
        num_positive=n_pos,
        num_negative=n_neg,
        threshold=float(threshold),
        notes=tuple(notes),
    )


def ensemble_metrics(
    risks: np.ndarray, labels: np.ndarray, threshold: float = SQF_THRESHOLD
) -> dict[str, ModeMetrics]:
    """Per-mode metrics of ``risks`` (P, K) against ``labels`` (P, K), plus the combined entry.

    Keys are ``FailureMode`` slugs in column order, then ``"any"``: ``Q_safe = max_i Q_safe,i`` against
    "at least one failure happened" -- the decision SafeMimic actually takes.
    """
    r = np.asarray(risks, dtype=np.float64)
    y = np.asarray(labels)
    if r.ndim != 2 or r.shape != y.shape:
        raise ValueError(f"risks {r.shape} and labels {y.shape} must both be (P, K)")
    modes = list(FailureMode)
    if r.shape[1] != len(modes):
        raise ValueError(f"expected K = {len(modes)} columns (one per FailureMode), got {r.shape[1]}")
    out = {m.slug: binary_metrics(r[:, m.value], y[:, m.value], threshold, m.slug) for m in modes}
    q_safe = r.max(axis=1, initial=0.0)  # (P,)
    out[ANY_FAILURE] = binary_metrics(q_safe, y.max(axis=1, initial=0), threshold, ANY_FAILURE)
    return out


def metrics_table(metrics: Mapping[str, ModeMetrics]) -> str:
    """Human-readable table, one line per mode."""

    def f(x: float) -> str:
        return "  nan" if math.isnan(x) else f"{x:5.3f}"

    lines = [f"{'mode':<16} {'auroc':>5} {'prec':>5} {'recall':>6} {'fnr':>5} {'pos':>6} {'neg':>7}  notes"]
    for name, m in metrics.items():
        lines.append(
            f"{name:<16} {f(m.auroc)} {f(m.precision)} {f(m.recall):>6} {f(m.false_negative_rate)} "
            f"{m.num_positive:>6d} {m.num_negative:>7d}  {'; '.join(m.notes)}"
        )
    return "\n".join(lines)
