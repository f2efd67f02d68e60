"""Contacts v2 (issue 32): the cost and the bounds of the solid contacts, against no contacts.

    python benchmarks/contacts_v2.py [--steps 250] [--repeats 2]

Prints, measured in the same run (A B A B, medians of CPU time):
- bench_trap with the paper's controller (8 worlds, the jam of steps 400-600): CPU ms per
  ``World.step`` with ``contacts="solid"`` and with ``"none"`` (the same states), their ratio
  (issue 32's target: <= 1.3);
- the 60-robot corner jam of ``tests/swarm_env/test_contacts.py`` (full thrust): ms per step
  solid vs none and the ratio (target: <= 3), the deepest robot overlap (share of a diameter,
  target <= 2 %) and the deepest body in a wall (share of r, target <= 1 %).
"""

from __future__ import annotations

import argparse
import copy
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from contact_bound import corner_crowd  # noqa: E402  (this folder: sys.path[0] of a script)

from swarm_env.world import World  # noqa: E402


def _time_steps(world: World, forces: list[np.ndarray]) -> float:
    """CPU ms per step of ``world`` (a copy) driven by the recorded forces."""
    w = copy.deepcopy(world)
    t = time.process_time()
    for u in forces:
        w.step(u)
    return 1000.0 * (time.process_time() - t) / len(forces)


def _with_contacts(world: World, mode: str) -> World:
    w = copy.deepcopy(world)
    w.config = copy.copy(w.config)
    object.__setattr__(w.config, "contacts", mode)
    return w


def trap(steps: int, repeats: int) -> tuple[float, float]:
    from agents.bench.arms import get_arm
    from agents.bench.protocol import env_kwargs_for
    from agents.bench.tasks import get_task
    from baselines.rollout import make_core

    task, arm = get_task("trap"), get_arm("controller")
    core = make_core(task.scenario, num_worlds=8, **env_kwargs_for(task, arm))
    core.reset(seeds=[100_000 + i for i in range(8)])
    zero = np.zeros((8, core.num_robots, 2), np.float32)
    for _ in range(400):
        core.step(zero)
    start = copy.deepcopy(core.world)
    forces = []
    for _ in range(steps):  # the controller's forces along the solid run, replayed on both
        forces.append(np.asarray(core.applied_force(zero), dtype=np.float64).copy())
        core.step(zero)
    return _ab(start, forces, repeats)


def _ab(start: World, forces: list[np.ndarray], repeats: int) -> tuple[float, float]:
    solid, none = [], []
    for _ in range(repeats):
        solid.append(_time_steps(_with_contacts(start, "solid"), forces))
        none.append(_time_steps(_with_contacts(start, "none"), forces))
    return statistics.median(solid), statistics.median(none)


def corner(steps: int, repeats: int) -> tuple[float, float, float, float]:
    w, u = corner_crowd()  # contact_bound's crowd: the same 60 robots, walls and thrust
    robot = obstacle = 0.0
    for _ in range(150):  # the crowd reaches the corner
        w.step(u)
    start = copy.deepcopy(w)
    for _ in range(steps):
        w.step(u)
        robot = max(robot, float(w.robot_penetration[0]))
        obstacle = max(obstacle, float(w.obstacle_penetration[0]))
    solid, none = _ab(start, [u] * steps, repeats)
    r = w.config.robot.body_radius
    return solid, none, robot / (2 * r), obstacle / r


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=100)
    p.add_argument("--repeats", type=int, default=2)
    args = p.parse_args(argv)
    s, n = trap(args.steps, args.repeats)
    print(
        f"bench_trap jam, 8 worlds: solid {s:.2f} ms/step, none {n:.2f} ms/step, ratio {s / n:.2f} (target <= 1.3)"
    )
    s, n, robot, wall = corner(args.steps, args.repeats)
    print(
        f"corner jam, 60 robots: solid {s:.2f} ms/step, none {n:.2f} ms/step, ratio {s / n:.2f} (target <= 3); "
        f"deepest robot overlap {robot:.2%} of a diameter (target <= 2%), deepest in a wall {wall:.2e} r (target <= 1%)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
