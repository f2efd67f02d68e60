"""The step view: the state of E worlds after one step, typed and read-only.

``SwarmCore`` builds one ``StepView`` per step (and at reset), after the world has moved and
the joint quantities are computed once; the observations, the metrics and the extension
terms (``swarm_env.terms``) read it, none of them writes it. The arrays are read-only numpy
views (writing one raises ``ValueError: assignment destination is read-only``); the pair
quantities come through ``pairs`` (``neighbours.PairView``, the same interface at every N).

The paper's controller force is the step's most expensive quantity (its contour sums) and
not every configuration reads it: the view takes it either as arrays or as ``controller``, a
function of no arguments returning (force, action) that the view calls the first time
``controller_force`` or ``controller_action`` is read (``controller_computed`` says whether
it has been). The function must compute from the state the view was built of (the core
hands it a snapshot of the world, ``World.snapshot``), so a late read gives the same numbers,
bit for bit, as an early one.
"""

from __future__ import annotations

from collections.abc import Callable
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


def _frozen(a: np.ndarray) -> np.ndarray:
    """``a`` itself if already read-only, else a read-only view of it."""
    if a.flags.writeable:
        v = a.view()
        v.flags.writeable = False
        return v
    return a


_ARRAYS = (
    "positions",
    "velocities",
    "inside",
    "nearest_contour",
    "signed_distance",
    "obstacle_contact",
    "time",
    "steps",
    "origin",
    "target_velocity",
    "theta",
    "contour_vertices",
    "obstacle_points",
    "distance_scale",
)


@dataclass(frozen=True, init=False, repr=False, eq=False)
class StepView:
    """The current state of E worlds of N robots, as observations, metrics and terms see it.

    A frozen dataclass (assigning an attribute raises ``dataclasses.FrozenInstanceError``) of
    read-only arrays, built with keywords only; ``dataclasses.fields`` lists the arrays, the
    pairs and the scenario (the controller's two arrays are properties, computed when read).

    Attributes:
        positions, velocities: (E, N, 2) world frame, m and m/s.
        inside: (E, N) bool, n(l, p_i): inside the target shape.
        nearest_contour: (E, N, 2) the nearest point of the target contour (m).
        signed_distance: (E, N) distance to the contour, negative inside (m).
        obstacle_contact: (E, N) bool, touching an obstacle or wall.
        controller_force: (E, N, 2) the paper's controller u = F_a + F_r + F_m + F_o (N),
            before the actuator limit (computed when first read, see the module docstring).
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
    alive: np.ndarray | None
    present: np.ndarray | None
    if TYPE_CHECKING:  # set in __init__, not fields (``dataclasses.fields`` lists the state only)
        _controller: Callable[[], tuple[np.ndarray, np.ndarray]] | None
        _force: np.ndarray | None
        _action: np.ndarray | None

    def __init__(
        self,
        *,
        positions: np.ndarray,
        velocities: np.ndarray,
        inside: np.ndarray,
        nearest_contour: np.ndarray,
        signed_distance: np.ndarray,
        obstacle_contact: np.ndarray,
        pairs: PairView,
        time: np.ndarray,
        steps: np.ndarray,
        origin: np.ndarray,
        target_velocity: np.ndarray,
        theta: np.ndarray,
        contour_vertices: np.ndarray,
        obstacle_points: np.ndarray,
        distance_scale: np.ndarray,
        scenario: Scenario,
        controller_force: np.ndarray | None = None,
        controller_action: np.ndarray | None = None,
        controller: Callable[[], tuple[np.ndarray, np.ndarray]] | None = None,
        alive: np.ndarray | None = None,
        present: np.ndarray | None = None,
    ) -> None:
        given = (controller_force is not None, controller_action is not None)
        if controller is None and given != (True, True):
            raise TypeError("StepView needs controller_force and controller_action, or controller=")
        if controller is not None and any(given):
            raise TypeError("StepView takes controller_force/controller_action or controller=, not both")
        put = object.__setattr__
        values = (
            positions,
            velocities,
            inside,
            nearest_contour,
            signed_distance,
            obstacle_contact,
            time,
            steps,
            origin,
            target_velocity,
            theta,
            contour_vertices,
            obstacle_points,
            distance_scale,
        )
        for name, value in zip(_ARRAYS, values, strict=True):
            put(self, name, _frozen(np.asarray(value)))
        put(self, "pairs", pairs)
        put(self, "scenario", scenario)
        put(self, "alive", None if alive is None else _frozen(np.asarray(alive)))
        put(self, "present", None if present is None else _frozen(np.asarray(present)))
        put(self, "_controller", controller)
        put(self, "_force", None if controller_force is None else _frozen(np.asarray(controller_force)))
        put(self, "_action", None if controller_action is None else _frozen(np.asarray(controller_action)))

    def __repr__(self) -> str:
        return (
            f"StepView(num_worlds={self.num_worlds}, num_robots={self.num_robots}, "
            f"controller_computed={self.controller_computed})"
        )

    def _compute_controller(self) -> None:
        assert self._controller is not None
        force, action = self._controller()
        object.__setattr__(self, "_force", _frozen(force))
        object.__setattr__(self, "_action", _frozen(action))
        object.__setattr__(self, "_controller", None)  # drops the snapshot it held

    @property
    def controller_computed(self) -> bool:
        """True once the controller's force exists (given, or computed by a read)."""
        return self._force is not None

    @property
    def controller_force(self) -> np.ndarray:
        """(E, N, 2) the paper's controller u = F_a + F_r + F_m + F_o (N), before the actuator limit."""
        if self._force is None:
            self._compute_controller()
        assert self._force is not None
        return self._force

    @property
    def controller_action(self) -> np.ndarray:
        """(E, N, 2) the controller's force after the actuator limit, over m a_max."""
        if self._action is None:
            self._compute_controller()
        assert self._action is not None
        return self._action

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
