"""The complete scenario catalogue: the paper's cases, FormationBench's and the large-N swarm.

``swarm_env.scenarios`` holds the ``Scenario`` type, the registry and the paper's cases; the
FormationBench tasks (``swarm_env.bench_scenarios``) and the large-N ``swarm``
(``swarm_env.swarm_scenario``) build on it and register themselves when imported. This module
imports all three, so that importing it (``swarm_env.core`` does, and with it every env;
``swarm_env.SCENARIOS`` and ``swarm_env.make_scenario`` read it) gives the whole registry --
without ``scenarios`` importing its own extensions back (no import cycle).
"""

from __future__ import annotations

from swarm_env import bench_scenarios, swarm_scenario
from swarm_env.scenarios import SCENARIOS, Scenario, make_scenario, override_names, scenario_names

__all__ = ["SCENARIOS", "Scenario", "make_scenario", "scenario_names", "override_names", "EXTENSIONS"]

EXTENSIONS = (bench_scenarios, swarm_scenario)
"""The modules whose import registered their scenarios (FormationBench's, the swarm)."""
