"""Swarm formation control with the bounded artificial forces of Qin et al. (2013).

Layers, bottom to top (nothing lower imports anything higher; tests/test_import_graph.py checks
it): geometry -> shapes -> neighbours -> forces -> contacts -> world -> controller -> scenarios (then
bench_scenarios / swarm_scenario, gathered by catalogue) -> step (the step view) ->
observations / rewards / metrics / terms -> core -> env (formation_v1) and vector.
No torch, no SB3 here.

The package imports its modules lazily: ``import swarm_env.geometry`` loads numpy and the
geometry, not PettingZoo. ``swarm_env.formation_v1`` (the PettingZoo env) registers
``"swarm/formation-v1"`` with PettingZoo's registry when it is first imported -- and at once if
PettingZoo was already imported before ``swarm_env`` -- so that
``pettingzoo.make("parallel", "swarm/formation-v1")`` works after ``import swarm_env.formation_v1``.
"""

from __future__ import annotations

import importlib
import sys
from typing import Any

__all__ = [
    "forces",
    "formation_v1",
    "geometry",
    "shapes",
    "SCENARIOS",
    "Scenario",
    "make_scenario",
    "scenario_names",
    "register_with_pettingzoo",
]


def _version() -> str:
    """The installed distribution's version: pyproject.toml's ``version``, the one place it is written."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("swarm-formation-env")
    except PackageNotFoundError:  # a source tree on sys.path without the package installed
        return "0+unknown"


__version__ = _version()

ENV_ID = "swarm/formation-v1"
_MODULES = ("forces", "formation_v1", "geometry", "shapes")
_SCENARIO_NAMES = ("SCENARIOS", "Scenario", "make_scenario", "scenario_names")


def register_with_pettingzoo() -> None:
    """Register ``ENV_ID`` (parallel and AEC) with PettingZoo's registry; idempotent."""
    import pettingzoo

    if ENV_ID not in pettingzoo.parallel_registry:
        pettingzoo.register("parallel", ENV_ID, entry_point="swarm_env.formation_v1:parallel_env")
    if ENV_ID not in pettingzoo.aec_registry:
        pettingzoo.register("aec", ENV_ID, entry_point="swarm_env.formation_v1:env")


def __getattr__(name: str) -> Any:
    """Lazy access to the submodules and the scenario registry (PEP 562)."""
    if name in _MODULES:
        return importlib.import_module(f"swarm_env.{name}")
    if name in _SCENARIO_NAMES:
        return getattr(importlib.import_module("swarm_env.catalogue"), name)  # every registered case
    raise AttributeError(f"module 'swarm_env' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if "pettingzoo" in sys.modules:  # PettingZoo is loaded anyway: register at once, as before
    register_with_pettingzoo()
