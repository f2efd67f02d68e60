"""The work and memory model (``swarm_env.budget``) against measurements: CPU time and peak RSS.

Each configuration runs in its own process (so that its peak RSS is its own), on one thread:
build, reset, then ``--steps`` steps of zero actions; the CPU time (process time) of the reset
and the median step, and the peak RSS over the build, the reset and the steps, are printed
beside the model's estimates (the estimate is for one world; a refused configuration is
estimated, not run). The model's per-unit costs (``budget.COSTS``) are set from this output.

    PYTHONPATH=. python benchmarks/work_model.py                 # the default cases, ~1-2 min
    PYTHONPATH=. python benchmarks/work_model.py --out docs/work_model.txt   # the committed table
    PYTHONPATH=. python benchmarks/work_model.py --case 'swarm {"num_robots": 10000, "substeps": 20}'

Timings are noisy on a shared machine: compare the ratio column, not the seconds.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

#: (scenario, overrides): accepted configurations spanning the model's parts
CASES: tuple[tuple[str, dict], ...] = (
    ("convergence", {}),
    ("convergence", {"num_robots": 300, "num_contour_points": 65536}),
    ("convergence", {"num_robots": 256}),
    ("convergence", {"num_robots": 3000}),
    ("convergence", {"num_robots": 30, "substeps": 5000}),
    ("convergence", {"num_robots": 200, "substeps": 100, "contacts": "solid"}),
    ("convergence", {"num_robots": 2000, "substeps": 20, "contacts": "solid"}),
    ("swarm", {"num_robots": 10000}),
    ("swarm", {"num_robots": 10000, "substeps": 20}),
    ("bench_generalize", {"num_robots": 3000}),
    ("obstacles", {"num_robots": 1000, "body_radius": 1485}),
    ("obstacles", {"num_robots": 2000, "obstacle_spacing": 0.01}),
    ("convergence", {"num_robots": 2000, "safety_filter": True}),
    ("obstacles", {"num_robots": 500, "safety_filter": True, "obstacle_spacing": 0.01}),
    # issue 37's worst cases, refused (their scaled-down forms are above)
    ("obstacles", {"num_robots": 10000, "body_radius": 1485}),
    ("bench_generalize", {"num_robots": 10000}),
    ("convergence", {"num_robots": 200, "substeps": 10000, "contacts": "solid"}),
    ("convergence", {"num_robots": 10000, "substeps": 100, "contacts": "solid"}),
)

_CHILD = r"""
import json, statistics, sys, time
import numpy as np
import swarm_env.budget
swarm_env.budget.check = lambda *a, **k: None  # measured, whatever the model says
from swarm_env.vector import SwarmVectorEnv
scenario, kw, steps, worlds = sys.argv[1], json.loads(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
env = SwarmVectorEnv(worlds, scenario, **kw)
t = time.process_time(); env.reset(seed=0); reset = time.process_time() - t
times = []
for _ in range(steps):
    t = time.process_time(); env.step(np.zeros((worlds, env.num_robots, 2))); times.append(time.process_time() - t)
# VmHWM: this process's own peak (ru_maxrss would carry the parent's over fork and exec)
peak = next(int(line.split()[1]) * 1024 for line in open("/proc/self/status") if line.startswith("VmHWM:"))
print(json.dumps({"reset_s": reset, "step_s": statistics.median(times), "steps_s": times, "peak_bytes": peak}))
"""


def model(scenario: str, kw: dict, num_worlds: int = 1) -> dict:
    """The model's estimate (bytes of ``num_worlds`` worlds, CPU seconds of one world's step),
    and its refusal (None: accepted)."""
    import math

    from swarm_env import budget
    from swarm_env.core import make_config, observation_size

    config = make_config(scenario, **kw)
    wc = config.scenario.world_config()
    window = int(math.ceil(50.0 / config.scenario.dt)) + 2
    est = budget.estimate(
        config, wc, num_worlds, metric_window=window, observation_size=observation_size(config)
    )
    try:
        budget.check(est)
        refused = None
    except ValueError as err:
        refused = str(err)
    return {
        "est_bytes": est.total_bytes,
        "est_step_s": est.total_seconds,
        "est_reset_s": est.reset_seconds,
        "refused": refused,
    }


def measure(scenario: str, kw: dict, steps: int, num_worlds: int = 1) -> dict:
    """CPU seconds of the reset and the median step (process time) and the peak RSS (bytes) of
    ``num_worlds`` worlds, in a fresh process."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, scenario, json.dumps(kw), str(steps), str(num_worlds)],
        capture_output=True, text=True, env=env, timeout=600, check=True,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3)
    parser.add_argument("--case", action="append", default=[], help="'SCENARIO {json overrides}'")
    parser.add_argument("--json", default=None, help="append one JSON line per case to this file")
    parser.add_argument("--run-refused", action="store_true", help="measure the refused cases too")
    parser.add_argument("--out", default=None, help="also write the table (with the command) to this file")
    args = parser.parse_args(argv)
    cases = [
        (c.split(" ", 1)[0], json.loads(c.split(" ", 1)[1]) if " " in c else {}) for c in args.case
    ] or CASES
    lines: list[str] = []

    def emit(line: str) -> None:
        print(line, flush=True)
        lines.append(line)

    emit(
        f"$ PYTHONPATH=. python benchmarks/work_model.py {' '.join(argv if argv is not None else sys.argv[1:])}"
    )
    emit(
        f"{'case':62s} {'est s':>7s} {'CPU s':>7s} {'ratio':>6s} {'reset s':>7s} {'est rst':>7s} {'est GiB':>8s} {'RSS GiB':>8s}"
    )
    for scenario, kw in cases:
        row = {"scenario": scenario, "overrides": kw, **model(scenario, kw)}
        name = f"{scenario} {json.dumps(kw)}"[:62]
        if row["refused"] is None or args.run_refused:
            row.update(measure(scenario, kw, args.steps))
            ratio = row["est_step_s"] / max(row["step_s"], 1e-9)
            emit(
                f"{name:62s} {row['est_step_s']:7.3f} {row['step_s']:7.3f} {ratio:6.2f} {row['reset_s']:7.3f} {row['est_reset_s']:7.3f} "
                f"{row['est_bytes'] / 2**30:8.3f} {row['peak_bytes'] / 2**30:8.3f}"
                + (" refused" if row["refused"] else "")
            )
        else:
            emit(
                f"{name:62s} {row['est_step_s']:7.3f} {'refused':>7s} {'':6s} {'':7s} {'':7s} "
                f"{row['est_bytes'] / 2**30:8.3f}"
            )
        if args.json:
            with open(args.json, "a") as f:
                f.write(json.dumps(row) + "\n")
    if args.out:
        emit("est s: the model's CPU seconds of one world's step; CPU s: the median of the measured steps "
             "(process time, one thread); reset s / est rst: the measured reset and the model's (budget.RESET_FACTOR x the step without its sub-steps); est GiB / RSS GiB: the model's bytes and the measured peak RSS "
             "(the interpreter's own included); refused: the model refuses it (not run without --run-refused)")  # fmt: skip
        with open(args.out, "w") as f:
            f.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
