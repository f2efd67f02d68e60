"""Every FormationBench v1 task scored under hand-written gaming policies (and the controller).

FormationBench v2's gaming and headroom tables are made by ``python -m agents.bench.v2.tables
gaming|headroom --out docs/bench-v2`` (docs/bench-v2/README.md); this script stays v1's.

    PYTHONPATH=. python benchmarks/bench_gaming.py                 # all tasks, 5 held-out seeds
    PYTHONPATH=. python benchmarks/bench_gaming.py --tasks trap --seeds 20
    PYTHONPATH=. python benchmarks/bench_gaming.py --json out.jsonl && python benchmarks/bench_gaming.py --table out.jsonl

Prints one line per (task, policy): score, base score (before the contact share), contact
share, contact onsets and, once the contacts branch has landed, contact times. The policies are
in agents/bench/scripted.py; the numbers go into the tasks' docstrings
(agents/bench/tasks.py). trap's "straight_through" changes once obstacles are solid.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> int:
    from agents.bench import evaluate
    from agents.bench.scripted import GAMING
    from agents.bench.tasks import HELD_OUT_SEEDS, task_names
    from baselines.policies import ZeroPolicy

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tasks", default=",".join(task_names()))
    p.add_argument("--seeds", type=int, default=5, help="the first k held-out seeds")
    p.add_argument("--json", default=None, help="also append one JSON line per result to this file")
    p.add_argument(
        "--table", nargs="+", default=None, help="only print the markdown table of these --json files"
    )
    args = p.parse_args(argv)
    if args.table:
        print(
            "\n".join(
                table([json.loads(line) for f in args.table for line in Path(f).read_text().splitlines()])
            )
        )
        return 0
    seeds = HELD_OUT_SEEDS[: args.seeds]
    policies = {"controller": (ZeroPolicy, True), **{k: (v, False) for k, v in GAMING.items()}}
    print(f"seeds {seeds[0]}..{seeds[-1]} ({len(seeds)})", flush=True)
    for task in args.tasks.split(","):
        for name, (policy, residual) in policies.items():
            t0 = time.perf_counter()
            out = evaluate(policy, task, seeds=seeds, residual=residual)
            eps = out["episodes"]
            base = float(np.mean([e.get("base_score", e["score"]) for e in eps]))
            share = float(np.mean([e.get("contact_share", 0.0) for e in eps]))
            row = {"task": task, "policy": name, "score": out["score"], "base_score": base, "contact_share": share,
                   **{k: out[k] for k in ("collisions", "obstacle_contacts", "contact_time", "obstacle_contact_time")}}  # fmt: skip
            fmt = {
                k: ("--" if v is None else f"{v:.3f}") for k, v in row.items() if k not in ("task", "policy")
            }
            print(
                f"{task:10s} {name:16s} "
                + " ".join(f"{k}={v}" for k, v in fmt.items())
                + f"  ({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
            if args.json:
                with open(args.json, "a") as f:
                    f.write(json.dumps(row) + "\n")
    return 0


def table(rows: list[dict]) -> list[str]:
    """task x policy: score (contact share) as the tasks' docstring shows it."""
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    out = ["| task | " + " | ".join(policies) + " |", "|---|" + "---|" * len(policies)]
    for task in dict.fromkeys(r["task"] for r in rows):
        got = {r["policy"]: r for r in rows if r["task"] == task}
        cells = [
            f"{got[p]['score']:.3f} ({got[p]['contact_share']:.3f})" if p in got else "--" for p in policies
        ]
        out.append(f"| {task} | " + " | ".join(cells) + " |")
    return out


if __name__ == "__main__":
    raise SystemExit(main())
