"""The README's Python examples run as written (the SB3 one with its small sizes)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
LAYOUT = ROOT / "docs" / "layout.md"
PAGES = ("README.md", "docs/results.md", "docs/scenarios.md", "docs/speed.md", "docs/rllib.md",
         "docs/reliability.md", "docs/layout.md")  # fmt: skip


def _python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_the_readme_sb3_example_trains_and_evaluates():
    (block,) = [b for b in _python_blocks() if "SwarmVecEnv" in b and "PPO" in b]
    out = subprocess.run([sys.executable, "-c", block], capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stderr
    assert re.fullmatch(r"mean return per robot -?\d+\.\d\d \+- \d+\.\d\d\n", out.stdout)


def test_the_readme_points_to_the_model_it_cites():
    """The model page it cites exists, and so does every repository file the README and the
    docs pages it links name or link (``docs/...``, ``benchmarks/...``, ``agents/...``; a
    link is relative to its page): no dangling reference."""
    assert "docs/model.md" in README.read_text() and (ROOT / "docs" / "model.md").exists()
    missing = []
    for page in PAGES:
        path = ROOT / page
        text = path.read_text()
        linked = {path.parent / p for p in re.findall(r"\]\((?!https?:|#)([^)#\s]+)", text)}
        named = {
            ROOT / p
            for p in re.findall(
                r"(?<![\w/.])((?:docs|benchmarks|agents|swarm_env|baselines)/[\w./-]+\.(?:md|py|json|png|gif))",
                text,
            )
        }
        missing += sorted(f"{page}: {p.relative_to(ROOT)}" for p in linked | named if not p.exists())
    assert not missing, f"pages name files that do not exist: {missing}"


def test_the_readme_is_a_newcomers_page():
    """At most 300 lines, with the two commands, the train-and-compare path and links to every page."""
    text = README.read_text()
    assert text.count("\n") <= 300
    for needed in ("make demo", "make test", "swarm-env train", "swarm-env compare", *PAGES[1:]):
        assert needed in text, needed


def test_the_results_page_is_what_its_generator_writes():
    """docs/results.md quotes the committed result files through ``agents.results_page`` (no
    hand-copied number): regenerate it with ``python -m agents.results_page``."""
    from agents.results_page import SECTIONS, render

    text = (ROOT / "docs" / "results.md").read_text()
    assert text == render(), "docs/results.md is stale: run python -m agents.results_page"
    for s in SECTIONS:  # every quoted file is committed and its table is on the page
        assert (ROOT / s.source).exists(), s.source
        assert f"## {s.title}" in text


def test_the_readme_layout_names_every_module_of_the_tree():
    """The "Layout" section of docs/layout.md lists every module of the packages and every
    benchmark, so that it cannot fall behind the tree."""
    text = LAYOUT.read_text()
    layout = text[text.index("\nLayout:\n") : text.index("\nCI (`.ci/run`)")]
    named = set(re.findall(r"`([A-Za-z_][\w/]*)`", layout))
    root = ROOT
    missing = []
    for package in ("swarm_env", "baselines", "agents", "benchmarks"):
        for path in sorted((root / package).iterdir()):
            if path.suffix == ".py" and path.stem != "__init__" and path.stem not in named:
                missing.append(f"{package}/{path.name}")
            if path.is_dir() and (path / "__init__.py").exists() and f"{path.name}/" not in named:
                missing.append(f"{package}/{path.name}/")
    assert not missing, f"docs/layout.md's Layout section does not name {missing}"


def test_the_readme_bench_section_is_generated_from_the_committed_results():
    """No hand-copied bench number: the section between the README's bench-section markers is
    exactly ``readme_section`` of the results.json its marker names (``swarm-env bench
    --report-only --out DIR --readme-section README.md`` rewrites it)."""
    from agents.bench.markdown import readme_section, readme_section_source

    source, body = readme_section_source(README)
    assert source.exists(), f"the README's bench section names {source}, which is not committed"
    link = (source.parent / "results.md").relative_to(ROOT).as_posix()
    assert body == readme_section(source, link=link)
