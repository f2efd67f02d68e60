"""Resuming an SB3 run without unpickling anything: the newest checkpoint set whose model zip,
VecNormalize statistics and replay buffer all read (falling back one set with a warning line);
see ``agents.runs.resume`` for what is common to every backend (the config check, dropping the
discarded branch).

SB3's own ``PPO.load`` unpickles the zip's ``data`` (cloudpickle) and VecNormalize / replay
buffer files are pickles: any of them can run code. Here the model is rebuilt from the run's
config.json (``agents.sb3.train``) and only data is read from the checkpoint set:

| file                                     | read as                                            |
|------------------------------------------|----------------------------------------------------|
| ``rl_model_<t>_steps.zip``: ``data``     | JSON, its plain values only (``num_timesteps``...) |
| ``.zip``: ``*.pth``                      | state dicts, ``torch.load(weights_only=True)`` of  |
|                                          | stored records (``agents.runs.trust``)             |
| ``rl_model_vecnormalize_<t>_steps.json`` | the running statistics as JSON                     |
| ``rl_model_replay_buffer_<t>_steps.npz`` | the buffer's arrays, ``allow_pickle=False``, every |
|                                          | shape compared with the model's before it is read  |
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agents.runs.checkpoints import SB3_CHECKPOINTS, find_checkpoints
from agents.runs.resume import ResumeError
from agents.runs.trust import ModelFileError, check_model_zip, npz_headers, read_member, torch_load_bytes
from agents.sb3.callbacks import BUFFER_FIELDS, checkpoint_paths

__all__ = ["ResumePoint", "checkpoint_steps", "load_resume_point"]

#: the largest ``data`` JSON of a model zip read
MAX_DATA_BYTES = 64 << 20


@dataclass
class ResumePoint:
    """The checkpoint set a run resumes from, read (nothing built yet: ``apply`` loads it into
    the model ``agents.sb3.train`` rebuilds from config.json)."""

    checkpoint: Path
    steps: int
    params: dict[str, Any]
    """the state dicts of the zip's ``.pth`` members: ``policy``, ``policy.optimizer``, ..."""
    variables: dict[str, Any] = field(default_factory=dict)
    """``pytorch_variables.pth`` (SAC's ``log_ent_coef``)"""
    counters: dict[str, int] = field(default_factory=dict)
    """``num_timesteps``, ``_n_updates``, ``_episode_num`` from ``data``"""
    vecnormalize: dict | None = None
    """the VecNormalize statistics (JSON), or None"""
    replay_buffer: Path | None = None
    """the replay buffer's npz (its headers checked; read into the model by ``apply``), or None"""
    warnings: list[str] = field(default_factory=list)

    @property
    def replay_buffer_loaded(self) -> bool:
        return self.replay_buffer is not None

    def apply(self, model) -> None:
        """Load the weights, optimizer state, counters and replay buffer into ``model`` (built
        from config.json). Raises ResumeError (one line) if they do not fit it."""
        import torch

        try:
            model.set_parameters(self.params, exact_match=True, device=model.device)
            for name, value in self.variables.items():
                target = getattr(model, name, None)
                if not isinstance(value, torch.Tensor) or not isinstance(target, torch.Tensor):
                    raise ValueError(f"pytorch variable {name!r} is not a tensor of this model")
                if tuple(value.shape) != tuple(target.shape):
                    raise ValueError(
                        f"{name} has shape {tuple(value.shape)}, the model {tuple(target.shape)}"
                    )
                target.data.copy_(value.data)
        except (RuntimeError, ValueError, KeyError, TypeError, AttributeError) as err:
            first = (str(err).strip().splitlines() or [type(err).__name__])[0][:200]
            raise ResumeError(
                f"cannot resume from {self.checkpoint}: it does not fit the network of the run's "
                f"config.json ({first})"
            ) from None
        model.num_timesteps = int(self.counters.get("num_timesteps", self.steps))
        model._n_updates = int(self.counters.get("_n_updates", 0))
        model._episode_num = int(self.counters.get("_episode_num", 0))
        if self.replay_buffer is not None:
            load_replay_buffer(model, self.replay_buffer)


def checkpoint_steps(run: str | Path) -> list[int]:
    """The steps of the checkpoint zips of a run, newest first (``agents.runs.checkpoints``)."""
    return [steps for steps, _ in find_checkpoints(run, SB3_CHECKPOINTS)]


def read_model_zip(path: Path) -> tuple[dict, dict, dict]:
    """(state dicts, pytorch variables, counters) of an SB3 model zip, nothing unpickled.
    Raises ModelFileError (one line)."""
    names = check_model_zip(path, ("data", "policy.pth"))
    try:
        data = json.loads(read_member(path, "data", MAX_DATA_BYTES))
    except (ValueError, RecursionError, UnicodeDecodeError) as err:
        raise ModelFileError(f"{path}: data is not JSON ({type(err).__name__})") from None
    counters = {}
    for key in ("num_timesteps", "_n_updates", "_episode_num"):
        value = data.get(key) if isinstance(data, dict) else None
        if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
            counters[key] = int(value)
    if "num_timesteps" not in counters:
        raise ModelFileError(f"{path}: data has no num_timesteps")
    params, variables = {}, {}
    for name in sorted(n for n in names if n.endswith(".pth")):
        state = torch_load_bytes(read_member(path, name), f"{path}: {name}")
        if name == "pytorch_variables.pth":
            if not isinstance(state, dict):
                raise ModelFileError(f"{path}: {name} is not a dict of tensors")
            variables = state
        else:
            params[name[: -len(".pth")]] = state
    return params, variables, counters


def read_vecnormalize(path: Path) -> dict:
    """The VecNormalize statistics JSON of a checkpoint set. Raises ModelFileError."""
    if not path.is_file():
        raise ModelFileError(f"{path.name} missing")
    try:
        if path.stat().st_size > 64 << 20:
            raise ModelFileError(f"{path.name} is larger than 64 MiB")
        stats = json.loads(path.read_text(encoding="utf-8"))
    except ModelFileError:
        raise
    except (OSError, ValueError, UnicodeDecodeError, RecursionError) as err:
        raise ModelFileError(f"{path.name} unreadable ({type(err).__name__})") from None
    if not isinstance(stats, dict) or "ret_var" not in stats:
        raise ModelFileError(f"{path.name} not VecNormalize statistics of this version (no ret_var)")
    return stats


def apply_vecnormalize(norm, stats: dict, where: Path | str) -> None:
    """Set a fresh VecNormalize's running statistics from ``stats``; ResumeError if they do not
    fit its observation size or are not finite."""
    try:
        if norm.norm_obs:
            mean = np.asarray(stats["mean"], dtype=np.float64)
            var = np.asarray(stats["var"], dtype=np.float64)
            if mean.shape != norm.obs_rms.mean.shape or var.shape != norm.obs_rms.var.shape:
                raise ValueError(
                    f"observation statistics of shape {mean.shape}, the env has {norm.obs_rms.mean.shape}"
                )
            norm.obs_rms.mean, norm.obs_rms.var = mean, var
            norm.obs_rms.count = float(stats["count"])
        norm.ret_rms.mean = np.asarray(float(stats["ret_mean"]), dtype=np.float64)
        norm.ret_rms.var = np.asarray(float(stats["ret_var"]), dtype=np.float64)
        norm.ret_rms.count = float(stats["ret_count"])
        values = [norm.ret_rms.mean, norm.ret_rms.var, norm.ret_rms.count]
        if norm.norm_obs:
            values += [norm.obs_rms.mean, norm.obs_rms.var, norm.obs_rms.count]
        if not all(np.isfinite(v).all() for v in values):
            raise ValueError("non-finite values")
    except (KeyError, TypeError, ValueError) as err:
        raise ResumeError(f"cannot resume: {where} does not fit this run's VecNormalize ({err})") from None


def check_replay_buffer(model_buffer_shapes: dict | None, path: Path) -> str | None:
    """Why the npz at ``path`` is not a replay buffer (shapes, if given, compared), or None."""
    if not path.is_file():
        return "missing"
    try:
        headers = npz_headers(path)
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as err:
        return f"unreadable ({type(err).__name__})"
    need = {"observations", "actions", "rewards", "dones", "pos", "full"}
    if not need <= set(headers):
        return "not a replay buffer"
    if model_buffer_shapes is not None:
        for key, (shape, dtype) in model_buffer_shapes.items():
            if key in headers and (headers[key][0] != shape or headers[key][1] != dtype):
                return (
                    f"{key} has shape {headers[key][0]} {headers[key][1]}, the model's buffer {shape} {dtype}"
                )
    return None


def load_replay_buffer(model, path: Path) -> None:
    """Read the npz into ``model.replay_buffer`` after comparing every array's shape and dtype
    with the buffer's (from the headers, before any data is read)."""
    buf = model.replay_buffer
    shapes = {k: (tuple(getattr(buf, k).shape), getattr(buf, k).dtype) for k in BUFFER_FIELDS
              if getattr(buf, k, None) is not None}  # fmt: skip
    problem = check_replay_buffer(shapes, path)
    if problem is not None:
        raise ResumeError(f"cannot resume: {path} does not fit this run's replay buffer ({problem})")
    with np.load(path, allow_pickle=False) as npz:
        for key in shapes:
            if key in npz.files:
                getattr(buf, key)[...] = npz[key]
        buf.pos = int(npz["pos"])
        buf.full = bool(npz["full"])
    if not 0 <= buf.pos < buf.buffer_size:
        raise ResumeError(f"cannot resume: {path}: pos {buf.pos} is outside the buffer")


def load_resume_point(
    run: str | Path,
    *,
    vecnormalize: bool,
    replay_buffer: bool,
    partial: bool = False,
) -> ResumePoint | None:
    """Read the newest complete checkpoint set of a run.

    A set is complete when its model zip reads and, where the run uses them, its VecNormalize
    statistics and replay buffer read. Damaged or incomplete newer sets are skipped with one
    warning line (in ``ResumePoint.warnings``). If no set is complete, ``partial=True`` resumes
    from the newest readable model zip without the missing pieces (fresh VecNormalize
    statistics, an empty replay buffer), with a warning saying so.

    Returns:
        The ResumePoint, or None if the run has no checkpoint at all.

    Raises:
        ResumeError: there are checkpoints but none can be resumed from (as asked); nothing
            in the run folder is changed.
    """
    run = Path(run)
    steps_list = checkpoint_steps(run)
    if not steps_list:
        return None
    skipped: list[str] = []
    partial_candidate: ResumePoint | None = None
    for steps in steps_list:
        paths = checkpoint_paths(run / "checkpoints", steps)
        try:
            params, variables, counters = read_model_zip(paths["model"])
        except ModelFileError as err:
            skipped.append(f"{paths['model'].name}: {str(err).removeprefix(str(paths['model']) + ': ')}")
            continue
        point = ResumePoint(paths["model"], steps, params, variables, counters)
        missing = []
        if vecnormalize:
            try:
                point.vecnormalize = read_vecnormalize(paths["vecnormalize_json"])
            except ModelFileError as err:
                missing.append(str(err))
        if replay_buffer:
            why = check_replay_buffer(None, paths["replay_buffer"])
            if why is None:
                point.replay_buffer = paths["replay_buffer"]
            else:
                missing.append(f"{paths['replay_buffer'].name} {why}")
        if missing:
            skipped.append(f"{paths['model'].name}: {', '.join(missing)}")
            if partial_candidate is None:
                point.warnings.append(
                    f"warning: --resume-partial: resuming from {paths['model'].name} without "
                    f"{', '.join(missing)} (fresh statistics / empty buffer)"
                )
                partial_candidate = point
            continue
        if skipped:
            point.warnings.append(
                f"warning: skipping {len(skipped)} newer checkpoint(s) that cannot be resumed from "
                f"({'; '.join(skipped)}); resuming from {paths['model'].name}"
            )
        return point
    if partial and partial_candidate is not None:
        return partial_candidate
    hint = (
        "pass --resume-partial to resume without the missing pieces, or --overwrite to start over"
        if partial_candidate is not None and not partial
        else "use --overwrite to start over"
    )
    raise ResumeError(f"cannot resume {run}: no complete checkpoint ({'; '.join(skipped)}); {hint}")
