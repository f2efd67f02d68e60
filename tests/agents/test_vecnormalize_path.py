"""A run's VecNormalize statistics are found by the same names training writes them with."""

from __future__ import annotations

import pytest

pytest.importorskip("stable_baselines3")

from agents.sb3.backend import _vecnormalize_for  # noqa: E402
from agents.sb3.callbacks import checkpoint_paths  # noqa: E402


def test_checkpoint_statistics_then_the_runs_own(tmp_path):
    ckpt = tmp_path / "checkpoints"
    ckpt.mkdir()
    paths = checkpoint_paths(ckpt, 1200)
    paths["model"].write_bytes(b"zip")
    assert _vecnormalize_for(paths["model"], tmp_path) is None  # none saved at all
    (tmp_path / "vecnormalize.pkl").write_bytes(b"final")
    assert _vecnormalize_for(paths["model"], tmp_path) == tmp_path / "vecnormalize.pkl"
    paths["vecnormalize"].write_bytes(b"at 1200 steps")
    assert _vecnormalize_for(paths["model"], tmp_path) == paths["vecnormalize"]  # the checkpoint's own
    assert _vecnormalize_for(tmp_path / "model.zip", tmp_path) == tmp_path / "vecnormalize.pkl"
