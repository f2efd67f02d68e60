"""Loading a trained SB3 policy without unpickling anything: run folders are data.

An SB3 ``model.zip`` holds ``data`` (JSON whose non-JSON values -- the spaces, the schedules --
are base64 cloudpickle under ``":serialized:"``), ``policy.pth`` (the policy's ``state_dict``)
and the optimizer's state. ``SB3.load`` unpickles ``data``, so a model.zip from anyone can run
code on load. Evaluating and rendering never call it:

| name                                     | what it does                                              |
|------------------------------------------|-----------------------------------------------------------|
| ``check_model_zip(path)``                | one-line ``ModelFileError`` if the file is a folder, not a |
|                                          | zip, truncated, or would decompress past ``MAX_BYTES``    |
| ``load_sb3_policy(path, config, device)``| the policy rebuilt from config.json (algo, net_arch) and  |
|                                          | the env's spaces, weights from ``policy.pth`` read with   |
|                                          | ``torch.load(weights_only=True)``                         |
| ``save_vecnormalize_stats(vec, path)``   | the observation statistics as JSON (beside the .pkl)      |
| ``load_obs_normalizer(path)``            | those statistics as an ``ObsNormalizer``                  |

``--resume`` unpickles nothing either (``agents.sb3.resume``): the model is rebuilt from
config.json and its weights and optimizer state are read the same way; VecNormalize's
statistics and SAC's replay buffer come from JSON and npz (``allow_pickle=False``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from stable_baselines3.common.policies import BasePolicy

__all__ = [
    "MAX_BYTES",
    "ModelFileError",
    "ObsNormalizer",
    "check_model_zip",
    "load_sb3_policy",
    "save_vecnormalize_stats",
    "load_obs_normalizer",
    "stats_path",
    "trust_pickle",
    "MAX_RATIO",
    "TRUST_ENV",
    "check_sizes",
    "net_arch_of",
]

from agents.runs.trust import (  # noqa: E402 -- the neutral helpers, re-exported for older callers
    MAX_BYTES,
    MAX_RATIO,
    TRUST_ENV,
    ModelFileError,
    check_model_zip,
    check_sizes,
    net_arch_of,
    read_member,
    torch_load_bytes,
    trust_pickle,
)


def _read_member(path: Path, name: str, limit: int = MAX_BYTES) -> bytes:
    """A member's bytes, decompressed in bounded chunks (``agents.runs.trust.read_member``)."""
    return read_member(path, name, limit)


def _num_timesteps(path: Path) -> int | None:
    """``num_timesteps`` from the zip's ``data`` JSON (plain JSON; nothing is unpickled)."""
    try:
        data = json.loads(_read_member(path, "data"))
        value = data.get("num_timesteps") if isinstance(data, dict) else None
        return int(value) if isinstance(value, (int, float)) and math.isfinite(value) else None
    except (ModelFileError, ValueError, RecursionError, UnicodeDecodeError):
        return None


def _spaces(config) -> tuple[Any, Any]:
    """The observation and action spaces of one robot in the run's env (from config.json)."""
    from agents.sb3.vecenv import SwarmVecEnv

    vec = SwarmVecEnv(1, config.scenario, seed=0, **dict(config.env_kwargs))
    try:
        return vec.observation_space, vec.action_space
    finally:
        vec.close()


def state_bytes(module) -> int:
    """The bytes of ``module``'s state dict (what a weights file of it holds)."""
    return sum(
        int(t.numel()) * int(t.element_size()) for t in module.state_dict().values() if hasattr(t, "numel")
    )


@dataclass
class LoadedSB3Model:
    """What ``agents.policies.SB3Policy`` needs of a model: the policy network and its spaces."""

    policy: Any
    observation_space: Any
    action_space: Any
    num_timesteps: int | None = None

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        return self.policy.predict(observation, state, episode_start, deterministic)


def _build_policy(algo: str, obs_space: Any, act_space: Any, kwargs: dict[str, Any]) -> BasePolicy:
    """A fresh PPO (``ActorCriticPolicy``) or SAC (``SACPolicy``) network for the spaces."""
    if algo == "ppo":
        from stable_baselines3.common.policies import ActorCriticPolicy

        return ActorCriticPolicy(obs_space, act_space, lambda _: 0.0, **kwargs)
    from stable_baselines3.sac.policies import SACPolicy

    return SACPolicy(obs_space, act_space, lambda _: 0.0, **kwargs)


def load_sb3_policy(path: str | Path, config, device: str = "cpu") -> LoadedSB3Model:
    """The SB3 policy of the model zip ``path``, rebuilt from ``config`` (a RunConfig: algo,
    net_arch, the env's spaces), its weights from ``policy.pth`` (``weights_only=True``).

    Raises:
        ModelFileError: the zip is unusable, or its weights do not fit config.json's network.
    """
    from agents.policies import policy_kwargs

    path = Path(path)
    check_model_zip(path)
    algo = config.options.get("algo", "ppo")
    if algo not in ("ppo", "sac"):
        raise ModelFileError(f"config.json: the sb3 backend knows algo 'ppo' and 'sac', got {algo!r}")
    obs_space, act_space = _spaces(config)
    arch = net_arch_of(config, int(obs_space.shape[0]))  # bounded before the network is allocated
    kwargs = policy_kwargs(algo, arch, float(config.arguments.get("log_std_init") or 0.0))
    policy = _build_policy(algo, obs_space, act_space, kwargs).to(device)
    expected = state_bytes(policy)  # the weights a file for this network holds, read before any of it
    where = f"{path}: policy.pth"
    state = torch_load_bytes(_read_member(path, "policy.pth", expected + (1 << 20)), where, expected)
    if not isinstance(state, dict):
        raise ModelFileError(f"{where} is not a state dict; refused")
    try:
        policy.load_state_dict(state, strict=True)
    except (RuntimeError, TypeError, AttributeError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ModelFileError(
            f"{path}: its weights do not fit the {algo} network of config.json "
            f"(net_arch {list(arch)}, observation size {obs_space.shape[0]}): {first}"
        ) from None
    policy.set_training_mode(False)
    return LoadedSB3Model(policy, obs_space, act_space, _num_timesteps(path))


# ---------------------------------------------------------------------------------- VecNormalize
def stats_path(pkl: str | Path) -> Path:
    """The JSON statistics written beside a VecNormalize pickle (same name, ``.json``)."""
    return Path(pkl).with_suffix(".json")


def save_vecnormalize_stats(vec, path: str | Path) -> Path:
    """The observation statistics of a VecNormalize (``vec``) as JSON at ``path``, atomically."""
    from agents.runs.files import atomic_write_text

    rms = getattr(vec, "obs_rms", None) if vec.norm_obs else None  # SB3 keeps none without norm_obs
    stats = {
        "norm_obs": bool(vec.norm_obs),
        "clip_obs": float(vec.clip_obs),
        "epsilon": float(vec.epsilon),
        "mean": [] if rms is None else np.asarray(rms.mean, dtype=np.float64).tolist(),
        "var": [] if rms is None else np.asarray(rms.var, dtype=np.float64).tolist(),
        "count": 0.0 if rms is None else float(rms.count),
        "norm_reward": bool(vec.norm_reward),
        "ret_mean": float(np.asarray(vec.ret_rms.mean)),
        "ret_var": float(np.asarray(vec.ret_rms.var)),
        "ret_count": float(vec.ret_rms.count),
    }
    return atomic_write_text(path, json.dumps(stats))


@dataclass
class ObsNormalizer:
    """VecNormalize's ``normalize_obs`` from its statistics: clip((obs - mean) / sqrt(var + eps))."""

    mean: np.ndarray
    var: np.ndarray
    clip_obs: float = 10.0
    epsilon: float = 1e-8
    norm_obs: bool = True

    def normalize_obs(self, obs: np.ndarray) -> np.ndarray:
        if not self.norm_obs:
            return obs
        out = (obs - self.mean) / np.sqrt(self.var + self.epsilon)
        return np.clip(out, -self.clip_obs, self.clip_obs).astype(np.float32)


def load_obs_normalizer(path: str | Path, size: int | None = None) -> ObsNormalizer:
    """The statistics written by ``save_vecnormalize_stats``; ``size``: the observation size of
    the policy they normalise for (their mean and var must have it). Raises ModelFileError (one
    line naming the file) for malformed statistics, a size that differs from ``size``, or a
    zero variance with ``epsilon`` 0 (a division by zero: every observation would be inf/NaN)."""
    path = Path(path)
    try:
        if path.stat().st_size > 64 << 20:
            raise ModelFileError(f"{path} is larger than 64 MiB; not VecNormalize statistics")
        raw = json.loads(path.read_text(encoding="utf-8"))
        mean = np.asarray(raw["mean"], dtype=np.float64)
        var = np.asarray(raw["var"], dtype=np.float64)
        clip, eps = float(raw.get("clip_obs", 10.0)), float(raw.get("epsilon", 1e-8))
    except ModelFileError:
        raise
    except (OSError, ValueError, KeyError, TypeError, AttributeError, RecursionError) as err:
        raise ModelFileError(f"{path}: not VecNormalize statistics ({type(err).__name__}: {err})") from None
    ok = mean.ndim == 1 and mean.shape == var.shape and np.isfinite(mean).all() and np.isfinite(var).all()
    if (
        not ok
        or (var < 0).any()
        or not (math.isfinite(clip) and clip > 0 and math.isfinite(eps) and eps >= 0)
    ):
        raise ModelFileError(
            f"{path}: VecNormalize statistics are malformed (shapes, negative or non-finite values)"
        )
    if size is not None and raw.get("norm_obs", True) and mean.shape != (int(size),):
        raise ModelFileError(
            f"{path}: VecNormalize statistics are for {mean.shape[0]} observation features, the policy "
            f"reads {int(size)}: they belong to another run"
        )
    zero = np.flatnonzero(var + eps <= 0)
    if raw.get("norm_obs", True) and zero.size:
        raise ModelFileError(
            f"{path}: var + epsilon is 0 at feature(s) {zero[:5].tolist()} (variance 0, epsilon {eps:g}): "
            "normalising would divide by zero; the statistics are damaged"
        )
    return ObsNormalizer(mean, var, clip, eps, bool(raw.get("norm_obs", True)))
