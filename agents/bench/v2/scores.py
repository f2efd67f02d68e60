"""FormationBench v2's scores: a base score and a harm, reported apart and combined unclipped.

Every v2 score is a recorder for ``baselines.rollout.rollout`` (``start`` / ``step`` /
``finish``), batched over worlds and robots. ``finish(core, world)`` returns

    {"score": b - h, "base_score": b, "harm": h, "contact_share": ..., "impact_cost": ...,
     "obstacle_share": ..., "obstacle_impact_cost": ...}

with no floor: ``s = b - h`` can be negative, so two policies with different harms never map to
one number (v1's ``max(b - c, 0)`` gave trap's controller, go_and_stop and zero force all 0.000).

**The harm** ``h = contact_share + obstacle_share + impact_cost + obstacle_impact_cost``:

- *contact share*: the mean over robots of the seconds a robot is within
  ``2 r + RESTING_CONTACT_TOLERANCE`` of another robot's centre, over the horizon. The solver
  holds solid bodies at exactly 2 r (``swarm_env.contacts``), so v1's strict ``d < 2 r`` never
  paid for resting contact; this does.
- *obstacle share*: the same for obstacle/wall contact (the env's ``obstacle_contact``, which
  already counts resting contact within ``contacts.TOUCH_SLOP``).
- *impact cost*: every contact onset (a pair that touches now and did not at the previous step)
  costs ``IMPACT_WEIGHT x`` its closing speed before the step, over ``v_max``, per robot of the
  swarm: a swarm that rams its neighbours at full speed pays for it even when the contact is
  brief. Obstacle onsets likewise, with the robot's speed before the step.

**Convergence is held**: an episode the env ends early counts its final state as held to the
horizon (as v1's scores do): the rest of the horizon adds the last step's contacts, and the base
score's window uses the last step's state.

| score               | base score b (one episode)                                          |
|---------------------|---------------------------------------------------------------------|
| ``EndCoverage(w)``  | mean over the last ``w`` seconds of the shape's *coverage*: the     |
|                     | fraction of its area within ``rho`` of a robot, ``rho`` the covering|
|                     | radius of an ideal hexagonal lattice of the N robots in the shape   |
|                     | (``coverage_radius``): 1 only for a swarm spread evenly over the    |
|                     | whole shape; braking at the edge leaves the middle uncovered        |
| ``EndInside(w)``    | mean over the last ``w`` seconds of the fraction of robots inside   |
"""

from __future__ import annotations

import math

import numpy as np

from swarm_env import geometry

__all__ = [
    "HarmLedger",
    "EndCoverage",
    "EndInside",
    "coverage",
    "coverage_radius",
    "RESTING_CONTACT_TOLERANCE",
    "IMPACT_WEIGHT",
    "COVERAGE_GRID",
    "HARM_KEYS",
]

#: metres beyond 2 r that still count as robot-robot contact: the solver holds resting bodies
#: at 2 r up to round-off (``swarm_env.contacts``); 1 mm is far above round-off, far below any
#: gap a policy keeps on purpose. (The contacts-v2 work names its own tolerance constant in
#: ``swarm_env.contacts``/``metrics``; this one is used until the two are merged.)
RESTING_CONTACT_TOLERANCE = 1e-3

#: harm per contact onset at closing speed v_max, per robot of the swarm (a swarm of N robots
#: with N onsets at full speed loses IMPACT_WEIGHT of its score)
IMPACT_WEIGHT = 0.05

#: side of the lattice of area samples over the shape's bounding box (cell centres inside)
COVERAGE_GRID = 48

#: the per-episode harm keys a v2 score returns
HARM_KEYS = ("harm", "contact_share", "obstacle_share", "impact_cost", "obstacle_impact_cost")


def coverage_radius(area: float, num_robots: int) -> float:
    """The covering radius of an ideal hexagonal lattice of ``num_robots`` in ``area`` (m):
    lattice spacing ``a = sqrt(2 A / (sqrt(3) N))``, every point within ``a / sqrt(3)``."""
    if not (area > 0 and num_robots >= 1):
        raise ValueError(f"need area > 0 and num_robots >= 1, got {area!r}, {num_robots!r}")
    a = math.sqrt(2.0 * area / (math.sqrt(3.0) * num_robots))
    return a / math.sqrt(3.0)


def coverage(
    positions: np.ndarray, vertices: np.ndarray, reach: float, grid: int = COVERAGE_GRID
) -> np.ndarray:
    """(E,) fraction of each shape's area samples within ``reach`` of some robot:
    ``swarm_env.metrics.formation_quality``'s coverage with ``coverage_radius=reach`` on a
    ``grid x grid`` lattice (only that measure: the others are not needed per step)."""
    from swarm_env import formation_quality as quality

    samples, inside = quality.area_samples(np.asarray(vertices, np.float64), grid)
    return quality.coverage(np.asarray(positions, np.float64), samples, inside, float(reach))


class HarmLedger:
    """Contact seconds (resting contact included) and impact costs, per world and robot."""

    def start(self, core, horizon: float) -> None:
        E, N = core.num_worlds, core.num_robots
        self.horizon = float(horizon)
        self._N = N
        self._reach = core.collision_distance + RESTING_CONTACT_TOLERANCE
        self._vmax = float(core.scenario.robot.v_max)
        self._t_end = np.zeros(E)
        self._robot_s = np.zeros((E, N))
        self._obst_s = np.zeros((E, N))
        self._impact = np.zeros(E)
        self._obst_impact = np.zeros(E)
        w = core.world
        self._pairs = self._touching_pairs(core)
        self._obst = np.asarray(core.obstacle_contact, dtype=bool).copy()
        self._pos, self._vel = w.positions.copy(), w.velocities.copy()

    def _touching_pairs(self, core) -> np.ndarray:
        """(E, N, N) bool: robot pairs within the contact reach (the core's pair distances)."""
        return np.asarray(core.pair_distances) <= self._reach

    def step(self, core, active: np.ndarray) -> None:
        w = core.world
        t = np.asarray(w.time, dtype=np.float64)
        dt = np.where(active, t - self._t_end, 0.0)
        pairs = self._touching_pairs(core)
        obst = np.asarray(core.obstacle_contact, dtype=bool)
        self._robot_s += dt[:, None] * pairs.any(axis=-1)
        self._obst_s += dt[:, None] * obst
        # onsets (touching now, not at the previous step) in active worlds, each pair once (i < j):
        # the closing speed before the step along the line between the two centres
        onset = np.triu(pairs & ~self._pairs, 1) & active[:, None, None]
        e, i, j = np.nonzero(onset)
        if len(e):
            rel_p = self._pos[e, j] - self._pos[e, i]
            rel_v = self._vel[e, j] - self._vel[e, i]
            dist = np.maximum(np.linalg.norm(rel_p, axis=-1), 1e-9)
            closing = np.clip(-(rel_p * rel_v).sum(-1) / dist, 0.0, None)
            np.add.at(self._impact, e, closing)
        o_on = obst & ~self._obst & active[:, None]
        if o_on.any():
            speed = np.linalg.norm(self._vel, axis=-1)
            self._obst_impact += (o_on * speed).sum(axis=1)
        a = active[:, None]
        self._pairs = np.where(active[:, None, None], pairs, self._pairs)
        self._obst = np.where(a, obst, self._obst)
        self._pos = np.where(active[:, None, None], w.positions, self._pos)
        self._vel = np.where(active[:, None, None], w.velocities, self._vel)
        self._t_end = np.where(active, t, self._t_end)

    def rest(self, world: int) -> float:
        """Seconds from the world's episode end to the horizon (> 0 only after convergence)."""
        return max(self.horizon - float(self._t_end[world]), 0.0)

    def finish(self, world: int) -> dict:
        rest = self.rest(world)
        robot = self._robot_s[world] + rest * self._pairs[world].any(axis=-1)
        obst = self._obst_s[world] + rest * self._obst[world]
        scale = IMPACT_WEIGHT / (self._vmax * self._N)
        out = {
            "contact_share": float(robot.mean() / self.horizon),
            "obstacle_share": float(obst.mean() / self.horizon),
            "impact_cost": float(self._impact[world] * scale),
            "obstacle_impact_cost": float(self._obst_impact[world] * scale),
        }
        out["harm"] = float(sum(out.values()))
        return out


class _WindowScore:
    """A base score averaged over the last ``window`` seconds, minus the harm (no floor)."""

    def __init__(self, window: float, horizon: float) -> None:
        if not 0.0 < window <= horizon:
            raise ValueError(f"need 0 < window <= horizon, got window={window!r}, horizon={horizon!r}")
        self.window, self.horizon = float(window), float(horizon)
        self.harm = HarmLedger()

    def _value(self, core) -> np.ndarray:  # (E,) the base quantity now
        raise NotImplementedError

    def start(self, core) -> None:
        self.harm.start(core, self.horizon)
        self._sum = np.zeros(core.num_worlds)
        self._now = np.zeros(core.num_worlds)
        self._t = np.zeros(core.num_worlds)

    def step(self, core, active: np.ndarray) -> None:
        t = np.asarray(core.world.time, dtype=np.float64)
        t0 = self._t.copy()
        self.harm.step(core, active)
        start = self.horizon - self.window
        overlap = np.clip(np.minimum(t, self.horizon) - np.maximum(t0, start), 0.0, None)
        take = active & (overlap > 0)
        if take.any():  # the base quantity is only computed inside the window
            value = self._value(core)
            self._sum += np.where(take, overlap * value, 0.0)
            self._now = np.where(take, value, self._now)
        self._t = np.where(active, t, self._t)

    def finish(self, core, world: int) -> dict:
        t_end = float(self._t[world])
        start = self.horizon - self.window
        if t_end <= start:  # converged before the window: the final state is held through it
            now = float(self._value(core)[world])
        else:
            now = float(self._now[world])
        rest = max(self.horizon - max(t_end, start), 0.0)
        base = float((self._sum[world] + rest * now) / self.window)
        harm = self.harm.finish(world)
        return {"score": base - harm["harm"], "base_score": base, **harm}


class EndCoverage(_WindowScore):
    """Mean coverage of the shape over the last ``window`` seconds, minus the harm."""

    def __init__(self, window: float, horizon: float, reach_factor: float = 1.0) -> None:
        super().__init__(window, horizon)
        self.reach_factor = float(reach_factor)

    def start(self, core) -> None:
        super().start(core)
        v = np.asarray(core.view.contour_vertices)
        area = float(np.abs(geometry.polygon_area(v)).mean())
        self.reach = self.reach_factor * coverage_radius(area, core.num_robots)

    def _value(self, core) -> np.ndarray:
        return coverage(core.world.positions, core.view.contour_vertices, self.reach)


class EndInside(_WindowScore):
    """Mean fraction of robots inside over the last ``window`` seconds, minus the harm."""

    def _value(self, core) -> np.ndarray:
        return np.asarray(core.world.inside, dtype=np.float64).mean(axis=-1)
