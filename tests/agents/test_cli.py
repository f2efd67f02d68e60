"""The swarm-env command line, called the way a user calls it."""

from __future__ import annotations

import json

import imageio.v2 as imageio
import numpy as np
import pytest

from agents.cli import main, parse_overrides


def test_parse_overrides_types():
    assert parse_overrides(["radius=50", "k_a=1.5", "shape=star", "residual=true", "x=none"]) == {
        "radius": 50,
        "k_a": 1.5,
        "shape": "star",
        "residual": True,
        "x": None,
    }
    with pytest.raises(ValueError, match="key=value"):
        parse_overrides(["radius"])


def test_render_writes_an_animation(tmp_path, capsys, robot_pixels):
    out = tmp_path / "obstacles.gif"
    assert (
        main(["render", "--scenario", "obstacles", "--max-cycles", "30", "--every", "10", "--out", str(out)])
        == 0
    )
    frames = imageio.mimread(out)
    assert len(frames) == 4  # the first frame and one every 10 of 30 steps
    assert frames[0].shape[-1] in (3, 4) and frames[0].shape[0] > 100
    assert all(robot_pixels(f) > 0 for f in frames)  # the robots are drawn in every frame
    assert any(not np.array_equal(frames[0], f) for f in frames[1:])  # and they move
    assert "wrote" in capsys.readouterr().out


def test_unknown_override_is_reported_with_the_valid_names(capsys):
    assert (
        main(["evaluate", "--scenario", "transition", "--seeds", "1", "--set", "radiuss=3", "--no-progress"])
        == 2
    )
    err = capsys.readouterr().err
    assert "did you mean 'radius'?" in err and "valid:" in err


def test_help_lists_the_commands(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    for command in ("demo", "evaluate", "render", "reproduce", "train"):
        assert command in out


def test_demo_prints_the_metrics_table_and_writes_a_figure(tmp_path, capsys, monkeypatch):
    import baselines.evaluate

    full = baselines.evaluate.evaluate

    def short_convergence(policy, scenario, **kwargs):
        # the convergence rows are only counted here (their physics: tests/baselines/test_paper_cases.py);
        # 40 steps instead of up to 6,000 save half of the demo's time
        return full(policy, scenario, **({"max_cycles": 40} if scenario == "convergence" else {}), **kwargs)

    monkeypatch.setattr(baselines.evaluate, "evaluate", short_convergence)
    assert main(["demo", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if line.startswith(("obstacles", "convergence"))]
    assert len(lines) == 4
    # the paper's contrast: eq. 40 leaves nobody at the triangle, eq. 41 brings robots in
    assert lines[0].split()[2] == "0.00" and float(lines[1].split()[2]) > 0.2
    assert (tmp_path / "demo_obstacles_modified.png").stat().st_size > 10_000


# ---------------------------------------------------------------- a trained run on the CLI
def test_evaluate_a_run_without_scenario_uses_the_scenario_it_was_trained_on(obstacles_run, tmp_path, capsys):
    out = tmp_path / "eval"
    assert (
        main(["evaluate", "--policy", str(obstacles_run), "--seeds", "2", "--no-progress", "--out", str(out)])
        == 0
    )
    printed = capsys.readouterr()
    assert printed.out.splitlines()[0] == f"obstacles | {obstacles_run}  (2 seeds)"
    assert "scenario 'obstacles'" in printed.err
    saved = json.loads(next(out.glob("*.json")).read_text())
    assert saved["scenario"] == "obstacles"
    assert saved["env_kwargs"] == {"residual": True, "residual_scale": 0.3, "num_robots": 3, "max_cycles": 20}
    assert all(row["time"] == pytest.approx(1.0) for row in saved["per_seed"])  # the run's max_cycles


def test_render_a_run_without_scenario_uses_its_scenario_and_options(obstacles_run, tmp_path, capsys):
    out = tmp_path / "run.gif"
    argv = [
        "render",
        "--policy",
        str(obstacles_run / "model.zip"),
        "--every",
        "5",
        "--out",
        str(out),
        "--no-progress",
    ]
    assert main(argv) == 0
    assert "scenario 'obstacles'" in capsys.readouterr().out
    frames = imageio.mimread(out)
    assert len(frames) == 1 + 20 // 5  # the run's 20 steps, not channel's 6400


def test_explicit_options_win_and_contradictions_are_errors(obstacles_run, tmp_path, capsys):
    out = tmp_path / "run.gif"
    argv = ["render", "--policy", str(obstacles_run), "--max-cycles", "10", "--every", "5", "--out", str(out)]
    assert main([*argv, "--no-progress"]) == 0
    assert len(imageio.mimread(out)) == 3
    capsys.readouterr()
    assert main(["evaluate", "--policy", str(obstacles_run), "--seeds", "1", "--set", "residual=false"]) == 2
    assert "contradicts" in capsys.readouterr().err
    assert (
        main(["evaluate", "--policy", str(obstacles_run), "--seeds", "1", "--set", "num_obstacle_points=2"])
        == 2
    )
    assert "features per robot" in capsys.readouterr().err
    code = main(
        [
            "evaluate",
            "--policy",
            str(obstacles_run),
            "--scenario",
            "transition",
            "--seeds",
            "1",
            "--no-progress",
        ]
    )
    assert code == 0
    captured = capsys.readouterr()
    assert captured.out.startswith(f"transition | {obstacles_run}")
    assert "swarm-env: warning: the policy was trained on scenario 'obstacles'" in captured.err


# ---------------------------------------------------------------- one --set grammar
def test_set_takes_several_items_or_repeats_and_json_values(capsys, tmp_path):
    from agents.sb3.train import parse_args

    items = ["residual=True", 'reward_weights={"collision": 30}', "max_cycles=20", "num_robots=3"]
    one = parse_args(["--set", *items]).overrides
    repeated = parse_args([arg for item in items for arg in ("--set", item)]).overrides
    assert (
        one
        == repeated
        == {"residual": True, "reward_weights": {"collision": 30}, "max_cycles": 20, "num_robots": 3}
    )
    for k, argv in enumerate(
        (["--set", "max_cycles=5", "num_robots=3"], ["--set", "max_cycles=5", "--set", "num_robots=3"])
    ):
        out = tmp_path / str(k)
        assert (
            main(
                [
                    "evaluate",
                    "--scenario",
                    "transition",
                    "--seeds",
                    "1",
                    "--no-progress",
                    "--out",
                    str(out),
                    *argv,
                ]
            )
            == 0
        )
        saved = json.loads(next(out.glob("*.json")).read_text())
        assert saved["env_kwargs"] == {"max_cycles": 5, "num_robots": 3}
        assert saved["per_seed"][0]["time"] == pytest.approx(0.25)


def test_evaluate_writes_json_and_csv(tmp_path, capsys):
    code = main(
        [
            "evaluate",
            "--scenario",
            "transition",
            "--policy",
            "potential-field",
            "--variant",
            "field",
            "--seeds",
            "2",
            "--out",
            str(tmp_path),
            "--set",
            "max_cycles=40",
            "--no-progress",
        ]
    )
    assert code == 0
    out = capsys.readouterr().out
    assert "inside_fraction" in out and "95% CI" in out
    data = json.loads((tmp_path / "transition_potential-field_field.json").read_text())
    assert data["seeds"] == [9_000_000, 9_000_001] and len(data["per_seed"]) == 2  # held out by default
    assert (tmp_path / "transition_potential-field_field.csv").read_text().count("\n") == 3


def test_evaluate_defaults_to_held_out_seeds_and_a_deterministic_scenario_reports_n_1(capsys):
    from agents.bench.protocol import ABLATION_WORLD_SEED_BASE, TRAIN_WORLD_SEED_BASE
    from baselines.evaluate import EVAL_SEED_START

    # above training (seed + e), periodic eval (10,000 + e), bench's held-out (100,000 +) and clear
    # of FormationBench's training and ablation worlds (base + seed * 10,000 + ...)
    assert EVAL_SEED_START >= ABLATION_WORLD_SEED_BASE + 1_000_000 > TRAIN_WORLD_SEED_BASE + 1_000_000
    code = main(
        ["evaluate", "--scenario", "obstacles", "--seeds", "3", "--set", "max_cycles=20", "--no-progress"]
    )
    assert code == 0
    out = capsys.readouterr().out
    assert "3 seeds gave identical episodes" in out and "n = 1" in out
    row = next(line for line in out.splitlines() if line.startswith("min_separation"))
    assert row.split()[-1] == "1"  # n
    code = main(
        ["evaluate", "--scenario", "convergence", "--seeds", "2", "--set", "max_cycles=20", "--no-progress"]
    )
    out = capsys.readouterr().out
    assert "identical" not in out
    row = next(line for line in out.splitlines() if line.startswith("min_separation"))
    assert row.split()[-1] == "2"


def test_compare_prints_policies_side_by_side_with_paired_differences(capsys):
    code = main(["compare", "zero", "potential-field", "--scenario", "convergence", "--seeds", "3",
                 "--set", "max_cycles=60", "num_robots=4", "--no-progress"])  # fmt: skip
    assert code == 0
    out = capsys.readouterr().out
    assert "A: zero" in out and "B: potential-field" in out and "B - A (paired)" in out
    assert "seeds 9,000,000..9,000,002" in out
    effort = next(line for line in out.splitlines() if line.startswith("control_effort"))
    a, b, diff = (
        float(cell.split()[0])
        for cell in effort[30:].split("  ")
        if cell.strip() and cell.strip()[0] in "+-0123456789"
    )
    assert a == 0 and b > 0 and diff == pytest.approx(b - a, rel=1e-2)


def test_compare_needs_two_policies_and_the_same_seeds(capsys):
    from agents.evaluate import paired_differences
    from baselines.evaluate import evaluate

    assert main(["compare", "zero"]) == 2
    assert "at least two policies" in capsys.readouterr().err
    a = evaluate("zero", "convergence", seeds=[1, 2], progress=False, max_cycles=5)
    b = evaluate("zero", "convergence", seeds=[1, 3], progress=False, max_cycles=5)
    with pytest.raises(ValueError, match="same seeds"):
        paired_differences(a, b, "inside_fraction")
