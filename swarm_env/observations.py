"""Per-robot observations, computed batched for every robot of every world at once.

The layout is defined once, here, as named slices (``ObservationLayout``); the env, the
baseline policy and the tests all read it through those names. Every entry lies in [-1, 1]:
unbounded quantities are squashed with ``squash(v, D) = unit(v) tanh(||v|| / D)``, which keeps
the direction and is nearly linear for ||v|| << D.

| slice              | size | meaning                                                   | units -> scaling                 |
|--------------------|------|-----------------------------------------------------------|----------------------------------|
| velocity           | 2    | own velocity v_i                                          | m/s, / v_max                     |
| to_contour         | 2    | vector from p_i to the nearest point of the target contour | m, squash(., D)                  |
| signed_distance    | 1    | signed distance to the contour (negative inside)          | m, tanh(. / D)                   |
| inside             | 1    | n(l, p_i): 1 inside the target, else 0                    | flag                             |
| to_centre          | 2    | vector from p_i to the target frame origin o'             | m, squash(., D)                  |
| target_velocity    | 2    | velocity of the target frame                              | m/s, squash(., v_max)            |
| neighbours         | 5k   | k nearest robots within R_obs, nearest first (a tie: the  | m, / R_obs; m/s, / (2 v_max);    |
|                    |      | lower index first): relative position (2), relative       | zero-padded when fewer           |
|                    |      | velocity (2), valid mask (1)                              |                                  |
| obstacles          | 3m   | m nearest obstacle/wall samples within R_obs: relative    | m, / R_obs; zero-padded          |
|                    |      | position (2), valid mask (1)                              |                                  |
| controller         | 2    | the paper's controller force F_a + F_r + F_m + F_o for    | N, limited to m a_max, / m a_max |
|                    |      | this robot, after the actuator limit (eq. 43)             |                                  |

D is the distance scale (default: the target's circumradius -- each world's own, when the target
is drawn per episode with ``shape_choices`` / ``radius_range``, so that the observation is
scale-free), R_obs the sensing radius (default
the force parameters' R_s), k = ``num_neighbours`` (default 6), m = ``num_obstacle_points``
(default 4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_env.neighbours import PairView, _nearest_k, _take_last
from swarm_env.step import StepView
from swarm_env.validation import check_int, check_number

__all__ = ["ObservationConfig", "ObservationLayout", "squash", "observe"]


@dataclass(frozen=True)
class ObservationConfig:
    """Observation options: neighbour and obstacle counts, sensing radius, distance scale (m).

    ``sensing_radius`` and ``distance_scale`` None take the scenario's R_s and circumradius.
    ``observe_controller=False`` zeroes the ``controller`` slice (the layout keeps its size, so
    every tool reads the same columns): a policy that cannot see the paper's controller, as
    FormationBench's ``ppo_blind`` arm.
    """

    num_neighbours: int = 6
    num_obstacle_points: int = 4
    sensing_radius: float | None = None
    distance_scale: float | None = None
    observe_controller: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.observe_controller, (bool, np.bool_)):
            raise TypeError(f"observe_controller must be True or False, got {self.observe_controller!r}")
        object.__setattr__(self, "observe_controller", bool(self.observe_controller))
        for name in ("num_neighbours", "num_obstacle_points"):  # normalised: 6.0 -> 6
            object.__setattr__(self, name, check_int(name, getattr(self, name), minimum=0))
        for name in ("sensing_radius", "distance_scale"):
            v = getattr(self, name)
            if v is not None:
                check_number(name, v, positive=True)


class ObservationLayout:
    """Named slices into the observation vector; ``layout.controller`` etc. are ``slice``s."""

    def __init__(self, num_neighbours: int, num_obstacle_points: int) -> None:
        sizes = [
            ("velocity", 2),
            ("to_contour", 2),
            ("signed_distance", 1),
            ("inside", 1),
            ("to_centre", 2),
            ("target_velocity", 2),
            ("neighbours", 5 * num_neighbours),
            ("obstacles", 3 * num_obstacle_points),
            ("controller", 2),
        ]
        self.num_neighbours = num_neighbours
        self.num_obstacle_points = num_obstacle_points
        self.slices: dict[str, slice] = {}
        start = 0
        for name, n in sizes:
            self.slices[name] = slice(start, start + n)
            start += n
        self.size = start
        self.__dict__.update(self.slices)  # plain attributes: layout.controller etc.

    def __getattr__(self, name: str) -> slice:
        slices = self.__dict__.get("slices", {})
        if name in slices:
            return slices[name]
        raise AttributeError(f"no observation slice {name!r}; slices: {list(slices)}")

    def table(self) -> list[tuple[str, int, int]]:
        """(name, start, stop) for every slice, in order."""
        return [(n, s.start, s.stop) for n, s in self.slices.items()]


def squash(v: np.ndarray, scale: float | np.ndarray) -> np.ndarray:
    """unit(v) tanh(||v|| / scale), (..., 2) -> (..., 2), bounded by 1 and direction-preserving.

    ``scale`` is a number or an array broadcasting against ``v.shape[:-1]``."""
    x, y = v[..., 0], v[..., 1]
    norm = np.sqrt(x * x + y * y)
    factor = np.zeros_like(norm)
    np.divide(np.tanh(norm / scale), norm, out=factor, where=norm > 0)
    return v * factor[..., None]


def _neighbour_block(positions, velocities, pairs: PairView, k: int, sensing_radius: float, v_max: float):
    """(E, N, 5 k): the k nearest robots within the sensing radius (``pairs.nearest()``),
    relative position / R_obs, relative velocity / (2 v_max) and a mask, zero-padded."""
    E, N, _ = positions.shape
    idx, valid = pairs.nearest()  # (E, N, k)
    state = np.concatenate([positions, velocities], axis=-1)  # (E, N, 4)
    flat = idx + (np.arange(E) * N)[:, None, None]  # robot j of world e is row e N + j
    rel = state.reshape(E * N, 4).take(flat, axis=0) - state[:, :, None, :]  # (E, N, k, 4)
    block = np.empty((E, N, k, 5))
    block[..., :2] = rel[..., :2] / sensing_radius
    block[..., 2:4] = rel[..., 2:] / (2.0 * v_max)
    block[..., 4] = 1.0
    block *= valid[..., None]
    return block.reshape(E, N, 5 * k)


def _obstacle_block(positions, obstacle_points, m: int, sensing_radius: float):
    """(E, N, 3 m): the m nearest obstacle samples within the sensing radius, relative
    position / R_obs and a mask, zero-padded."""
    E, N, _ = positions.shape
    ox = obstacle_points[:, 0] - positions[..., 0, None]  # (E, N, P)
    oy = obstacle_points[:, 1] - positions[..., 1, None]
    d2 = ox * ox + oy * oy
    idx, valid = _nearest_k(d2, m, sensing_radius * sensing_radius)  # (E, N, m)
    block = np.zeros((E, N, m, 3))
    block[..., 0] = _take_last(ox, idx) / sensing_radius
    block[..., 1] = _take_last(oy, idx) / sensing_radius
    block[..., 2] = 1.0
    block *= valid[..., None]
    return block.reshape(E, N, 3 * m)


def observe(
    view: StepView,
    layout: ObservationLayout,
    sensing_radius: float,
    v_max: float,
    *,
    controller: bool = True,
) -> np.ndarray:
    """Observations (E, N, layout.size) float32 for every robot of every world.

    Args:
        view: the step's state (``swarm_env.step.StepView``): positions, velocities, the
            nearest contour points, signed distances, inside flags, the target frame, the
            obstacle samples, the controller's action, D per world, and the pairs (the k
            nearest robots within R_obs, the same on the dense and the cell-list path).
        layout: the slices to fill (its ``num_neighbours`` must be the pairs' k).
        sensing_radius: R_obs (m); v_max (m/s).
        controller: False leaves the ``controller`` slice zero and does not read the view's
            controller (``ObservationConfig.observe_controller``: it is then not computed).

    Every value is computed in float64 and rounded once to float32 on assignment.
    """
    positions, velocities = view.positions, view.velocities
    nearest_contour, origin, target_velocity = view.nearest_contour, view.origin, view.target_velocity
    signed_distance, inside, distance_scale = view.signed_distance, view.inside, view.distance_scale
    E, N, _ = positions.shape
    L = layout
    obs = np.zeros((E, N, layout.size), dtype=np.float32)
    obs[..., L.velocity] = velocities / v_max
    # the three squashed vectors at once: to the contour, to the centre (scale D), target velocity
    vec = np.empty((E, N, 3, 2))
    np.subtract(nearest_contour, positions, out=vec[:, :, 0])
    np.subtract(origin[:, None, :], positions, out=vec[:, :, 1])
    vec[:, :, 2] = target_velocity[:, None, :]
    D = np.asarray(distance_scale, dtype=np.float64)
    if D.ndim == 0:
        scale = np.array([D, D, v_max])
    else:
        if D.shape != (E,):
            raise ValueError(f"distance_scale must be a number or one per world ({E},), got shape {D.shape}")
        scale = np.empty((E, 1, 3))
        scale[:, 0, 0] = scale[:, 0, 1] = D
        scale[:, 0, 2] = v_max
        D = D[:, None]
    vec = squash(vec, scale)
    obs[..., L.to_contour] = vec[:, :, 0]
    obs[..., L.to_centre] = vec[:, :, 1]
    obs[..., L.target_velocity] = vec[:, :, 2]
    obs[..., L.signed_distance.start] = np.tanh(signed_distance / D)
    obs[..., L.inside.start] = inside

    if layout.num_neighbours:
        if view.pairs.num_neighbours != layout.num_neighbours:
            raise ValueError(
                f"the pairs hold {view.pairs.num_neighbours} neighbours, the layout {layout.num_neighbours}"
            )
        obs[..., L.neighbours] = _neighbour_block(
            positions, velocities, view.pairs, layout.num_neighbours, sensing_radius, v_max
        )
    if layout.num_obstacle_points and len(view.obstacle_points):
        obs[..., L.obstacles] = _obstacle_block(
            positions, view.obstacle_points, layout.num_obstacle_points, sensing_radius
        )
    if controller:
        obs[..., L.controller] = view.controller_action
    # float rounding can put a value a hair outside [-1, 1]; everything is bounded by design.
    np.clip(obs, -1.0, 1.0, out=obs)
    return obs
