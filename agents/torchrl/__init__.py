"""TorchRL front end and trainers: ``SwarmTorchRLEnv`` (a native batched ``EnvBase``), MAPPO and IPPO.

| name                          | where                          | what                                        |
|-------------------------------|--------------------------------|---------------------------------------------|
| ``SwarmTorchRLEnv``           | ``agents.torchrl.env``         | E worlds as one TorchRL env, group "agents" |
| ``TorchRLTrainArgs``          | ``agents.torchrl.args``        | a run's options (``RunArgs`` + MAPPO / IPPO's; alias ``TorchRLOptions``) |
| ``train``                     | ``agents.torchrl.train``       | train a run folder (``swarm-env train --backend torchrl``) |
| ``load_policy``               | ``agents.torchrl.algorithms``  | a run's deterministic policy (SB3's predict) |
| ``BACKEND``                   | ``agents.torchrl.backend``     | the run layer's backend (``agents.runs.backend``) |

Needs the ``torchrl`` extra (torchrl, tensordict; torch from the ``rl`` extra); without it importing
``agents.torchrl.env`` raises ``swarm_env.extras.MissingExtraError`` naming the extra.
"""

from __future__ import annotations
