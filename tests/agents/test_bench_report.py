"""FormationBench's report files on synthetic units (no training): results.json's cells, the
README section generated from it, the smoke banner, a controller-only run, any arm name."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("rliable")
pytest.importorskip("matplotlib")

from test_bench_stats import _episodes, write_unit  # noqa: E402

from agents.bench.markdown import readme_section  # noqa: E402
from agents.bench.report import SMOKE_BANNER, write_report  # noqa: E402


def _units(runs, arms=("ppo", "residual"), seeds=3, budgets=(100_000, 200_000)):
    units = [write_unit(runs, "chatter", "controller", 0, [(0, 0, 0.0, _episodes(0.5))])]
    for arm in arms:
        for s in range(seeds):
            units.append(
                write_unit(
                    runs,
                    "chatter",
                    arm,
                    s,
                    [
                        (b, b + 7_520, 5.0 * (k + 1), _episodes(0.6 + 0.1 * k, seed=s))
                        for k, b in enumerate(budgets)
                    ],
                )
            )
    return units


def test_results_json_lists_every_cell_with_its_seeds_and_scores(tmp_path):
    units = _units(tmp_path / "runs")
    write_report(units, tmp_path / "runs", tmp_path / "out", command="swarm-env bench")
    res = json.loads((tmp_path / "out" / "results.json").read_text())
    cells = {(c["task"], c["arm"], c["budget"]): c for c in res["cells"]}
    assert set(cells) == {("chatter", "controller", 0)} | {
        ("chatter", a, b) for a in ("ppo", "residual") for b in (100_000, 200_000)
    }
    ppo = cells[("chatter", "ppo", 200_000)]
    assert ppo["seeds"] == [0, 1, 2] and len(ppo["scores"]) == 3 and ppo["timesteps"] == [207_520] * 3
    assert res["meta"]["smoke"] is False
    assert (tmp_path / "out" / "learning_curves_wallclock.png").stat().st_size > 0


def test_controller_only_run_reports_without_crashing(tmp_path):
    # swarm-env bench --arms controller used to raise IndexError (no learning arm, no budget)
    units = _units(tmp_path / "runs", arms=())
    paths = write_report(
        units, tmp_path / "runs", tmp_path / "out", command="swarm-env bench --arms controller"
    )
    md = (tmp_path / "out" / "results.md").read_text()
    assert "| chatter |" in md and "no learning arm" in md
    assert {p.name for p in paths} >= {"results.json", "results.md"}


def test_quick_output_carries_the_smoke_banner(tmp_path):
    units = _units(tmp_path / "runs", seeds=1)
    write_report(units, tmp_path / "runs", tmp_path / "out", command="swarm-env bench --quick --out x")
    md = (tmp_path / "out" / "results.md").read_text()
    assert md.startswith(SMOKE_BANNER)
    res = json.loads((tmp_path / "out" / "results.json").read_text())
    assert res["meta"]["smoke"] is True
    assert readme_section(tmp_path / "out" / "results.json").startswith("**Smoke run, not results**")
    rows = [line for line in md.splitlines() if line.startswith("| chatter |") and "(n=" in line]
    assert rows and all(
        "(+)" not in r and "(n=1)" in r and "[" not in r.split("|")[3] for r in rows
    )  # no verdict, n printed


def test_readme_section_is_generated_from_results_json(tmp_path):
    units = _units(tmp_path / "runs")
    write_report(units, tmp_path / "runs", tmp_path / "out", command="swarm-env bench --out docs/bench")
    res = json.loads((tmp_path / "out" / "results.json").read_text())
    text = readme_section(tmp_path / "out" / "results.json")
    assert "`swarm-env bench --out docs/bench`" in text and "| chatter |" in text
    cell = res["tasks"]["chatter"]["arms"]["ppo"]["200000"]
    assert f"{cell['iqm']:.3f}" in text  # the number comes from results.json, not typed in
    assert text == readme_section(res)


def test_arms_from_other_branches_report_with_their_own_colours(tmp_path):
    units = _units(tmp_path / "runs", arms=("mappo", "ppo_blind", "someone_elses_arm"))
    write_report(units, tmp_path / "runs", tmp_path / "out", command="swarm-env bench")
    md = (tmp_path / "out" / "results.md").read_text()
    assert "mappo @" in md and "someone_elses_arm @" in md
    from agents.bench.figures import _colour

    assert _colour("mappo") != _colour("ppo") and _colour("someone_elses_arm") == _colour("someone_elses_arm")


def test_report_only_rebuilds_from_the_committed_unit_copies(tmp_path):
    """Issue 18 item 6: a fresh clone has no runs folder, only OUT/units/*.jsonl."""
    units = _units(tmp_path / "runs")
    write_report(units, tmp_path / "runs", tmp_path / "out", command="swarm-env bench")
    first = json.loads((tmp_path / "out" / "results.json").read_text())["cells"]
    assert (tmp_path / "out" / "units" / "chatter" / "ppo" / "s2.jsonl").exists()
    write_report(units, tmp_path / "gone", tmp_path / "out", command="swarm-env bench")  # no run folders
    assert json.loads((tmp_path / "out" / "results.json").read_text())["cells"] == first


def test_a_rerun_skips_units_whose_committed_copy_is_complete(tmp_path, capsys):
    """Resuming in another session: the run folders are gone, OUT/units holds the finished units."""
    from agents.bench.cli import main

    out = tmp_path / "out"
    write_unit(tmp_path / "elsewhere", "chatter", "controller", 0, [(0, 0, 0.0, _episodes(0.5))])
    (out / "units" / "chatter" / "controller").mkdir(parents=True)
    (tmp_path / "elsewhere" / "chatter" / "controller" / "s0" / "evals.jsonl").rename(
        out / "units" / "chatter" / "controller" / "s0.jsonl"
    )
    assert (
        main(
            [
                "--tasks",
                "chatter",
                "--arms",
                "controller",
                "--runs",
                str(tmp_path / "runs"),
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert "1 units already recorded" in capsys.readouterr().out
    assert not (tmp_path / "runs" / "chatter").exists()  # nothing was evaluated again
    assert (out / "results.md").exists()


def test_readme_section_is_rewritten_between_its_markers(tmp_path):
    from agents.bench.markdown import readme_section_source, update_readme

    units = _units(tmp_path / "runs")
    write_report(units, tmp_path / "runs", tmp_path / "out", command="swarm-env bench")
    readme = tmp_path / "README.md"
    readme.write_text(
        "# x\n\n<!-- bench-section: out/results.json -->\nstale 0.123\n<!-- /bench-section -->\n\nafter\n"
    )
    assert update_readme(readme) is True
    text = readme.read_text()
    assert "stale" not in text and text.endswith("<!-- /bench-section -->\n\nafter\n")
    assert readme_section_source(readme)[1] == readme_section(
        tmp_path / "out" / "results.json", link="out/results.md"
    )
    assert update_readme(readme) is False  # idempotent
    readme.write_text("no markers\n")
    with pytest.raises(ValueError, match="bench-section"):
        update_readme(readme)


def _add_cpu_times(runs, train=100.0, evaluation=50.0):
    for path in runs.rglob("evals.jsonl"):
        rows = [json.loads(line) for line in path.read_text().splitlines()]
        path.write_text(
            "".join(
                json.dumps({**r, "train_cpu_seconds": train, "eval_cpu_seconds": evaluation}) + "\n"
                for r in rows
            )
        )


def test_cost_projection_and_partial_run_are_reported(tmp_path):
    from agents.bench.markdown import suite_cpu_hours

    units = _units(tmp_path / "runs", arms=("ppo",), seeds=3)
    _add_cpu_times(tmp_path / "runs")
    write_report(units, tmp_path / "runs", tmp_path / "out", command="swarm-env bench")
    res = json.loads((tmp_path / "out" / "results.json").read_text())
    # two budgets, each 100 s training + 50 s evaluation: 300 CPU-s per ppo unit; the controller one record: 150
    assert res["cost"]["chatter"]["ppo"] == {
        "units": 3,
        "train_cpu_seconds": 200.0,
        "eval_cpu_seconds": 100.0,
    }
    assert suite_cpu_hours(res["cost"], ["controller", "ppo"]) == pytest.approx((150 + 5 * 300) / 3600)
    assert suite_cpu_hours(res["cost"], ["controller", "residual"]) is None  # no residual unit: no projection
    assert res["completeness"] == {"cells": 2, "under_5_seeds": 2, "complete": False, "fewest_seeds": 3}
    md = (tmp_path / "out" / "results.md").read_text()
    assert "**Partial run**: 2 of 2 learning cells" in md and "CPU hours" in md
    # the cost target in Targets: (150 + 5 * 300) CPU-s over 2 cores, evaluation 50 + 5 * 100 of them
    targets = md.split("## Targets")[1].split("##")[0]
    assert "x 1 tasks x 5 seeds in at most 3 h of wall time on 2 cores: projected 0.2 h" in targets
    assert "met; evaluation is 33% of it." in targets
    with pytest.raises(ValueError, match="parts"):
        suite_cpu_hours(res["cost"], ["ppo"], parts=("training",))


def test_cost_median_counts_only_units_that_recorded_cpu_seconds(tmp_path):
    units = _units(tmp_path / "runs", arms=("ppo",), seeds=3)
    _add_cpu_times(tmp_path / "runs")
    old = next(p for p in sorted((tmp_path / "runs").rglob("evals.jsonl")) if "ppo" in p.parts)
    rows = [json.loads(line) for line in old.read_text().splitlines()]
    for r in rows:  # a unit run before the CPU-time fields existed
        r.pop("train_cpu_seconds"), r.pop("eval_cpu_seconds")
    old.write_text("".join(json.dumps(r) + "\n" for r in rows))
    write_report(units, tmp_path / "runs", tmp_path / "out", command="swarm-env bench")
    res = json.loads((tmp_path / "out" / "results.json").read_text())
    assert res["cost"]["chatter"]["ppo"]["units"] == 2
    md = (tmp_path / "out" / "results.md").read_text()
    assert "| chatter | 100 + 50 (1) | 200 + 100 (2) |" in md  # the median of the 2 that recorded them
    assert '"(units)" is how many finished units the median is over' in md


def test_findings_name_the_best_arm_with_its_difference_and_contact(tmp_path):
    units = _units(tmp_path / "runs", arms=("ppo",), seeds=5)
    write_report(units, tmp_path / "runs", tmp_path / "out", command="swarm-env bench")
    res = json.loads((tmp_path / "out" / "results.json").read_text())
    md = (tmp_path / "out" / "results.md").read_text()
    findings = md.split("## What the run says")[1].split("##")[0]
    assert "Partial run" not in findings and res["completeness"]["complete"] is True
    cell = res["tasks"]["chatter"]["arms"]["ppo"]["200000"]
    assert (
        f"Best at the last budget: ppo {cell['iqm']:.3f}, difference {cell['diff']['diff']:+.3f}" in findings
    )
    assert ("beats" if cell["mark"] == "+" else "not distinguishable") in findings


@pytest.mark.parametrize("seeds", [2, 3])
def test_beats_the_controller_from_is_undecided_below_three_seeds_not_never(tmp_path, seeds):
    """Two seeds give no interval: the efficiency table and the findings must not read "never"
    (a verdict) where the run has not decided; with 3 seeds the verdict is given."""
    units = _units(tmp_path / "runs", seeds=seeds)
    write_report(units, tmp_path / "runs", tmp_path / "out", command="swarm-env bench")
    md = (tmp_path / "out" / "results.md").read_text()
    row = next(
        line for line in md.split("## Sample efficiency")[1].splitlines() if line.startswith("| chatter |")
    )
    findings = md.split("## What the run says")[1].split("##")[0]
    cols = row.split(" | ")[1:3]  # ppo and residual: beats the controller from
    if seeds == 2:
        assert cols == ["n<3", "n<3"] and "never" not in row.split(" | ")[1:3]
        assert "First budget beating the controller: undecided" in findings
        assert "Residual below the controller at: undecided" in findings
    else:
        assert "n<3" not in row and "undecided" not in findings
        assert "First budget beating the controller: ppo at" in findings


def test_the_scripted_bar_is_reported_against_the_controller_and_the_learned_arms(tmp_path):
    runs = tmp_path / "runs"
    units = _units(runs, arms=("ppo",), seeds=3)  # controller 0.5; ppo 0.7 at the last budget
    units.append(write_unit(runs, "chatter", "go_and_stop", 0, [(0, 0, 0.0, _episodes(0.95, seed=7))]))
    write_report(units, runs, tmp_path / "out", command="swarm-env bench --arms controller,go_and_stop,ppo")
    res = json.loads((tmp_path / "out" / "results.json").read_text())
    bar = res["tasks"]["chatter"]["scripted"]["go_and_stop"]
    # paired on the same episodes: the mean of the per-episode differences, an interval above 0
    assert bar["vs_controller"]["diff"] == pytest.approx(
        bar["score"] - res["tasks"]["chatter"]["controller"]["score"]
    )
    assert bar["vs_controller"]["low"] > 0
    # ppo (0.7) against the bar (0.95): the two-level bootstrap from 3 seeds, below it
    assert bar["learners"]["ppo"]["budget"] == 200_000 and bar["learners"]["ppo"]["mark"] == "-"
    # a bar is one budget-0 cell, not a learning cell short of seeds
    assert {"task": "chatter", "arm": "go_and_stop", "budget": 0, "timesteps": [0], "seeds": [0],
            "scores": [bar["score"]]} in res["cells"]  # fmt: skip
    assert res["completeness"]["cells"] == 2
    md = (tmp_path / "out" / "results.md").read_text()
    head = next(line for line in md.splitlines() if line.startswith("| task | controller |"))
    assert head.split(" | ")[2] == "go_and_stop"
    findings = md.split("## What the run says")[1].split("##")[0]
    assert "Scripted bar go_and_stop" in findings and "ppo is below it" in findings
    assert "go_and_stop" in readme_section(tmp_path / "out" / "results.json")


def test_completeness_counts_planned_cells_not_run_and_skips_untrainable_pairs(tmp_path):
    from agents.bench.report import analyse, load_results

    units = _units(tmp_path / "runs", arms=("ppo",), seeds=5)  # chatter only
    data = load_results(units, tmp_path / "runs")
    res = analyse(data, ["chatter", "generalize"], ["controller", "ppo", "mappo"], [100_000, 200_000])
    # generalize trains to its last budget only; mappo cannot train on it (one swarm size per run)
    assert res["not_trainable"] == [
        {"task": "generalize", "arm": "mappo", "reason": res["not_trainable"][0]["reason"]}
    ]
    assert "one swarm size" in res["not_trainable"][0]["reason"]
    # chatter: ppo 2 cells of 5 seeds, mappo 2 cells not run; generalize: ppo 1 cell not run
    assert res["completeness"] == {"cells": 5, "under_5_seeds": 3, "complete": False, "fewest_seeds": 0}
