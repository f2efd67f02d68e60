"""Suite-wide options.

``pytest --contour-forces grid`` runs every test with the registered scenarios switched to
``contour_forces="grid"`` (tabulated F_a / F_r) at ``GRID_SUITE_RESOLUTION`` nodes per axis
(coarse: a table at the default 256 costs seconds to build, in every process that needs it,
and this run checks behaviour, not accuracy -- tests/swarm_env/test_contour_field.py checks
the error bound), to check that the suite passes in both modes; tests that pin the exact
K-point sums -- a pinned episode, or a step budget set on the exact sums' trajectory, which a
force difference of 1e-4 changes after a hundred steps (the swarm's dynamics are chaotic) --
are marked ``exact_sums`` and skipped then.
"""

from __future__ import annotations

import dataclasses

import pytest

GRID_SUITE_RESOLUTION = 64


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--contour-forces",
        choices=("exact", "grid"),
        default="exact",
        help="contour_forces of every registered scenario (default exact)",
    )


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "exact_sums: depends on the exact K-point sums' trajectory (skipped with grid)"
    )
    if config.getoption("--contour-forces") == "grid":
        from swarm_env import catalogue, scenarios

        for name, sc in list(catalogue.SCENARIOS.items()):
            variants = dataclasses.replace(
                sc.variants, contour_forces="grid", grid_resolution=GRID_SUITE_RESOLUTION
            )
            scenarios.SCENARIOS[name] = dataclasses.replace(sc, variants=variants)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--contour-forces") != "grid":
        return
    skip = pytest.mark.skip(reason="pins the exact K-point sums; not run with --contour-forces grid")
    for item in items:
        if "exact_sums" in item.keywords:
            item.add_marker(skip)
