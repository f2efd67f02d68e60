"""agents.bench.evaluate: the documented example runs, batching changes no number, bad input raises.

The tests that check what evaluate does with an episode (not chatter's own numbers) run chatter
on short episodes (the ``short_chatter`` fixture, tests/agents/conftest.py)."""

from __future__ import annotations

import re

import numpy as np
import pytest

import agents.bench
from agents.bench.evaluate import rollout_cases
from agents.bench.tasks import get_task
from baselines.policies import ZeroPolicy
from baselines.rollout import make_core, rollout


def _example() -> str:
    """The indented block at the top of the module docstring (up to the first prose line)."""
    doc = __import__("sys").modules["agents.bench.evaluate"].__doc__
    lines = doc.splitlines()[2:]
    end = next(i for i, line in enumerate(lines) if line and not line.startswith("    "))
    return "\n".join(line[4:] for line in lines[:end]).strip()


def test_the_documented_example_runs(capsys, short_chatter):
    code = _example()
    assert len(code.splitlines()) <= 10
    exec(compile(code, "agents.bench.evaluate docstring", "exec"), {})
    first = capsys.readouterr().out.splitlines()[0]
    assert re.match(r"^\d\.\d{3} \(", first)  # score, then its interval over the 4 seeds


class Still:
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(obs), 2), np.float32), state


def test_result_has_score_interval_episodes_and_safety(short_chatter):
    out = agents.bench.evaluate(Still(), "chatter", seeds=[100_000, 100_001, 100_002], residual=True)
    assert 0.0 <= out["score"] <= 1.0 and out["n"] == 3 and len(out["episodes"]) == 3
    lo, hi = out["ci"]
    assert lo <= out["score"] <= hi
    for key in ("collisions", "obstacle_contacts", "min_separation"):
        assert out[key] is not None
    assert (
        agents.bench.evaluate(Still(), "chatter", seeds=[100_000, 100_001], residual=True)["ci"] is None
    )  # n < 3


def test_lockstep_cases_score_exactly_as_one_rollout_per_case():
    # generalize's cases differ in swarm size: one predict for all of them changes no number
    task = get_task("generalize")
    cases = [c for c in task.cases() if c.name in ("hexagon", "N=10")]
    seeds = [100_000, 100_001]
    kwargs = {"residual": True, "residual_scale": 1.0}
    cores = [make_core(c.scenario, num_worlds=2, **kwargs, **c.overrides) for c in cases]
    batched = rollout_cases(cores, Still(), seeds, [task.make_score(core.scenario) for core in cores])
    for case, rows in zip(cases, batched, strict=True):
        core = make_core(case.scenario, num_worlds=2, **kwargs, **case.overrides)
        alone = rollout(core, Still(), seeds, recorders=[task.make_score(core.scenario)])
        assert [r["score"] for r in rows] == [r["score"] for r in alone]
        assert [r["collisions"] for r in rows] == [r["collisions"] for r in alone]


def test_a_factory_policy_is_built_per_case(short_chatter):
    out = agents.bench.evaluate(ZeroPolicy, "chatter", seeds=[100_000], residual=True)
    same = agents.bench.evaluate(Still(), "chatter", seeds=[100_000], residual=True)
    assert out["score"] == same["score"]


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"task": "chater"}, ValueError, "did you mean 'chatter'"),
        ({"task": 3}, TypeError, "task must be"),
        ({"seeds": []}, ValueError, "at least one seed"),
        ({"seeds": [1.5]}, TypeError, "1.5"),
        ({"seeds": [1, 1]}, ValueError, "distinct"),
        ({"residual": "yes"}, TypeError, "residual must be True or False"),
        ({"residual_scale": 0.5}, ValueError, "needs residual=True"),
        ({"policy": object()}, TypeError, "policy must have predict"),
    ],
)
def test_bad_input_raises_naming_the_value(kwargs, error, match):
    args = {"policy": Still(), "task": "chatter", "seeds": [100_000], **kwargs}
    with pytest.raises(error, match=match):
        agents.bench.evaluate(args.pop("policy"), args.pop("task"), **args)


def test_wrong_action_shape_is_one_error():
    class Bad:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros((len(obs), 3)), state

    with pytest.raises(ValueError, match="shape"):
        agents.bench.evaluate(Bad(), "chatter", seeds=[100_000])


def test_evaluate_run_or_name_knows_the_scripted_names_and_refuses_the_rest(tmp_path, short_chatter):
    from agents.bench import evaluate_run_or_name

    out = evaluate_run_or_name("controller", "chatter", seeds=[100_000])
    assert out["score"] == agents.bench.evaluate(Still(), "chatter", seeds=[100_000], residual=True)["score"]
    with pytest.raises(FileNotFoundError, match="controller"):
        evaluate_run_or_name(str(tmp_path / "nothing"), "chatter")


def test_eval_record_is_what_the_report_reads(short_chatter):
    from agents.bench.evaluate import as_eval_record
    from agents.bench.report import _episode_stats

    out = agents.bench.evaluate(Still(), "chatter", seeds=[100_000, 100_001], residual=True)
    rec = as_eval_record(out)
    stats = _episode_stats(rec)
    assert stats["score"] == out["score"] and stats["episodes"] == 2
    assert stats["episode_scores"] == [e["score"] for e in out["episodes"]]


def test_env_options_reach_the_observation_and_anything_else_raises(short_chatter):
    """A policy trained blind (``ppo_blind``) is scored blind: its controller slice is zero."""
    seen = []

    class Spy(Still):
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            seen.append(np.abs(obs[:, -2:]).max())  # the layout's last slice: the controller's force
            return super().predict(obs, state, episode_start, deterministic)

    agents.bench.evaluate(Spy(), "chatter", seeds=[100_000], env_options={"observe_controller": False})
    assert max(seen) == 0.0
    seen.clear()
    agents.bench.evaluate(Spy(), "chatter", seeds=[100_000])
    assert max(seen) > 0.0
    with pytest.raises(ValueError, match="horizon"):
        agents.bench.evaluate(Still(), "chatter", seeds=[100_000], env_options={"horizon": 5.0})


def test_protocol_evaluations_record_contact_times_per_episode():
    """evals.jsonl (what the report's "safely" targets read) holds contact *times*, not onsets alone."""
    from agents.bench.protocol import evaluate_policy_on_task
    from agents.bench.tasks import get_task
    from baselines.policies import ZeroPolicy

    rec = evaluate_policy_on_task(
        get_task("trap"), agents.bench.arms.get_arm("controller"), ZeroPolicy, seeds=[100_000]
    )
    (episode,) = rec["cases"]["default"]["episodes"]
    assert {"contact_time", "obstacle_contact_time", "contact_share", "base_score", "collisions"} <= set(
        episode
    )
    assert episode["contact_time"] > 0.0  # the controller jams in the cup
