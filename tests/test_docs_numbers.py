"""No hand-copied number in docs/speed.md, docs/rllib.md and docs/rllib/README.md: every measured
number sits in a section ``benchmarks/doc_tables.py`` renders from the JSON a benchmark wrote
(``--out``), and the page holds exactly what that JSON renders to (``make docs`` rewrites them)."""

from __future__ import annotations

import importlib.util
import json
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("doc_tables", ROOT / "benchmarks" / "doc_tables.py")
doc_tables = importlib.util.module_from_spec(_spec)
sys.modules.setdefault("doc_tables", doc_tables)  # the dataclass needs its module registered
_spec.loader.exec_module(doc_tables)

PAGES = ("docs/speed.md", "docs/rllib.md", "docs/rllib/README.md")
# the numbers these pages may hold outside their generated sections: model parameters, sizes,
# equation / section / issue numbers and option values -- not measurements
ALLOWED = {
    "docs/speed.md": {"1", "2", "3", "8", "10", "21", "30", "38", "43", "100", "128", "200", "256", "1,000",
                      "1132", "10,000", "0.01", "1e-3", "1e-6", "1.5", "0.05", "0.5", "276", "5.1", "10^6"},
    "docs/rllib.md": {"30", "64", "1.0", "0.5", "0.01", "0.95", "2M", "-1"},
    "docs/rllib/README.md": {"1", "2", "3", "5", "20", "30", "64", "240", "0.1", "0.5", "0.01", "1.0", "15,360",
                             "30,720", "3,840", "-1.5", "50k"},
}  # fmt: skip


def _prose(text: str) -> str:
    """``text`` without generated sections, code blocks, inline code and link targets."""
    text = re.sub(r"<!-- ([\w-]+) -->\n.*?<!-- /\1 -->", "", text, flags=re.S)
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    text = "\n".join(line for line in text.splitlines() if not line.startswith("    "))
    text = re.sub(r"`[^`]*`", "", text)
    return re.sub(r"\]\([^)]*\)", "]", text)


@pytest.mark.parametrize("section", doc_tables.SECTIONS, ids=lambda s: s.name)
def test_every_generated_section_is_what_its_json_renders_to(section):
    text = (ROOT / section.doc).read_text()
    assert doc_tables.section_text(text, section.name) == section.render(), (
        f"{section.doc}: section {section.name} differs from {section.sources}; run `make docs`"
    )


# committed by earlier sessions and not rerun here (two 2M-step trainings; a quieter day's run)
EARLIER = {"docs/rllib/chatter.json", "docs/rllib/chatter_sb3_loss.json", "docs/rllib/throughput_2.json"}


@pytest.mark.parametrize("source", sorted({src for s in doc_tables.SECTIONS for src in s.sources}))
def test_every_json_names_its_command_and_the_load_it_was_measured_under(source):
    doc = json.loads((ROOT / source).read_text())
    assert doc["command"].startswith("python benchmarks/")
    if source not in EARLIER:
        machine = doc["machine"]
        assert len(machine["load_average_start"]) == len(machine["load_average_end"]) == 3
        assert machine["cpus"] >= 1 and machine["date"]


@pytest.mark.parametrize("page", PAGES)
def test_no_number_outside_the_generated_sections(page):
    prose = _prose((ROOT / page).read_text())
    numbers = re.findall(r"(?<![\w.^/-])-?\d[\d,^]*(?:\.\d+)?(?:e-?\d+)?[kM]?(?![\w])", prose)
    found = {n.rstrip(",") for n in numbers} - ALLOWED[page]
    assert not found, (
        f"{page} holds numbers typed by hand (generate them in benchmarks/doc_tables.py): {sorted(found)}"
    )


def test_a_changed_json_makes_the_check_fail(tmp_path, monkeypatch):
    """--check names a page whose JSON changed since `make docs` (here: a core.json copy with another rate)."""
    doc = json.loads((ROOT / "docs/speed/core.json").read_text())
    doc["rows"][0]["rate"] *= 2
    fake = tmp_path / "docs" / "speed" / "core.json"
    fake.parent.mkdir(parents=True)
    fake.write_text(json.dumps(doc))
    real_load = doc_tables._load
    monkeypatch.setattr(
        doc_tables,
        "_load",
        lambda name: json.loads(fake.read_text()) if name.endswith("core.json") else real_load(name),
    )
    assert [line.split(":")[1].strip().split(" ")[0] for line in doc_tables.stale_sections()] == [
        "speed-core"
    ]
    assert doc_tables.main(["--check"]) == 1
