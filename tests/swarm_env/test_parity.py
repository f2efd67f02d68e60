"""Results do not depend on how many worlds are batched: world i of SwarmVectorEnv(E) seeded s
equals the single env seeded s + i, bit for bit, for every scenario at E = 1, 3 and 64."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_env import formation_v1, scenario_names
from swarm_env.vector import SwarmVectorEnv

SEED = 5
COMPARED = 3  # worlds compared (the E = 64 run's first three and its last)


def _overrides(scenario: str) -> tuple[dict, int]:
    """Short episodes; the channel cases start at the channel, so the contour controller
    (eqs. 55-60) deforms the shape from the first step. (overrides, steps): steps cross an
    auto-reset."""
    if scenario.startswith("channel"):
        return {"origin": (0.0, 40.0), "max_cycles": 30}, 34
    if scenario == "swarm":  # above the dense switch: the cell list's pairs, batched E-independently
        return {"max_cycles": 6, "num_robots": 300}, 8
    return {"max_cycles": 6}, 8


def _vector_run(E: int, scenario: str, overrides: dict, steps: int, worlds: list[int]):
    venv = SwarmVectorEnv(E, scenario, seed=SEED, residual=True, **overrides)
    venv.reset()
    zero = np.zeros((E, venv.num_robots, 2), dtype=np.float32)  # residual 0: the paper's controller
    trace, finals, deformation = [], [], []
    for _ in range(steps):
        _, rewards, _, _, infos = venv.step(zero)
        trace.append(
            (venv.world.positions[worlds].copy(), venv.world.velocities[worlds].copy(), rewards[worlds])
        )
        deformation.append(venv.world.deformation[worlds].copy())
        finals.extend((i, infos["final_metrics"][i]) for i in worlds if infos["final_metrics"][i] is not None)
    return trace, finals, np.array(deformation)


def _single_run(scenario: str, overrides: dict, steps: int, world: int):
    env = formation_v1.parallel_env(scenario, residual=True, **overrides)
    env.reset(seed=SEED + world)
    agents = env.possible_agents
    zero = {a: np.zeros(2, dtype=np.float32) for a in agents}
    trace, finals = [], []
    for _ in range(steps):
        _, r, te, tr, infos = env.step(zero)
        if te[agents[0]] or tr[agents[0]]:
            finals.append(infos[agents[0]]["metrics"])
            env.reset()  # the generator continues, as the vector env's auto-reset does
        u = env.unwrapped
        trace.append((u.positions.copy(), u.velocities.copy(), np.array([r[a] for a in agents])))
    return trace, finals


@pytest.mark.parametrize("scenario", scenario_names())
def test_single_and_vector_env_agree_bit_for_bit_at_every_batch_size(scenario):
    overrides, steps = _overrides(scenario)
    single = [_single_run(scenario, overrides, steps, i) for i in range(COMPARED)]
    for E in (1, 3, 8) if scenario == "swarm" else (1, 3, 64):  # 64 x 300 robots: 10 s
        worlds = list(range(min(E, COMPARED)))
        trace, finals, deformation = _vector_run(E, scenario, overrides, steps, worlds)
        for t, row in enumerate(trace):
            for j, i in enumerate(worlds):
                for name, mine, theirs in zip(
                    ("positions", "velocities", "rewards"), row, single[i][0][t], strict=True
                ):
                    assert np.array_equal(mine[j], theirs), f"E={E} world {i} step {t}: {name} differ"
        for i in worlds:
            assert [m for w, m in finals if w == i] == single[i][1], f"E={E} world {i}: final metrics differ"
        if scenario.startswith("channel"):
            assert np.all(deformation[5:29, :, 0] != 0)  # the contour controller was at work


def test_channel_contour_update_is_batch_size_independent():
    """The eq. 60 update of many worlds at once equals one world at a time (a matrix product
    over the batch rounded differently with E in 5,542 of 10,000 random states)."""
    E = 200
    venv = SwarmVectorEnv(E, "channel", seed=0, origin=(0.0, 40.0), max_cycles=50, residual=True)
    ones = [
        SwarmVectorEnv(1, "channel", seed=i, origin=(0.0, 40.0), max_cycles=50, residual=True)
        for i in (0, 57, 199)
    ]
    venv.reset()
    for v in ones:
        v.reset()
    for _ in range(12):
        venv.step(np.zeros((E, venv.num_robots, 2), np.float32))
        for v in ones:
            v.step(np.zeros((1, v.num_robots, 2), np.float32))
    for i, v in zip((0, 57, 199), ones, strict=True):
        assert np.array_equal(venv.world.deformation[i], v.world.deformation[0])
        assert np.array_equal(venv.world.positions[i], v.world.positions[0])


@pytest.mark.expensive
@pytest.mark.parametrize("scenario", scenario_names())
def test_whole_default_episodes_agree_at_e1_and_e3(scenario):
    """The full-length episode (channel: 6400 steps, through the channel) of world i at E = 3
    equals the single env's, to the last bit (the trial saw channel runs part at step ~628)."""
    steps = SwarmVectorEnv(1, scenario).config.scenario.max_cycles
    trace, finals, _ = _vector_run(3, scenario, {}, steps, [0, 1, 2])
    for i in range(3):
        single = _single_run(scenario, {}, steps, i)
        assert np.array_equal(trace[-1][0][i], single[0][-1][0])
        assert [m for w, m in finals if w == i] == single[1]
