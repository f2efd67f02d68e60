"""Contours as arrays: sampling, containment, distances, enclosing circles and affine maps.

Pure functions over numpy arrays. A contour is a simple closed polygon given by its vertices
``(M, 2)`` in counter-clockwise order (the closing edge from the last vertex back to the first
is implicit). Batched functions accept a leading world axis ``E``: vertices ``(E, M, 2)`` or a
single shared ``(M, 2)``, query points ``(E, N, 2)``.

| function                   | paper            | shapes                                   |
|----------------------------|------------------|------------------------------------------|
| ``sample_contour``         | eqs. 33-34       | (M, 2) -> points (K, 2), weights (K,)    |
| ``contour_centroid``       | eq. 11           | (..., K, 2), (..., K) -> (..., 2)         |
| ``points_in_polygon``      | n(l, p)          | (E, N, 2), (E, M, 2) -> (E, N) bool      |
| ``nearest_on_contour``     |                  | (E, N, 2), (E, M, 2) -> (E, N, 2), (E, N) |
| ``signed_distance``        |                  | (E, N, 2), (E, M, 2) -> (E, N)           |
| ``smallest_enclosing_circle`` | section 4, R   | (M, 2) -> centre (2,), radius            |
| ``pose_to_world``          | eqs. 49-52       | (..., K, 2), (E, 2), (E,) -> (E, K, 2)   |
| ``compress``               | eq. 62           | (E, K, 2), (E,) -> (E, K, 2)             |
"""

from __future__ import annotations

import numpy as np

from swarm_env.validation import MAX_VERTICES

__all__ = [
    "as_vertices",
    "signed_area",
    "polygon_area",
    "perimeter",
    "is_simple",
    "sample_contour",
    "sample_tangents",
    "contour_centroid",
    "pairwise_distances",
    "points_in_polygon",
    "nearest_on_contour",
    "signed_distance",
    "smallest_enclosing_circle",
    "rotation_matrix",
    "pose_to_world",
    "world_to_pose",
    "compress",
    "pad_vertices",
    "unique_vertices",
]


def as_vertices(vertices: object, name: str = "vertices") -> np.ndarray:
    """Return ``vertices`` as a finite float64 array of shape (M, 2) with 3 <= M <= MAX_VERTICES.

    Raises:
        TypeError: not real numbers (a dict, strings, complex numbers: the value is named).
        ValueError: naming the offending shape or value.
    """
    try:
        raw = np.asarray(vertices)
    except (TypeError, ValueError, OverflowError) as err:  # ragged nested lists
        raise ValueError(
            f"{name} must be an (M, 2) array of polygon vertices, got {_brief(vertices)} ({err})"
        ) from None
    if raw.dtype == bool or raw.dtype.kind not in "iuf":
        what = "complex numbers" if raw.dtype.kind == "c" else f"dtype {raw.dtype}"
        raise TypeError(
            f"{name} must be an (M, 2) array of real polygon vertices, got {what}: {_brief(vertices)}"
        )
    arr = raw.astype(np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 3:
        raise ValueError(
            f"{name} must be an (M, 2) array of polygon vertices with M >= 3, got shape {arr.shape}"
        )
    if arr.shape[0] > MAX_VERTICES:
        raise ValueError(
            f"{name} has {arr.shape[0]} vertices, more than MAX_VERTICES = {MAX_VERTICES} "
            "(swarm_env.validation): simplify the polygon"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite coordinates: {_brief(arr.tolist())}")
    return arr


def _brief(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 200 else text[:200] + "..."


def signed_area(vertices: np.ndarray) -> np.ndarray:
    """Shoelace area, positive for counter-clockwise vertices. (..., M, 2) -> (...)."""
    v = np.asarray(vertices, dtype=np.float64)
    x, y = v[..., 0], v[..., 1]
    return 0.5 * np.sum(x * np.roll(y, -1, axis=-1) - np.roll(x, -1, axis=-1) * y, axis=-1)


def polygon_area(vertices: np.ndarray) -> np.ndarray:
    """Enclosed area of a simple polygon. (..., M, 2) -> (...)."""
    return np.abs(signed_area(vertices))


def perimeter(vertices: np.ndarray) -> np.ndarray:
    """Contour length c_l (eq. 11) of the closed polygon. (..., M, 2) -> (...)."""
    v = np.asarray(vertices, dtype=np.float64)
    return np.sum(np.linalg.norm(np.roll(v, -1, axis=-2) - v, axis=-1), axis=-1)


def _segments_intersect(p1, p2, q1, q2) -> np.ndarray:
    """Proper or touching intersection of segments p1p2 and q1q2 (broadcasting arrays (..., 2))."""

    def cross(o, a, b):
        return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (
            b[..., 0] - o[..., 0]
        )

    d1, d2 = cross(q1, q2, p1), cross(q1, q2, p2)
    d3, d4 = cross(p1, p2, q1), cross(p1, p2, q2)
    proper = (d1 * d2 < 0) & (d3 * d4 < 0)

    def on_segment(a, b, c, d):  # c collinear with ab and inside its bounding box
        return (
            (d == 0)
            & (np.minimum(a[..., 0], b[..., 0]) <= c[..., 0])
            & (c[..., 0] <= np.maximum(a[..., 0], b[..., 0]))
            & (np.minimum(a[..., 1], b[..., 1]) <= c[..., 1])
            & (c[..., 1] <= np.maximum(a[..., 1], b[..., 1]))
        )

    touching = (
        on_segment(q1, q2, p1, d1)
        | on_segment(q1, q2, p2, d2)
        | on_segment(p1, p2, q1, d3)
        | on_segment(p1, p2, q2, d4)
    )
    return proper | touching


#: Candidate edge pairs per block of ``is_simple``: bounds its temporaries (a few tens of MB).
_SIMPLE_BLOCK = 1 << 18


def _overlapping_pairs(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sweep on x: (order, reach) with edges sorted by their least x (``order``) and, for the
    p-th of them, the sorted edges p + 1 .. reach[p] - 1 those whose x-interval can meet its own."""
    order = np.argsort(lo, kind="stable")
    reach = np.searchsorted(lo[order], hi[order], side="right")
    return order, np.maximum(reach, np.arange(1, len(lo) + 1))


def is_simple(vertices: np.ndarray) -> bool:
    """True when no two non-adjacent edges of the closed polygon touch or cross.

    A sweep on x keeps only the edge pairs whose x-ranges overlap (sorting: O(M log M), plus
    the overlapping pairs, a few per edge for any reasonable outline), then tests those in
    blocks of at most ``_SIMPLE_BLOCK`` pairs, so memory stays bounded; M <= MAX_VERTICES.
    """
    v = as_vertices(vertices)
    m = len(v)
    a, b = v, np.roll(v, -1, axis=0)
    order, reach = _overlapping_pairs(np.minimum(a[:, 0], b[:, 0]), np.maximum(a[:, 0], b[:, 0]))
    counts = reach - np.arange(1, m + 1)  # candidates after each sorted edge
    ends = np.cumsum(counts)
    start = 0
    while start < m:
        stop = max(
            start + 1, int(np.searchsorted(ends, ends[start] - counts[start] + _SIMPLE_BLOCK, side="right"))
        )
        stop = min(stop, m)
        rows = np.arange(start, stop)
        n = counts[rows]
        p = np.repeat(rows, n)
        q = p + 1 + (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n))
        i, j = order[p], order[q]
        i, j = np.minimum(i, j), np.maximum(i, j)
        keep = (j >= i + 2) & ~((i == 0) & (j == m - 1))  # non-adjacent; first and last share vertex 0
        keep &= np.maximum(np.minimum(a[i, 1], b[i, 1]), np.minimum(a[j, 1], b[j, 1])) <= np.minimum(
            np.maximum(a[i, 1], b[i, 1]), np.maximum(a[j, 1], b[j, 1])
        )  # y-ranges overlap too
        i, j = i[keep], j[keep]
        if len(i) and np.any(_segments_intersect(a[i], b[i], a[j], b[j])):
            return False
        start = stop
    return True


def sample_contour(vertices: np.ndarray, num_points: int) -> tuple[np.ndarray, np.ndarray]:
    """Sample the closed contour at K points equally spaced in arc length (eqs. 33-34).

    The first sample is vertex 0; every sample carries the weight w_k = c_l / K, so that
    ``weights.sum() == c_l`` and ``INT_l f(z) ||dz|| ~ SUM_k w_k f(z_k)``.

    Args:
        vertices: (M, 2) polygon vertices.
        num_points: K >= 3.

    Returns:
        points (K, 2) and weights (K,), float64.
    """
    v = as_vertices(vertices)
    if int(num_points) != num_points or num_points < 3:
        raise ValueError(f"num_points must be an integer >= 3, got {num_points!r}")
    k = int(num_points)
    closed = np.vstack([v, v[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    length = cum[-1]
    if not length > 0:
        raise ValueError("contour has zero length")
    s = np.arange(k) * (length / k)
    idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    frac = np.where(seg[idx] > 0, (s - cum[idx]) / np.where(seg[idx] > 0, seg[idx], 1.0), 0.0)
    points = closed[idx] + frac[:, None] * (closed[idx + 1] - closed[idx])
    weights = np.full(k, length / k)
    return points, weights


def sample_tangents(vertices: np.ndarray, num_points: int) -> np.ndarray:
    """Unit tangent (K, 2) of the edge carrying each sample of ``sample_contour``.

    Used to re-weight samples under a linear map A: the arc length a sample stands for scales by
    ||A t_k||, exactly, since samples lie on straight edges.
    """
    v = as_vertices(vertices)
    k = int(num_points)
    closed = np.vstack([v, v[:1]])
    edges = np.diff(closed, axis=0)
    seg = np.linalg.norm(edges, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.arange(k) * (cum[-1] / k)
    idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    return edges[idx] / np.where(seg[idx] > 0, seg[idx], 1.0)[:, None]


def pairwise_distances(points: np.ndarray) -> np.ndarray:
    """Distances between every two points of a set, inf on the diagonal: (..., N, 2) -> (..., N, N).

    The one implementation of the robots' pair distances (collisions, metrics, observations'
    neighbours, the nearest-neighbour spacing of the experiments)."""
    p = np.asarray(points, dtype=np.float64)
    px, py = p[..., 0], p[..., 1]
    dx = px[..., :, None] - px[..., None, :]
    dy = py[..., :, None] - py[..., None, :]
    d = dx * dx
    d += dy * dy
    np.sqrt(d, out=d)
    n = p.shape[-2]
    d[..., np.arange(n), np.arange(n)] = np.inf
    return d


def contour_centroid(points: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Centroid of the contour, c = INT_l z ||dz|| / c_l (eq. 11). (..., K, 2), (..., K) -> (..., 2)."""
    w = np.asarray(weights, dtype=np.float64)
    return np.sum(np.asarray(points) * w[..., None], axis=-2) / np.sum(w, axis=-1)[..., None]


def _broadcast_vertices(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    v = np.asarray(vertices, dtype=np.float64)
    if v.ndim == 2:
        v = np.broadcast_to(v, points.shape[:-2] + v.shape)
    return v


def _next_vertices(v: np.ndarray) -> np.ndarray:
    """Each vertex's successor, the last one's the first: ``np.roll(v, -1, axis=-2)`` without
    its per-call overhead (the same values)."""
    return np.concatenate([v[..., 1:, :], v[..., :1, :]], axis=-2)


def points_in_polygon(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """n(l, p): True where a point lies strictly inside the polygon (crossing-number rule).

    Args:
        points: (E, N, 2) query points (any leading shape ``...``).
        vertices: (M, 2) shared or (E, M, 2) per world; repeated vertices (padding) are allowed.

    Returns:
        (E, N) bool.
    """
    p = np.asarray(points, dtype=np.float64)
    v = _broadcast_vertices(p, vertices)
    a = v[..., None, :, :]  # (..., 1, M, 2)
    b = _next_vertices(v)[..., None, :, :]
    px, py = p[..., :, None, 0], p[..., :, None, 1]  # (..., N, 1)
    ay, by = a[..., 1], b[..., 1]
    straddle = (ay > py) != (by > py)
    dy = np.where(straddle, by - ay, 1.0)
    x_cross = a[..., 0] + (py - ay) * (b[..., 0] - a[..., 0]) / dy
    crossings = np.sum(straddle & (px < x_cross), axis=-1)
    return (crossings % 2) == 1


def nearest_on_contour(points: np.ndarray, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest point on the closed polygon's boundary and the distance to it.

    Args:
        points: (E, N, 2).
        vertices: (M, 2) or (E, M, 2).

    Returns:
        nearest (E, N, 2) and distance (E, N) >= 0.
    """
    p = np.asarray(points, dtype=np.float64)
    v = _broadcast_vertices(p, vertices)
    a = v[..., None, :, :]
    ab = _next_vertices(v)[..., None, :, :] - a
    ap = p[..., :, None, :] - a  # (..., N, M, 2)
    len2 = np.sum(ab * ab, axis=-1)
    t = np.clip(np.sum(ap * ab, axis=-1) / np.where(len2 > 0, len2, 1.0), 0.0, 1.0)
    proj = a + t[..., None] * ab
    d2 = np.sum((p[..., :, None, :] - proj) ** 2, axis=-1)
    k = np.argmin(d2, axis=-1)
    nearest = np.take_along_axis(proj, k[..., None, None], axis=-2)[..., 0, :]
    dist = np.sqrt(np.take_along_axis(d2, k[..., None], axis=-1)[..., 0])
    return nearest, dist


def signed_distance(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Distance to the contour, negative inside and positive outside. (E, N, 2) -> (E, N)."""
    _, dist = nearest_on_contour(points, vertices)
    inside = points_in_polygon(points, vertices)
    return np.where(inside, -dist, dist)


def _circle_two(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    c = 0.5 * (a + b)
    return c, float(np.linalg.norm(a - c))


def _circle_three(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, float] | None:
    bx, by = b - a
    cx, cy = c - a
    d = 2.0 * (bx * cy - by * cx)
    if abs(d) < 1e-14:
        return None
    ux = (cy * (bx * bx + by * by) - by * (cx * cx + cy * cy)) / d
    uy = (bx * (cx * cx + cy * cy) - cx * (bx * bx + by * by)) / d
    centre = a + np.array([ux, uy])
    return centre, float(np.hypot(ux, uy))


def smallest_enclosing_circle(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Smallest circle enclosing the points (Welzl's algorithm, iterative; section 4's R).

    Called once per shape, not per step. The point order is shuffled with a fixed seed, so the
    result is deterministic.

    Returns:
        centre (2,) and radius R (d = 2R in section 4).
    """
    pts = as_vertices(points, "points") if len(points) >= 3 else np.asarray(points, float)
    pts = pts[np.random.default_rng(0).permutation(len(pts))]
    eps = 1e-9

    def inside(c, r, q):
        return np.linalg.norm(q - c) <= r * (1 + eps) + eps

    centre, radius = pts[0].copy(), 0.0
    for i in range(1, len(pts)):
        if inside(centre, radius, pts[i]):
            continue
        centre, radius = pts[i].copy(), 0.0
        for j in range(i):
            if inside(centre, radius, pts[j]):
                continue
            centre, radius = _circle_two(pts[i], pts[j])
            for k in range(j):
                if inside(centre, radius, pts[k]):
                    continue
                circ = _circle_three(pts[i], pts[j], pts[k])
                if circ is not None:
                    centre, radius = circ
    return centre, radius


def rotation_matrix(theta: np.ndarray | float) -> np.ndarray:
    """R(theta) = [[cos, -sin], [sin, cos]] (eq. 49). (...) -> (..., 2, 2)."""
    t = np.asarray(theta, dtype=np.float64)
    c, s = np.cos(t), np.sin(t)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def pose_to_world(points: np.ndarray, origin: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Shape frame -> world frame: p = R(theta) p~ + o' (inverse of eq. 49).

    Args:
        points: (K, 2) shared or (E, K, 2) in the shape frame.
        origin: (E, 2) frame origins o'.
        theta: (E,) frame angles.

    Returns:
        (E, K, 2) world coordinates.
    """
    rot_t = np.swapaxes(rotation_matrix(theta), -1, -2)  # R^T, (E, 2, 2)
    return np.asarray(points, dtype=np.float64) @ rot_t + np.asarray(origin)[:, None, :]


def world_to_pose(points: np.ndarray, origin: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """World frame -> shape frame: p~ = R(theta)^T (p - o') (eq. 49). (E, N, 2) -> (E, N, 2)."""
    rot = rotation_matrix(theta)
    return (np.asarray(points, dtype=np.float64) - np.asarray(origin)[:, None, :]) @ rot


def compress(points: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Apply the compression matrix diag(a, 1/a) in the shape frame (eq. 62; Theorem 6).

    x' (across the channel) is scaled by a, y' (along it) by b = 1 / a, so areas are preserved.

    Args:
        points: (K, 2) or (E, K, 2) shape-frame points.
        a: (E,) compression ratios, a > 0.

    Returns:
        (E, K, 2).
    """
    a = np.asarray(a, dtype=np.float64)
    scale = np.stack([a, 1.0 / a], axis=-1)[:, None, :]  # (E, 1, 2)
    return np.asarray(points, dtype=np.float64) * scale


def pad_vertices(vertex_list: list[np.ndarray]) -> np.ndarray:
    """Stack polygons of different vertex counts into (S, M_max, 2) by repeating the last vertex.

    Repeated vertices form zero-length edges, which change neither containment nor distances.
    """
    m = max(len(v) for v in vertex_list)
    out = np.empty((len(vertex_list), m, 2))
    for i, v in enumerate(vertex_list):
        out[i, : len(v)] = v
        out[i, len(v) :] = v[-1]
    return out


def unique_vertices(vertices: np.ndarray) -> np.ndarray:
    """Undo ``pad_vertices`` for one polygon (M, 2): drop consecutive and closing repeats."""
    v = np.asarray(vertices, dtype=np.float64)
    if len(v) < 2:
        return v
    keep = np.ones(len(v), dtype=bool)
    keep[1:] = np.any(v[1:] != v[:-1], axis=1)
    v = v[keep]
    if len(v) > 1 and np.all(v[-1] == v[0]):
        v = v[:-1]
    return v
