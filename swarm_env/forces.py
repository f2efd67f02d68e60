"""The paper's bounded artificial forces, one pure batched function per equation.

Every function takes robot positions ``(E, N, 2)`` for E independent worlds and returns forces
``(E, N, 2)`` in newtons. Contour samples are ``(K, 2)`` (shared by all worlds) or
``(E, K, 2)``; their arc-length weights ``(K,)`` or ``(E, K)`` (zero weights pad worlds whose
contours have fewer samples). ``inside`` is the flag n(l, p), ``(E, N)`` bool. Line integrals
are the raw sums SUM_k w_k f(z_k) (eqs. 33-34); no Python loop runs over robots or samples
(large batches are only tiled into cache-sized blocks of robots, each computed vectorised).
Attraction is evaluated only for the robots outside the contour and repulsion only for those
inside; the others get exactly zero.

| function              | equations         | variants                                  |
|-----------------------|-------------------|-------------------------------------------|
| shape_attraction      | 8, 45             | "basic" (8), "modified" (45)              |
| shape_repulsion       | 9                 | "paper" (9), "field" (ours, see below)    |
| member_repulsion      | 10, 38            | diameter = 0 (10), d_t > 0 (38); dense or |
|                       |                   | cell list truncated at r_c (neighbours)   |
| obstacle_repulsion    | 39, 40, 41        | "basic" (40), "escape" (41)               |
| limit_norm            | 42-44             |                                           |

Coincident points (p == z, p_i == p_j) have no direction and contribute exactly zero.

Bounds (from |unit| = 1 and the exponentials <= 1): ||F_a|| <= (k_a + k_ac) c_l,
||F_r|| <= k_r c_l ("paper") and <= k_r (L / h) c_l ("field"), ||F_m|| <= k_m (N - 1)
e^(beta_m d_t), ||F_o|| <= k_o (sqrt(5) / 2) c_lo.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from swarm_env import neighbours
from swarm_env.validation import check_number

__all__ = [
    "ForceParams",
    "shape_attraction",
    "shape_repulsion",
    "member_repulsion",
    "obstacle_repulsion",
    "limit_norm",
    "MEMBER_METHODS",
    "ATTRACTION_VARIANTS",
    "REPULSION_VARIANTS",
    "OBSTACLE_VARIANTS",
]

ATTRACTION_VARIANTS = ("basic", "modified")
REPULSION_VARIANTS = ("paper", "field")
OBSTACLE_VARIANTS = ("basic", "escape")


@dataclass(frozen=True)
class ForceParams:
    """Magnitude factors k_* (N per metre of contour, or N) and response factors beta_* (1/m).

    Defaults are the paper's section 5.1 values. ``R_s`` (m) is the obstacle sensing radius of
    eqs. 40-41 (the paper's obstacle experiment uses 10 m).
    """

    k_a: float = 1.0
    k_ac: float = 1.0
    k_r: float = 2.0
    k_m: float = 15.0
    k_o: float = 10.0
    beta_a: float = 0.1
    beta_ac: float = 0.1
    beta_r: float = 0.1
    beta_m: float = 0.05
    beta_o: float = 0.05
    R_s: float = 10.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # k_* >= 0; beta_* and R_s > 0
            check_number(f"ForceParams.{f.name}", getattr(self, f.name), positive=not f.name.startswith("k_"))

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    def replace(self, **changes: float) -> ForceParams:
        """A copy with some values changed; unknown names raise ValueError listing valid ones."""
        unknown = sorted(set(changes) - set(self.field_names()))
        if unknown:
            raise ValueError(f"unknown force parameter(s) {unknown}; valid: {list(self.field_names())}")
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)

    @classmethod
    def from_design(
        cls,
        F_upper: float,
        contour_length: float,
        F_per: float,
        num_robots: int,
        R_s: float,
        *,
        F_upper_obstacle: float | None = None,
        obstacle_length: float | None = None,
    ) -> ForceParams:
        """Section 3.2: k_* = F_upper / c_l (eq. 46), k_m = N F_per (eq. 47), beta_* = 1/R_s (eq. 48).

        Args:
            F_upper: total force (N) the shape may exert; then ||F_a||, ||F_r|| <= F_upper.
            contour_length: c_l of the target contour (m).
            F_per: unit inter-member repulsion force (N).
            num_robots: N.
            R_s: sensing radius (m), giving every response factor.
            F_upper_obstacle: total obstacle force (default F_upper), with ``obstacle_length``
                its contour length c_lo (default ``contour_length``).
        """
        if contour_length <= 0 or F_upper < 0 or F_per < 0 or num_robots < 1 or R_s <= 0:
            raise ValueError(
                "from_design needs contour_length > 0, F_upper >= 0, F_per >= 0, num_robots >= 1,"
                f" R_s > 0; got {contour_length=}, {F_upper=}, {F_per=}, {num_robots=}, {R_s=}"
            )
        k = F_upper / contour_length
        f_o = F_upper if F_upper_obstacle is None else F_upper_obstacle
        c_o = contour_length if obstacle_length is None else obstacle_length
        beta = 1.0 / R_s
        return cls(
            k_a=k,
            k_ac=k,
            k_r=k,
            k_m=num_robots * F_per,
            k_o=f_o / c_o,
            beta_a=beta,
            beta_ac=beta,
            beta_r=beta,
            beta_m=beta,
            beta_o=beta,
            R_s=R_s,
        )


def _check_variant(variant: str, allowed: tuple[str, ...], name: str) -> None:
    if variant not in allowed:
        raise ValueError(f"unknown {name} variant {variant!r}; choose one of {list(allowed)}")


def _batch_points(positions: np.ndarray, points: np.ndarray, weights: np.ndarray):
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 3 or p.shape[-1] != 2:
        raise ValueError(f"positions must have shape (E, N, 2), got {p.shape}")
    z = np.asarray(points, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64)
    if z.ndim == 2:
        z = z[None]
    if w.ndim == 1:
        w = w[None]
    if z.ndim != 3 or z.shape[-1] != 2 or w.ndim != 2 or w.shape[-1] != z.shape[-2]:
        raise ValueError(
            f"points must be (K, 2) or (E, K, 2) and weights (K,) or (E, K); got {z.shape}, {w.shape}"
        )
    E = p.shape[0]
    if z.shape[0] not in (1, E) or w.shape[0] not in (1, E):
        raise ValueError(
            f"points {z.shape} and weights {w.shape} must be shared by all worlds or have one entry "
            f"per world (E = {E})"
        )
    return p, z, w


def _inside_flags(inside: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    flags = np.asarray(inside)
    if flags.shape == shape and flags.dtype == bool:
        return flags
    try:
        return np.broadcast_to(flags.astype(bool, copy=False), shape)
    except ValueError:
        raise ValueError(
            f"inside must be a bool array of shape (E, N) = {shape}, got {flags.shape}"
        ) from None


# --------------------------------------------------------------------------- magnitudes m(d)
# Each integrand is w_k m(||z_k - p||) unit(+-(z_k - p)). A magnitude callback writes m(d) into
# ``out`` for a block of distances ``d`` (rows = robots, columns = samples), using ``tmp`` as
# scratch; ``rows`` are the world indices of the block's robots.


def _attraction_magnitude(params: ForceParams, variant: str):
    """m(d) = k_a (1 - e^(-beta_a d)) [+ k_ac e^(-beta_ac d) for eq. 45]."""
    _check_variant(variant, ATTRACTION_VARIANTS, "attraction")
    k_a, k_ac, beta_a, beta_ac = params.k_a, params.k_ac, params.beta_a, params.beta_ac
    modified = variant == "modified"

    def magnitude(d, out, tmp, rows):
        np.multiply(d, -beta_a, out=tmp)
        np.exp(tmp, out=tmp)
        np.subtract(1.0, tmp, out=out)
        np.multiply(out, k_a, out=out)
        if modified:
            if beta_ac != beta_a:  # equal response factors share the exponential
                np.multiply(d, -beta_ac, out=tmp)
                np.exp(tmp, out=tmp)
            np.multiply(tmp, k_ac, out=tmp)
            np.add(out, tmp, out=out)

    return magnitude


def _sample_spacing(weights: np.ndarray) -> np.ndarray:
    """h = c_l / K per world (Ew,), counting only samples of non-zero weight."""
    count = np.maximum(np.count_nonzero(weights > 0, axis=-1), 1)
    return weights.sum(axis=-1) / count


def _repulsion_magnitude(params: ForceParams, variant: str, weights: np.ndarray):
    """m(d) = k_r e^(-beta_r d) (eq. 9), times L / max(d, h) for "field"."""
    _check_variant(variant, REPULSION_VARIANTS, "repulsion")
    k_r, beta_r = params.k_r, params.beta_r
    field = variant == "field"
    h = _sample_spacing(weights) if field else np.zeros(0)  # the spacing is read only for "field"

    def magnitude(d, out, tmp, rows):
        np.multiply(d, -beta_r, out=out)
        np.exp(out, out=out)
        np.multiply(out, k_r, out=out)
        if field:
            np.maximum(d, (h[rows] if len(h) > 1 else h)[:, None], out=tmp)
            np.multiply(out, 1.0 / beta_r, out=out)
            np.divide(out, tmp, out=out)

    return magnitude


def _obstacle_magnitude(params: ForceParams):
    """m(d) = k_o e^(-beta_o d) if d <= R_s, else 0 (eqs. 40-41)."""
    k_o, beta_o, R_s = params.k_o, params.beta_o, params.R_s

    def magnitude(d, out, tmp, rows):
        np.multiply(d, -beta_o, out=out)
        np.exp(out, out=out)
        np.multiply(out, k_o, out=out)
        np.less_equal(d, R_s, out=tmp)  # the sensed mask, as 0.0 / 1.0
        np.multiply(out, tmp, out=out)

    return magnitude


# --------------------------------------------------------------------------- summation kernel
# Robot-sample pairs per block: a block's few (rows, K) temporaries stay in a 2 MB L2 cache. The
# blocks only tile the batch for the cache; every operation inside one is vectorised.
_BLOCK = 1 << 15


def _coefficients(d, w, magnitude, out, tmp, rows) -> None:
    """out = w m(d) / d, and 0 where d == 0 (coincident points have no direction)."""
    magnitude(d, out, tmp, rows)
    np.multiply(w, out, out=out)
    _inverse(d, out=tmp)
    np.multiply(out, tmp, out=out)


def _inverse(d: np.ndarray, out: np.ndarray) -> None:
    """out = 1 / d where d > 0, else 0 (a plain divide, then the rare zeros patched)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        np.divide(1.0, d, out=out)
    positive = d > 0
    if not positive.all():
        np.copyto(out, 0.0, where=~positive)


def _contour_sum(p, z, w, select, magnitude) -> np.ndarray:
    """SUM_k w_k m(||z_k - p_i||) unit(z_k - p_i) for the selected robots, (E, N, 2).

    Args:
        p: (E, N, 2) positions; z: (Ez, K, 2) samples and w: (Ew, K) weights, Ez, Ew in {1, E}.
        select: (E, N) bool, the robots to compute (the others get exactly zero), or None (all).
        magnitude: a callback from ``_*_magnitude``.
    """
    E, N, _ = p.shape
    K = z.shape[1]
    out = np.zeros((E, N, 2))
    if select is None:
        world, robot = np.divmod(np.arange(E * N), N)
    else:
        world, robot = np.nonzero(select)
    n = len(world)
    if n == 0 or K == 0:
        return out
    zx, zy = np.ascontiguousarray(z[..., 0]), np.ascontiguousarray(z[..., 1])  # (Ez, K)
    w = np.ascontiguousarray(w)
    px, py = p[world, robot, 0], p[world, robot, 1]  # (n,)
    rows_per_block = max(1, _BLOCK // K)
    m = min(rows_per_block, n)
    dx, dy, dist, coef, tmp = (np.empty((m, K)) for _ in range(5))
    wk = np.empty((m, K)) if w.shape[0] > 1 else w
    fx, fy = np.empty(n), np.empty(n)
    for start in range(0, n, rows_per_block):
        sl = slice(start, min(start + rows_per_block, n))
        r = sl.stop - start
        rows = world[sl]
        X, Y, D, C, T = dx[:r], dy[:r], dist[:r], coef[:r], tmp[:r]
        for zc, pc, buf in ((zx, px, X), (zy, py, Y)):  # z_k - p_i
            if zc.shape[0] > 1:
                np.take(zc, rows, axis=0, out=buf, mode="clip")  # "raise" would copy
                np.subtract(buf, pc[sl, None], out=buf)
            else:
                np.subtract(zc, pc[sl, None], out=buf)
        np.multiply(X, X, out=D)
        np.multiply(Y, Y, out=T)
        np.add(D, T, out=D)
        np.sqrt(D, out=D)
        if w.shape[0] > 1:
            W = wk[:r]
            np.take(w, rows, axis=0, out=W, mode="clip")
        else:
            W = w
        _coefficients(D, W, magnitude, C, T, rows)
        fx[sl] = np.einsum("nk,nk->n", C, X)
        fy[sl] = np.einsum("nk,nk->n", C, Y)
    out[world, robot, 0] = fx
    out[world, robot, 1] = fy
    return out


def shape_attraction(
    positions: np.ndarray,
    points: np.ndarray,
    weights: np.ndarray,
    inside: np.ndarray,
    params: ForceParams,
    variant: Literal["basic", "modified"] = "modified",
) -> np.ndarray:
    """Attraction of the target shape on robots outside it.

    basic (eq. 8):
        F_a = k_a (1 - n) INT unit(z - p) (1 - e^(-beta_a ||z - p||)) ||dz||
    modified (eq. 45, the chattering fix):
        F_a = (1 - n) INT unit(z - p) [k_a (1 - e^(-beta_a ||z - p||))
                                        + k_ac e^(-beta_ac ||p - z||)] ||dz||

    Only the robots outside are computed; the others get exactly zero.

    Args:
        positions: (E, N, 2) robot positions.
        points: (K, 2) or (E, K, 2) contour samples z_k.
        weights: (K,) or (E, K) arc-length weights w_k.
        inside: (E, N) bool, n(l, p_i).
        params: the k_* and beta_*.
        variant: "basic" or "modified".

    Returns:
        (E, N, 2) forces; zero for robots inside.
    """
    magnitude = _attraction_magnitude(params, variant)
    p, z, w = _batch_points(positions, points, weights)
    outside = ~_inside_flags(inside, p.shape[:2])
    return _contour_sum(p, z, w, outside, magnitude)


def shape_repulsion(
    positions: np.ndarray,
    points: np.ndarray,
    weights: np.ndarray,
    inside: np.ndarray,
    params: ForceParams,
    variant: Literal["paper", "field"] = "paper",
) -> np.ndarray:
    """Repulsion of the contour on robots inside it, spreading them evenly.

    paper (eq. 9):
        F_r = k_r n INT unit(p - z) e^(-beta_r ||z - p||) ||dz||
    field (ours, not the paper's): the same integrand weighted by L / max(||p - z||, h), with
    L = 1 / beta_r and h = c_l / K the sample spacing -- the field of a uniformly charged
    contour, whose push away from the boundary tends to pi k_r L at a straight edge instead of
    vanishing, and stays bounded (<= k_r (L / h) c_l) for a robot on the contour.

    Shapes as in ``shape_attraction``; only the robots inside are computed, the others get
    exactly zero.
    """
    _check_variant(variant, REPULSION_VARIANTS, "repulsion")
    p, z, w = _batch_points(positions, points, weights)
    inside = _inside_flags(inside, p.shape[:2])
    return -_contour_sum(p, z, w, inside, _repulsion_magnitude(params, variant, w))


MEMBER_METHODS = ("auto", "dense", "cells")


def member_repulsion(
    positions: np.ndarray,
    params: ForceParams,
    diameter: float = 0.0,
    *,
    method: Literal["auto", "dense", "cells"] = "auto",
    tolerance: float | None = None,
    pairs: neighbours.PairView | None = None,
    members: np.ndarray | None = None,
) -> np.ndarray:
    """Inter-member repulsion within each world.

    eq. 10 (diameter = 0):  F_m = k_m SUM_{j != i} unit(p_i - p_j) e^(-beta_m ||p_i - p_j||)
    eq. 38 (diameter d_t):  F_m = k_m SUM_{j != i} unit(p_i - p_j) e^(-beta_m (||p_i - p_j|| - d_t))

    Robots of different worlds never interact; coincident robots contribute zero.

    "dense" sums over all j with (E, N, N) temporaries (the reference). "cells" sums over the
    j within r_c = d_t + ln(1 / tolerance) / beta_m through ``swarm_env.neighbours``' cell
    list, O(N) time and memory: every dropped term is below tolerance k_m (default
    ``neighbours.MEMBER_TOLERANCE`` = 1e-6; r_c = 276 m at beta_m = 0.05). "auto" is dense
    up to ``neighbours.DENSE_MAX_ROBOTS`` robots per world, cells above (the choice is
    ``neighbours.pair_method``'s); with ``pairs`` (the step's ``neighbours.PairView``) the
    path its pairs took.

    Args:
        positions: (E, N, 2).
        params: uses k_m and beta_m.
        diameter: operational diameter d_t = tau_t l_m >= 0 (m).
        method: "auto", "dense" or "cells".
        tolerance: the cells' truncation, in (0, 1) (only with "cells" or "auto").
        pairs: the step's pairs object; its ``method`` replaces "auto".
        members: (E, N) bool, the robots in the world (``swarm_env.membership``); the others
            exert and feel no force. None: all (or the ``pairs``' members).

    Returns:
        (E, N, 2).
    """
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 3 or p.shape[-1] != 2:
        raise ValueError(f"positions must have shape (E, N, 2), got {p.shape}")
    if not np.isfinite(diameter) or diameter < 0:
        raise ValueError(f"diameter d_t must be a finite number >= 0, got {diameter!r}")
    if method not in MEMBER_METHODS:
        raise ValueError(f"unknown member_repulsion method {method!r}; choose one of {list(MEMBER_METHODS)}")
    if tolerance is not None and method == "dense":
        raise ValueError(f"tolerance={tolerance!r} applies to the cell list only; the dense sum is exact")
    if method == "auto":
        method = pairs.method if pairs is not None else neighbours.pair_method(p.shape[1])
    tol = neighbours.MEMBER_TOLERANCE if tolerance is None else float(tolerance)
    if members is None and pairs is not None:
        members = pairs.members
    return _MEMBER_SUMS[method](p, params.k_m, params.beta_m, float(diameter), tol, members)


def _member_repulsion_dense(
    p: np.ndarray,
    k_m: float,
    beta_m: float,
    diameter: float,
    tolerance: float,
    members: np.ndarray | None = None,
) -> np.ndarray:
    """Eq. 10 / 38 over every pair with (E, N, N) temporaries in blocks of worlds (exact:
    ``tolerance`` is unused); pairs with a robot not in ``members`` contribute zero."""
    E, N, _ = p.shape
    px, py = np.ascontiguousarray(p[..., 0]), np.ascontiguousarray(p[..., 1])  # (E, N)
    # the step's pair distances (shared with the contacts, the pairs and the metrics); inf on
    # the diagonal, where e^(-inf) = 0 and 1 / inf = 0 drop the self term exactly
    dist = neighbours.shared_distances(p)
    out = np.empty((E, N, 2))
    per_block = max(1, _BLOCK // (N * N))  # worlds per block
    m = min(per_block, E)
    dx, dy, coef, tmp = (np.empty((m, N, N)) for _ in range(4))
    for start in range(0, E, per_block):
        sl = slice(start, min(start + per_block, E))
        r = sl.stop - start
        X, Y, D, C, T = dx[:r], dy[:r], dist[sl], coef[:r], tmp[:r]
        np.subtract(px[sl, :, None], px[sl, None, :], out=X)  # p_i - p_j, (r, N, N)
        np.subtract(py[sl, :, None], py[sl, None, :], out=Y)
        np.subtract(D, diameter, out=C)
        np.multiply(C, -beta_m, out=C)
        np.exp(C, out=C)
        np.multiply(C, k_m, out=C)
        _inverse(D, out=T)
        np.multiply(C, T, out=C)
        if members is not None:
            m = members[sl]
            C *= m[:, :, None] & m[:, None, :]
        out[sl, :, 0] = np.einsum("enk,enk->en", C, X)
        out[sl, :, 1] = np.einsum("enk,enk->en", C, Y)
    return out


_MEMBER_SUMS: dict[str, Callable[..., np.ndarray]] = {
    "dense": _member_repulsion_dense,
    "cells": neighbours.member_repulsion_cells,
}


def _escape(basic: np.ndarray, variant: str) -> np.ndarray:
    """(I + S/2) with S = [[0, 1], [-1, 0]]: linear, so it applies to the summed field (eq. 41)."""
    if variant == "basic":
        return basic
    return np.stack([basic[..., 0] + 0.5 * basic[..., 1], basic[..., 1] - 0.5 * basic[..., 0]], -1)


def obstacle_repulsion(
    positions: np.ndarray,
    points: np.ndarray,
    weights: np.ndarray,
    params: ForceParams,
    variant: Literal["basic", "escape"] = "escape",
) -> np.ndarray:
    """Repulsion of obstacle contours, F_o = k_o INT_{l_o} f_o(z) ||dz|| (eq. 39).

    basic (eq. 40):   f_o(z) = unit(p - z) e^(-beta_o ||z - p||)            if ||z - p|| <= R_s
    escape (eq. 41):  f_o(z) = (I + S/2) unit(p - z) e^(-beta_o ||z - p||)  if ||z - p|| <= R_s
    S = [[0, 1], [-1, 0]] turns the push by -90 degrees, sliding the robot round the obstacle.

    Args:
        positions: (E, N, 2).
        points: (P, 2) or (E, P, 2): the samples of all obstacles (and walls) concatenated;
            pad with zero weights to batch worlds with different obstacles.
        weights: (P,) or (E, P).
        params: uses k_o, beta_o and R_s.
        variant: "basic" or "escape".

    Returns:
        (E, N, 2).
    """
    _check_variant(variant, OBSTACLE_VARIANTS, "obstacle")
    p, z, w = _batch_points(positions, points, weights)
    if z.shape[-2] == 0:
        return np.zeros_like(p)
    basic = -_contour_sum(p, z, w, None, _obstacle_magnitude(params))  # k_o INT unit(p - z) ...
    return _escape(basic, variant)


_LIMIT_SLACK = 8 * np.finfo(np.float64).eps


def limit_norm(vectors: np.ndarray, max_norm: float | np.ndarray) -> np.ndarray:
    """Clip each vector's Euclidean norm to ``max_norm``, keeping its direction (eqs. 42-44).

    Args:
        vectors: (..., 2).
        max_norm: scalar or broadcastable to ``vectors.shape[:-1]``, >= 0.

    Returns:
        Array of the same shape; vectors already within the limit are returned unchanged.

    Idempotent, bit for bit: a clipped vector's norm is ``max_norm`` only to rounding (a few
    ulp either way), so vectors within ``_LIMIT_SLACK`` (8 ulp, relative) of the limit count as
    within it. Limiting an already limited force -- the world limiting a residual env's
    corrected controller force, say -- then changes nothing.
    """
    v = np.asarray(vectors, dtype=np.float64)
    limit: float | np.ndarray
    if np.ndim(max_norm) == 0:
        limit = float(max_norm)
        if not (math.isfinite(limit) and limit >= 0):
            raise ValueError(f"max_norm must be finite and >= 0, got {max_norm!r}")
    else:
        limit = np.asarray(max_norm, dtype=np.float64)
        if np.any(~np.isfinite(limit)) or np.any(limit < 0):
            raise ValueError(f"max_norm must be finite and >= 0, got {max_norm!r}")
    if v.shape[-1] == 2:  # the common case, without np.linalg.norm's overhead (same result)
        sq = v * v
        norm = np.sqrt(sq[..., 0] + sq[..., 1])
    else:
        norm = np.linalg.norm(v, axis=-1)
    over = norm > limit * (1.0 + _LIMIT_SLACK)
    if not over.any():
        return v.copy()
    scale = np.ones_like(norm)
    np.divide(limit * np.ones_like(norm), norm, out=scale, where=over)
    return v * scale[..., None]
