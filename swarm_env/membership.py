"""Who is in each world: robots that fail or join, and worlds of several swarm sizes (issue 34).

Every world keeps a fixed maximum of N slots (the scenario's ``num_robots``); two (E, N) masks
say what each slot holds now:

| mask      | True for                                                                         |
|-----------|----------------------------------------------------------------------------------|
| alive     | robots that act: an agent, actuated, observed, rewarded, counted by the metrics |
| present   | bodies in the world: the alive robots, and failed ones with failure_mode "stop" |

A slot that is neither is absent: a robot that has not joined yet, one removed by its failure
(``failure_mode="remove"``), or the padding of a world smaller than N (``num_robots_choices``).
Absent robots exert and feel no force and take part in no contact or pair; a stopped robot
(present, not alive) is a static body: zero velocity, not actuated, but the other robots'
member repulsion (eqs. 10, 38), their contacts and their neighbour observations still see it.

The scenario options (``swarm_env.scenarios.Scenario`` fields, so overrides of every front end):

| option             | meaning                                                                   |
|--------------------|---------------------------------------------------------------------------|
| failure_times      | times (s, > 0): at each, one alive robot fails (the world's own random    |
|                    | order of its robots, drawn at reset, picks which)                         |
| failure_rate       | lambda (1/s) >= 0: each robot fails after an exponential time of mean     |
|                    | 1 / lambda from its start (or join)                                       |
| failure_mode       | "stop" (a static obstacle body) or "remove" (it leaves the world)         |
| join_times         | times (s, > 0): the last len(join_times) slots of the world start absent  |
|                    | and join, in slot order, at these times, where the layout drew them       |
| num_robots_choices | swarm sizes: each world draws its size at every reset; N becomes the     |
|                    | largest, and the slots above a world's size are absent (padding)          |

Everything is drawn at reset from the world's own Generator, after its target and its layout
(so a scenario without these options draws exactly what it drew before), and is held as two
(E, N) arrays of times, ``join_at`` (0: from the start, inf: never) and ``fail_at`` (inf: never);
a step only compares them with the world's time. A failure at time t takes effect at the
first step that reaches t.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from swarm_env.validation import check_number

__all__ = [
    "FAILURE_MODES",
    "check_times",
    "check_failure_mode",
    "check_size_choices",
    "Schedule",
    "draw_schedule",
    "masks_at",
]

FAILURE_MODES = ("stop", "remove")

_EPS = 1e-9  # an event at t happens at the step whose time reaches t (float steps of dt)


def check_times(name: str, value: object) -> tuple[float, ...]:
    """``value`` as a sorted tuple of finite times > 0 (s); a bad value raises naming it."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence | np.ndarray):
        raise TypeError(f"{name} must be a list of times in seconds, got {value!r}"[:300])
    out = []
    for t in value:
        x = check_number(name, t)
        if x <= 0:
            raise ValueError(f"{name} must hold times > 0 s, got {t!r} in {list(value)!r}"[:300])
        out.append(x)
    return tuple(sorted(out))


def check_failure_mode(value: object) -> str:
    if value not in FAILURE_MODES:
        raise ValueError(f"unknown failure_mode {value!r}; choose one of {list(FAILURE_MODES)}")
    return str(value)


def check_size_choices(value: object) -> tuple[int, ...] | None:
    """``num_robots_choices`` as a tuple of positive ints, or None (the scenario's num_robots
    becomes the largest: the slots of every world)."""
    if value is None:
        return None
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence | np.ndarray) or len(value) == 0:
        raise ValueError(f"num_robots_choices must be a non-empty list of swarm sizes, got {value!r}"[:300])
    out = []
    for n in value:
        if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(
                f"num_robots_choices must hold positive integers, got {n!r} in {list(value)!r}"[:300]
            )
        out.append(int(n))
    return tuple(out)


class Schedule:
    """The membership options of a scenario, and the per-world draws they need.

    Args:
        num_robots: N, the slots of a world.
        failure_times, failure_rate, failure_mode, join_times, num_robots_choices: the
            scenario's options (validated there, see the module table).
    """

    def __init__(
        self,
        num_robots: int,
        failure_times: tuple[float, ...] = (),
        failure_rate: float = 0.0,
        failure_mode: str = "stop",
        join_times: tuple[float, ...] = (),
        num_robots_choices: tuple[int, ...] | None = None,
    ) -> None:
        self.num_robots = int(num_robots)
        self.failure_times = tuple(failure_times)
        self.failure_rate = float(failure_rate)
        self.failure_mode = failure_mode
        self.join_times = tuple(join_times)
        self.sizes = num_robots_choices
        smallest = min(self.sizes) if self.sizes else self.num_robots
        if len(self.join_times) >= smallest:
            raise ValueError(
                f"join_times lists {len(self.join_times)} robots that join, but a world has only {smallest} "
                "slots: at least one robot must be there from the start (num_robots is the maximum, joiners "
                "included)"
            )

    @property
    def active(self) -> bool:
        """True when any option is set (else every slot is alive for the whole episode)."""
        return bool(self.failure_times or self.failure_rate > 0 or self.join_times or self.sizes)

    def draw(self, rng: np.random.Generator) -> tuple[int, np.ndarray, np.ndarray]:
        """One world's episode: (its size n, join_at (N,), fail_at (N,)), drawn from ``rng``.

        The size first (``num_robots_choices``; the layout then draws n robots), then, by
        ``draw_schedule``, the failure order and the failure times."""
        n = self.num_robots if not self.sizes else int(self.sizes[int(rng.integers(len(self.sizes)))])
        return n, *draw_schedule(self, n, rng)


def draw_schedule(s: Schedule, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(join_at, fail_at), (N,) each, for a world of ``n`` robots of ``s.num_robots`` slots.

    Joiners are the last len(join_times) of the n slots; slots >= n never join (inf). With a
    rate, every robot's lifetime is exponential from its join; then each listed failure time
    takes the alive robot (joined, not failed yet) first in a random order of the slots."""
    N = s.num_robots
    join_at = np.full(N, np.inf)
    join_at[:n] = 0.0
    k = len(s.join_times)
    if k:
        join_at[n - k : n] = s.join_times
    fail_at = np.full(N, np.inf)
    if s.failure_rate > 0:
        fail_at[:n] = join_at[:n] + rng.exponential(1.0 / s.failure_rate, size=n)
    if s.failure_times:
        order = rng.permutation(n)  # which robot a listed failure takes: the first alive in it
        for t in s.failure_times:  # a loop over the few listed events, once per reset
            alive = (join_at[order] <= t + _EPS) & (fail_at[order] > t + _EPS)
            if alive.any():
                fail_at[order[int(np.argmax(alive))]] = t
    return join_at, fail_at


def masks_at(
    time: np.ndarray, join_at: np.ndarray, fail_at: np.ndarray, mode: str
) -> tuple[np.ndarray, np.ndarray]:
    """(alive, present), (E, N) bool each, at the worlds' times (E,)."""
    t = time[:, None] + _EPS
    joined = join_at <= t
    alive = joined & (fail_at > t)
    present = alive if mode == "remove" else joined
    return alive, present
