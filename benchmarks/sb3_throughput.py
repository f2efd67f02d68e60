"""SB3 PPO training throughput (robot-steps per second) through ``agents.sb3.SwarmVecEnv``.

    python benchmarks/sb3_throughput.py [--worlds 8 --robots 30 --rollouts 4 --repeats 3]

Setting: convergence scenario, N = 30 robots, E = 8 worlds (240 slots), PPO with an MLP of
(64, 64) for actor and critic, n_steps = 128, n_epochs = 5, 4 minibatches per rollout,
torch on 1 thread. Each run times ``model.learn`` over ``--rollouts`` rollouts (model
construction excluded); the median of ``--repeats`` runs is printed.

If SuperSuit is installed, the same PPO settings are measured on MPE2's simple_spread
(N = 3 agents, continuous actions, 8 copies via ``pettingzoo_env_to_vec_env_v1`` +
``concat_vec_envs_v1``, 24 slots) in the same process, and the ratio is printed. Otherwise
the output says so and that part is skipped (``pip install supersuit`` to enable it).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np
import torch

N_STEPS = 128
N_EPOCHS = 5
MINIBATCHES = 4
NET = [64, 64]


def _ppo(env, seed: int | None):
    from stable_baselines3 import PPO

    rollout = N_STEPS * env.num_envs
    return PPO(
        "MlpPolicy",
        env,
        n_steps=N_STEPS,
        batch_size=rollout // MINIBATCHES,
        n_epochs=N_EPOCHS,
        policy_kwargs={"net_arch": {"pi": NET, "vf": NET}},
        seed=seed,
        device="cpu",
        verbose=0,
    )


def _time_learn(make_env, rollouts: int, repeats: int, seed_model: bool = True) -> tuple[float, int]:
    """Median timesteps/s of ``model.learn`` over ``rollouts`` rollouts, and num_envs.

    SuperSuit's ConcatVecEnv has no ``seed()``, so its models are built unseeded
    (``seed_model=False``); its env is seeded by ``reset(seed=...)`` before wrapping."""
    rates = []
    num_envs = 0
    for r in range(repeats):
        env = make_env(r)
        num_envs = env.num_envs
        model = _ppo(env, seed=r if seed_model else None)
        steps = rollouts * N_STEPS * num_envs
        t0 = time.perf_counter()
        model.learn(steps)
        rates.append(model.num_timesteps / (time.perf_counter() - t0))
        env.close()
    return statistics.median(rates), num_envs


def _env_only(worlds: int, robots: int, steps: int = 200) -> float:
    from agents.sb3 import SwarmVecEnv

    vec = SwarmVecEnv(worlds, "convergence", seed=0, num_robots=robots)
    vec.reset()
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, vec.num_envs, 2)).astype(np.float32)
    t0 = time.perf_counter()
    for a in actions:
        vec.step(a)
    return steps * vec.num_envs / (time.perf_counter() - t0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--worlds", type=int, default=8, help="E, worlds in the SwarmVecEnv")
    parser.add_argument("--robots", type=int, default=30, help="N, robots per world")
    parser.add_argument("--rollouts", type=int, default=4, help="PPO rollouts per timed run")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs; the median is reported")
    parser.add_argument(
        "--out", default=None, help="also write the numbers as JSON (docs/speed/sb3_throughput.json)"
    )
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    from doc_tables import machine_start, write_result

    started = machine_start()
    result = {"settings": vars(args), "mpe": None, "mpe_slots": None}

    def done() -> int:
        if args.out:
            write_result(args.out, __file__, sys.argv[1:] if argv is None else argv, started, **result)
        return 0

    from agents.sb3 import SwarmVecEnv

    print(
        f"SB3 PPO throughput: MLP {NET}, n_steps={N_STEPS}, n_epochs={N_EPOCHS}, {MINIBATCHES} minibatches, "
        f"torch threads=1, median of {args.repeats} runs of {args.rollouts} rollouts"
    )
    env_rate = _env_only(args.worlds, args.robots)
    print(
        f"  SwarmVecEnv step only, random actions (E={args.worlds}, N={args.robots}): {env_rate:,.0f} robot-steps/s"
    )
    ours, slots = _time_learn(
        lambda r: SwarmVecEnv(args.worlds, "convergence", seed=r, num_robots=args.robots),
        args.rollouts,
        args.repeats,
    )
    print(
        f"  swarm convergence via SwarmVecEnv (E={args.worlds}, N={args.robots}, {slots} slots): {ours:,.0f} timesteps/s"
    )
    result.update(env_only=env_rate, swarm=ours, swarm_slots=slots)

    try:
        import supersuit as ss
        from mpe2 import simple_spread_v4  # mpe2 1.2.0 renamed simple_spread_v3
    except ImportError as err:
        print(
            f"  mpe2 simple_spread via SuperSuit: skipped ({err}; pip install -r benchmarks/requirements.txt)"
        )
        return done()

    def make_mpe(r: int):
        env = simple_spread_v4.parallel_env(N=3, continuous_actions=True, max_cycles=25)
        env.reset(seed=r)
        env = ss.pettingzoo_env_to_vec_env_v1(env)
        return ss.concat_vec_envs_v1(env, 8, num_cpus=0, base_class="stable_baselines3")

    mpe, mpe_slots = _time_learn(make_mpe, args.rollouts, args.repeats, seed_model=False)
    print(f"  mpe2 simple_spread via SuperSuit (8 copies, N=3, {mpe_slots} slots): {mpe:,.0f} timesteps/s")
    print(f"  ratio swarm / simple_spread: {ours / mpe:.2f}")
    result.update(mpe=mpe, mpe_slots=mpe_slots)
    return done()


if __name__ == "__main__":
    raise SystemExit(main())
