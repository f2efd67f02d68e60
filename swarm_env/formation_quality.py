"""Formation quality: how well the robots fill the target shape, not only whether they are in it.

``inside_fraction`` says that the robots are inside the shape; it cannot tell a swarm that
brakes at the edge (a clump on the contour) from one that fills the shape evenly. These
measures can. All are batched over E worlds and take positions in the same frame as the
shape's vertices (the world frame in the env: ``StepView.contour_vertices``).

| measure      | formula (docs/model.md, "Formation quality")                                     |
|--------------|----------------------------------------------------------------------------------|
| coverage     | fraction of the shape's area within ``coverage_radius`` (default: the sensing     |
|              | radius R) of some robot: ``mean_s [min_i ||s - p_i|| <= R]`` over area samples s  |
| shape_error  | assignment-free distance between robots and the filled shape (m): the mean of the |
|              | two directed mean nearest-point distances, ``(mean_i min_s ||p_i - s|| +          |
|              | mean_s min_i ||s - p_i||) / 2``                                                   |
| uniformity   | coefficient of variation (std / mean) of the nearest-neighbour distances of the   |
|              | robots inside the shape (NaN with fewer than two inside, or all at one point)     |
| connectivity | lambda_2, the algebraic connectivity (second-smallest eigenvalue of the Laplacian)|
|              | of the disk graph with edges ||p_i - p_j|| <= R: > 0 iff the graph is connected   |

The area samples are the points of a ``grid x grid`` lattice over each world's bounding box
that lie inside the shape (cell centres, so a sample never sits on the contour); the default
64 x 64 lattice puts 1,000-3,300 samples in a convex shape, and coverage and shape_error
converge as the lattice is refined (tests/swarm_env/test_formation_quality.py).
"""

from __future__ import annotations

import numpy as np

from swarm_env import geometry

__all__ = [
    "formation_quality",
    "area_samples",
    "coverage",
    "shape_error",
    "nearest_neighbour_variation",
    "variation",
    "algebraic_connectivity",
    "CONNECTIVITY_TOLERANCE",
    "CONNECTIVITY_MAX_ROBOTS",
    "DEFAULT_GRID",
]

#: lambda_2 at or below this counts as disconnected (eigvalsh's round-off on a Laplacian whose
#: entries are at most N is about N * 1e-15)
CONNECTIVITY_TOLERANCE = 1e-9

#: most robots ``algebraic_connectivity`` takes (a dense N x N eigenproblem: about a second at
#: 2,048); ``formation_quality`` reports NaN connectivity above it
CONNECTIVITY_MAX_ROBOTS = 2048

#: most pair distances held at once by the nearest-point searches (about 128 MB of float64)
_BLOCK = 1 << 24

#: the side of the lattice of area samples over each world's bounding box
DEFAULT_GRID = 64


def _as_positions(positions: object) -> np.ndarray:
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim == 2:
        p = p[None]
    if p.ndim != 3 or p.shape[-1] != 2 or p.shape[1] < 1:
        raise ValueError(f"positions must be (E, N, 2) or (N, 2) with N >= 1, got shape {p.shape}")
    if not np.isfinite(p).all():
        raise ValueError("positions must be finite (got NaN or inf)")
    return p


def _as_shape(vertices: object, num_worlds: int) -> np.ndarray:
    v = np.asarray(vertices, dtype=np.float64)
    if v.ndim == 2:
        v = np.broadcast_to(v, (num_worlds, *v.shape))
    if v.ndim != 3 or v.shape[0] != num_worlds or v.shape[-1] != 2 or v.shape[1] < 3:
        raise ValueError(
            f"shape_vertices must be (M, 2) or ({num_worlds}, M, 2) with M >= 3, got shape {v.shape}"
        )
    if not np.isfinite(v).all():
        raise ValueError("shape_vertices must be finite (got NaN or inf)")
    if np.any(np.abs(geometry.polygon_area(v)) <= 0):
        raise ValueError("shape_vertices must enclose a positive area in every world")
    return v


def _positive(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a number, got {value!r}")
    x = float(value)
    if not (np.isfinite(x) and x > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return x


def area_samples(shape_vertices: np.ndarray, grid: int = DEFAULT_GRID) -> tuple[np.ndarray, np.ndarray]:
    """Area samples of each world's shape: the centres of a ``grid x grid`` lattice over the
    shape's bounding box, with a mask of those inside.

    Args:
        shape_vertices: (E, M, 2) the polygon of each world.
        grid: lattice side (>= 2).

    Returns:
        samples (E, grid * grid, 2) and inside (E, grid * grid) bool.
    """
    if isinstance(grid, bool) or not isinstance(grid, (int, np.integer)) or not 2 <= grid <= 1024:
        raise ValueError(f"grid must be an integer in [2, 1024], got {grid!r}")
    v = np.asarray(shape_vertices, dtype=np.float64)
    lo, hi = v.min(axis=1), v.max(axis=1)  # (E, 2)
    u = (np.arange(grid) + 0.5) / grid
    gx, gy = np.meshgrid(u, u, indexing="xy")
    unit = np.stack([gx.ravel(), gy.ravel()], axis=-1)  # (G, 2) in [0, 1]^2
    samples = lo[:, None, :] + unit[None] * (hi - lo)[:, None, :]
    return samples, geometry.points_in_polygon(samples, v)


def _min_distances(
    a: np.ndarray, b: np.ndarray, b_valid: np.ndarray | None = None, exclude_self: bool = False
) -> np.ndarray:
    """For each point of ``a`` (E, A, 2) the distance to the nearest valid point of ``b``
    (E, B, 2) (inf if none); ``exclude_self`` (a is b) skips the point itself. Rows of ``a``
    go in chunks so that no block holds more than ``_BLOCK`` distances."""
    E, A, _ = a.shape
    B = b.shape[1]
    out = np.empty((E, A))
    step = max(1, _BLOCK // max(E * B, 1))
    for start in range(0, A, step):  # chunks of rows, not robots: memory, not a per-robot loop
        stop = min(A, start + step)
        d2 = np.sum((a[:, start:stop, None, :] - b[:, None, :, :]) ** 2, axis=-1)
        if b_valid is not None:
            d2 = np.where(b_valid[:, None, :], d2, np.inf)
        if exclude_self:
            rows = np.arange(start, stop)
            d2[:, rows - start, rows] = np.inf
        out[:, start:stop] = np.sqrt(d2.min(axis=-1)) if B else np.inf
    return out


def coverage(
    positions: np.ndarray, samples: np.ndarray, sample_inside: np.ndarray, radius: float
) -> np.ndarray:
    """(E,) fraction of the shape's area samples within ``radius`` of some robot."""
    reach = _min_distances(samples, positions) <= radius
    count = sample_inside.sum(axis=-1)
    return (reach & sample_inside).sum(axis=-1) / np.maximum(count, 1)


def shape_error(positions: np.ndarray, samples: np.ndarray, sample_inside: np.ndarray) -> np.ndarray:
    """(E,) the mean of the two directed mean nearest-point distances (m) between the robots
    and the shape's area samples (0 only when robots and samples coincide)."""
    robots_to_shape = _min_distances(positions, samples, sample_inside).mean(axis=-1)
    to_robots = _min_distances(samples, positions)
    count = np.maximum(sample_inside.sum(axis=-1), 1)
    shape_to_robots = np.where(sample_inside, to_robots, 0.0).sum(axis=-1) / count
    return 0.5 * (robots_to_shape + shape_to_robots)


def nearest_neighbour_variation(positions: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """(E,) std / mean of each inside robot's distance to its nearest other inside robot;
    NaN with fewer than two inside or a mean of 0 (all at one point). The same definition as
    the episode metric ``uniformity`` (``swarm_env.metrics``)."""
    nn = _min_distances(positions, positions, inside, exclude_self=True)
    return variation(inside, nn)


def variation(inside: np.ndarray, nn: np.ndarray) -> np.ndarray:
    """(E,) std / mean of the nearest-neighbour distances ``nn`` (E, N) (inf for robots
    outside or alone) of the robots ``inside``; NaN with fewer than two or a mean of 0."""
    valid = inside & np.isfinite(nn)
    count = valid.sum(axis=-1)
    nn0 = np.where(valid, nn, 0.0)
    mean = nn0.sum(axis=-1) / np.maximum(count, 1)
    var = np.where(valid, (nn0 - mean[:, None]) ** 2, 0.0).sum(axis=-1) / np.maximum(count, 1)
    out = np.full(inside.shape[0], np.nan)
    ok = (count >= 2) & (mean > 0)
    out[ok] = np.sqrt(var[ok]) / mean[ok]
    return out


def algebraic_connectivity(
    positions: np.ndarray, radius: float, mask: np.ndarray | None = None
) -> np.ndarray:
    """(E,) lambda_2 of the unweighted disk graph (edge iff ||p_i - p_j|| <= ``radius``) of
    each world's robots (of those with ``mask`` True, if given); 0 for fewer than two robots
    (a lone robot has no neighbour to stay connected to). Dense: (E, N, N) memory, so N is at
    most ``CONNECTIVITY_MAX_ROBOTS``."""
    p = _as_positions(positions)
    r = _positive("radius", radius)
    E, N, _ = p.shape
    if N > CONNECTIVITY_MAX_ROBOTS:
        raise ValueError(
            f"algebraic_connectivity takes at most {CONNECTIVITY_MAX_ROBOTS} robots (a dense N x N"
            f" eigenproblem), got N = {N}"
        )
    keep = np.ones((E, N), dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    d2 = np.sum((p[:, :, None, :] - p[:, None, :, :]) ** 2, axis=-1)
    adj = (d2 <= r * r) & keep[:, :, None] & keep[:, None, :]
    adj &= ~np.eye(N, dtype=bool)[None]
    a = adj.astype(np.float64)
    lap = -a
    idx = np.arange(N)
    lap[:, idx, idx] = a.sum(axis=-1)
    # robots left out by the mask: a large diagonal pushes their eigenvalues above the others
    # (their rows and columns are zero), so lambda_2 is the masked graph's
    lap[:, idx, idx] += np.where(keep, 0.0, 4.0 * N + 1.0)
    if N < 2:
        return np.zeros(E)
    eig = np.linalg.eigvalsh(lap)
    lam2 = np.clip(eig[:, 1], 0.0, None)
    return np.where(keep.sum(axis=-1) >= 2, lam2, 0.0)


def formation_quality(
    positions: object,
    shape_vertices: object,
    sensing_radius: float,
    *,
    coverage_radius: float | None = None,
    grid: int = DEFAULT_GRID,
) -> dict[str, np.ndarray]:
    """The four formation quality measures of E worlds (see the module table).

    Args:
        positions: (E, N, 2) or (N, 2) robot positions (m).
        shape_vertices: (M, 2) shared or (E, M, 2) per world, the target polygon in the same frame.
        sensing_radius: R (m): the disk graph's edge length, and coverage's reach unless
            ``coverage_radius`` is given.
        coverage_radius: the reach (m) of a robot for ``coverage`` (default ``sensing_radius``).
        grid: side of the lattice of area samples (``area_samples``).

    Returns:
        {"coverage": (E,) in [0, 1], "shape_error": (E,) m, "uniformity": (E,) (NaN where
        undefined), "connectivity": (E,) lambda_2 >= 0 (NaN above ``CONNECTIVITY_MAX_ROBOTS``
        robots)}.

    Example:
        >>> square = [[0, 0], [10, 0], [10, 10], [0, 10]]
        >>> q = formation_quality([[5.0, 5.0]], square, sensing_radius=20.0)
        >>> float(q["coverage"][0])
        1.0
    """
    p = _as_positions(positions)
    v = _as_shape(shape_vertices, p.shape[0])
    radius = _positive("sensing_radius", sensing_radius)
    reach = radius if coverage_radius is None else _positive("coverage_radius", coverage_radius)
    samples, sample_inside = area_samples(v, grid)
    inside = geometry.points_in_polygon(p, v)
    return {
        "coverage": coverage(p, samples, sample_inside, reach),
        "shape_error": shape_error(p, samples, sample_inside),
        "uniformity": nearest_neighbour_variation(p, inside),
        "connectivity": (
            algebraic_connectivity(p, radius)
            if p.shape[1] <= CONNECTIVITY_MAX_ROBOTS
            else np.full(p.shape[0], np.nan)
        ),
    }
