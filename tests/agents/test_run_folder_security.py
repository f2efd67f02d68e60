"""Issue 36, items 3 and 4: a run folder received from someone else never runs code and never
makes this code touch a file outside it. Each test is one attack of the issue: the payload (a
pickle that creates a "victim" folder) never runs, the victim file is never changed."""

from __future__ import annotations

import base64
import io
import json
import os
import pickle
import shutil
import struct
import tracemalloc
import zipfile
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")
torch = pytest.importorskip("torch")


class _Payload:
    """Unpickling it creates the folder ``victim`` (the proof that code ran)."""

    def __init__(self, victim: Path) -> None:
        self.victim = str(victim)

    def __reduce__(self):
        return (os.mkdir, (self.victim,))


def _payload(victim: Path) -> bytes:
    return pickle.dumps(_Payload(victim))


@pytest.fixture(scope="module")
def sb3_run(tmp_path_factory, tiny_session):
    """A tiny PPO run (VecNormalize of the rewards) with checkpoints at 150 and 300."""
    from agents.sb3.train import train

    return train(tiny_session(tmp_path_factory.mktemp("sb3") / "run", timesteps=300, eval_freq=0))


def _copy(run: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(run, tmp_path / "received"))


def _cli(argv) -> int:
    from agents.cli import main

    return main([str(a) for a in argv])


def _rewrite_zip(path: Path, change) -> None:
    """Rewrite the zip ``path`` with ``change(name, bytes) -> bytes`` applied to every member."""
    with zipfile.ZipFile(path) as z:
        members = [(i.filename, z.read(i.filename)) for i in z.infolist()]
    with zipfile.ZipFile(path, "w") as z:
        for name, data in members:
            z.writestr(name, change(name, data))


def test_resume_of_a_received_sb3_folder_runs_none_of_its_pickles(sb3_run, tmp_path, capsys, tiny):
    run = _copy(sb3_run, tmp_path)
    victim = tmp_path / "victim"
    ckpt = run / "checkpoints"
    for pkl in ckpt.glob("rl_model_vecnormalize_*_steps.pkl"):  # SB3's VecNormalize pickle
        pkl.write_bytes(_payload(victim))

    def poison(name: str, data: bytes) -> bytes:  # the zip's cloudpickled `data` (SB3's PPO.load)
        if name != "data":
            return data
        blob = json.loads(data)
        blob["observation_space"] = {
            ":type:": "x",
            ":serialized:": base64.b64encode(_payload(victim)).decode(),
        }
        return json.dumps(blob).encode()

    for z in ckpt.glob("rl_model_*_steps.zip"):
        _rewrite_zip(z, poison)
    assert json.loads((run / "config.json").read_text())["written_by"]  # the public gate of main
    os.environ.pop("SWARM_ENV_TRUST_PICKLE", None)
    rc = _cli(["train", "--out", run, "--resume", "--timesteps", "450", *tiny.argv, "--eval-freq", "0"])
    assert rc == 0, capsys.readouterr().err
    assert not victim.exists()  # no payload ran, and the run continued from its data
    assert json.loads((run / "train_summary.json").read_text())["num_timesteps"] == 450


@pytest.mark.parametrize("value", ["0", "false", "no", "off", "False", "", "2"])
def test_only_1_true_yes_mean_trust(value, monkeypatch):
    from agents.runs.trust import trust_pickle

    monkeypatch.setenv("SWARM_ENV_TRUST_PICKLE", value)
    assert not trust_pickle()
    for yes in ("1", "true", "yes", "TRUE", " Yes "):
        monkeypatch.setenv("SWARM_ENV_TRUST_PICKLE", yes)
        assert trust_pickle()


def test_trust_pickle_false_does_not_unpickle_on_evaluate(tmp_path, monkeypatch, tiny):
    """``SWARM_ENV_TRUST_PICKLE=false`` turned unpickling on: a plain evaluate ran the payload."""
    from agents.runs.resolve import resolve
    from agents.sb3.train import train

    out = train(tiny(tmp_path / "norm", timesteps=150, norm_obs=True, eval_freq=0, checkpoint_freq=0))
    victim = tmp_path / "victim"
    for p in [out / "vecnormalize.json", *(out / "checkpoints").glob("*.json")]:
        p.unlink()  # an older run: only the pickles
    for p in [out / "vecnormalize.pkl", *(out / "checkpoints").glob("*vecnormalize*.pkl")]:
        p.write_bytes(_payload(victim))
    monkeypatch.setenv("SWARM_ENV_TRUST_PICKLE", "false")
    with pytest.raises(ValueError, match="SWARM_ENV_TRUST_PICKLE=1"):
        resolve(out)
    assert not victim.exists()


# ---------------------------------------------------------------------------------- zip bombs
def _deflated_torch_file(state: dict) -> bytes:
    """``torch.save(state)`` with every record deflated (torch's reader would inflate them)."""
    buf = io.BytesIO()
    torch.save(state, buf)
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(buf.getvalue())) as src, zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            dst.writestr(info.filename, src.read(info.filename), compress_type=zipfile.ZIP_DEFLATED)
    return out.getvalue()


def _spy_torch_load(monkeypatch) -> list:
    calls: list = []
    real = torch.load

    def spy(*args, **kwargs):
        calls.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(torch, "load", spy)
    return calls


def test_a_deflate_bomb_nested_in_policy_pth_is_refused_before_torch_reads_it(sb3_run, tmp_path, monkeypatch):
    from agents.runs.resolve import resolve
    from agents.runs.trust import ModelFileError

    run = _copy(sb3_run, tmp_path)
    bomb = _deflated_torch_file({"w": torch.zeros(8 << 20)})  # 32 MiB of zeros in ~40 kB
    assert len(bomb) < 1 << 20
    _rewrite_zip(run / "model.zip", lambda name, data: bomb if name == "policy.pth" else data)
    calls = _spy_torch_load(monkeypatch)
    with pytest.raises(ModelFileError, match="compressed"):
        resolve(run)
    assert calls == []  # refused from the zip's records: nothing was inflated


def _understate(path: Path, member: str, declared: int) -> None:
    """Patch the central directory and local header of ``member`` to declare ``declared`` bytes."""
    raw = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as z:
        info = z.getinfo(member)
    struct.pack_into("<I", raw, info.header_offset + 22, declared)  # local header: uncompressed size
    pos = 0
    while True:  # the central directory entry of ``member``
        pos = raw.find(b"PK\x01\x02", pos)
        name_len = struct.unpack_from("<H", raw, pos + 28)[0]
        if raw[pos + 46 : pos + 46 + name_len] == member.encode():
            break
        pos += 4
    struct.pack_into("<I", raw, pos + 24, declared)  # central directory: uncompressed size
    path.write_bytes(bytes(raw))


def test_a_central_directory_that_understates_a_size_decompresses_no_further(sb3_run, tmp_path):
    from agents.runs.resolve import resolve
    from agents.runs.trust import ModelFileError

    run = _copy(sb3_run, tmp_path)
    model = run / "model.zip"
    with zipfile.ZipFile(model) as z:
        members = [(i.filename, z.read(i.filename)) for i in z.infolist()]
    with zipfile.ZipFile(model, "w") as z:
        for name, data in members:
            payload = bytes(96 << 20) if name == "policy.pth" else data  # 96 MiB of zeros, ~100 kB deflated
            z.writestr(name, payload, compress_type=zipfile.ZIP_DEFLATED)
    _understate(model, "policy.pth", 4096)
    tracemalloc.start()
    try:
        with pytest.raises(ModelFileError):
            resolve(run)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 24 << 20, f"{peak / 2**20:.0f} MiB decompressed"  # main: the whole 96 MiB at once


def test_a_torchrl_model_pt_bomb_is_refused_before_torch_reads_it(tmp_path, monkeypatch):
    from agents.runs.config import RunConfig
    from agents.runs.trust import ModelFileError

    pytest.importorskip("torchrl")
    from agents.torchrl.algorithms import load_policy

    run = tmp_path / "run"
    run.mkdir()
    RunConfig(backend="torchrl", scenario="convergence", env_kwargs={"num_robots": 3},
              arguments={"net_arch": [8, 8]}).write(run)  # fmt: skip
    (run / "model.pt").write_bytes(_deflated_torch_file({"policy": {"w": torch.zeros(8 << 20)}}))
    calls = _spy_torch_load(monkeypatch)
    with pytest.raises(ModelFileError, match="compressed"):
        load_policy(run / "model.pt", run)
    assert calls == []


def test_a_flipped_byte_in_torchrl_weights_is_found(tmp_path):
    from agents.runs.trust import ModelFileError, torch_load_file

    path = tmp_path / "model.pt"
    torch.save({"policy": {"w": torch.arange(1000.0)}}, path)
    raw = bytearray(path.read_bytes())
    at = raw.find(struct.pack("<f", 500.0))
    raw[at] ^= 0x01
    path.write_bytes(bytes(raw))
    with pytest.raises(ModelFileError, match="checksum"):
        torch_load_file(path)


def test_a_huge_net_arch_in_config_json_is_refused_before_any_network_is_built(
    sb3_run, tmp_path, monkeypatch
):
    from agents.runs.resolve import resolve
    from agents.runs.trust import ModelFileError
    from agents.sb3 import weights

    run = _copy(sb3_run, tmp_path)
    config = json.loads((run / "config.json").read_text())
    config["arguments"]["net_arch"] = [20000, 20000]
    (run / "config.json").write_text(json.dumps(config))
    built: list = []
    monkeypatch.setattr(weights, "_build_policy", lambda *a: built.append(a))
    with pytest.raises(ModelFileError, match="1 to 8 layer sizes"):
        resolve(run)
    assert built == []


# ---------------------------------------------------------------------------------- symlinks
def test_a_symlinked_lock_never_touches_its_target(tmp_path, capsys, tiny):
    victim = tmp_path / "precious.txt"
    victim.write_text("keep me\n")
    run = tmp_path / "run"
    run.mkdir()
    (run / ".lock").symlink_to(victim)
    rc = _cli(["train", "--out", run, "--timesteps", "150", *tiny.argv])
    err = capsys.readouterr().err
    assert rc == 2 and "symbolic link" in err and "Traceback" not in err
    assert victim.read_text() == "keep me\n"


def test_resume_refuses_a_symlinked_tensorboard_folder(sb3_run, tmp_path, capsys, tiny):
    run = _copy(sb3_run, tmp_path)
    elsewhere = tmp_path / "elsewhere"
    shutil.move(run / "tb", elsewhere)
    (run / "tb").symlink_to(elsewhere, target_is_directory=True)
    before = {p: p.read_bytes() for p in elsewhere.rglob("*") if p.is_file()}
    assert before
    rc = _cli(["train", "--out", run, "--resume", "--timesteps", "450", *tiny.argv])
    err = capsys.readouterr().err
    assert rc == 2 and "symbolic link" in err and "Traceback" not in err
    assert {p: p.read_bytes() for p in elsewhere.rglob("*") if p.is_file()} == before


# ---------------------------------------------------------------------------------- RLlib
def _fake_rllib_checkpoint(run: Path, steps: int, victim: Path) -> Path:
    """An RLlib checkpoint folder whose learner state is a payload (manifest and mark in place)."""
    from agents.rllib.checkpoints import MARK, MODULE_STATE, checkpoint_dir, write_manifest

    ck = checkpoint_dir(run, steps)
    (ck / MODULE_STATE).parent.mkdir(parents=True)
    (ck / MODULE_STATE).write_bytes(_payload(victim))
    (ck / MARK).write_text("{}")
    write_manifest(ck)
    return ck


def _rllib_args(run: Path):
    from agents.rllib.train import RLlibTrainArgs

    return RLlibTrainArgs(out=str(run), resume=True, timesteps=300, overrides={"num_robots": 3})


def test_rllib_resume_of_a_received_checkpoint_is_refused_without_this_users_signature(tmp_path, monkeypatch):
    from agents.rllib.train import _prepare_run_folder
    from agents.runs.config import RunConfig
    from agents.runs.resume import ResumeError
    from agents.runs.trust import user_key

    user_key()  # this user has a key (and signed other runs): a received folder still fails
    run = tmp_path / "run"
    args = _rllib_args(run)
    RunConfig.from_args(args, "rllib").write(run)  # written_by: WRITER, as anyone can write it
    victim = tmp_path / "victim"
    ck = _fake_rllib_checkpoint(run, 150, victim)
    monkeypatch.delenv("SWARM_ENV_TRUST_PICKLE", raising=False)
    with pytest.raises(ResumeError, match="not signed by this user"):
        _prepare_run_folder(args, run)
    (ck / "signature.json").write_text(json.dumps({"hmac_sha256": "0" * 64}))  # a forged one
    with pytest.raises(ResumeError, match="not made with this user's key"):
        _prepare_run_folder(args, run)
    assert not victim.exists()


def test_rllib_resume_accepts_this_users_signature_and_not_a_changed_file(tmp_path, monkeypatch):
    from agents.runs.resume import ResumeError, require_trusted
    from agents.runs.trust import sign_folder

    run = tmp_path / "run"
    ck = _fake_rllib_checkpoint(run, 150, tmp_path / "victim")
    sign_folder(ck)
    monkeypatch.delenv("SWARM_ENV_TRUST_PICKLE", raising=False)
    require_trusted(run, ck)  # signed here: passes
    (ck / "rllib_checkpoint.json").write_text('{"changed": 1}')
    with pytest.raises(ResumeError, match="not made with this user's key"):
        require_trusted(run, ck)
    monkeypatch.setenv("SWARM_ENV_TRUST_PICKLE", "1")
    require_trusted(run, ck)  # the explicit override
