"""FormationBench: tasks, arms, rliable aggregation on synthetic scores, and the quick run end to end."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import pytest

from agents.bench.aggregate import first_budget_at_least, iqm, iqm_interval, normalise, performance_profile
from agents.bench.arms import ARMS, get_arm
from agents.bench.tasks import HELD_OUT_SEEDS, TASKS, get_task
from baselines.policies import ZeroPolicy
from baselines.rollout import make_core, rollout
from swarm_env.scenarios import scenario_names


def test_every_task_is_a_registered_scenario_whose_score_scores_an_episode():
    assert len(TASKS) >= 7
    for name, task in TASKS.items():
        assert task.scenario in scenario_names(), name
        case = task.cases()[0]
        full = make_core(case.scenario, num_worlds=1, **case.overrides).scenario  # the task's horizon
        core = make_core(case.scenario, num_worlds=1, **{**case.overrides, "max_cycles": 10})
        rows = rollout(core, ZeroPolicy(core), seeds=[0], recorders=[task.make_score(full)])
        assert 0.0 <= rows[0]["score"] <= 1.0, name  # the task's score, computed on an episode (cut short)
        assert task.failure and task.layout and task.score_doc


def _world_seeds_received(monkeypatch) -> list[int]:
    """Patch SwarmCore.reset to record every world seed an env passes to it."""
    from swarm_env.core import SwarmCore

    received: list[int] = []
    original = SwarmCore.reset

    def reset(self, *args, **kwargs):
        seeds = kwargs.get("seeds", args[0] if args else None)
        received.extend(int(x) for x in (seeds or []) if x is not None)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(SwarmCore, "reset", reset)
    return received


def test_held_out_seeds_are_not_training_seeds(tmp_path, monkeypatch):
    """Issue 18 item 2: the world seeds training actually received (SB3's PPO(seed=s) calls
    env.seed(s)) are disjoint across training seeds, budget segments and the ablation, and
    never an evaluation seed."""
    pytest.importorskip("stable_baselines3")
    import torch

    from agents.bench.cli import ABLATION_EVAL_SEEDS
    from agents.bench.protocol import (
        ABLATION_WORLD_SEED_BASE,
        PPOSettings,
        Unit,
        _hooks,
        train_args,
        unit_dir,
    )
    from agents.sb3.train import train

    torch.set_num_threads(1)
    ppo = PPOSettings(num_worlds=2, n_steps=2, n_minibatches=1, n_epochs=1, net_arch=(4,))
    seen: dict[tuple, set[int]] = {}
    for seed, base in ((0, None), (1, None), (0, ABLATION_WORLD_SEED_BASE)):
        extra = {} if base is None else {"world_seed_base": base}
        unit = Unit("chatter", "residual", seed, budgets=(100, 200), eval_seeds=(0,), ppo=ppo, **extra)
        task, arm, folder = get_task("chatter"), get_arm("residual"), unit_dir(tmp_path / str(base), unit)
        for budget in unit.budgets:  # the second budget resumes from the first's checkpoint
            received = _world_seeds_received(monkeypatch)
            args = train_args(unit, task, arm, folder, budget)
            train(
                args.__class__(**{**args.__dict__, "overrides": {**args.overrides, "max_cycles": 5}}),
                _hooks(unit, task, arm),
            )
            monkeypatch.undo()
            assert len(received) == 2, received  # the two worlds' first reset
            seen[(seed, base, budget)] = set(received)
    groups = list(seen.values())
    assert sum(len(g) for g in groups) == len(set().union(*groups))  # pairwise disjoint
    assert not set().union(*groups) & (set(HELD_OUT_SEEDS) | set(ABLATION_EVAL_SEEDS))


def test_unknown_task_and_arm_say_what_is_valid():
    with pytest.raises(ValueError, match="did you mean 'chatter'"):
        get_task("chater")
    with pytest.raises(ValueError, match="arms:"):
        get_arm("nope")
    from agents.bench.arms import Arm

    with pytest.raises(ValueError, match="unknown scripted policy 'brake'"):
        Arm("bar", learns=False, residual=False, scripted="brake")
    with pytest.raises(ValueError, match="neither learns nor is residual"):
        Arm("bar", residual=False, scripted="go_and_stop")  # a scripted arm that learns


def test_scripted_arms_are_one_evaluation_at_budget_zero_before_any_training():
    from agents.bench.cli import build_parser, plan_units

    units = plan_units(
        build_parser().parse_args(
            ["--protocol", "1", "--tasks", "chatter,trap", "--arms", "ppo,go_and_stop,controller"]
        )
    )
    head = [(u.task, u.arm, u.budgets) for u in units[:4]]
    assert head == [(t, a, (0,)) for t in ("chatter", "trap") for a in ("go_and_stop", "controller")]
    assert [u.arm for u in units[4:]] == ["ppo"] * 10  # 2 tasks x 5 seeds


def test_generalize_holds_out_shapes_and_sizes():
    task = get_task("generalize")
    names = [c.name for c in task.cases()]
    assert {"hexagon", "star", "N=10", "N=60", "N=100"} <= set(names)
    train = make_core(task.scenario, num_worlds=4)
    train.reset(seeds=[0, 1, 2, 3])
    assert len(set(np.round(train.world.radius, 6))) == 4  # a radius drawn per world
    hexagon = make_core(task.cases()[0].scenario, num_worlds=1, **task.cases()[0].overrides)
    assert hexagon.scenario.shape == "hexagon" and hexagon.scenario.shape_choices is None


def test_residual_ramp_and_env_options():
    ramp = get_arm("residual_ramp")
    assert ramp.env_kwargs() == {"residual": True, "residual_scale": 0.3}
    # the ramp is in absolute timesteps (issue 18 item 6): the same at any budget
    length = ramp.scale_ramp[1]
    assert ramp.scale_at(0) == 0.3 and ramp.scale_at(length) == 1.0 and ramp.scale_at(10 * length) == 1.0
    assert ramp.scale_at(length // 2) == pytest.approx(0.65)
    assert get_arm("residual").critic_warmup == 50_000  # timesteps, not a fraction of the budget
    assert ARMS["ppo"].env_kwargs() == {"residual": False}


def test_zero_initialised_residual_is_the_controller_bit_for_bit():
    pytest.importorskip("stable_baselines3")
    import torch
    from stable_baselines3 import PPO

    from agents.bench.residual import zero_action_mean
    from agents.sb3 import SwarmVecEnv
    from baselines.policies import ZeroPolicy
    from baselines.rollout import rollout

    torch.set_num_threads(1)
    kwargs = {"num_robots": 4, "radius": 20.0, "max_cycles": 30, "residual": True, "residual_scale": 1.0}
    vec = SwarmVecEnv(1, "convergence", seed=0, **kwargs)
    model = PPO("MlpPolicy", vec, n_steps=8, batch_size=32, seed=0, device="cpu")
    zero_action_mean(model)
    core_a, core_b = make_core("convergence", 2, **kwargs), make_core("convergence", 2, **kwargs)
    learnt = rollout(core_a, model, seeds=[3, 4])
    controller = rollout(core_b, ZeroPolicy(core_b), seeds=[3, 4])
    assert learnt == controller


def test_iqm_and_bootstrap_on_known_scores():
    runs = np.arange(1.0, 9.0)  # IQM of 1..8 = mean of 3, 4, 5, 6
    assert iqm(runs) == pytest.approx(4.5)
    point, (lo, hi) = iqm_interval(runs)
    assert point == pytest.approx(4.5) and lo < 4.5 < hi and lo >= 1.0 and hi <= 8.0
    assert iqm_interval(runs) == iqm_interval(runs)  # a fixed random state: reproducible
    same = np.full((5, 3), 0.7)
    assert iqm_interval(same) == (pytest.approx(0.7), (pytest.approx(0.7), pytest.approx(0.7)))


def test_normalise_and_profile_on_known_scores():
    scores = np.array([[0.5, 1.0], [0.75, 0.5]])
    norm = normalise(scores, controller=np.array([0.5, 0.5]))
    assert norm.tolist() == [[0.0, 1.0], [0.5, 0.0]]
    with pytest.raises(ValueError, match="no room"):
        normalise(scores, np.array([1.0, 0.5]))
    taus, prof, (lo, hi) = performance_profile(norm, taus=[-0.5, 0.25, 0.75])
    assert prof.tolist() == [1.0, 0.5, 0.25]
    assert np.all(lo <= prof) and np.all(prof <= hi)
    assert first_budget_at_least([1, 2, 3], [0.1, 0.5, 0.9], 0.5) == 2
    assert first_budget_at_least([1, 2, 3], [0.1, 0.5, 0.9], 0.5, strict=True) == 3
    assert first_budget_at_least([1], [0.1], 0.5) is None


def test_bad_score_matrices_raise():
    with pytest.raises(ValueError, match="finite"):
        iqm([0.1, np.nan])
    with pytest.raises(ValueError, match="non-empty"):
        iqm(np.zeros((0, 2)))


#: ``swarm-env bench ARGV`` with chatter's held-out episodes cut to 400 steps (20 s of its 100 s)
#: and scored by the same WindowInside over their second half (its last 50 s do not fit in 20 s):
#: evaluation is most of the quick run's time, and what the smoke run checks (the units train,
#: evaluate, report and resume) does not depend on the episode's length
QUICK_SHORT_EPISODES = """
import dataclasses, sys
from agents.bench import tasks
chatter = tasks.TASKS["chatter"]
cases = tuple(dataclasses.replace(c, overrides={**c.overrides, "max_cycles": 400}) for c in chatter.cases())
tasks.TASKS["chatter"] = dataclasses.replace(chatter, eval_cases=cases, make_score=tasks._second_half)
from agents.cli import main
sys.exit(main(["bench", *sys.argv[1:]]))
"""


@pytest.mark.expensive  # v1 is frozen; v2's quick run (test_bench_v2.py) is the CI smoke run
def test_bench_quick_runs_end_to_end(tmp_path):
    pytest.importorskip("stable_baselines3")
    out, runs = tmp_path / "report", tmp_path / "runs"
    cmd = [
        sys.executable,
        "-c",
        QUICK_SHORT_EPISODES,
        "--protocol",
        "1",
        "--quick",
        "--workers",
        "1",
        "--runs",
        str(runs),
        "--out",
        str(out),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    results = json.loads((out / "results.json").read_text())
    chatter = results["tasks"]["chatter"]
    assert 0.0 <= chatter["controller"]["score"] <= 1.0
    assert set(chatter["arms"]) == {"ppo", "ppo_blind", "residual"}
    bar = chatter["scripted"]["go_and_stop"]  # the scripted bar: evaluated once, like the controller
    assert 0.0 <= bar["score"] <= 1.0 and set(bar["learners"]) == {"ppo", "ppo_blind", "residual"}
    assert all(cell["seeds"] == 1 for cell in chatter["arms"]["ppo"].values())
    md = (out / "results.md").read_text()
    assert "| chatter |" in md and "swarm-env bench --protocol 1 --quick" in md
    assert (out / "learning_curves.png").stat().st_size > 0
    # a unit folder is a run agents.runs.resolve understands: its own scenario, residual flag and scale
    from agents.runs.resolve import resolve

    unit = runs / "chatter" / "residual" / "s0"
    resolved = resolve(unit)
    assert resolved.scenario == "bench_chatter" and resolved.model_path.name == "model.zip"
    assert resolved.env_kwargs["residual"] is True and resolved.env_kwargs["residual_scale"] == 1.0
    # a rerun resumes: nothing left to train, the same evaluations
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0
    assert json.loads((out / "results.json").read_text())["tasks"] == results["tasks"]


def test_bench_bad_arguments_are_one_line_errors():
    proc = subprocess.run(
        [sys.executable, "-m", "agents.cli", "bench", "--quick", "--tasks", "chater"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "did you mean 'chatter'" in proc.stderr


def test_main_run_and_ablation_seed_their_models_apart():
    """Settings chosen by the ablation are reported on fresh seeds: the main run's seed s
    initialises and explores with another backend seed than the ablation's s."""
    from agents.bench.protocol import ABLATION_WORLD_SEED_BASE, Unit, model_seed

    main = {model_seed(Unit("chatter", "residual_explore", s)) for s in range(5)}
    ablation = {
        model_seed(Unit("chatter", "residual_explore", s, world_seed_base=ABLATION_WORLD_SEED_BASE))
        for s in range(5)
    }
    assert len(main) == 5 and not main & ablation


def test_no_unit_starts_after_the_time_limit(tmp_path, capsys):
    from agents.bench.cli import _run_units, build_parser, plan_units
    from agents.bench.protocol import Unit, archive_path

    unit = Unit("chatter", "controller", 0, (0,), (100_000,))
    past = time.time() - 1.0  # --time-limit already reached: nothing starts, nothing is archived
    assert _run_units([unit], tmp_path / "runs", tmp_path / "out", workers=1, deadline=past) == []
    assert not archive_path(tmp_path / "out", unit).exists()
    assert "--time-limit reached, 1 units not started" in capsys.readouterr().out
    with pytest.raises(ValueError, match="--time-limit must be > 0 minutes, got -1.0"):
        plan_units(build_parser().parse_args(["--time-limit", "-1"]))


def test_generalize_trains_on_swarm_sizes_drawn_per_world(tmp_path):
    # the SB3 arms train generalize on 20, 30 and 40 robots in one SwarmVecEnv (num_robots_choices)
    pytest.importorskip("stable_baselines3")
    from agents.bench.protocol import PPOSettings, Unit, run_unit, train_args
    from agents.sb3.vecenv import SwarmVecEnv

    task, arm = get_task("generalize"), get_arm("ppo")
    args = train_args(Unit("generalize", "ppo", 0), task, arm, tmp_path, 300_000)
    vec = SwarmVecEnv(8, task.scenario, seed=0, num_robots_choices=(20, 30, 40))
    assert (
        vec.sizes == [20, 30, 40] and args.batch_size * 8 == 128 * vec.num_envs
    )  # 8 minibatches of the rollout
    unit = Unit("generalize", "residual", 0, (2_048,), (100_000,), PPOSettings(num_worlds=3, n_steps=32))
    (record,) = run_unit(unit, tmp_path / "runs")
    assert record["timesteps"] >= 2_048 and len(record["cases"]) == len(task.cases())
    assert 0.0 <= record["score"] <= 1.0
