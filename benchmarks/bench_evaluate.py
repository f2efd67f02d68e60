"""Evaluation cost: ``agents.bench.evaluate`` (every case in lockstep, one predict per step)
against case-after-case evaluation (each case's core rolled out alone, what the protocol did
before it evaluated through ``evaluate``), same policy, same seeds, same run.

    PYTHONPATH=. python benchmarks/bench_evaluate.py                       # generalize, 20 seeds
    PYTHONPATH=. python benchmarks/bench_evaluate.py --task chatter --seeds 20 --repeats 2

The policy is an untrained SB3 PPO MlpPolicy (64, 64) built on the task's env (what a
learning arm's evaluation costs: a torch forward per predict). Prints both wall times, the
speed-up and whether the scores agree bit for bit.
"""

from __future__ import annotations

import argparse
import time


def _model(task):
    import torch
    from stable_baselines3 import PPO

    from agents.sb3 import SwarmVecEnv

    torch.set_num_threads(1)
    vec = SwarmVecEnv(3, task.scenario, seed=0, **task.env_kwargs())  # generalize: one world per size
    return PPO(
        "MlpPolicy",
        vec,
        n_steps=64,
        batch_size=64,
        seed=0,
        device="cpu",
        policy_kwargs={"net_arch": [64, 64]},
    )


def _case_after_case(task, model, seeds) -> dict:
    """Each evaluation case on its own (one ``rollout_cases`` call per case)."""
    from agents.bench.evaluate import eval_env_kwargs, rollout_cases
    from baselines.rollout import make_core

    kwargs = eval_env_kwargs(False, None)
    scores = {}
    for case in task.cases():
        core = make_core(case.scenario, num_worlds=len(seeds), **{**kwargs, **case.overrides})
        (rows,) = rollout_cases([core], model, seeds, [task.make_score(core.scenario)])
        scores[case.name] = sum(r["score"] for r in rows) / len(rows)
    return scores


def main(argv: list[str] | None = None) -> int:
    from agents.bench import evaluate
    from agents.bench.tasks import HELD_OUT_SEEDS, get_task

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="generalize")
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--repeats", type=int, default=1)
    args = p.parse_args(argv)
    task, seeds = get_task(args.task), HELD_OUT_SEEDS[: args.seeds]
    model = _model(task)
    before, after = [], []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        old = _case_after_case(task, model, seeds)
        before.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        new = evaluate(model, task, seeds=seeds)
        after.append(time.perf_counter() - t0)
    same = all(abs(old[c] - new["cases"][c]) == 0.0 for c in new["cases"])
    b, a = min(before), min(after)
    print(f"task {task.name}: {len(task.cases())} cases x {len(seeds)} seeds, best of {args.repeats}")
    print(f"case after case: {b:.1f} s")
    print(f"lockstep (agents.bench.evaluate): {a:.1f} s")
    print(f"speed-up x{b / a:.2f}; case scores identical: {same}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
