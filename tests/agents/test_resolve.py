"""agents.runs.resolve: a run folder or model file -> the policy and the env it was trained for."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from agents.runs.resolve import (
    ResolvedPolicy,
    ScenarioMismatchWarning,
    backend_of,
    register_backend,
    resolve,
    resolve_env,
)
from agents.sb3.train import latest_checkpoint
from baselines.evaluate import evaluate


def test_every_path_of_a_run_resolves_to_its_scenario_and_options(obstacles_run):
    paths = [obstacles_run, obstacles_run / "model.zip", latest_checkpoint(obstacles_run)[0]]
    for path in paths:
        r = resolve(path)
        assert isinstance(r, ResolvedPolicy)
        assert r.scenario == "obstacles" and r.run_dir == obstacles_run and r.backend == "sb3"
        assert r.env_kwargs == {"residual": True, "residual_scale": 0.3, "num_robots": 3, "max_cycles": 20}
        assert r.run_config.options["algo"] == "ppo" and r.config["schema_version"] == 2
        assert r.model_path == (path if path.is_file() else obstacles_run / "model.zip")
        actions, state = r.policy.predict(np.zeros((3, r.observation_size), np.float32), None, None, True)
        assert actions.shape == (3, 2) and state is None
    with pytest.raises(AttributeError):
        r.scenario = "convergence"  # frozen


def test_resolve_env_uses_the_run_unless_told_and_user_overrides_win(obstacles_run):
    r = resolve(obstacles_run)
    assert resolve_env(r) == ("obstacles", r.env_kwargs)
    scenario, kwargs = resolve_env(r, max_cycles=7, num_robots=4)
    assert scenario == "obstacles" and kwargs["max_cycles"] == 7 and kwargs["num_robots"] == 4
    # the user's horizon replaces the run's max_cycles rather than clashing with it
    assert "max_cycles" not in resolve_env(r, horizon=2.0)[1]
    with pytest.warns(ScenarioMismatchWarning, match="trained on scenario 'obstacles'"):
        assert resolve_env(r, "convergence")[0] == "convergence"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        resolve_env(r, "obstacles")  # the same scenario named explicitly: no warning


def test_resolve_env_refuses_what_cannot_work(obstacles_run):
    r = resolve(obstacles_run)
    with pytest.raises(ValueError, match="residual=False contradicts"):
        resolve_env(r, residual=False)
    with pytest.raises(ValueError, match="observation has 39 features .* expects 54"):
        resolve_env(r, num_neighbours=3)
    with pytest.raises(ValueError, match="valid"):
        resolve_env(r, radiuss=3)


def test_the_resolved_policy_evaluates_like_the_run_trained(obstacles_run):
    r = resolve(obstacles_run)
    scenario, kwargs = resolve_env(r)
    result = evaluate(r.policy, scenario, seeds=[0, 1], progress=False, **kwargs)
    assert result.scenario == "obstacles" and result.policy == str(obstacles_run)
    assert all(row["time"] == pytest.approx(20 * 0.05) for row in result.per_seed)


def test_missing_and_malformed_runs_raise(tmp_path, obstacles_run):
    with pytest.raises(FileNotFoundError, match="no run folder or model file"):
        resolve(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="no config.json"):
        resolve(tmp_path / "empty")
    run = tmp_path / "norun"
    run.mkdir()
    (run / "config.json").write_text((obstacles_run / "config.json").read_text())
    with pytest.raises(FileNotFoundError, match="neither model.zip nor checkpoints"):
        resolve(run)
    old_style = {"args": {"scenario": "obstacles", "algo": "dqn"}, "env_kwargs": {}}  # schema 1, no backend
    with pytest.raises(ValueError, match="'dqn'"):
        backend_of(old_style)
    config = json.loads((obstacles_run / "config.json").read_text())
    (run / "config.json").write_text(json.dumps({**config, "backend": "sb4"}))
    with pytest.raises(ValueError, match="unknown backend 'sb4'"):
        resolve(run)


def test_a_new_backend_plugs_in_by_name(tmp_path):
    class Constant:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros((*np.shape(obs)[:-1], 2), np.float32), state

    register_backend("toy", lambda model, run, config, device: Constant())
    run = tmp_path / "toy-run"
    run.mkdir()
    (run / "model.zip").write_bytes(b"")
    config = {
        "backend": "toy",
        "args": {"scenario": "transition", "algo": "x"},
        "env_kwargs": {"max_cycles": 5},
    }
    (run / "config.json").write_text(json.dumps(config))
    r = resolve(run)
    assert r.backend == "toy" and r.observation_size is None
    scenario, kwargs = resolve_env(r)
    result = evaluate(r.policy, scenario, seeds=[3], progress=False, **kwargs)
    assert result.per_seed[0]["time"] == pytest.approx(5 * 0.05)
