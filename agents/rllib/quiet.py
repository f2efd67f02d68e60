"""Ray and RLlib's own known notices, silenced one by one; RLlib's results as a few TensorBoard tags.

``silence_known_warnings()`` (called by ``agents.rllib.train`` before it starts Ray and by
``agents.rllib.policy`` before it builds a module) drops exactly the log records listed in ``KNOWN_WARNINGS`` -- a logger
name and a piece of the message, nothing else of those loggers and no other logger:

| logger                                                   | notice                                          |
|----------------------------------------------------------|-------------------------------------------------|
| ray._private.authentication.authentication_token_setup   | "Token authentication is enabled for this Ray cluster" |
| ray.rllib.algorithms.algorithm_config                    | "You are running PPO on the new API stack!"     |
| ray._common.deprecation                                  | "RLModule(config=[RLModuleConfig object])" (RLlib builds it itself) |
| ray.tune.utils.util                                      | "Install gputil for GPU system monitoring."     |
| ray.tune.trainable.trainable                             | "Trainable.setup took ... seconds" (Tune's ``reuse_actors`` advice) |

Not silenced: the driver's C++ core worker line "Actor ... has constructor arguments in the
object store and max_restarts > 0" (no Python logger; only ``RAY_BACKEND_LOG_LEVEL`` would hide
it, with every other C++ error) -- RLlib restarts failed env runners by default. The token-auth
notice only says Ray turned on its default (token authentication for a new
local instance); the "Token authentication is *disabled*" warning is left alone.

``tensorboard_scalars(result)`` is what ``agents.rllib.train`` writes to TensorBoard: every
finite numeric leaf of RLlib's result dict (``train_scalars``) with

- each per-robot entry (a path segment ``robot_<i>``: ``agent_episode_returns_mean/robot_7``,
  ``num_agent_steps_sampled/robot_7``, ...) replaced by their mean over the robots, one tag
  ``.../mean_over_robots`` (the swarm's aggregate; 30 robots made ~30 tags per entry);
- the per-connector timer breakdowns (``.../timers/connectors/<piece>``) left out (each pipeline's
  total, ``connector_pipeline_timer``, stays), and ``pid`` and ``timestamp`` (not metrics).

``train_metrics.jsonl`` is unchanged.
"""

from __future__ import annotations

import logging
import math
import re

__all__ = [
    "KNOWN_WARNINGS", "silence_known_warnings", "train_scalars", "tensorboard_scalars",
    "ROBOT_MEAN",
]  # fmt: skip

#: (logger name, a piece of the message): the notices ``silence_known_warnings`` drops
KNOWN_WARNINGS: tuple[tuple[str, str], ...] = (
    (
        "ray._private.authentication.authentication_token_setup",
        "Token authentication is enabled for this Ray cluster",
    ),
    ("ray.rllib.algorithms.algorithm_config", "on the new API stack!"),
    ("ray._common.deprecation", "RLModule(config=[RLModuleConfig object])"),
    ("ray.tune.utils.util", "Install gputil for GPU system monitoring"),
    ("ray.tune.trainable.trainable", "Trainable.setup took"),
)
#: the tag segment that replaces ``robot_<i>`` in an aggregated TensorBoard tag
ROBOT_MEAN = "mean_over_robots"
_ROBOT = re.compile(r"^robot_\d+$")
_DROPPED = ("pid", "timestamp")


class _DropMessages(logging.Filter):
    """Drops the records of one logger whose message contains one of ``pieces``."""

    def __init__(self, pieces: tuple[str, ...]) -> None:
        super().__init__()
        self.pieces = pieces

    def filter(self, record: logging.LogRecord) -> bool:
        message = record.getMessage()
        return not any(piece in message for piece in self.pieces)


def silence_known_warnings() -> None:
    """Install the ``KNOWN_WARNINGS`` filters on their loggers (idempotent; Ray need not be imported)."""
    by_logger: dict[str, tuple[str, ...]] = {}
    for name, piece in KNOWN_WARNINGS:
        by_logger[name] = (*by_logger.get(name, ()), piece)
    for name, pieces in by_logger.items():
        log = logging.getLogger(name)
        if not any(isinstance(f, _DropMessages) for f in log.filters):
            log.addFilter(_DropMessages(pieces))


def train_scalars(result: dict, prefix: str = "") -> dict[str, float]:
    """Every finite numeric leaf of RLlib's (nested) result dict, keyed by its path (no ``config``)."""
    out = {}
    for key, value in result.items():
        name = f"{prefix}{key}"
        if key == "config":
            continue
        if isinstance(value, dict):
            out.update(train_scalars(value, name + "/"))
        elif isinstance(value, bool):
            continue
        elif isinstance(value, int | float) and math.isfinite(float(value)):
            out[name] = float(value)
    return out


def tensorboard_scalars(result: dict) -> dict[str, float]:
    """``train_scalars(result)`` with per-robot entries averaged over the robots and the
    connector timer breakdowns, ``pid`` and ``timestamp`` left out (see the module docstring)."""
    out: dict[str, float] = {}
    robots: dict[str, list[float]] = {}
    for name, value in train_scalars(result).items():
        parts = name.split("/")
        if name in _DROPPED or "/timers/connectors/" in f"/{name}":
            continue
        if any(_ROBOT.match(p) for p in parts):
            tag = "/".join(ROBOT_MEAN if _ROBOT.match(p) else p for p in parts)
            robots.setdefault(tag, []).append(value)
        else:
            out[name] = value
    out.update({tag: sum(values) / len(values) for tag, values in robots.items()})
    return out
