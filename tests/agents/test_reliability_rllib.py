"""Issue 22, RLlib side: evaluate reads no pickle from a run folder; --resume and evaluate fall
back past a damaged newest checkpoint (truncated learner_group files), as SB3's do."""

from __future__ import annotations

import json
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("ray.rllib")
torch = pytest.importorskip("torch")
torch.set_num_threads(1)

import ray  # noqa: E402
from rllib_tiny import TRAIN, start_local_ray  # noqa: E402

from agents.cli import main as cli_main  # noqa: E402

# every test that starts a local Ray cluster runs in one xdist worker (`-n 2 --dist loadgroup`):
# two clusters started side by side on 2 cores starve each other
pytestmark = pytest.mark.xdist_group("ray")


@pytest.fixture(scope="module")
def rllib_run(tmp_path_factory):
    start_local_ray()
    run = tmp_path_factory.mktemp("rllib") / "run"
    assert cli_main([*TRAIN, "--timesteps", "800", "--out", str(run)]) == 0
    yield run
    ray.shutdown()


class _Payload:
    def __init__(self, target: Path) -> None:
        self.target = target

    def __reduce__(self):
        return (exec, (f"open({str(self.target)!r}, 'w').write('pwned')",))


def test_evaluate_unpickles_nothing(rllib_run, tmp_path, capsys):
    from agents.rllib.checkpoints import write_manifest

    run = Path(shutil.copytree(rllib_run, tmp_path / "run"))
    newest = run / "checkpoints" / "rllib_800_steps"
    target = tmp_path / "pwned"
    for name in ("class_and_ctor_args.pkl", "module_state.pkl"):
        for f in newest.rglob(name):
            f.write_bytes(pickle.dumps(_Payload(target)))
    write_manifest(newest)  # a consistent (but hostile) checkpoint
    assert cli_main(["evaluate", "--policy", str(run), "--seeds", "1", "--no-progress"]) == 0
    assert not target.exists()
    assert "rllib_800_steps" in capsys.readouterr().err


def test_damaged_newest_checkpoint_is_skipped_by_evaluate_and_resume(rllib_run, tmp_path, capsys):
    from agents.runs.resolve import resolve

    run = Path(shutil.copytree(rllib_run, tmp_path / "run"))
    state = run / "checkpoints" / "rllib_800_steps" / "learner_group" / "learner" / "state.pkl"
    state.write_bytes(state.read_bytes()[: state.stat().st_size // 2])  # truncated
    resolved = resolve(run)
    assert resolved.model_path.name == "rllib_400_steps"
    err = capsys.readouterr().err
    assert "skipping 1 newer checkpoint" in err and "truncated" in err
    obs = np.zeros((3, resolved.observation_size), np.float32)
    assert np.isfinite(resolved.policy.predict(obs)[0]).all()

    assert cli_main([*TRAIN, "--timesteps", "800", "--out", str(run), "--resume"]) == 0
    out = capsys.readouterr().out
    assert "resuming" in out and "rllib_400_steps" in out
    lines = [json.loads(line) for line in (run / "train_metrics.jsonl").read_text().splitlines()]
    assert [r["timesteps"] for r in lines] == [400, 800]  # the damaged branch's record was replaced
    assert resolve(run).model_path.name == "rllib_800_steps"  # rewritten whole


def test_an_older_checkpoint_without_weights_needs_trust(rllib_run, tmp_path, capsys, monkeypatch):
    from agents.rllib.checkpoints import WEIGHTS, write_manifest

    run = Path(shutil.copytree(rllib_run, tmp_path / "run"))
    for ck in (run / "checkpoints").iterdir():
        (ck / WEIGHTS).unlink()
        write_manifest(ck)
    monkeypatch.delenv("SWARM_ENV_TRUST_PICKLE", raising=False)
    capsys.readouterr()
    assert cli_main(["evaluate", "--policy", str(run), "--seeds", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "SWARM_ENV_TRUST_PICKLE=1" in err and "Traceback" not in err
    monkeypatch.setenv("SWARM_ENV_TRUST_PICKLE", "1")
    assert cli_main(["evaluate", "--policy", str(run), "--seeds", "1", "--no-progress"]) == 0
