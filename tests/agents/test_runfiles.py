"""agents.runs.files: atomic writes leave the old or the new file, never half; one writer per run."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from agents.runs.files import (
    RunLock,
    RunLockedError,
    append_jsonl,
    atomic_save,
    atomic_write_bytes,
    atomic_write_text,
    read_jsonl,
)


def _leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if ".tmp-" in p.name)


def test_atomic_write_replaces_whole_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "sub" / "config.json"
    atomic_write_text(path, "old")
    atomic_write_text(path, "new text")
    assert path.read_text() == "new text"
    atomic_write_bytes(path, b"\x00\x01")
    assert path.read_bytes() == b"\x00\x01"
    assert _leftovers(path.parent) == []


def test_atomic_save_failure_keeps_the_previous_file(tmp_path):
    path = tmp_path / "model.zip"
    atomic_write_bytes(path, b"complete")

    def crash(tmp):
        tmp.write_bytes(b"half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        atomic_save(path, crash)
    assert path.read_bytes() == b"complete"
    assert _leftovers(tmp_path) == []


def test_atomic_save_keeps_the_suffix_for_writers_that_append_one(tmp_path):
    seen = []
    atomic_save(tmp_path / "rl_model_10_steps.zip", lambda tmp: (seen.append(tmp), tmp.write_bytes(b"z")))
    assert seen[0].suffix == ".zip" and seen[0].name.startswith(".")
    assert not list(tmp_path.glob("rl_model_*_steps.zip.*"))
    with pytest.raises(FileNotFoundError, match="did not write"):
        atomic_save(tmp_path / "x.pkl", lambda tmp: None)


def test_wrong_types_are_rejected(tmp_path):
    with pytest.raises(TypeError, match="bytes"):
        atomic_write_bytes(tmp_path / "a", "text")
    with pytest.raises(TypeError, match="str"):
        atomic_write_text(tmp_path / "a", b"bytes")
    with pytest.raises(TypeError, match="dict"):
        append_jsonl(tmp_path / "a.jsonl", [1, 2])


def test_append_jsonl_appends_and_survives_a_torn_line(tmp_path):
    import numpy as np

    path = tmp_path / "eval" / "metrics.jsonl"
    append_jsonl(path, {"timesteps": 0, "x": np.float64(0.5)})
    append_jsonl(path, {"timesteps": 10, "v": np.arange(2)})
    with path.open("a") as f:  # a crash in the middle of a write
        f.write('{"timesteps": 2')
    append_jsonl(path, {"timesteps": 20})
    assert read_jsonl(path) == [{"timesteps": 0, "x": 0.5}, {"timesteps": 10, "v": [0, 1]}, {"timesteps": 20}]
    assert read_jsonl(tmp_path / "missing.jsonl") == []


def test_run_lock_refuses_a_second_holder_with_one_line(tmp_path):
    run = tmp_path / "run"
    with RunLock(run) as lock:
        assert lock.held
        with pytest.raises(RunLockedError) as err:
            RunLock(run).acquire()
        message = str(err.value)
        assert "\n" not in message and str(run) in message and str(os.getpid()) in message
        assert isinstance(err.value, RuntimeError)
    with RunLock(run):  # released: can be taken again
        pass


def test_run_lock_excludes_another_process_and_dies_with_it(tmp_path):
    run = tmp_path / "run"
    holder = textwrap.dedent(
        f"""
        import sys, time
        from agents.runs.files import RunLock
        lock = RunLock({str(run)!r}).acquire()
        print("locked", flush=True)
        time.sleep(60)
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", holder], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "locked"
        with pytest.raises(RunLockedError, match=f"pid {proc.pid}"):
            RunLock(run).acquire()
    finally:
        proc.kill()
        proc.wait()
    with RunLock(run):  # a killed holder leaves no stale lock
        pass
