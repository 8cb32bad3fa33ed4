"""MSE and Spearman's rho, against hand-worked cases and scipy where it is installed."""

from __future__ import annotations

import importlib.util
import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pnpy.engagement.metrics import mse, rankdata, spearman


def test_mse_of_known_values() -> None:
    assert mse(np.array([0.0, 1.0]), np.array([0.5, 0.5])) == pytest.approx(0.25)


def test_ranks_share_ties() -> None:
    assert rankdata(np.array([10.0, 20.0, 10.0, 30.0])).tolist() == [1.5, 3.0, 1.5, 4.0]


def test_spearman_of_monotone_and_reversed() -> None:
    x = np.array([0.1, 0.4, 0.2, 0.9])
    assert spearman(x, x**3) == pytest.approx(1.0)
    assert spearman(x, -x) == pytest.approx(-1.0)


def test_spearman_hand_worked() -> None:
    # ranks (1,2,3,4,5) vs (2,1,4,3,5): d^2 sums to 4, rho = 1 - 6*4/(5*24) = 0.8
    assert spearman(np.array([1, 2, 3, 4, 5.0]), np.array([2, 1, 4, 3, 5.0])) == pytest.approx(0.8)


def test_spearman_undefined_for_constant_input() -> None:
    assert math.isnan(spearman(np.ones(5), np.arange(5.0)))
    assert math.isnan(spearman(np.ones(1), np.ones(1)))


def test_mismatched_lengths_are_an_error() -> None:
    with pytest.raises(ValueError):
        mse(np.ones(3), np.ones(4))


HAVE_SCIPY = importlib.util.find_spec("scipy") is not None
values = st.lists(st.integers(0, 6).map(float), min_size=3, max_size=40)


@pytest.mark.skipif(not HAVE_SCIPY, reason="scipy not installed")
@settings(max_examples=60, deadline=None)
@given(values, st.randoms(use_true_random=False))
def test_spearman_matches_scipy(xs: list[float], rnd: object) -> None:
    from scipy import stats

    ys = list(xs)
    rnd.shuffle(ys)  # type: ignore[attr-defined]
    ours = spearman(np.array(xs), np.array(ys))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs = stats.spearmanr(xs, ys).statistic
    if math.isnan(theirs):
        assert math.isnan(ours)
    else:
        assert ours == pytest.approx(theirs, abs=1e-9)
