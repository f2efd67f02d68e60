"""Train one shared policy for every robot with Stable-Baselines3 (PPO or SAC), CleanRL style.

Read it top to bottom: the arguments (one dataclass, a docstring per field), then ``train``:
the run folder and its config, the seeding block, the environments, the model, the
callbacks, learning, saving.

    swarm-env train --scenario convergence --algo ppo --residual \\
        --set radius=50 --set num_robots=30 --timesteps 2000000 --out runs/residual-r50
    swarm-env train --out runs/residual-r50 --resume --timesteps 4000000   # continue

The run folder (``--out``):

| path                                   | what                                               |
|----------------------------------------|----------------------------------------------------|
| config.json                            | the arguments, env options and versions            |
| model.zip, vecnormalize.pkl (+ .json)  | the final model and VecNormalize statistics (the   |
|                                        | JSON is what evaluation reads: no pickle)          |
| checkpoints/rl_model_<t>_steps.zip     | every ``checkpoint_freq`` steps and at the end,    |
| (+ _vecnormalize_ .json/.pkl,          | what ``--resume`` continues from (it reads the zip |
|  _replay_buffer_ .npz)                 | as data, the JSON and the npz: no pickle)          |
| eval/evaluations.npz, eval/metrics.jsonl, best/best_model.zip | EvalCallback on fixed seeds |
| train_metrics.jsonl                    | the metrics of every finished training world       |
| train_summary.json                     | timesteps, wall time, throughput                   |
| tb/                                    | TensorBoard (``tensorboard --logdir runs``)        |
| .lock                                  | held (fcntl.flock) by the one process writing here |

Crash safety (``agents.runs.files``, ``agents.runs.resume``, ``agents.sb3.resume``): every file is written to a temporary name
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

import random
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from agents.runs.args import RunArgs
from agents.runs.checkpoints import SB3_CHECKPOINTS
from agents.runs.checkpoints import latest_checkpoint as _latest
from agents.runs.folder import COMMON_ARTEFACTS, RunExistsError, clear_for_new_run
from agents.runs.session import (
    Hooks,
    in_run_folder,
    prepare_folder,
    resumed_seed,
    write_config,
    write_summary,
)
from agents.sb3.backend import BACKEND

__all__ = [
    "TrainArgs", "TrainHooks", "train", "main", "parse_args", "latest_checkpoint", "env_kwargs", "validate",
    "ppo_batch_size", "planned_timesteps", "RunExistsError", "RUN_ARTEFACTS", "clear_for_new_run",
]  # fmt: skip


@dataclass
class TrainArgs(RunArgs):
    """A Stable-Baselines3 run: the shared ``RunArgs`` and SB3's own options below."""

    algo: str = field(default="ppo", metadata={"choices": ("ppo", "sac")})
    """the SB3 algorithm: "ppo" or "sac\""""
    num_worlds: int = 8
    """E, worlds stepped together; the batch holds E * N robot slots (world e gets seed + e)"""
    world_seed: int | None = None
    """seed the training worlds apart from ``seed``: world e starts from world_seed + e (default:
    the seed; a resumed run draws one from (seed, timesteps))"""
    resume_partial: bool = False
    """with --resume: allow a checkpoint whose VecNormalize statistics or replay buffer are missing"""
    n_steps: int = 128
    """PPO: steps per slot per rollout (a rollout holds n_steps * E * N samples)"""
    batch_size: int | None = None
    """minibatch size (default: PPO the largest divisor of n_steps * E * N up to 2048, SAC 256)"""
    n_epochs: int = 5
    """PPO: passes over each rollout"""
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
    eval_at_start: bool = False
    """also evaluate the untrained model before training (the learning curve's origin; never saved as best/)"""
    device: str = "cpu"
    """torch device"""
    progress_bar: bool = True
    """show SB3's progress bar (tqdm + rich) on a terminal; elsewhere a line per tenth of the budget"""
    verbose: int = 0
    """SB3 verbosity (0, 1, 2)"""

    backend_name: ClassVar[str] = "sb3"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.algo not in ("ppo", "sac"):
            raise ValueError(f"algo must be 'ppo' or 'sac', got {self.algo!r}")
        for name in ("num_worlds", "n_steps", "n_epochs", "eval_worlds"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)!r}")
        if int(self.eval_freq) < 0:
            raise ValueError(f"eval_freq must be >= 0 (0 disables), got {self.eval_freq!r}")
        if self.world_seed is not None and not 0 <= int(self.world_seed) <= 2**32 - 1 - int(self.num_worlds):
            raise ValueError(
                f"world_seed must be an integer in [0, 2**32 - 1 - num_worlds], got {self.world_seed!r}"
            )
        if self.resume_partial and not self.resume:
            raise ValueError("resume_partial only applies with resume")

    @property
    def run_tag(self) -> str:
        return self.algo


def env_kwargs(args: TrainArgs) -> dict:
    """The env options of a run: residual, residual_scale and the overrides."""
    return args.env_kwargs


def latest_checkpoint(run_dir: str | Path) -> tuple[Path, int] | None:
    """The newest ``checkpoints/rl_model_<t>_steps.zip`` of a run and its t, or None."""
    return _latest(run_dir, SB3_CHECKPOINTS)


# Fields that must match when resuming (they define the env, the data and the network).
_RESUME_KEYS = BACKEND.resume_keys

# What a run writes into its folder; --overwrite deletes these and nothing else.
RUN_ARTEFACTS = (*COMMON_ARTEFACTS, "model.zip", "vecnormalize.pkl", "vecnormalize.json", "eval", "best")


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
    returns the EnvConfig (of the first swarm size with ``num_robots_choices``, which only
    ``SwarmVecEnv`` knows: it is checked as SwarmVecEnv checks it). Raises ValueError/TypeError
    naming the problem."""
    from agents.sb3.vecenv import check_sizes
    from swarm_env.core import make_config

    kwargs = env_kwargs(args)
    choices = kwargs.pop("num_robots_choices", None)
    if choices is not None:
        sizes = check_sizes(choices, args.num_worlds, kwargs)
        if args.eval_worlds < len(sizes):  # the evaluation env is split over the sizes too
            raise ValueError(f"eval_worlds={args.eval_worlds} is fewer than the {len(sizes)} swarm sizes {sizes} "
                             "of num_robots_choices: every size needs a world")  # fmt: skip
        if args.eval_freq:
            raise ValueError(f"num_robots_choices={list(sizes)} trains on several swarm sizes; evaluation during "
                             "training needs one: set eval_freq 0 and evaluate the run afterwards")  # fmt: skip
        kwargs["num_robots"] = sizes[0]
    return make_config(args.scenario, **kwargs)


#: what a caller adds to a run: the run layer's one ``Hooks`` type (the name stays for callers)
TrainHooks = Hooks


def train(args: TrainArgs, hooks: TrainHooks | None = None, *, locked: bool = False) -> Path:
    """Train as ``args`` says; returns the run folder (holding model.zip). ``locked``: the
    caller already holds the run folder's ``RunLock`` (FormationBench's units).

    The run folder is locked for the whole training (``agents.runs.files.RunLock``); every file
    is written atomically; ``--resume`` continues from the newest complete checkpoint set
    (``agents.sb3.resume``) and removes what was logged after it.

    Raises:
        RunLockedError: another process is writing the run folder.
        RunExistsError: the folder holds a run and neither ``resume`` nor ``overwrite`` is set.
        ResumeError: ``resume`` is set and the run cannot be resumed (see its message).
        ValueError, TypeError: invalid env options.
    """
    validate(args)  # invalid env options raise before anything is written
    return in_run_folder(args, lambda run: _train_locked(args, run, hooks or Hooks()), locked=locked)


def _train_locked(args: TrainArgs, run: Path, hooks: TrainHooks) -> Path:
    """The steps of ``train``, each its own function, in order: the run folder, the config,
    the seeding block, the environments, the model, the callbacks, learning, saving."""
    resume_from, history = _prepare_run_folder(args, run)
    start_steps = 0 if resume_from is None else resume_from.steps
    _write_config(args, run, resume_from, history, hooks)
    seed = _seed_everything(args, resume_from)
    vec, env, eval_env = _make_envs(args, seed, resume_from)
    model = _make_model(args, run, env, vec.num_envs, seed, resume_from)
    if args.world_seed is not None:  # SB3's set_random_seed called env.seed(seed): the worlds' seeds win
        vec.seed(args.world_seed)
    if resume_from is None and hooks.on_new_model is not None:
        hooks.on_new_model(model)
    callbacks = _make_callbacks(args, run, vec, eval_env)
    if hooks.callbacks is not None:
        callbacks += list(hooks.callbacks(vec))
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


def _prepare_run_folder(args: TrainArgs, run: Path):
    """Refuse, overwrite or resume the run in ``run`` (``agents.runs.session.prepare_folder``):
    returns (the ResumePoint or None, the run's earlier resumes)."""
    from agents.sb3.resume import checkpoint_steps, load_resume_point

    def find(run: Path):
        return load_resume_point(
            run, vecnormalize=_uses_vecnormalize(args), replay_buffer=args.algo == "sac",
            partial=args.resume_partial,
        )  # fmt: skip

    return prepare_folder(
        args, run, "sb3", artefacts=RUN_ARTEFACTS, keys=_RESUME_KEYS,
        has_checkpoints=lambda r: bool(checkpoint_steps(r)), find=find, steps_of=lambda p: p.steps,
    )  # fmt: skip


def _write_config(args: TrainArgs, run: Path, resume_from, history: list, hooks: Hooks) -> None:
    """config.json (``agents.runs.session.write_config``) with SB3's versions."""
    import stable_baselines3
    import torch

    point = None if resume_from is None else (resume_from.checkpoint, resume_from.steps)
    versions = {"torch": torch.__version__, "sb3": stable_baselines3.__version__}
    write_config(args, run, "sb3", point, history, versions, hooks)


def _seed_everything(args: TrainArgs, resume_from) -> int:
    """One seed for Python, numpy, torch and the training worlds; returns it.

    A resumed run draws fresh but reproducible streams from (seed, timesteps so far), so it
    does not replay the episodes of the first part. Training world e starts from seed + e;
    eval world e from eval_seed + e at every evaluation."""
    import torch

    seed = resumed_seed(args.seed, 0 if resume_from is None else resume_from.steps)
    random.seed(seed)
    np.random.seed(seed)  # noqa: NPY002 -- SB3 and torch code may draw from the global numpy RNG
    torch.manual_seed(seed)
    torch.set_num_threads(args.torch_threads)
    return seed


def _make_envs(args: TrainArgs, seed: int, resume_from):
    """(the SwarmVecEnv, the training env wrapped in VecMonitor and VecNormalize -- the
    checkpoint's statistics when resuming --, the evaluation env likewise)."""
    from stable_baselines3.common.vec_env import VecEnv, VecMonitor, VecNormalize

    from agents.sb3.vecenv import SwarmVecEnv

    kwargs = env_kwargs(args)
    vec = SwarmVecEnv(args.num_worlds, args.scenario, seed=seed, **kwargs)
    env: VecEnv = VecMonitor(vec)
    eval_env: VecEnv = VecMonitor(SwarmVecEnv(args.eval_worlds, args.scenario, seed=args.eval_seed, **kwargs))
    if _uses_vecnormalize(args):
        env = VecNormalize(env, norm_obs=args.norm_obs, norm_reward=args.norm_reward, gamma=args.gamma)
        if resume_from is not None and resume_from.vecnormalize is not None:
            from agents.sb3.resume import apply_vecnormalize

            apply_vecnormalize(env, resume_from.vecnormalize, resume_from.checkpoint)
        eval_env = VecNormalize(
            eval_env, training=False, norm_obs=args.norm_obs, norm_reward=False, gamma=args.gamma
        )
    return vec, env, eval_env


def _make_model(args: TrainArgs, run: Path, env, num_envs: int, seed: int, resume_from):
    """A new PPO or SAC from the arguments; when resuming, the checkpoint's weights, optimizer
    state, counters and replay buffer loaded into it (nothing unpickled: ``agents.sb3.resume``)."""
    from stable_baselines3 import PPO, SAC

    from agents.policies import policy_kwargs

    tb = str(run / "tb")
    log_std = args.log_std_init if args.log_std_init is not None else (-1.0 if args.residual else 0.0)
    common: dict[str, Any] = dict(
        learning_rate=args.learning_rate,
        gamma=args.gamma,
        policy_kwargs=policy_kwargs(args.algo, args.net_arch, log_std),
        tensorboard_log=tb,
        seed=seed,
        device=args.device,
        verbose=args.verbose,
    )
    model: Any
    if args.algo == "ppo":
        batch = args.batch_size or ppo_batch_size(args.n_steps * num_envs)
        model = PPO(
            "MlpPolicy", env, n_steps=args.n_steps, batch_size=batch, n_epochs=args.n_epochs,
            ent_coef=args.ent_coef, **common,
        )  # fmt: skip
    else:
        model = SAC(
            "MlpPolicy", env, buffer_size=args.buffer_size, learning_starts=args.learning_starts,
            batch_size=args.batch_size or 256, gradient_steps=args.gradient_steps, **common,
        )  # fmt: skip
    if resume_from is not None:  # the network rebuilt from the run's config; the checkpoint's data in it
        resume_from.apply(model)
        model.set_random_seed(seed)
        print(f"resuming {run} from {resume_from.checkpoint.name} at {model.num_timesteps} timesteps")
    return model


def _make_callbacks(args: TrainArgs, run: Path, vec, eval_env) -> list:
    """Episode metrics, checkpoints, evaluations and the wall-clock limit, as ``args`` asks
    (frequencies are in robot-steps; SB3 counts vector-env steps of ``vec.num_envs``)."""
    from stable_baselines3.common.callbacks import BaseCallback

    from agents.sb3.callbacks import Checkpoints, EpisodeMetrics, SwarmEvalCallback, WallClockLimit

    per_call = vec.num_envs
    mixed = len(vec.sizes) > 1  # num_robots_choices: worlds of several swarm sizes
    N = None if mixed else vec.num_robots
    callbacks: list[BaseCallback] = [
        EpisodeMetrics(vec.world_first_slot if mixed else N, run / "train_metrics.jsonl")
    ]
    if args.checkpoint_freq:
        callbacks.append(
            Checkpoints(
                save_freq=max(args.checkpoint_freq // per_call, 1),
                save_path=str(run / "checkpoints"),
                save_vecnormalize=_uses_vecnormalize(args),
                save_replay_buffer=args.algo == "sac",
            )
        )
    if args.eval_freq and N is not None:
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
                eval_at_start=args.eval_at_start,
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
        from agents.sb3.callbacks import ProgressLines, on_terminal

        bar = args.progress_bar and on_terminal()  # tqdm only on a terminal, a line per tenth otherwise
        lines = [ProgressLines(planned - model.num_timesteps)] if args.progress_bar and not bar else []
        stop = _stop_on_ctrl_c()
        try:
            with stop.catching():
                model.learn(
                    total_timesteps=planned - model.num_timesteps,
                    callback=CallbackList([*callbacks, *lines, stop]),
                    tb_log_name=args.algo,
                    reset_num_timesteps=not resumed,
                    progress_bar=bar,
                )
        except KeyboardInterrupt:  # a second Ctrl-C, or one outside the env steps
            _interrupted(args, run, model)
        if stop.requested:
            _interrupted(args, run, model)
    else:
        print(f"{run}: already at {model.num_timesteps} >= {args.timesteps} timesteps; nothing to train")
    seconds = time.monotonic() - t0
    if getattr(model, "_logger", None) is not None:
        model.logger.close()  # flush TensorBoard's buffered events (SB3 leaves the writer open)
    return planned, seconds


def _stop_on_ctrl_c():
    """A callback that takes Ctrl-C (SIGINT) as a request: within its ``catching()`` the signal
    handler only sets ``requested``, and the callback ends ``learn`` at the next env step, so the
    interruption never lands inside SB3's, torch's or TensorBoard's code (a KeyboardInterrupt
    raised there can leave a lock held and hang the checkpoint that follows). A second Ctrl-C
    interrupts at once. Outside the main thread (no signal handler can be set) it does nothing."""
    import contextlib
    import signal
    import threading

    from stable_baselines3.common.callbacks import BaseCallback

    class StopOnCtrlC(BaseCallback):
        requested = False

        def _on_step(self) -> bool:
            return not self.requested

        @contextlib.contextmanager
        def catching(self):
            if threading.current_thread() is not threading.main_thread():
                yield
                return
            previous = signal.getsignal(signal.SIGINT)

            def request(signum, frame) -> None:
                self.requested = True
                signal.signal(signal.SIGINT, previous)  # the next Ctrl-C is a KeyboardInterrupt

            signal.signal(signal.SIGINT, request)
            try:
                yield
            finally:
                signal.signal(signal.SIGINT, previous)

    return StopOnCtrlC()


def _interrupted(args: TrainArgs, run: Path, model) -> None:
    """Ctrl-C inside ``learn``: save a checkpoint set at the interruption (what ``--resume``
    continues from) and raise TrainingInterrupted with the one line to print."""
    from agents.runs.folder import TrainingInterrupted, close_progress_bars
    from agents.sb3.callbacks import save_checkpoint

    close_progress_bars()
    if getattr(model, "_logger", None) is not None:
        model.logger.close()
    path = save_checkpoint(
        model, run / "checkpoints", vecnormalize=_uses_vecnormalize(args), replay_buffer=args.algo == "sac"
    )
    raise TrainingInterrupted(run, path, int(model.num_timesteps)) from None


def _save_outputs(
    args: TrainArgs, run: Path, model, env, *, start_steps: int, planned: int, seconds: float
) -> None:
    """The final checkpoint set, vecnormalize.pkl, model.zip and train_summary.json, every
    file atomically (the checkpoint set's zip last)."""
    from agents.runs.files import atomic_save
    from agents.sb3.callbacks import save_checkpoint

    use_vecnorm = _uses_vecnormalize(args)
    save_checkpoint(model, run / "checkpoints", vecnormalize=use_vecnorm, replay_buffer=args.algo == "sac")
    if use_vecnorm:
        from agents.sb3.weights import save_vecnormalize_stats

        atomic_save(run / "vecnormalize.pkl", lambda tmp: env.save(str(tmp)))
        save_vecnormalize_stats(env, run / "vecnormalize.json")  # what evaluation reads (no pickle)
    atomic_save(run / "model.zip", lambda tmp: model.save(tmp))
    trained = model.num_timesteps - start_steps
    write_summary(
        run,
        num_timesteps=int(model.num_timesteps),
        trained_timesteps=int(trained),
        timesteps_requested=int(args.timesteps),
        timesteps_planned=int(planned),
        seconds=seconds,
        timesteps_per_second=trained / seconds if seconds > 0 else None,
    )


# ---------------------------------------------------------------------------------- the CLI
def parse_args(argv: list[str] | None = None) -> TrainArgs:
    """TrainArgs from ``swarm-env train`` arguments (``agents.runs.cli``)."""
    from agents.runs.cli import parse_args as _parse

    return _parse(argv, "sb3")


def main(argv: list[str] | None = None) -> int:
    """``swarm-env train`` / ``swarm-env train`` (``agents.runs.cli.main``)."""
    from agents.runs.cli import main as _main

    return _main(sys.argv[1:] if argv is None else argv)
