"""Overhead of the TorchRL front end (``agents.torchrl.env.SwarmTorchRLEnv``) over ``SwarmVectorEnv``.

    python benchmarks/torchrl_env.py [--worlds 64 --robots 30 --steps 200 --repeats 5 --out FILE.json]
    python benchmarks/torchrl_env.py --table docs/torchrl_env_overhead.json   # its Markdown table

Both envs run the same scenario (convergence, N = 30 by default), the same seed and the same
pre-drawn uniform random actions, in this process, alternating repeat by repeat. Each repeat
times ``--steps`` steps after a reset: ``SwarmVectorEnv.step`` (numpy in, numpy out, its
auto-reset) against ``SwarmTorchRLEnv.step_and_maybe_reset`` (TensorDict in and out, TorchRL's
partial reset of finished worlds). Printed: the median steps/s of each and the overhead
(median TorchRL time / median vector time - 1). torch runs on one thread. ``--out`` writes the
result (with the 1-minute load average) as JSON; ``--table`` prints the Markdown table of such a
file (docs/torchrl.md's, which ``tests/agents/test_torchrl_docs.py`` checks against it).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch

from agents.torchrl.env import SwarmTorchRLEnv
from swarm_env.vector import SwarmVectorEnv


def _time_vector(venv: SwarmVectorEnv, actions: np.ndarray, seed: int) -> float:
    venv.reset(seed=seed)
    t0 = time.perf_counter()
    for a in actions:
        venv.step(a)
    return time.perf_counter() - t0


def _time_torchrl(env: SwarmTorchRLEnv, actions: torch.Tensor, seed: int) -> float:
    env.set_seed(seed)
    td = env.reset()
    t0 = time.perf_counter()
    for a in actions:
        td.set(("agents", "action"), a)
        _, td = env.step_and_maybe_reset(td)
    return time.perf_counter() - t0


def markdown_table(doc: dict) -> str:
    """The Markdown table of a ``--out`` file."""
    return "\n".join([
        "| E x N | SwarmVectorEnv.step | SwarmTorchRLEnv.step_and_maybe_reset | overhead | load average (1 min) |",
        "|-------|------:|------:|------:|------:|",
        f"| {doc['worlds']} x {doc['robots']} | {doc['vector_steps_per_s']:.1f} steps/s | "
        f"{doc['torchrl_steps_per_s']:.1f} steps/s | {100 * doc['overhead']:+.1f}% | {doc['load_average_1min']:.1f} |",
    ])  # fmt: skip


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--worlds", type=int, default=64)
    p.add_argument("--robots", type=int, default=30)
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--scenario", default="convergence")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=None, help="write the result as JSON here")
    p.add_argument(
        "--table", type=Path, default=None, help="print the Markdown table of this --out file and exit"
    )
    args = p.parse_args(argv)
    if args.table is not None:
        print(markdown_table(json.loads(args.table.read_text())))
        return {}
    torch.set_num_threads(1)
    E, N = args.worlds, args.robots
    venv = SwarmVectorEnv(E, args.scenario, seed=args.seed, num_robots=N)
    env = SwarmTorchRLEnv(E, args.scenario, seed=args.seed, num_robots=N)
    rng = np.random.default_rng(args.seed)
    actions = rng.uniform(-1, 1, (args.steps, E, N, 2)).astype(np.float32)
    actions_t = torch.from_numpy(actions)
    _time_vector(venv, actions[:5], args.seed)  # warm-up (imports, caches)
    _time_torchrl(env, actions_t[:5], args.seed)
    vec_t, trl_t = [], []
    for _ in range(args.repeats):
        vec_t.append(_time_vector(venv, actions, args.seed))
        trl_t.append(_time_torchrl(env, actions_t, args.seed))
    vec_m, trl_m = statistics.median(vec_t), statistics.median(trl_t)
    out = {
        "worlds": E, "robots": N, "steps": args.steps, "repeats": args.repeats, "scenario": args.scenario,
        "vector_steps_per_s": args.steps / vec_m, "torchrl_steps_per_s": args.steps / trl_m,
        "overhead": trl_m / vec_m - 1.0, "load_average_1min": os.getloadavg()[0],
    }  # fmt: skip
    print(f"scenario={args.scenario} E={E} N={N} steps={args.steps} repeats={args.repeats} (medians)")
    print(f"  SwarmVectorEnv.step              {out['vector_steps_per_s']:8.1f} steps/s "
          f"({out['vector_steps_per_s'] * E * N:,.0f} robot-steps/s)")  # fmt: skip
    print(f"  SwarmTorchRLEnv.step_and_maybe_reset {out['torchrl_steps_per_s']:8.1f} steps/s "
          f"({out['torchrl_steps_per_s'] * E * N:,.0f} robot-steps/s)")  # fmt: skip
    print(f"  overhead of the TorchRL front end: {100 * out['overhead']:+.1f}%")
    if args.out is not None:
        command = "python benchmarks/torchrl_env.py " + " ".join(sys.argv[1:] if argv is None else argv)
        args.out.write_text(json.dumps({"command": command, **out}, indent=2) + "\n")
    return out


if __name__ == "__main__":
    main()
