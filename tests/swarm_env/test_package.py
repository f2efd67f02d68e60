"""The package imports lazily: the geometry needs no PettingZoo; the env registers itself."""

from __future__ import annotations

import subprocess
import sys


def _run(code: str) -> str:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return out.stdout.strip()


def test_geometry_and_scenarios_import_without_pettingzoo_or_gymnasium():
    code = (
        "import sys; import swarm_env.geometry, swarm_env.scenarios, swarm_env.forces; "
        "print(sorted(m for m in ('pettingzoo', 'gymnasium', 'torch') if m in sys.modules))"
    )
    assert _run(code) == "[]"


def test_lazy_attributes_and_pettingzoo_registration():
    code = (
        "import swarm_env; print(swarm_env.make_scenario('transition').num_robots); "
        "import pettingzoo; from swarm_env import formation_v1; "
        "env = pettingzoo.make('parallel', 'swarm/formation-v1', scenario='transition', max_cycles=2); "
        "print(type(env.unwrapped).__name__)"
    )
    assert _run(code).split() == ["10", "FormationEnv"]
    # PettingZoo imported first: registered on ``import swarm_env`` already, as before
    code = "import pettingzoo, swarm_env; print(swarm_env.ENV_ID in pettingzoo.parallel_registry)"
    assert _run(code) == "True"
