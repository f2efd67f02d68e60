"""What the RLlib test modules share: the tiny training command and the local Ray cluster they
start (import only after ``pytest.importorskip("ray")``)."""

from __future__ import annotations

from pathlib import Path

#: two PPO iterations of 400 robot-steps (80 env steps of 5 robots: two 40-step episodes)
TRAIN = [
    "train", "--backend", "rllib", "--scenario", "convergence", "--residual",
    "--set", "num_robots=5", "--set", "max_cycles=40",
    "--num-env-runners", "1", "--train-batch-size", "400", "--minibatch-size", "200",
    "--num-epochs", "2", "--net-arch", "16,16", "--checkpoint-freq", "400", "--verbose", "0",
]  # fmt: skip


def start_local_ray() -> None:
    """A local 2-CPU cluster whose workers import this checkout, torch at one thread."""
    import ray

    root = str(Path(__file__).resolve().parents[2])
    ray.init(
        address="local", num_cpus=2, include_dashboard=False, log_to_driver=False,
        runtime_env={"env_vars": {"PYTHONPATH": root, "OMP_NUM_THREADS": "1"}},
    )  # fmt: skip
