"""Issue 33's speed targets, each a ratio measured in one run: this checkout against a reference
checkout (today's main) and against mpe2, in interleaved rounds of child processes.

    python benchmarks/speed_targets.py --reference /path/to/main --mpe2-python /path/to/venv/bin/python
    python benchmarks/speed_targets.py --reference ../main --only api3,api30 --rounds 5
    python benchmarks/speed_targets.py ... --out docs/speed/targets.json   # the doc's JSON

Every measurement runs in its own child process (this file with ``--probe``), with PYTHONPATH
set to the checkout it measures (``this``: the one this file is in; ``reference``: the
``--reference`` directory) and the Python of this process (``--mpe2-python`` for mpe2, which
needs its own virtualenv: benchmarks/requirements.txt). One round runs every probe once, A B C
in turn, and ``--rounds`` rounds are run; each figure is the median over rounds of the
process's CPU time (``time.process_time``: the machine is shared, so other jobs' load does not
count against a probe), BLAS on one thread, and each ratio is taken of the medians.

| probe         | what is timed                                                              |
|---------------|----------------------------------------------------------------------------|
| api3, api30   | ``formation_v1.parallel_env("convergence", num_robots=N)``: env.step(dict)  |
|               | with random actions, env-steps per CPU-second; mpe2: ``simple_spread_v4``   |
|               | (N agents, continuous actions), the same                                    |
| chatter       | ``SwarmVectorEnv(1024, "bench_chatter")`` (N = 30) random actions, agent-   |
|               | steps per CPU-second; ``chatter_blind``: with ``observe_controller=False``   |
| swarm         | ``SwarmVectorEnv(1, "swarm", num_robots=10000, residual=True)``, zero        |
|               | corrections (the paper's controller drives), steps per CPU-second           |
| bench_eval    | ``agents.bench.evaluate`` of a zero-action policy on the chatter task, one  |
|               | held-out seed (a non-residual arm, e.g. ``ppo``), CPU seconds;              |
|               | ``bench_eval_blind``: ``env_options={"observe_controller": False}``          |
|               | (``ppo_blind``); ``bench_eval_residual``: ``residual=True`` (the controller) |

Targets (issue 33): api3 >= 1x mpe2; api30 >= 38x mpe2; chatter >= 1,000,000 agent-steps/s;
swarm >= 60 steps/s; bench evaluation <= 0.5x the reference's CPU seconds.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
PROBES = (
    "api3",
    "api30",
    "chatter",
    "chatter_blind",
    "swarm",
    "bench_eval",
    "bench_eval_blind",
    "bench_eval_residual",
)
MPE_PROBES = {"api3": 3, "api30": 30}
TARGETS = {
    "api3": ("x mpe2", 1.0),
    "api30": ("x mpe2", 38.0),
    "chatter": ("agent-steps/s", 1_000_000.0),
    "chatter_blind": ("agent-steps/s", 1_000_000.0),
    "swarm": ("steps/s", 60.0),
    "bench_eval": ("x reference CPU s", 0.5),
    "bench_eval_blind": ("x reference CPU s", 0.5),
    "bench_eval_residual": ("x reference CPU s", 0.5),
}
# (steps, warm-up steps) per probe; --quick divides the steps by 4
STEPS = {"api3": (3000, 200), "api30": (1500, 100), "chatter": (12, 2), "swarm": (8, 2)}


# ---------------------------------------------------------------- the probes (child processes)
def _clock_rate(step, steps: int, warmup: int) -> tuple[float, float]:
    for _ in range(warmup):
        step()
    start = time.process_time()
    for _ in range(steps):
        step()
    cpu = time.process_time() - start
    return steps / cpu, cpu


def _probe_api(n: int, steps: int, warmup: int) -> dict:
    import numpy as np

    from swarm_env import formation_v1

    env = formation_v1.parallel_env("convergence", num_robots=n)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    pool = [{a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.possible_agents} for _ in range(32)]
    i = [0]

    def step():
        env.step(pool[i[0] % 32])
        i[0] += 1
        if not env.agents:
            env.reset()

    rate, cpu = _clock_rate(step, steps, warmup)
    return {"rate": rate, "cpu": cpu, "unit": "env-steps/s"}


def _probe_mpe(n: int, steps: int, warmup: int) -> dict:
    import numpy as np
    from mpe2 import simple_spread_v4

    env = simple_spread_v4.parallel_env(N=n, continuous_actions=True, max_cycles=10**9)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    pool = [
        {a: rng.uniform(0, 1, env.action_space(a).shape).astype(np.float32) for a in env.possible_agents}
        for _ in range(32)
    ]
    i = [0]

    def step():
        env.step(pool[i[0] % 32])
        i[0] += 1

    rate, cpu = _clock_rate(step, steps, warmup)
    return {"rate": rate, "cpu": cpu, "unit": "env-steps/s"}


def _probe_vector(scenario: str, num_worlds: int, steps: int, warmup: int, **kwargs) -> dict:
    import numpy as np

    from swarm_env.vector import SwarmVectorEnv

    venv = SwarmVectorEnv(num_worlds, scenario, seed=0, **kwargs)
    venv.reset()
    E, N = venv.num_worlds, venv.num_robots
    residual = bool(kwargs.get("residual"))
    rng = np.random.default_rng(0)
    pool = [np.zeros((E, N, 2)) if residual else rng.uniform(-1, 1, (E, N, 2)) for _ in range(4)]
    i = [0]

    def step():
        venv.step(pool[i[0] % 4])
        i[0] += 1

    rate, cpu = _clock_rate(step, steps, warmup)
    return {"rate": rate, "agent_rate": rate * E * N, "cpu": cpu, "unit": "steps/s"}


def _probe_bench_eval(variant: str) -> dict:
    import numpy as np

    from agents.bench import evaluate

    class Still:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros((len(obs), 2), np.float32), state

    kwargs: dict = {}
    if variant == "blind":
        kwargs["env_options"] = {"observe_controller": False}
    elif variant == "residual":
        kwargs["residual"] = True
    start = time.process_time()
    out = evaluate(Still(), "chatter", seeds=[100_000], **kwargs)
    cpu = time.process_time() - start
    return {"rate": 1.0 / cpu, "cpu": cpu, "unit": "CPU s", "score": float(out["score"])}


def run_probe(name: str, quick: bool) -> dict:
    def steps(key: str) -> tuple[int, int]:
        s, w = STEPS[key]
        return (max(2, s // 4) if quick else s), w

    if name in ("api3", "api30"):
        return _probe_api(MPE_PROBES[name], *steps(name))
    if name in ("mpe_api3", "mpe_api30"):
        return _probe_mpe(MPE_PROBES[name[4:]], *steps(name[4:]))
    if name == "chatter":
        return _probe_vector("bench_chatter", 1024, *steps("chatter"))
    if name == "chatter_blind":
        return _probe_vector("bench_chatter", 1024, *steps("chatter"), observe_controller=False)
    if name == "swarm":
        return _probe_vector("swarm", 1, *steps("swarm"), num_robots=10_000, residual=True)
    if name.startswith("bench_eval"):
        return _probe_bench_eval(name[len("bench_eval_") :] if name != "bench_eval" else "")
    raise ValueError(f"unknown probe {name!r}; probes: {list(PROBES)}")


# ---------------------------------------------------------------- the driver
def _child(python: str, path: Path | None, probe: str, quick: bool) -> dict:
    env = dict(os.environ)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        env[var] = "1"
    if path is None:
        env.pop("PYTHONPATH", None)
    else:
        env["PYTHONPATH"] = str(path)
    cmd = [python, str(Path(__file__).resolve()), "--probe", probe] + (["--quick"] if quick else [])
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False, cwd=path or HERE)
    if out.returncode != 0:
        raise RuntimeError(f"probe {probe} ({python}, {path}) failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _figure(result: dict, probe: str) -> float:
    return result["agent_rate"] if probe.startswith("chatter") else result["rate"]


def _rows(probes: list[str], samples: dict) -> list[dict]:
    """Each probe's medians, ratios and verdict."""
    rows = []
    for probe in probes:
        med = {
            code: statistics.median(_figure(s, probe) for s in samples[(probe, code)])
            for code in ("this", "reference", "mpe2")
            if (probe, code) in samples
        }
        unit, target = TARGETS[probe]
        row: dict = {"probe": probe, "median": med, "target": target, "target_unit": unit}
        if probe.startswith("bench_eval"):  # figures are 1 / CPU s: the CPU-seconds ratio is ref / this
            row["cpu_seconds"] = {c: 1.0 / v for c, v in med.items()}
            if "reference" in med:
                row["vs_reference"] = med["reference"] / med["this"]
                row["met"] = row["vs_reference"] <= target
        else:
            if "reference" in med:
                row["vs_reference"] = med["this"] / med["reference"]
            if "mpe2" in med:
                row["vs_mpe2"] = med["this"] / med["mpe2"]
                if "reference" in med:
                    row["reference_vs_mpe2"] = med["reference"] / med["mpe2"]
            if unit == "x mpe2":
                row["met"] = row["vs_mpe2"] >= target if "vs_mpe2" in row else None
            else:
                row["met"] = med["this"] >= target
        rows.append(row)
    return rows


def _print(rows: list[dict]) -> None:
    """The table of medians, ratios and verdicts."""
    print(f"\n{'probe':20s} {'this':>14s} {'reference':>14s} {'mpe2':>12s} {'ratio':>8s}  target")
    for row in rows:
        m = row["median"]
        ratio = row.get("vs_reference")
        cells = [f"{m[c]:14,.1f}" if c in m else f"{'-':>14s}" for c in ("this", "reference")]
        mpe = f"{m['mpe2']:12,.1f}" if "mpe2" in m else f"{'-':>12s}"
        tgt = f"{row['target']:g} {row['target_unit']}"
        extra = (
            f" (x mpe2: {row['vs_mpe2']:.2f}; reference {row['reference_vs_mpe2']:.2f})"
            if "vs_mpe2" in row
            else ""
        )
        verdict = {True: "met", False: "missed", None: "n/a"}[row.get("met")]
        print(
            f"{row['probe']:20s} {cells[0]} {cells[1]} {mpe} {ratio if ratio is None else f'{ratio:8.2f}'}  {tgt}: {verdict}{extra}"
        )
    print(
        "\nfigures: medians over rounds of CPU-time rates (bench_eval: 1 / CPU s; its ratio is this "
        "checkout's CPU seconds over the reference's); chatter: agent-steps/s"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--probe", help=argparse.SUPPRESS)
    ap.add_argument("--reference", type=Path, help="the reference checkout (today's main)")
    ap.add_argument("--mpe2-python", help="a Python with mpe2 installed (benchmarks/requirements.txt)")
    ap.add_argument("--only", default=",".join(PROBES), help=f"comma-separated probes of {list(PROBES)}")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="a quarter of the steps")
    ap.add_argument("--out", type=Path, help="write the results as JSON here")
    args = ap.parse_args(argv)
    if args.probe:
        print(json.dumps(run_probe(args.probe, args.quick)))
        return 0
    probes = [p.strip() for p in args.only.split(",") if p.strip()]
    for p in probes:
        if p not in PROBES:
            ap.error(f"unknown probe {p!r}; probes: {list(PROBES)}")
    from doc_tables import machine_start, write_result

    started = machine_start()
    codes: list[tuple[str, str, Path | None]] = [("this", sys.executable, HERE)]
    if args.reference is not None:
        codes.append(("reference", sys.executable, args.reference.resolve()))
    samples: dict[tuple[str, str], list[dict]] = {}
    for r in range(args.rounds):
        for probe in probes:
            runs = list(codes)
            if args.mpe2_python and probe in MPE_PROBES:
                runs.append(("mpe2", args.mpe2_python, None))
            for code, python, path in runs:
                name = f"mpe_{probe}" if code == "mpe2" else probe
                res = _child(python, path, name, args.quick)
                samples.setdefault((probe, code), []).append(res)
                print(f"  round {r + 1} {probe:20s} {code:9s} {_figure(res, probe):14,.1f}", file=sys.stderr)
    rows = _rows(probes, samples)
    _print(rows)
    if args.out is not None:
        argv_used = list(sys.argv[1:] if argv is None else argv)
        write_result(
            args.out,
            __file__,
            argv_used,
            started,
            rounds=args.rounds,
            quick=args.quick,
            reference=str(args.reference) if args.reference else None,
            mpe2=args.mpe2_python is not None,
            rows=rows,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
