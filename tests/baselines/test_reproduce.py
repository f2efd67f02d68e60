"""``swarm-env reproduce``: figures, results.md and results.json are written; helpers are right."""

from __future__ import annotations

import json
import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from baselines import reproduce  # noqa: E402
from baselines.experiments import channel  # noqa: E402

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _check_outputs(out, report):
    md = (out / "results.md").read_text()
    data = json.loads((out / "results.json").read_text())
    assert data["rows"] and data["figures"] == report["figures"]
    assert "| case | variant |" in md and "## Paper vs. ours" in md
    for name in report["figures"]:
        path = out / name
        assert path.read_bytes()[:8] == PNG_MAGIC
        assert 1000 < path.stat().st_size < 300_000, (name, path.stat().st_size)
        assert f"]({name})" in md
    return md, data


def test_reproduce_quick_subset_writes_figures_and_table(tmp_path, capsys):
    out = tmp_path / "repro"
    code = reproduce.main(
        ["--quick", "--seeds", "1", "--cases", "transition", "profile", "--jobs", "1", "--out", str(out)]
    )
    assert code == 0
    report = json.loads((out / "results.json").read_text())
    md, data = _check_outputs(out, report)
    assert {r["variant"] for r in data["rows"]} == {"static", "moving"}
    assert {"transition_static_trajectories.png", "transition_inside.png", "force_profile.png"} <= set(
        data["figures"]
    )
    assert data["settings"]["quick"] is True and data["settings"]["seeds"] == 1
    # the profile shows eq. 9's push vanishing at the contour while the field's does not
    p = data["profile"]
    assert p["F_r_eq9_at_minus_0.5m"] < 0.5 * p["F_r_eq9_at_minus_5m"]
    assert p["F_r_field_at_minus_0.5m"] > p["F_r_field_at_minus_5m"] > p["F_r_eq9_at_minus_5m"]
    assert (
        p["F_a_eq8_at_plus_1m"] > p["actuator_limit_N"] and p["F_a_eq45_at_plus_1m"] > p["actuator_limit_N"]
    )
    printed = capsys.readouterr().out
    assert any(line.split()[:2] == ["transition", "static"] for line in printed.splitlines())
    assert max(len(line) for line in printed.splitlines() if str(out) not in line) <= 100  # fits a terminal


def test_reproduce_rejects_unknown_cases(tmp_path):
    with pytest.raises(ValueError, match="unknown case"):
        reproduce.reproduce(tmp_path, quick=True, cases=["nope"], verbose=False)
    with pytest.raises(SystemExit):
        reproduce.main(["--cases", "nope", "--out", str(tmp_path)])


def test_channel_passage_classifies_crossings():
    geometry = SimpleNamespace(
        center=(0.0, 75.0), width=30.0, axis=np.array([0.0, 1.0]), normal=np.array([1.0, 0.0])
    )
    y = np.linspace(0.0, 150.0, 301)
    paths = [
        np.stack([np.full_like(y, 5.0), y], -1),  # straight through the passage
        np.stack([np.full_like(y, -40.0), y], -1),  # round the outside of the left wall
        np.stack([np.full_like(y, 10.0), np.minimum(y, 60.0)], -1),  # stops before the channel
        np.stack([np.where(y <= 75.5, 40.0, 0.0), y], -1),  # outside at the mid-line, inside after
    ]
    positions = np.stack(paths, axis=1)[:, None]  # (T, E = 1, N = 4, 2)
    got = channel.passage(positions, geometry)
    assert got["between"].tolist() == [1] and got["round"].tolist() == [2] and got["none"].tolist() == [1]


def test_analytic_compression_superposes_on_and_off():
    from swarm_env.world import ContourController

    ctl = ContourController(15.0)
    times = np.arange(401) / 20.0
    pressure = np.where((times > 2.0) & (times <= 10.0), 7.5, 0.0)[:, None]
    a = channel.analytic_compression(times, pressure, ctl)[:, 0]
    assert a[0] == 1.0 and a[np.searchsorted(times, 2.0)] == 1.0
    assert a[np.searchsorted(times, 9.9)] == pytest.approx(1.0 - 7.5 / 15.0, abs=1e-4)
    assert a[-1] == pytest.approx(1.0, abs=1e-4)  # relaxed after the release
    # the exact discretisation the world uses gives the same a(t)
    phi, gamma = ctl.discretize(0.05)
    x = np.zeros(2)
    sim = [1.0]
    for k in range(1, len(times)):
        x = phi @ x + pressure[k, 0] * gamma
        sim.append(1.0 - x[0])
    np.testing.assert_allclose(a, sim, atol=1e-12)


def test_settings_quick_is_shorter():
    full, quick = reproduce.Settings.for_mode(False), reproduce.Settings.for_mode(True)
    assert full.seeds == 5 and quick.seeds == 2
    assert quick.convergence_horizon < full.convergence_horizon
    assert reproduce.Settings.for_mode(True, seeds=3).seeds == 3


@pytest.mark.expensive
def test_reproduce_quick_all_cases(tmp_path):
    """The whole quick run (about 2 minutes on 2 cores)."""
    out = tmp_path / "all"
    report = reproduce.reproduce(out, quick=True, verbose=False)
    _check_outputs(out, report)
    cases = {r["case"].split()[0] for r in report["rows"]}
    assert cases == {"convergence", "transition", "obstacles", "moving", "channel"}
    assert "convergence_trajectories.png" in report["figures"]
    assert sum((out / f).stat().st_size for f in report["figures"]) < 5_000_000


def test_reproduce_by_default_leaves_the_checkout_clean(tmp_path):
    """`swarm-env reproduce` without --out writes to results/reproduce (git-ignored), never into the
    committed docs/reproduce: run in a clone of this checkout, then `git status` is clean."""
    import shutil
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[2]
    if shutil.which("git") is None or not (root / ".git").exists():
        pytest.skip("needs a git checkout")
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", "--no-hardlinks", str(root), str(clone)], check=True)
    env = {**os.environ, "PYTHONPATH": str(clone)}
    subprocess.run(
        [
            sys.executable,
            "-m",
            "baselines.reproduce",
            "--quick",
            "--seeds",
            "1",
            "--cases",
            "profile",
            "--jobs",
            "1",
        ],
        cwd=clone,
        env=env,
        check=True,
        capture_output=True,
    )
    assert (clone / "results" / "reproduce" / "results.json").exists()
    status = subprocess.run(
        ["git", "status", "--porcelain"], cwd=clone, capture_output=True, text=True, check=True
    )
    assert status.stdout == ""
