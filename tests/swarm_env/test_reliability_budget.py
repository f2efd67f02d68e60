"""Issue 37, item 1: one work and memory model (``swarm_env.budget``), checked before anything
is built.

On main these were accepted without a word: obstacles with N = 10,000 and body_radius 1485
(estimated 0.14 GiB, measured 4.94 GiB, 79 s reset, 20 s a step); bench_generalize with
N = 10,000 (0.05 GiB estimated, 3.46 GiB measured: its construction computed the contacts of
10,000 robots all at the origin); N = 200 with substeps = 10,000 and solid contacts (27.1 s of
CPU a step); N = 10,000 with substeps = 100 in a crowd (47.4 s a step). Each is now refused in
one line naming the option and the estimate, in well under a second, before any world is built.
The expensive test runs scaled-down versions of them (and accepted near-cap cases) in
subprocesses and compares the estimates with the measured CPU time and peak RSS.
"""

from __future__ import annotations

import math
import time
import traceback

import pytest

from swarm_env import formation_v1
from swarm_env.core import make_config, observation_size
from swarm_env.scenarios import scenario_names
from swarm_env.vector import SwarmVectorEnv

WORST = [
    # (scenario, overrides, words the one line must hold)
    ("obstacles", {"num_robots": 10_000, "body_radius": 1485.0}, ["GiB", "MAX_BYTES", "body_radius=1485"]),
    ("bench_generalize", {"num_robots": 10_000}, ["s of CPU", "MAX_STEP_SECONDS", "beta_m=0.05"]),
    ("convergence", {"num_robots": 200, "substeps": 10_000, "contacts": "solid"},
     ["MAX_STEP_SECONDS", "substeps=10000", "contacts='solid'"]),
    ("convergence", {"num_robots": 10_000, "substeps": 100, "contacts": "solid"},
     ["MAX_STEP_SECONDS", "substeps=100"]),
    ("bench_generalize", {"num_robots": 10_000, "substeps": 100}, ["MAX_STEP_SECONDS", "substeps=100"]),
]  # fmt: skip


def _one_line_by_us(err: BaseException, *words: str) -> None:
    frames = traceback.extract_tb(err.__traceback__)
    assert frames and "/swarm_env/" in frames[-1].filename, traceback.format_exception(err)
    text = str(err)
    assert "\n" not in text and len(text) < 500, text
    for w in words:
        assert w in text, f"{w!r} not in {text!r}"


@pytest.mark.parametrize(("scenario", "overrides", "words"), WORST)
def test_the_issues_worst_cases_are_refused_quickly_before_allocating(
    scenario, overrides, words, monkeypatch
):
    import swarm_env.core as core

    def never(*args, **kwargs):
        raise AssertionError("a World was built before the budget was checked")

    monkeypatch.setattr(core, "World", never)
    for build in (lambda: formation_v1.parallel_env(scenario, **overrides),
                  lambda: SwarmVectorEnv(4, scenario, **overrides)):  # fmt: skip
        t0 = time.perf_counter()
        with pytest.raises(ValueError) as err:
            build()
        assert time.perf_counter() - t0 < 0.5
        _one_line_by_us(err.value, *words)


def _estimate(scenario: str, num_worlds: int = 1, **overrides):
    from swarm_env import budget

    config = make_config(scenario, **overrides)
    window = int(math.ceil(50.0 / config.scenario.dt)) + 2
    return budget.estimate(
        config,
        config.scenario.world_config(),
        num_worlds,
        metric_window=window,
        observation_size=observation_size(config),
    )


@pytest.mark.parametrize("scenario", scenario_names())
def test_every_registered_scenario_is_well_inside_the_bounds(scenario):
    from swarm_env import budget

    est = _estimate(scenario, num_worlds=16)
    budget.check(est)
    assert est.total_seconds < budget.MAX_STEP_SECONDS / 3, est.seconds


def test_the_large_swarm_is_accepted_up_to_10000_robots():
    from swarm_env import budget

    est = _estimate("swarm", num_robots=10_000)
    budget.check(est)  # measured: 0.23 s of CPU a step (benchmarks/work_model.py)
    assert 0.1 < est.total_seconds < budget.MAX_STEP_SECONDS


def test_the_parts_follow_the_options_that_drive_them():
    base = _estimate("convergence", num_robots=300)
    solid = _estimate("convergence", num_robots=300, contacts="solid", substeps=50)
    assert solid.seconds["substeps"] > 20 * base.seconds["substeps"]
    big = _estimate("obstacles", num_robots=300, body_radius=200.0)
    assert big.bytes["body_radius"] > 10 * _estimate("obstacles", num_robots=300).bytes["body_radius"]
    short = _estimate("convergence", num_robots=1000, beta_m=0.5)  # r_c = 27.6 m instead of 276 m
    assert short.seconds["beta_m"] < _estimate("convergence", num_robots=1000).seconds["beta_m"] / 3
    wide = _estimate("convergence", num_robots=1000, sensing_radius=50.0)
    assert (
        wide.seconds["sensing_radius"]
        > 10 * _estimate("convergence", num_robots=1000).seconds["sensing_radius"]
    )
    filtered = _estimate("convergence", num_robots=1000, safety_filter=True)  # swarm_env.safety
    assert "safety_filter" not in _estimate("convergence", num_robots=1000).seconds
    assert filtered.seconds["safety_filter"] > 0.2 * filtered.total_seconds
    worlds = _estimate("convergence", num_worlds=100, num_robots=300)
    per_world = [e.total_bytes - e.bytes["num_robots"] for e in (worlds, base)]  # less the cell list's blocks
    assert per_world[0] > 50 * per_world[1]
    assert worlds.total_seconds == pytest.approx(base.total_seconds)  # seconds per world


def test_the_crowding_model_counts_the_start_and_the_target():
    from swarm_env import budget

    line = budget.Crowding(1001, None, 100.0, 1e6)
    assert line.within(1.0) == pytest.approx(1000 * 0.02)  # a line: 2 c / L of the others
    assert line.within(1e4) == 1000  # never more than the others
    box = budget.Crowding(1001, 1e4, None, 1e6)
    assert box.within(10.0) == pytest.approx(1000 * math.pi * 100 / 1e4)
    tight = budget.Crowding(1001, 1e8, None, 100.0)  # all of them inside a small target
    assert tight.within(1.0) == pytest.approx(1000 * math.pi / 100)
    assert tight.within(1.0, packed=budget.PACKED_CONTACTS) == pytest.approx(budget.PACKED_CONTACTS)


def test_a_drawn_radius_no_longer_builds_the_contacts_of_robots_at_the_origin(monkeypatch):
    """bench_generalize's construction placed its target with World.reset, which computed the
    contacts of N robots all at the origin: N^2 / 2 pairs (3.46 GiB at N = 10,000)."""
    from swarm_env import contacts

    calls = []
    original = contacts.robot_overlap
    monkeypatch.setattr(contacts, "robot_overlap", lambda *a, **k: calls.append(1) or original(*a, **k))
    env = SwarmVectorEnv(2, "bench_generalize", num_robots=300)
    assert calls == []
    env.reset(seed=0)
    assert len(calls) == 1


# ---------------------------------------------------------------- estimates against measurements
MEASURED = [
    # scaled-down forms of the worst cases (the check bypassed: the point is the estimate) ...
    ("obstacles", {"num_robots": 1000, "body_radius": 1485.0}),
    ("bench_generalize", {"num_robots": 2000}),
    ("convergence", {"num_robots": 200, "substeps": 200, "contacts": "solid"}),
    ("convergence", {"num_robots": 5000, "substeps": 2, "contacts": "solid"}),
    # ... and accepted cases near the bounds
    ("swarm", {"num_robots": 10_000, "substeps": 40}),
    ("convergence", {"num_robots": 300, "num_contour_points": 65_536}),
    ("convergence", {"num_robots": 2000, "safety_filter": True}),
]


@pytest.mark.expensive
@pytest.mark.parametrize(("scenario", "overrides"), MEASURED)
def test_the_estimates_follow_the_measured_cpu_and_peak_rss(scenario, overrides):
    from benchmarks.work_model import measure, model

    est = model(scenario, overrides)
    got = measure(scenario, overrides, steps=3)
    base = 0.12 * 2**30  # the interpreter with numpy and the package imported
    assert got["peak_bytes"] <= est["est_bytes"] + base, (est, got)
    assert est["est_step_s"] / 3 <= got["step_s"] <= est["est_step_s"] * 2, (est, got)


@pytest.mark.expensive
def test_accepted_near_the_memory_cap_stays_under_it():
    from benchmarks.work_model import measure, model
    from swarm_env import budget

    for scenario, overrides in (("convergence", {"num_robots": 256}),):
        est = model(scenario, overrides)
        worlds = int(budget.MAX_BYTES * 0.8 // est["est_bytes"])
        got = measure(scenario, overrides, steps=1, num_worlds=worlds)
        assert got["peak_bytes"] <= budget.MAX_BYTES, (worlds, got)


def test_the_refusal_shown_in_docs_reliability_is_what_the_env_says():
    from pathlib import Path

    text = (Path(__file__).parents[2] / "docs" / "reliability.md").read_text()
    call = next(line for line in text.splitlines() if line.strip().startswith(">>> formation_v1"))
    shown = text[text.index(call) + len(call) :].split("\n\n")[0]
    shown = " ".join(line.strip() for line in shown.splitlines()).strip().removeprefix("ValueError: ")
    with pytest.raises(ValueError) as err:
        eval(call.strip()[4:], {"formation_v1": formation_v1})  # noqa: S307 -- the doc's own example
    for piece in shown.split("..."):
        assert piece.strip(" ():") in str(err.value), (piece, str(err.value))
