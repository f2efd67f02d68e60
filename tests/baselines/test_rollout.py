"""baselines.rollout: the one loop; a row equals the single env's episode with that seed."""

from __future__ import annotations

import numpy as np
import pytest

from baselines import PotentialFieldPolicy
from baselines.rollout import make_core, rollout
from swarm_env import formation_v1

CASE = {"num_robots": 6, "radius": 20.0, "max_cycles": 60}


def _single_env_metrics(seed: int) -> tuple[dict, float]:
    env = formation_v1.parallel_env(scenario="convergence", **CASE)
    policy = PotentialFieldPolicy(env)
    obs, _ = env.reset(seed=seed)
    total = 0.0
    while env.agents:
        obs, rewards, *_ = env.step(policy(obs))
        total += float(np.mean(list(rewards.values())))
    return env.unwrapped.metrics(), total


def test_rows_equal_single_env_episodes():
    core = make_core("convergence", num_worlds=3, **CASE)
    rows = rollout(core, PotentialFieldPolicy(core), seeds=[5, 6, 7])
    assert [r["seed"] for r in rows] == [5, 6, 7]
    for row in rows:
        metrics, total = _single_env_metrics(row["seed"])
        for name, value in metrics.items():
            assert row[name] == value, name
        assert row["mean_return"] == pytest.approx(total, rel=1e-12)


class _CountSteps:
    """Counts the steps each world was active for and checks the arrays it may read."""

    def start(self, core):
        self.steps = np.zeros(core.num_worlds, dtype=int)
        self.started_at = core.world.time.copy()

    def step(self, core, active):
        self.steps += active

    def finish(self, core, world):
        return {"active_steps": int(self.steps[world]), "t0": float(self.started_at[world])}


def test_recorder_sees_each_world_until_its_own_end():
    core = make_core("convergence", num_worlds=2, **CASE)
    rows = rollout(core, PotentialFieldPolicy(core), seeds=[0, 1], recorders=[_CountSteps()])
    for row in rows:
        assert row["active_steps"] == CASE["max_cycles"]
        assert row["t0"] == 0.0
        assert row["time"] == pytest.approx(CASE["max_cycles"] * 0.05)


def test_bad_seeds_raise():
    core = make_core("convergence", num_worlds=2, **CASE)
    with pytest.raises(ValueError, match="one seed per world"):
        rollout(core, PotentialFieldPolicy(core), seeds=[0])
    with pytest.raises(ValueError, match="integers"):
        rollout(core, PotentialFieldPolicy(core), seeds=[0, 1.5])
