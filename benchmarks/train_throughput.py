"""Training throughput (robot-steps/s) of SB3 PPO, RLlib PPO and TorchRL MAPPO / IPPO on one task, in one run.

    python benchmarks/train_throughput.py [--robots 30 --worlds 8 --iterations 3 --no-rllib --out FILE.json]
    python benchmarks/train_throughput.py --table docs/torchrl_throughput.json   # its Markdown table

Task: the convergence scenario, N = 30 robots, residual, an MLP of (64, 64) for actor and critic,
torch on 1 thread, rollouts of 15,360 robot-steps (64 steps of E = 8 worlds of 30 robots), 5 epochs
of 8 minibatches (1,920 robot-steps each). Cases, each timed over ``--iterations`` rollouts after
one warm-up rollout (construction not timed):

- ``sb3 ppo``: ``stable_baselines3.PPO`` on ``agents.sb3.SwarmVecEnv`` (240 slots), ``model.learn``;
- ``rllib ppo``: ``agents.rllib`` (1 env runner, the PettingZoo adapter, its faster one in docs/rllib), ``algo.train()`` of one rollout;
- ``torchrl mappo`` / ``torchrl ippo``: ``agents.torchrl.train.train`` (Collector over
  ``SwarmTorchRLEnv``, ClipPPOLoss + GAE, TensorBoard), its own robot-steps/s over the timed rollouts.

Printed per case: robot-steps per wall-clock second, and (one-process cases) per CPU-second of this
process, which depends less on the other load of a shared machine; the 1-minute load average
beside them. JSON is written only with ``--out``; ``--table FILE.json`` prints the Markdown table of
a written file (docs/torchrl.md's, which ``tests/agents/test_torchrl_docs.py`` checks against it).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import torch

NET = (64, 64)
EPOCHS = 5
MINIBATCHES = 8
N_STEPS = 64


def _sb3(robots: int, worlds: int, iterations: int) -> tuple[float, float]:
    from stable_baselines3 import PPO

    from agents.policies import policy_kwargs
    from agents.sb3 import SwarmVecEnv

    vec = SwarmVecEnv(worlds, "convergence", seed=0, residual=True, num_robots=robots)
    rollout = N_STEPS * vec.num_envs
    model = PPO("MlpPolicy", vec, n_steps=N_STEPS, batch_size=rollout // MINIBATCHES, n_epochs=EPOCHS,
                policy_kwargs=policy_kwargs("ppo", NET, -1.0), seed=0, device="cpu", verbose=0)  # fmt: skip
    model.learn(rollout)  # warm-up
    t0, c0 = time.perf_counter(), time.process_time()
    model.learn(iterations * rollout, reset_num_timesteps=False)
    steps = iterations * rollout
    return steps / (time.perf_counter() - t0), steps / (time.process_time() - c0)


def _rllib(robots: int, worlds: int, iterations: int) -> tuple[float, None]:
    from agents.rllib.train import RLlibTrainArgs, build_algorithm_config

    batch = N_STEPS * worlds * robots
    args = RLlibTrainArgs(scenario="convergence", residual=True, overrides={"num_robots": robots},
                          num_env_runners=1, adapter="pettingzoo", train_batch_size=batch,
                          minibatch_size=batch // MINIBATCHES, num_epochs=EPOCHS, net_arch=NET)  # fmt: skip
    algo = build_algorithm_config(args).build_algo()
    try:
        algo.train()  # warm-up
        t0, steps = time.perf_counter(), 0.0
        for _ in range(iterations):
            result = algo.train()
            steps += sum(float(v) for v in result["env_runners"]["num_agent_steps_sampled"].values())
        return steps / (time.perf_counter() - t0), None  # the env runner is another process
    finally:
        algo.stop()


def _torchrl(algo: str, robots: int, worlds: int, iterations: int) -> tuple[float, float]:
    from agents.torchrl.train import TorchRLTrainArgs, train

    rollout = N_STEPS * worlds * robots

    def args(rollouts: int, out: Path) -> TorchRLTrainArgs:
        return TorchRLTrainArgs(algo=algo, num_worlds=worlds, overrides={"num_robots": robots}, n_steps=N_STEPS,
                                minibatches=MINIBATCHES, n_epochs=EPOCHS, net_arch=NET, timesteps=rollouts * rollout,
                                checkpoint_freq=0, out=str(out), verbose=0)  # fmt: skip

    with tempfile.TemporaryDirectory() as tmp:
        train(args(1, Path(tmp) / "warmup"))
        c0 = time.process_time()  # includes building the env and networks (small beside the rollouts)
        run = train(args(iterations, Path(tmp) / "timed"))
        summary = json.loads((run / "train_summary.json").read_text())
        return summary["timesteps_per_second"], iterations * rollout / (time.process_time() - c0)


def markdown_table(doc: dict) -> str:
    """The Markdown table of a ``--out`` file: each case's rates, per CPU-second also against SB3 PPO's."""
    ref = next((c["robot_steps_per_cpu_s"] for c in doc["cases"] if c["case"] == "sb3 ppo"), None)
    lines = ["| case | robot-steps/s (wall) | robot-steps per CPU-second | per CPU-second / sb3 ppo's | load average (1 min) |",
             "|------|------:|------:|------:|------:|"]  # fmt: skip
    for c in doc["cases"]:
        cpu = c["robot_steps_per_cpu_s"]
        per_cpu = "n/a (env runner in another process)" if cpu is None else f"{cpu:,.0f}"
        ratio = "n/a" if cpu is None or not ref else f"{cpu / ref:.2f}"
        lines.append(f"| {c['case']} | {c['training_robot_steps_per_s']:,.0f} | {per_cpu} | {ratio} | "
                     f"{c['load_average_1min']:.1f} |")  # fmt: skip
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robots", type=int, default=30)
    p.add_argument("--worlds", type=int, default=8)
    p.add_argument("--iterations", type=int, default=3, help="timed rollouts per case")
    p.add_argument("--no-rllib", action="store_true", help="skip RLlib (starts a local Ray instance)")
    p.add_argument("--out", type=Path, default=None, help="write the results as JSON here")
    p.add_argument(
        "--table", type=Path, default=None, help="print the Markdown table of this --out file and exit"
    )
    args = p.parse_args(argv)
    if args.table is not None:
        print(markdown_table(json.loads(args.table.read_text())))
        return []
    torch.set_num_threads(1)
    cases = [("sb3 ppo", lambda: _sb3(args.robots, args.worlds, args.iterations))]
    if not args.no_rllib:
        cases.append(("rllib ppo", lambda: _rllib(args.robots, args.worlds, args.iterations)))
    for algo in ("mappo", "ippo"):
        cases.append(
            (f"torchrl {algo}", lambda a=algo: _torchrl(a, args.robots, args.worlds, args.iterations))
        )
    rows = []
    print(f"convergence, N={args.robots}, E={args.worlds}, rollouts of {N_STEPS * args.worlds * args.robots} "
          f"robot-steps, {EPOCHS} epochs x {MINIBATCHES} minibatches, {args.iterations} timed rollouts")  # fmt: skip
    for name, run in cases:
        rate, cpu_rate = run()
        load = os.getloadavg()[0]
        rows.append({"case": name, "training_robot_steps_per_s": rate, "robot_steps_per_cpu_s": cpu_rate,
                     "load_average_1min": load})  # fmt: skip
        cpu = "n/a (other processes)" if cpu_rate is None else f"{cpu_rate:7.0f}"
        print(f"  {name:15s} {rate:7.0f} robot-steps/s wall  {cpu} per CPU-second of this process  "
              f"(load {load:.2f})", flush=True)  # fmt: skip
    if args.out is not None:
        doc = {"command": "python benchmarks/train_throughput.py " + " ".join(sys.argv[1:] if argv is None else argv),
               "settings": {**vars(args), "out": str(args.out), "n_steps": N_STEPS, "epochs": EPOCHS,
                            "minibatches": MINIBATCHES, "net_arch": list(NET)},
               "cases": rows}  # fmt: skip
        args.out.write_text(json.dumps(doc, indent=2) + "\n")
    return rows


if __name__ == "__main__":
    main()
