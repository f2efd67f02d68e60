"""CPU time of the solid-contact solver in a jam: ``bench_trap`` with the paper's controller,
8 worlds, the steps 400-800 of the held-out seeds 100000.. (the swarm pressed into the cup:
many robot-robot and obstacle contacts every sub-step).

    python benchmarks/contacts_speed.py [--worlds 8] [--steps 400]

Prints the CPU milliseconds per step (``World.step`` and the rest of the core's step) and a
digest of every step's positions and velocities (bytes): the same digest on two checkouts means
the same physics bit for bit, e.g. ``farm-bench --vs 'env PYTHONPATH=/tmp/ref python
benchmarks/contacts_speed.py' -- python benchmarks/contacts_speed.py``.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def main(argv: list[str] | None = None) -> int:
    from agents.bench.arms import get_arm
    from agents.bench.protocol import env_kwargs_for
    from agents.bench.tasks import get_task
    from baselines.rollout import make_core

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--worlds", type=int, default=8)
    p.add_argument("--steps", type=int, default=400, help="steps timed, after as many to reach the jam")
    args = p.parse_args(argv)
    task, arm = get_task("trap"), get_arm("controller")
    core = make_core(task.scenario, num_worlds=args.worlds, **env_kwargs_for(task, arm))
    core.reset(seeds=[100_000 + i for i in range(args.worlds)])
    zero = np.zeros((args.worlds, core.num_robots, 2), np.float32)  # a zero residual: the controller
    digest = hashlib.sha256()
    for _ in range(args.steps):
        core.step(zero)
    t0 = time.process_time()
    for _ in range(args.steps):
        core.step(zero)
        digest.update(core.world.positions.tobytes())
        digest.update(core.world.velocities.tobytes())
    ms = 1000.0 * (time.process_time() - t0) / args.steps
    print(
        f"trap jam, {args.worlds} worlds x {core.num_robots} robots: {ms:.2f} CPU ms/step; digest {digest.hexdigest()[:16]}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
