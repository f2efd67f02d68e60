"""baselines.stats: the one summary (mean, std ddof=1, a range-respecting 95% interval)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines.stats import METRIC_RANGES, summarize, summarize_rows, t_quantile


def test_mean_std_and_t_interval_by_hand():
    s = summarize([1.0, 2.0, 3.0])
    assert s.mean == 2.0 and s.std == 1.0 and s.n == 3  # ddof = 1
    half = 4.3027 * 1.0 / math.sqrt(3)
    assert s.low == pytest.approx(2.0 - half) and s.high == pytest.approx(2.0 + half)
    assert s.method == "t95"


def test_t_quantile_matches_scipy_beyond_table():
    scipy_stats = pytest.importorskip("scipy.stats")
    for dof in (1, 5, 30, 31, 60, 200):
        assert t_quantile(dof) == pytest.approx(scipy_stats.t.ppf(0.975, dof), rel=3e-3)


def test_fraction_interval_clipped_and_labelled():
    s = summarize([1.0, 1.0, 0.4], low=0.0, high=1.0)
    assert s.high == 1.0 and s.low >= 0.0
    assert "clipped" in s.method and "[0, 1]" in s.method


def test_count_interval_never_negative():
    s = summarize([0, 0, 0, 1], low=0.0, high=None)
    assert s.low == 0.0 and s.high > s.mean
    assert s.method.startswith("t95, clipped to [0, inf]")


def test_missing_and_single_value():
    s = summarize([None, float("nan"), 3.0])
    assert s.n == 1 and s.missing == 2 and s.low == s.high == 3.0 and math.isnan(s.std)
    empty = summarize([None])
    assert empty.n == 0 and empty.format() == "--"


def test_format_has_no_float_noise():
    s = summarize([300.0 + 1e-13, 300.0, 300.0 - 1e-13])
    assert s.format(2) == "300.00 [300.00, 300.00]"
    assert summarize([-1e-15, 1e-15]).format(3).startswith("0.000")


def test_bad_input_raises():
    with pytest.raises(ValueError, match="confidence"):
        summarize([1.0, 2.0], confidence=0.9)
    with pytest.raises(ValueError, match="low must be <= high"):
        summarize([1.0], low=2.0, high=1.0)
    with pytest.raises(ValueError, match="infinite"):
        summarize([1.0, np.inf])


def test_summarize_rows_uses_metric_ranges():
    rows = [{"seed": 0, "inside_fraction": 1.0, "collisions": 0, "converged": True},
            {"seed": 1, "inside_fraction": 0.5, "collisions": 0, "converged": False}]  # fmt: skip
    out = summarize_rows(rows)
    assert set(out) == {"inside_fraction", "collisions", "converged"}
    assert out["inside_fraction"].high <= 1.0 and out["collisions"].low == 0.0
    assert out["converged"].mean == 0.5
    assert METRIC_RANGES["inside_fraction"] == (0.0, 1.0)
