"""Train one shared policy for every robot with Ray RLlib's PPO (new API stack), on one machine or a cluster.

    swarm-env train --backend rllib --scenario convergence --residual --set num_robots=30 \\
        --num-env-runners 2 --timesteps 500000 --out runs/rllib-r50
    swarm-env train --backend rllib --out runs/rllib-r50 --resume --timesteps 1000000   # continue
    swarm-env train --backend rllib ... --address auto          # join a running Ray cluster

The same scenario, ``--residual`` / ``--residual-scale``, ``--set KEY=VALUE`` and run-folder
options (``--out``, ``--resume``, ``--overwrite``, ``--max-minutes``, ``--seed``) as the SB3
backend (``agents.sb3.train``). Without ``--address`` a local Ray instance is started with the
machine's CPU count (``--num-cpus`` to change it) and shut down at the end; ``--address`` joins
an existing cluster (``ray start --head`` on one node, ``ray start --address=HEAD:6379`` on the
others, then ``--address auto`` on a node of it).

RLlib's pieces, as they are: the env creator ``agents.rllib.env.make_env`` registered by name
(every env runner builds its own formation_v1), every robot mapped to one policy
``"shared_policy"`` (``.multi_agent(policies=..., policy_mapping_fn=...)``), PPO sampling
``train_batch_size`` robot-steps per iteration (``count_steps_by="agent_steps"``) from
``num_env_runners`` EnvRunner actors, the RLModule ``agents.rllib.module.SwarmPPOTorchRLModule``,
and ``agents.rllib.callbacks.SwarmMetricsCallback`` putting the env's episode metrics in the
results. Timesteps count robot-steps, as in ``agents.sb3.train``; a run stops at the first whole
iteration past ``--timesteps``.

The run folder:

| path                               | what                                                   |
|------------------------------------|--------------------------------------------------------|
| config.json                        | ``"backend": "rllib"``, the arguments, env options, versions |
| checkpoints/rllib_<t>_steps/       | ``Algorithm.save_to_path`` every ``checkpoint_freq`` robot-steps and at the end |
| train_metrics.jsonl                | one line per iteration: timesteps, episode return, the swarm metrics, throughput |
| train_summary.json                 | timesteps, wall time, throughput                       |
| tb/rllib_ppo/                      | TensorBoard: RLlib's results, per-robot entries as their mean over the robots (``agents.rllib.quiet``) |
| .lock                              | held by the one process writing here                   |

``--resume`` continues from the newest complete checkpoint (``Algorithm.restore_from_path``:
the RLModule, the optimizer and the connectors' state), requires the same scenario, options
and network, and drops what was logged after it (``agents.runs.resume.drop_discarded_branch``).
``swarm-env evaluate --policy runs/NAME`` loads the newest checkpoint's RLModule
(``agents.rllib.policy``).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

from agents.rllib.backend import BACKEND
from agents.runs.args import RunArgs
from agents.runs.checkpoints import RLLIB_CHECKPOINTS
from agents.runs.folder import COMMON_ARTEFACTS
from agents.runs.session import Hooks, in_run_folder, prepare_folder, write_config

__all__ = [
    "RLlibTrainArgs", "train", "main", "validate", "build_algorithm_config", "parse_args", "RUN_ARTEFACTS",
]  # fmt: skip

# What a run writes into its folder; --overwrite deletes these and nothing else.
RUN_ARTEFACTS = COMMON_ARTEFACTS
# Fields that must match when resuming (they define the env, the data and the network).
_RESUME_KEYS = BACKEND.resume_keys


@dataclass
class RLlibTrainArgs(RunArgs):
    """An RLlib run: the shared ``RunArgs`` (seed: RLlib's env runners, torch and so the
    training worlds) and RLlib's own options below."""

    num_env_runners: int = 1
    """EnvRunner actors sampling in parallel (each one CPU); 0 samples in the driver"""
    num_envs_per_env_runner: int = 1
    """formation_v1 worlds each env runner steps"""
    address: str | None = None
    """join this Ray cluster ("auto", or HEAD:6379); default: start a local Ray instance"""
    num_cpus: int | None = None
    """CPUs of the local Ray instance (default: the machine's); ignored with ``address``"""
    adapter: str = field(default="pettingzoo", metadata={"choices": ("pettingzoo", "core")})
    """the env adapter: "pettingzoo" (RLlib's ParallelPettingZooEnv) or "core" (agents.rllib.env)"""
    train_batch_size: int = 30_720
    """robot-steps sampled per PPO iteration (SB3's rollout: 128 steps x 8 worlds x 30 robots)"""
    minibatch_size: int = 2048
    """robot-steps per SGD minibatch"""
    num_epochs: int = 5
    """passes over each iteration's batch"""
    gae_lambda: float = 0.95
    """GAE lambda (SB3's default)"""
    clip_param: float = 0.2
    """PPO's clip range"""
    vf_coef: float = 1.0
    """value loss coefficient (RLlib's default; SB3's is 0.5)"""
    max_grad_norm: float = 0.0
    """clip the gradient's global norm to this; 0: no clipping (RLlib's default). SB3 clips at 0.5,
    which on RLlib's unnormalised rewards slowed the chatter run (docs/rllib/README.md)"""
    verbose: int = 1
    """1: one line per iteration; 0: quiet"""

    backend_name: ClassVar[str] = "rllib"

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("num_envs_per_env_runner", "train_batch_size", "minibatch_size", "num_epochs"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)!r}")
        for name in ("num_env_runners", "vf_coef", "max_grad_norm"):
            if float(getattr(self, name)) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if self.minibatch_size > self.train_batch_size:
            raise ValueError(
                f"minibatch_size ({self.minibatch_size}) must be <= train_batch_size ({self.train_batch_size})"
            )
        if self.num_cpus is not None and int(self.num_cpus) < 1:
            raise ValueError(f"num_cpus must be >= 1 or None, got {self.num_cpus!r}")
        if self.adapter not in ("pettingzoo", "core"):
            raise ValueError(f"adapter must be 'pettingzoo' or 'core', got {self.adapter!r}")


def build_algorithm_config(args: RLlibTrainArgs):
    """RLlib's ``PPOConfig`` for ``args`` (new API stack: RLModule, EnvRunner, Learner)."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec

    from agents.rllib.callbacks import SwarmMetricsCallback
    from agents.rllib.env import ENV_NAME, register
    from agents.rllib.module import SwarmPPOTorchRLModule, module_config
    from agents.rllib.policy import POLICY_ID

    register()
    return (
        PPOConfig()
        .environment(
            ENV_NAME,
            env_config={"scenario": args.scenario, "env_kwargs": args.env_kwargs, "adapter": args.adapter},
        )
        .framework("torch")
        .env_runners(
            num_env_runners=int(args.num_env_runners),
            num_envs_per_env_runner=int(args.num_envs_per_env_runner),
            num_cpus_per_env_runner=1,
            rollout_fragment_length="auto",
        )
        .multi_agent(
            policies={POLICY_ID},
            policy_mapping_fn=_shared_policy,
            count_steps_by="agent_steps",
        )
        .rl_module(
            rl_module_spec=MultiRLModuleSpec(
                rl_module_specs={
                    POLICY_ID: RLModuleSpec(
                        module_class=SwarmPPOTorchRLModule,
                        model_config=module_config(args.net_arch, args.initial_log_std),
                    )
                }
            )
        )
        .training(
            train_batch_size_per_learner=int(args.train_batch_size),
            minibatch_size=int(args.minibatch_size),
            num_epochs=int(args.num_epochs),
            lr=float(args.learning_rate),
            gamma=float(args.gamma),
            lambda_=float(args.gae_lambda),
            clip_param=float(args.clip_param),
            entropy_coeff=float(args.ent_coef),
            vf_loss_coeff=float(args.vf_coef),
            grad_clip=float(args.max_grad_norm) if args.max_grad_norm > 0 else None,
            grad_clip_by="global_norm",
            use_kl_loss=False,  # SB3's PPO: the clipped objective only
            vf_clip_param=math.inf,  # SB3's PPO does not clip the value loss
        )
        .callbacks(SwarmMetricsCallback)
        .learners(num_learners=0)  # the learner runs in the driver
        .debugging(seed=int(args.seed), log_level="ERROR")
        .reporting(metrics_num_episodes_for_smoothing=100)
    )


def _shared_policy(agent_id, episode=None, **kwargs) -> str:
    """Every robot -> the one shared policy (parameter sharing)."""
    return "shared_policy"


def validate(args: RLlibTrainArgs):
    """Check the env options before anything is written (ValueError/TypeError naming the problem)."""
    from swarm_env.core import make_config

    return make_config(args.scenario, **args.env_kwargs)


def train(args: RLlibTrainArgs, hooks: Hooks | None = None, *, locked: bool = False) -> Path:
    """Train as ``args`` says; returns the run folder. ``hooks`` (``agents.runs.session.Hooks``):
    ``config_extra`` and ``policy_env_kwargs`` go into config.json (RLlib has no model object for
    ``on_new_model`` or ``callbacks``: those are refused); ``locked``: the caller holds the lock.

    Raises:
        RunLockedError: another process is writing the run folder.
        RunExistsError: the folder holds a run and neither ``resume`` nor ``overwrite`` is set.
        ResumeError: ``resume`` is set and the run cannot be resumed.
        ValueError, TypeError: invalid env options.
    """
    validate(args)
    hooks = hooks or Hooks()
    hooks.refuse("rllib", ("on_new_model", "callbacks"))
    return in_run_folder(args, lambda run: _train_locked(args, run, hooks), locked=locked)


def _start_ray(args: RLlibTrainArgs) -> bool:
    """Connect to ``args.address`` or start a local instance; True if this call started Ray."""
    import ray

    if ray.is_initialized():
        return False
    threads = str(int(args.torch_threads))  # torch in every env runner: OMP/MKL thread count
    env = {"env_vars": {"OMP_NUM_THREADS": threads, "MKL_NUM_THREADS": threads, "PYTHONPATH": _pythonpath()}}
    if args.address:
        ray.init(address=args.address, runtime_env=env, log_to_driver=False)
    else:
        # address="local": a new instance even if a `ray start` cluster (or a stale record of
        # one in /tmp/ray/ray_current_cluster, which ray.init() would otherwise join) exists
        ray.init(
            address="local", num_cpus=int(args.num_cpus or os.cpu_count() or 1), include_dashboard=False,
            runtime_env=env, log_to_driver=False,
        )  # fmt: skip
    return True


def _pythonpath() -> str:
    """The driver's import path for the workers (a source checkout need not be installed)."""
    root = str(Path(__file__).resolve().parents[2])
    parts = [root, *[p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]]
    return os.pathsep.join(dict.fromkeys(parts))


def _agent_steps(result: dict) -> int:
    """Robot-steps sampled in this iteration (summed over the robots)."""
    sampled = result.get("env_runners", {}).get("num_agent_steps_sampled", {})
    if isinstance(sampled, dict):
        return int(sum(float(v) for v in sampled.values()))
    return int(sampled or 0)


def _finite(value) -> float | None:
    """A number, or None for NaN / missing (RLlib reports NaN when no episode ended)."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _iteration_record(result: dict, timesteps: int, seconds: float, agent_steps: int) -> dict:
    """One line of train_metrics.jsonl. An iteration in which no episode ended (episodes longer
    than a batch) has no episode metrics: ``episode_return_mean`` None and ``swarm`` {}."""
    runners = result.get("env_runners", {})
    swarm = {k: _finite(v) for k, v in dict(runners.get("swarm", {})).items()}
    return {
        "timesteps": int(timesteps),
        "iteration": int(result.get("training_iteration", 0)),
        "episode_return_mean": _finite(runners.get("episode_return_mean")),
        "episodes": int(_finite(runners.get("num_episodes")) or 0),  # NaN when none ended
        "swarm": {k: v for k, v in swarm.items() if v is not None},
        "seconds": seconds,
        "agent_steps_per_second": agent_steps / seconds if seconds > 0 else None,
    }


def _progress_line(record: dict) -> str:
    swarm, ret = record["swarm"], record["episode_return_mean"]
    episodes = (
        f"{record['episodes']} episodes: return {ret:.2f}, inside {swarm.get('inside_fraction', 0.0):.3f}, "
        f"collisions {swarm.get('collisions', 0.0):.2f}"
        if ret is not None and swarm
        else "no episode ended"
    )
    return (
        f"iter {record['iteration']}: {record['timesteps']:,} timesteps, {episodes}, "
        f"{record['agent_steps_per_second']:.0f} robot-steps/s"
    )


def _train_locked(args: RLlibTrainArgs, run: Path, hooks: Hooks) -> Path:
    """The steps of ``train``, in order: the run folder, the config, Ray and the algorithm,
    the training loop, the final checkpoint and summary."""
    from agents.rllib.quiet import silence_known_warnings

    silence_known_warnings()  # RLlib's own notices (token auth, new API stack, ...): one filter each
    import ray
    import torch

    resume_from, history = _prepare_run_folder(args, run)
    start = 0 if resume_from is None else resume_from[1]
    torch.set_num_threads(args.torch_threads)
    started = _start_ray(args)  # before config.json: a cluster that cannot be joined leaves no run
    algo = None
    try:
        _write_config(args, run, resume_from, history, hooks)
        algo = build_algorithm_config(args).build_algo()
        if resume_from is not None:
            algo.restore_from_path(str(resume_from[0].resolve()))
            print(f"resuming {run} from {resume_from[0].name} at {start} timesteps")
        timesteps, seconds = _train_loop(args, run, algo, start)
        resumed = resume_from is not None
        _save_outputs(args, run, algo, start=start, timesteps=timesteps, seconds=seconds, resumed=resumed)
    finally:
        if algo is not None:
            algo.stop()
        if started:
            ray.shutdown()
    return run


def _prepare_run_folder(args: RLlibTrainArgs, run: Path):
    """Refuse, overwrite or resume the run in ``run`` (``agents.runs.session.prepare_folder``):
    (the newest whole checkpoint (path, steps) or None, the run's earlier resumes). A
    checkpoint is restored only if this user signed it; checkpoints that are all damaged are a
    one-line ResumeError that deletes nothing."""
    from agents.rllib.checkpoints import latest_checkpoint
    from agents.runs.checkpoints import find_checkpoints
    from agents.runs.resume import ResumeError, require_trusted

    def find(run: Path):
        point = latest_checkpoint(run)  # past damaged newer ones, with a warning line
        if point is None and find_checkpoints(run, RLLIB_CHECKPOINTS):
            raise ResumeError(
                f"cannot resume {run}: none of its checkpoints is whole (see the warning above); nothing "
                "was deleted; restore one, or start over with --overwrite"
            )
        if point is not None:
            require_trusted(run, point[0])  # restoring unpickles: only this user's signed checkpoints
        return point

    found = prepare_folder(
        args, run, "rllib", artefacts=RUN_ARTEFACTS, keys=_RESUME_KEYS,
        has_checkpoints=lambda r: bool(find_checkpoints(r, RLLIB_CHECKPOINTS)), find=find,
        steps_of=lambda p: int(p[1]),
    )  # fmt: skip
    if args.resume:
        for stale in (run / "checkpoints").glob(".rllib_*"):  # a killed save's temporary folder
            shutil.rmtree(stale, ignore_errors=True)
    return found


def _write_config(args: RLlibTrainArgs, run: Path, resume_from, history: list, hooks: Hooks) -> None:
    """config.json (``agents.runs.session.write_config``) with RLlib's versions."""
    import ray
    import torch

    versions = {"torch": torch.__version__, "ray": ray.__version__}
    write_config(args, run, "rllib", resume_from, history, versions, hooks)


def planned_timesteps(args: RLlibTrainArgs, start: int) -> int:
    """The timestep count a run from ``start`` ends near: RLlib trains whole iterations of
    ``train_batch_size`` robot-steps, so the budget is rounded up to them."""
    remaining = args.timesteps - start
    if remaining <= 0:
        return start
    return start + -(-remaining // args.train_batch_size) * args.train_batch_size


def _train_loop(args: RLlibTrainArgs, run: Path, algo, start: int) -> tuple[int, float]:
    """``algo.train()`` until ``args.timesteps`` robot-steps (or ``max_minutes``): one JSON line,
    TensorBoard scalars and (verbose) one printed line per iteration, a checkpoint every
    ``checkpoint_freq``. Returns (the timesteps reached, the seconds it took)."""
    from torch.utils.tensorboard import SummaryWriter

    from agents.rllib.quiet import tensorboard_scalars
    from agents.runs.files import append_jsonl

    timesteps, t0 = start, time.monotonic()
    next_checkpoint = start + args.checkpoint_freq if args.checkpoint_freq else math.inf
    planned = planned_timesteps(args, start)
    if planned != args.timesteps and planned > start:
        print(
            f"timesteps: {args.timesteps:,} rounded up to about {planned:,} (whole PPO iterations of "
            f"train_batch_size = {args.train_batch_size:,} robot-steps; RLlib may sample a few more)"
        )
    writer = SummaryWriter(str(run / "tb" / "rllib_ppo"))
    try:
        while timesteps < args.timesteps:
            t_iter = time.monotonic()
            try:
                result = algo.train()
            except KeyboardInterrupt:  # the last whole iteration's state is what is saved
                from agents.runs.folder import TrainingInterrupted

                _save_checkpoint(run, algo, timesteps)
                raise TrainingInterrupted(run, checkpoint_dir_of(run, timesteps), timesteps) from None
            steps = _agent_steps(result)
            timesteps += steps
            record = _iteration_record(result, timesteps, time.monotonic() - t_iter, steps)
            append_jsonl(run / "train_metrics.jsonl", record)
            for name, value in tensorboard_scalars(result).items():
                writer.add_scalar(name, value, timesteps)
            writer.flush()
            if args.verbose:
                print(_progress_line(record), flush=True)
            if timesteps >= next_checkpoint and timesteps < args.timesteps:
                _save_checkpoint(run, algo, timesteps)
                next_checkpoint = timesteps + args.checkpoint_freq
            if args.max_minutes is not None and time.monotonic() - t0 > 60.0 * args.max_minutes:
                print(f"stopping after {args.max_minutes} minutes at {timesteps:,} timesteps")
                break
    finally:
        writer.close()
    return timesteps, time.monotonic() - t0


def checkpoint_dir_of(run: Path, timesteps: int) -> Path:
    return RLLIB_CHECKPOINTS.path(run, timesteps)


def _save_checkpoint(run: Path, algo, timesteps: int) -> None:
    """``checkpoints/rllib_<timesteps>_steps/``, written to a temporary folder and renamed."""
    from agents.rllib.checkpoints import checkpoint_dir, save_checkpoint

    save_checkpoint(checkpoint_dir(run, timesteps), algo)  # + pickle-free weights and a manifest


def _save_outputs(
    args: RLlibTrainArgs, run: Path, algo, *, start: int, timesteps: int, seconds: float, resumed: bool
) -> None:
    """The final checkpoint (unless a resumed run trained nothing) and train_summary.json."""
    from agents.runs.files import atomic_write_text

    if timesteps > start or not resumed:
        _save_checkpoint(run, algo, timesteps)
    else:
        print(f"{run}: already at {start} >= {args.timesteps} timesteps; nothing to train")
    trained = timesteps - start
    summary = {
        "num_timesteps": int(timesteps),
        "trained_timesteps": int(trained),
        "timesteps_requested": int(args.timesteps),
        "seconds": seconds,
        "timesteps_per_second": trained / seconds if seconds > 0 else None,
        "num_env_runners": int(args.num_env_runners),
    }
    atomic_write_text(run / "train_summary.json", json.dumps(summary, indent=2))


# ---------------------------------------------------------------------------------- the CLI
def parse_args(argv: list[str] | None = None) -> RLlibTrainArgs:
    """RLlibTrainArgs from ``swarm-env train --backend rllib`` arguments (``agents.runs.cli``)."""
    from agents.runs.cli import parse_args as _parse

    return _parse(argv, "rllib")


def main(argv: list[str] | None = None) -> int:
    """``swarm-env train --backend rllib`` (``agents.runs.cli.main``)."""
    from agents.runs.cli import main as _main

    return _main(["--backend", "rllib", *(sys.argv[1:] if argv is None else argv)])
