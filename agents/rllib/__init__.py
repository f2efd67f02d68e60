"""The Ray RLlib backend: formation_v1 under RLlib's multi-agent API (new API stack), one shared policy.

| module                       | what it holds                                                        |
|------------------------------|----------------------------------------------------------------------|
| ``agents.rllib.env``         | the env creator ``make_env`` (registered as ``ENV_NAME``) over       |
|                              | formation_v1 with any scenario overrides, residual or not; RLlib's   |
|                              | ``ParallelPettingZooEnv`` or ``SwarmMultiAgentEnv`` over the core    |
| ``agents.rllib.module``      | ``SwarmPPOTorchRLModule``: RLlib's PPO module, SB3's initialisation  |
| ``agents.rllib.callbacks``   | ``SwarmMetricsCallback``: inside_fraction, collisions, ... in results|
| ``agents.rllib.train``       | ``swarm-env train --backend rllib``: PPO, checkpoints, ``--resume``,  |
|                              | TensorBoard, ``--num-env-runners``, ``--address`` (a Ray cluster)    |
| ``agents.rllib.policy``      | ``RLlibPolicy``: a checkpoint's RLModule with SB3's ``predict``      |
| ``agents.rllib.checkpoints`` | checkpoint folders of a run (Ray-free; ``agents.runs.checkpoints``)  |
| ``agents.rllib.backend``     | ``BACKEND``: the ``agents.runs.backend.Backend`` object (Ray-free)   |

Needs the ``ray`` extra (``pip install -e ".[rl,ray]"``); importing this package alone does not
import Ray.
"""
