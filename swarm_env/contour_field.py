"""Contour forces from a tabulated field (``contour_forces="grid"``): F_a and F_r in O(N).

For one contour, the shape attraction (eqs. 8/45) and the shape repulsion (eq. 9, or our
"field" variant) depend only on where the robot is relative to that contour. So each is
tabulated once per contour -- once per shape of a schedule or of ``shape_choices``, shared by
every world and every env holding that contour -- on grids in the contour's own frame, and each
robot's force is then a bicubic interpolation of 4 x 4 nodes: O(N) per step, no K.

What stays exact, and why:
- inside / outside, n(l, p), is the world's point-in-polygon flag, never interpolated; an
  outside robot reads the attraction table and an inside robot the repulsion table, so the
  jump of the force at the contour is not smeared;
- within ``band`` of the contour the discrete K-point sum ripples at the sample spacing h and
  its smooth part bends on the scale of the distance: robots whose interpolation stencil
  reaches into that band (about band + 3 grid spacings from the contour) get the exact sum;
- a robot beyond the coarsest grid gets the exact sum;
- a world whose contour is not a tabulated one gets the exact sum: a contour deformed by the
  channel's contour controller (eq. 62; compression a != 1) or scaled per episode
  (``radius_range``). Re-tabulating costs as much as many thousand exact steps (measured in
  README, "Contour forces: exact or grid"), so the exact sum is the cheaper of the two.

Grids: ``GRID_LEVELS`` nested square grids of ``resolution`` x ``resolution`` nodes, centred on
the contour's bounding box; level 0 covers the box padded by a quarter of its half-extent (at
least 4 nodes), each next level doubles the half-width (and the spacing). A robot reads the
finest level whose domain holds its stencil, Catmull-Rom bicubic over 4 x 4 nodes; where that
cell is not usable it gets the exact sum, never a coarser level's larger error. Nodes are not
computed inside the band, within CORNER_BANDS bands of a vertex turning by more than
SHARP_TURN, or where a coarser level is never read (deep inside the finer one). Every level-0
cell is then checked at its centre and edge midpoints against the exact sum and dropped if it
misses CHECK_FRACTION of the bound there -- the bound taken from the least |F| over the cell,
so that a cell where the field passes near zero is held to the absolute floor. Tables live
in a process-wide cache of ``CACHE_SIZE`` entries keyed by the contour's samples, the variant
and the parameters, and are memoised per world.

The error against the exact sum is measured in ``tests/swarm_env/test_contour_field.py`` and
``benchmarks/contour_field.py`` (README, "Contour forces: exact or grid").
"""

from __future__ import annotations

import hashlib
import weakref
from collections import OrderedDict
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from swarm_env import forces, geometry
from swarm_env.forces import ForceParams

if TYPE_CHECKING:
    from swarm_env.world import World

__all__ = [
    "CONTOUR_FORCE_MODES",
    "DEFAULT_RESOLUTION",
    "MIN_RESOLUTION",
    "GRID_LEVELS",
    "BAND_SPACINGS",
    "FieldTable",
    "ContourTables",
    "build_table",
    "tabulated",
    "clear_cache",
    "check_build",
    "MAX_RESOLUTION",
    "MAX_BUILD_WORK",
    "grid_contour_forces",
]

CONTOUR_FORCE_MODES = ("exact", "grid")
DEFAULT_RESOLUTION = 256
MIN_RESOLUTION = 32
#: Largest ``grid_resolution``: building the convergence scenario's two tables (K = 1132) took
#: 6.9-22.3 s and 137-138 MiB peak RSS at 256, 26.5-97.8 s and 441-457 MiB at 512 (``python
#: benchmarks/grid_build.py 256 512``, one process per resolution, two runs on 2 cores shared
#: with other jobs); issue 22's trial measured 94 s and 1.39 GiB at 1024, 387 s and 5.41 GiB at 2048.
MAX_RESOLUTION = 512
#: Largest resolution^2 * K (grid nodes per level x contour samples) a table build may cost:
#: 512^2 * 4096 (every default K fits at every resolution), about 3.6x the 512 build above.
MAX_BUILD_WORK = 512 * 512 * 4096
GRID_LEVELS = 4
#: Exact sum within BAND_SPACINGS sample spacings (h = c_l / K) of the contour.
BAND_SPACINGS = 4.0
#: ... and within CORNER_BANDS bands of a vertex (the field bends on the scale of the distance
#: to a corner, not to the contour).
CORNER_BANDS = 3.0
CACHE_SIZE = 64
#: The error bound a tabulated force meets: FORCE_RTOL relative to the exact sum, forces below
#: FORCE_FLOOR newtons (1/2000 of the default actuator limit m a_max = 21 N) compared in
#: absolute terms (near a zero of the field no interpolation is relatively accurate).
FORCE_RTOL = 1e-3
FORCE_FLOOR = 1e-2
#: Each level-0 cell is checked at its centre and its edge midpoints against the exact sum and
#: dropped (exact there) if it misses by more than this fraction of the bound.
CHECK_FRACTION = 0.25
#: Vertices turning by more than this (radians) count as corners for CORNER_BANDS.
SHARP_TURN = np.pi / 8

# The Catmull-Rom stencil: the cell between nodes 0 and 1 reads nodes -1..2 on each axis.
_STENCIL = np.arange(-1, 3)


@dataclass(frozen=True)
class FieldTable:
    """One force of one contour, tabulated.

    Attributes:
        lo: (L, 2) position of node (0, 0) of each level, contour frame (m).
        spacing: (L,) node spacing of each level (m).
        values: (L, n, n, 2) the force at node (i, j) = lo + spacing * (i, j), newtons
            (zero where not computed).
        usable: (L, n, n) bool: cell (i, j) -- [i, i + 1] x [j, j + 1] -- has its whole 4 x 4
            stencil computed.
        band: distance from the contour (m) inside which nodes are not computed.
    """

    lo: np.ndarray
    spacing: np.ndarray
    values: np.ndarray
    usable: np.ndarray
    band: float

    @property
    def nbytes(self) -> int:
        return int(self.values.nbytes + self.usable.nbytes)


def check_build(resolution: int, num_contour_points: int) -> None:
    """Refuse a grid whose tables would take more than MAX_BUILD_WORK node-sample pairs to
    build (the exact K-point sums at every node of every level), naming both options."""
    work = int(resolution) ** 2 * int(num_contour_points)
    if work > MAX_BUILD_WORK:
        raise ValueError(
            f"contour_forces='grid' with grid_resolution={resolution} and num_contour_points={num_contour_points} "
            f"needs {work:.3g} node-sample pairs to tabulate, more than MAX_BUILD_WORK = {MAX_BUILD_WORK:.3g} "
            f"(minutes of building): lower grid_resolution to <= {int((MAX_BUILD_WORK / num_contour_points) ** 0.5)} "
            "or num_contour_points, or use contour_forces='exact'"
        )


def _levels(vertices: np.ndarray, resolution: int) -> tuple[np.ndarray, np.ndarray]:
    """(L, 2) lower-left nodes and (L,) spacings of the nested grids around ``vertices``."""
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    centre = 0.5 * (lo + hi)
    half = 0.5 * float(np.max(hi - lo))
    n = resolution
    # level 0: the box padded by a quarter of its half-extent and by 4 spacings
    w0 = 1.25 * half
    w0 = w0 + 4 * (2 * w0 / (n - 1))
    widths = w0 * 2.0 ** np.arange(GRID_LEVELS)
    spacing = 2 * widths / (n - 1)
    return centre[None, :] - widths[:, None], spacing


def _node_mask(sd: np.ndarray, kind: str, band: float, reach: float) -> np.ndarray:
    """Which nodes a table needs: off the band, and on its own side or within a stencil's
    reach of it (an outside robot's stencil may hold inside nodes, and vice versa)."""
    off_band = np.abs(sd) >= band
    if kind == "attraction":
        return off_band & (sd > -reach)
    return off_band & (sd < reach)


def _complete_cells(computed: np.ndarray) -> np.ndarray:
    """(n, n) bool: cell (i, j) whose nodes i-1..i+2 x j-1..j+2 are all computed."""
    n = computed.shape[0]
    out = np.zeros_like(computed)
    c = computed
    rows = c[:-3] & c[1:-2] & c[2:-1] & c[3:]  # (n-3, n): nodes i-1..i+2 for cell i = 1..n-3
    both = rows[:, :-3] & rows[:, 1:-2] & rows[:, 2:-1] & rows[:, 3:]
    out[1 : n - 2, 1 : n - 2] = both
    return out


def _sharp(vertices: np.ndarray) -> np.ndarray:
    """(M,) bool: the vertices where the contour turns by more than SHARP_TURN."""
    a = vertices - np.roll(vertices, 1, axis=0)
    b = np.roll(vertices, -1, axis=0) - vertices
    turn = np.abs(np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.sum(a * b, axis=1)))
    return turn > SHARP_TURN


def _far_from_vertices(
    nodes: np.ndarray, vertices: np.ndarray, radius: float, sharp: np.ndarray
) -> np.ndarray:
    """(G,) bool: farther than ``radius`` from every sharp vertex (a loop over the vertices)."""
    far = np.ones(len(nodes), dtype=bool)
    for v in vertices[sharp]:
        far &= np.sum((nodes - v) ** 2, axis=1) >= radius * radius
    return far


def _sample_distance(lo: np.ndarray, g: float, n: int, points: np.ndarray, reach: float) -> np.ndarray:
    """(n * n,) distance from each node to its nearest contour sample, exact up to ``reach``
    (inf beyond): every sample scans the nodes of the box of half-width ``reach`` round it
    (O(K (reach / g)^2), not O(n^2 K))."""
    r = int(np.ceil(reach / g)) + 1
    offsets = np.arange(-r, r + 1)
    base = np.floor((points - lo) / g).astype(np.int64)  # (K, 2)
    ix = base[:, 0, None, None] + offsets[None, :, None]  # (K, 2r+1, 1)
    iy = base[:, 1, None, None] + offsets[None, None, :]  # (K, 1, 2r+1)
    ix, iy = np.broadcast_arrays(ix, iy)
    valid = (ix >= 0) & (ix < n) & (iy >= 0) & (iy < n)
    dx = lo[0] + g * ix - points[:, 0, None, None]
    dy = lo[1] + g * iy - points[:, 1, None, None]
    d = np.sqrt(dx * dx + dy * dy)
    out = np.full(n * n, np.inf)
    np.minimum.at(out, (ix * n + iy)[valid], d[valid])
    return out


def _inside(nodes: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Point in polygon for many nodes, in chunks ((G, M) temporaries)."""
    out = np.empty(len(nodes), dtype=bool)
    step = max(1, (1 << 20) // max(len(vertices), 1))
    for start in range(0, len(nodes), step):
        out[start : start + step] = geometry.points_in_polygon(nodes[None, start : start + step], vertices)[0]
    return out


def _exact(kind: str, q: np.ndarray, points, weights, params, variant, select: np.ndarray) -> np.ndarray:
    """The exact K-point sum at the selected points ``q`` (G, 2) (zero elsewhere), (G, 2)."""
    if kind == "attraction":  # shape_attraction computes the points flagged outside
        f = forces.shape_attraction(q[None], points, weights, ~select[None], params, variant)
    else:
        f = forces.shape_repulsion(q[None], points, weights, select[None], params, variant)
    return f[0]


_CORNERS = np.array([[0, 0], [1, 0], [0, 1], [1, 1]])


def _edge_points(usable: np.ndarray, axis: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The midpoints of the usable cells' edges across ``axis`` (0: x = node i, y = j + 1/2),
    each once: the node indices (i, j) of each edge and a usable cell holding it with the
    offset t in that cell."""
    step = np.eye(2, dtype=np.int64)[axis]
    i, j = np.nonzero(usable)
    edges = np.zeros_like(usable)
    edges[i, j] = True  # the cell's lower edge along ``axis``
    edges[i + step[0], j + step[1]] = True  # and its upper one
    ei, ej = np.nonzero(edges)
    own = usable[ei, ej]  # the edge is this cell's lower edge, else the cell below's upper one
    cells = np.stack([ei, ej], axis=1) - np.where(own[:, None], 0, step[None, :])
    t = np.full((len(ei), 2), 0.5)
    t[:, axis] = np.where(own, 0.0, 1.0)
    return ei, ej, cells, t


def _checked(table_values, usable, lo, g, kind, points, weights, params, variant) -> np.ndarray:
    """``usable`` without the cells whose interpolation misses the exact sum by more than
    CHECK_FRACTION of the error bound at the cell's centre or edge midpoints (an edge shared by
    two cells is computed once).

    The bound of a cell is FORCE_RTOL times a lower estimate of |F| over the cell (the least
    |F| of its corners and checked points, less the field's spread over them), and at least
    FORCE_FLOOR: a cell across which the field passes near zero (the centre of a symmetric
    shape, the bisector of a corner) gets the absolute floor, and the exact sum where the
    interpolation cannot meet it.
    """
    n = usable.shape[0]
    i, j = np.nonzero(usable)
    centres = (np.stack([i, j], axis=1), np.full((len(i), 2), 0.5))
    x_edges, y_edges = _edge_points(usable, 0), _edge_points(usable, 1)
    cells = np.concatenate([centres[0], x_edges[2], y_edges[2]])
    t = np.concatenate([centres[1], x_edges[3], y_edges[3]])
    at = lo + g * (cells + t)
    exact = _exact(kind, at, points, weights, params, variant, np.ones(len(at), dtype=bool))
    n_nodes = table_values.shape[0]
    approx = _bicubic(table_values.reshape(-1, 2), cells[:, 0] * n_nodes + cells[:, 1], t, n_nodes)
    err = np.linalg.norm(approx - exact, axis=1)
    # back onto the grid: per cell its centre, per node pair its edge
    parts = np.cumsum([0, len(i), len(x_edges[0]), len(y_edges[0])])
    grids = []
    for k, (gi, gj) in enumerate(((i, j), x_edges[:2], y_edges[:2])):
        e, f = np.zeros((n, n)), np.zeros((n, n, 2))
        e[gi, gj], f[gi, gj] = err[parts[k] : parts[k + 1]], exact[parts[k] : parts[k + 1]]
        grids.append((e, f))
    (ec, fc), (ex, fx), (ey, fy) = grids
    errs = np.stack([ec[i, j], ex[i, j], ex[i + 1, j], ey[i, j], ey[i, j + 1]], axis=1)
    checked = np.stack([fc[i, j], fx[i, j], fx[i + 1, j], fy[i, j], fy[i, j + 1]], axis=1)  # (m, 5, 2)
    corners = table_values[i[:, None] + _CORNERS[:, 0], j[:, None] + _CORNERS[:, 1]]  # (m, 4, 2)
    sampled = np.concatenate([checked, corners], axis=1)  # every exact value of the cell
    spread = np.max(np.linalg.norm(sampled - checked[:, :1], axis=-1), axis=1)
    lower = np.min(np.linalg.norm(sampled, axis=-1), axis=1) - spread
    bound = CHECK_FRACTION * FORCE_RTOL * np.maximum(lower, FORCE_FLOOR)
    bad = np.max(errs, axis=1) > bound
    out = usable.copy()
    out[i[bad], j[bad]] = False
    return out


def build_table(
    points: np.ndarray,
    weights: np.ndarray,
    vertices: np.ndarray,
    params: ForceParams,
    kind: str,
    variant: str,
    resolution: int = DEFAULT_RESOLUTION,
) -> FieldTable:
    """Tabulate F_a (``kind="attraction"``, eqs. 8/45) or F_r (``"repulsion"``, eq. 9 or
    "field") of one contour with the exact K-point sums of ``swarm_env.forces``.

    Args:
        points, weights: (K, 2) samples and (K,) arc-length weights, contour frame.
        vertices: (M, 2) the polygon (the side of each node, and its corners).
        params, variant: as for ``forces.shape_attraction`` / ``shape_repulsion``.
        resolution: nodes per axis of each level.
    """
    if kind not in ("attraction", "repulsion"):
        raise ValueError(f"kind must be 'attraction' or 'repulsion', got {kind!r}")
    lo, spacing = _levels(vertices, resolution)
    n = resolution
    h = float(np.sum(weights) / max(np.count_nonzero(weights > 0), 1))
    band = BAND_SPACINGS * h
    grid = np.arange(n, dtype=np.float64)
    values = np.zeros((GRID_LEVELS, n, n, 2))
    usable = np.zeros((GRID_LEVELS, n, n), dtype=bool)
    for level in range(GRID_LEVELS):  # a handful of levels, each computed batched
        g = spacing[level]
        xs, ys = lo[level, 0] + g * grid, lo[level, 1] + g * grid
        nodes = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
        need = np.ones(len(nodes), dtype=bool)
        if level > 0:  # a robot inside the finer level never reads this one (see ContourTables.lookup)
            f_lo, f_hi = lo[level - 1], lo[level - 1] + spacing[level - 1] * (n - 1)
            deep = np.all((nodes > f_lo + 3 * g) & (nodes < f_hi - 3 * g), axis=1)
            need &= ~deep
        reach = 3.0 * g
        dist = _sample_distance(lo[level], g, n, points, max(band, reach))
        sd = np.where(_inside(nodes, vertices), -dist, dist)  # signed, to the nearest sample
        computed = need & _node_mask(sd, kind, band, reach)
        computed &= _far_from_vertices(nodes, vertices, CORNER_BANDS * band, _sharp(vertices))
        values[level] = _exact(kind, nodes, points, weights, params, variant, computed).reshape(n, n, 2)
        usable[level] = _complete_cells(computed.reshape(n, n))
        if level == 0:  # the contour lies inside level 0 only
            usable[0] = _checked(values[0], usable[0], lo[0], g, kind, points, weights, params, variant)
    return FieldTable(lo=lo, spacing=spacing, values=values, usable=usable, band=band)


_CACHE: OrderedDict[tuple, FieldTable] = OrderedDict()


def _digest(*arrays: np.ndarray) -> str:
    h = hashlib.blake2b(digest_size=16)
    for a in arrays:
        a = np.ascontiguousarray(a, dtype=np.float64)
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def tabulated(
    points: np.ndarray,
    weights: np.ndarray,
    vertices: np.ndarray,
    params: ForceParams,
    kind: str,
    variant: str,
    resolution: int = DEFAULT_RESOLUTION,
) -> FieldTable:
    """``build_table`` through the process-wide cache (same contour, variant, parameters and
    resolution -> the same table object)."""
    key = (_digest(points, weights, vertices), kind, variant, params, int(resolution))
    table = _CACHE.get(key)
    if table is None:
        table = build_table(points, weights, vertices, params, kind, variant, resolution)
        _CACHE[key] = table
        while len(_CACHE) > CACHE_SIZE:
            _CACHE.popitem(last=False)
    else:
        _CACHE.move_to_end(key)
    return table


def clear_cache() -> None:
    """Forget every tabulated field (they are rebuilt on demand)."""
    _CACHE.clear()
    _WORLD_TABLES.clear()


def _catmull_rom(t: np.ndarray) -> np.ndarray:
    """(...) -> (..., 4) weights of nodes -1, 0, 1, 2 at offsets t in [0, 1]."""
    t2, t3 = t * t, t * t * t
    return 0.5 * np.stack([-t3 + 2 * t2 - t, 3 * t3 - 5 * t2 + 2, -3 * t3 + 4 * t2 + t, t3 - t2], axis=-1)


def _bicubic(flat_values: np.ndarray, base: np.ndarray, t: np.ndarray, n: int) -> np.ndarray:
    """Catmull-Rom bicubic at offsets t (m, 2) in the cells whose node (i, j) is at flat index
    ``base`` (m,) of ``flat_values`` (rows of n nodes, 2 components): one gather of 16 nodes."""
    wt = _catmull_rom(t)  # (m, 2, 4): x and y weights at once
    w = (wt[:, 0, :, None] * wt[:, 1, None, :]).reshape(len(t), 16)
    offsets = (_STENCIL[:, None] * n + _STENCIL[None, :]).reshape(16)
    return np.einsum("mk,mkc->mc", w, flat_values[base[:, None] + offsets])


@dataclass(frozen=True)
class ContourTables:
    """F_a and F_r of one contour, stacked for one batched lookup: index 0 is the attraction
    table, 1 the repulsion table (both on the same grids)."""

    lo: np.ndarray  # (L, 2)
    spacing: np.ndarray  # (L,)
    values: np.ndarray  # (2, L, n, n, 2)
    usable: np.ndarray  # (2, L, n, n)
    centre: np.ndarray  # (2,) centre of the nested grids
    inner: float  # half-width of level 0's usable cells: |q - centre|_inf < inner * 2**level

    @classmethod
    def of(cls, attraction: FieldTable, repulsion: FieldTable) -> ContourTables:
        n = attraction.values.shape[1]
        g0 = float(attraction.spacing[0])
        centre = attraction.lo[0] + 0.5 * g0 * (n - 1)
        return cls(
            lo=attraction.lo,
            spacing=attraction.spacing,
            values=np.stack([attraction.values, repulsion.values]),
            usable=np.stack([attraction.usable, repulsion.usable]),
            centre=centre,
            inner=0.5 * g0 * (n - 1) - g0,
        )

    def lookup(self, q: np.ndarray, inside: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forces (n, 2) at contour-frame points q (n, 2): attraction where ``inside`` is False,
        repulsion where True; and ok (n,): False where the exact sum is needed.

        Each point reads the finest level whose domain holds its whole stencil (found from
        its distance to the centre), and only that one: where that level's cell is not usable
        (near the contour, a sharp corner, a failed check) or the point is beyond the coarsest
        grid, it needs the exact sum, never a coarser level's larger error. The 16 nodes come
        from one flat gather (this runs every step)."""
        L, n = self.values.shape[1], self.values.shape[2]
        d = q - self.centre
        reach = np.maximum(np.abs(d[:, 0]), np.abs(d[:, 1])) * (1.0 / self.inner)
        _, exponent = np.frexp(reach)  # reach < 2**exponent: the finest level that holds q
        level = np.clip(exponent, 0, L - 1)
        u = (q - self.lo[level]) / self.spacing[level][:, None]
        cell = np.floor(u).astype(np.int64)
        t = u - cell
        # a point past the coarsest grid (or on a level's edge, by rounding) is clamped into
        # a cell that is not its own: marked not ok, so it gets the exact sum
        clamped = np.clip(cell, 1, n - 3)
        base = ((inside.astype(np.int64) * L + level) * n + clamped[:, 0]) * n + clamped[:, 1]
        ok = self.usable.reshape(-1)[base] & np.all(clamped == cell, axis=1) & (exponent <= L - 1)
        out = _bicubic(self.values.reshape(-1, 2), base, t, n)
        out[~ok] = 0.0
        return out, ok


_WORLD_TABLES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _tables(
    world: World,
    shape: int,
    params: ForceParams,
    attraction: Literal["basic", "modified"],
    repulsion: Literal["paper", "field"],
    resolution: int,
) -> ContourTables:
    """The two tables of one of ``world``'s shapes, memoised per world (no hashing per step)."""
    memo = _WORLD_TABLES.setdefault(world, {})
    key = (shape, params, attraction, repulsion, resolution)
    if key not in memo:
        m = int(world.shape_vertex_counts[shape])
        contour = (world.shape_points[shape], world.shape_weights[shape], world.shape_vertices[shape, :m])
        memo[key] = ContourTables.of(
            tabulated(*contour, params, "attraction", attraction, resolution),
            tabulated(*contour, params, "repulsion", repulsion, resolution),
        )
    return memo[key]


def grid_contour_forces(
    world: World,
    params: ForceParams,
    attraction: Literal["basic", "modified"],
    repulsion: Literal["paper", "field"],
    resolution: int,
) -> tuple[np.ndarray, np.ndarray]:
    """F_a (eqs. 8/45) and F_r (eq. 9 / "field") of every robot, (E, N, 2) each, from the
    tabulated fields where they meet the error bound and from the exact sums elsewhere.

    A world's contour is tabulated when it is one of the world's shapes at its own size and
    undeformed (scale 1, compression a = 1); the table is evaluated in the target frame,
    q = R(theta)^T (p - o') (eq. 49), and the force turned back into the world frame.
    """
    pos, inside = world.positions, world.inside
    E, N, _ = pos.shape
    att, rep = np.zeros((E, N, 2)), np.zeros((E, N, 2))
    exact = np.ones((E, N), dtype=bool)
    s = world.shape_index
    tabulable = (world.compression == 1.0) & (world.shape_scale == 1.0)
    for shape in np.unique(s[tabulable]):  # one group per distinct shape (a few), batched
        worlds = np.nonzero(tabulable & (s == shape))[0]
        tables = _tables(world, int(shape), params, attraction, repulsion, resolution)
        sel = slice(None) if len(worlds) == E else worlds
        c, sn = np.cos(world.theta[sel])[:, None], np.sin(world.theta[sel])[:, None]
        d = pos[sel] - world.origin[sel][:, None, :]
        q = np.empty_like(d)  # R(theta)^T (p - o'), eq. 49
        q[..., 0] = c * d[..., 0] + sn * d[..., 1]
        q[..., 1] = c * d[..., 1] - sn * d[..., 0]
        flags = inside[sel]
        f, ok = tables.lookup(q.reshape(-1, 2), flags.reshape(-1))
        f = f.reshape(len(worlds), N, 2)
        turned = np.empty_like(f)  # back into the world frame: R(theta) f
        turned[..., 0] = c * f[..., 0] - sn * f[..., 1]
        turned[..., 1] = sn * f[..., 0] + c * f[..., 1]
        f = turned
        ok = ok.reshape(len(worlds), N)
        att[sel] = np.where((ok & ~flags)[..., None], f, 0.0)
        rep[sel] = np.where((ok & flags)[..., None], f, 0.0)
        exact[sel] = ~ok
    if exact.any():  # the exact K-point sums, only for the robots the tables do not serve
        points, weights = world.contour_points, world.contour_weights
        if (exact & ~inside).any():
            att += forces.shape_attraction(pos, points, weights, inside | ~exact, params, attraction)
        if (exact & inside).any():
            rep += forces.shape_repulsion(pos, points, weights, inside & exact, params, repulsion)
    return att, rep
