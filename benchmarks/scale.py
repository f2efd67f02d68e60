"""Step cost against the number of robots: ms/step, robot-steps/s and peak RSS, N = 30 ... 10,000.

    python benchmarks/scale.py                                   # N = 30, 100, 1000, 3000, 10000
    python benchmarks/scale.py --ns 30,100 --scenario convergence --reference d25f9de
    python benchmarks/scale.py --contour-forces exact,grid       # the tabulated contour field too
    python benchmarks/scale.py --ns 30 --worlds 1024 --scenario bench_trap --set contacts=solid --reference 076e20e

What is timed: ``SwarmVectorEnv(1, scenario, num_robots=N, residual=True)`` stepped with zero
corrections, i.e. the paper's controller (eqs. 8/45, 9, 10/38) drives the robots and every
step computes the controller, the world step, observations, rewards and metrics (E = 1;
``--worlds E`` batches E worlds). ``--set KEY=VALUE`` overrides reach this checkout only (the
reference runs the scenario as its code defines it, e.g. before the contacts option existed).
Each cell of the table runs in its own process (so that its peak RSS is its own), pinned to
one CPU with BLAS on one thread; after ``--warmup`` steps it times ``--repeats`` runs of
``--steps`` steps on the process's CPU clock (``--wall``: the wall clock) and reports the
median run.

| column     | what                                                                          |
|------------|-------------------------------------------------------------------------------|
| code       | "this" (the checkout the script is in) or the ``--reference`` commit           |
| pairs      | "dense": (E, N, N) arrays; "cells": swarm_env.neighbours' cell list; "auto" for |
|            | the reference (dense at every N). Dense is shown where its arrays fit (2 GiB)  |
| contour    | ``contour_forces`` "exact" (the K-point sum) or "grid" (the tabulated field);   |
|            | "unavailable" when this checkout has no such override                         |
| ms/step    | median CPU (or wall) milliseconds per step                                    |
| steps/s    | 1000 / ms/step                                                                |
| robot-st/s | N steps/s                                                                     |
| peak RSS   | the process's peak resident set (MB), construction included                   |

Targets (one core): N = 10,000 at least 10 steps/s with peak RSS <= 1.5 GB; N = 1,000 at
least 100 steps/s; exact mode no slower than main's d25f9de at N <= 100.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.append(
    str(Path(__file__).resolve().parent.parent)
)  # after PYTHONPATH: a reference cell keeps its code
from swarm_env.overrides import add_set_argument, parse_overrides  # noqa: E402  (stdlib only)

ROOT = Path(__file__).resolve().parent.parent
NS = (30, 100, 1000, 3000, 10_000)


def _cell(args: argparse.Namespace) -> dict:
    """One configuration, timed in this process (the ``--cell`` mode): a JSON-able result."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    import resource
    import statistics
    import time

    import numpy as np

    from swarm_env.vector import SwarmVectorEnv

    if args.pairs in ("dense", "cells"):
        from swarm_env import neighbours

        neighbours.DENSE_MAX_ROBOTS = 10**9 if args.pairs == "dense" else 0
    overrides = {"num_robots": args.n, "residual": True, **json.loads(args.overrides)}
    if args.contour != "default":
        overrides["contour_forces"] = args.contour
    try:
        try:
            venv = SwarmVectorEnv(args.worlds, args.scenario, seed=0, **overrides)
        except ValueError as err:
            if not ("contour_forces" in str(err) and "unknown" in str(err)):
                raise
            if args.contour != "exact":  # a checkout without the tabulated field
                return {"status": "unavailable", "error": str(err).split(";")[0]}
            overrides.pop("contour_forces")  # before the override existed the sum was exact
            venv = SwarmVectorEnv(args.worlds, args.scenario, seed=0, **overrides)
    except ValueError as err:  # too large (the dense path's (N, N) arrays)
        return {"status": "does not fit", "error": str(err).split(";")[0]}
    clock = time.perf_counter if args.wall else time.process_time
    venv.reset()
    zero = np.zeros((args.worlds, args.n, 2), np.float32)
    for _ in range(args.warmup):
        venv.step(zero)
    runs = []
    for _ in range(args.repeats):
        start = clock()
        for _ in range(args.steps):
            venv.step(zero)
        runs.append((clock() - start) / args.steps)
    ms = 1e3 * statistics.median(runs)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # kB -> MB (Linux)
    return {"status": "ok", "ms": ms, "rss": rss, "runs_ms": [1e3 * r for r in runs]}


def _export(commit: str) -> Path:
    """A read-only copy of ``commit``'s tree (git archive; no worktree, no git state changed);
    an existing directory (an exported tree) is used as it is."""
    if Path(commit).is_dir():
        return Path(commit)
    out = Path(tempfile.mkdtemp(prefix=f"scale-{commit}-"))
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", commit], check=True, capture_output=True
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(out)], input=archive, check=True)
    return out


def _run_cell(code: Path, n: int, pairs: str, contour: str, args: argparse.Namespace) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--cell", "--n", str(n), "--pairs", pairs]
    cmd += ["--contour", contour, "--scenario", args.scenario, "--steps", str(args.steps)]
    cmd += ["--repeats", str(args.repeats), "--warmup", str(args.warmup)] + (["--wall"] if args.wall else [])
    cmd += ["--worlds", str(args.worlds), "--overrides", json.dumps(args.set_this if code == ROOT else {})]
    env = dict(os.environ, PYTHONPATH=str(code))
    pin = []
    if not args.all_cores and hasattr(os, "sched_getaffinity"):
        pin = ["taskset", "-c", str(min(os.sched_getaffinity(0)))]
    try:
        proc = subprocess.run(pin + cmd, env=env, capture_output=True, text=True, timeout=args.timeout)
    except subprocess.TimeoutExpired:
        return {"status": f"over {args.timeout:.0f} s"}
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["?"])[-1]
        return {"status": "failed", "error": last}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ns", default=",".join(map(str, NS)), help="robot counts, comma-separated")
    parser.add_argument("--scenario", default="swarm", help="registered scenario (default: swarm)")
    parser.add_argument("--contour-forces", default="exact", help="comma-separated: exact, grid")
    parser.add_argument(
        "--pairs",
        default="both",
        choices=("both", "cells", "dense", "auto"),
        help="both: the dense path beside the cell list where its arrays fit",
    )
    parser.add_argument(
        "--reference", default=None, help="a commit timed beside this checkout (e.g. d25f9de)"
    )
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per cell (median)")
    parser.add_argument("--steps", type=int, default=0, help="steps per run (default: by N)")
    parser.add_argument("--warmup", type=int, default=2)
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds per cell")
    parser.add_argument("--wall", action="store_true", help="wall clock instead of CPU time")
    parser.add_argument("--all-cores", action="store_true", help="do not pin to one CPU")
    parser.add_argument("--json", default=None, help="also write the rows to this file")
    parser.add_argument(
        "--out", default=None, help="also write the rows, command and load as JSON (docs/speed/scale.json)"
    )
    parser.add_argument("--worlds", type=int, default=1, help="E worlds stepped together (default 1)")
    add_set_argument(parser, help="overrides for this checkout only")
    parser.add_argument("--overrides", default="{}", help=argparse.SUPPRESS)
    # the one-cell mode the table's processes run
    parser.add_argument("--cell", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--n", type=int, default=30, help=argparse.SUPPRESS)
    parser.add_argument("--contour", default="default", help=argparse.SUPPRESS)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.cell:
        if args.steps <= 0:
            args.steps = 5
        print(json.dumps(_cell(args)))
        return 0

    from doc_tables import machine_start, write_result

    started = machine_start()
    args.set_this = parse_overrides(args.set)
    ns = [int(x) for x in args.ns.split(",") if x]
    contours = [c.strip() for c in args.contour_forces.split(",") if c.strip()]
    codes = [("this", ROOT)]
    if args.reference:
        codes.append((args.reference, _export(args.reference)))
    clock = "wall" if args.wall else "CPU"
    print(
        f"scenario {args.scenario!r}, E = {args.worlds}, this checkout with {args.set_this}, the controller; median of {args.repeats} runs, {clock} time, one CPU"
    )
    header = f"{'code':>8} {'N':>6} {'pairs':>6} {'contour':>12} {'ms/step':>9} {'steps/s':>8} {'robot-st/s':>11} {'peak RSS':>9}"
    print(header)
    print("-" * len(header))
    rows = []
    for n in ns:
        steps = args.steps or max(2, min(50, int(30_000 / (n * args.worlds))))
        for label, code in codes:
            if label == "this":
                pair_modes = {"both": ["cells", "dense"], "auto": ["auto"]}.get(args.pairs, [args.pairs])
            else:
                pair_modes = ["auto"]  # the reference has no cell list
            for contour in contours:  # the reference too (a mode it lacks shows "unavailable")
                for pairs in pair_modes:
                    if pairs == "dense" and n * n * 88 > 2 * 2**30:
                        r = {"status": "does not fit"}
                    else:
                        cell_args = argparse.Namespace(**{**vars(args), "steps": steps})
                        r = _run_cell(code, n, pairs, contour, cell_args)
                    shown = "exact" if contour == "default" else contour
                    row = {"code": label, "n": n, "pairs": pairs, "contour": shown, **r}
                    rows.append(row)
                    if r["status"] == "ok":
                        ms = r["ms"]
                        print(
                            f"{label:>8} {n:>6} {pairs:>6} {shown:>12} {ms:>9.2f} {1e3 / ms:>8.1f}"
                            f" {n * args.worlds * 1e3 / ms:>11,.0f} {r['rss']:>7.0f} MB",
                            flush=True,
                        )
                    else:
                        status = r["status"] if r["status"] != "unavailable" else "unavailable"
                        print(f"{label:>8} {n:>6} {pairs:>6} {shown:>12} {status:>40}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    if args.out:
        settings = {"scenario": args.scenario, "worlds": args.worlds, "repeats": args.repeats, "clock": clock}
        write_result(
            args.out, __file__, sys.argv[1:] if argv is None else argv, started, settings=settings, rows=rows
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
