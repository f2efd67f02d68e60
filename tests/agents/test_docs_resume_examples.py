"""Issue 36, item 6: every ``swarm-env train ... --resume`` example of the README and the docs
works as written: after the example's first command wrote its run's config.json, the resume
line parses (no option to repeat) into the same run."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ("README.md", "docs/torchrl.md", "docs/rllib.md", "docs/reliability.md")


def _commands(text: str) -> list[list[str]]:
    """The ``swarm-env train`` lines of a markdown file's indented blocks (continuations joined,
    comments dropped)."""
    joined = re.sub(r"\\\n\s*", " ", text)
    out = []
    for line in joined.splitlines():
        line = line.strip()
        if line.startswith("swarm-env train ") and "[" not in line:
            out.append(shlex.split(line.split("  #", 1)[0]))
    return out


def _examples() -> list[tuple[str, list[str], list[str] | None]]:
    """(doc, resume line, the same doc's first line training that --out, or None)."""
    found = []
    for doc in DOCS:
        lines = _commands((ROOT / doc).read_text())
        for line in lines:
            if "--resume" not in line:
                continue
            out = line[line.index("--out") + 1]
            first = next(
                (c for c in lines if "--resume" not in c and "--out" in c and c[c.index("--out") + 1] == out),
                None,
            )
            found.append((doc, line, first))
    return found


def test_the_docs_have_resume_examples():
    assert {doc for doc, _, _ in _examples()} >= {"docs/torchrl.md", "docs/rllib.md", "docs/reliability.md"}


@pytest.mark.parametrize("doc, resume, first", _examples(), ids=lambda v: v if isinstance(v, str) else None)
def test_a_resume_example_works_as_written(doc, resume, first, tmp_path, monkeypatch):
    from agents.runs.backend import get_backend
    from agents.runs.cli import parse_args, resume_backend, split_backend
    from agents.runs.config import RunConfig

    monkeypatch.chdir(tmp_path)
    first = first or ["swarm-env", "train", "--out", resume[resume.index("--out") + 1]]
    backend, _ = split_backend(first[2:])
    args = parse_args(first[2:], backend)
    RunConfig.from_args(args, backend).write(args.run_dir)  # what the first command writes first
    again_backend = resume_backend(resume[2:]) or split_backend(resume[2:])[0]
    assert again_backend == backend
    again = parse_args(resume[2:], again_backend)  # raises if an option had to be repeated
    for key in get_backend(backend).resume_keys:
        assert getattr(again, key) == getattr(args, key), key
    assert again.resume and again.run_dir == args.run_dir
