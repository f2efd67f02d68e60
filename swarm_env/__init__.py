"""Swarm formation control with the bounded artificial forces of Qin et al. (2013).

Layers, bottom to top (nothing lower imports anything higher): geometry -> shapes -> forces
-> world -> controller -> scenarios -> env (formation_v0, vector). No torch, no SB3 here.
"""

from swarm_env import forces, geometry, shapes
from swarm_env.scenarios import SCENARIOS, Scenario, make_scenario, scenario_names

__all__ = ["forces", "geometry", "shapes", "SCENARIOS", "Scenario", "make_scenario", "scenario_names"]
__version__ = "0.1.0"
