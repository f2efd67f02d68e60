"""A trained RLlib run as a batched policy with SB3's ``predict``: ``RLlibPolicy``.

| name                                     | what it does                                           |
|------------------------------------------|--------------------------------------------------------|
| ``RLlibPolicy(module)``                  | an RLModule as a policy over observations (..., D)     |
| ``RLlibPolicy.from_checkpoint(path)``    | the shared policy's RLModule of an Algorithm checkpoint|
| ``module_path(checkpoint)``              | where that RLModule lives inside the checkpoint        |
| ``load(model_path, run_dir, config, device)`` | the loader ``agents.runs.resolve`` uses for "rllib" runs |

The module is loaded from its own component of the checkpoint
(``learner_group/learner/rl_module/<policy id>``) with ``RLModule.from_checkpoint`` -- no Ray
instance, no env runners. ``predict`` runs ``forward_inference`` on the batch and takes the
action distribution's deterministic action (the Gaussian's mean) when ``deterministic`` (the
default, as in evaluation), a sample otherwise; actions are clipped to the action space
[-1, 1], which the env applies anyway. So ``swarm-env evaluate --policy runs/NAME`` compares
RLlib, SB3 and scripted policies through the one harness.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from agents.policies import _flatten
from swarm_env.extras import require

__all__ = ["RLlibPolicy", "module_path", "load", "load_weights", "POLICY_ID"]

#: the id of the one policy every robot is mapped to
POLICY_ID = "shared_policy"


def module_path(checkpoint: str | Path, policy_id: str = POLICY_ID) -> Path:
    """The RLModule component of an Algorithm checkpoint folder (or the folder itself if it
    already is a module checkpoint)."""
    checkpoint = Path(checkpoint)
    if (checkpoint / "module_state.pkl").exists() or (checkpoint / "module_state").exists():
        return checkpoint
    path = checkpoint / "learner_group" / "learner" / "rl_module" / policy_id
    if not path.is_dir():
        raise FileNotFoundError(
            f"{checkpoint} is not an RLlib checkpoint with policy {policy_id!r} (no {path.relative_to(checkpoint)})"
        )
    return path


class RLlibPolicy:
    """An RLlib RLModule (continuous actions) as a batched policy.

    Args:
        module: a torch RLModule whose ``forward_inference`` returns action distribution inputs.
        env_kwargs: the env options it was trained with; informational.
        scenario: the scenario it was trained on; informational.
    """

    def __init__(self, module, env_kwargs: dict | None = None, scenario: str | None = None) -> None:
        self.module = module
        self.module.eval()
        self.env_kwargs = dict(env_kwargs or {})
        self.scenario = scenario
        self.observation_space = module.observation_space
        self.action_space = module.action_space
        self._dist_cls = module.get_inference_action_dist_cls()

    @classmethod
    def from_checkpoint(cls, path: str | Path, env_kwargs: dict | None = None, scenario: str | None = None):
        """Load the shared policy of an Algorithm checkpoint (or an RLModule checkpoint)."""
        from agents.rllib.quiet import silence_known_warnings

        rl_module = require("ray.rllib.core.rl_module.rl_module", "ray", "loading a trained RLlib policy")
        silence_known_warnings()  # RLlib warns of the deprecated RLModuleConfig it builds itself
        module = rl_module.RLModule.from_checkpoint(str(module_path(path).resolve()))
        return cls(module, env_kwargs=env_kwargs, scenario=scenario)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """Actions (..., 2) float32 in [-1, 1] for observations (..., D)."""
        import torch

        obs, lead = _flatten(
            observation,
            self.observation_space,
            "the RLlib module",
            "build the env with the run's options (agents.runs.resolve.resolve_env)",
        )
        with torch.no_grad():
            out = self.module.forward_inference({"obs": torch.from_numpy(np.ascontiguousarray(obs))})
            dist = self._dist_cls.from_logits(out["action_dist_inputs"])
            if deterministic:
                dist = dist.to_deterministic()
            actions = dist.sample().cpu().numpy()
        actions = np.clip(actions.astype(np.float32), -1.0, 1.0)
        return actions.reshape(*lead, 2), state

    def __call__(self, observation):
        """Deterministic actions: an array (..., D) -> (..., 2); a dict {agent: obs} -> {agent: action}."""
        if isinstance(observation, dict):
            agents = list(observation)
            actions = self.predict(np.stack([observation[a] for a in agents]))[0]
            return {a: actions[j] for j, a in enumerate(agents)}
        return self.predict(observation)[0]


def _build_module(config):
    """The shared policy's RLModule as config.json describes it (net_arch, the env's spaces)."""
    from gymnasium import spaces

    from agents.rllib.quiet import silence_known_warnings

    rl_module = require("ray.rllib.core.rl_module.rl_module", "ray", "loading a trained RLlib policy")
    silence_known_warnings()  # RLlib warns of the deprecated RLModuleConfig it builds itself
    from agents.rllib.module import SwarmPPOTorchRLModule, module_config
    from agents.runs.trust import net_arch_of
    from swarm_env.core import make_config, observation_size

    size = observation_size(make_config(config.scenario, **dict(config.env_kwargs)))
    spec = rl_module.RLModuleSpec(
        module_class=SwarmPPOTorchRLModule,
        observation_space=spaces.Box(-1.0, 1.0, (size,), np.float32),
        action_space=spaces.Box(-1.0, 1.0, (2,), np.float32),
        model_config=module_config(net_arch_of(config, size), 0.0),
    )
    return spec.build()


def load_weights(
    checkpoint: Path, config, env_kwargs: dict | None = None, scenario: str | None = None
) -> RLlibPolicy:
    """The policy of an Algorithm checkpoint from its ``policy_weights.npz`` (numpy arrays,
    ``allow_pickle=False``) in a module rebuilt from config.json: nothing is unpickled."""
    import zipfile

    import torch

    from agents.rllib.checkpoints import WEIGHTS
    from agents.runs.arrays import NpzFileError, read_npz
    from agents.runs.trust import ModelFileError, check_model_zip, npz_headers

    path = Path(checkpoint) / WEIGHTS
    check_model_zip(path, members=())  # an npz is a zip: sizes checked before decompressing
    module = _build_module(config)
    expected = {k: tuple(v.shape) for k, v in module.state_dict().items()}
    try:
        found = {k: shape for k, (shape, _) in npz_headers(path).items()}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise ModelFileError(
            f"{path} is damaged ({type(err).__name__}: {err}); use another checkpoint"
        ) from None
    if found != expected:  # compared from the headers, before any array is read
        wrong = sorted(set(found) ^ set(expected)) or [k for k in expected if found[k] != expected[k]]
        raise ModelFileError(
            f"{path}: its weights do not fit the network of config.json ({wrong[0]}: "
            f"{found.get(wrong[0])} in the file, {expected.get(wrong[0])} expected)"
        )
    try:
        state = {k: torch.from_numpy(v) for k, v in read_npz(path).items()}
    except NpzFileError as err:
        raise ModelFileError(f"{err}; use another checkpoint") from None
    try:
        module.load_state_dict(state, strict=True)
    except RuntimeError as err:
        first = str(err).strip().splitlines()[0]
        raise ModelFileError(f"{path}: its weights do not fit the network of config.json: {first}") from None
    return RLlibPolicy(module, env_kwargs=env_kwargs, scenario=scenario)


def load(model_path: Path, run_dir: Path, config, device: str = "cpu") -> RLlibPolicy:
    """The loader of runs whose config.json (``agents.runs.config.RunConfig``) says
    ``"backend": "rllib"``: the checkpoint's pickle-free ``policy_weights.npz``; an older
    checkpoint without it only when trusted (``SWARM_ENV_TRUST_PICKLE=1``: RLlib unpickles)."""
    from agents.rllib.checkpoints import WEIGHTS
    from agents.runs.trust import TRUST_ENV, ModelFileError, trust_pickle

    if device != "cpu":
        raise ValueError(f"the RLlib policy loader runs on the CPU only, got device {device!r}")
    if (Path(model_path) / WEIGHTS).exists():
        return load_weights(model_path, config, env_kwargs=config.env_kwargs, scenario=config.scenario)
    if not trust_pickle():
        raise ModelFileError(
            f"{model_path} has no {WEIGHTS} (an older run): loading it unpickles RLlib's files, which can "
            f"run code; if you trust {run_dir}, rerun with {TRUST_ENV}=1"
        )
    return RLlibPolicy.from_checkpoint(model_path, env_kwargs=config.env_kwargs, scenario=config.scenario)
