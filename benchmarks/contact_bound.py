"""How deep solid robot bodies interpenetrate (issue 17's 5 %-of-the-diameter bound).

    python benchmarks/contact_bound.py [--trap-seeds 3] [--seed-start 9000000]

Prints the deepest robot-robot overlap over 400 steps of 60 robots driven at full thrust into a
corner (the case of ``tests/swarm_env/test_contacts.py``), and ``max_robot_penetration`` of the
controller (``potential-field``) on ``bench_trap`` for held-out seeds. Run it with PYTHONPATH on
another checkout (e.g. ``git worktree add /tmp/ref 0c2c77d``) for a reference.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.append(str(Path(__file__).resolve().parent.parent))

from baselines.evaluate import EVAL_SEED_START, evaluate  # noqa: E402
from swarm_env.world import World, WorldConfig  # noqa: E402

SQUARE = ((0.0, ((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0))),)


def _rect(x0: float, x1: float, y0: float, y1: float) -> tuple:
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def corner_crowd() -> tuple[World, np.ndarray]:
    """The corner crowd: 60 robots on a grid, solid contacts, an L of walls with its corner at
    (20, 20), and the full thrust (1, 60, 2) that drives them into it."""
    walls = (_rect(-30, 30, 20, 24), _rect(20, 24, -30, 24))
    w = World(WorldConfig(num_robots=60, shapes=SQUARE, obstacles=walls, contacts="solid"), 1)
    grid = np.stack(np.meshgrid(np.arange(10) * 2.0 - 15, np.arange(6) * 2.0 - 10), -1).reshape(1, 60, 2)
    w.reset(grid)
    u = np.broadcast_to(np.array([1.0, 1.0]) / np.sqrt(2.0) * w.config.robot.max_force, (1, 60, 2)).copy()
    return w, u


def crowd(steps: int = 400) -> tuple[float, float, float]:
    """(deepest robot overlap, deepest obstacle depth, body radius) of the corner crowd."""
    w, u = corner_crowd()
    robot = obstacle = 0.0
    for _ in range(steps):
        w.step(u)
        robot = max(robot, float(w.robot_penetration[0]))
        obstacle = max(obstacle, float(w.obstacle_penetration[0]))
    return robot, obstacle, w.config.robot.body_radius


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trap-seeds", type=int, default=3, help="bench_trap controller episodes")
    parser.add_argument("--seed-start", type=int, default=EVAL_SEED_START, help="first bench_trap seed")
    args = parser.parse_args()
    t = time.process_time()
    robot, obstacle, r = crowd()
    print(
        f"corner crowd (60 robots, full thrust, 400 steps): deepest robot overlap {robot:.4f} m "
        f"= {robot / (2 * r):.2%} of the diameter; deepest in a wall {obstacle:.2e} m ({time.process_time() - t:.1f} s)"
    )
    seeds = range(args.seed_start, args.seed_start + args.trap_seeds)
    res = evaluate("potential-field", "bench_trap", seeds=seeds, progress=False)
    pens = [float(s["max_robot_penetration"]) for s in res.per_seed]
    obs = [float(s["max_obstacle_penetration"]) for s in res.per_seed]
    print(
        f"bench_trap, potential-field, seeds {seeds.start}..{seeds.stop - 1}: max_robot_penetration "
        f"{max(pens):.4f} m = {max(pens) / (2 * r):.2%} of the diameter (per seed {[round(p, 4) for p in pens]}); "
        f"max_obstacle_penetration {max(obs):.2e} m"
    )


if __name__ == "__main__":
    main()
