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

from swarm_env.validation import check_int, check_number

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


def _take_last(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``np.take_along_axis(a, idx, axis=-1)`` through one flat ``take`` (faster for big batches)."""
    n, k = a.shape[-1], idx.shape[-1]
    rows = int(np.prod(a.shape[:-1], dtype=np.int64))
    flat = idx.reshape(rows, k) + (np.arange(rows) * n)[:, None]
    return a.reshape(-1).take(flat).reshape(idx.shape)


def _nearest_k(
    dist: np.ndarray, k: int, radius: float, ties_by_index: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Indices (..., k) of the k smallest values along the last axis, nearest first, and the
    mask of those <= ``radius`` (pass squared distances with a squared radius if you like).

    Short rows are sorted whole; long rows (more than 8 k entries) are partitioned first
    (``argpartition``), then only the k candidates are sorted. Both are deterministic: the same
    row gives the same indices whatever batch it sits in. Rows shorter than k are zero-padded
    with invalid entries.

    With ``ties_by_index`` equal values within the radius are ordered by the lower index (and
    a k-th place shared by several goes to the lowest indices), as the cell list's
    ``neighbours.nearest_k`` orders them; numpy's own sorts leave ties in an order that depends
    on the CPU's SIMD kernels. Rows without such a tie (almost all, with real-valued
    positions) are not re-sorted, so their result is bit for bit the plain one.
    """
    n = dist.shape[-1]
    kk = min(k, n)
    if kk == 0:
        shape = dist.shape[:-1] + (k,)
        return np.zeros(shape, dtype=np.int64), np.zeros(shape, dtype=bool)
    if n > 8 * kk:
        cand = np.argpartition(dist, kk - 1, axis=-1)[..., :kk]
        d = _take_last(dist, cand)
        order = np.argsort(d, axis=-1)
        idx = _take_last(cand, order)
        d = _take_last(d, order)
    else:
        idx = np.argsort(dist, axis=-1)[..., :kk]
        d = _take_last(dist, idx)
    valid = d <= radius
    if ties_by_index:
        tie = ((d[..., 1:] == d[..., :-1]) & valid[..., 1:]).any(axis=-1)
        if kk < n:  # the k-th value shared with an entry left out
            tie |= valid[..., kk - 1] & (np.count_nonzero(dist <= d[..., kk - 1 : kk], axis=-1) > kk)
        if tie.any():
            rows = dist[tie]
            fixed = np.argsort(rows, axis=-1, kind="stable")[..., :kk]
            idx[tie] = fixed
            d[tie] = np.take_along_axis(rows, fixed, axis=-1)
            valid = d <= radius
    if kk < k:  # pad with index 0, marked invalid
        out_idx = np.zeros(dist.shape[:-1] + (k,), dtype=idx.dtype)
        out_valid = np.zeros(dist.shape[:-1] + (k,), dtype=bool)
        out_idx[..., :kk] = idx
        out_valid[..., :kk] = valid
        return out_idx, out_valid
    return idx, valid


def _neighbour_block(
    positions, velocities, pair_distances, k: int, sensing_radius: float, v_max: float, nearest=None
):
    """(E, N, 5 k): the k nearest robots within the sensing radius, relative position / R_obs,
    relative velocity / (2 v_max) and a mask, zero-padded. ``nearest`` = (index, valid), each
    (E, N, k), from the cell list replaces the dense ``pair_distances``."""
    E, N, _ = positions.shape
    if nearest is None:
        idx, valid = _nearest_k(pair_distances, k, sensing_radius, ties_by_index=True)  # (E, N, k)
    else:
        idx, valid = nearest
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
    *,
    positions: np.ndarray,
    velocities: np.ndarray,
    nearest_contour: np.ndarray,
    signed_distance: np.ndarray,
    inside: np.ndarray,
    origin: np.ndarray,
    target_velocity: np.ndarray,
    pair_distances: np.ndarray | None,
    obstacle_points: np.ndarray,
    controller_action: np.ndarray,
    layout: ObservationLayout,
    sensing_radius: float,
    distance_scale: float | np.ndarray,
    v_max: float,
    nearest: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Observations (E, N, layout.size) float32 for every robot of every world.

    Args:
        positions, velocities: (E, N, 2).
        nearest_contour: (E, N, 2) nearest point of the target contour.
        signed_distance: (E, N), negative inside.
        inside: (E, N) bool.
        origin, target_velocity: (E, 2) the target frame.
        pair_distances: (E, N, N), inf on the diagonal (the dense path), or None with
            ``nearest``.
        obstacle_points: (P, 2) obstacle and wall samples (P may be 0).
        controller_action: (E, N, 2) the paper's controller force after the actuator limit,
            over m a_max (``SwarmCore.controller_actions``).
        layout: the slices to fill.
        sensing_radius: R_obs (m); distance_scale: D (m), one number or one per world (E,);
            v_max (m/s).
        nearest: (index, valid), each (E, N, k): the k nearest robots within R_obs from the
            cell list (``neighbours.PairSummary``), in place of ``pair_distances``; equal to
            what the dense path finds (same robots, same order, ties by the lower index).

    Every value is computed in float64 and rounded once to float32 on assignment.
    """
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
        obs[..., L.neighbours] = _neighbour_block(
            positions, velocities, pair_distances, layout.num_neighbours, sensing_radius, v_max, nearest
        )
    if layout.num_obstacle_points and len(obstacle_points):
        obs[..., L.obstacles] = _obstacle_block(
            positions, obstacle_points, layout.num_obstacle_points, sensing_radius
        )
    obs[..., L.controller] = controller_action
    # float rounding can put a value a hair outside [-1, 1]; everything is bounded by design.
    np.clip(obs, -1.0, 1.0, out=obs)
    return obs
