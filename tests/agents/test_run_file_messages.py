"""Issue 37, the misleading messages: each one line naming the file or the option.

On main: ``extra_observations=None`` said "'NoneType' object is not iterable"; an npz whose
header declares 8 TiB raised numpy's MemoryError naming no file; a ``vecnormalize.json`` for
another observation size failed inside numpy's broadcasting, a zero variance with epsilon 0
gave NaN observations blamed on the actions; ``schema_version "2"`` was "newer than this code
reads (2)".
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest


def _huge_npz(path: Path, names=("timesteps", "results", "ep_lengths"), shape=(2**40,)) -> Path:
    """An .npz of a few hundred bytes whose members' headers declare ``shape`` float64 (8 TiB)."""
    with zipfile.ZipFile(path, "w") as z:
        for name in names:
            buf = io.BytesIO()
            np.lib.format.write_array_header_1_0(
                buf, {"descr": "<f8", "fortran_order": False, "shape": shape}
            )
            buf.write(b"\0" * 64)
            z.writestr(f"{name}.npy", buf.getvalue())
    return path


def _one_line(err: BaseException, *words: str) -> str:
    text = str(err)
    assert "\n" not in text and len(text) < 400, text
    for w in words:
        assert w in text, f"{w!r} not in {text!r}"
    return text


def test_extra_observations_none_names_the_option():
    from swarm_env import formation_v1

    for value in (None, 3, "my_term"):
        with pytest.raises(TypeError) as err:
            formation_v1.parallel_env("convergence", num_robots=3, extra_observations=value)
        _one_line(err.value, "extra_observations", repr(value))


def test_an_npz_declaring_8_tib_is_refused_naming_the_file(tmp_path):
    from agents.runs.arrays import NpzFileError, read_npz

    path = _huge_npz(tmp_path / "evaluations.npz")
    with pytest.raises(NpzFileError) as err:
        read_npz(path)
    _one_line(err.value, str(path), "declares 8 TiB", "timesteps")


def test_read_npz_reads_what_numpy_wrote_and_refuses_pickles_and_junk(tmp_path):
    from agents.runs.arrays import NpzFileError, read_npz

    good = tmp_path / "good.npz"
    np.savez(good, timesteps=np.arange(3), results=np.ones((3, 2)))
    out = read_npz(good)
    assert out["timesteps"].tolist() == [0, 1, 2] and out["results"].shape == (3, 2)
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, x=np.array([{"a": 1}], dtype=object))
    with pytest.raises(NpzFileError, match="pickle"):
        read_npz(pickled)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(NpzFileError) as err:
        read_npz(junk)
    _one_line(err.value, str(junk))
    with pytest.raises(NpzFileError, match="of arrays, more than"):
        read_npz(good, max_bytes=8)


def test_resume_drops_an_evaluation_log_declaring_8_tib_with_a_warning(tmp_path):
    from agents.runs.resume import drop_discarded_branch

    (tmp_path / "eval").mkdir()
    npz = _huge_npz(tmp_path / "eval" / "evaluations.npz")
    with pytest.warns(UserWarning, match=r"evaluations.npz .* declares 8 TiB"):
        drop_discarded_branch(tmp_path, 100)
    assert not npz.exists()


def test_the_sb3_evaluation_callback_names_a_damaged_log(tmp_path, monkeypatch):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.callbacks import EvalCallback

    from agents.sb3.callbacks import SwarmEvalCallback

    monkeypatch.setattr(EvalCallback, "_init_callback", lambda self: None)  # only our reading of the log
    callback = SwarmEvalCallback.__new__(SwarmEvalCallback)
    callback._npz_path = _huge_npz(tmp_path / "evaluations.npz")
    with pytest.raises(ValueError) as err:  # agents.runs.arrays.NpzFileError
        callback._init_callback()
    _one_line(err.value, "evaluations.npz", "declares")


def _stats(path: Path, size: int, var: float = 1.0, epsilon: float = 1e-8) -> Path:
    stats = {"norm_obs": True, "clip_obs": 10.0, "epsilon": epsilon, "mean": [0.0] * size,
             "var": [var] * size, "count": 10.0}  # fmt: skip
    path.write_text(json.dumps(stats))
    return path


def test_vecnormalize_json_of_another_size_names_the_file(tmp_path):
    from agents.sb3.weights import ModelFileError, load_obs_normalizer

    path = _stats(tmp_path / "vecnormalize.json", 5)
    assert load_obs_normalizer(path, 5).mean.shape == (5,)
    with pytest.raises(ModelFileError) as err:
        load_obs_normalizer(path, 7)
    _one_line(err.value, str(path), "5 observation features", "reads 7")


def test_vecnormalize_json_with_zero_variance_and_no_epsilon_names_the_file(tmp_path):
    from agents.sb3.weights import ModelFileError, load_obs_normalizer

    assert np.isfinite(
        load_obs_normalizer(_stats(tmp_path / "a.json", 3, var=0.0)).normalize_obs(np.ones(3))
    ).all()
    path = _stats(tmp_path / "vecnormalize.json", 3, var=0.0, epsilon=0.0)
    with pytest.raises(ModelFileError) as err:
        load_obs_normalizer(path)
    _one_line(err.value, str(path), "var + epsilon is 0", "[0, 1, 2]")


def test_a_mismatched_vecnormalize_json_is_one_line_through_evaluate(obstacles_run, tmp_path, capsys):
    """The whole path: a trained run with norm_obs whose statistics are of another size."""
    pytest.importorskip("stable_baselines3")
    import shutil

    from agents.cli import main

    run = Path(shutil.copytree(obstacles_run, tmp_path / "run"))
    config = json.loads((run / "config.json").read_text())
    config["options"]["norm_obs"] = True
    (run / "config.json").write_text(json.dumps(config))
    _stats(run / "vecnormalize.json", 3)
    rc = main(["evaluate", "--policy", str(run), "--seeds", "1", "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = [line for line in err.splitlines() if "error" in line]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert "vecnormalize.json" in lines[0] and "3 observation features" in lines[0]


@pytest.mark.parametrize(
    ("version", "words"),
    [
        ("2", ["schema_version must be an integer", "'2' (str)"]),
        (2.0, ["schema_version must be an integer", "(float)"]),
        (True, ["schema_version must be an integer"]),
        (0, ["schema_version must be an integer >= 1"]),
        (3, ["schema_version 3 is newer than this code reads (1 to 2)"]),
    ],
)
def test_schema_version_messages_say_what_is_wrong(version, words):
    from agents.runs.config import ConfigError, RunConfig

    with pytest.raises(ConfigError) as err:
        RunConfig.from_dict({"schema_version": version, "backend": "sb3", "scenario": "convergence"})
    text = _one_line(err.value, *words)
    assert "newer" not in text or version == 3
