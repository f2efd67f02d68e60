"""The layers: importing baselines (and swarm_env) pulls in no agents, torch or SB3."""

from __future__ import annotations

import subprocess
import sys

import pytest

CHECK = """
import sys
import swarm_env, swarm_env.overrides, swarm_env.extras, swarm_env.render
import baselines, baselines.evaluate, baselines.policies, baselines.reproduce
bad = sorted(m for m in sys.modules if m.split('.')[0] in ('agents', 'torch', 'stable_baselines3'))
print(','.join(bad))
"""


def test_baselines_import_no_agents_torch_or_sb3():
    out = subprocess.run([sys.executable, "-c", CHECK], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_a_model_path_is_not_a_policy_name_in_baselines():
    from baselines.evaluate import evaluate

    with pytest.raises(ValueError, match="unknown policy 'runs/x/model.zip'.*agents.runs.resolve"):
        evaluate("runs/x/model.zip", "transition", seeds=[0], progress=False, max_cycles=2)
    with pytest.raises(ValueError, match="did you mean 'potential-field'"):
        evaluate("potential-feld", "transition", seeds=[0], progress=False, max_cycles=2)
