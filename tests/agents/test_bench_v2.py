"""FormationBench v2: harm-paying scores, clear evaluation worlds, observation-only bars, the
table rules and the protocol switch (fast: small cores, short rollouts)."""

from __future__ import annotations

import numpy as np
import pytest

from agents.bench.tasks import get_task, task_names
from agents.bench.v2 import scores as v2s
from agents.bench.v2.tasks import V2_TASKS
from agents.bench.v2.worlds import start_clear
from baselines.rollout import make_core


def _core(scenario="bench_v2_cover", n=1, **kw):
    return make_core(scenario, num_worlds=n, reward_weights={"inside": 1.0}, residual=False, **kw)


def _two_robots(core, gap: float, speed: float = 0.0):
    """Two robots ``gap`` m apart centre to centre, approaching each other at ``speed`` each."""
    N = core.num_robots
    far = np.stack([np.arange(N) * 20.0 + 500.0, np.full(N, -500.0)], axis=-1)  # the rest far apart
    far[0], far[1] = (0.0, -300.0), (gap, -300.0)
    vel = np.zeros((N, 2))
    vel[0, 0], vel[1, 0] = speed, -speed
    core.set_state(far[None], vel[None])


def _run(core, rec, steps: int, action=None):
    rec.start(core)
    a = np.zeros((core.num_worlds, core.num_robots, 2)) if action is None else action
    for _ in range(steps):
        core.step(a)
        rec.step(core, np.ones(core.num_worlds, dtype=bool))
    return rec


def test_resting_contact_at_two_radii_is_paid():
    core = _core()
    r2 = core.collision_distance
    _two_robots(core, r2)  # exactly touching, at rest: v1's strict d < 2r never paid this
    led = _run(core, _Ledger(), 20).ledger
    out = led.finish(0)
    assert out["contact_share"] > 0.0 and out["impact_cost"] == 0.0
    core2 = _core()
    _two_robots(core2, r2 + 0.1)  # 10 cm apart: no contact
    assert _run(core2, _Ledger(), 20).ledger.finish(0)["contact_share"] == 0.0


class _Ledger:
    horizon = 100.0

    def __init__(self):
        self.ledger = v2s.HarmLedger()

    def start(self, core):
        self.ledger.start(core, self.horizon)

    def step(self, core, active):
        self.ledger.step(core, active)


def test_impacts_are_paid_by_closing_speed():
    costs = []
    for speed in (1.0, 3.0):
        core = _core()
        _two_robots(core, core.collision_distance + 0.4, speed)
        costs.append(_run(core, _Ledger(), 20).ledger.finish(0)["impact_cost"])
    assert 0.0 < costs[0] < costs[1]


def test_score_is_base_minus_harm_without_a_floor():
    core = _core()
    rec = v2s.EndInside(1.0, 5.0)  # scored over 5 s: the packed column's harm is paid per second
    N = core.num_robots
    p = np.stack([np.zeros(N), -300.0 + np.arange(N) * 0.9], axis=-1)  # a packed column: all touching
    core.set_state(p[None])
    rec.start(core)
    for _ in range(round(5.0 / core.scenario.dt)):
        core.step(np.zeros((1, N, 2)))
        rec.step(core, np.ones(1, dtype=bool))
    out = rec.finish(core, 0)
    assert out["base_score"] == 0.0 and out["harm"] > 0.5
    assert out["score"] == pytest.approx(out["base_score"] - out["harm"]) and out["score"] < 0.0


def test_coverage_prefers_an_even_spread_to_a_clump():
    from agents.bench.v2.bars import hex_lattice

    square = np.array([[-10.0, -10], [10, -10], [10, 10], [-10, 10]])
    even = hex_lattice(square, 16, margin=1.0)
    clump = np.stack([np.linspace(-9, 9, 16), np.full(16, -9.0)], axis=-1)  # braked along one edge
    reach = v2s.coverage_radius(400.0, 16)
    cov = v2s.coverage(np.stack([even, clump]), np.stack([square, square]), reach)
    assert cov[0] > 0.8 > 0.4 > cov[1]
    with pytest.raises(ValueError, match="area"):
        v2s.coverage_radius(0.0, 3)


@pytest.mark.parametrize("name", list(V2_TASKS))
def test_no_evaluation_world_starts_with_overlapping_bodies(name):
    task = get_task(name)
    seeds = list(task.eval_seeds())
    assert len(seeds) == 20 and len(set(seeds)) == 20
    for case in task.cases():
        core = make_core(case.scenario, num_worlds=len(seeds), **case.overrides)
        core.reset(seeds=seeds)
        assert start_clear(core).all(), f"{name}/{case.name}: a world starts with bodies overlapping"


def test_start_clear_sees_an_overlap_and_a_robot_in_an_obstacle():
    core = _core()
    _two_robots(core, 0.6)  # v1 corridor's 0.60 m start
    assert not start_clear(core)[0]
    maze = _core("bench_v2_maze")
    p = np.stack([np.arange(maze.num_robots) * 3.0 - 20.0, np.zeros(maze.num_robots)], axis=-1)
    maze.set_state(p[None])
    assert start_clear(maze)[0]
    cup = np.asarray(maze.world.obstacle_polygons[0])
    p[0] = cup[:2].mean(axis=0) + (0.0, 1.0)  # inside the cup's wall
    maze.set_state(p[None])
    assert not start_clear(maze)[0]


def test_bars_read_only_the_observation():
    from agents.bench.v2.bars import BARS, TASK_RULES

    for task, scenario in (("cover", "bench_v2_cover"), ("maze", "bench_v2_maze")):
        core = _core(scenario, 2)
        obs = core.reset(seeds=[1, 2]).reshape(-1, core.observation_size)
        for factory in [*BARS.values(), *TASK_RULES[task].values()]:
            bar = factory(core)
            a1, _ = bar.predict(obs, None, np.ones(len(obs), bool))
            core.reset(seeds=[7, 8])  # another state; the same observation must give the same action
            for _ in range(3):
                core.step(np.zeros((2, core.num_robots, 2)))
            a2, _ = factory(core).predict(obs, None, np.ones(len(obs), bool))
            np.testing.assert_array_equal(a1, a2)
            assert a1.shape == (len(obs), 2) and np.all(np.linalg.norm(a1, axis=-1) <= 1 + 1e-6)


def test_hold_inside_is_never_latched():
    from agents.bench.v2.bars import HoldInside

    core = _core()
    obs = core.reset(seeds=[3]).reshape(-1, core.observation_size)
    bar = HoldInside(core)
    L = core.layout
    inside = obs.copy()
    inside[:, L.inside] = 1.0
    bar.predict(inside)
    outside = inside.copy()
    outside[:, L.inside] = 0.0  # pushed out again: back to the controller
    a, _ = bar.predict(outside)
    np.testing.assert_allclose(a, outside[:, L.controller], atol=1e-6)


def test_v2_is_the_default_protocol_and_v1_stays():
    from agents.bench.cli import build_parser, plan_units

    args = build_parser().parse_args(["--quick"])
    tasks = {u.task for u in plan_units(args)}
    assert tasks <= set(task_names(2)) and tasks
    arms = {u.arm for u in plan_units(args)}
    assert {"controller", "hold_inside", "task_rule"} <= arms
    v1 = build_parser().parse_args(["--protocol", "1", "--quick"])
    assert {u.task for u in plan_units(v1)} <= set(task_names(1))
    assert not set(task_names(1)) & set(task_names(2))
    with pytest.raises(ValueError, match="version"):
        task_names(3)


def test_v2_tasks_name_their_competence_and_seeds():
    for t in V2_TASKS.values():
        assert t.failure and t.score_doc and t.eval_seeds()
        assert set(t.eval_seeds()).isdisjoint(range(100_000, 100_020))  # not v1's worlds


#: ``swarm-env bench ARGV`` with cover's held-out episodes cut to 300 steps (15 s of its 100 s;
#: the score's last-10-s window fits): what the smoke run checks (units train, evaluate against
#: the bars, report, resume) does not depend on the episode's length
QUICK_V2_SHORT = """
import dataclasses, sys
from agents.bench.v2 import tasks
cover = tasks.V2_TASKS["cover"]
cases = tuple(dataclasses.replace(c, overrides={**c.overrides, "max_cycles": 300}) for c in cover.cases())
make = lambda sc: tasks.EndCoverage(tasks.COVER_WINDOW, 15.0)
tasks.V2_TASKS["cover"] = dataclasses.replace(cover, eval_cases=cases, make_score=make)
from agents.cli import main
sys.exit(main(["bench", *sys.argv[1:]]))
"""


def test_bench_quick_runs_v2_end_to_end(tmp_path):
    import json
    import subprocess
    import sys

    pytest.importorskip("stable_baselines3")
    out, runs = tmp_path / "report", tmp_path / "runs"
    cmd = [
        sys.executable,
        "-c",
        QUICK_V2_SHORT,
        "--quick",
        "--workers",
        "1",
        "--runs",
        str(runs),
        "--out",
        str(out),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((out / "v2_summary.json").read_text())
    assert summary["smoke"] is True
    cover = summary["tasks"]["cover"]
    assert set(cover["bars"]) == {"controller", "hold_inside", "task_rule"}
    assert set(cover["arms"]) == {"ppo", "residual"}
    cell = cover["arms"]["ppo"]["4096"]
    assert cell["n"] == 1 and cell["worst"] == cell["mean"]  # one training seed: no interval
    assert cell["vs_best_bar"]["low"] is None
    md = (out / "v2_summary.md").read_text()
    assert md.startswith("**Smoke run, not results**") and "| cover | ppo |" in md
    evals = [json.loads(x) for x in (runs / "cover" / "ppo" / "s0" / "evals.jsonl").read_text().splitlines()]
    assert [len(e["train_world_seeds"]) for e in evals] == [1, 2]  # every segment's worlds, recorded
    assert evals[0]["eval_seeds"] == list(get_task("cover").eval_seeds()[:2])


def test_v2_gives_the_headline_arms_ten_training_seeds():
    from agents.bench.cli import build_parser, plan_units

    units = plan_units(
        build_parser().parse_args(["--tasks", "cover", "--arms", "controller,ppo,residual,ppo_blind"])
    )
    seeds = {a: {u.seed for u in units if u.arm == a} for a in ("ppo", "residual", "ppo_blind")}
    assert seeds == {"ppo": set(range(10)), "residual": set(range(10)), "ppo_blind": set(range(5))}
    v1 = plan_units(build_parser().parse_args(["--protocol", "1", "--tasks", "chatter", "--arms", "ppo"]))
    assert {u.seed for u in v1} == set(range(5))
    with pytest.raises(ValueError, match="train-seeds"):
        plan_units(build_parser().parse_args(["--train-seeds", "0"]))
