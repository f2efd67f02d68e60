"""Train MAPPO / IPPO on ``SwarmTorchRLEnv`` into a run folder of the run layer (``agents.runs``).

    swarm-env train --backend torchrl --algo mappo --scenario convergence --set num_robots=30 \\
        --timesteps 2000000 --max-minutes 60 --out runs/conv-mappo
    swarm-env train --backend torchrl --out runs/conv-mappo --resume --timesteps 4000000   # continue
    swarm-env evaluate --policy runs/conv-mappo                                           # as any run

    from agents.torchrl.train import TorchRLTrainArgs, train
    run = train(TorchRLTrainArgs(algo="ippo", timesteps=500_000, out="runs/conv-ippo"))

The run folder (the run layer's layout, ``agents.runs.folder``):

| path                                   | what                                                         |
|----------------------------------------|--------------------------------------------------------------|
| config.json                            | ``RunConfig``: ``"backend": "torchrl"``, the shared arguments, the options (algo, ...) |
| checkpoints/torchrl_<t>_steps.pt       | every ``checkpoint_freq`` robot-steps, at the end and at Ctrl-C: state_dicts of actor, critic, optimizer, reward scaler, the policy's weights, numbers |
| model.pt                               | the policy's weights (``GaussianHead``) and its timesteps    |
| train_metrics.jsonl                    | one line per finished training world: timesteps, its episode metrics |
| train_summary.json                     | num_timesteps, seconds, timesteps_per_second, stopped        |
| tb/<algo>/                             | TensorBoard: losses, mean reward, throughput, ``swarm/<metric>`` of the finished worlds |

Every file is written atomically; checkpoints and model.pt hold only tensors and numbers
(``torch.save`` of state_dicts) and are read with ``torch.load(weights_only=True)``: no
pickled objects. ``--resume`` continues from the newest checkpoint that loads (the env, data and
network options must match config.json) and removes what was logged after it; ``--max-minutes``
stops after the rollout that reaches the wall time; Ctrl-C saves a checkpoint of the last whole
rollout and exits with the line to resume. Seeds: torch from ``seed`` (a resumed run from
(seed, timesteps)), world e from ``world_seed`` (default the same seed) + e.
"""

from __future__ import annotations

import copy
import sys
import time
from pathlib import Path

import numpy as np

from agents.runs.checkpoints import TORCHRL_CHECKPOINTS
from agents.runs.files import append_jsonl, atomic_write_bytes
from agents.runs.folder import COMMON_ARTEFACTS, RunExistsError, TrainingInterrupted
from agents.runs.session import (
    Hooks,
    in_run_folder,
    prepare_folder,
    resumed_seed,
    write_config,
    write_summary,
)
from agents.torchrl.args import TorchRLTrainArgs
from agents.torchrl.backend import BACKEND

__all__ = ["TorchRLTrainArgs", "TorchRLHooks", "train", "validate", "RUN_ARTEFACTS", "RunExistsError"]

#: what a run writes into its folder; --overwrite deletes these and nothing else
RUN_ARTEFACTS = (*COMMON_ARTEFACTS, "model.pt")
#: the options that define the env, the data and the networks: a resumed run must keep them
_RESUME_KEYS = BACKEND.resume_keys


#: what a caller adds to a run: the run layer's one ``Hooks`` type (config_extra and
#: policy_env_kwargs; on_new_model and callbacks are refused: there is no SB3 model here)
TorchRLHooks = Hooks


def validate(args: TorchRLTrainArgs):
    """Check the env options before anything is written; returns the EnvConfig."""
    from swarm_env.core import make_config

    if not isinstance(args, TorchRLTrainArgs):
        raise TypeError(f"args must be a TorchRLTrainArgs, got {type(args).__name__}")
    return make_config(args.scenario, **args.env_kwargs)


def train(args: TorchRLTrainArgs, hooks: TorchRLHooks | None = None, *, locked: bool = False) -> Path:
    """Train as ``args`` says; returns the run folder (holding model.pt). ``locked``: the caller
    already holds the run folder's ``RunLock`` (FormationBench's units).

    Raises:
        RunLockedError: another process is writing the run folder.
        RunExistsError: the folder holds a run and neither ``resume`` nor ``overwrite`` is set.
        ResumeError: ``resume`` is set and the run's config.json disagrees or is unreadable.
        TrainingInterrupted: Ctrl-C, after a checkpoint was saved.
        ValueError, TypeError: invalid env options.
    """
    validate(args)
    hooks = hooks or Hooks()
    hooks.refuse("torchrl", ("on_new_model", "callbacks"))
    return in_run_folder(args, lambda run: _train_locked(args, run, hooks), locked=locked)


def _train_locked(args: TorchRLTrainArgs, run: Path, hooks: TorchRLHooks) -> Path:
    """The run folder, config.json, seeds, env and learner, the training loop, the outputs."""
    import torch

    from agents.torchrl.env import SwarmTorchRLEnv

    resume_from, history = _prepare_run_folder(args, run)
    start = 0 if resume_from is None else int(resume_from[1])
    _write_config(args, run, resume_from, history, hooks)
    torch.set_num_threads(args.torch_threads)
    seed = resumed_seed(args.seed, start)
    torch.manual_seed(seed)
    world_seed = seed if args.world_seed is None else int(args.world_seed)
    env = SwarmTorchRLEnv(
        args.num_worlds, args.scenario, seed=world_seed, device=args.device, **args.env_kwargs
    )
    learner = _Learner(args, env, None if resume_from is None else resume_from[2])
    if resume_from is not None:
        _say(args, f"resuming {run} from {resume_from[0].name} at {start} timesteps")
    t0 = time.monotonic()
    snapshot, stopped = _loop(args, run, env, learner, start)
    _save_outputs(args, run, snapshot, start=start, seconds=time.monotonic() - t0, stopped=stopped)
    return run


def _say(args: TorchRLTrainArgs, line: str) -> None:
    if args.verbose:
        print(line, flush=True)


# ---------------------------------------------------------------------------------- run folder
def _load_checkpoint(path: Path) -> tuple[dict | None, str]:
    """(the checkpoint's state, "") or (None, why it cannot be used): read through
    ``agents.runs.trust.torch_load_file`` (stored records, CRC-32 checked, weights only)."""
    from agents.runs.trust import ModelFileError, torch_load_file

    try:
        state = torch_load_file(path)
    except ModelFileError as err:
        return None, str(err).removeprefix(f"{path}: ").removeprefix(f"{path} ")
    if isinstance(state, dict) and {"actor", "critic", "optimizer", "policy"} <= set(state):
        return state, ""
    return None, "not a TorchRL checkpoint (no actor, critic, optimizer, policy)"


def _resume_point(run: Path) -> tuple[Path, int, dict] | None:
    """The newest checkpoint that loads, (path, timesteps, state), with one warning line
    naming the newer ones skipped; None if the run has no checkpoint. Raises ResumeError (one
    line; nothing in the folder changed) if it has checkpoints and none is intact."""
    from agents.runs.checkpoints import find_checkpoints
    from agents.runs.resume import ResumeError

    skipped: list[str] = []
    found = find_checkpoints(run, TORCHRL_CHECKPOINTS)
    for steps, path in found:
        state, why = _load_checkpoint(path)
        if state is not None:
            if skipped:
                print(
                    f"warning: skipping {len(skipped)} newer checkpoint(s) that cannot be resumed from "
                    f"({'; '.join(skipped)}); resuming from {path.name}",
                    file=sys.stderr,
                )
            return path, steps, state
        skipped.append(f"{path.name}: {why}")
    if found:
        raise ResumeError(
            f"cannot resume {run}: none of its {len(found)} checkpoint(s) is intact "
            f"({'; '.join(skipped[:3])}{'; ...' if len(skipped) > 3 else ''}); nothing was deleted; "
            "restore one, or start over with --overwrite"
        )
    return None


def _prepare_run_folder(args: TorchRLTrainArgs, run: Path):
    """Refuse, overwrite or resume the run in ``run`` (``agents.runs.session.prepare_folder``):
    (the resume point or None, the run's earlier resumes)."""
    from agents.runs.checkpoints import find_checkpoints

    return prepare_folder(
        args, run, "torchrl", artefacts=RUN_ARTEFACTS, keys=_RESUME_KEYS,
        has_checkpoints=lambda r: bool(find_checkpoints(r, TORCHRL_CHECKPOINTS)), find=_resume_point,
        steps_of=lambda p: int(p[1]), say=lambda line: _say(args, line),
    )  # fmt: skip


def _write_config(args: TorchRLTrainArgs, run: Path, resume_from, history: list, hooks: Hooks) -> None:
    """config.json (``agents.runs.session.write_config``) with TorchRL's versions."""
    import tensordict
    import torch
    import torchrl

    point = None if resume_from is None else (resume_from[0], resume_from[1])
    versions = {
        "torch": torch.__version__,
        "torchrl": torchrl.__version__,
        "tensordict": tensordict.__version__,
    }
    write_config(args, run, "torchrl", point, history, versions, hooks)


def _save(state: dict, path: Path) -> Path:
    """``torch.save(state)`` to ``path`` through ``atomic_write_bytes``: all-or-nothing, and a
    full disk is the one-line ``DiskFullError`` (torch's own writer reports it as a RuntimeError)."""
    import io

    import torch

    buf = io.BytesIO()
    torch.save(state, buf)
    return atomic_write_bytes(path, buf.getvalue())


# ---------------------------------------------------------------------------------- learning
class _Learner:
    """Actor, critic, ClipPPOLoss, Adam and the reward scaler of a run (a checkpoint's, resuming)."""

    def __init__(self, args: TorchRLTrainArgs, env, state: dict | None) -> None:
        import torch

        from agents.torchrl.algorithms import RewardScaler, build_modules, make_loss

        self.args = args
        self.actor, self.critic = build_modules(args, env)
        self.loss = make_loss(args, self.actor, self.critic, masked=getattr(env, "masked", False))
        self.optim = torch.optim.Adam(self.loss.parameters(), lr=args.learning_rate)
        shape = (env.num_worlds, env.num_robots, 1)
        self.scaler = RewardScaler(args.gamma, shape) if args.norm_reward else None
        if state is not None:
            self.actor.load_state_dict(state["actor"])
            self.critic.load_state_dict(state["critic"])
            self.optim.load_state_dict(state["optimizer"])
            if self.scaler is not None:
                self.scaler.load_state_dict(state["reward_scaler"])

    def update(self, data) -> tuple[float, dict]:
        """(the rollout's mean raw reward, the losses) after PPO on the rollout ``data``."""
        from agents.torchrl.algorithms import ppo_update
        from agents.torchrl.env import GROUP

        reward = data.get(("next", GROUP, "reward"))
        raw = float(reward.mean())
        if self.scaler is not None:
            data.set(("next", GROUP, "reward"), self.scaler(reward, data.get(("next", GROUP, "done"))))
        return raw, ppo_update(self.args, self.loss, self.optim, data)

    def state(self, timesteps: int) -> dict:
        """A copy of everything a checkpoint holds (tensors and numbers only)."""
        from agents.torchrl.algorithms import head_of

        state = {"actor": self.actor.state_dict(), "critic": self.critic.state_dict(),
                 "optimizer": self.optim.state_dict(), "policy": head_of(self.actor).state_dict(),
                 "timesteps": int(timesteps)}  # fmt: skip
        if self.scaler is not None:
            state["reward_scaler"] = self.scaler.state_dict()
        return copy.deepcopy(state)


def _log_rollout(
    writer, run: Path, t: int, reward: float, losses: dict, episodes: list[dict], speed: float
) -> None:
    """TensorBoard scalars of one rollout, one train_metrics.jsonl line per finished world."""
    writer.add_scalar("rollout/reward_mean", reward, t)
    writer.add_scalar("time/robot_steps_per_s", speed, t)
    for k, v in losses.items():
        writer.add_scalar(f"train/{k}", v, t)
    for episode in episodes:
        append_jsonl(run / "train_metrics.jsonl", {"timesteps": int(t), **episode})
    if episodes:
        writer.add_scalar("swarm/episodes", len(episodes), t)
        for key in episodes[0]:
            vals = [float(e[key]) for e in episodes if isinstance(e.get(key), int | float | bool)]
            if vals:
                writer.add_scalar(f"swarm/{key}", float(np.mean(vals)), t)


def _loop(args: TorchRLTrainArgs, run: Path, env, learner: _Learner, start: int) -> tuple[dict, str]:
    """Collect and learn whole rollouts until ``timesteps`` or ``max_minutes``; checkpoints every
    ``checkpoint_freq``; Ctrl-C saves the last whole rollout's state. Returns (that state, why
    it stopped: "timesteps", "max_minutes" or "already_reached")."""
    from torch.utils.tensorboard import SummaryWriter
    from torchrl.collectors import Collector

    t, t0 = start, time.monotonic()
    snapshot = learner.state(t)
    if t >= args.timesteps:
        _say(args, f"{run}: already at {t} >= {args.timesteps} timesteps; nothing to train")
        return snapshot, "already_reached"
    per_rollout = args.n_steps * env.num_worlds * env.num_robots
    planned = start + -(-(args.timesteps - start) // per_rollout) * per_rollout
    if planned != args.timesteps:  # as every backend says it
        print(
            f"timesteps: {args.timesteps:,} rounded up to {planned:,} (whole rollouts of {args.n_steps} steps "
            f"x {env.num_worlds} worlds x {env.num_robots} robots = {per_rollout:,} robot-steps)",
            flush=True,
        )
    freq = int(args.checkpoint_freq)
    next_ckpt = (t // freq + 1) * freq if freq else None
    collector = Collector(env, learner.actor, frames_per_batch=args.n_steps * env.num_worlds, total_frames=-1,
                          device=args.device, auto_register_policy_transforms=False)  # fmt: skip
    writer = SummaryWriter(str(run / "tb" / args.algo))
    stopped = "timesteps"
    try:
        for data in collector:
            reward, losses = learner.update(data)
            t += per_rollout
            snapshot = learner.state(t)
            minutes = (time.monotonic() - t0) / 60
            speed = (t - start) / max(60 * minutes, 1e-9)
            _log_rollout(writer, run, t, reward, losses, env.pop_episode_metrics(), speed)
            _say(args, f"{t:,} timesteps: reward {reward:.4f}, {speed:,.0f} robot-steps/s")
            if next_ckpt is not None and t >= next_ckpt:
                _save(snapshot, TORCHRL_CHECKPOINTS.path(run, t))
                next_ckpt = (t // freq + 1) * freq
            if t >= args.timesteps:
                break
            if args.max_minutes is not None and minutes >= args.max_minutes:
                stopped = "max_minutes"
                break
    except KeyboardInterrupt:
        path = _save(snapshot, TORCHRL_CHECKPOINTS.path(run, snapshot["timesteps"]))
        raise TrainingInterrupted(run, path, snapshot["timesteps"]) from None
    finally:
        collector.shutdown()
        writer.close()
    return snapshot, stopped


def _save_outputs(
    args: TorchRLTrainArgs, run: Path, snapshot: dict, *, start: int, seconds: float, stopped: str
) -> None:
    """The final checkpoint, model.pt and train_summary.json, atomically."""
    t = int(snapshot["timesteps"])
    _save(snapshot, TORCHRL_CHECKPOINTS.path(run, t))
    _save({"policy": snapshot["policy"], "timesteps": t}, run / "model.pt")
    trained = t - start
    write_summary(
        run, num_timesteps=t, trained_timesteps=trained, timesteps_requested=int(args.timesteps),
        seconds=seconds, timesteps_per_second=trained / seconds if seconds > 0 and trained else None,
        stopped=stopped,
    )  # fmt: skip
    _say(
        args,
        f"trained {args.algo} to {t:,} timesteps in {seconds / 60:.1f} min ({stopped}); model {run / 'model.pt'}",
    )
