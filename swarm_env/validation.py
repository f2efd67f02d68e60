"""One validation path for every option of the env: errors that name the value and the fix.

Every override, constructor argument and reset option goes through these checks, so a bad
value raises our ``TypeError`` / ``ValueError`` (never numpy's, never a NaN later):

| check                         | accepts                                                        |
|-------------------------------|----------------------------------------------------------------|
| ``check_number(name, v)``     | a real number (not bool, not str), finite, >= 0 (``positive``: |
|                               | > 0), within ``LIMITS[name]`` when the name has limits         |
| ``check_int(name, v)``        | an integer (an integral float such as 3.0 too; not bool, str,  |
|                               | 1.5), >= ``minimum``, within ``LIMITS[name]``                  |
| ``check_seed(v)``             | None or an integer >= 0 (numpy integers too)                   |
| ``check_points(name, v, n)``  | an (n, 2) array of finite real numbers within ``max_abs``      |
| ``check_integrator(...)``     | friction * dt / (substeps * mass) <= 1 (see below)             |
| ``check_memory(bytes, ...)``  | a configuration whose arrays fit in ``MAX_BYTES``              |

``LIMITS`` bounds what one step may cost and what float64 can hold: a force gain of 1e308
or a mass of 1e-300 overflows to NaN on the first step, a radius of 1e12 m needs terabytes of
contour samples, ``substeps=10**20`` never returns. The ranges are wide (orders of magnitude
around the paper's values, section 5) and each is documented here; outside them we raise.

Integrator: the dynamics m dv/dt = u - b v (eqs. 1-4) are integrated by semi-implicit Euler
(eq. 20) with step h = dt / substeps. Friction alone maps v to (1 - h b / m) v: for
h b / m > 1 the velocity reverses sign every step (not a damping any more), and for > 2 it
grows without bound (then sits at v_max, flipping). We keep the paper's integrator and refuse
h b / m > 1, saying which mass, friction, dt or substeps make it stable, rather than switching
to the exact exponential solution, so that every accepted configuration is integrated the way
the paper integrates it.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = [
    "check_number",
    "check_int",
    "check_seed",
    "check_points",
    "check_integrator",
    "check_memory",
    "estimate_bytes",
    "LIMITS",
    "NonFiniteStateError",
    "MAX_BYTES",
    "MAX_CONTOUR_POINTS",
]

# (lowest, highest) accepted value of a named option; names are matched after the last "."
# (ForceParams.k_a -> k_a). Units: SI.
LIMITS: dict[str, tuple[float, float]] = {
    # force gains and ranges (section 3.2, eqs. 8-10, 38-41): exp(-beta d) k stays finite
    **{k: (0.0, 1e9) for k in ("k_a", "k_ac", "k_r", "k_m", "k_o")},
    **{b: (0.0, 1e3) for b in ("beta_a", "beta_ac", "beta_r", "beta_m", "beta_o")},
    "R_s": (1e-6, 1e6),
    # the robot (docs/model.md section 7, "Scale": 3 kg, b = 5 N s/m, 7 m/s^2, 4 m/s)
    "mass": (1e-6, 1e9),
    "friction": (0.0, 1e9),
    "a_max": (1e-9, 1e12),
    "v_max": (1e-9, 1e12),
    "body_radius": (1e-6, 1e4),
    "diameter": (0.0, 1e4),  # d_t: beta_m * d_t must stay far below exp's 709
    # time
    "dt": (1e-6, 60.0),
    # contacts (swarm_env.contacts): restitution e in [0, 1] (1: elastic), Coulomb friction mu
    "restitution": (0.0, 1.0),
    "contact_friction": (0.0, 1e3),
    "horizon": (1e-6, 1e8),
    "substeps": (1, 10_000),
    "max_cycles": (1, 10**9),
    # sizes
    "num_robots": (1, 10_000),
    "num_worlds": (1, 1_000_000),
    "num_contour_points": (3, 65_536),
    "radius": (1e-6, 1e7),
    "lambda_c": (0.0, 1e9),
    "settle_time": (0.0, 1e8),
    "converge_speed": (0.0, 1e6),
    "residual_scale": (0.0, 1e3),
    "sensing_radius": (0.0, 1e9),
    "distance_scale": (1e-9, 1e9),
    "num_neighbours": (0, 10_000),
    "num_obstacle_points": (0, 10_000),
    "obstacle_spacing": (1e-3, 1e6),
}

MAX_CONTOUR_POINTS = 4096
"""Default contour samples are capped here: beyond it the spacing grows with the contour
(a 1e6 m polygon keeps 4096 samples instead of 16 million, eqs. 33-34 still hold)."""

MAX_BYTES = 2 * 2**30
"""Largest memory a configuration's per-step arrays may need (2 GiB); see ``estimate_bytes``."""

MAX_POSITION = 1e7
"""|x|, |y| of a start position (m): beyond it pairwise squares lose all precision."""


class NonFiniteStateError(ValueError):
    """A configuration accepted by the range checks overflowed float64 in reset or step; the
    message names the worlds, the quantities and the configuration's non-default parameters.
    The env must be reset (or rebuilt with other parameters) after it."""


def _limit(name: str) -> tuple[float, float] | None:
    return LIMITS.get(name.rsplit(".", 1)[-1])


def _is_real(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def check_number(name: str, value: object, *, positive: bool = False, maximum: float | None = None) -> float:
    """Require a finite real number >= 0 (``positive``: > 0), within ``LIMITS`` for ``name``.

    Returns:
        ``value`` as a float.

    Raises:
        TypeError: ``value`` is not a real number (booleans and strings are not numbers here).
        ValueError: NaN, infinite or out of range; the message names the value and the range.
    """
    if not _is_real(value):
        raise TypeError(f"{name} must be a number, got {value!r} ({type(value).__name__})")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if x < 0 or (positive and x == 0):
        raise ValueError(f"{name} must be {'> 0' if positive else '>= 0'}, got {value!r}")
    lo, hi = _limit(name) or (0.0, math.inf)
    if maximum is not None:
        hi = min(hi, maximum)
    if not lo <= x <= hi:
        raise ValueError(f"{name}={value!r} is out of range: it must be in [{lo:g}, {hi:g}]")
    return x


def check_int(name: str, value: object, *, minimum: int = 1, maximum: int | None = None) -> int:
    """Require an integer >= ``minimum`` (an integral float such as 3.0 is accepted), within
    ``LIMITS`` for ``name``.

    Returns:
        ``value`` as an int.

    Raises:
        TypeError: not a real number (bool, str, None, ...).
        ValueError: not integral, not finite, or out of range.
    """
    if not _is_real(value):
        raise TypeError(f"{name} must be an integer, got {value!r} ({type(value).__name__})")
    if isinstance(value, numbers.Integral):
        n = int(value)
    else:
        x = float(value)
        if not math.isfinite(x) or x != int(x):
            raise ValueError(f"{name} must be an integer, got {value!r}")
        n = int(x)
    lo, hi = _limit(name) or (minimum, math.inf)
    lo = max(lo, minimum)
    if maximum is not None:
        hi = min(hi, maximum)
    if not lo <= n <= hi:
        raise ValueError(f"{name}={value!r} is out of range: it must be an integer in [{lo:g}, {hi:g}]")
    return n


def check_seed(value: object, name: str = "seed") -> int | None:
    """None, or an integer >= 0 (Python or numpy; not bool, float or str)."""
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer or None, got {value!r} ({type(value).__name__})")
    if value < 0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return int(value)


def check_points(name: str, value: object, count: int, *, max_abs: float = MAX_POSITION) -> np.ndarray:
    """An (count, 2) array of finite real numbers with |entries| <= ``max_abs``.

    Returns:
        A float64 copy.

    Raises:
        TypeError: not numeric (strings, objects, booleans).
        ValueError: wrong shape, NaN/inf, or too large; the message names ``name``.
    """
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as err:  # ragged nested lists
        raise ValueError(f"{name} must be an ({count}, 2) array of numbers, got {value!r} ({err})") from None
    if arr.dtype == bool or not (
        np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)
    ):
        raise TypeError(f"{name} must be an ({count}, 2) array of numbers, got dtype {arr.dtype}")
    if arr.shape != (count, 2):
        raise ValueError(f"{name} must have shape ({count}, 2), got {arr.shape}")
    arr = arr.astype(np.float64)
    if not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name} must be finite, got {arr[tuple(bad)]!r} at row {bad[0]}")
    if np.abs(arr).max(initial=0.0) > max_abs:
        raise ValueError(f"{name} entries must be within +-{max_abs:g}, got {np.abs(arr).max():g}")
    return arr


def check_integrator(mass: float, friction: float, dt: float, substeps: int) -> None:
    """Refuse friction * h / mass > 1, h = dt / substeps (see the module docstring)."""
    h = dt / substeps
    ratio = friction * h / mass
    if ratio > 1.0:
        raise ValueError(
            f"unstable integration: friction * dt / (substeps * mass) = {friction:g} * {dt:g} / "
            f"({substeps} * {mass:g}) = {ratio:.3g} must be <= 1 (the velocity would reverse sign every "
            f"step); use mass >= {friction * h:.3g} kg, friction <= {mass / h:.3g} N s/m, "
            f"dt <= {substeps * mass / friction:.3g} s, or substeps >= {math.ceil(friction * dt / mass)}"
        )


def estimate_bytes(
    num_worlds: int,
    num_robots: int,
    num_contour_points: int,
    *,
    metric_window: int = 0,
    obstacle_points: int = 0,
    dense_pairs: bool = True,
) -> dict[str, int]:
    """Rough bytes of the per-step arrays, by what drives them: pair arrays (E, N, N) of
    distances and flags (num_robots; with ``dense_pairs=False`` the cell list's pairs, a few
    hundred per robot at most in its blocks), contour samples (E, K, 2) and their blocks
    (num_contour_points), the metrics' tail ring buffer (dt), obstacle samples."""
    E, N, K = int(num_worlds), int(num_robots), int(num_contour_points)
    pairs = E * N * N * 88 if dense_pairs else E * N * 4096  # ~ten float64 and bool (E, N, N) arrays
    return {
        "num_robots": pairs,
        "num_contour_points": E * K * 8 * 8,
        "dt": E * int(metric_window) * 16,
        "obstacles": E * N * int(obstacle_points) * 8,
    }


def check_memory(parts: dict[str, int], *, limit: int = MAX_BYTES, context: str = "") -> None:
    """Raise ValueError if the estimated bytes exceed ``limit``, naming the largest part."""
    total = sum(parts.values())
    if total > limit:
        worst = max(parts, key=parts.get)
        raise ValueError(
            f"this configuration needs about {total / 2**30:.1f} GiB per step ({context}), more than the "
            f"{limit / 2**30:.0f} GiB limit; most of it from {worst}: reduce it (or the number of worlds)"
        )
