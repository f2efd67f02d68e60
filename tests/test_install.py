"""The install: `make demo` pulls no torch, and constraints.txt pins everything `make test` installs."""

from __future__ import annotations

import re
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

import pytest
from packaging.requirements import Requirement

tomllib = pytest.importorskip("tomllib")  # Python >= 3.11

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
HEAVY = {"torch", "stable-baselines3", "tensorboard", "rliable", "imageio-ffmpeg"}


def _name(req: str) -> str:
    return Requirement(req).name.lower().replace("_", "-")


def _extra(extra: str) -> list[str]:
    """The requirements of an extra, self-references ("pkg[viz]") expanded."""
    out = []
    for req in PYPROJECT["project"]["optional-dependencies"][extra]:
        r = Requirement(req)
        if r.name == PYPROJECT["project"]["name"]:
            for e in r.extras:
                out += _extra(e)
        else:
            out.append(req)
    return out


def _make_extras(stamp: str) -> list[str]:
    """The extras the Makefile's install rule for ``stamp`` asks for."""
    makefile = (ROOT / "Makefile").read_text()
    rule = re.search(rf"^\$\({stamp}\):.*?\n((?:\t.*\n)+)", makefile, flags=re.M)
    assert rule, f"no rule for $({stamp}) in the Makefile"
    (extras,) = re.findall(r'-e "\.\[([a-z,]+)\]"', rule.group(1))
    return extras.split(",")


def test_make_demo_installs_the_core_and_viz_only():
    assert re.search(r"^demo: \$\(CORE\)$", (ROOT / "Makefile").read_text(), flags=re.M)
    extras = _make_extras("CORE")
    assert extras == ["viz"]
    names = {_name(r) for r in PYPROJECT["project"]["dependencies"]} | {_name(r) for r in _extra("viz")}
    assert not names & HEAVY, names & HEAVY


def test_constraints_pin_every_package_make_test_installs():
    pins = {
        _name(line.split("==")[0]): line
        for line in (ROOT / "constraints.txt").read_text().splitlines()
        if "==" in line and not line.startswith("#")
    }
    todo = [Requirement(r) for r in PYPROJECT["project"]["dependencies"]]
    for extra in _make_extras("FULL"):
        todo += [Requirement(r) for r in _extra(extra)]
    seen: set[str] = set()
    while todo:  # the installed closure of those requirements
        req = todo.pop()
        if req.marker is not None and not req.marker.evaluate({"extra": ""}):
            continue
        name = req.name.lower().replace("_", "-")
        if name in seen:
            continue
        seen.add(name)
        try:
            todo += [Requirement(r) for r in distribution(req.name).requires or []]
        except PackageNotFoundError:
            pass  # not installed here: its pin is checked below all the same
    missing = sorted(seen - set(pins))
    assert not missing, f"constraints.txt does not pin {missing}"
