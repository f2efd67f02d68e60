"""docs/torchrl.md: its MAPPO loop over SwarmTorchRLEnv runs as written and is 15 lines after the
imports; its throughput and overhead tables are the ones benchmarks/train_throughput.py and
benchmarks/torchrl_env.py print from the committed JSON."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "torchrl.md"


def _mappo_loop() -> str:
    (code,) = re.findall(r"<!-- mappo-loop -->\n```python\n(.*?)```", DOC.read_text(), flags=re.S)
    return code


def test_the_mappo_loop_in_the_doc_runs_and_learns_finite_losses(capsys):
    torch = pytest.importorskip("torch")
    pytest.importorskip("torchrl")
    torch.set_num_threads(1)
    code = _mappo_loop()
    assert "ClipPPOLoss" in code and "centralised=True" in code and "SwarmTorchRLEnv" in code
    body = [line for line in code.splitlines() if line.strip() and not line.startswith(("import ", "from "))]
    assert len(body) <= 15, f"{len(body)} lines after the imports"
    scope: dict = {}
    exec(compile(code, str(DOC), "exec"), scope)
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 3 and all(line.startswith("reward ") for line in lines)
    assert torch.isfinite(scope["out"]["loss_critic"]) and torch.isfinite(scope["out"]["loss_objective"])


def test_the_throughput_table_is_the_committed_json():
    pytest.importorskip("torch")
    spec = importlib.util.spec_from_file_location(
        "train_throughput", ROOT / "benchmarks" / "train_throughput.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    doc = json.loads((ROOT / "docs" / "torchrl_throughput.json").read_text())
    (table,) = re.findall(
        r"<!-- throughput-table -->\n(.*?)\n<!-- /throughput-table -->", DOC.read_text(), flags=re.S
    )
    assert table == module.markdown_table(doc)
    assert {c["case"] for c in doc["cases"]} == {"sb3 ppo", "rllib ppo", "torchrl mappo", "torchrl ippo"}


def test_the_env_overhead_table_is_the_committed_json():
    pytest.importorskip("torchrl")
    spec = importlib.util.spec_from_file_location("torchrl_env_bench", ROOT / "benchmarks" / "torchrl_env.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    doc = json.loads((ROOT / "docs" / "torchrl_env_overhead.json").read_text())
    (table,) = re.findall(
        r"<!-- overhead-table -->\n(.*?)\n<!-- /overhead-table -->", DOC.read_text(), flags=re.S
    )
    assert table == module.markdown_table(doc)
    assert (doc["worlds"], doc["robots"]) == (64, 30)
