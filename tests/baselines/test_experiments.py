"""The experiments' verdicts follow the measured numbers, against the modules' named thresholds."""

from __future__ import annotations

import pytest

from baselines.experiments import EXPERIMENTS, Settings, common, convergence, transition
from baselines.policies import VARIANTS
from swarm_env.scenarios import make_scenario

#: the shortest run of each case that still has every phase of its scenario (transition
#: switches at 20 s and 40 s), with few robots and long steps: a contract check, not results
_TINY_WORLDS = {"num_robots": 8, "dt": 0.2}  # obstacles probes robot 7
_TINY = Settings(
    seeds=1, quick=True, convergence_horizon=4.0, transition_horizon=41.0, obstacles_horizon=4.0,
    moving_horizon=4.0, channel_horizon=4.0, shapes=("square",), channel_shapes=("square",), dpi=20,
)  # fmt: skip


@pytest.mark.parametrize("case", list(EXPERIMENTS))
def test_every_case_has_run_figures_and_notes(case, tmp_path, monkeypatch):
    """Each case's three functions fit together as reproduce calls them: run's result draws
    (figures writes exactly the PNG files it names) and reads (notes gives its verdict
    paragraphs); a result with no rows gives no notes."""
    pytest.importorskip("matplotlib")
    assert set(EXPERIMENTS) == {"convergence", "transition", "obstacles", "moving", "channel", "profile"}
    monkeypatch.setattr(common, "WORLD_OVERRIDES", dict(_TINY_WORLDS))
    module = EXPERIMENTS[case]
    result = module.run(_TINY)
    assert case == "profile" or result["rows"], f"{case}: run gave no rows"
    names = module.figures(result, tmp_path)
    assert names and sorted(names) == sorted(p.name for p in tmp_path.iterdir()), case
    assert all((tmp_path / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for n in names), case
    notes = module.notes(result)
    assert notes and all(isinstance(n, str) and n.startswith("**") for n in notes), (case, notes)
    if case != "profile":
        assert module.notes({"rows": []}) == []


def _stat(mean):
    return {"mean": mean, "std": 0.0, "n": 1, "of": 1}


def _convergence_rows(tail: dict[str, float], held: dict[str, int], runs: int = 5) -> list[dict]:
    return [
        {
            "case": f"convergence {shape}",
            "variant": variant,
            "runs": runs,
            "stats": {"inside_fraction_tail": _stat(tail[variant]), "collisions": _stat(0.0)},
            "extra": {"shape": shape, "robots": 30, "all_inside_whole_tail": held[variant]},
        }
        for shape in ("square", "star")
        for variant in VARIANTS
    ]


@pytest.mark.parametrize(
    ("tail", "held", "verdict"),
    [
        (
            {"basic": 0.90, "modified": 1.00, "field": 1.0},
            {"basic": 0, "modified": 5, "field": 5},
            "reproduces",
        ),
        (
            {"basic": 0.90, "modified": 0.91, "field": 1.0},
            {"basic": 0, "modified": 0, "field": 5},
            "does not reproduce",
        ),
        # all inside, but basic does just as well: the paper's contrast is missing
        (
            {"basic": 1.00, "modified": 1.00, "field": 1.0},
            {"basic": 5, "modified": 5, "field": 5},
            "does not reproduce",
        ),
    ],
)
def test_convergence_verdict_is_computed_from_the_numbers(tail, held, verdict):
    text = convergence.notes({"rows": _convergence_rows(tail, held), "shapes": ["square", "star"]})[0]
    assert text.startswith(f"**Convergence (Fig. 6) {verdict} as the paper claims**")
    assert f"{2 * held['modified']}/10 modified" in text
    # the numbers in the prose come from the parameters, not from literals
    assert f"m a_max = {make_scenario('convergence').robot.max_force:g} N" in text


def _transition_rows(end_fractions: list[float]) -> list[dict]:
    phases = [
        {
            "shape": shape,
            "start_s": 20.0 * k,
            "fraction_at_end": _stat(f),
            "min_fraction": _stat(f),
            "nearest_neighbour_at_end_m": _stat(25.0),
        }
        for k, (shape, f) in enumerate(zip(("triangle", "pentagon", "square"), end_fractions, strict=True))
    ]
    return [
        {"variant": v, "extra": {"phases": phases, "robots": 10, "robots_inside_at_start": _stat(4.0)}}
        for v in ("static", "moving")
    ]


def test_transition_verdict_needs_every_later_phase_re_formed():
    ok = transition.notes({"rows": _transition_rows([0.5, 1.0, transition.REFORMED])})[0]
    assert ok.startswith("**Transition (Fig. 7) reproduces**")
    bad = transition.notes({"rows": _transition_rows([0.5, 1.0, transition.REFORMED - 0.1])})[0]
    assert bad.startswith("**Transition (Fig. 7) does not reproduce**")
    assert f"{make_scenario('transition').layout.size:.0f} m box" in bad


def test_split_and_merge_keep_every_piece():
    settings = Settings.for_mode(quick=True)
    pieces = convergence.split(settings)
    assert [p.shapes for p in pieces] == [(s,) for s in settings.shapes]
    parts = [
        {"settings": p, "rows": [p.shapes[0]], "shapes": list(p.shapes), "paths": {}, "curves": {}}
        for p in pieces
    ]
    merged = convergence.merge(parts)
    assert merged["rows"] == list(settings.shapes) and merged["settings"].shapes == settings.shapes
