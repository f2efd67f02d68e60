"""Throughput of the batched core: the paper's controller plus one world step.

What is timed, per step and for all E worlds at once:
``swarm_env.controller.potential_field_force`` (F_a + F_r + F_m, eqs. 8/45, 9, 10; no obstacles)
followed by one ``World.step`` (limits, semi-implicit Euler, target and contour update), at
N = 30 robots, K = 256 contour samples, float64, for E = 1, 64 and 1024 worlds. Robots start
uniformly in a box around the shape, so some are inside and some outside.

Each figure is the median of several timed runs. Beside it, an equal-work pure-numpy reference
kernel is timed in the same process, its runs alternating with the core's: the same (E, N, K) offsets, one sqrt and one exp per
robot-sample pair, the (E, N, N) member repulsion and an Euler update, written the
straightforward way. ``ratio`` = core throughput / reference throughput.

Targets (one core): >= 100,000 robot-steps/s at E = 1024 and >= 30,000 at E = 1.

Run: ``python benchmarks/core.py`` (``--help`` for options). The process pins itself to one
CPU unless ``--no-pin`` is given; environment variables (e.g. OPENBLAS_CORETYPE) are left as
they are.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time

import numpy as np

from swarm_env.controller import potential_field_force
from swarm_env.scenarios import make_scenario
from swarm_env.world import World

N_ROBOTS = 30
N_SAMPLES = 256
TARGETS = {1: 30_000, 1024: 100_000}


def make_core(num_worlds: int, seed: int = 0):
    """A convergence-case world batch at N = 30, K = 256 and a step function for it."""
    sc = make_scenario("convergence", num_robots=N_ROBOTS, num_contour_points=N_SAMPLES)
    world = World(sc.world_config(), num_worlds)
    rng = np.random.default_rng(seed)
    world.reset(rng.uniform(-150.0, 150.0, (num_worlds, N_ROBOTS, 2)))
    params, variants = sc.params, sc.variants

    def step() -> None:
        world.step(potential_field_force(world, params, variants))

    return world, step


def make_reference(num_worlds: int, seed: int = 0):
    """Equal-work pure-numpy kernel: one sqrt and one exp per (robot, sample) and (robot, robot)
    pair, weighted sums over the samples and the robots, then an Euler update."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-150.0, 150.0, (num_worlds, N_ROBOTS, 2))
    vel = np.zeros_like(pos)
    world, _ = make_core(num_worlds)  # only to borrow the same contour samples
    z = world.contour_points.copy()  # (E, K, 2)
    w = world.contour_weights.copy()  # (E, K)
    beta, beta_m, k_m, dt, m, b = 0.1, 0.05, 15.0, 0.05, 3.0, 5.0

    def step() -> None:
        nonlocal pos, vel
        dx = z[:, None, :, 0] - pos[:, :, None, 0]  # (E, N, K)
        dy = z[:, None, :, 1] - pos[:, :, None, 1]
        d = np.sqrt(dx * dx + dy * dy)
        c = w[:, None, :] * np.exp(-beta * d) / d
        f = np.stack([(c * dx).sum(-1), (c * dy).sum(-1)], -1)
        mx = pos[:, :, None, 0] - pos[:, None, :, 0]  # (E, N, N)
        my = pos[:, :, None, 1] - pos[:, None, :, 1]
        dm = np.sqrt(mx * mx + my * my)
        dm[:, np.arange(N_ROBOTS), np.arange(N_ROBOTS)] = np.inf
        cm = k_m * np.exp(-beta_m * dm) / dm
        f = f + np.stack([(cm * mx).sum(-1), (cm * my).sum(-1)], -1)
        vel = vel + dt * (f - b * vel) / m
        pos = pos + dt * vel

    return step


def time_interleaved(steps: dict, min_time: float, repeats: int) -> dict[str, float]:
    """Median seconds per step of each callable over ``repeats`` runs of at least ``min_time``
    seconds each; the callables' runs alternate, so a change in machine load hits both alike."""
    counts = {}
    for name, step in steps.items():
        step()  # warm up
        t0 = time.perf_counter()
        step()
        counts[name] = max(2, int(min_time / max(time.perf_counter() - t0, 1e-6)))
    runs: dict[str, list[float]] = {name: [] for name in steps}
    for _ in range(repeats):
        for name, step in steps.items():
            n = counts[name]
            t0 = time.perf_counter()
            for _ in range(n):
                step()
            runs[name].append((time.perf_counter() - t0) / n)
    return {name: statistics.median(r) for name, r in runs.items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--worlds", type=int, nargs="+", default=[1, 64, 1024], help="batch sizes E")
    parser.add_argument("--repeats", type=int, default=7, help="timed runs per figure (median)")
    parser.add_argument("--min-time", type=float, default=0.3, help="seconds per timed run")
    parser.add_argument("--no-pin", action="store_true", help="do not pin the process to one CPU")
    parser.add_argument("--check", action="store_true", help="exit 1 if a target is missed")
    parser.add_argument("--out", default=None, help="also write the rows as JSON (docs/speed/core.json)")
    args = parser.parse_args(argv)
    from doc_tables import machine_start, write_result

    started = machine_start()

    pinned = "no"
    if not args.no_pin and hasattr(os, "sched_setaffinity"):
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        pinned = f"cpu {cpu}"
    print(
        f"core benchmark: N = {N_ROBOTS}, K = {N_SAMPLES}, float64; python {platform.python_version()}, "
        f"numpy {np.__version__}; pinned: {pinned}; "
        f"OPENBLAS_CORETYPE={os.environ.get('OPENBLAS_CORETYPE', '(unset)')}"
    )
    print(f"median of {args.repeats} runs of >= {args.min_time:.2f} s each\n")
    header = (
        f"{'E':>5} {'robots':>7} {'ms/step':>9} {'robot-steps/s':>14} {'reference':>12} {'ratio':>6}  target"
    )
    print(header)
    print("-" * len(header))
    missed = False
    rows = []
    for E in args.worlds:
        _, step = make_core(E)
        timed = time_interleaved({"core": step, "reference": make_reference(E)}, args.min_time, args.repeats)
        t_core, t_ref = timed["core"], timed["reference"]
        rate, ref_rate = E * N_ROBOTS / t_core, E * N_ROBOTS / t_ref
        target = TARGETS.get(E)
        verdict = ""
        if target is not None:
            ok = rate >= target
            missed |= not ok
            verdict = f">= {target:,}: {'met' if ok else 'MISSED'}"
        print(
            f"{E:>5} {E * N_ROBOTS:>7} {t_core * 1e3:>9.3f} {rate:>14,.0f} {ref_rate:>12,.0f} "
            f"{rate / ref_rate:>6.2f}  {verdict}"
        )
        rows.append({"E": E, "rate": rate, "reference": ref_rate, "target": target})
    if args.out:
        argv_used = sys.argv[1:] if argv is None else argv
        settings = {"robots": N_ROBOTS, "samples": N_SAMPLES, "repeats": args.repeats, "pinned": pinned}
        write_result(args.out, __file__, argv_used, started, settings=settings, rows=rows)
    return 1 if (args.check and missed) else 0


if __name__ == "__main__":
    sys.exit(main())
