"""SB3 callbacks for swarm training: episode metrics, evaluation on fixed seeds, wall-clock limit.

| callback               | what it does                                                             |
|------------------------|--------------------------------------------------------------------------|
| ``EpisodeMetrics``     | logs the metrics of every finished training world (``swarm/...`` in     |
|                        | TensorBoard) and appends them to a JSON-lines file                       |
| ``SwarmEvalCallback``  | SB3's EvalCallback, re-seeding the eval env before every evaluation (the |
|                        | same worlds each time) and logging their metrics (``eval/...``)          |
| ``WallClockLimit``     | stops training after a number of seconds                                 |
| ``Checkpoints``        | SB3's CheckpointCallback, writing every file atomically, the model zip   |
|                        | last, and keeping only the two newest replay buffers                     |

``save_checkpoint`` writes one checkpoint set (VecNormalize statistics, replay buffer, then the
model zip, each to a temporary name renamed into place with ``agents.runs.files.atomic_save``), so
a kill at any moment leaves every older set complete and the newest either complete or absent.

Only the world's first slot (``slot % N == 0``) is read: the N slots of a world share its
metrics.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback

from agents.runs.files import append_jsonl, atomic_save
from baselines.stats import summarize_rows

__all__ = [
    "EpisodeMetrics",
    "SwarmEvalCallback",
    "WallClockLimit",
    "Checkpoints",
    "summarise",
    "save_checkpoint",
    "checkpoint_paths",
    "METRICS_LOGGED",
]

METRICS_LOGGED = ("inside_fraction_tail", "inside_fraction", "collisions", "min_separation", "converged")


def summarise(metrics: list[dict]) -> dict[str, float]:
    """Mean over worlds of the logged metrics (``baselines.stats``; None values, e.g. no
    min_separation, skipped; a metric with no value at all is left out)."""
    return {name: s.mean for name, s in summarize_rows(metrics, METRICS_LOGGED).items() if s.n}


def _append_jsonl(path: Path | None, record: dict) -> None:
    if path is not None:
        append_jsonl(path, record)


def checkpoint_paths(folder: str | Path, steps: int, prefix: str = "rl_model") -> dict[str, Path]:
    """The files of the checkpoint set at ``steps`` (SB3's CheckpointCallback names):
    ``model`` (<prefix>_<t>_steps.zip), ``vecnormalize`` (SB3's .pkl, for SB3's own tools),
    ``vecnormalize_json`` (the statistics --resume and evaluation read) and ``replay_buffer``
    (.npz: nothing of a run folder is unpickled)."""
    folder = Path(folder)
    return {
        "model": folder / f"{prefix}_{steps}_steps.zip",
        "vecnormalize": folder / f"{prefix}_vecnormalize_{steps}_steps.pkl",
        "vecnormalize_json": folder / f"{prefix}_vecnormalize_{steps}_steps.json",
        "replay_buffer": folder / f"{prefix}_replay_buffer_{steps}_steps.npz",
    }


#: the replay buffer's arrays written to (and read back from, ``agents.sb3.resume``) its npz
BUFFER_FIELDS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


def save_replay_buffer(model, path: Path) -> Path:
    """SAC's replay buffer as an npz (its arrays, ``pos`` and ``full``), atomically."""
    buf = model.replay_buffer
    arrays = {k: getattr(buf, k) for k in BUFFER_FIELDS if getattr(buf, k, None) is not None}
    arrays["pos"] = np.asarray(int(buf.pos))
    arrays["full"] = np.asarray(bool(buf.full))

    def write(tmp: Path) -> None:
        with tmp.open("wb") as f:
            np.savez(f, **arrays)

    return atomic_save(path, write)


def save_checkpoint(
    model,
    folder: str | Path,
    *,
    vecnormalize: bool,
    replay_buffer: bool,
    keep_replay_buffers: int = 2,
    prefix: str = "rl_model",
) -> Path:
    """Write the checkpoint set of ``model`` at its ``num_timesteps``, crash-safe.

    VecNormalize statistics and the replay buffer are written first and the model zip last,
    each atomically, so the zip's presence marks a set that was complete when written. Replay
    buffers older than the newest ``keep_replay_buffers`` are deleted (they are large); two
    are kept so that a resume can fall back one checkpoint with its buffer.

    Returns:
        The model zip's path.
    """
    paths = checkpoint_paths(folder, int(model.num_timesteps), prefix)
    if vecnormalize:
        vec = model.get_vec_normalize_env()
        if vec is None:
            raise ValueError("save_checkpoint(vecnormalize=True): the model's env has no VecNormalize")
        from agents.sb3.weights import save_vecnormalize_stats

        atomic_save(paths["vecnormalize"], lambda tmp: vec.save(str(tmp)))
        save_vecnormalize_stats(vec, paths["vecnormalize_json"])  # what --resume and evaluation read
    if replay_buffer:
        save_replay_buffer(model, paths["replay_buffer"])
    atomic_save(paths["model"], lambda tmp: model.save(tmp))
    if replay_buffer:
        found = []
        for old in Path(folder).glob(f"{prefix}_replay_buffer_*_steps.npz"):
            digits = old.name[len(f"{prefix}_replay_buffer_") : -len("_steps.npz")]
            if digits.isdigit():
                found.append((int(digits), old))
        for _, old in sorted(found, reverse=True)[max(int(keep_replay_buffers), 1) :]:
            old.unlink(missing_ok=True)
    return paths["model"]


#: The episode-so-far metrics ``EpisodeMetrics`` logs at every rollout end (those the env has).
RUNNING_METRICS = (
    "inside_fraction",
    "collisions",
    "contact_time",
    "obstacle_contacts",
    "obstacle_contact_time",
)


def _cores(venv) -> list:
    """The ``SwarmCore`` objects under SB3 wrappers (VecNormalize, VecMonitor) of a SwarmVecEnv;
    [] for any other env."""
    while not hasattr(venv, "cores") and hasattr(venv, "venv"):
        venv = venv.venv
    return list(getattr(venv, "cores", []))


class EpisodeMetrics(BaseCallback):
    """Logs the episode metrics of the training worlds as they finish.

    Args:
        num_robots: N, slots per world; or each world's first slot (``SwarmVecEnv.world_first_slot``,
            an array) when the worlds' swarm sizes differ (``num_robots_choices``).
        path: JSON-lines file; one line per finished world: {"timesteps", metrics...}.
    """

    def __init__(self, num_robots, path: str | Path | None = None, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.first_slots: np.ndarray | None = None
        if isinstance(num_robots, (int, np.integer)):
            self.num_robots = int(num_robots)
        else:
            self.first_slots = np.asarray(num_robots, dtype=np.int64)
        self.path = None if path is None else Path(path)

    def _on_rollout_end(self) -> None:
        """The training worlds' episodes so far, averaged over worlds, as ``swarm/now_<metric>``
        (inside fraction, collision onsets, contact time when the env measures it): a run
        shorter than one episode still shows the swarm in TensorBoard, not only ``time/fps``."""
        rows = [core.metrics.summary(e) for core in _cores(self.training_env) for e in range(core.num_worlds)]
        for name in RUNNING_METRICS:
            values = [float(r[name]) for r in rows if r.get(name) is not None]
            if values:
                self.logger.record(f"swarm/now_{name}", float(np.mean(values)))

    def _on_step(self) -> bool:
        dones = self.locals["dones"]
        first = np.arange(0, len(dones), self.num_robots) if self.first_slots is None else self.first_slots
        infos = self.locals["infos"]
        for e in np.flatnonzero(dones[first]):
            metrics = infos[int(first[e])].get("metrics")
            if metrics is None:
                continue
            for name, value in summarise([metrics]).items():
                self.logger.record_mean(f"swarm/{name}", value)
            _append_jsonl(self.path, {"timesteps": int(self.num_timesteps), **metrics})
        return True


class SwarmEvalCallback(EvalCallback):
    """EvalCallback on fixed worlds: seeds the eval env with ``eval_seed`` before every
    evaluation, and logs the mean episode metrics of its worlds (``eval/<metric>``) and writes
    them to ``<log_path>/metrics.jsonl`` (one line per evaluation). With ``eval_at_start``
    (default off: on a small run it costs more than the training) a fresh run (0 timesteps)
    is also evaluated before training, the learning curve's origin; that evaluation never
    writes ``best/`` (an untrained model is not a best model): ``best/best_model.zip`` exists
    only after an evaluation of a trained model.

    Crash-safe and resumable: ``evaluations.npz`` and ``best_model.zip`` are written to a
    temporary name and renamed into place; an ``evaluations.npz`` already in ``log_path`` (a
    resumed run) is continued, not overwritten, and its best mean reward is the bar a new best
    model must beat. With ``print_summary`` every evaluation prints one line (step, mean
    episode reward, inside fraction, collisions): the learning signal of a run."""

    def __init__(
        self,
        eval_env,
        *,
        num_robots: int,
        eval_seed: int,
        eval_at_start: bool = False,
        print_summary: bool = False,
        **kwargs,
    ) -> None:
        super().__init__(eval_env, **kwargs)
        self.num_robots = int(num_robots)
        self.eval_seed = int(eval_seed)
        self.eval_at_start = bool(eval_at_start)
        self.print_summary = bool(print_summary)
        self._metrics_buffer: list[dict] = []
        self.metrics_path = (
            None if kwargs.get("log_path") is None else Path(kwargs["log_path"]) / "metrics.jsonl"
        )
        # SB3 writes straight to these names; we let it write to temporary ones and rename
        self._npz_path = None if self.log_path is None else Path(self.log_path).with_suffix(".npz")
        if self._npz_path is not None:
            self.log_path = str(self._npz_path.with_name(f".{self._npz_path.stem}.tmp-{os.getpid()}.npz"))
        self._best_dir = None if self.best_model_save_path is None else Path(self.best_model_save_path)
        if self._best_dir is not None:
            self.best_model_save_path = str(self._best_dir / f".staging-{os.getpid()}")

    def _init_callback(self) -> None:
        super()._init_callback()
        if self._npz_path is not None and self._npz_path.exists():
            from agents.runs.arrays import NpzFileError, read_npz

            old = read_npz(self._npz_path)  # NpzFileError (one line, naming the file) if damaged
            missing = [k for k in ("timesteps", "results", "ep_lengths") if k not in old]
            if missing:
                raise NpzFileError(f"{self._npz_path} has no {missing} (not an evaluation log)")
            self.evaluations_timesteps = [int(t) for t in old["timesteps"]]
            self.evaluations_results = [list(map(float, r)) for r in old["results"]]
            self.evaluations_length = [list(map(int, r)) for r in old["ep_lengths"]]
            if "successes" in old:
                self.evaluations_successes = [list(map(bool, r)) for r in old["successes"]]
            if self.evaluations_results:
                self.best_mean_reward = max(float(np.mean(r)) for r in self.evaluations_results)

    def _publish(self) -> None:
        """Rename what SB3 just wrote to a temporary name onto the final names."""
        log = self.log_path  # SB3 writes the evaluations to log_path (None: it keeps no log)
        if self._npz_path is not None and log is not None and Path(log).exists():
            atomic_save(self._npz_path, lambda tmp: os.replace(log, tmp))
        if (
            self._best_dir is not None and self.best_model_save_path is not None
        ):  # None: the step-0 evaluation
            staged = Path(self.best_model_save_path) / "best_model.zip"
            if staged.exists():
                atomic_save(self._best_dir / "best_model.zip", lambda tmp: os.replace(staged, tmp))

    def _log_success_callback(self, locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
        super()._log_success_callback(locals_, globals_)
        if locals_["done"] and locals_["i"] % self.num_robots == 0:
            metrics = locals_["info"].get("metrics")
            if metrics is not None:
                self._metrics_buffer.append(metrics)

    def _on_training_start(self) -> None:
        super()._on_training_start()
        if self.eval_at_start and self.num_timesteps == 0 and self.eval_freq > 0:
            best_path, best_bar = self.best_model_save_path, self.best_mean_reward
            self.best_model_save_path = None  # the untrained model is not saved as best/
            try:
                self._on_step()  # n_calls is 0 here, so this evaluates
            finally:
                self.best_model_save_path, self.best_mean_reward = best_path, best_bar
        elif self.eval_freq > 0 and self._due_at_resume():
            self._on_step()  # a resumed run: the evaluation due at its checkpoint's step (n_calls is 0)

    def _due_at_resume(self) -> bool:
        """A resumed run starts at a step where an evaluation was due and none is logged (the run
        was killed between the checkpoint and that evaluation)."""
        t = int(self.num_timesteps)
        per_call = int(getattr(self.training_env, "num_envs", 1) or 1)
        return t > 0 and t % (self.eval_freq * per_call) == 0 and t not in set(self.evaluations_timesteps)

    def _on_step(self) -> bool:
        evaluating = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
        if evaluating:
            self.eval_env.seed(self.eval_seed)
            self._metrics_buffer = []
        keep_going = super()._on_step()
        if evaluating:
            self._publish()
        if evaluating and self._metrics_buffer:
            mean = summarise(self._metrics_buffer)
            for name, value in mean.items():
                self.logger.record(f"eval/{name}", value)
            self.logger.dump(self.num_timesteps)
            _append_jsonl(
                self.metrics_path,
                {"timesteps": int(self.num_timesteps), "mean": mean, "worlds": self._metrics_buffer},
            )
            if self.print_summary:
                print(self.summary_line(mean), flush=True)
        return keep_going

    def summary_line(self, mean: dict[str, float]) -> str:
        """One line for the latest evaluation: step, reward, inside fraction, collisions."""
        parts = [f"eval @ {self.num_timesteps:,} steps: reward {self.last_mean_reward:.3g}"]
        for name in ("inside_fraction_tail", "collisions"):
            value = mean.get(name)
            if value is not None and math.isfinite(value):
                parts.append(f"{name} {value:.3g}")
        return " | ".join(parts)

    def _on_training_end(self) -> None:
        super()._on_training_end()
        if self.best_model_save_path is not None:
            staging = Path(self.best_model_save_path)
            for folder in (staging, self._best_dir):  # no empty best/ without a best model
                if folder is not None and folder.is_dir() and not any(folder.iterdir()):
                    folder.rmdir()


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
    """CheckpointCallback writing each set with ``save_checkpoint``: atomically, the model zip
    last, keeping the two newest replay buffers (they are large; a resume needs the newest,
    or the one before if the newest set is damaged)."""

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq == 0:
            save_checkpoint(
                self.model,
                self.save_path,
                vecnormalize=self.save_vecnormalize and self.model.get_vec_normalize_env() is not None,
                replay_buffer=self.save_replay_buffer
                and getattr(self.model, "replay_buffer", None) is not None,
                prefix=self.name_prefix,
            )
        return True


def on_terminal(stream=None) -> bool:
    """Whether ``stream`` (default ``sys.stderr``) is a terminal: progress bars only there."""
    import sys

    stream = sys.stderr if stream is None else stream
    return bool(getattr(stream, "isatty", lambda: False)())


class ProgressLines(BaseCallback):
    """The progress bar's replacement outside a terminal (a log file, CI): one line every
    ``every`` of the budget (default a tenth), instead of tqdm's carriage returns.

    Args:
        total: the robot-steps this ``learn`` call trains.
        every: the fraction of ``total`` between two lines, in (0, 1].
    """

    def __init__(self, total: int, every: float = 0.1, verbose: int = 0) -> None:
        super().__init__(verbose)
        if not 0 < every <= 1:
            raise ValueError(f"every must be in (0, 1], got {every!r}")
        self.total, self.every = max(int(total), 1), float(every)
        self._start_steps, self._start, self._next = 0, 0.0, 0.0

    def _on_training_start(self) -> None:
        self._start_steps, self._start = int(self.num_timesteps), time.monotonic()
        self._next = self.every

    def _on_step(self) -> bool:
        done = (int(self.num_timesteps) - self._start_steps) / self.total
        if done + 1e-12 >= self._next:
            now, goal = int(self.num_timesteps), self._start_steps + self.total
            rate = (now - self._start_steps) / max(time.monotonic() - self._start, 1e-9)
            print(  # one count: the run's robot-steps (a resumed run's include its first part)
                f"train: {now:,} of {goal:,} robot-steps ({min(now / goal, 1.0):.0%}), {rate:,.0f} robot-steps/s",
                flush=True,
            )
            while self._next <= done + 1e-12:
                self._next += self.every
        return True
