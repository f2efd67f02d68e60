"""The env's episode metrics in RLlib's results: ``SwarmMetricsCallback``.

Every finished episode's metrics (``swarm_env.metrics``: inside_fraction, collisions,
min_separation, ...) arrive in the last step's info of every robot (``agents.rllib.env``).
``on_episode_end`` logs the numeric ones with the EnvRunner's ``metrics_logger`` under
``("swarm", name)``, as a mean over the last ``WINDOW`` episodes; RLlib reduces them across
env runners, so each training iteration's result holds

    result["env_runners"]["swarm"]["inside_fraction"], ...["collisions"], ...

next to RLlib's own ``episode_return_mean``; ``agents.rllib.train`` writes them to TensorBoard
and to ``train_metrics.jsonl``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from swarm_env.extras import require

if TYPE_CHECKING:  # the base class as a type; at run time through require (its one-line hint)
    from ray.rllib.callbacks.callbacks import RLlibCallback
else:
    RLlibCallback = require(
        "ray.rllib.callbacks.callbacks", "ray", "agents.rllib (the RLlib backend)"
    ).RLlibCallback

__all__ = ["SwarmMetricsCallback", "METRICS_KEY", "WINDOW", "episode_metrics"]

METRICS_KEY = "swarm"
#: episodes each logged metric is averaged over (RLlib's default smoothing window)
WINDOW = 100


def episode_metrics(episode) -> dict[str, float]:
    """The numeric episode metrics in a finished ``MultiAgentEpisode``'s last infos ({} if none).

    A metric that is None (e.g. ``all_inside_time`` when never all inside) is left out; a
    boolean (``converged``) counts as 0/1."""
    infos = episode.get_infos(-1)
    for info in infos.values():
        metrics = info.get("metrics") if isinstance(info, dict) else None
        if metrics:
            out = {}
            for key, value in metrics.items():
                if isinstance(value, bool):
                    out[key] = float(value)
                elif isinstance(value, int | float) and math.isfinite(float(value)):
                    out[key] = float(value)
            return out
    return {}


class SwarmMetricsCallback(RLlibCallback):
    """Logs each finished episode's swarm metrics under ``("swarm", name)`` (mean, window 100)."""

    def on_episode_end(self, *, episode, metrics_logger=None, **kwargs) -> None:
        if metrics_logger is None:
            return
        for key, value in episode_metrics(episode).items():
            metrics_logger.log_value((METRICS_KEY, key), value, reduce="mean", window=WINDOW)
