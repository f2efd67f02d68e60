"""Hand-written policies that try to game FormationBench's scores, and what each scores.

The policies are ``agents.bench.scripted.GAMING`` (their table is in that module's docstring).

``python benchmarks/bench_gaming.py`` prints every task's score under each (the numbers in the
tasks' docstrings, ``agents.bench.tasks``). The tests below check the rules the scores must keep
whatever the numbers: holding the shape is not punished, contact is paid for.
"""

from __future__ import annotations

import pytest

from agents.bench.scripted import GoAndStop, ParkedContour, StraightThrough

SEEDS = (100_000, 100_001)


@pytest.fixture(scope="module")
def evaluate():
    from agents.bench import evaluate

    return evaluate


def test_go_and_stop_that_holds_every_robot_inside_is_not_scored_zero(evaluate):
    # the review's case: go-and-stop brings every robot in on chatter and the episode ends early;
    # the old WindowInside scored it 0.0, now it scores what it holds
    out = evaluate(GoAndStop, "chatter", seeds=SEEDS)
    ended_early = [e for e in out["episodes"] if e["converged"]]
    assert ended_early, "go-and-stop should converge on chatter"
    for e in ended_early:
        assert e["score"] == pytest.approx(max(e["inside_fraction"] - e["contact_share"], 0.0))
        assert e["score"] > 0.5


def test_parking_on_the_contour_scores_no_more_than_the_controller(evaluate):
    parked = evaluate(ParkedContour, "chatter", seeds=SEEDS)["score"]
    from baselines.policies import ZeroPolicy

    controller = evaluate(ZeroPolicy, "chatter", seeds=SEEDS, residual=True)["score"]  # zero correction
    assert parked <= controller + 1e-9


def test_straight_through_pays_for_its_contacts(evaluate):
    # obstacle-blind on trap: every second a robot spends in the cup or against a neighbour costs
    out = evaluate(StraightThrough, "trap", seeds=SEEDS[:1])
    e = out["episodes"][0]
    touched = e["obstacle_contacts"] > 0 or e["collisions"] > 0
    assert not touched or e["contact_share"] > 0.0
    assert e["score"] == pytest.approx(max(e["base_score"] - e["contact_share"], 0.0))


def test_contact_time_keys_reach_the_result_when_the_env_reports_them(evaluate):
    out = evaluate(StraightThrough, "crowd", seeds=SEEDS[:1])
    assert "contact_time" in out["episodes"][0]
    assert out["contact_time"] is not None and out["obstacle_contact_time"] is not None
