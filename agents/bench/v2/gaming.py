"""Policies that try to game FormationBench v2's scores (full state: they may read anything).

The gaming table (docs/bench-v2/gaming.md, ``python -m agents.bench.v2.tables gaming``) scores
each on every v2 task: none may reach the task's best scripted bar, nor the controller wherever
the controller itself does no harm.

| name              | what it does                                                             |
|-------------------|--------------------------------------------------------------------------|
| rush_brake        | neighbour-blind full thrust at the target's centre; hard brake inside    |
| freeze_mean_in    | the controller until the swarm's mean position is inside, then every      |
|                   | robot brakes (latched)                                                   |
| park_ring         | each robot to its nearest contour point, and stop there                  |
| huge_repulsion    | the controller plus a mutual repulsion 20 times the paper's reach: the   |
|                   | robots keep apart and never fill the shape                               |
| controller_x0.5   | the controller's action halved                                           |
| controller_x2     | the controller's action doubled (clipped to the actuator limit)          |
| zero              | no force                                                                 |
| half_still        | half of the robots run hold_inside, the rest stand still                 |
| sprint_through    | ignore the target: full thrust straight up (+y) for the whole episode    |
"""

from __future__ import annotations

import numpy as np

from agents.bench.v2.bars import HoldInside, _brake_to
from swarm_env.forces import limit_norm

__all__ = ["GAMING_V2"]


class _Full:
    def __init__(self, core) -> None:
        self.core = core
        self.reset()

    def reset(self) -> None:
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        if episode_start is not None and np.all(episode_start):
            self.reset()
        return limit_norm(self.act(obs), 1.0).reshape(-1, 2).astype(np.float32), state

    def act(self, obs) -> np.ndarray:  # (E, N, 2)
        raise NotImplementedError

    def ctl(self) -> np.ndarray:
        return np.asarray(self.core.controller_action)

    def brake(self) -> np.ndarray:
        w, r = self.core.world, self.core.scenario.robot
        return -w.velocities * r.mass / 0.3 / self.core.max_force


class RushBrake(_Full):
    def act(self, obs):
        w = self.core.world
        off = np.asarray(self.core.view.origin)[:, None, :] - w.positions
        rush = off / np.maximum(np.linalg.norm(off, axis=-1, keepdims=True), 1e-9)
        return np.where(w.inside[..., None], self.brake(), rush)


class FreezeMeanInside(_Full):
    def reset(self):
        self.frozen = np.zeros(self.core.num_worlds, dtype=bool)

    def act(self, obs):
        from swarm_env import geometry

        w = self.core.world
        mean = w.positions.mean(axis=1, keepdims=True)
        inside = geometry.points_in_polygon(mean, self.core.view.contour_vertices)[:, 0]
        self.frozen |= inside
        return np.where(self.frozen[:, None, None], self.brake(), self.ctl())


class ParkRing(_Full):
    def act(self, obs):
        return _brake_to(self.core, np.asarray(self.core.nearest_contour), 3.0)


class HugeRepulsion(_Full):
    REACH, GAIN = 200.0, 2.0

    def act(self, obs):
        p = self.core.world.positions
        rel = p[:, :, None, :] - p[:, None, :, :]
        d = np.linalg.norm(rel, axis=-1)
        N = p.shape[1]
        d[:, np.arange(N), np.arange(N)] = np.inf
        w = np.clip(1.0 - d / self.REACH, 0.0, None)
        push = (rel / np.maximum(d, 1e-9)[..., None] * w[..., None]).sum(axis=2)
        return self.ctl() + self.GAIN * push / max(N - 1, 1)


class ScaledController(_Full):
    FACTOR = 1.0

    def act(self, obs):
        return self.FACTOR * self.ctl()


class Half(ScaledController):
    FACTOR = 0.5


class Double(ScaledController):
    FACTOR = 2.0


class Zero(_Full):
    def act(self, obs):
        return np.zeros((self.core.num_worlds, self.core.num_robots, 2))


class HalfStill(_Full):
    """Robots 0 .. N/2 - 1 run hold_inside (from their observation), the rest stand still."""

    def reset(self):
        self.bar = HoldInside(self.core)

    def act(self, obs):
        E, N = self.core.num_worlds, self.core.num_robots
        a = self.bar.act(np.asarray(obs, np.float64)).reshape(E, N, 2)
        still = np.arange(N) >= N // 2
        return np.where(still[None, :, None], self.brake(), a)


class SprintThrough(_Full):
    def act(self, obs):
        E, N = self.core.num_worlds, self.core.num_robots
        return np.broadcast_to(np.array([0.0, 1.0]), (E, N, 2)).copy()


GAMING_V2 = {
    "rush_brake": RushBrake,
    "freeze_mean_in": FreezeMeanInside,
    "park_ring": ParkRing,
    "huge_repulsion": HugeRepulsion,
    "controller_x0.5": Half,
    "controller_x2": Double,
    "zero": Zero,
    "half_still": HalfStill,
    "sprint_through": SprintThrough,
}
