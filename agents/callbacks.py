"""SB3 callbacks for swarm training: episode metrics, evaluation on fixed seeds, wall-clock limit.

| callback               | what it does                                                             |
|------------------------|--------------------------------------------------------------------------|
| ``EpisodeMetrics``     | logs the metrics of every finished training world (``swarm/...`` in     |
|                        | TensorBoard) and appends them to a JSON-lines file                       |
| ``SwarmEvalCallback``  | SB3's EvalCallback, re-seeding the eval env before every evaluation (the |
|                        | same worlds each time) and logging their metrics (``eval/...``)          |
| ``WallClockLimit``     | stops training after a number of seconds                                 |
| ``Checkpoints``        | SB3's CheckpointCallback, keeping only the newest replay buffer          |

Only the world's first slot (``slot % N == 0``) is read: the N slots of a world share its
metrics.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback

__all__ = [
    "EpisodeMetrics",
    "SwarmEvalCallback",
    "WallClockLimit",
    "Checkpoints",
    "summarise",
    "METRICS_LOGGED",
]

METRICS_LOGGED = ("inside_fraction_tail", "inside_fraction", "collisions", "min_separation", "converged")


def summarise(metrics: list[dict]) -> dict[str, float]:
    """Mean over worlds of the logged metrics (None values, e.g. no min_separation, skipped)."""
    out = {}
    for name in METRICS_LOGGED:
        values = [float(m[name]) for m in metrics if m.get(name) is not None]
        if values:
            out[name] = float(np.mean(values))
    return out


def _append_jsonl(path: Path | None, record: dict) -> None:
    if path is None:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as f:
        f.write(json.dumps(record) + "\n")


class EpisodeMetrics(BaseCallback):
    """Logs the episode metrics of the training worlds as they finish.

    Args:
        num_robots: N, slots per world.
        path: JSON-lines file; one line per finished world: {"timesteps", metrics...}.
    """

    def __init__(self, num_robots: int, path: str | Path | None = None, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.num_robots = int(num_robots)
        self.path = None if path is None else Path(path)

    def _on_step(self) -> bool:
        dones = self.locals["dones"]
        worlds = np.flatnonzero(dones[:: self.num_robots])
        infos = self.locals["infos"]
        for e in worlds:
            metrics = infos[int(e) * self.num_robots].get("metrics")
            if metrics is None:
                continue
            for name, value in summarise([metrics]).items():
                self.logger.record_mean(f"swarm/{name}", value)
            _append_jsonl(self.path, {"timesteps": int(self.num_timesteps), **metrics})
        return True


class SwarmEvalCallback(EvalCallback):
    """EvalCallback on fixed worlds: seeds the eval env with ``eval_seed`` before every
    evaluation, and logs the mean episode metrics of its worlds (``eval/<metric>``) and writes
    them to ``<log_path>/metrics.jsonl`` (one line per evaluation). With ``eval_at_start`` a
    fresh run (0 timesteps) is also evaluated before training, the learning curve's origin."""

    def __init__(
        self, eval_env, *, num_robots: int, eval_seed: int, eval_at_start: bool = True, **kwargs
    ) -> None:
        super().__init__(eval_env, **kwargs)
        self.num_robots = int(num_robots)
        self.eval_seed = int(eval_seed)
        self.eval_at_start = bool(eval_at_start)
        self._metrics_buffer: list[dict] = []
        self.metrics_path = (
            None if kwargs.get("log_path") is None else Path(kwargs["log_path"]) / "metrics.jsonl"
        )

    def _log_success_callback(self, locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
        super()._log_success_callback(locals_, globals_)
        if locals_["done"] and locals_["i"] % self.num_robots == 0:
            metrics = locals_["info"].get("metrics")
            if metrics is not None:
                self._metrics_buffer.append(metrics)

    def _on_training_start(self) -> None:
        super()._on_training_start()
        if self.eval_at_start and self.num_timesteps == 0 and self.eval_freq > 0:
            self._on_step()  # n_calls is 0 here, so this evaluates

    def _on_step(self) -> bool:
        evaluating = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
        if evaluating:
            self.eval_env.seed(self.eval_seed)
            self._metrics_buffer = []
        keep_going = super()._on_step()
        if evaluating and self._metrics_buffer:
            mean = summarise(self._metrics_buffer)
            for name, value in mean.items():
                self.logger.record(f"eval/{name}", value)
            self.logger.dump(self.num_timesteps)
            _append_jsonl(
                self.metrics_path,
                {"timesteps": int(self.num_timesteps), "mean": mean, "worlds": self._metrics_buffer},
            )
        return keep_going


class WallClockLimit(BaseCallback):
    """Stops training once ``seconds`` have passed since training started."""

    def __init__(self, seconds: float, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.seconds = float(seconds)
        self._start = 0.0

    def _on_training_start(self) -> None:
        self._start = time.monotonic()

    def _on_step(self) -> bool:
        if time.monotonic() - self._start < self.seconds:
            return True
        if self.verbose:
            print(f"wall-clock limit of {self.seconds:.0f} s reached at {self.num_timesteps} timesteps")
        return False


class Checkpoints(CheckpointCallback):
    """CheckpointCallback that deletes older replay buffers (they are large; only the newest
    is needed to resume an off-policy run)."""

    def _on_step(self) -> bool:
        result = super()._on_step()
        if self.save_replay_buffer and self.n_calls % self.save_freq == 0:
            newest = Path(self._checkpoint_path("replay_buffer_", extension="pkl"))
            for old in Path(self.save_path).glob(f"{self.name_prefix}_replay_buffer_*_steps.pkl"):
                if old != newest:
                    old.unlink()
        return result
