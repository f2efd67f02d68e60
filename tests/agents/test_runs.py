"""agents.runs: config.json as one dataclass (reading the runs written before it), the one
checkpoint finder, the backend registry and its import layering."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from agents.runs.backend import backend_names, get_backend
from agents.runs.checkpoints import RLLIB_CHECKPOINTS, SB3_CHECKPOINTS, find_checkpoints, latest_checkpoint
from agents.runs.config import SCHEMA_VERSION, ConfigError, RunConfig, read_config

DATA = Path(__file__).parent / "data"


@pytest.mark.parametrize(
    ("name", "backend"), [("config_v1_sb3.json", "sb3"), ("config_v1_rllib.json", "rllib")]
)
def test_a_schema_1_config_written_by_076e20e_reads(name, backend):
    """config.json files written before the run layer (076e20e, a flat ``args``) still load."""
    old = json.loads((DATA / name).read_text())
    config = RunConfig.from_dict(old)
    assert config.schema_version == 1 and config.backend == backend
    assert config.scenario == old["args"]["scenario"] == "convergence" and config.seed == 3
    assert config.env_kwargs == old["env_kwargs"] and config.timesteps == old["args"]["timesteps"]
    assert config.arguments["net_arch"] == [64, 64] and "out" not in config.arguments
    own = {"sb3": ("algo", "n_steps", "num_worlds"), "rllib": ("train_batch_size", "adapter")}[backend]
    assert all(k in config.options for k in own) and "scenario" not in config.options
    flat = config.args  # what a resume compares against: every argument, flat, as before
    assert all(flat[k] == v for k, v in old["args"].items() if k not in ("out", "resume", "overwrite"))


def test_schema_2_round_trips_and_refuses_what_it_cannot_read(tmp_path):
    from agents.sb3.train import TrainArgs

    args = TrainArgs(
        scenario="obstacles", seed=7, timesteps=500, overrides={"num_robots": 4}, net_arch=(8, 8)
    )
    config = RunConfig.from_args(args, "sb3", task="chatter")
    config.write(tmp_path)
    data = json.loads((tmp_path / "config.json").read_text())
    assert (
        data["schema_version"] == SCHEMA_VERSION == 2
        and data["backend"] == "sb3"
        and data["task"] == "chatter"
    )
    assert data["env_kwargs"] == {"residual": True, "residual_scale": 0.3, "num_robots": 4}
    assert data["options"]["algo"] == "ppo" and "learning_rate" in data["arguments"]
    back = read_config(tmp_path)
    assert back == RunConfig.from_dict(data) and back.extra == {"task": "chatter"} and back.seed == 7
    with pytest.raises(ConfigError, match="newer than this code reads"):
        RunConfig.from_dict({**data, "schema_version": 99})
    with pytest.raises(ConfigError, match="no 'args' object"):
        RunConfig.from_dict({"env_kwargs": {}})
    (tmp_path / "config.json").write_text("{not json")
    with pytest.raises(ConfigError, match="not valid JSON"):
        read_config(tmp_path)


def test_one_finder_for_every_backends_checkpoints(tmp_path):
    ck = tmp_path / "checkpoints"
    ck.mkdir()
    for name in ("rl_model_300_steps.zip", "rl_model_1200_steps.zip", ".rl_model_9999_steps.tmp-1-ab.zip",
                 "rl_model_vecnormalize_1200_steps.pkl"):  # fmt: skip
        (ck / name).write_bytes(b"")
    (ck / "rllib_40_steps").mkdir()
    (ck / "rllib_80_steps").mkdir()
    (ck / "rllib_80_steps" / "done").write_text("")
    assert [s for s, _ in find_checkpoints(tmp_path, SB3_CHECKPOINTS)] == [1200, 300]
    assert latest_checkpoint(tmp_path, SB3_CHECKPOINTS) == (ck / "rl_model_1200_steps.zip", 1200)
    whole = lambda p: (p / "done").exists()  # noqa: E731
    assert latest_checkpoint(tmp_path, RLLIB_CHECKPOINTS, whole) == (ck / "rllib_80_steps", 80)
    assert latest_checkpoint(tmp_path / "none") is None


def test_every_backend_is_found_by_name_without_its_library():
    """The registry imports a backend's ``BACKEND`` without SB3, torch or Ray: --help lists them all."""
    code = (
        "import sys\nfrom agents.runs.backend import backend_names, get_backend\n"
        "for n in backend_names():\n    b = get_backend(n); assert b.name == n; b.args_type\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('torch', 'stable_baselines3', 'ray')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    assert backend_names()[:2] == ("sb3", "rllib")
    with pytest.raises(ValueError, match="did you mean 'sb3'"):
        get_backend("sb4")


@pytest.mark.parametrize(("backend", "final", "checkpoint"), [
    ("sb3", "model.zip", "rl_model_<t>_steps.zip"), ("torchrl", "model.pt", "torchrl_<t>_steps.pt"),
])  # fmt: skip
def test_a_run_folder_names_its_final_model_else_its_newest_checkpoint(tmp_path, backend, final, checkpoint):
    """The model a path names (``agents.runs.backend.find_model_file``): a file is itself; a run
    folder its final model, else its newest checkpoint; an empty folder raises naming both."""
    b = get_backend(backend)
    with pytest.raises(FileNotFoundError, match=f"holds neither {final} nor checkpoints/{checkpoint}"):
        b.model_path(tmp_path, tmp_path)
    old, new = b.checkpoints.path(tmp_path, 100), b.checkpoints.path(tmp_path, 2000)
    old.parent.mkdir()
    for p in (old, new):
        p.write_bytes(b"")
    assert b.model_path(tmp_path, tmp_path) == new
    assert b.model_path(old, tmp_path) == old  # a checkpoint asked for by name, not the newest
    (tmp_path / final).write_bytes(b"")
    assert b.model_path(tmp_path, tmp_path) == tmp_path / final
    assert b.model_path(str(tmp_path), str(tmp_path)) == tmp_path / final


def test_every_backend_takes_the_one_hooks_type_and_refuses_what_it_cannot_honour(tmp_path):
    """``agents.runs.session.Hooks`` for every backend; RLlib and TorchRL have no SB3 model, so
    ``on_new_model`` and ``callbacks`` raise, naming them, before the folder is touched."""
    from agents.rllib.train import RLlibTrainArgs
    from agents.runs.session import Hooks
    from agents.sb3.train import TrainHooks
    from agents.torchrl.args import TorchRLTrainArgs

    assert TrainHooks is Hooks
    for name, args_type in (("rllib", RLlibTrainArgs), ("torchrl", TorchRLTrainArgs)):
        out = tmp_path / name
        for hooks in (Hooks(on_new_model=print), Hooks(callbacks=lambda vec: [])):
            with pytest.raises(TypeError, match="does not support the hooks"):
                get_backend(name).train(args_type(out=str(out)), hooks)
        assert not out.exists()


def test_no_import_cycle_between_the_backends_and_the_run_layer():
    """agents.runs imports no backend at module level, and the RLlib backend does not import the
    SB3 one (issue 19: agents.train <-> agents.rllib.train was a cycle)."""
    code = (
        "import sys\nimport agents.runs.cli, agents.runs.folder, agents.runs.resolve, agents.runs.config\n"
        "a = sorted(m for m in sys.modules if m.startswith(('agents.sb3', 'agents.rllib')))\n"
        "import agents.rllib.train\n"
        "b = sorted(m for m in sys.modules if m.startswith('agents.sb3'))\n"
        "print(a, b)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[] []"


def test_train_help_lists_every_backend_and_its_options(capsys):
    from agents.runs.cli import main

    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert "--backend {sb3,rllib,torchrl}" in out and "sb3 options" in out and "--n-steps" in out
    assert "--backend rllib options" in out and "--train-batch-size" in out
    with pytest.raises(SystemExit):
        main(["--backend", "rllib", "--help"])
    out = capsys.readouterr().out
    assert (
        "rllib options:" in out
        and "--num-env-runners NUM_ENV_RUNNERS" in out
        and "--n-steps N_STEPS" not in out
    )
    assert "--backend sb3 options" in out  # the other backend named, with its options
