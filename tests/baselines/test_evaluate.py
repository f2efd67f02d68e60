"""The evaluation harness through its own API: reproducible numbers, every metric, files
(the ``swarm-env evaluate`` command line is tested in tests/agents/test_cli.py)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from baselines import PotentialFieldPolicy
from baselines.evaluate import evaluate, summarize
from swarm_env import formation_v1
from swarm_env.metrics import METRIC_NAMES

FAST = {"max_cycles": 60}


def test_identical_seeds_give_identical_numbers():
    a = evaluate("potential-field", "transition", seeds=[0, 1, 2], progress=False, **FAST)
    b = evaluate("potential-field", "transition", seeds=[0, 1, 2], progress=False, **FAST)
    assert a.per_seed == b.per_seed
    assert a.summary == b.summary
    c = evaluate("potential-field", "transition", seeds=[5, 6, 7], progress=False, **FAST)
    assert a.per_seed != c.per_seed


def test_batched_evaluation_matches_single_env_episodes():
    result = evaluate("potential-field", "transition", seeds=[4, 9], progress=False, **FAST)
    for row in result.per_seed:
        env = formation_v1.parallel_env(scenario="transition", **FAST)
        policy = PotentialFieldPolicy(env)
        obs, _ = env.reset(seed=row["seed"])
        total = np.zeros(env.unwrapped.core.num_robots)
        while env.agents:
            obs, rewards, _, _, infos = env.step(policy(obs))
            total += np.array(list(rewards.values()))
        metrics = next(iter(infos.values()))["metrics"]
        assert {k: row[k] for k in metrics} == metrics
        assert row["mean_return"] == pytest.approx(total.mean(), rel=1e-12)


def test_every_metric_is_reported_with_mean_std_and_interval():
    r = evaluate("zero", "transition", seeds=range(4), progress=False, **FAST)
    assert set(METRIC_NAMES) <= set(r.summary)
    s = r.summary["mean_path_length"]
    vals = np.array([row["mean_path_length"] for row in r.per_seed])
    assert s["n"] == 4
    assert s["mean"] == pytest.approx(vals.mean())
    assert s["std"] == pytest.approx(vals.std(ddof=1))
    half = 3.182 * vals.std(ddof=1) / 2  # t(0.975, 3 dof) * std / sqrt(4)
    assert s["ci95_high"] - s["mean"] == pytest.approx(half)


def test_summary_skips_missing_values_and_counts_them():
    s = summarize([{"seed": 0, "t": None}, {"seed": 1, "t": 2.0}, {"seed": 2, "t": 4.0}])
    assert s["t"]["n"] == 2 and s["t"]["mean"] == 3.0


def test_variant_and_bad_inputs():
    r = evaluate("potential-field", "obstacles", seeds=[0], variant="basic", progress=False, max_cycles=5)
    assert r.env_kwargs["obstacle"] == "basic" and r.env_kwargs["attraction"] == "basic"
    with pytest.raises(ValueError, match="variant"):
        evaluate("potential-field", "obstacles", seeds=[0], variant="nope", progress=False)
    with pytest.raises(ValueError, match="unknown policy"):
        evaluate("telepathy", "obstacles", seeds=[0], progress=False)
    with pytest.raises(ValueError, match="scenario"):
        evaluate("zero", "no-such-scenario", seeds=[0], progress=False)


def test_save_writes_json_and_csv_that_read_back(tmp_path):
    result = evaluate(
        "potential-field", "transition", seeds=[0, 1], variant="field", progress=False, max_cycles=40
    )
    jpath, cpath = result.save(tmp_path)
    assert (jpath.name, cpath.name) == (
        "transition_potential-field_field.json",
        "transition_potential-field_field.csv",
    )
    data = json.loads(jpath.read_text())
    assert data["seeds"] == [0, 1] and data["variant"] == "field"
    assert data["per_seed"] == json.loads(json.dumps(result.per_seed))
    assert data["summary"]["inside_fraction"]["n"] == 2
    with cpath.open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["seed"]) for r in rows] == [0, 1]
    assert [float(r["inside_fraction"]) for r in rows] == [row["inside_fraction"] for row in result.per_seed]


def test_the_table_keeps_intervals_in_range_and_prints_no_round_off_noise():
    rows = [
        {"seed": k, "inside_fraction": v, "collisions": c, "time": 300.0 + 1e-13 * k}
        for k, (v, c) in enumerate([(1.0, 0), (1.0, 0), (0.5, 1), (1.0, 0)])
    ]
    from baselines.evaluate import EvalResult

    r = EvalResult("convergence", "potential-field", None, [0, 1, 2, 3], {}, rows, summarize(rows))
    assert (
        r.summary["inside_fraction"]["ci95_high"] == 1.0
        and "clipped" in r.summary["inside_fraction"]["interval"]
    )
    assert r.summary["collisions"]["ci95_low"] == 0.0
    lines = {
        line.split()[0]: line for line in r.table().splitlines()[2:] if line and not line.startswith("*")
    }
    assert lines["inside_fraction"].split()[1] == "[0-1]" and "1]*" in lines["inside_fraction"]
    assert lines["time"].split()[2:4] == ["300", "0"]  # no 5.99e-14
    assert "e-" not in r.table()
    assert r.table().splitlines()[-1] == "* interval clipped to the metric's range"
