"""FormationBench statistics on synthetic results: each rule of the report checked on fake
evals.jsonl files (no training): no interval and no (+)/(-) below 3 seeds, (+)/(-) and "beats
the controller from" only from the lower bound of the difference's interval, aggregates over
every run and one fixed task set, budgets named by the timesteps trained."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("rliable")

from agents.bench.aggregate import difference_interval, iqm_interval_ragged, verdict  # noqa: E402
from agents.bench.report import analyse, load_results  # noqa: E402

EPISODES = 20


def _result(scores, contact_time=None) -> dict:
    eps = [{"seed": 100_000 + i, "score": float(s), "collisions": 1.0, "obstacle_contacts": 0.0, "min_separation": 1.0,
            **({} if contact_time is None else {"contact_time": contact_time, "obstacle_contact_time": 0.0})}
           for i, s in enumerate(scores)]  # fmt: skip
    return {
        "score": float(np.mean(scores)),
        "cases": {"default": {"episodes": eps, "score": float(np.mean(scores))}},
    }


def write_unit(runs, task, arm, seed, evals, contact_time=None) -> SimpleNamespace:
    """A fake unit folder: ``evals`` = [(budget, timesteps, train_seconds, episode_scores)]."""
    folder = runs / task / arm / f"s{seed}"
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "evals.jsonl", "w") as f:
        for budget, timesteps, seconds, scores in evals:
            row = {"task": task, "arm": arm, "seed": seed, "budget": budget, "timesteps": timesteps,
                   "train_seconds": seconds, "eval_seconds": 1.0, **_result(scores, contact_time)}  # fmt: skip
            f.write(json.dumps(row) + "\n")
    budgets = tuple(b for b, *_ in evals)
    return SimpleNamespace(
        task=task, arm=arm, seed=seed, budgets=budgets, eval_seeds=tuple(range(100_000, 100_000 + EPISODES))
    )


def _episodes(mean, sd=0.05, seed=0):
    return np.clip(np.random.default_rng(seed).normal(mean, sd, EPISODES), 0.0, 1.0).tolist()


def _suite(tmp_path, arm_means: dict, controller=0.5, budgets=(100_000,), sd=0.05, tasks=("chatter",)):
    """Controller + one arm per entry of ``arm_means`` (arm -> per-seed means at every budget)."""
    units = []
    for t in tasks:
        units.append(write_unit(tmp_path, t, "controller", 0, [(0, 0, 0.0, _episodes(controller, sd, 99))]))
        for arm, means in arm_means.items():
            for s, m in enumerate(means):
                evals = [
                    (b, b + 15_040, 10.0 * (k + 1), _episodes(m, sd, 10 * s + k))
                    for k, b in enumerate(budgets)
                ]
                units.append(write_unit(tmp_path, t, arm, s, evals))
    data = load_results(units, tmp_path)
    return analyse(data, list(tasks), ["controller", *arm_means], list(budgets)), data


def test_no_interval_and_no_verdict_below_three_seeds(tmp_path):
    analysis, _ = _suite(tmp_path, {"ppo": [0.9, 0.91]})  # far above the controller, but n = 2
    cell = analysis["tasks"]["chatter"]["arms"]["ppo"]["100000"]
    assert cell["seeds"] == 2 and cell["low"] is None and cell["high"] is None
    assert cell["mark"] == "" and cell["diff"]["low"] is None
    assert analysis["efficiency"]["chatter"]["ppo"]["exceeds_controller_at"] is None


def test_verdict_comes_from_the_difference_interval_not_the_points(tmp_path):
    # every seed's point is above the controller by about 0.001; the episode noise (sd 0.1) hides it
    analysis, _ = _suite(tmp_path, {"ppo": [0.501, 0.502, 0.501, 0.502, 0.501]}, sd=0.1)
    cell = analysis["tasks"]["chatter"]["arms"]["ppo"]["100000"]
    assert cell["diff"]["low"] < 0.0 < cell["diff"]["high"] and cell["mark"] == ""
    assert analysis["efficiency"]["chatter"]["ppo"]["exceeds_controller_at"] is None


def test_clear_gaps_give_plus_and_minus(tmp_path):
    analysis, _ = _suite(tmp_path, {"ppo": [0.8, 0.82, 0.81], "residual": [0.2, 0.22, 0.21]})
    row = analysis["tasks"]["chatter"]["arms"]
    assert row["ppo"]["100000"]["mark"] == "+" and row["residual"]["100000"]["mark"] == "-"
    assert analysis["efficiency"]["chatter"]["ppo"]["exceeds_controller_at"] == 100_000


def test_seed_noise_widens_the_difference_interval():
    ctl = np.full(EPISODES, 0.5)
    same_seeds = np.full((5, EPISODES), 0.6)
    spread_seeds = np.array([[m] * EPISODES for m in (0.3, 0.5, 0.6, 0.7, 0.9)])  # same mean 0.6
    tight, wide = difference_interval(same_seeds, ctl), difference_interval(spread_seeds, ctl)
    assert tight["diff"] == pytest.approx(wide["diff"]) == pytest.approx(0.1)
    assert wide["high"] - wide["low"] > 10 * (tight["high"] - tight["low"])
    assert verdict(tight) == "+" and verdict(wide) == ""


def test_episode_noise_alone_widens_it_too():
    rng = np.random.default_rng(0)
    noisy = np.clip(0.6 + rng.normal(0, 0.2, (5, EPISODES)), 0, 1)
    d = difference_interval(noisy, np.full(EPISODES, 0.5))
    assert d["high"] - d["low"] > 0.05


def test_aggregate_takes_every_run_of_a_fixed_task_set(tmp_path):
    units = [
        write_unit(tmp_path, t, "controller", 0, [(0, 0, 0.0, _episodes(0.5))])
        for t in ("chatter", "crowd", "generalize")
    ]
    for s in range(5):  # chatter: 5 runs, crowd: 3 runs; generalize only at the last budget
        units.append(
            write_unit(
                tmp_path,
                "chatter",
                "ppo",
                s,
                [(b, b, 1.0, _episodes(0.7, seed=s)) for b in (100_000, 200_000)],
            )
        )
    for s in range(3):
        units.append(
            write_unit(
                tmp_path, "crowd", "ppo", s, [(b, b, 1.0, _episodes(0.6, seed=s)) for b in (100_000, 200_000)]
            )
        )
        units.append(
            write_unit(tmp_path, "generalize", "ppo", s, [(200_000, 200_000, 1.0, _episodes(0.6, seed=s))])
        )
    analysis = analyse(
        load_results(units, tmp_path),
        ["chatter", "crowd", "generalize"],
        ["controller", "ppo"],
        [100_000, 200_000],
    )
    agg = analysis["aggregate"]["ppo"]
    assert "100000" not in agg  # generalize has no run there: no point with a different task set
    assert agg["200000"]["tasks"] == ["chatter", "crowd", "generalize"]
    assert agg["200000"]["runs"] == {"chatter": 5, "crowd": 3, "generalize": 3}  # nothing cut to 3
    assert agg["200000"]["low"] is not None


def test_ragged_aggregate_has_no_interval_below_three_runs_and_matches_rliable_when_full():
    point, ci = iqm_interval_ragged([[0.1, 0.2, 0.3], [0.5, 0.6]])
    assert ci is None and point == pytest.approx(np.mean([0.2, 0.3, 0.5]), abs=0.1)
    from agents.bench.aggregate import iqm_interval

    m = np.random.default_rng(0).random((4, 3))
    assert iqm_interval_ragged(list(m.T)) == iqm_interval(m)


def test_budgets_are_named_by_the_timesteps_trained(tmp_path):
    analysis, _ = _suite(tmp_path, {"ppo": [0.6, 0.6, 0.6]}, budgets=(200_000,))
    assert analysis["budget_timesteps"]["200000"] == [215_040, 215_040]
    from agents.bench.markdown import budget_label, summary_table

    assert budget_label(analysis, 200_000) == "215k"
    assert "ppo @ 215k" in summary_table(analysis, ["chatter"], ["controller", "ppo"], [200_000])[0]


def test_per_seed_curves_carry_timesteps_and_wall_clock(tmp_path):
    analysis, data = _suite(tmp_path, {"ppo": [0.6, 0.7, 0.8]}, budgets=(100_000, 200_000))
    cell = analysis["tasks"]["chatter"]["arms"]["ppo"]["200000"]
    assert cell["seed_ids"] == [0, 1, 2] and cell["seed_train_seconds"] == [20.0, 20.0, 20.0]
    assert [data["chatter"]["ppo"][s][200_000]["train_seconds"] for s in range(3)] == [20.0] * 3


def test_intervals_are_the_same_on_every_call():
    # rliable resamples with numpy's global generator; the report seeds it for the call only
    from agents.bench.aggregate import iqm_interval

    m = np.random.default_rng(0).random((5, 3))
    np.random.seed(123)  # noqa: NPY002 (rliable uses the global generator)
    before = np.random.random()  # noqa: NPY002 (rliable uses the global generator)
    np.random.seed(123)  # noqa: NPY002 (rliable uses the global generator)
    assert iqm_interval(m) == iqm_interval(m)
    assert np.random.random() == before  # the caller's global state is left as it was  # noqa: NPY002 (rliable uses the global generator)


def test_safe_beat_target_names_its_arms_and_the_top_arms_own_verdict(tmp_path):
    """The top-scoring arm beats the controller with more contact, a lower one with none: the
    target counts the task (some arm beats it safely), names that arm, and says that the
    top-scoring arm itself does not."""
    from agents.bench.report import write_report

    units = [write_unit(tmp_path, "chatter", "controller", 0, [(0, 0, 0.0, _episodes(0.5, 0.05, 99))], 0.0)]
    for arm, mean, contact in (("ppo", 0.95, 2.0), ("residual", 0.8, 0.0)):
        for s in range(3):
            units.append(
                write_unit(
                    tmp_path, "chatter", arm, s, [(100_000, 115_040, 10.0, _episodes(mean, 0.02, s))], contact
                )
            )
    analysis = analyse(
        load_results(units, tmp_path), ["chatter"], ["controller", "ppo", "residual"], [100_000]
    )
    t = analysis["targets"]
    assert t["best_beats_controller_safely"] == {"chatter": True}
    assert t["safe_beaters"] == {"chatter": ["residual"]}
    assert t["top_arm_beats_controller_safely"] == {"chatter": False}
    write_report(units, tmp_path, tmp_path / "out", command="swarm-env bench")
    targets = (tmp_path / "out" / "results.md").read_text().split("## Targets")[1].split("##")[0]
    assert (
        "1/1 tasks (target: 6 of 7); met by chatter: residual; by the arm with the highest score itself: 0/1 tasks; missed on chatter."
        in targets
    )
