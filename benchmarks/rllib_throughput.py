"""Ray RLlib PPO throughput (sampling and training, env-steps/s and robot-steps/s) with 1 and 2
env runners, the two env adapters, beside SB3 PPO through ``agents.sb3.SwarmVecEnv``, in one run.

    python benchmarks/rllib_throughput.py [--robots 30 --iterations 3 --batch 15360 --out FILE.json]

Setting: convergence scenario, N = 30 robots, residual, PPO with an MLP of (64, 64) for actor
and critic, 5 epochs, minibatches of 2048 robot-steps, torch on 1 thread everywhere, a local
Ray instance of 2 CPUs. Each RLlib case builds the Algorithm (not timed), runs one warm-up
iteration, then ``--iterations`` timed iterations of ``--batch`` robot-steps, and reports:

- sampling: robot-steps / RLlib's ``env_runner_sampling_timer`` (the env runners stepping
  formation_v1 and the RLModule, in parallel when there are two);
- training: robot-steps / the whole iteration (sampling + the learner's update in the driver);
- env-steps: robot-steps / N (one env step moves all N robots);
- CPU: each env runner times one ``sample`` of its share of a batch with its own process CPU
  clock (``time.process_time``): the cores the runners got together (CPU s / wall s), and
  robot-steps per CPU-second of a runner -- from which "two runners with a core each" is
  estimated as 2 x that rate at 2 runners over the rate at 1 (labelled an estimate: on a
  shared machine the measured wall-clock ratio is what the runners actually got).

Cases: RLlib's ``ParallelPettingZooEnv`` ("pettingzoo") and ``agents.rllib.env.SwarmMultiAgentEnv``
("core", a MultiAgentEnv straight over the batched core) with 1 env runner, "pettingzoo" with
2; then SB3 PPO on SwarmVecEnv (E = 8 worlds, 240 slots, n_steps 64, the same batch and epochs),
and the env alone (the PettingZoo env with random actions; SwarmVecEnv's batched step). The
load average is printed with the numbers: the 2-core machine is shared, and a 2-runner
measurement on a loaded machine understates the scaling.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
NET = (64, 64)
MINIBATCH = 2048
EPOCHS = 5


def _rllib_case(robots: int, runners: int, adapter: str, batch: int, iterations: int) -> dict:
    from agents.rllib.train import RLlibTrainArgs, build_algorithm_config

    args = RLlibTrainArgs(
        scenario="convergence", residual=True, overrides={"num_robots": robots}, num_env_runners=runners,
        adapter=adapter, train_batch_size=batch, minibatch_size=MINIBATCH, num_epochs=EPOCHS, net_arch=NET,
    )  # fmt: skip
    algo = build_algorithm_config(args).build_algo()
    try:
        algo.train()  # warm-up: actors, connectors, first episode resets
        sample_rates, train_rates, learn_s = [], [], []
        for _ in range(iterations):
            t0 = time.perf_counter()
            result = algo.train()
            wall = time.perf_counter() - t0
            steps = sum(float(v) for v in result["env_runners"]["num_agent_steps_sampled"].values())
            sampling = result["timers"]["env_runner_sampling_timer"]
            sample_rates.append(steps / sampling)
            train_rates.append(steps / wall)
            learn_s.append(result["timers"]["learner_update_timer"])
        cpu = _runner_cpu(algo, batch // max(runners, 1))
    finally:
        algo.stop()
    sample = statistics.median(sample_rates)
    return {
        **cpu,
        "case": f"rllib {adapter}, {runners} env runner{'s' if runners > 1 else ''}",
        "sampling_robot_steps_per_s": sample,
        "sampling_env_steps_per_s": sample / robots,
        "training_robot_steps_per_s": statistics.median(train_rates),
        "learner_update_s": statistics.median(learn_s),
        "per_robot_step_us": 1e6 / sample,
    }


def _timed_sample(runner, num_timesteps: int):
    """Inside an env runner: (wall s, CPU s of this process, robot-steps) of one ``sample``."""
    import time

    w0, c0 = time.perf_counter(), time.process_time()
    episodes = runner.sample(num_timesteps=num_timesteps)
    steps = sum(e.agent_steps() for e in episodes)
    return time.perf_counter() - w0, time.process_time() - c0, steps


def _runner_cpu(algo, per_runner: int) -> dict:
    """Every env runner samples ``per_runner`` robot-steps at once; how many cores they got
    together (CPU s / wall s) and robot-steps per CPU-second of a runner (the rate a runner
    reaches on a core of its own)."""
    group = algo.env_runner_group
    local = group.num_remote_env_runners() == 0
    t0 = time.perf_counter()
    res = group.foreach_env_runner(lambda r: _timed_sample(r, per_runner), local_env_runner=local)
    wall = time.perf_counter() - t0
    cpu = sum(r[1] for r in res)
    steps = sum(r[2] for r in res)
    return {"cores_used_while_sampling": cpu / wall, "robot_steps_per_runner_cpu_second": steps / cpu}


def _sb3_case(robots: int, batch: int, iterations: int) -> dict:
    from stable_baselines3 import PPO

    from agents.policies import policy_kwargs
    from agents.sb3 import SwarmVecEnv

    worlds = 8
    vec = SwarmVecEnv(worlds, "convergence", seed=0, residual=True, num_robots=robots)
    n_steps = max(1, batch // vec.num_envs)
    model = PPO(
        "MlpPolicy", vec, n_steps=n_steps, batch_size=MINIBATCH, n_epochs=EPOCHS,
        policy_kwargs=policy_kwargs("ppo", NET, -1.0), seed=0, device="cpu", verbose=0,
    )  # fmt: skip
    model.learn(n_steps * vec.num_envs)  # warm-up
    t0 = time.perf_counter()
    model.learn(iterations * n_steps * vec.num_envs, reset_num_timesteps=False)
    train = iterations * n_steps * vec.num_envs / (time.perf_counter() - t0)
    # sampling alone: the policy's forward pass + the batched env step, no update
    obs = vec.reset()
    steps = 4 * n_steps
    t0 = time.perf_counter()
    for _ in range(steps):
        with torch.no_grad():
            actions, _, _ = model.policy(torch.as_tensor(obs))
        obs, *_ = vec.step(np.clip(actions.numpy(), -1, 1))
    sample = steps * vec.num_envs / (time.perf_counter() - t0)
    vec.close()
    return {
        "case": f"sb3 SwarmVecEnv (E={worlds}, {vec.num_envs} slots)",
        "sampling_robot_steps_per_s": sample,
        "sampling_env_steps_per_s": sample / robots,
        "training_robot_steps_per_s": train,
        "learner_update_s": None,
        "per_robot_step_us": 1e6 / sample,
    }


def _env_only(robots: int, steps: int = 300) -> dict:
    from agents.sb3 import SwarmVecEnv
    from swarm_env import formation_v1

    env = formation_v1.parallel_env("convergence", num_robots=robots, residual=True, max_cycles=10**6)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step({a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents})
    pz = steps * robots / (time.perf_counter() - t0)
    vec = SwarmVecEnv(8, "convergence", seed=0, residual=True, num_robots=robots)
    vec.reset()
    actions = rng.uniform(-1, 1, (steps, vec.num_envs, 2)).astype(np.float32)
    t0 = time.perf_counter()
    for a in actions:
        vec.step(a)
    batched = steps * vec.num_envs / (time.perf_counter() - t0)
    return {"pettingzoo_env_robot_steps_per_s": pz, "swarmvecenv_E8_robot_steps_per_s": batched}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", type=int, default=30, help="N, robots per world")
    parser.add_argument("--batch", type=int, default=15_360, help="robot-steps per PPO iteration")
    parser.add_argument("--iterations", type=int, default=3, help="timed iterations per case (median)")
    parser.add_argument("--num-cpus", type=int, default=2, help="CPUs of the local Ray instance")
    parser.add_argument("--out", default=None, help="also write the numbers to this JSON file")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    import ray
    from doc_tables import machine_start

    from agents.rllib.quiet import silence_known_warnings

    silence_known_warnings()
    started = machine_start()
    load0 = os.getloadavg()
    ray.init(
        address="local", num_cpus=args.num_cpus, include_dashboard=False, log_to_driver=False,
        runtime_env={"env_vars": {"PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}},
    )  # fmt: skip
    rows = []
    try:
        for runners, adapter in ((1, "pettingzoo"), (1, "core"), (2, "pettingzoo"), (2, "core")):
            rows.append(_rllib_case(args.robots, runners, adapter, args.batch, args.iterations))
            print(_line(rows[-1]), flush=True)
    finally:
        ray.shutdown()
    rows.append(_sb3_case(args.robots, args.batch, args.iterations))
    print(_line(rows[-1]), flush=True)
    env = _env_only(args.robots)
    by = {r["case"]: r for r in rows}
    one = by["rllib pettingzoo, 1 env runner"]["sampling_robot_steps_per_s"]
    two = by["rllib pettingzoo, 2 env runners"]["sampling_robot_steps_per_s"]
    core = by["rllib core, 1 env runner"]["sampling_robot_steps_per_s"]
    sb3 = rows[-1]["sampling_robot_steps_per_s"]
    summary = {
        "two_vs_one_runner_sampling": two / one,
        "two_vs_one_runner_sampling_core": by["rllib core, 2 env runners"]["sampling_robot_steps_per_s"]
        / core,
        "core_vs_pettingzoo_adapter_sampling": core / one,
        "sb3_vs_rllib_1_runner_sampling": sb3 / one,
        # what two runners would reach with a core each: 2 x their per-CPU-second rate (an
        # estimate from CPU time, not a measurement; the measured ratio is the line above)
        "two_vs_one_runner_cpu_bound_estimate": 2
        * by["rllib pettingzoo, 2 env runners"]["robot_steps_per_runner_cpu_second"]
        / by["rllib pettingzoo, 1 env runner"]["robot_steps_per_runner_cpu_second"],
        "cores_used_by_2_runners": by["rllib pettingzoo, 2 env runners"]["cores_used_while_sampling"],
        "rllib_overhead_us_per_robot_step": 1e6 / one - 1e6 / env["pettingzoo_env_robot_steps_per_s"],
        "load_average_before": load0,
        "load_average_after": os.getloadavg(),
    }
    print(
        f"env alone: PettingZoo env {env['pettingzoo_env_robot_steps_per_s']:,.0f} robot-steps/s, "
        f"SwarmVecEnv E=8 {env['swarmvecenv_E8_robot_steps_per_s']:,.0f} robot-steps/s"
    )
    print(
        f"2 vs 1 env runners (sampling): x{summary['two_vs_one_runner_sampling']:.2f} (pettingzoo), "
        f"x{summary['two_vs_one_runner_sampling_core']:.2f} (core); core vs pettingzoo adapter: "
        f"x{summary['core_vs_pettingzoo_adapter_sampling']:.2f}; SB3 SwarmVecEnv vs RLlib 1 runner: "
        f"x{summary['sb3_vs_rllib_1_runner_sampling']:.1f}; RLlib's overhead over the env: "
        f"{summary['rllib_overhead_us_per_robot_step']:.0f} us per robot-step"
    )
    print(
        f"2 runners got {summary['cores_used_by_2_runners']:.2f} cores together while sampling; with a core "
        f"each they would sample x{summary['two_vs_one_runner_cpu_bound_estimate']:.2f} of one runner "
        "(2 x their robot-steps per CPU-second over one runner's; an estimate from CPU time)"
    )
    print(f"load average (1, 5, 15 min): before {load0}, after {summary['load_average_after']}")
    if args.out:
        from doc_tables import write_result

        write_result(args.out, __file__, sys.argv[1:] if argv is None else argv, started,
                     settings=vars(args), cases=rows, env_alone=env, summary=summary)  # fmt: skip
    return 0


def _line(row: dict) -> str:
    learn = "" if row["learner_update_s"] is None else f", learner update {row['learner_update_s']:.2f} s"
    return (
        f"{row['case']:<40} sampling {row['sampling_robot_steps_per_s']:>8,.0f} robot-steps/s "
        f"({row['sampling_env_steps_per_s']:>6,.0f} env-steps/s), training "
        f"{row['training_robot_steps_per_s']:>8,.0f} robot-steps/s{learn}"
    )


if __name__ == "__main__":
    raise SystemExit(main())
