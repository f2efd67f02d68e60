"""Pair interactions in O(N): a uniform-grid cell list over E batched worlds, in numpy.

The robots' pair interactions -- member repulsion (eqs. 10 and 38), robot-robot collisions,
the k-nearest-neighbour observation block, the minimum-separation and uniformity metrics --
all reduce to "every pair closer than r". Above ``DENSE_MAX_ROBOTS`` robots per world they go
through ``CellList``; at or below it the dense (E, N, N) arrays are cheaper and stay the
reference (``geometry.pairwise_distances``, ``forces.member_repulsion(method="dense")``).

How the cell list works: each world's robots are binned into square cells of side h (keyed
by world, cell row and cell column, sorted once with a stable sort, so robots of one cell
are in index order, and the cells of one row are contiguous); a query of radius r visits,
for each robot, the 2 ceil(r / h) + 1 rows of cells round it (ceil(r / h) + 1 for each pair
once), each row one contiguous range of robots as wide as the disc of radius r allows, and
keeps the candidates with ||p_i - p_j|| <= r. The Python loop runs over those rows and over
blocks of at most ``MAX_PAIRS`` candidate pairs (which bound the temporaries); never over
robots. Memory is O(N n_r), n_r the robots within r of one robot, and no (E, N, N) array is
built. Member repulsion uses h = r_c / 4, the neighbour query h = R_obs.

Distances are computed as in ``geometry.pairwise_distances`` (dx = x_i - x_j, dx^2 + dy^2,
then the square root), so every pair distance is bit for bit the dense one and the cell-list
neighbour observations equal the dense path's exactly (same k nearest, same order, ties
broken by the lower robot index in both).

| name                   | what                                                               |
|------------------------|--------------------------------------------------------------------|
| DENSE_MAX_ROBOTS       | the switch: N above it takes the cell list (measured, see below)   |
| MEMBER_TOLERANCE       | eq. 10's truncation: pairs with e^(-beta_m (r - d_t)) < 1e-6 drop |
| member_cutoff          | r_c = d_t + ln(1 / tolerance) / beta_m                             |
| CellList               | the structure: ``pairs(radius)`` blocks of (i, j, dx, dy, d)       |
| member_repulsion_cells | eqs. 10 / 38 summed over the pairs within r_c                      |
| nearest_distances      | each robot's exact nearest-neighbour distance among a subset       |
| PairSummary            | the cell list's per-step pairs: collisions, min separation, k nearest |
| PairView / step_pairs  | the step's pairs object, dense or cells (chosen here, only here)   |
| pairs_within           | (e, i, j, d) of every pair closer than a distance, either path     |
| shared_distances       | the dense (E, N, N) distances, one pass per distinct positions     |

The switch (``DENSE_MAX_ROBOTS = 256``) is where the cell list's step (its build, the queries
and the bookkeeping) became cheaper than the dense arrays in ``benchmarks/scale.py``'s
measurements (README, "Large swarms").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from swarm_env.geometry import pairwise_distances

__all__ = [
    "DENSE_MAX_ROBOTS",
    "MEMBER_TOLERANCE",
    "MAX_PAIRS",
    "member_cutoff",
    "uses_cells",
    "CellList",
    "Pairs",
    "member_repulsion_cells",
    "nearest_distances",
    "PairSummary",
    "PairView",
    "PairMethod",
    "pair_method",
    "step_pairs",
    "pairs_within",
    "shared_distances",
]

DENSE_MAX_ROBOTS = 256
"""Worlds of at most this many robots use the dense (E, N, N) pair arrays; more use the cell list."""

MEMBER_TOLERANCE = 1e-6
"""Eq. 10 / 38 truncation: a pair farther than r_c, where k_m e^(-beta_m (r - d_t)) < 1e-6 k_m,
is dropped. The dropped sum over a swarm of density rho is at most
2 pi rho k_m tol (r_c / beta_m + 1 / beta_m^2) in norm (tested against the dense sum)."""

MAX_PAIRS = 1 << 21
"""Candidate pairs per block: bounds the cell list's temporaries (about 100 MB at most)."""


def uses_cells(num_robots: int) -> bool:
    """True when a world of ``num_robots`` robots takes the cell list (N > DENSE_MAX_ROBOTS)."""
    return int(num_robots) > DENSE_MAX_ROBOTS


PairMethod = Literal["dense", "cells"]


def pair_method(num_robots: int) -> PairMethod:
    """ "cells" above ``DENSE_MAX_ROBOTS`` robots per world, else "dense": the one switch."""
    return "cells" if uses_cells(num_robots) else "dense"


def member_cutoff(beta_m: float, diameter: float = 0.0, tolerance: float = MEMBER_TOLERANCE) -> float:
    """r_c (m) beyond which one pair's eq. 10 / 38 term is below ``tolerance`` k_m:
    e^(-beta_m (r_c - d_t)) = tolerance, so r_c = d_t + ln(1 / tolerance) / beta_m.

    With the section 5.1 value beta_m = 0.05 and d_t = 0 that is 276 m.
    """
    if not (0.0 < tolerance < 1.0):
        raise ValueError(f"tolerance must be in (0, 1), got {tolerance!r}")
    if not (math.isfinite(beta_m) and beta_m > 0):
        raise ValueError(f"beta_m must be finite and > 0, got {beta_m!r}")
    return float(diameter) + math.log(1.0 / tolerance) / float(beta_m)


@dataclass(frozen=True)
class Pairs:
    """One block of pairs as *slots* of the cell list's sorted order (``CellList.sorted[i]`` is
    the flat robot index e N + n): ``i`` the query robot, ``j`` its partner, dx = x_i - x_j,
    dy = y_i - y_j and d = ||p_i - p_j||, each (P,). With ``half=False`` the block holds every
    partner of each of its query robots, in increasing ``i``."""

    i: np.ndarray
    j: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    d: np.ndarray


class CellList:
    """E worlds of N robots binned into square cells of side ``cell_size`` (m).

    Args:
        positions: (E, N, 2) float64.
        cell_size: h > 0 (m). A query of radius r visits ceil(r / h) rings of cells; h near
            r / 2 wastes few candidates at few offsets.
        members: optional (E, N) bool: bin only these robots (the others are in no pair).

    Attributes:
        sorted: (M,) flat robot index (e N + n) of each slot; robots sorted by world, cell
            and index. ``slot_of`` (E N,) the inverse (-1 for robots not binned).
    """

    def __init__(self, positions: np.ndarray, cell_size: float, members: np.ndarray | None = None) -> None:
        p = np.asarray(positions, dtype=np.float64)
        if p.ndim != 3 or p.shape[-1] != 2:
            raise ValueError(f"positions must have shape (E, N, 2), got {p.shape}")
        if not (math.isfinite(cell_size) and cell_size > 0):
            raise ValueError(f"cell_size must be finite and > 0, got {cell_size!r}")
        E, N, _ = p.shape
        self.E, self.N, self.h = E, N, float(cell_size)
        x = p[..., 0].reshape(-1)
        y = p[..., 1].reshape(-1)
        flat = np.arange(E * N)
        if members is not None:
            flat = flat[np.asarray(members, dtype=bool).reshape(-1)]
        self.slot_of = np.full(E * N, -1, dtype=np.int64)
        if len(flat) == 0:
            self.width = self.height = 1
            self.sorted = flat
            self.xs = self.ys = np.zeros(0)
            self.cx = self.cy = self.world_sorted = self.cell_of = np.zeros(0, dtype=np.int64)
            self.cell_keys = self.cell_start = self.cell_count = np.zeros(0, dtype=np.int64)
            return
        world = flat // N
        xs, ys = x[flat], y[flat]
        if members is None:
            lo_x, lo_y = p[..., 0].min(axis=1), p[..., 1].min(axis=1)
        else:
            lo_x, lo_y = np.full(E, np.inf), np.full(E, np.inf)
            np.minimum.at(lo_x, world, xs)
            np.minimum.at(lo_y, world, ys)
        cx = np.floor((xs - lo_x[world]) / self.h).astype(np.int64)
        cy = np.floor((ys - lo_y[world]) / self.h).astype(np.int64)
        self.width, self.height = int(cx.max()) + 1, int(cy.max()) + 1
        if E * self.height * self.width >= 2**62:
            raise ValueError(
                f"robots spread over {self.width} x {self.height} cells of {self.h:g} m: too many to key; "
                "use a larger cell size"
            )
        key = (world * self.height + cy) * self.width + cx
        order = np.argsort(key, kind="stable")  # by cell, robots of one cell in index order
        skey = key[order]
        self.sorted = flat[order]
        self.slot_of[self.sorted] = np.arange(len(flat))
        self.xs, self.ys = xs[order], ys[order]
        self.cx, self.cy = cx[order], cy[order]
        self.world_sorted = world[order]
        starts = np.flatnonzero(np.r_[True, skey[1:] != skey[:-1]])
        self.cell_keys = skey[starts]
        self.cell_start = starts
        self.cell_count = np.diff(np.r_[starts, len(skey)])
        self.cell_of = np.repeat(np.arange(len(starts)), self.cell_count)  # slot -> cell

    def _rows(self, radius: float, half: bool) -> list[tuple[int, int]]:
        """(dy, reach) per row of cells a query of ``radius`` visits: ``reach`` cells either
        side whose nearest points can be within r (rows dy >= 0 only with ``half``)."""
        m = int(math.ceil(radius / self.h))
        out = []
        for dy in range(0 if half else -m, m + 1):
            gap = max(abs(dy) - 1, 0) * self.h
            out.append((dy, int(math.ceil(math.sqrt(max(radius * radius - gap * gap, 0.0)) / self.h))))
        return out

    def _blocks(self, slots: np.ndarray, per: np.ndarray) -> list[int]:
        """Boundaries (into ``slots``) of blocks of about ``MAX_PAIRS`` candidates, that split a
        world only where its own running count of candidates crosses a multiple of
        ``MAX_PAIRS``: a world's blocks, and so the order in which its forces are summed, do not
        depend on the other worlds batched with it (bit-for-bit parity of E = 1 and E > 1)."""
        before = np.cumsum(per) - per  # candidates before each query robot
        world = self.world_sorted[slots]
        starts = np.r_[True, world[1:] != world[:-1]]
        base = np.maximum.accumulate(np.where(starts, before, 0))  # the world's first robot's count
        rel = (before - base) // MAX_PAIRS
        cut = np.r_[False, (rel[1:] != rel[:-1]) & ~starts[1:]]  # within a world: its own multiples
        group = before // MAX_PAIRS
        ws = np.flatnonzero(starts)
        cut[ws[1:][group[ws[1:]] != group[ws[:-1]]]] = True  # whole worlds start a new block
        cut[0] = True
        return [*np.flatnonzero(cut).tolist(), len(slots)]

    def pairs(self, radius: float, *, half: bool = True, query: np.ndarray | None = None):
        """Yield ``Pairs`` blocks of every pair within ``radius`` (d <= radius) in each world.

        Robots are sorted by (world, cell row, cell column, index), so the candidates of one
        row of cells form one contiguous range of slots: a query visits (2 m + 1) ranges per
        robot (m + 1 with ``half``), m = ceil(r / h), each as wide as the disc of radius r
        allows in that row.

        Args:
            radius: r (m).
            half: True: each unordered pair once; False: both (i, j) and (j, i), so that every
                query robot sees all its neighbours (a block holds whole query robots).
            query: with ``half=False``, optional increasing slots of the query robots.
        """
        if len(self.sorted) == 0:
            return
        if half and query is not None:
            raise ValueError("query robots need half=False")
        slots = np.arange(len(self.sorted)) if query is None else np.asarray(query, dtype=np.int64)
        rows = self._rows(float(radius), half)
        cols = len(rows) + (0 if half else 1)  # the own row is split round the robot itself
        first = np.empty((len(slots), cols), dtype=np.int64)  # robot-major partner ranges
        count = np.empty((len(slots), cols), dtype=np.int64)
        bound = np.r_[self.cell_start, len(self.sorted)]  # slot range of cells [a, b): bound[a], bound[b]
        keys = self.cell_keys
        cx, cy = self.cx[slots], self.cy[slots]
        base = self.world_sorted[slots] * self.height
        o = 0
        for row_dy, reach in rows:
            ty = cy + row_dy
            ok = (ty >= 0) & (ty < self.height)
            row = (base + ty) * self.width
            hi_cell = np.searchsorted(keys, row + np.minimum(cx + reach, self.width - 1), side="right")
            if row_dy == 0:
                if half:  # the later robots of this row: own cell after the robot, cells to the right
                    first[:, o], count[:, o] = slots + 1, bound[hi_cell] - slots - 1
                    o += 1
                    continue
                lo_cell = np.searchsorted(keys, row + np.maximum(cx - reach, 0), side="left")
                first[:, o], count[:, o] = bound[lo_cell], slots - bound[lo_cell]
                first[:, o + 1], count[:, o + 1] = slots + 1, bound[hi_cell] - slots - 1
                o += 2
                continue
            lo_cell = np.searchsorted(keys, row + np.maximum(cx - reach, 0), side="left")
            first[:, o] = bound[lo_cell]
            count[:, o] = np.where(ok, bound[hi_cell] - bound[lo_cell], 0)
            o += 1
        per = count.sum(axis=1)
        if per.sum() == 0:
            return
        bounds = self._blocks(slots, per)
        r2 = float(radius) ** 2
        xs, ys = self.xs, self.ys
        for b0, b1 in zip(bounds[:-1], bounds[1:], strict=True):
            n = count[b0:b1].reshape(-1)
            tot = int(n.sum())
            if tot == 0:
                continue
            q = slots[b0:b1]
            qs = np.repeat(q, per[b0:b1])
            ps = np.repeat(first[b0:b1].reshape(-1) - (np.cumsum(n) - n), n)
            ps += np.arange(tot)
            dx = np.repeat(xs[q], per[b0:b1])
            dx -= xs[ps]
            dy = np.repeat(ys[q], per[b0:b1])
            dy -= ys[ps]
            d = dx * dx
            d += dy * dy
            keep = np.flatnonzero(d <= r2)
            qs, ps, dx, dy, d = qs[keep], ps[keep], dx[keep], dy[keep], d[keep]
            np.sqrt(d, out=d)
            far = d > radius  # rounding between d^2 <= r^2 and d <= r: compare as the dense path
            if far.any():
                near = ~far
                qs, ps, dx, dy, d = qs[near], ps[near], dx[near], dy[near], d[near]
            yield Pairs(qs, ps, dx, dy, d)


def _check_positions(positions: np.ndarray) -> np.ndarray:
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 3 or p.shape[-1] != 2:
        raise ValueError(f"positions must have shape (E, N, 2), got {p.shape}")
    return p


def member_repulsion_cells(
    positions: np.ndarray,
    k_m: float,
    beta_m: float,
    diameter: float = 0.0,
    tolerance: float = MEMBER_TOLERANCE,
    members: np.ndarray | None = None,
) -> np.ndarray:
    """Eq. 10 (d_t = 0) / eq. 38 summed over the pairs within r_c = ``member_cutoff``, (E, N, 2).

    F_m,i = k_m SUM_{j != i, ||p_i - p_j|| <= r_c} unit(p_i - p_j) e^(-beta_m (||p_i - p_j|| - d_t));
    coincident robots contribute zero, as in the dense sum. ``members`` (E, N) bool: only these
    robots exert and feel the force (the others get zero).
    """
    p = _check_positions(positions)
    E, N, _ = p.shape
    r_c = member_cutoff(beta_m, diameter, tolerance)
    # r_c spans many robots: narrow rows waste few candidates
    cells = CellList(p, cell_size=0.25 * r_c, members=members)
    M = len(cells.sorted)
    fx_s, fy_s = np.zeros(M), np.zeros(M)
    for pr in cells.pairs(r_c, half=True):
        c = pr.d - diameter
        c *= -beta_m
        np.exp(c, out=c)
        c *= k_m
        with np.errstate(divide="ignore", invalid="ignore"):
            c /= pr.d
        c[pr.d == 0] = 0.0  # coincident robots: no direction, no force
        fx, fy = c * pr.dx, c * pr.dy  # on i; -f on j
        fx_s += np.bincount(pr.i, fx, M) - np.bincount(pr.j, fx, M)
        fy_s += np.bincount(pr.i, fy, M) - np.bincount(pr.j, fy, M)
    out = np.zeros((E * N, 2))
    out[cells.sorted, 0] = fx_s
    out[cells.sorted, 1] = fy_s
    return out.reshape(E, N, 2)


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


def _order(q: np.ndarray, d: np.ndarray, j: np.ndarray) -> np.ndarray:
    """The permutation sorting pairs by (q, d, j) lexicographically, exactly, as ``np.lexsort((j,
    d, q))`` does but faster: one unstable sort of the key q (max d + 1) + d (monotone in d for
    a fixed q, so only equal keys can be out of order), then an exact lexsort of just the
    groups where two neighbours tie or came out of order (rare)."""
    if len(q) == 0:
        return np.zeros(0, dtype=np.int64)
    span = float(d.max()) + 1.0
    order = np.argsort(q * span + d)
    qs, ds, js = q[order], d[order], j[order]
    same = qs[1:] == qs[:-1]
    bad = same & ((ds[1:] < ds[:-1]) | ((ds[1:] == ds[:-1]) & (js[1:] < js[:-1])))
    if bad.any():
        sub = np.flatnonzero(np.isin(qs, qs[1:][bad]))  # whole groups, contiguous in ``order``
        order[sub] = order[sub][np.lexsort((js[sub], ds[sub], qs[sub]))]
    return order


def _rank_within(group: np.ndarray) -> np.ndarray:
    """For a sorted group array, the position of each entry within its group (0, 1, ...)."""
    n = len(group)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    starts = np.flatnonzero(np.r_[True, group[1:] != group[:-1]])
    first = np.repeat(starts, np.diff(np.r_[starts, n]))
    return np.arange(n) - first


def nearest_distances(
    positions: np.ndarray, members: np.ndarray | None = None, start: float = 1.0
) -> np.ndarray:
    """Each member robot's distance to its nearest other member in its world, (E, N); inf for
    non-members and for a member alone. Exact: radius-r queries, r doubling from ``start``
    (m), each for the robots not yet resolved (a neighbour found within r is the nearest).
    """
    p = _check_positions(positions)
    E, N, _ = p.shape
    mem = np.ones((E, N), dtype=bool) if members is None else np.asarray(members, dtype=bool)
    out = np.full(E * N, np.inf)
    if E * N == 0:
        return out.reshape(E, N)
    world_count = mem.sum(axis=1)
    pending = (mem & (world_count >= 2)[:, None]).reshape(-1)
    span = np.ptp(p.reshape(-1, 2), axis=0)
    limit = max(float(np.hypot(*span)), 1e-300)
    r = float(start)
    while pending.any():
        cells = CellList(p, cell_size=0.5 * r, members=mem)
        query = np.sort(cells.slot_of[pending])
        best = np.full(E * N, np.inf)
        for pr in cells.pairs(r, half=False, query=query):
            np.minimum.at(best, cells.sorted[pr.i], pr.d)
        found = pending & np.isfinite(best)
        out[found] = best[found]
        pending &= ~found
        if r > limit:
            break
        r *= 2.0
    return out.reshape(E, N)


class PairSummary:
    """The per-step pair quantities the env reads, from one cell-list query of radius
    max(sensing radius, collision distance), without any (E, N, N) array.

    Attributes:
        collision_counts: (E, N) int64, robots closer than the collision distance to each.
        collision_keys: sorted int64 keys (e N + i) N + j, i < j, of the colliding pairs.
        min_separation: (E,) the smallest pair distance of each world (inf with one robot).
        neighbour_index, neighbour_valid: (E, N, k) the k nearest within the sensing radius
            (``nearest_k``), or None when k = 0.
    """

    def __init__(
        self,
        positions: np.ndarray,
        collision_distance: float,
        sensing_radius: float,
        num_neighbours: int,
        members: np.ndarray | None = None,
    ) -> None:
        p = _check_positions(positions)
        E, N, _ = p.shape
        self.E, self.N = E, N
        radius = max(float(sensing_radius), float(collision_distance))
        # a few robots within R_obs: whole cells, 9 offsets
        cells = CellList(p, cell_size=radius, members=members)
        counts = np.zeros(E * N, dtype=np.int64)
        keys, minimum = [], np.full(E, np.inf)
        k = int(num_neighbours)
        idx = np.zeros((E * N, k), dtype=np.int64)
        valid = np.zeros((E * N, k), dtype=bool)
        for pr in cells.pairs(radius, half=False):  # ordered pairs: each robot sees them all
            i, j = cells.sorted[pr.i], cells.sorted[pr.j]
            hit = pr.d < collision_distance
            if hit.any():
                counts += np.bincount(i[hit], minlength=E * N)
                a, b = i[hit], j[hit]
                lower = a < b
                keys.append(a[lower] * N + b[lower] % N)
            if len(pr.d):
                np.minimum.at(minimum, cells.world_sorted[pr.i], pr.d)
            if k:
                order = _order(pr.i, pr.d, j)
                i, j, d = i[order], j[order], pr.d[order]
                rank = _rank_within(i)
                keep = (rank < k) & (d <= sensing_radius)
                idx[i[keep], rank[keep]] = j[keep] % N
                valid[i[keep], rank[keep]] = True
        lonely = ~np.isfinite(minimum) & (N > 1)
        if lonely.any():  # no pair within the radius: the exact nearest pair, farther away
            mem = None if members is None else np.asarray(members, dtype=bool)[lonely]
            nn = nearest_distances(p[lonely], mem, start=2.0 * radius)
            minimum[lonely] = nn.min(axis=1)
        self.collision_counts = counts.reshape(E, N)
        self.collision_keys = np.sort(np.concatenate(keys)) if keys else np.zeros(0, dtype=np.int64)
        self.min_separation = minimum
        self.neighbour_index = idx.reshape(E, N, k) if k else None
        self.neighbour_valid = valid.reshape(E, N, k) if k else None


def _check_distance(distance: float) -> None:
    if not (
        isinstance(distance, (int, float, np.floating, np.integer))
        and math.isfinite(distance)
        and distance > 0
    ):
        raise ValueError(f"distance must be finite and > 0, got {distance!r}")


def _upper_keys(close: np.ndarray) -> np.ndarray:
    """Sorted keys (e N + i) N + j, i < j, of the True entries of a symmetric (E, N, N) mask."""
    N = close.shape[-1]
    return np.flatnonzero(close & np.triu(np.ones((N, N), dtype=bool), k=1))


def pairs_within(
    positions: np.ndarray,
    distance: float,
    method: PairMethod | None = None,
    members: np.ndarray | None = None,
):
    """Every pair of robots of one world closer than ``distance`` (d < distance), each once.

    Returns (e, i, j, d), each (P,): world, robot i < robot j, their distance (bit for bit
    ``geometry.pairwise_distances``), sorted by (e, i, j); the same on both paths. ``method``
    None chooses by N (``pair_method``); "dense" builds the (E, N, N) distances, "cells" a
    cell list of side ``distance`` (no (E, N, N) array). ``members`` (E, N) bool: pairs of
    these robots only.
    """
    p = _check_positions(positions)
    E, N, _ = p.shape
    _check_distance(distance)
    if (method or pair_method(N)) == "dense":
        d = _masked(shared_distances(p), members)
        return _split_keys(_upper_keys(d < distance), N, d)
    cells = CellList(p, cell_size=float(distance), members=members)
    keys, dists = [], []
    for pr in cells.pairs(float(distance), half=True):
        hit = pr.d < distance
        a, b = cells.sorted[pr.i[hit]], cells.sorted[pr.j[hit]]
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        keys.append(lo * N + hi % N)
        dists.append(pr.d[hit])
    if not keys:
        z = np.zeros(0, dtype=np.int64)
        return z, z, z, np.zeros(0)
    key, d = np.concatenate(keys), np.concatenate(dists)
    order = np.argsort(key, kind="stable")
    key, d = key[order], d[order]
    return key // (N * N), key // N % N, key % N, d


def _masked(d: np.ndarray, members: np.ndarray | None) -> np.ndarray:
    """(E, N, N) distances with inf for every pair not of two ``members`` (None: all are)."""
    if members is None:
        return d
    m = np.asarray(members, dtype=bool)
    return np.where(m[:, :, None] & m[:, None, :], d, np.inf)


_LAST_PASS: tuple[np.ndarray, np.ndarray] | None = None  # (positions copy, their distances)


def shared_distances(positions: np.ndarray) -> np.ndarray:
    """(E, N, N) ``geometry.pairwise_distances(positions)``, read-only: the step's one dense
    pair pass. The last positions' distances are kept, so the world's contact pass, the step's
    ``PairView`` and anything else that asks for the same positions (equal values, whatever
    array holds them) share one computation; other positions replace them. Comparing the
    positions is O(E N), the pass O(E N^2)."""
    global _LAST_PASS
    last = _LAST_PASS
    if last is not None and last[0].shape == positions.shape and np.array_equal(last[0], positions):
        return last[1]
    d = pairwise_distances(positions)
    d.flags.writeable = False
    _LAST_PASS = (np.array(positions, dtype=np.float64), d)
    return d


def _split_keys(keys: np.ndarray, N: int, d: np.ndarray):
    e, i, j = keys // (N * N), keys // N % N, keys % N
    return e, i, j, d[e, i, j]


class PairView:
    """The step's robot pairs, one interface over both paths, built once per step by
    ``step_pairs`` (which chooses: dense (E, N, N) arrays at or below ``DENSE_MAX_ROBOTS``
    robots, the cell list's ``PairSummary`` above) and read by the controller's member
    repulsion, the observations, the rewards, the metrics and the extension terms.

    Attributes:
        method: "dense" or "cells" (the choice; nothing outside this module branches on it).
        positions: (E, N, 2) the positions the pairs are of.
        collision_distance: robots closer than this (m) collide.
        sensing_radius, num_neighbours: R_obs (m) and k of the neighbour query (``nearest``).
        collision_counts: (E, N) int64, the robots closer than the collision distance to each.
        collision_keys: sorted int64 keys (e N + i) N + j, i < j, of the colliding pairs.
        min_separation: (E,) each world's smallest pair distance (inf with one robot).
        members: (E, N) bool, the robots in the world (``swarm_env.membership``), or None for
            all: the others are in no pair (inf distances, no neighbour, no collision).
    """

    def __init__(
        self,
        positions: np.ndarray,
        collision_distance: float,
        sensing_radius: float,
        num_neighbours: int,
        method: PairMethod | None = None,
        members: np.ndarray | None = None,
    ) -> None:
        p = _check_positions(positions)
        E, N, _ = p.shape
        self.method: PairMethod = method or pair_method(N)
        if self.method not in ("dense", "cells"):
            raise ValueError(f"unknown pair method {self.method!r}; choose 'dense' or 'cells'")
        self.positions = p
        self.collision_distance = float(collision_distance)
        self.sensing_radius = float(sensing_radius)
        self.num_neighbours = int(num_neighbours)
        self.members = None if members is None else np.asarray(members, dtype=bool)
        self._distances: np.ndarray | None = None
        self._nearest: tuple[np.ndarray, np.ndarray] | None = None
        if self.method == "dense":
            d = _masked(shared_distances(p), self.members)
            close = d < self.collision_distance
            self._distances, self._close = d, close
            self.collision_counts = close.sum(axis=-1)
            self.min_separation = d.min(axis=(-1, -2)) if N > 1 else np.full(E, np.inf)
            self._keys: np.ndarray | None = None
        else:
            s = PairSummary(
                p, self.collision_distance, self.sensing_radius, self.num_neighbours, self.members
            )
            self.collision_counts, self.min_separation = s.collision_counts, s.min_separation
            self._keys = s.collision_keys
            if s.neighbour_index is not None and s.neighbour_valid is not None:
                self._nearest = (s.neighbour_index, s.neighbour_valid)

    @property
    def num_worlds(self) -> int:
        return int(self.positions.shape[0])

    @property
    def num_robots(self) -> int:
        return int(self.positions.shape[1])

    @property
    def collision_keys(self) -> np.ndarray:
        if self._keys is None:
            self._keys = _upper_keys(self._close)
        return self._keys

    def distances(self) -> np.ndarray:
        """(E, N, N) pair distances, inf on the diagonal (above the switch built when asked:
        O(N^2) memory, for user terms at moderate N, not for 10,000 robots)."""
        if self._distances is None:
            return _masked(pairwise_distances(self.positions), self.members)
        return self._distances

    def collision_pairs(self) -> np.ndarray:
        """(E, N, N) bool: pair closer than the collision distance (built when asked above the switch)."""
        return self._close if self.method == "dense" else self.distances() < self.collision_distance

    def nearest(self) -> tuple[np.ndarray, np.ndarray]:
        """The k nearest robots within R_obs of each robot: local indices (E, N, k) int64 and
        the mask (E, N, k), nearest first, ties by the lower index (both paths the same)."""
        if self._nearest is None:
            if self.method == "dense" and self._distances is not None:
                self._nearest = _nearest_k(
                    self._distances, self.num_neighbours, self.sensing_radius, ties_by_index=True
                )
            else:  # k = 0
                shape = (self.num_worlds, self.num_robots, self.num_neighbours)
                self._nearest = (np.zeros(shape, dtype=np.int64), np.zeros(shape, dtype=bool))
        return self._nearest

    def within(self, distance: float):
        """(e, i, j, d) of every pair closer than ``distance`` (see ``pairs_within``)."""
        _check_distance(distance)
        if self.method == "dense" and self._distances is not None:
            return _split_keys(_upper_keys(self._distances < distance), self.num_robots, self._distances)
        return pairs_within(self.positions, distance, self.method, self.members)

    def nearest_among(self, members: np.ndarray, world: int) -> np.ndarray:
        """(1, N): each member robot's nearest-neighbour distance among the members of world
        ``world`` (``members`` (1, N) bool), inf for the others and a member alone."""
        if self.method == "dense" and self._distances is not None:
            both = members[:, :, None] & members[:, None, :]
            return np.where(both, self._distances[world : world + 1], np.inf).min(axis=-1)
        if self.members is not None:
            members = members & self.members[world : world + 1]
        return nearest_distances(self.positions[world : world + 1], members)


def step_pairs(
    positions: np.ndarray,
    collision_distance: float,
    sensing_radius: float,
    num_neighbours: int,
    members: np.ndarray | None = None,
) -> PairView:
    """The step's ``PairView``: dense at or below ``DENSE_MAX_ROBOTS`` robots, cells above;
    ``members`` (E, N) bool the robots in the world (None: all)."""
    return PairView(positions, collision_distance, sensing_radius, num_neighbours, members=members)
