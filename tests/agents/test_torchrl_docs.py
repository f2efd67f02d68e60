"""docs/torchrl.md: its MAPPO loop over SwarmTorchRLEnv runs as written."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

DOC = Path(__file__).resolve().parents[2] / "docs" / "torchrl.md"


def _mappo_loop() -> str:
    (code,) = re.findall(r"<!-- mappo-loop -->\n```python\n(.*?)```", DOC.read_text(), flags=re.S)
    return code


def test_the_mappo_loop_in_the_doc_runs_and_learns_finite_losses(capsys):
    torch.set_num_threads(1)
    code = _mappo_loop()
    assert "ClipPPOLoss" in code and "centralised=True" in code and "SwarmTorchRLEnv" in code
    scope: dict = {}
    exec(compile(code, str(DOC), "exec"), scope)
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 3 and all(line.startswith("reward ") for line in lines)
    assert torch.isfinite(scope["out"]["loss_critic"]) and torch.isfinite(scope["out"]["loss_objective"])
