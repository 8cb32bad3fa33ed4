"""The paper's metrics: mean squared error and Spearman's rank correlation, in numpy.

Spearman's rho is Pearson's correlation of the ranks, ties sharing their average rank (as
``scipy.stats.spearmanr`` does). It is undefined (NaN) when either side is constant.
"""

from __future__ import annotations

import numpy as np


def mse(predicted: np.ndarray, target: np.ndarray) -> float:
    """Mean squared error."""
    p, y = _pair(predicted, target)
    return float(np.mean((p - y) ** 2))


def rankdata(values: np.ndarray) -> np.ndarray:
    """Ranks 1..n, tied values sharing the mean of the ranks they span."""
    x = np.asarray(values, dtype=np.float64).ravel()
    order = np.argsort(x, kind="mergesort")
    sorted_x = x[order]
    starts = np.flatnonzero(np.r_[True, sorted_x[1:] != sorted_x[:-1]])
    ends = np.r_[starts[1:], x.size]
    mean_rank = (starts + ends + 1) / 2.0  # mean of 1-based ranks start+1 .. end
    ranks = np.empty(x.size, dtype=np.float64)
    ranks[order] = np.repeat(mean_rank, ends - starts)
    return ranks


def spearman(predicted: np.ndarray, target: np.ndarray) -> float:
    """Spearman's rho; NaN when fewer than two values or either side is constant."""
    p, y = _pair(predicted, target)
    if p.size < 2:
        return float("nan")
    rp, ry = rankdata(p) - (p.size + 1) / 2.0, rankdata(y) - (y.size + 1) / 2.0
    denominator = float(np.sqrt(np.sum(rp**2) * np.sum(ry**2)))
    if denominator == 0.0:
        return float("nan")
    return float(np.sum(rp * ry) / denominator)


def _pair(predicted: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = np.asarray(predicted, dtype=np.float64).ravel()
    y = np.asarray(target, dtype=np.float64).ravel()
    if p.shape != y.shape:
        raise ValueError(f"predicted and target differ in length: {p.size} vs {y.size}")
    if p.size == 0:
        raise ValueError("no values to compare")
    return p, y
