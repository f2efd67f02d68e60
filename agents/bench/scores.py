"""The tasks' scores: one number in [0, 1] per episode, defined before any training.

Each score is a recorder for ``baselines.rollout.rollout`` (``start`` / ``step`` / ``finish``)
that reads the core's arrays after every step, batched over worlds and robots (no loop over
either in ``step``). ``finish(core, world)`` returns ``{"score": s, ...}``; the safety metrics
(collision onsets, minimum separation, obstacle contacts) come from the env's own episode
metrics in the same row.

| score                    | definition                                                           |
|--------------------------|----------------------------------------------------------------------|
| ``WindowInside(a, b)``   | mean over the steps with a < t <= b of the fraction of robots inside |
| ``ReachAndStay(hold)``   | fraction of robots inside at every step of the last ``hold`` seconds |
| ``ThroughClean(y_exit)`` | fraction of robots that crossed y = y_exit (the channel's far end)   |
|                          | and never collided (another robot closer than the collision distance,|
|                          | or contact with a wall or obstacle) during the episode               |
| ``PhaseEndsInside(ts)``  | mean over phases of the fraction inside at the last step before each |
|                          | phase end ts[i] (a shape switch or the horizon)                      |
"""

from __future__ import annotations

import numpy as np

__all__ = ["WindowInside", "ReachAndStay", "ThroughClean", "PhaseEndsInside"]

_EPS = 1e-9  # times are sums of dt: compare with a tolerance


class WindowInside:
    """Mean fraction inside over the steps with ``start < t <= end`` (seconds)."""

    def __init__(self, start: float, end: float) -> None:
        if not end > start >= 0.0:
            raise ValueError(f"need 0 <= start < end, got start={start!r}, end={end!r}")
        self.start_time, self.end_time = float(start), float(end)

    def start(self, core) -> None:
        E = core.num_worlds
        self._sum = np.zeros(E)
        self._count = np.zeros(E, dtype=np.int64)

    def step(self, core, active: np.ndarray) -> None:
        t = core.world.time
        take = active & (t > self.start_time + _EPS) & (t <= self.end_time + _EPS)
        self._sum += np.where(take, core.world.inside.mean(axis=-1), 0.0)
        self._count += take

    def finish(self, core, world: int) -> dict:
        n = int(self._count[world])
        return {"score": float(self._sum[world] / n) if n else 0.0}


class ReachAndStay:
    """Fraction of robots inside at every step of the episode's last ``hold`` seconds.

    The window is the last ``hold`` seconds before the horizon ``end``; a robot stranded behind
    an obstacle, or one that reaches the shape and is pushed out again, does not count."""

    def __init__(self, hold: float, end: float) -> None:
        if not 0.0 < hold <= end:
            raise ValueError(f"need 0 < hold <= end, got hold={hold!r}, end={end!r}")
        self.hold, self.end_time = float(hold), float(end)

    def start(self, core) -> None:
        self._stayed = np.ones((core.num_worlds, core.num_robots), dtype=bool)
        self._seen = np.zeros(core.num_worlds, dtype=bool)

    def step(self, core, active: np.ndarray) -> None:
        t = core.world.time
        take = active & (t > self.end_time - self.hold + _EPS)
        self._stayed &= ~take[:, None] | core.world.inside
        self._seen |= take

    def finish(self, core, world: int) -> dict:
        if not self._seen[world]:  # ended (converged) before the window: inside now counts
            return {"score": float(core.world.inside[world].mean())}
        return {"score": float(self._stayed[world].mean())}


class ThroughClean:
    """Fraction of robots that got past ``y_exit`` with no collision and no contact."""

    def __init__(self, y_exit: float) -> None:
        self.y_exit = float(y_exit)

    def start(self, core) -> None:
        self._through = core.world.positions[..., 1] > self.y_exit
        self._hit = (core.collision_counts > 0) | core.obstacle_contact

    def step(self, core, active: np.ndarray) -> None:
        a = active[:, None]
        self._through |= a & (core.world.positions[..., 1] > self.y_exit)
        self._hit |= a & ((core.collision_counts > 0) | core.obstacle_contact)

    def finish(self, core, world: int) -> dict:
        through, hit = self._through[world], self._hit[world]
        return {
            "score": float((through & ~hit).mean()),
            "through_fraction": float(through.mean()),
            "collided_fraction": float(hit.mean()),
        }


class PhaseEndsInside:
    """Mean over phases of the fraction inside at each phase's last step.

    ``ends`` are the phase end times (each shape switch, then the horizon); the fraction
    inside is taken at the last step before each switch (t < end) and at the last step of
    the episode (t <= horizon)."""

    def __init__(self, ends: tuple[float, ...]) -> None:
        ends = tuple(float(t) for t in ends)
        if not ends or any(b <= a for a, b in zip(ends, ends[1:], strict=False)) or ends[0] <= 0:
            raise ValueError(f"phase ends must be positive and increasing, got {ends!r}")
        self.ends = np.array(ends)

    def start(self, core) -> None:
        self._at_end = np.zeros((core.num_worlds, len(self.ends)))

    def step(self, core, active: np.ndarray) -> None:
        t = core.world.time[:, None]
        # the last step before a switch (t < end: at t = end the next shape is in force), or
        # the last step of the episode (t <= the horizon), overwrites the earlier ones
        before = t < self.ends[None, :] - _EPS
        before[:, -1] = t[:, 0] <= self.ends[-1] + _EPS
        take = active[:, None] & before
        frac = core.world.inside.mean(axis=-1)[:, None]
        self._at_end = np.where(take, frac, self._at_end)

    def finish(self, core, world: int) -> dict:
        phases = self._at_end[world]
        out = {"score": float(phases.mean())}
        out.update({f"phase_{i}_inside": float(p) for i, p in enumerate(phases)})
        return out
