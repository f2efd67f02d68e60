"""The safety filter's cost and what it buys (``swarm_env.safety``, issue 35).

    PYTHONPATH=. python benchmarks/safety_filter.py cost                      # N = 30, E = 64
    PYTHONPATH=. python benchmarks/safety_filter.py train --out /tmp/ppo_chatter.zip
    PYTHONPATH=. python benchmarks/safety_filter.py harm --task chatter --model /tmp/ppo_chatter.zip
    PYTHONPATH=. python benchmarks/safety_filter.py harm --task trap --model /tmp/ppo_chatter.zip

``cost``: a step of E = 64 worlds of N = 30 robots with the filter against the same step
without it, in the same process, blocks of steps alternated (A B A B ...), CPU time
(``time.process_time``, one thread), the median of each; printed as ms per step and the ratio
(target: at most 1.5). Two action sets: the controller (a zero residual: what a residual policy
starts as) and full thrust in random directions (many robots constrained: the filter's worst
case). Scenarios ``bench_chatter`` (no obstacles) and ``bench_trap`` at 30 robots (the U-shaped
cup: wall constraints).

``train``: a short SB3 PPO run from scratch (the ``ppo`` arm's settings at a tiny budget, one
torch thread) on the chatter task's env, saved to ``--out``: a trained policy that packs robots
as a learned policy does, to filter.

``harm``: ``agents.bench.evaluate`` of the controller and of the ``--model`` policy on a task's
held-out seeds, without and with ``env_options={"safety_filter": True}``: score, contact time
(s per robot), collision onsets, obstacle contact time and onsets, and the filter's intervention,
correction and infeasible rates. Filtered at evaluation: the policy is the same one; only its
forces pass through the filter.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def _cores(scenario: str, num_worlds: int, num_robots: int):
    from swarm_env.core import SwarmCore, make_config

    out = []
    for options in ({}, {"safety_filter": True}):
        core = SwarmCore(make_config(scenario, residual=True, num_robots=num_robots, **options), num_worlds)
        core.reset(seeds=list(range(num_worlds)))
        out.append(core)
    return out


def cost(scenarios: list[str], num_worlds: int, num_robots: int, blocks: int, steps: int) -> None:
    rng = np.random.default_rng(0)
    print(
        f"cost: E = {num_worlds}, N = {num_robots}, {blocks} blocks of {steps} steps each, alternated; CPU ms per step (median)"
    )
    print(f"{'scenario':<14} {'actions':<22} {'off':>8} {'on':>8} {'on/off':>7} {'intervention':>13}")
    for scenario in scenarios:
        for label in ("controller", "random full thrust"):
            plain, filtered = _cores(scenario, num_worlds, num_robots)
            times: dict[int, list[float]] = {0: [], 1: []}
            for _ in range(blocks):
                for k, core in enumerate((plain, filtered)):
                    acts = [_actions(label, core, rng) for _ in range(steps)]
                    t0 = time.process_time()
                    for a in acts:
                        core.step(a)
                    times[k].append((time.process_time() - t0) / steps)
            off, on = np.median(times[0]), np.median(times[1])
            rate = np.mean(
                [filtered.metrics.summary(e)["filter_intervention_rate"] for e in range(num_worlds)]
            )
            print(
                f"{scenario:<14} {label:<22} {1e3 * off:>8.2f} {1e3 * on:>8.2f} {on / off:>7.2f} {rate:>13.4f}"
            )


def _actions(label: str, core, rng) -> np.ndarray:
    shape = (core.num_worlds, core.num_robots, 2)
    if label == "controller":
        return np.zeros(shape)  # a zero residual: the controller's force
    angle = rng.uniform(0, 2 * np.pi, shape[:2])
    # a residual of 2 m a_max in a random direction: full thrust after the actuator limit
    return np.stack([np.cos(angle), np.sin(angle)], -1) * 2.0 / core.config.residual_scale


def train(out: str, timesteps: int, seed: int) -> None:
    import torch
    from stable_baselines3 import PPO

    from agents.bench.tasks import get_task
    from agents.sb3 import SwarmVecEnv

    torch.set_num_threads(1)
    task = get_task("chatter")
    vec = SwarmVecEnv(2, task.scenario, seed=seed, **task.env_kwargs(residual=False))
    model = PPO("MlpPolicy", vec, n_steps=128, batch_size=256, seed=seed, device="cpu",
                policy_kwargs={"net_arch": [64, 64]}, verbose=0)  # fmt: skip
    t0 = time.perf_counter()
    model.learn(total_timesteps=timesteps)
    model.save(out)
    print(f"trained PPO on {task.scenario} for {timesteps} timesteps (seed {seed}) in "
          f"{time.perf_counter() - t0:.0f} s wall: {out}")  # fmt: skip


KEYS = ("score", "contact_time", "collisions", "obstacle_contact_time", "obstacle_contacts",
        "filter_intervention_rate", "filter_mean_correction", "filter_infeasible_rate")  # fmt: skip


def harm(task: str, model_path: str | None, seeds: list[int]) -> None:
    import torch

    from agents.bench import evaluate
    from baselines.policies import ZeroPolicy

    torch.set_num_threads(1)
    policies = [("controller", ZeroPolicy, True)]
    if model_path:
        from stable_baselines3 import PPO

        policies.append((f"ppo ({model_path})", PPO.load(model_path, device="cpu"), False))
    print(f"harm: task {task}, seeds {seeds[0]}..{seeds[-1]} ({len(seeds)}), means over episodes")
    print(f"{'policy':<34} {'filter':<7} " + " ".join(f"{k:>13}" for k in KEYS))
    for name, policy, residual in policies:
        for on in (False, True):
            t0 = time.perf_counter()
            options = {"safety_filter": True} if on else None
            out = evaluate(policy, task, seeds, residual=residual, env_options=options)
            cells = " ".join(_cell(out.get(k)) for k in KEYS)
            print(f"{name[:34]:<34} {'on' if on else 'off':<7} {cells}   ({time.perf_counter() - t0:.0f} s)")


def _cell(v) -> str:
    return f"{'-':>13}" if v is None else f"{v:>13.4f}"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="part", required=True)
    c = sub.add_parser("cost")
    c.add_argument("--scenarios", nargs="+", default=["bench_chatter", "bench_trap"])
    c.add_argument("--num-worlds", type=int, default=64)
    c.add_argument("--num-robots", type=int, default=30)
    c.add_argument("--blocks", type=int, default=6)
    c.add_argument("--steps", type=int, default=5)
    t = sub.add_parser("train")
    t.add_argument("--out", required=True)
    t.add_argument("--timesteps", type=int, default=100_000)
    t.add_argument("--seed", type=int, default=0)
    h = sub.add_parser("harm")
    h.add_argument("--task", default="chatter")
    h.add_argument("--model", default=None, help="an SB3 PPO .zip (from `train`)")
    h.add_argument("--seeds", type=int, default=3, help="the first held-out seeds")
    args = p.parse_args(argv)
    if args.part == "cost":
        cost(args.scenarios, args.num_worlds, args.num_robots, args.blocks, args.steps)
    elif args.part == "train":
        train(args.out, args.timesteps, args.seed)
    else:
        from agents.bench.tasks import HELD_OUT_SEEDS

        harm(args.task, args.model, list(HELD_OUT_SEEDS[: args.seeds]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
