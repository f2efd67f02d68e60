"""formation_v1: swarm formation control (Qin et al. 2013) as a PettingZoo environment.

    from swarm_env import formation_v1
    env = formation_v1.parallel_env(scenario="convergence", render_mode=None, **overrides)
    aec = formation_v1.env(scenario="obstacles")      # AEC, by PettingZoo's conversion

Importing this module registers it with PettingZoo: ``pettingzoo.make("parallel", "swarm/formation-v1")``
and ``pettingzoo.make("aec", "swarm/formation-v1")``. See ``swarm_env.env.FormationEnv`` for
spaces, rewards and episode end.
"""

from __future__ import annotations

from pettingzoo.utils.conversions import parallel_to_aec

from swarm_env.env import FormationEnv

__all__ = ["env", "parallel_env", "raw_env"]

raw_env = FormationEnv


def parallel_env(scenario="convergence", render_mode: str | None = None, **kwargs) -> FormationEnv:
    """The parallel environment (see ``FormationEnv``)."""
    return FormationEnv(scenario=scenario, render_mode=render_mode, **kwargs)


def env(scenario="convergence", render_mode: str | None = None, **kwargs):
    """The AEC environment: PettingZoo's ``parallel_to_aec`` of ``parallel_env``."""
    return parallel_to_aec(parallel_env(scenario=scenario, render_mode=render_mode, **kwargs))


def _register() -> None:
    from swarm_env import register_with_pettingzoo

    register_with_pettingzoo()


_register()
