"""Throughput of the formation env: PettingZoo dict API, the vector env, and MPE2 for scale.

    .venv/bin/python benchmarks/env.py                 # N = 3, 10, 30, 100; about 2-4 minutes
    .venv/bin/python benchmarks/env.py --ns 30 --quick # one N, fewer repeats
    .venv/bin/python benchmarks/env.py --breakdown     # also time each phase of a step at N = 30

What is timed (the median of ``--repeats`` runs, each of at least ``--seconds`` or a fixed
number of steps):

| column        | what                                                                          |
|---------------|-------------------------------------------------------------------------------|
| api env/s     | ``formation_v1.parallel_env("convergence", num_robots=N)``: env.step(dict) per |
|               | second with random actions (E = 1; resets at episode end are included)         |
| api agent/s   | the same times N                                                              |
| vec64 agent/s | ``SwarmVectorEnv(64, "convergence")``: robots stepped per second (E N / t)     |
| vec1024 ag/s  | the same with E = 1024 (few timed steps: one step takes ~0.1-3 s)              |
| spread env/s  | mpe2 ``simple_spread_v4.parallel_env(N=N, continuous_actions=True)``           |
| formation env/s | mpe2 ``simple_formation_v2.parallel_env(N=N, continuous_actions=True)``      |
| ratio         | api env/s over the MPE2 env's                                                 |

The peers are pinned in benchmarks/requirements.txt (mpe2 1.2.0; it needs pygame-ce, which
replaces the viz extra's pygame, so install them in a separate virtualenv).

Random actions are drawn before the timing (a pool cycled through), for every env alike. The
process is pinned to one CPU and BLAS/OpenMP to one thread (``--all-cores`` turns pinning off),
and the clock is the process's CPU time (``time.process_time``), so that other jobs sharing the
machine do not count against us (``--wall`` uses the wall clock), because the targets are per
core: >= 1,000 env-steps/s at N = 30 through the PettingZoo API and
>= 200,000 agent-steps/s through the vector env at E = 1024.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

from swarm_env import formation_v1  # noqa: E402
from swarm_env.overrides import add_set_argument, parse_overrides  # noqa: E402
from swarm_env.vector import SwarmVectorEnv  # noqa: E402

SCENARIO = "convergence"
OVERRIDES: dict = {}  # --set key=value, e.g. num_contour_points=256 (the core benchmark's K)
POOL = 32  # random action sets cycled through
clock = time.process_time  # CPU seconds of this process (single-threaded); --wall: perf_counter


def _median_rate(run_once, repeats: int) -> float:
    """Median over ``repeats`` of steps/s, ``run_once() -> (steps, seconds)``."""
    rates = []
    for _ in range(repeats):
        steps, seconds = run_once()
        rates.append(steps / seconds)
    return statistics.median(rates)


def _dict_api_runner(env, seconds: float, seed: int = 0):
    """A run_once for a PettingZoo parallel env: step with pooled random dict actions."""
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    agents = list(env.possible_agents)
    space = env.action_space(agents[0])
    pool = [{a: rng.uniform(space.low, space.high).astype(space.dtype) for a in agents} for _ in range(POOL)]
    state = {"i": 0}

    def run_once():
        steps, start = 0, clock()
        while True:
            for _ in range(20):
                if not env.agents:
                    env.reset()
                actions = pool[state["i"] % POOL]
                state["i"] += 1
                if len(env.agents) != len(agents):  # MPE agents never leave early; ours neither
                    actions = {a: actions[a] for a in env.agents}
                env.step(actions)
                steps += 1
            elapsed = clock() - start
            if elapsed >= seconds:
                return steps, elapsed

    run_once()  # warm up (first reset, caches, page faults)
    return run_once


def _vector_runner(num_worlds: int, num_robots: int, steps: int, seconds: float, seed: int = 0):
    venv = SwarmVectorEnv(num_worlds, SCENARIO, seed=seed, num_robots=num_robots, **OVERRIDES)
    venv.reset()
    rng = np.random.default_rng(seed)
    pool = [rng.uniform(-1, 1, (num_worlds, num_robots, 2)).astype(np.float32) for _ in range(4)]
    state = {"i": 0}

    def run_once():
        done, start = 0, clock()
        while True:
            venv.step(pool[state["i"] % len(pool)])
            state["i"] += 1
            done += 1
            elapsed = clock() - start
            if done >= steps and elapsed >= seconds:
                return done * num_worlds * num_robots, elapsed

    venv.step(pool[0])  # warm up
    return run_once


def _mpe_envs(n: int):
    """{name: constructor} of the MPE2 parallel envs at N agents (empty without mpe2).

    mpe2 1.2.0 (pinned in benchmarks/requirements.txt) renamed simple_spread_v3 to
    simple_spread_v4 and simple_formation_v1 to simple_formation_v2."""
    try:
        from mpe2 import simple_formation_v2, simple_spread_v4
    except ImportError as err:
        print(
            f"  mpe2 comparison skipped ({err}; pip install -r benchmarks/requirements.txt)", file=sys.stderr
        )
        return {}
    return {
        "spread": lambda: simple_spread_v4.parallel_env(N=n, continuous_actions=True, max_cycles=10**9),
        "formation": lambda: simple_formation_v2.parallel_env(N=n, continuous_actions=True, max_cycles=10**9),
    }


def breakdown(num_robots: int = 30, repeats: int = 7, calls: int = 200) -> None:
    """Median microseconds per call of each phase of one PettingZoo step (E = 1)."""
    from swarm_env import geometry
    from swarm_env.controller import potential_field_force

    env = formation_v1.parallel_env(SCENARIO, num_robots=num_robots)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(50):  # leave the start layout
        env.step({a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents})
    core, w = env.unwrapped.core, env.unwrapped.core.world
    sc = core.scenario
    actions = {a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents}
    batch = rng.uniform(-1, 1, (1, num_robots, 2))
    pos, vel = w.positions.copy(), w.velocities.copy()

    def restore():
        w.positions, w.velocities = pos.copy(), vel.copy()

    phases = {
        "env.step (all)": lambda: env.step(actions),
        "core.step (no dicts)": lambda: core.step(batch),
        "controller (forces.py, controller.py)": lambda: potential_field_force(w, sc.params, sc.variants),
        "world.step (world.py)": lambda: w.step(batch * core.max_force),
        "nearest_on_contour (geometry.py)": lambda: geometry.nearest_on_contour(
            w.positions, w.contour_vertices
        ),
        "observations (observations.py)": core.observations,
        "joint quantities (incl. controller)": core._compute_joint,
        "metrics.summary": lambda: core.metrics.summary(0),
    }
    print(
        f"\nbreakdown at N = {num_robots}, K = {w.contour_points.shape[1]} contour samples (median us/call)"
    )
    for name, fn in phases.items():
        samples = []
        for _ in range(repeats):
            restore()
            start = clock()
            for _ in range(calls):
                fn()
            samples.append((clock() - start) / calls * 1e6)
            if not env.agents:
                env.reset(seed=0)
        print(f"  {name:40s} {statistics.median(samples):9.1f}")
    restore()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ns", default="3,10,30,100", help="robot counts, comma-separated")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per cell (median)")
    parser.add_argument("--seconds", type=float, default=0.5, help="minimum seconds per timed run")
    parser.add_argument("--big-steps", type=int, default=3, help="timed steps per run at E = 1024")
    parser.add_argument("--quick", action="store_true", help="3 repeats of 0.25 s")
    parser.add_argument("--no-mpe", action="store_true", help="skip the MPE2 comparison")
    parser.add_argument("--breakdown", action="store_true", help="time each phase of a step at N = 30")
    parser.add_argument("--all-cores", action="store_true", help="do not pin the process to one CPU")
    parser.add_argument("--wall", action="store_true", help="time with the wall clock, not CPU time")
    add_set_argument(parser, help="scenario overrides, e.g. num_contour_points=256")
    parser.add_argument("--out", default=None, help="also write the rows as JSON (docs/speed/env.json)")
    args = parser.parse_args(argv)
    from doc_tables import machine_start, write_result

    started = machine_start()
    OVERRIDES.update(parse_overrides(args.set))
    global clock
    clock = time.perf_counter if args.wall else time.process_time
    if args.quick:
        args.repeats, args.seconds = 3, 0.25
    if not args.all_cores and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    ns = [int(x) for x in args.ns.split(",") if x]
    print(
        f"scenario {SCENARIO!r} {OVERRIDES or ''}, {cpus} CPU(s), {'wall' if args.wall else 'CPU'} time, median of "
        f"{args.repeats} runs, numpy {np.__version__}"
    )

    header = (
        f"{'N':>4} {'api env/s':>10} {'api agent/s':>12} {'vec64 agent/s':>14} {'vec1024 ag/s':>13}"
        f" {'spread env/s':>13} {'ratio':>6} {'formation env/s':>16} {'ratio':>6}"
    )
    print(header)
    print("-" * len(header))
    rows = []
    for n in ns:
        api = _median_rate(
            _dict_api_runner(formation_v1.parallel_env(SCENARIO, num_robots=n, **OVERRIDES), args.seconds),
            args.repeats,
        )
        vec64 = _median_rate(_vector_runner(64, n, steps=5, seconds=args.seconds), args.repeats)
        vec1k = _median_rate(
            _vector_runner(1024, n, steps=args.big_steps, seconds=0.0), max(2, args.repeats // 2)
        )
        mpe = {} if args.no_mpe else _mpe_envs(n)
        cells = []
        row = {"N": n, "api": api, "vec64": vec64, "vec1024": vec1k, "spread": None, "formation": None}
        for name in ("spread", "formation"):
            if name in mpe:
                rate = _median_rate(_dict_api_runner(mpe[name](), args.seconds), args.repeats)
                cells.append((f"{rate:,.0f}", f"{api / rate:.2f}"))
                row[name] = rate
            else:
                cells.append(("-", "-"))
        rows.append(row)
        print(
            f"{n:>4} {api:>10,.0f} {api * n:>12,.0f} {vec64:>14,.0f} {vec1k:>13,.0f}"
            f" {cells[0][0]:>13} {cells[0][1]:>6} {cells[1][0]:>16} {cells[1][1]:>6}",
            flush=True,
        )
    if args.breakdown:
        breakdown(30, repeats=args.repeats)
    if args.out:
        settings = {"scenario": SCENARIO, "overrides": OVERRIDES, "repeats": args.repeats, "seconds": args.seconds,
                    "clock": "wall" if args.wall else "CPU", "cpus": cpus}  # fmt: skip
        write_result(args.out, __file__, sys.argv[1:] if argv is None else argv, started, settings=settings,
                     peers=_peer_versions() if not args.no_mpe else None, rows=rows)  # fmt: skip
    return 0


def _peer_versions() -> str | None:
    """ "mpe2 1.2.0" (the installed peer's version), or None without it."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return f"mpe2 {version('mpe2')}"
    except PackageNotFoundError:
        return None


if __name__ == "__main__":
    sys.exit(main())
