"""Extending swarm_env from user code: a new scenario, a reward term and an observation term.

Run it: ``python docs/extending_example.py`` (docs/extending.md explains each step; a test,
tests/swarm_env/test_extending.py, runs this file).
"""

from __future__ import annotations

import numpy as np

from baselines import PotentialFieldPolicy
from swarm_env import formation_v1, terms
from swarm_env.scenarios import Layout, Scenario, derive, register
from swarm_env.step import StepView

# 1. Scenarios are data: derive one from a registered case, or build one from scratch.
register(derive("convergence", "pentagon_small", "12 robots into a pentagon of R = 60 m", shape="pentagon",
                radius=60.0, num_robots=12, horizon=60.0))  # fmt: skip
register(
    Scenario(
        name="ring_start",
        description="8 robots start inside a 40 m box at the origin; a triangle of R = 50 m",
        num_robots=8,
        shape="triangle",
        radius=50.0,
        layout=Layout("box", size=40.0),
        horizon=30.0,
    )
)


# 2. A reward term: fn(view) -> (E, N) per robot, unweighted; the env multiplies it by its weight.
#    ``view`` is the step's swarm_env.step.StepView (typed, read-only).
def crowding(view: StepView) -> np.ndarray:
    """-1 for every other robot closer than 20 m (``pairs.within``: each pair once, both paths)."""
    e, i, j, _ = view.pairs.within(20.0)
    count = np.zeros((view.num_worlds, view.num_robots))
    np.add.at(count, (e, i), 1.0)
    np.add.at(count, (e, j), 1.0)
    return -count


terms.register_reward_term("crowding", crowding, replace=True)


# 3. An observation term: fn(view) -> (E, N, size) in [-1, 1], appended after the built-in layout.
def episode_clock(view: StepView) -> np.ndarray:
    """The fraction of the horizon that has passed, the same for every robot of a world."""
    t = view.time / view.scenario.horizon  # (E,)
    return np.broadcast_to(t[:, None, None], (view.num_worlds, view.num_robots, 1))


terms.register_observation_term("clock", 1, episode_clock, replace=True)


def main() -> dict:
    """One episode of the paper's controller on the new scenario, with both terms enabled and
    without them: the same trajectories (the controller ignores rewards and the extra
    feature), rewards that differ by exactly 0.2 x crowding, one more observation feature."""
    weight = 0.2
    env = formation_v1.parallel_env(
        "pentagon_small", extra_rewards={"crowding": weight}, extra_observations=("clock",), max_cycles=600
    )
    base = formation_v1.parallel_env("pentagon_small", max_cycles=600)
    policy, base_policy = PotentialFieldPolicy(env), PotentialFieldPolicy(base)
    obs, _ = env.reset(seed=0)
    base_obs, _ = base.reset(seed=0)
    crowding_total, largest_gap = 0.0, 0.0
    while env.agents:
        obs, rewards, _, _, infos = env.step(policy(obs))
        base_obs, base_rewards, *_ = base.step(base_policy(base_obs))
        term = crowding(env.unwrapped.core.view)[0]  # the term at the new state, per robot
        crowding_total += float(term.sum())
        gap = np.array([rewards[a] - base_rewards[a] for a in rewards]) - weight * term
        largest_gap = max(largest_gap, float(np.abs(gap).max()))
    result = {
        "observation_size": env.observation_space("robot_0").shape[0],
        "base_observation_size": base.observation_space("robot_0").shape[0],
        "same_paths": bool(np.array_equal(env.unwrapped.positions, base.unwrapped.positions)),
        "crowding_total": crowding_total,
        "reward_minus_weighted_term_max_error": largest_gap,
        "clock_at_end": float(obs["robot_0"][-1]),
        "inside_fraction": infos["robot_0"]["metrics"]["inside_fraction"],
    }
    for key, value in result.items():
        print(f"{key}: {value}")
    return result


if __name__ == "__main__":
    main()
