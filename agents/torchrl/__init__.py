"""TorchRL front end and trainers: ``SwarmTorchRLEnv`` (a native batched ``EnvBase``), MAPPO and IPPO.

| name                          | where                          | what                                        |
|-------------------------------|--------------------------------|---------------------------------------------|
| ``SwarmTorchRLEnv``           | ``agents.torchrl.env``         | E worlds as one TorchRL env, group "agents" |
| ``TorchRLOptions``            | ``agents.torchrl.algorithms``  | MAPPO / IPPO training options                |
| ``train`` / ``load_policy``   | ``agents.torchrl.algorithms``  | train into a folder; load its policy         |

Needs the ``torchrl`` extra (torchrl, tensordict; torch from the ``rl`` extra); without it importing
``agents.torchrl.env`` raises ``swarm_env.extras.MissingExtraError`` naming the extra.
"""

from __future__ import annotations
