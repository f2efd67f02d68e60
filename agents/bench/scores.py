"""The tasks' scores: one number in [0, 1] per episode, defined before any training.

Each score is a recorder for ``baselines.rollout.rollout`` (``start`` / ``step`` / ``finish``)
that reads the core's arrays after every step, batched over worlds and robots (no loop over
either in ``step``). ``finish(core, world)`` returns ``{"score": s, "base_score": b,
"contact_share": c, ...}``; the safety metrics (contact onsets, contact times, minimum
separation) come from the env's own episode metrics in the same row.

| score                    | base score b (one episode)                                           |
|--------------------------|----------------------------------------------------------------------|
| ``WindowInside(a, b)``   | time-mean over a < t <= b of the fraction of robots inside           |
| ``ReachAndStay(hold)``   | fraction of robots inside at every step of the last ``hold`` seconds |
| ``ThroughClean(y_exit)`` | fraction of robots that crossed y = y_exit (the channel's far end)   |
|                          | and never touched another robot, a wall or an obstacle               |
| ``PhaseEndsInside(ts)``  | mean over phases of the fraction inside at the last step before each |
|                          | phase end ts[i] (a shape switch or the horizon)                      |

**Contact counts, as time.** Every score but ``ThroughClean`` (which already drops every robot that
touched anything) is ``s = max(b - c, 0)`` with the *contact share* ``c`` = the mean over robots
of the seconds spent touching another robot (centre distance < the collision distance) or an
obstacle/wall, divided by the horizon: a robot in contact for the whole episode costs as much
as it could ever earn, so driving through an obstacle or shoving through neighbours is paid
for by the second, not once per onset.

**Convergence is held, not lost.** The env ends an episode once every robot has been inside and
slow for ``settle_time`` (``swarm_env.core``); evaluation keeps that termination (it is the
env users train in) and a score treats an episode that ended early as if its final state held
to the horizon: the rest of a window counts with the fraction inside (and the contacts) of the
last step. A go-and-stop policy that brings every robot in and holds it scores what it holds
(before this rule ``WindowInside`` returned 0.0 when no step fell inside its window). An
episode can only end before the horizon by convergence (truncation is at the horizon).
"""

from __future__ import annotations

import numpy as np

__all__ = ["WindowInside", "ReachAndStay", "ThroughClean", "PhaseEndsInside", "touching"]

_EPS = 1e-9  # times are sums of dt: compare with a tolerance


def touching(core) -> np.ndarray:
    """(E, N) bool: robot in contact with another robot or with an obstacle/wall now."""
    return (np.asarray(core.collision_counts) > 0) | np.asarray(core.obstacle_contact, dtype=bool)


class _HeldScore:
    """Shared bookkeeping: per-world end time, the last step's state and the contact seconds."""

    horizon: float

    def _start_common(self, core) -> None:
        E, N = core.num_worlds, core.num_robots
        self._t_end = np.zeros(E)
        self._contact_s = np.zeros((E, N))
        self._touch_now = np.zeros((E, N), dtype=bool)
        self._inside_now = np.zeros((E, N), dtype=bool)

    def _step_common(self, core, active: np.ndarray) -> np.ndarray:
        """Advance the contact clock of the active worlds; returns each world's step length."""
        t = np.asarray(core.world.time, dtype=np.float64)
        dt = np.where(active, t - self._t_end, 0.0)
        touch = touching(core)
        self._contact_s += dt[:, None] * touch
        a = active[:, None]
        self._touch_now = np.where(a, touch, self._touch_now)
        self._inside_now = np.where(a, core.world.inside, self._inside_now)
        self._t_end = np.where(active, t, self._t_end)
        return dt

    def _rest(self, world: int) -> float:
        """Seconds from the world's episode end to the horizon (> 0 only after convergence)."""
        return max(self.horizon - float(self._t_end[world]), 0.0)

    def _finish_common(self, world: int, base: float) -> dict:
        seconds = self._contact_s[world] + self._rest(world) * self._touch_now[world]
        share = float(seconds.mean() / self.horizon)
        return {"score": max(base - share, 0.0), "base_score": float(base), "contact_share": share}


class WindowInside(_HeldScore):
    """Time-mean fraction inside over ``start < t <= end`` (seconds), minus the contact share."""

    def __init__(self, start: float, end: float) -> None:
        if not end > start >= 0.0:
            raise ValueError(f"need 0 <= start < end, got start={start!r}, end={end!r}")
        self.start_time, self.end_time = float(start), float(end)
        self.horizon = self.end_time

    def start(self, core) -> None:
        self._start_common(core)
        self._sum = np.zeros(core.num_worlds)

    def step(self, core, active: np.ndarray) -> None:
        t = np.asarray(core.world.time, dtype=np.float64)
        t0 = self._t_end.copy()
        self._step_common(core, active)
        # the part of (t0, t] inside the window, for the active worlds
        overlap = np.clip(np.minimum(t, self.end_time) - np.maximum(t0, self.start_time), 0.0, None)
        self._sum += np.where(active, overlap * core.world.inside.mean(axis=-1), 0.0)

    def finish(self, core, world: int) -> dict:
        t_end = float(self._t_end[world])
        rest = max(self.end_time - max(t_end, self.start_time), 0.0)  # held after convergence
        total = self._sum[world] + rest * self._inside_now[world].mean()
        return self._finish_common(world, float(total / (self.end_time - self.start_time)))


class ReachAndStay(_HeldScore):
    """Fraction of robots inside at every step of the episode's last ``hold`` seconds.

    The window is the last ``hold`` seconds before the horizon ``end``; a robot stranded behind
    an obstacle, or one that reaches the shape and is pushed out again, does not count. An
    episode that converged before the window counts its final state as held."""

    def __init__(self, hold: float, end: float) -> None:
        if not 0.0 < hold <= end:
            raise ValueError(f"need 0 < hold <= end, got hold={hold!r}, end={end!r}")
        self.hold, self.end_time = float(hold), float(end)
        self.horizon = self.end_time

    def start(self, core) -> None:
        self._start_common(core)
        self._stayed = np.ones((core.num_worlds, core.num_robots), dtype=bool)
        self._seen = np.zeros(core.num_worlds, dtype=bool)

    def step(self, core, active: np.ndarray) -> None:
        self._step_common(core, active)
        t = np.asarray(core.world.time, dtype=np.float64)
        take = active & (t > self.end_time - self.hold + _EPS)
        self._stayed &= ~take[:, None] | core.world.inside
        self._seen |= take

    def finish(self, core, world: int) -> dict:
        if not self._seen[world]:  # converged before the window: its final state is held
            return self._finish_common(world, float(self._inside_now[world].mean()))
        return self._finish_common(world, float(self._stayed[world].mean()))


class ThroughClean:
    """Fraction of robots that got past ``y_exit`` and never touched a robot, wall or obstacle."""

    def __init__(self, y_exit: float) -> None:
        self.y_exit = float(y_exit)

    def start(self, core) -> None:
        self._through = core.world.positions[..., 1] > self.y_exit
        self._hit = touching(core)

    def step(self, core, active: np.ndarray) -> None:
        a = active[:, None]
        self._through |= a & (core.world.positions[..., 1] > self.y_exit)
        self._hit |= a & touching(core)

    def finish(self, core, world: int) -> dict:
        through, hit = self._through[world], self._hit[world]
        return {
            "score": float((through & ~hit).mean()),
            "through_fraction": float(through.mean()),
            "touched_fraction": float(hit.mean()),
        }


class PhaseEndsInside(_HeldScore):
    """Mean over phases of the fraction inside at each phase's last step, minus the contact share.

    ``ends`` are the phase end times (each shape switch, then the horizon); the fraction
    inside is taken at the last step before each switch (t < end) and at the last step of
    the episode (t <= horizon; after convergence the final state is held to it)."""

    def __init__(self, ends: tuple[float, ...]) -> None:
        ends = tuple(float(t) for t in ends)
        if not ends or any(b <= a for a, b in zip(ends, ends[1:], strict=False)) or ends[0] <= 0:
            raise ValueError(f"phase ends must be positive and increasing, got {ends!r}")
        self.ends = np.array(ends)
        self.horizon = ends[-1]

    def start(self, core) -> None:
        self._start_common(core)
        self._at_end = np.zeros((core.num_worlds, len(self.ends)))

    def step(self, core, active: np.ndarray) -> None:
        self._step_common(core, active)
        t = np.asarray(core.world.time, dtype=np.float64)[:, None]
        # the last step before a switch (t < end: at t = end the next shape is in force), or
        # the last step of the episode (t <= the horizon), overwrites the earlier ones
        before = t < self.ends[None, :] - _EPS
        before[:, -1] = t[:, 0] <= self.ends[-1] + _EPS
        take = active[:, None] & before
        frac = core.world.inside.mean(axis=-1)[:, None]
        self._at_end = np.where(take, frac, self._at_end)

    def finish(self, core, world: int) -> dict:
        phases = self._at_end[world]
        out = self._finish_common(world, float(phases.mean()))
        out.update({f"phase_{i}_inside": float(p) for i, p in enumerate(phases)})
        return out
