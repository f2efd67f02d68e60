"""The README's multi-process path: episodes in worker processes equal the same seeds run here."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

from baselines import PotentialFieldPolicy
from swarm_env import formation_v1


def episode(seed: int) -> dict:
    env = formation_v1.parallel_env("convergence", num_robots=4, max_cycles=30)
    obs, _ = env.reset(seed=seed)
    policy = PotentialFieldPolicy(env)
    while env.agents:
        obs, *_ = env.step(policy(obs))
    return env.unwrapped.metrics()


def test_worker_processes_reproduce_the_serial_episodes():
    with ProcessPoolExecutor(max_workers=2) as pool:
        parallel = list(pool.map(episode, range(4)))
    assert parallel == [episode(s) for s in range(4)]
    assert parallel[0] != parallel[1]  # the seeds matter
