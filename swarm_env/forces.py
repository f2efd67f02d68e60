"""The paper's bounded artificial forces, one pure batched function per equation.

Every function takes robot positions ``(E, N, 2)`` for E independent worlds and returns forces
``(E, N, 2)`` in newtons. Contour samples are ``(K, 2)`` (shared by all worlds) or
``(E, K, 2)``; their arc-length weights ``(K,)`` or ``(E, K)`` (zero weights pad worlds whose
contours have fewer samples). ``inside`` is the flag n(l, p), ``(E, N)`` bool. Line integrals
are the raw sums SUM_k w_k f(z_k) (eqs. 33-34); no Python loop runs over robots or samples.

| function              | equations         | variants                                  |
|-----------------------|-------------------|-------------------------------------------|
| shape_attraction      | 8, 45             | "basic" (8), "modified" (45)              |
| shape_repulsion       | 9                 | "paper" (9), "field" (ours, see below)    |
| member_repulsion      | 10, 38            | diameter = 0 (10), d_t > 0 (38)           |
| obstacle_repulsion    | 39, 40, 41        | "basic" (40), "escape" (41)               |
| limit_norm            | 42-44             |                                           |

Coincident points (p == z, p_i == p_j) have no direction and contribute exactly zero.

Bounds (from |unit| = 1 and the exponentials <= 1): ||F_a|| <= (k_a + k_ac) c_l,
||F_r|| <= k_r c_l ("paper") and <= k_r (L / h) c_l ("field"), ||F_m|| <= k_m (N - 1)
e^(beta_m d_t), ||F_o|| <= k_o (sqrt(5) / 2) c_lo.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

import numpy as np

__all__ = [
    "ForceParams",
    "shape_attraction",
    "shape_repulsion",
    "member_repulsion",
    "obstacle_repulsion",
    "limit_norm",
    "contour_offsets",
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
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise TypeError(f"ForceParams.{f.name} must be a number, got {value!r}")
            if not np.isfinite(value):
                raise ValueError(f"ForceParams.{f.name} must be finite, got {value!r}")
            if f.name.startswith("k_") and value < 0:
                raise ValueError(f"ForceParams.{f.name} must be >= 0, got {value!r}")
            if (f.name.startswith("beta_") or f.name == "R_s") and value <= 0:
                raise ValueError(f"ForceParams.{f.name} must be > 0, got {value!r}")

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
    if z.ndim != 3 or z.shape[-1] != 2 or w.shape[-1] != z.shape[-2]:
        raise ValueError(
            f"points must be (K, 2) or (E, K, 2) and weights (K,) or (E, K); got {z.shape}, {w.shape}"
        )
    return p, z, w


def contour_offsets(positions: np.ndarray, points: np.ndarray):
    """dx, dy = z_k - p_i and the distances ||z_k - p_i||, each (E, N, K)."""
    dx = points[:, None, :, 0] - positions[:, :, None, 0]
    dy = points[:, None, :, 1] - positions[:, :, None, 1]
    return dx, dy, np.sqrt(dx * dx + dy * dy)


def _sum_along(coef: np.ndarray, dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """SUM_k coef_k (dx_k, dy_k) -> (E, N, 2)."""
    return np.stack([np.einsum("enk,enk->en", coef, dx), np.einsum("enk,enk->en", coef, dy)], -1)


def _inverse(dist: np.ndarray) -> np.ndarray:
    """1 / dist, and 0 where dist == 0 (coincident points have no direction)."""
    out = np.zeros_like(dist)
    np.divide(1.0, dist, out=out, where=dist > 0)
    return out


def attraction_from_offsets(dx, dy, dist, weights, inside, params: ForceParams, variant: str):
    """Eq. 8 / eq. 45 given precomputed offsets z - p (see ``shape_attraction``)."""
    _check_variant(variant, ATTRACTION_VARIANTS, "attraction")
    p = params
    mag = p.k_a * (1.0 - np.exp(-p.beta_a * dist))
    if variant == "modified":
        mag = mag + p.k_ac * np.exp(-p.beta_ac * dist)
    coef = weights[:, None, :] * mag * _inverse(dist)
    outside = ~np.asarray(inside, dtype=bool)
    return _sum_along(coef, dx, dy) * outside[..., None]


def repulsion_from_offsets(dx, dy, dist, weights, inside, params: ForceParams, variant: str):
    """Eq. 9 / "field" given precomputed offsets z - p (see ``shape_repulsion``)."""
    _check_variant(variant, REPULSION_VARIANTS, "repulsion")
    p = params
    mag = p.k_r * np.exp(-p.beta_r * dist)
    if variant == "field":
        count = np.maximum(np.count_nonzero(weights > 0, axis=-1), 1)
        h = (weights.sum(axis=-1) / count)[:, None, None]  # sample spacing c_l / K
        mag = mag * (1.0 / p.beta_r) / np.maximum(dist, h)
    coef = -weights[:, None, :] * mag * _inverse(dist)  # unit(p - z) = -unit(z - p)
    return _sum_along(coef, dx, dy) * np.asarray(inside, dtype=bool)[..., None]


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
    p, z, w = _batch_points(positions, points, weights)
    dx, dy, dist = contour_offsets(p, z)
    return attraction_from_offsets(dx, dy, dist, w, inside, params, variant)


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

    Shapes as in ``shape_attraction``; zero for robots outside.
    """
    p, z, w = _batch_points(positions, points, weights)
    dx, dy, dist = contour_offsets(p, z)
    return repulsion_from_offsets(dx, dy, dist, w, inside, params, variant)


def member_repulsion(positions: np.ndarray, params: ForceParams, diameter: float = 0.0) -> np.ndarray:
    """Inter-member repulsion within each world.

    eq. 10 (diameter = 0):  F_m = k_m SUM_{j != i} unit(p_i - p_j) e^(-beta_m ||p_i - p_j||)
    eq. 38 (diameter d_t):  F_m = k_m SUM_{j != i} unit(p_i - p_j) e^(-beta_m (||p_i - p_j|| - d_t))

    Robots of different worlds never interact; coincident robots contribute zero.

    Args:
        positions: (E, N, 2).
        params: uses k_m and beta_m.
        diameter: operational diameter d_t = tau_t l_m >= 0 (m).

    Returns:
        (E, N, 2).
    """
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 3 or p.shape[-1] != 2:
        raise ValueError(f"positions must have shape (E, N, 2), got {p.shape}")
    if not np.isfinite(diameter) or diameter < 0:
        raise ValueError(f"diameter d_t must be a finite number >= 0, got {diameter!r}")
    dx = p[:, :, None, 0] - p[:, None, :, 0]  # p_i - p_j, (E, N, N)
    dy = p[:, :, None, 1] - p[:, None, :, 1]
    dist = np.sqrt(dx * dx + dy * dy)
    coef = params.k_m * np.exp(-params.beta_m * (dist - diameter)) * _inverse(dist)
    return _sum_along(coef, dx, dy)


def obstacle_from_offsets(dx, dy, dist, weights, params: ForceParams, variant: str):
    """Eqs. 39-41 given precomputed offsets z - p (see ``obstacle_repulsion``)."""
    _check_variant(variant, OBSTACLE_VARIANTS, "obstacle")
    p = params
    sensed = dist <= p.R_s
    coef = -weights[:, None, :] * p.k_o * np.exp(-p.beta_o * dist) * _inverse(dist) * sensed
    basic = _sum_along(coef, dx, dy)  # k_o INT unit(p - z) e^(-beta_o ||z - p||)
    if variant == "basic":
        return basic
    # (I + S/2) with S = [[0, 1], [-1, 0]]: linear, so it applies to the summed field.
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
    p, z, w = _batch_points(positions, points, weights)
    if z.shape[-2] == 0:
        return np.zeros_like(p)
    dx, dy, dist = contour_offsets(p, z)
    return obstacle_from_offsets(dx, dy, dist, w, params, variant)


def limit_norm(vectors: np.ndarray, max_norm: float | np.ndarray) -> np.ndarray:
    """Clip each vector's Euclidean norm to ``max_norm``, keeping its direction (eqs. 42-44).

    Args:
        vectors: (..., 2).
        max_norm: scalar or broadcastable to ``vectors.shape[:-1]``, >= 0.

    Returns:
        Array of the same shape; vectors already within the limit are returned unchanged.
    """
    v = np.asarray(vectors, dtype=np.float64)
    limit = np.asarray(max_norm, dtype=np.float64)
    if np.any(~np.isfinite(limit)) or np.any(limit < 0):
        raise ValueError(f"max_norm must be finite and >= 0, got {max_norm!r}")
    norm = np.linalg.norm(v, axis=-1)
    scale = np.ones_like(norm)
    np.divide(limit * np.ones_like(norm), norm, out=scale, where=norm > limit)
    return v * scale[..., None]
