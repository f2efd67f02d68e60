"""Swarm formation control with the bounded artificial forces of Qin et al. (2013).

Layers, bottom to top (nothing lower imports anything higher): geometry -> shapes -> forces
-> world -> controller -> scenarios -> observations / rewards / metrics -> core -> env
(formation_v0) and vector. No torch, no SB3 here.
"""

import pettingzoo as _pettingzoo

from swarm_env import forces, formation_v0, geometry, shapes
from swarm_env.scenarios import SCENARIOS, Scenario, make_scenario, scenario_names

__all__ = [
    "forces",
    "formation_v0",
    "geometry",
    "shapes",
    "SCENARIOS",
    "Scenario",
    "make_scenario",
    "scenario_names",
]
__version__ = "0.1.0"

ENV_ID = "swarm/formation-v0"
if ENV_ID not in _pettingzoo.parallel_registry:
    _pettingzoo.register("parallel", ENV_ID, entry_point="swarm_env.formation_v0:parallel_env")
if ENV_ID not in _pettingzoo.aec_registry:
    _pettingzoo.register("aec", ENV_ID, entry_point="swarm_env.formation_v0:env")
