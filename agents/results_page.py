"""docs/results.md, written from the committed result files (no number typed by hand).

    python -m agents.results_page            # rewrite docs/results.md
    python -m agents.results_page --check    # exit 1 if docs/results.md differs from what it would write

Each section names the command that produced a result folder and quotes that folder's own
``results.md`` (its first table and the line saying how it was produced), so the page can
only be as stale as the committed results it quotes; rerunning a section's command and then
this module refreshes both. ``tests/agents/test_readme.py`` checks that the committed page is
this module's output.
"""

from __future__ import annotations

import argparse
import re
import sys
from dataclasses import dataclass
from pathlib import Path

__all__ = ["SECTIONS", "Section", "render", "main"]

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "results.md"


@dataclass(frozen=True)
class Section:
    """One result folder on the page."""

    title: str
    source: str
    """the results page it quotes, relative to the repository root"""
    command: str
    """the command that writes it"""
    about: str
    """what it measures, in words (no numbers: those come from the file)"""
    after: str = ""
    """quote the first table after this line of the file (default: the file's first table)"""


SECTIONS: tuple[Section, ...] = (
    Section(
        "The paper reproduced",
        "docs/reproduce/results.md",
        "make docs   # swarm-env reproduce --out docs/reproduce",
        "The paper's controller on every case of its section 5, at the scale of docs/model.md, all seeds "
        "of a case batched in one vector env. No equation or parameter is changed to make a case pass; "
        "where we differ from the paper the table's notes say so and why (docs/model.md section 8).",
    ),
    Section(
        "The paper reproduced, contour forces tabulated",
        "docs/reproduce-grid/results.md",
        "swarm-env reproduce --contour-forces grid --jobs 1 --out docs/reproduce-grid",
        'The same cases with `contour_forces="grid"`: the verdicts match the exact run\'s.',
    ),
    Section(
        "FormationBench v1: when does RL beat the paper's controller?",
        "docs/bench-v1/results.md",
        "swarm-env bench --protocol 1 --arms controller,go_and_stop,ppo,ppo_blind,residual,residual_explore,mappo,ippo --train-seeds 5 "
        "--runs runs/bench-v1 --out docs/bench-v1   # resumable; --report-only rebuilds from docs/bench-v1/units",
        "Seven tasks built on failures of the controller, each with one score in [0, 1] fixed before "
        "training that pays for contact time (solid obstacles and robots); the controller, PPO from scratch "
        "(with and without the controller's force in its observation), residual PPO, and TorchRL's MAPPO and "
        "IPPO, trained on disjoint world seeds and evaluated on held-out seeds; IQM over training seeds with "
        "rliable's stratified-bootstrap 95% intervals, verdicts from the interval of the difference against "
        "the controller. The quoted table is the summary; the file has the aggregate, sample efficiency, "
        "safety, generalisation, the targets, what the run says and its cost. docs/bench holds the superseded "
        "v0 run (obstacles not solid, scores not contact-aware).",
        after="## Summary",
    ),
    Section(
        "Residual PPO against the paper's controller",
        "docs/residual/results.md",
        "python benchmarks/residual.py --minutes 30",
        "Convergence on a square of R = 50 m where the controller leaves robots riding the contour: "
        "residual PPO, PPO from scratch with the same timesteps, and the controller, on held-out seeds.",
    ),
    Section(
        "Residual PPO with a heavier collision penalty",
        "docs/residual_collision30/results.md",
        "python benchmarks/residual.py --minutes 30 --collision-weight 30 --out docs/residual_collision30",
        "The same comparison with the collision weight raised.",
    ),
    Section(
        "Ray RLlib against SB3 on the chatter task",
        "docs/rllib/chatter.md",
        "python benchmarks/rllib_chatter.py RUN_SEED0 RUN_SEED1 --out docs/rllib   # docs/rllib/README.md: how the runs were trained",
        "Residual RLlib PPO against FormationBench's SB3 residual arm at equal timesteps (the setup and "
        "the throughput measurements: docs/rllib.md, docs/rllib/README.md).",
    ),
)


def _first_table(text: str) -> str:
    """The first markdown table of ``text`` (consecutive lines starting with ``|``)."""
    lines, out = text.splitlines(), []
    for line in lines:
        if line.startswith("|"):
            out.append(line)
        elif out:
            break
    return "\n".join(out)


def _produced_by(text: str) -> str | None:
    """The file's own line saying how and when it was produced, if it has one."""
    match = re.search(r"^(Produced by .*|Written by .*|Made by .*)$", text, flags=re.M)
    return match.group(1) if match else None


def render(root: Path = ROOT) -> str:
    """The page's text from the result files under ``root``."""
    parts = [
        "# Results",
        "",
        "Written by `python -m agents.results_page` from the committed result files: each section quotes "
        "the first table of the file it names (the file has the rest: notes, figures, settings). To "
        "refresh a section, rerun its command, then `python -m agents.results_page`.",
        "",
    ]
    for s in SECTIONS:
        path = root / s.source
        parts += [f"## {s.title}", "", s.about, "", f"    {s.command}", ""]
        if not path.exists():
            parts += [f"(not committed: {s.source})", ""]
            continue
        text = path.read_text()
        produced = _produced_by(text)
        parts += [
            f"From [{s.source}]({Path(s.source).relative_to('docs')})"
            + (f": {produced}" if produced else "."),
            "",
        ]
        table = _first_table(text[text.find(s.after) :] if s.after and s.after in text else text)
        parts += [table, ""] if table else ["(no table in that file)", ""]
    return "\n".join(parts).rstrip() + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m agents.results_page", description=__doc__.split("\n\n")[0])
    p.add_argument("--check", action="store_true", help="only check that docs/results.md is up to date")
    args = p.parse_args(argv)
    text = render()
    if args.check:
        current = PAGE.read_text() if PAGE.exists() else ""
        if current != text:
            print(f"{PAGE} is stale: run python -m agents.results_page", file=sys.stderr)
            return 1
        return 0
    PAGE.write_text(text)
    print(f"wrote {PAGE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
