"""The shared policy's RLModule: RLlib's default PPO torch module, initialised like our SB3 policy.

``SwarmPPOTorchRLModule`` is ``DefaultPPOTorchRLModule`` (an MLP actor and a separate MLP
critic; ``fcnet_hiddens`` the hidden layers, tanh) with a state-independent log standard
deviation (``free_log_std``) that starts at ``model_config["log_std_init"]`` and an action-mean
output layer scaled by 0.01, as SB3's PPO initialises it (``agents.policies.policy_kwargs``).
A residual policy therefore starts at (almost) zero correction -- the paper's controller --
with exploration exp(log_std_init) of ``residual_scale`` m a_max, and the SB3 and RLlib
backends start from the same policy.

    spec = RLModuleSpec(module_class=SwarmPPOTorchRLModule, model_config=module_config((64, 64), -1.0))
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from swarm_env.extras import require

if TYPE_CHECKING:  # the base class as a type; at run time through require (its one-line hint)
    from ray.rllib.algorithms.ppo.torch.default_ppo_torch_rl_module import DefaultPPOTorchRLModule
else:
    DefaultPPOTorchRLModule = require(
        "ray.rllib.algorithms.ppo.torch.default_ppo_torch_rl_module",
        "ray",
        "agents.rllib (the RLlib backend)",
    ).DefaultPPOTorchRLModule

__all__ = ["SwarmPPOTorchRLModule", "module_config", "OUTPUT_GAIN"]

#: the action mean's output layer is scaled by this at initialisation (SB3's PPO uses 0.01)
OUTPUT_GAIN = 0.01


def module_config(net_arch: tuple[int, ...], log_std_init: float) -> dict:
    """The RLModule ``model_config``: hidden layers for actor and critic (not shared), tanh,
    a free log std starting at ``log_std_init``."""
    return {
        "fcnet_hiddens": [int(h) for h in net_arch],
        "fcnet_activation": "tanh",
        "vf_share_layers": False,
        "free_log_std": True,
        "log_std_init": float(log_std_init),
    }


class SwarmPPOTorchRLModule(DefaultPPOTorchRLModule):
    """``DefaultPPOTorchRLModule`` with SB3's initial action noise and near-zero action mean."""

    def setup(self) -> None:
        super().setup()
        import torch

        config = self.model_config if isinstance(self.model_config, dict) else vars(self.model_config)
        log_std_init = float(config.get("log_std_init", 0.0))
        with torch.no_grad():
            if hasattr(self.pi, "log_std"):  # free_log_std: a parameter of the pi head
                self.pi.log_std.fill_(log_std_init)
            linears = [m for m in self.pi.modules() if isinstance(m, torch.nn.Linear)]
            if linears:
                linears[-1].weight.mul_(OUTPUT_GAIN)
                if linears[-1].bias is not None:
                    linears[-1].bias.zero_()
