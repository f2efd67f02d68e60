"""The safety filter through FormationBench's evaluate and the training front ends (issue 35)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from agents.bench import evaluate
from agents.bench.arms import ARMS, FILTERED_ARMS
from agents.bench.scores import WindowInside
from agents.bench.tasks import EvalCase, get_task
from baselines.policies import ZeroPolicy
from swarm_env.metrics import FILTER_METRICS

# the chatter task cut to 1 s (scored over all of it), so that an evaluation takes a moment
SHORT = replace(
    get_task("chatter"),
    eval_cases=(EvalCase("short", "bench_chatter", {"max_cycles": 20}),),
    make_score=lambda sc: WindowInside(0.0, sc.horizon),
)


class _Thrust:
    """Every robot at full thrust towards the shape's centre (a crowding policy)."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        to_centre = obs[:, 6:8]  # ObservationLayout's to_centre slice
        n = np.linalg.norm(to_centre, axis=-1, keepdims=True)
        return (to_centre / np.maximum(n, 1e-9)).astype(np.float32), state


def test_evaluate_scores_any_policy_filtered():
    plain = evaluate(_Thrust(), SHORT, seeds=[100_000])
    filtered = evaluate(_Thrust(), SHORT, seeds=[100_000], env_options={"safety_filter": True})
    assert not set(FILTER_METRICS) & set(plain)
    assert set(FILTER_METRICS) <= set(filtered) and set(FILTER_METRICS) <= set(filtered["episodes"][0])
    assert 0.0 <= filtered["filter_intervention_rate"] <= 1.0
    controller = evaluate(
        ZeroPolicy, SHORT, seeds=[100_000], residual=True, env_options={"safety_filter": True}
    )
    assert controller["filter_infeasible_rate"] == 0.0
    with pytest.raises(ValueError, match="safety filter options"):
        evaluate(_Thrust(), SHORT, seeds=[100_000], env_options={"safety_filter": True, "k_a": 2.0})


def test_filtered_arms_are_their_base_arm_filtered_at_evaluation():
    assert set(FILTERED_ARMS) == {"controller_filtered", "ppo_filtered", "residual_filtered"}
    for arm in FILTERED_ARMS.values():
        base = ARMS[arm.filtered_from]
        assert arm.env_kwargs() == base.env_kwargs()  # trained as the base arm (not filtered)
        assert arm.eval_env_options() == {"safety_filter": True} and base.eval_env_options() == {}


def test_the_sb3_vecenv_filters():
    pytest.importorskip("stable_baselines3")
    from agents.sb3 import SwarmVecEnv

    vec = SwarmVecEnv(num_worlds=1, scenario="convergence", num_robots=2, max_cycles=2, safety_filter=True)
    vec.reset()
    assert vec.get_attr("core")[0].safety_filter is not None
    vec.step(np.zeros((2, 2), np.float32))
    _, _, dones, infos = vec.step(np.zeros((2, 2), np.float32))
    assert dones.all() and set(FILTER_METRICS) <= set(infos[0]["metrics"])
