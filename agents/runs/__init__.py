"""The run layer every training backend uses.

| module                      | what it holds                                                     |
|-----------------------------|-------------------------------------------------------------------|
| ``agents.runs.args``        | ``RunArgs``: the arguments every backend shares (validated)       |
| ``agents.runs.config``      | ``RunConfig``: config.json as one dataclass (schema 2, reads 1)   |
| ``agents.runs.files``       | atomic writes, JSON lines, the single-writer ``RunLock``          |
| ``agents.runs.folder``      | the folder layout; refuse / overwrite / resume; write config.json |
| ``agents.runs.checkpoints`` | checkpoint naming and the one finder                              |
| ``agents.runs.resume``      | the config check and dropping what was logged after a checkpoint  |
| ``agents.runs.session``     | the run procedure every backend follows; the one ``Hooks`` type   |
| ``agents.runs.trust``       | what a run folder may make us do: read data (no pickle, bounded  |
|                             | zips, no symlinks, RLlib's signatures)                            |
| ``agents.runs.resolve``     | run folder or model file -> policy + env options                  |
| ``agents.runs.backend``     | the ``Backend`` interface and the registry (sb3, rllib, torchrl)         |
| ``agents.runs.cli``         | ``swarm-env train --backend NAME``                                |
"""
