"""The README's Python examples run as written (the SB3 one with its small sizes)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def _python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_the_readme_sb3_example_trains_and_evaluates():
    (block,) = [b for b in _python_blocks() if "SwarmVecEnv" in b and "PPO" in b]
    out = subprocess.run([sys.executable, "-c", block], capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stderr
    assert re.fullmatch(r"mean return per robot -?\d+\.\d\d \+- \d+\.\d\d\n", out.stdout)


def test_the_readme_points_to_the_model_it_cites():
    """The model page it cites exists, and so does every repository file it links or names
    (``docs/...``, ``benchmarks/...``, ``agents/...``): no dangling reference."""
    text = README.read_text()
    assert "docs/model.md" in text and (README.parent / "docs" / "model.md").exists()
    linked = set(re.findall(r"\]\((?!https?:|#)([^)#\s]+)", text))
    named = set(re.findall(r"(?<![\w/.])((?:docs|benchmarks|agents|swarm_env|baselines)/[\w./-]+\.(?:md|py|json|png|gif))", text))
    missing = sorted(p for p in linked | named if not (README.parent / p).exists())
    assert not missing, f"README names files that do not exist: {missing}"


def test_the_readme_layout_names_every_module_of_the_tree():
    """The "Layout" section under Development lists every module of the packages and every
    benchmark, so that it cannot fall behind the tree."""
    text = README.read_text()
    layout = text[text.index("\nLayout:\n") : text.index("\nCI (`.ci/run`)")]
    named = set(re.findall(r"`([A-Za-z_][\w/]*)`", layout))
    root = README.parent
    missing = []
    for package in ("swarm_env", "baselines", "agents", "benchmarks"):
        for path in sorted((root / package).iterdir()):
            if path.suffix == ".py" and path.stem != "__init__" and path.stem not in named:
                missing.append(f"{package}/{path.name}")
            if path.is_dir() and (path / "__init__.py").exists() and f"{path.name}/" not in named:
                missing.append(f"{package}/{path.name}/")
    assert not missing, f"README's Layout section does not name {missing}"
