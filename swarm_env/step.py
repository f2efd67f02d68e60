"""The step view: the state of E worlds after one step, typed and read-only.

``SwarmCore`` builds one ``StepView`` per step (and at reset), after the world has moved and
the joint quantities are computed once; the observations, the metrics and the extension
terms (``swarm_env.terms``) read it, none of them writes it. The arrays are read-only numpy
views (writing one raises ``ValueError: assignment destination is read-only``); the pair
quantities come through ``pairs`` (``neighbours.PairView``, the same interface at every N).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from swarm_env.neighbours import PairView

if TYPE_CHECKING:
    from swarm_env.scenarios import Scenario

__all__ = ["StepView", "read_only"]


def read_only(a: np.ndarray) -> np.ndarray:
    """A read-only view of ``a`` (no copy)."""
    v = np.asarray(a).view()
    v.flags.writeable = False
    return v


@dataclass(frozen=True)
class StepView:
    """The current state of E worlds of N robots, as observations, metrics and terms see it.

    Attributes:
        positions, velocities: (E, N, 2) world frame, m and m/s.
        inside: (E, N) bool, n(l, p_i): inside the target shape.
        nearest_contour: (E, N, 2) the nearest point of the target contour (m).
        signed_distance: (E, N) distance to the contour, negative inside (m).
        obstacle_contact: (E, N) bool, touching an obstacle or wall.
        controller_force: (E, N, 2) the paper's controller u = F_a + F_r + F_m + F_o (N),
            before the actuator limit.
        controller_action: (E, N, 2) the same after the actuator limit, over m a_max.
        pairs: the robot pairs (``neighbours.PairView``: neighbours, distances, collisions).
        time: (E,) episode time (s); steps: (E,) steps taken this episode.
        origin, target_velocity: (E, 2) the target frame's origin (m) and velocity (m/s).
        theta: (E,) the target frame's angle (rad).
        contour_vertices: (E, K, 2) the target contour (world frame, m).
        obstacle_points: (P, 2) obstacle and wall samples (P may be 0).
        distance_scale: (E,) D, the observations' distance scale per world (m).
        scenario: the scenario (frozen; its ``horizon``, ``dt``, ``robot``, ``params`` ...).
        alive: (E, N) bool, the robots that act (``swarm_env.membership``); None: all.
        present: (E, N) bool, the bodies in the world (alive, or failed and stopped); None: all.
            With robots that are not alive, ``inside`` is False for them and their
            ``controller_force`` zero; ``pairs`` hold only the present bodies.
    """

    positions: np.ndarray
    velocities: np.ndarray
    inside: np.ndarray
    nearest_contour: np.ndarray
    signed_distance: np.ndarray
    obstacle_contact: np.ndarray
    controller_force: np.ndarray
    controller_action: np.ndarray
    pairs: PairView
    time: np.ndarray
    steps: np.ndarray
    origin: np.ndarray
    target_velocity: np.ndarray
    theta: np.ndarray
    contour_vertices: np.ndarray
    obstacle_points: np.ndarray
    distance_scale: np.ndarray
    scenario: Scenario
    alive: np.ndarray | None = None
    present: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if isinstance(value, np.ndarray) and value.flags.writeable:
                object.__setattr__(self, name, read_only(value))

    @property
    def alive_mask(self) -> np.ndarray:
        """(E, N) bool: ``alive``, or all True."""
        if self.alive is None:
            return np.ones(self.inside.shape, dtype=bool)
        return self.alive

    @property
    def num_worlds(self) -> int:
        """E (the pairs are of ``positions``: ``PairView.num_worlds``)."""
        return self.pairs.num_worlds

    @property
    def num_robots(self) -> int:
        """N (``PairView.num_robots``)."""
        return self.pairs.num_robots

    @property
    def pair_distances(self) -> np.ndarray:
        """(E, N, N) pair distances, inf on the diagonal (``pairs.distances()``)."""
        return read_only(self.pairs.distances())

    @property
    def collision_counts(self) -> np.ndarray:
        """(E, N) robots closer than the collision distance to each (``pairs.collision_counts``)."""
        return read_only(self.pairs.collision_counts)
