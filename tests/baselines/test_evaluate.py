"""The evaluation harness: reproducible numbers, every metric, files, CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from agents.cli import main as cli_main
from baselines import PotentialFieldPolicy
from baselines.evaluate import evaluate, summarize
from swarm_env import formation_v0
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
        env = formation_v0.parallel_env(scenario="transition", **FAST)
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


def test_cli_writes_json_and_csv(tmp_path, capsys):
    code = cli_main(
        [
            "evaluate",
            "--scenario",
            "transition",
            "--policy",
            "potential-field",
            "--variant",
            "field",
            "--seeds",
            "2",
            "--out",
            str(tmp_path),
            "--set",
            "max_cycles=40",
            "--no-progress",
        ]
    )
    assert code == 0
    out = capsys.readouterr().out
    assert "inside_fraction" in out and "95% CI" in out
    data = json.loads((tmp_path / "transition_potential-field_field.json").read_text())
    assert data["seeds"] == [0, 1] and len(data["per_seed"]) == 2
    assert (tmp_path / "transition_potential-field_field.csv").read_text().count("\n") == 3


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
