"""Residual RLlib PPO on FormationBench's chatter task against the SB3 residual arm, at equal timesteps.

    python benchmarks/rllib_chatter.py RUN_DIR [RUN_DIR ...] [--bench docs/bench/results.json] [--out docs/rllib]

Each RUN_DIR (one per training seed) is an RLlib run (``swarm-env train --backend rllib``, the command is in the README
section "Distributed training on Ray RLlib") on ``bench_chatter`` with the residual arm's env
options (``agents.bench.protocol.env_kwargs_for(chatter, residual)``: residual scale 1, the
task's reward plus residual effort 0.1) and PPO's rollout of 30,720 robot-steps, so that its
checkpoints fall on exactly the timesteps the SB3 arm was evaluated at (61,440 ... 2,027,520).
Each such checkpoint is scored like the benchmark scores its arms: FormationBench's own
``evaluate_policy_on_task`` on the 20 held-out seeds (mean fraction inside over the last 50 s),
and the table puts the RLlib runs' scores (per training seed and their mean) beside the SB3
residual arm's IQM and per-seed scores from ``docs/bench/results.json``. Written: ``<out>/chatter.json`` and ``<out>/chatter.md``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", help="the RLlib run folders (one per training seed)")
    parser.add_argument("--bench", default="docs/bench/results.json", help="FormationBench's results")
    parser.add_argument("--arm", default="residual", help="the SB3 arm to compare with")
    parser.add_argument("--out", default="docs/rllib")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)

    from agents.bench.arms import get_arm
    from agents.bench.protocol import HELD_OUT_SEEDS
    from agents.bench.tasks import get_task

    task, arm = get_task("chatter"), get_arm(args.arm)
    bench = json.loads(Path(args.bench).read_text())
    sb3 = bench["tasks"]["chatter"]["arms"][arm.name]
    controller = bench["tasks"]["chatter"]["controller"]["score"]
    configs = [_check_run(Path(run), task, arm) for run in args.runs]
    rows = []
    for budget, cell in sorted(sb3.items(), key=lambda kv: int(kv[0])):
        steps = int(cell["timesteps"])
        t0 = time.perf_counter()
        scored = [_score(Path(run), steps, task, arm) for run in args.runs]
        if any(s is None for s in scored):
            print(f"budget {budget}: not every run has a checkpoint at {steps:,} timesteps; skipped")
            continue
        row = {
            "budget": int(budget),
            "timesteps": steps,
            "rllib_seed_scores": [s["score"] for s in scored],
            "rllib_mean": float(np.mean([s["score"] for s in scored])),
            "rllib_collisions": float(np.mean([s["collisions"] for s in scored])),
            "sb3_iqm": cell["iqm"],
            "sb3_seed_scores": cell["seed_scores"],
            "sb3_collisions": cell["collisions"],
        }
        rows.append(row)
        print(
            f"{steps:>9,} timesteps: RLlib {[round(x, 3) for x in row['rllib_seed_scores']]} "
            f"({row['rllib_collisions']:.2f} coll.), SB3 {arm.name} IQM {row['sb3_iqm']:.3f} seeds "
            f"{[round(x, 3) for x in cell['seed_scores']]} (eval {time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    record = {
        "command": "python benchmarks/rllib_chatter.py " + " ".join(argv if argv is not None else _argv()),
        "run_configs": configs,
        "controller_score": controller,
        "eval_seeds": list(HELD_OUT_SEEDS),
        "rows": rows,
    }
    (out / "chatter.json").write_text(json.dumps(record, indent=2))
    lines = [
        f"# Chatter: residual RLlib PPO vs the SB3 {arm.name} arm at equal timesteps",
        "",
        f"Score: {task.score_doc}; 20 held-out seeds; controller {controller:.3f}. RLlib: "
        f"{len(args.runs)} training seed(s), each scored on the 20 seeds; SB3: the FormationBench "
        "arm's IQM over its training seeds (and each seed's score). Collisions: onsets per episode.",
        "",
        "| timesteps | RLlib seeds | RLlib mean | RLlib collisions | SB3 IQM | SB3 seeds | SB3 collisions |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ours = ", ".join(f"{x:.3f}" for x in r["rllib_seed_scores"])
        seeds = ", ".join(f"{x:.3f}" for x in r["sb3_seed_scores"])
        lines.append(
            f"| {r['timesteps']:,} | {ours} | {r['rllib_mean']:.3f} | {r['rllib_collisions']:.2f} | "
            f"{r['sb3_iqm']:.3f} | {seeds} | {r['sb3_collisions']:.2f} |"
        )
    (out / "chatter.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {out / 'chatter.json'} and {out / 'chatter.md'}")
    return 0


def _check_run(run: Path, task, arm) -> dict:
    """The run's config.json, after checking it was trained on the task with the arm's env options."""
    from agents.bench.protocol import eval_env_kwargs
    from agents.runs.config import RunConfig

    config = json.loads((run / "config.json").read_text())
    scenario = RunConfig.from_dict(config).scenario  # schema 1 or 2
    if scenario != task.scenario or config["env_kwargs"] != eval_env_kwargs(task, arm):
        raise SystemExit(
            f"{run} was not trained on {task.scenario} with the {arm.name} arm's env options "
            f"{eval_env_kwargs(task, arm)} (it has {scenario}, {config['env_kwargs']})"
        )
    return config


def _score(run: Path, steps: int, task, arm) -> dict | None:
    """FormationBench's score of the run's checkpoint at ``steps`` (None if it has none)."""
    from agents.bench.protocol import HELD_OUT_SEEDS, evaluate_policy_on_task
    from agents.rllib.checkpoints import checkpoint_dir, checkpoint_steps
    from agents.runs.resolve import resolve

    if steps not in checkpoint_steps(run):
        return None
    policy = resolve(checkpoint_dir(run, steps)).policy
    result = evaluate_policy_on_task(task, arm, policy, HELD_OUT_SEEDS, arm.residual_scale)
    episodes = result["cases"]["default"]["episodes"]
    return {"score": result["score"], "collisions": float(np.mean([e["collisions"] for e in episodes]))}


def _argv() -> list[str]:
    import sys

    return sys.argv[1:]


if __name__ == "__main__":
    raise SystemExit(main())
