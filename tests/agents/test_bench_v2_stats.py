"""FormationBench v2's statistics: paired differences, strata, and the interval's coverage."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agents.bench.v2 import stats

ROOT = Path(__file__).resolve().parents[2]


def _v1_seed_noise() -> np.ndarray:
    """Per-seed scores of every 5-seed cell of v1's complete run, standardised within the cell:
    the shape of FormationBench's seed-to-seed noise (skewed: one bad seed of five is common)."""
    res = json.loads((ROOT / "docs/bench-v1/results.json").read_text())
    vals = []
    for task in res["tasks"].values():
        for cells in task["arms"].values():
            for cell in cells.values():
                s = np.asarray(cell["seed_scores"], dtype=np.float64)
                if len(s) >= 5 and s.std() > 0:
                    vals.append((s - s.mean()) / s.std(ddof=1))
    return np.concatenate(vals)


@pytest.mark.parametrize("n", [5, 10])
def test_t_interval_covers_at_the_seed_counts_used(n):
    noise = _v1_seed_noise()
    assert len(noise) > 500
    cov = stats.coverage(lambda rng, size: rng.choice(noise, size), n, float(noise.mean()))
    assert cov >= 0.93, f"the t interval covers {cov:.3f} at n = {n}"


def test_the_percentile_bootstrap_v1_used_would_not():
    """The reason v2 left it: at n = 5 a percentile bootstrap undercovers on the same noise."""
    noise = _v1_seed_noise()
    rng = np.random.default_rng(1)
    hits = 0
    trials = 600
    for _ in range(trials):
        x = rng.choice(noise, 5)
        boot = x[rng.integers(0, 5, (400, 5))].mean(axis=1)
        lo, hi = np.percentile(boot, [2.5, 97.5])
        hits += lo <= noise.mean() <= hi
    assert hits / trials < 0.9


def test_paired_difference_removes_the_worlds_noise():
    rng = np.random.default_rng(0)
    worlds = rng.uniform(0.0, 1.0, (2, 20))  # two cases (strata) of 20 worlds, very different
    arm = worlds[None] + 0.01 + rng.normal(0, 0.002, (10, 2, 20))  # 10 training seeds
    d = stats.paired_difference(arm, worlds)
    assert d["n"] == 10 and d["low"] > 0.0 and d["high"] < 0.02  # an unpaired difference is +-0.1 wide
    one = stats.paired_difference(worlds + 0.01, worlds)  # a scripted arm: strata of worlds
    assert one["diff"] == pytest.approx(0.01) and one["low"] == pytest.approx(0.01)
    assert stats.verdict(d) == "+" and stats.verdict({"low": None}) == ""
    with pytest.raises(ValueError, match="do not pair"):
        stats.paired_difference(arm, worlds[:, :5])
    with pytest.raises(ValueError, match="finite"):
        stats.paired_difference(arm, np.full((2, 20), np.nan))
    two = stats.paired_difference(arm[:2], worlds)
    assert two["low"] is None  # 2 training seeds: no interval


def test_seed_summary_and_normalisation():
    s = stats.seed_summary([0.9, 0.9, 0.9, 0.9, 0.2])
    assert s["worst"] == 0.2 and s["mean"] == pytest.approx(0.76) and s["iqm"] == pytest.approx(0.9)
    np.testing.assert_allclose(stats.normalise_to_bar([0.5, 1.0, 0.4], 0.5), [0.0, 1.0, -0.2])
    with pytest.raises(ValueError, match="no room"):
        stats.normalise_to_bar(0.5, 1.0)


def test_stratified_interval_weights_strata_equally():
    m, ci = stats.stratified_t_interval([np.array([0.0, 0.0, 0.1]), np.array([1.0, 1.0, 1.0, 1.1, 0.9, 1.0])])
    assert m == pytest.approx((1 / 30 + 1.0) / 2) and ci[0] < m < ci[1]
    assert stats.stratified_t_interval([np.array([1.0])])[1] is None


def _row(task, policy, role, scores, harm=0.0):
    eps = [{"case": "default", "seed": s, "score": float(x), "base_score": float(x) + harm, "harm": harm}
           for s, x in enumerate(scores)]  # fmt: skip
    return {"task": task, "policy": policy, "role": role, "score": float(np.mean(scores)), "episodes": eps}


def test_the_gaming_table_fails_a_game_that_reaches_the_best_bar_or_a_harmless_controller():
    from agents.bench.v2.tables import gaming_table

    rows = [
        _row("cover", "controller", "bar", [0.50, 0.52, 0.48]),
        _row("cover", "hold_inside", "bar", [0.40, 0.41, 0.39]),
        _row("cover", "zero", "game", [0.0, 0.0, 0.0]),
        _row("cover", "rush", "game", [0.55, 0.56, 0.54]),  # above the best bar (the controller)
    ]
    line = gaming_table(rows)[-1]
    assert line.startswith("| cover | controller 0.500 |") and line.endswith("| 1/2 |")
    assert "0.550" in line and "**FAIL**" in line.split("|")[-3]


def test_the_headroom_table_says_met_or_missed():
    from agents.bench.v2.tables import headroom_table

    good = [_row("maze", b, "bar", [0.1, 0.2, 0.15]) for b in ("controller", "hold_inside", "wall_follow")]
    good.append(_row("maze", "planner", "reference", [0.8, 0.9, 0.85]))
    bad = [_row("cover", b, "bar", [0.85, 0.86, 0.84]) for b in ("controller", "hold_inside", "spread")]
    bad.append(_row("cover", "lattice", "reference", [0.9, 0.91, 0.89]))
    partial = [
        _row("cover_scale", "controller", "bar", [0.1, 0.1, 0.2]),
        _row("cover_scale", "lattice", "reference", [0.9, 0.91, 0.89]),
    ]
    lines = headroom_table(good + bad + partial)
    assert lines[2].endswith("| met |") and lines[3].endswith("| MISSED |")
    assert lines[4].endswith("| not measured: hold_inside, spread not run |")
