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
| neighbours         | 5k   | k nearest robots within R_obs, nearest first: relative    | m, / R_obs; m/s, / (2 v_max);    |
|                    |      | position (2), relative velocity (2), valid mask (1)       | zero-padded when fewer           |
| obstacles          | 3m   | m nearest obstacle/wall samples within R_obs: relative    | m, / R_obs; zero-padded          |
|                    |      | position (2), valid mask (1)                              |                                  |
| controller         | 2    | the paper's controller force F_a + F_r + F_m + F_o for    | N, limited to m a_max, / m a_max |
|                    |      | this robot, after the actuator limit (eq. 43)             |                                  |

D is the distance scale (default: the target's circumradius), R_obs the sensing radius (default
the force parameters' R_s), k = ``num_neighbours`` (default 6), m = ``num_obstacle_points``
(default 4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ObservationConfig", "ObservationLayout", "squash", "observe"]


@dataclass(frozen=True)
class ObservationConfig:
    """Observation options: neighbour and obstacle counts, sensing radius, distance scale (m).

    ``sensing_radius`` and ``distance_scale`` None take the scenario's R_s and circumradius.
    """

    num_neighbours: int = 6
    num_obstacle_points: int = 4
    sensing_radius: float | None = None
    distance_scale: float | None = None

    def __post_init__(self) -> None:
        for name in ("num_neighbours", "num_obstacle_points"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or v < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {v!r}")
        for name in ("sensing_radius", "distance_scale"):
            v = getattr(self, name)
            if v is not None and not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number of metres, got {v!r}")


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

    def __getattr__(self, name: str) -> slice:
        slices = self.__dict__.get("slices", {})
        if name in slices:
            return slices[name]
        raise AttributeError(f"no observation slice {name!r}; slices: {list(slices)}")

    def table(self) -> list[tuple[str, int, int]]:
        """(name, start, stop) for every slice, in order."""
        return [(n, s.start, s.stop) for n, s in self.slices.items()]


def squash(v: np.ndarray, scale: float) -> np.ndarray:
    """unit(v) tanh(||v|| / scale), (..., 2) -> (..., 2), bounded by 1 and direction-preserving."""
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    factor = np.zeros_like(norm)
    np.divide(np.tanh(norm / scale), norm, out=factor, where=norm > 0)
    return v * factor


def _nearest_k(dist: np.ndarray, k: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Indices (..., k) of the k smallest distances along the last axis, nearest first, and the
    mask of those within ``radius``. Ties are broken by index, so results are deterministic."""
    n = dist.shape[-1]
    kk = min(k, n)
    if kk == 0:
        shape = dist.shape[:-1] + (k,)
        return np.zeros(shape, dtype=np.int64), np.zeros(shape, dtype=bool)
    order = np.argsort(dist, axis=-1, kind="stable")[..., :kk]
    d = np.take_along_axis(dist, order, axis=-1)
    valid = d <= radius
    if kk < k:
        pad = [(0, 0)] * (dist.ndim - 1) + [(0, k - kk)]
        order = np.pad(order, pad)
        valid = np.pad(valid, pad)
    return order, valid


def observe(
    *,
    positions: np.ndarray,
    velocities: np.ndarray,
    nearest_contour: np.ndarray,
    signed_distance: np.ndarray,
    inside: np.ndarray,
    origin: np.ndarray,
    target_velocity: np.ndarray,
    pair_distances: np.ndarray,
    obstacle_points: np.ndarray,
    controller_force: np.ndarray,
    layout: ObservationLayout,
    sensing_radius: float,
    distance_scale: float,
    v_max: float,
    max_force: float,
) -> np.ndarray:
    """Observations (E, N, layout.size) float32 for every robot of every world.

    Args:
        positions, velocities: (E, N, 2).
        nearest_contour: (E, N, 2) nearest point of the target contour.
        signed_distance: (E, N), negative inside.
        inside: (E, N) bool.
        origin, target_velocity: (E, 2) the target frame.
        pair_distances: (E, N, N), inf on the diagonal.
        obstacle_points: (P, 2) obstacle and wall samples (P may be 0).
        controller_force: (E, N, 2) the paper's controller force, before the actuator limit.
        layout: the slices to fill.
        sensing_radius: R_obs (m); distance_scale: D (m); v_max (m/s); max_force: m a_max (N).
    """
    E, N, _ = positions.shape
    obs = np.zeros((E, N, layout.size), dtype=np.float64)
    L = layout
    obs[..., L.velocity] = velocities / v_max
    obs[..., L.to_contour] = squash(nearest_contour - positions, distance_scale)
    obs[..., L.signed_distance] = np.tanh(signed_distance / distance_scale)[..., None]
    obs[..., L.inside] = inside[..., None]
    obs[..., L.to_centre] = squash(origin[:, None, :] - positions, distance_scale)
    obs[..., L.target_velocity] = squash(target_velocity, v_max)[:, None, :]

    k = layout.num_neighbours
    if k:
        idx, valid = _nearest_k(pair_distances, k, sensing_radius)  # (E, N, k)
        rel_p = np.take_along_axis(positions[:, None, :, :], idx[..., None], axis=2) - positions[:, :, None]
        rel_v = np.take_along_axis(velocities[:, None, :, :], idx[..., None], axis=2) - velocities[:, :, None]
        block = (
            np.concatenate([rel_p / sensing_radius, rel_v / (2.0 * v_max), np.ones((E, N, k, 1))], axis=-1)
            * valid[..., None]
        )
        obs[..., L.neighbours] = block.reshape(E, N, 5 * k)

    m = layout.num_obstacle_points
    if m and len(obstacle_points):
        rel = obstacle_points[None, None, :, :] - positions[:, :, None, :]  # (E, N, P, 2)
        dist = np.sqrt(np.sum(rel * rel, axis=-1))
        idx, valid = _nearest_k(dist, m, sensing_radius)
        rel_o = np.take_along_axis(rel, idx[..., None], axis=2)
        block = np.concatenate([rel_o / sensing_radius, np.ones((E, N, m, 1))], axis=-1) * valid[..., None]
        obs[..., L.obstacles] = block.reshape(E, N, 3 * m)

    norm = np.linalg.norm(controller_force, axis=-1, keepdims=True)
    scale = np.ones_like(norm)
    np.divide(max_force, norm, out=scale, where=norm > max_force)
    obs[..., L.controller] = controller_force * scale / max_force
    # float rounding can put a value a hair outside [-1, 1]; everything is bounded by design.
    return np.clip(obs, -1.0, 1.0).astype(np.float32)
