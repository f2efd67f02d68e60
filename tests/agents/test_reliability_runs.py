"""Issue 22, agents side: run folders are data (no pickle runs on evaluate), damaged inputs give
one line, full disks say so, contradicting run folders are refused."""

from __future__ import annotations

import base64
import errno
import json
import pickle
import shutil
import zipfile
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")


def _cli(argv, capsys) -> tuple[int, str]:
    from agents.cli import main

    rc = main([str(a) for a in argv])
    err = capsys.readouterr().err
    return rc, err


def _one_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if "error" in line]
    assert len(lines) == 1, err
    assert "Traceback" not in err, err
    return lines[0]


@pytest.fixture
def run(obstacles_run, tmp_path) -> Path:
    """A copy of the tiny trained run, yours to damage."""
    return Path(shutil.copytree(obstacles_run, tmp_path / "run"))


class _Payload:
    def __init__(self, target: Path) -> None:
        self.target = target

    def __reduce__(self):
        return (exec, (f"open({str(self.target)!r}, 'w').write('pwned')",))


def _poison(model_zip: Path, target: Path) -> None:
    """Replace ``data["observation_space"][":serialized:"]`` of an SB3 zip by a pickle that
    creates ``target`` when unpickled."""
    with zipfile.ZipFile(model_zip) as z:
        members = {name: z.read(name) for name in z.namelist()}
    data = json.loads(members["data"])
    data["observation_space"][":serialized:"] = base64.b64encode(pickle.dumps(_Payload(target))).decode()
    members["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(model_zip, "w") as z:
        for name, content in members.items():
            z.writestr(name, content)


def test_malicious_model_zip_is_never_unpickled_by_evaluate(run, tmp_path, capsys):
    from stable_baselines3 import PPO

    # the payload works: SB3's own loader runs it
    proof = tmp_path / "proof"
    _poison(run / "model.zip", proof)
    with pytest.raises(Exception):  # noqa: B017 -- exec returns None, SB3 then fails; the file exists
        PPO.load(run / "model.zip")
    assert proof.exists()

    target = tmp_path / "pwned"
    _poison(run / "model.zip", target)
    rc, err = _cli(["evaluate", "--policy", run, "--seeds", "1", "--no-progress"], capsys)
    assert rc == 0, err
    assert not target.exists()


def test_vecnormalize_pickle_of_an_old_run_needs_trust(tiny, tmp_path, capsys, monkeypatch):
    from agents.runs.resolve import resolve
    from agents.sb3.train import train

    out = train(tiny(tmp_path / "norm", timesteps=150, norm_obs=True, eval_freq=0, checkpoint_freq=0))
    assert (out / "vecnormalize.json").exists()
    policy = resolve(out).policy  # from the JSON statistics
    assert policy.obs_normalizer is not None
    (out / "vecnormalize.json").unlink()  # an older run: only the pickle
    monkeypatch.delenv("SWARM_ENV_TRUST_PICKLE", raising=False)
    rc, err = _cli(["evaluate", "--policy", out, "--seeds", "1", "--no-progress"], capsys)
    assert rc == 2
    assert "SWARM_ENV_TRUST_PICKLE=1" in _one_error_line(err)
    monkeypatch.setenv("SWARM_ENV_TRUST_PICKLE", "1")
    assert resolve(out).policy.obs_normalizer is not None


@pytest.mark.parametrize(
    "content, says",
    [
        ("[1, 2, 3]", "not a JSON object"),
        ('{"schema_version": 2, "backend": "sb3"}', "missing ['scenario']"),
        ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
        ('{"schema_version": 2, "backend": "sb3", "scenario": ["x"]}', "'scenario' must be a str"),
        ('{"schema_version": 2, "backend": "sb3", "scen', "not valid JSON"),
    ],
    ids=["list", "no-scenario", "deep", "scenario-list", "torn"],
)
def test_bad_config_json_is_one_line(run, capsys, content, says):
    (run / "config.json").write_text(content)
    rc, err = _cli(["evaluate", "--policy", run, "--seeds", "1", "--no-progress"], capsys)
    assert rc == 2
    assert says in _one_error_line(err)


@pytest.mark.parametrize("damage", ["truncated", "folder", "empty", "bomb"])
def test_bad_model_zip_is_one_line(run, capsys, damage):
    model = run / "model.zip"
    if damage == "truncated":
        model.write_bytes(model.read_bytes()[: model.stat().st_size // 2])
    elif damage == "folder":
        model.unlink()
        model.mkdir()
    elif damage == "empty":
        model.write_bytes(b"")
    else:  # policy.pth declared 2 GiB: refused before anything is decompressed
        with zipfile.ZipFile(model) as z:
            members = {name: z.read(name) for name in z.namelist()}
        with zipfile.ZipFile(model, "w", zipfile.ZIP_DEFLATED) as z:
            for name, content in members.items():
                z.writestr(name, content)
            z.writestr("bomb", b"\0" * (64 << 20))
    rc, err = _cli(["evaluate", "--policy", run, "--seeds", "1", "--no-progress"], capsys)
    assert rc == 2
    line = _one_error_line(err)
    assert "model.zip" in line


def test_negative_seed_start_is_one_line(capsys):
    rc, err = _cli(["evaluate", "--seeds", "2", "--seed-start", "-1", "--no-progress"], capsys)
    assert rc == 2
    assert "--seed-start must be >= 0" in _one_error_line(err)


def test_full_disk_is_one_line_and_leaves_no_temporary_file(tiny, tmp_path, capsys, monkeypatch):
    import agents.runs.files as files

    def full(path):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(files, "_fsync_file", full)
    out = tmp_path / "full"
    rc, err = _cli(["train", "--out", out, "--timesteps", "150", *tiny.argv], capsys)
    assert rc == 2
    assert "the disk is full" in _one_error_line(err)
    assert not list(out.rglob(".*.tmp-*"))


def test_full_disk_in_append_jsonl_says_so(tmp_path, monkeypatch):
    import agents.runs.files as files

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(files.os, "fsync", full)
    with pytest.raises(files.DiskFullError, match="the disk is full"):
        files.append_jsonl(tmp_path / "log.jsonl", {"a": 1})


def test_evaluate_refuses_a_residual_flip(run, capsys):
    rc, err = _cli(
        ["evaluate", "--policy", run, "--seeds", "1", "--no-progress", "--set", "residual=false"], capsys
    )
    assert rc == 2
    assert "contradicts the policy" in _one_error_line(err)


def test_resume_refuses_a_run_whose_config_contradicts_the_options(tiny, tmp_path, capsys):
    from agents.sb3.train import train

    out = train(tiny(tmp_path / "r", timesteps=150, eval_freq=0))
    rc, err = _cli(
        ["train", "--out", out, "--resume", "--no-residual", "--timesteps", "300", *tiny.argv], capsys
    )
    assert rc == 2
    assert "residual" in _one_error_line(err)


def test_resume_needs_no_trust_since_nothing_is_unpickled(tiny, tmp_path, capsys, monkeypatch):
    """config.json's ``written_by`` was the gate (a public constant anyone writes); resuming
    now reads only data, so a folder without it resumes without SWARM_ENV_TRUST_PICKLE."""
    from agents.sb3.train import train

    out = train(tiny(tmp_path / "r", timesteps=150, eval_freq=0))
    config = json.loads((out / "config.json").read_text())
    del config["written_by"]
    (out / "config.json").write_text(json.dumps(config))
    monkeypatch.delenv("SWARM_ENV_TRUST_PICKLE", raising=False)
    rc, err = _cli(["train", "--out", out, "--resume", "--timesteps", "300", *tiny.argv], capsys)
    assert rc == 0, err


def test_bench_unit_killed_after_its_first_evaluation_reruns_to_the_same_scores(
    tmp_path, monkeypatch, short_chatter
):
    """Item 8: a FormationBench unit killed after its first evaluation and rerun records what
    an uninterrupted unit records, bit for bit; a killed writer's temporary file is removed.
    (Chatter is evaluated on short episodes, ``short_chatter``: both runs alike.)"""
    torch = pytest.importorskip("torch")
    pytest.importorskip("rliable")
    torch.set_num_threads(1)
    from agents.bench import protocol
    from agents.bench.protocol import PPOSettings, Unit, run_unit, unit_dir

    ppo = PPOSettings(num_worlds=2, n_steps=2, n_minibatches=1, n_epochs=1, net_arch=(4,))
    unit = Unit("chatter", "residual", 0, budgets=(100, 200), eval_seeds=(0,), ppo=ppo)
    whole = run_unit(unit, tmp_path / "whole", log=lambda _: None)

    real, calls = protocol._train_and_evaluate, []

    def killed_after_first(*args, **kwargs):
        if calls:
            raise KeyboardInterrupt  # the process dies here, after the first evaluation
        calls.append(1)
        return real(*args, **kwargs)

    with monkeypatch.context() as m, pytest.raises(KeyboardInterrupt):  # undoes this patch only
        m.setattr(protocol, "_train_and_evaluate", killed_after_first)
        run_unit(unit, tmp_path / "killed", log=lambda _: None)
    folder = unit_dir(tmp_path / "killed", unit)
    stale = folder / "checkpoints" / ".rl_model_300_steps.tmp-99999-deadbeef.zip"
    stale.write_bytes(b"half a zip")
    rerun = run_unit(unit, tmp_path / "killed", log=lambda _: None)
    assert not stale.exists()
    drop = (
        "train_seconds",
        "eval_seconds",
        "train_cpu_seconds",
        "eval_cpu_seconds",
    )  # timings differ per run
    assert [{k: v for k, v in e.items() if k not in drop} for e in rerun] == [
        {k: v for k, v in e.items() if k not in drop} for e in whole
    ]


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_pickle_free_policy_acts_as_sb3s_own_load(tiny, tmp_path, algo):
    """The network rebuilt from config.json with policy.pth's weights is the one SB3 saved."""
    import numpy as np
    import stable_baselines3 as sb3

    from agents.runs.resolve import resolve
    from agents.sb3.train import train

    extra = {"learning_starts": 20, "batch_size": 16, "buffer_size": 500} if algo == "sac" else {}
    out = train(tiny(tmp_path / algo, algo=algo, timesteps=150, eval_freq=0, checkpoint_freq=0, **extra))
    ours = resolve(out).policy
    theirs = {"ppo": sb3.PPO, "sac": sb3.SAC}[algo].load(out / "model.zip")
    obs = np.random.default_rng(3).uniform(-1, 1, (7, ours.observation_space.shape[0])).astype(np.float32)
    np.testing.assert_array_equal(
        ours.predict(obs)[0], np.clip(theirs.predict(obs, deterministic=True)[0], -1, 1)
    )
    assert ours.model.num_timesteps == theirs.num_timesteps
