"""Train one shared policy for every robot with Stable-Baselines3 (PPO or SAC), CleanRL style.

Read it top to bottom: the arguments (one dataclass, a docstring per field), then ``train``:
the run folder and its config, the seeding block, the environments, the model, the
callbacks, learning, saving.

    python -m agents.train --scenario convergence --algo ppo --residual \\
        --set radius=50 --set num_robots=30 --timesteps 2000000 --out runs/residual-r50
    python -m agents.train --out runs/residual-r50 --resume --timesteps 4000000   # continue

The run folder (``--out``):

| path                                   | what                                               |
|----------------------------------------|----------------------------------------------------|
| config.json                            | the arguments, env options and versions            |
| model.zip, vecnormalize.pkl            | the final model and VecNormalize statistics        |
| checkpoints/rl_model_<t>_steps.zip     | every ``checkpoint_freq`` steps and at the end,    |
| (+ _vecnormalize_, _replay_buffer_)    | what ``--resume`` continues from                   |
| eval/evaluations.npz, eval/metrics.jsonl, best/best_model.zip | EvalCallback on fixed seeds |
| train_metrics.jsonl                    | the metrics of every finished training world       |
| train_summary.json                     | timesteps, wall time, throughput                   |
| tb/                                    | TensorBoard (``tensorboard --logdir runs``)        |
| .lock                                  | held (fcntl.flock) by the one process writing here |

Crash safety (``agents.runfiles``, ``agents.resume``): every file is written to a temporary name
in its folder and renamed into place, a checkpoint set's zip last; a second training on the same
folder stops with one line; an existing run is replaced only with ``--overwrite``. ``--resume``
continues from the newest checkpoint set that loads completely (a damaged newer one is skipped
with one warning line; missing VecNormalize statistics or replay buffer are an error unless
``--resume-partial``), requires the run's config.json and the same scenario and options, and
removes what was logged after the checkpoint (JSON lines, evaluations.npz, TensorBoard events),
so the logs read as one run; config.json lists the resumes (``resumes``).

The budget is rounded up to whole collection steps (a PPO rollout of n_steps * E * N
robot-steps), and training says so in one line; every evaluation prints one line (reward,
inside fraction, collisions).

Timesteps count robot-steps: one step of E worlds of N robots is E * N timesteps.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import json
import random
import re
import shutil
import sys
import time
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from baselines.evaluate import jsonable
from swarm_env.overrides import OneLineParser, add_set_argument, parse_overrides

__all__ = [
    "TrainArgs", "train", "main", "latest_checkpoint", "env_kwargs", "validate",
    "ppo_batch_size", "planned_timesteps", "RunExistsError", "RUN_ARTEFACTS", "field_parser",
    "split_backend", "BACKENDS", "clear_for_new_run",
]  # fmt: skip


@dataclass
class TrainArgs:
    """Everything a training run depends on; written to ``config.json`` in the run folder."""

    scenario: str = "convergence"
    """the registered scenario to train on (see ``swarm_env.scenario_names()``)"""
    algo: str = "ppo"
    """the SB3 algorithm: "ppo" or "sac\""""
    residual: bool = True
    """learn a correction on top of the paper's controller (False: learn the force from scratch)"""
    residual_scale: float = 0.3
    """the correction's share of m a_max (residual only)"""
    timesteps: int = 1_000_000
    """total robot-steps to train for (a resumed run counts from its checkpoint)"""
    max_minutes: float | None = None
    """stop after this many minutes of training even if ``timesteps`` is not reached"""
    seed: int = 0
    """seeds Python, numpy, torch and the training worlds (world e gets seed + e)"""
    num_worlds: int = 8
    """E, worlds stepped together; the batch holds E * N robot slots"""
    overrides: dict = field(default_factory=dict)
    """env options, e.g. {"radius": 50, "num_robots": 30, "max_cycles": 3000, "reward_weights": {...}}"""
    out: str | None = None
    """the run folder (default runs/<scenario>-<algo>-<residual|scratch>-s<seed>)"""
    resume: bool = False
    """continue from the newest complete checkpoint in ``out``, keeping its timestep count"""
    resume_partial: bool = False
    """with --resume: allow a checkpoint whose VecNormalize statistics or replay buffer are missing"""
    overwrite: bool = False
    """replace the run already in ``out`` (without it, an existing run is an error unless --resume)"""
    n_steps: int = 128
    """PPO: steps per slot per rollout (a rollout holds n_steps * E * N samples)"""
    batch_size: int | None = None
    """minibatch size (default: PPO the largest divisor of n_steps * E * N up to 2048, SAC 256)"""
    n_epochs: int = 5
    """PPO: passes over each rollout"""
    learning_rate: float = 3e-4
    """Adam learning rate"""
    gamma: float = 0.99
    """discount factor (also used by VecNormalize's reward scaling)"""
    ent_coef: float = 0.0
    """PPO: entropy bonus"""
    net_arch: tuple[int, ...] = (64, 64)
    """hidden layers of the actor and of the critic"""
    log_std_init: float | None = None
    """PPO: initial log std of the Gaussian policy (default -1 for residual, 0 from scratch)"""
    buffer_size: int = 100_000
    """SAC: replay buffer size (transitions)"""
    learning_starts: int = 1_000
    """SAC: robot-steps collected before the first update"""
    gradient_steps: int = 1
    """SAC: gradient steps per vector-env step (one step is E * N transitions)"""
    norm_obs: bool = False
    """VecNormalize the observations (they are already in [-1, 1])"""
    norm_reward: bool = True
    """VecNormalize the rewards by a running estimate of the return's scale"""
    eval_freq: int = 200_000
    """evaluate every this many robot-steps on fixed seeds (0: never)"""
    eval_worlds: int = 2
    """worlds per evaluation, one episode each"""
    eval_seed: int = 10_000
    """eval world e is seeded eval_seed + e at every evaluation"""
    checkpoint_freq: int = 500_000
    """save a checkpoint every this many robot-steps (0: only at the end)"""
    device: str = "cpu"
    """torch device"""
    torch_threads: int = 1
    """torch.set_num_threads (1: the env and SB3 share few cores better)"""
    progress_bar: bool = True
    """show SB3's progress bar (tqdm + rich)"""
    verbose: int = 0
    """SB3 verbosity (0, 1, 2)"""

    def __post_init__(self) -> None:
        if self.algo not in ("ppo", "sac"):
            raise ValueError(f"algo must be 'ppo' or 'sac', got {self.algo!r}")
        if not isinstance(self.overrides, dict):
            raise TypeError(f"overrides must be a dict of env options, got {type(self.overrides).__name__}")
        for name in ("timesteps", "num_worlds", "n_steps", "n_epochs", "eval_worlds", "torch_threads"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)!r}")
        for name in ("eval_freq", "checkpoint_freq"):
            if int(getattr(self, name)) < 0:
                raise ValueError(f"{name} must be >= 0 (0 disables), got {getattr(self, name)!r}")
        if self.resume and self.overwrite:
            raise ValueError("resume and overwrite exclude each other: continue the run or replace it")
        if self.resume_partial and not self.resume:
            raise ValueError("resume_partial only applies with resume")
        if self.max_minutes is not None and not self.max_minutes > 0:
            raise ValueError(f"max_minutes must be > 0 or None, got {self.max_minutes!r}")
        self.net_arch = tuple(int(h) for h in self.net_arch)

    @property
    def run_dir(self) -> Path:
        kind = "residual" if self.residual else "scratch"
        return Path(self.out or f"runs/{self.scenario}-{self.algo}-{kind}-s{self.seed}")


def env_kwargs(args: TrainArgs) -> dict:
    """The env options of a run: residual, residual_scale and the overrides."""
    return {"residual": bool(args.residual), "residual_scale": float(args.residual_scale), **args.overrides}


def latest_checkpoint(run_dir: str | Path) -> tuple[Path, int] | None:
    """The newest ``checkpoints/rl_model_<t>_steps.zip`` of a run and its t, or None."""
    found = []
    for p in (Path(run_dir) / "checkpoints").glob("rl_model_*_steps.zip"):
        m = re.fullmatch(r"rl_model_(\d+)_steps\.zip", p.name)
        if m:
            found.append((int(m.group(1)), p))
    if not found:
        return None
    steps, path = max(found)
    return path, steps


# Fields that must match when resuming (they define the env, the data and the network).
_RESUME_KEYS = ("scenario", "algo", "residual", "residual_scale", "overrides", "num_worlds", "net_arch")


class RunExistsError(FileExistsError):
    """The run folder already holds a run and neither --resume nor --overwrite was given."""


# What a run writes into its folder; --overwrite deletes these and nothing else.
RUN_ARTEFACTS = (
    "config.json", "model.zip", "vecnormalize.pkl", "checkpoints", "eval", "best",
    "train_metrics.jsonl", "train_summary.json", "tb",
)  # fmt: skip


def ppo_batch_size(rollout: int, cap: int = 2048) -> int:
    """The largest minibatch size <= ``cap`` that divides a rollout of ``rollout`` samples
    (n_steps * n_envs), so that no minibatch is truncated."""
    rollout = int(rollout)
    best = 1
    for d in range(1, int(rollout**0.5) + 1):
        if rollout % d == 0:
            for c in (d, rollout // d):
                if best < c <= cap:
                    best = c
    return best


def planned_timesteps(args: TrainArgs, num_envs: int, start: int) -> tuple[int, int]:
    """(the timestep count training will end at, the unit it advances by).

    SB3 stops at the first whole collection step past the budget: a PPO rollout of
    ``n_steps * num_envs`` robot-steps, a SAC vector-env step of ``num_envs``. The budget is
    rounded up to that unit (counted from ``start``, a resumed run's checkpoint)."""
    unit = args.n_steps * num_envs if args.algo == "ppo" else num_envs
    remaining = args.timesteps - start
    if remaining <= 0:
        return start, unit
    return start + -(-remaining // unit) * unit, unit


def validate(args: TrainArgs):
    """Check that the run can be built (env options, batch sizes) before anything is written;
    returns the EnvConfig. Raises ValueError/TypeError naming the problem."""
    from swarm_env.core import make_config

    config = make_config(args.scenario, **env_kwargs(args))
    return config


def train(args: TrainArgs) -> Path:
    """Train as ``args`` says; returns the run folder (holding model.zip).

    The run folder is locked for the whole training (``agents.runfiles.RunLock``); every file
    is written atomically; ``--resume`` continues from the newest complete checkpoint set
    (``agents.resume``) and removes what was logged after it.

    Raises:
        RunLockedError: another process is writing the run folder.
        RunExistsError: the folder holds a run and neither ``resume`` nor ``overwrite`` is set.
        ResumeError: ``resume`` is set and the run cannot be resumed (see its message).
        ValueError, TypeError: invalid env options.
    """
    from agents.runfiles import RunLock

    validate(args)  # invalid env options raise before anything is written
    with RunLock(args.run_dir):
        return _train_locked(args, args.run_dir)


def _train_locked(args: TrainArgs, run: Path) -> Path:
    """The steps of ``train``, each its own function, in order: the run folder, the config,
    the seeding block, the environments, the model, the callbacks, learning, saving."""
    resume_from, history = _prepare_run_folder(args, run)
    start_steps = 0 if resume_from is None else resume_from.steps
    _write_config(args, run, resume_from, history)
    seed = _seed_everything(args, resume_from)
    vec, env, eval_env = _make_envs(args, seed, resume_from)
    model = _make_model(args, run, env, vec.num_envs, seed, resume_from)
    callbacks = _make_callbacks(args, run, vec, eval_env)
    planned, seconds = _learn(args, run, model, vec.num_envs, callbacks, resumed=resume_from is not None)
    _save_outputs(args, run, model, env, start_steps=start_steps, planned=planned, seconds=seconds)
    env.close()
    eval_env.close()
    return run


def _algo_class(algo: str):
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC}[algo]


def _uses_vecnormalize(args: TrainArgs) -> bool:
    return bool(args.norm_obs or args.norm_reward)


def clear_for_new_run(run: Path, artefacts: tuple[str, ...], *, overwrite: bool) -> None:
    """Make ``run`` ready for a new run (of either backend): delete the ``artefacts`` it holds
    if ``overwrite``, else raise RunExistsError naming them. Nothing else in the folder is
    touched."""
    existing = [name for name in artefacts if (run / name).exists()]
    if existing and not overwrite:
        raise RunExistsError(
            f"{run} already holds a run ({', '.join(existing)}); pass --resume to continue it, "
            "--overwrite to replace it, or choose another --out"
        )
    for name in existing:
        path = run / name
        shutil.rmtree(path) if path.is_dir() else path.unlink()


def _prepare_run_folder(args: TrainArgs, run: Path):
    """Refuse, overwrite or resume the run in ``run``: returns (the ResumePoint or None, the
    run's earlier resumes). Resuming checks config.json against ``args``, loads the newest
    complete checkpoint set and drops what was logged after it."""
    from agents.resume import (
        check_same_run,
        checkpoint_steps,
        drop_discarded_branch,
        load_resume_point,
        read_run_config,
    )

    if not args.resume:
        clear_for_new_run(run, RUN_ARTEFACTS, overwrite=args.overwrite)
        return None, []
    history: list = []
    if (run / "config.json").exists() or checkpoint_steps(run):
        old = read_run_config(run)  # a missing or broken config.json is an error here
        new_args = json.loads(json.dumps(jsonable(dataclasses.asdict(args))))
        check_same_run(old["args"], new_args, _RESUME_KEYS)
        history = list(old.get("resumes") or [])
    resume_from = load_resume_point(
        run, _algo_class(args.algo), device=args.device, vecnormalize=_uses_vecnormalize(args),
        replay_buffer=args.algo == "sac", partial=args.resume_partial,
    )  # fmt: skip
    if resume_from is None:
        print(f"--resume: no checkpoint in {run / 'checkpoints'}; starting a new run")
    else:
        for line in resume_from.warnings:
            print(line, file=sys.stderr)
    drop_discarded_branch(run, 0 if resume_from is None else resume_from.steps)
    return resume_from, history


def _write_config(args: TrainArgs, run: Path, resume_from, history: list) -> None:
    """config.json: the arguments, env options, the resumes (this one appended) and versions."""
    import stable_baselines3
    import torch

    from agents.runfiles import atomic_write_text

    if resume_from is not None:
        history = [*history, {"from": str(resume_from.checkpoint), "steps": resume_from.steps}]
    config = {
        "args": dataclasses.asdict(args),
        "env_kwargs": env_kwargs(args),
        "resumed_from": None if resume_from is None else str(resume_from.checkpoint),
        "resumes": history,
        "versions": {
            "python": sys.version.split()[0],
            "torch": torch.__version__,
            "sb3": stable_baselines3.__version__,
        },
    }
    atomic_write_text(run / "config.json", json.dumps(jsonable(config), indent=2))


def _seed_everything(args: TrainArgs, resume_from) -> int:
    """One seed for Python, numpy, torch and the training worlds; returns it.

    A resumed run draws fresh but reproducible streams from (seed, timesteps so far), so it
    does not replay the episodes of the first part. Training world e starts from seed + e;
    eval world e from eval_seed + e at every evaluation."""
    import torch

    seed = (
        args.seed
        if resume_from is None
        else int(np.random.SeedSequence([args.seed, resume_from.steps]).generate_state(1)[0])
    )
    random.seed(seed)
    np.random.seed(seed)  # noqa: NPY002 -- SB3 and torch code may draw from the global numpy RNG
    torch.manual_seed(seed)
    torch.set_num_threads(args.torch_threads)
    return seed


def _make_envs(args: TrainArgs, seed: int, resume_from):
    """(the SwarmVecEnv, the training env wrapped in VecMonitor and VecNormalize -- the
    checkpoint's statistics when resuming --, the evaluation env likewise)."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from agents.sb3 import SwarmVecEnv

    kwargs = env_kwargs(args)
    vec = SwarmVecEnv(args.num_worlds, args.scenario, seed=seed, **kwargs)
    env = VecMonitor(vec)
    eval_env = VecMonitor(SwarmVecEnv(args.eval_worlds, args.scenario, seed=args.eval_seed, **kwargs))
    if _uses_vecnormalize(args):
        if resume_from is not None and resume_from.vecnormalize is not None:
            env = resume_from.vecnormalize
            env.set_venv(VecMonitor(vec))
            env.training = True
        else:
            env = VecNormalize(env, norm_obs=args.norm_obs, norm_reward=args.norm_reward, gamma=args.gamma)
        eval_env = VecNormalize(
            eval_env, training=False, norm_obs=args.norm_obs, norm_reward=False, gamma=args.gamma
        )
    return vec, env, eval_env


def _make_model(args: TrainArgs, run: Path, env, num_envs: int, seed: int, resume_from):
    """The checkpoint's model on ``env`` when resuming, else a new PPO or SAC."""
    from stable_baselines3 import PPO, SAC

    from agents.policies import policy_kwargs

    tb = str(run / "tb")
    if resume_from is not None:
        model = resume_from.model
        model.set_env(env)
        model.tensorboard_log = tb
        model.set_random_seed(seed)
        print(f"resuming {run} from {resume_from.checkpoint.name} at {model.num_timesteps} timesteps")
        return model
    log_std = args.log_std_init if args.log_std_init is not None else (-1.0 if args.residual else 0.0)
    common = dict(
        learning_rate=args.learning_rate,
        gamma=args.gamma,
        policy_kwargs=policy_kwargs(args.algo, args.net_arch, log_std),
        tensorboard_log=tb,
        seed=seed,
        device=args.device,
        verbose=args.verbose,
    )
    if args.algo == "ppo":
        batch = args.batch_size or ppo_batch_size(args.n_steps * num_envs)
        return PPO(
            "MlpPolicy", env, n_steps=args.n_steps, batch_size=batch, n_epochs=args.n_epochs,
            ent_coef=args.ent_coef, **common,
        )  # fmt: skip
    return SAC(
        "MlpPolicy", env, buffer_size=args.buffer_size, learning_starts=args.learning_starts,
        batch_size=args.batch_size or 256, gradient_steps=args.gradient_steps, **common,
    )  # fmt: skip


def _make_callbacks(args: TrainArgs, run: Path, vec, eval_env) -> list:
    """Episode metrics, checkpoints, evaluations and the wall-clock limit, as ``args`` asks
    (frequencies are in robot-steps; SB3 counts vector-env steps of ``vec.num_envs``)."""
    from agents.callbacks import Checkpoints, EpisodeMetrics, SwarmEvalCallback, WallClockLimit

    per_call, N = vec.num_envs, vec.num_robots
    callbacks = [EpisodeMetrics(N, run / "train_metrics.jsonl")]
    if args.checkpoint_freq:
        callbacks.append(
            Checkpoints(
                save_freq=max(args.checkpoint_freq // per_call, 1),
                save_path=str(run / "checkpoints"),
                save_vecnormalize=_uses_vecnormalize(args),
                save_replay_buffer=args.algo == "sac",
            )
        )
    if args.eval_freq:
        callbacks.append(
            SwarmEvalCallback(
                eval_env,
                num_robots=N,
                eval_seed=args.eval_seed,
                eval_freq=max(args.eval_freq // per_call, 1),
                n_eval_episodes=args.eval_worlds * N,  # one episode per slot = per robot
                log_path=str(run / "eval"),
                best_model_save_path=str(run / "best"),
                deterministic=True,
                warn=False,
                verbose=args.verbose,
                print_summary=True,
            )
        )
    if args.max_minutes is not None:
        callbacks.append(WallClockLimit(args.max_minutes * 60.0, verbose=1))
    return callbacks


def _learn(
    args: TrainArgs, run: Path, model, num_envs: int, callbacks: list, *, resumed: bool
) -> tuple[int, float]:
    """Train up to the budget rounded up to whole collection steps (said in one line);
    returns (the planned timestep count, the seconds it took)."""
    from stable_baselines3.common.callbacks import CallbackList

    planned, unit = planned_timesteps(args, num_envs, model.num_timesteps)
    if planned != args.timesteps and planned > model.num_timesteps:
        what = (
            f"rollouts of {args.n_steps} steps x {num_envs} slots"
            if args.algo == "ppo"
            else f"vector-env steps of {num_envs} slots"
        )
        print(
            f"timesteps: {args.timesteps:,} rounded up to {planned:,} (whole {what} = {unit:,} robot-steps)"
        )
    t0 = time.monotonic()
    if planned > model.num_timesteps:
        model.learn(
            total_timesteps=planned - model.num_timesteps,
            callback=CallbackList(callbacks),
            tb_log_name=args.algo,
            reset_num_timesteps=not resumed,
            progress_bar=args.progress_bar,
        )
    else:
        print(f"{run}: already at {model.num_timesteps} >= {args.timesteps} timesteps; nothing to train")
    seconds = time.monotonic() - t0
    if getattr(model, "_logger", None) is not None:
        model.logger.close()  # flush TensorBoard's buffered events (SB3 leaves the writer open)
    return planned, seconds


def _save_outputs(
    args: TrainArgs, run: Path, model, env, *, start_steps: int, planned: int, seconds: float
) -> None:
    """The final checkpoint set, vecnormalize.pkl, model.zip and train_summary.json, every
    file atomically (the checkpoint set's zip last)."""
    from agents.callbacks import save_checkpoint
    from agents.runfiles import atomic_save, atomic_write_text

    use_vecnorm = _uses_vecnormalize(args)
    save_checkpoint(model, run / "checkpoints", vecnormalize=use_vecnorm, replay_buffer=args.algo == "sac")
    if use_vecnorm:
        atomic_save(run / "vecnormalize.pkl", lambda tmp: env.save(str(tmp)))
    atomic_save(run / "model.zip", lambda tmp: model.save(tmp))
    trained = model.num_timesteps - start_steps
    summary = {
        "num_timesteps": int(model.num_timesteps),
        "trained_timesteps": int(trained),
        "timesteps_requested": int(args.timesteps),
        "timesteps_planned": int(planned),
        "seconds": seconds,
        "timesteps_per_second": trained / seconds if seconds > 0 else None,
    }
    atomic_write_text(run / "train_summary.json", json.dumps(summary, indent=2))


# ---------------------------------------------------------------------------------- the CLI
def _field_help(cls=None) -> dict[str, str]:
    """The docstring under each field of a dataclass (default TrainArgs), for --help."""
    try:
        tree = ast.parse(inspect.getsource(cls or TrainArgs))
    except (OSError, TypeError):  # pragma: no cover - source unavailable
        return {}
    body = tree.body[0].body
    out = {}
    for node, nxt in zip(body, body[1:], strict=False):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(nxt, ast.Expr)
            and isinstance(nxt.value, ast.Constant)
        ):
            out[node.target.id] = str(nxt.value.value)
    return out


def build_parser() -> argparse.ArgumentParser:
    """argparse over TrainArgs: --field-name for each field, --set key=value for overrides."""
    parser = OneLineParser(
        prog="swarm-env train",
        description="Train a shared SB3 policy (PPO or SAC) for every robot; see agents/train.py. "
        "--backend rllib trains with Ray RLlib instead (see agents/rllib/train.py and "
        "swarm-env train --backend rllib --help).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    return field_parser(parser, TrainArgs)


def field_parser(parser: argparse.ArgumentParser, cls) -> argparse.ArgumentParser:
    """Add --field-name for each field of the dataclass ``cls`` (its docstring as help; bools
    as --x/--no-x; ``overrides`` as --set KEY=VALUE; ``net_arch`` comma-separated)."""
    helps = _field_help(cls)
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        help_text = helps.get(f.name, "")
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        if f.name == "overrides":
            add_set_argument(parser, help=help_text, dest="overrides")
            continue
        flag = "--" + f.name.replace("_", "-")
        hint = hints[f.name]
        args = typing.get_args(hint)
        base = next((a for a in args if a is not type(None)), hint) if args and type(None) in args else hint
        if base is bool:
            parser.add_argument(
                flag, dest=f.name, action=argparse.BooleanOptionalAction, default=default, help=help_text
            )
        elif f.name == "net_arch":
            parser.add_argument(
                flag, dest=f.name, default=default, help=help_text + " (comma-separated, e.g. 64,64)",
                type=lambda s: tuple(int(h) for h in s.split(",") if h.strip()),
            )  # fmt: skip
        elif f.name == "algo":
            parser.add_argument(flag, dest=f.name, choices=["ppo", "sac"], default=default, help=help_text)
        else:
            parser.add_argument(flag, dest=f.name, type=base, default=default, help=help_text)
    return parser


def parse_args(argv: list[str] | None = None) -> TrainArgs:
    ns = vars(build_parser().parse_args(argv))
    ns["overrides"] = parse_overrides(ns["overrides"])
    return TrainArgs(**ns)


def _user_error(err: Exception) -> int:
    print(f"swarm-env train: error: {' '.join(str(err).split())}", file=sys.stderr)
    return 2


BACKENDS = ("sb3", "rllib")


def split_backend(argv: list[str]) -> tuple[str, list[str]]:
    """(the ``--backend`` value, default "sb3"; the other arguments). Raises ValueError for an
    unknown backend or a missing value."""
    argv, rest, backend = list(argv), [], "sb3"
    i = 0
    while i < len(argv):
        a = argv[i]
        if a == "--backend" or a.startswith("--backend="):
            if "=" in a:
                backend = a.split("=", 1)[1]
            elif i + 1 < len(argv):
                backend, i = argv[i + 1], i + 1
            else:
                raise ValueError(f"--backend needs a value: one of {', '.join(BACKENDS)}")
        else:
            rest.append(a)
        i += 1
    if backend not in BACKENDS:
        raise ValueError(f"unknown --backend {backend!r}; choose one of {', '.join(BACKENDS)}")
    return backend, rest


def main(argv: list[str] | None = None) -> int:
    """``swarm-env train`` / ``python -m agents.train``: parse, train, print the run folder.

    ``--backend rllib`` hands the arguments to ``agents.rllib.train.main`` (Ray RLlib)."""
    from agents.resume import ResumeError
    from agents.runfiles import RunLockedError

    try:
        backend, argv = split_backend(sys.argv[1:] if argv is None else argv)
    except ValueError as err:
        return _user_error(err)
    if backend == "rllib":
        from swarm_env.extras import require

        require("ray.rllib", "ray", "swarm-env train --backend rllib")
        from agents.rllib.train import main as rllib_main

        return rllib_main(argv)
    try:
        args = parse_args(argv)
        validate(args)
    except (TypeError, ValueError) as err:
        return _user_error(err)
    try:
        run = train(args)
    except (RunLockedError, RunExistsError, ResumeError) as err:  # failures inside SB3 stay tracebacks
        return _user_error(err)
    print(f"saved {run / 'model.zip'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
