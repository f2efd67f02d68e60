"""One validation path for every option of the env: errors that name the value and the fix.

Every override, constructor argument and reset option goes through these checks, so a bad
value raises our ``TypeError`` / ``ValueError`` (never numpy's, never a NaN later):

| check                         | accepts                                                        |
|-------------------------------|----------------------------------------------------------------|
| ``check_number(name, v)``     | an int or a float (Python's or numpy's; not bool, str,         |
|                               | Fraction, Decimal), finite, >= 0 (``positive``: > 0), within   |
|                               | ``LIMITS[name]`` when the name has limits                      |
| ``check_int(name, v)``        | an integer (an integral float such as 3.0 too; not bool, str,  |
|                               | 1.5, Fraction), >= ``minimum``, within ``LIMITS[name]``        |
| ``check_seed(v)``             | None or an integer >= 0 (numpy integers too)                   |
| ``check_points(name, v, n)``  | an (n, 2) array (n None: any (M, 2)) of finite real numbers    |
|                               | within ``max_abs`` (complex numbers raise, naming the value)   |
| ``check_point(name, v)``      | an (x, y) pair of finite real numbers within ``max_abs``       |
| ``check_integrator(...)``     | friction * dt / (substeps * mass) <= 1 (see below)             |
| ``check_memory(bytes, ...)``  | parts (name -> bytes) that fit in ``MAX_BYTES``                |
| ``check_work(ops, ...)``      | parts (name -> robot-sample pairs) within ``MAX_STEP_WORK``    |

The env checks a configuration's memory and work with ``swarm_env.budget`` (one model of
everything a step and a reset allocate and compute, against ``MAX_BYTES`` and
``budget.MAX_STEP_SECONDS``); ``estimate_bytes``, ``check_memory`` and ``check_work`` are the
older, partial counts, kept for their callers.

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

Finite by construction: every range is what the arithmetic needs to stay finite in float64
(the state) and float32 (observations and ``state()``). Positions are bounded by
``MAX_POSITION`` (1e7 m: the target's origin, its waypoints and start positions, and the
distance the target travels in one episode); observations divide relative positions (at most
a few ``MAX_POSITION``) by the sensing radius and the distance scale, so both are at least
``1e-6`` m (1e7 / 1e-6 = 1e13, far inside float32's 3.4e38); a radius or a ``radius_range``
bound is within ``LIMITS["radius"]``; eq. 38's e^(beta_m d_t) is bounded by
``MAX_EXPONENT``. Only ints and floats (Python's and numpy's) are numbers here: a
``fractions.Fraction`` or ``decimal.Decimal`` is refused naming it, and every value is checked
before anything is derived from it, so a 400-digit integer is out of range, not an
``OverflowError`` (``swarm``'s radius and layout, which follow ``num_robots``, included). What the
ranges do not foresee is caught every step: ``SwarmCore`` checks the state, the observations,
``state()`` and the rewards and raises ``NonFiniteStateError`` naming the options that differ
from the scenario (``tests/swarm_env/test_reliability_fuzz.py`` fuzzes the ranges' edges).
"""

from __future__ import annotations

import math
import numbers
from typing import TypeGuard

import numpy as np

__all__ = [
    "check_number",
    "check_int",
    "check_seed",
    "check_points",
    "check_point",
    "check_integrator",
    "check_memory",
    "check_work",
    "estimate_bytes",
    "LIMITS",
    "NonFiniteStateError",
    "MAX_BYTES",
    "MAX_CONTOUR_POINTS",
    "MAX_POSITION",
    "MAX_VERTICES",
    "MAX_EXPONENT",
    "MAX_STEP_WORK",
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
    "radius_range": (1e-6, 1e7),  # each bound, as radius
    "lambda_c": (0.0, 1e9),
    "settle_time": (0.0, 1e8),
    "converge_speed": (0.0, 1e6),
    "residual_scale": (0.0, 1e3),
    # the safety filter (swarm_env.safety): the gap kept (m) and gamma of dh/dt >= -gamma h (1/s)
    "safety_margin": (0.0, 1e4),
    "safety_gain": (1e-6, 1e6),
    "sensing_radius": (1e-6, 1e9),  # observations divide positions (<= MAX_POSITION) by it
    "distance_scale": (1e-6, 1e9),
    "speed": (0.0, 1e6),  # target motion (m/s); the distance travelled is checked per scenario
    "turn_rate": (-1e6, 1e6),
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
"""|x|, |y| of a start position, a target origin, a waypoint or a polygon vertex (m): beyond it
pairwise squares lose all precision."""

MAX_EXPONENT = 300.0
"""Largest beta_m * d_t (eq. 38): k_m (N - 1) e^(beta_m d_t) with k_m <= 1e9 and N <= 1e4 stays
below 1e150, so that |F|^2 (the actuator limit, eq. 43) is finite in float64."""

MAX_VERTICES = 4096
"""Vertices of one polygon (a shape, a choice, an obstacle): the simplicity check compares
every pair of edges (O(M^2) time, in blocks of bounded memory) and every step reads
(E, N, M) arrays; 4096 vertices take well under a second to check."""

MAX_STEP_WORK = 2**28
"""Robot-sample pairs ``check_work`` allows per world (N * (K + M + obstacle samples)). The env
no longer uses it: ``swarm_env.budget`` costs a robot-sample pair of eqs. 33-34 at
``budget.COSTS["sample"]`` ns as ``benchmarks/work_model.py`` measured it (this limit assumed
1 ns), and counts the pairs, contacts and sub-steps too, against ``budget.MAX_STEP_SECONDS``."""


def _show(value: object) -> str:
    """``repr(value)``, shortened to 40 characters (a 400-digit integer stays one short line)."""
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:18]}...{text[-18:]} ({len(text)} characters)"


class NonFiniteStateError(ValueError):
    """A configuration accepted by the range checks overflowed float64 in reset or step; the
    message names the worlds, the quantities and the configuration's non-default parameters.
    The env must be reset (or rebuilt with other parameters) after it."""


def _limit(name: str) -> tuple[float, float] | None:
    return LIMITS.get(name.rsplit(".", 1)[-1])


#: The number types every check accepts: Python's and numpy's integers and floats. Not any
#: ``numbers.Real``: a ``fractions.Fraction`` or ``decimal.Decimal`` would pass a range check and
#: then reach numpy as an object array (eqs. 8-10 would fail inside a ufunc), so it is refused.
NUMBER_TYPES: tuple[type, ...] = (int, float, np.integer, np.floating)
INTEGER_TYPES: tuple[type, ...] = (int, np.integer)


def _is_real(value: object) -> TypeGuard[int | float | np.integer | np.floating]:
    return isinstance(value, NUMBER_TYPES) and not isinstance(value, (bool, np.bool_))


def _kind(value: object, instead: str = "an int or a float") -> str:
    """What a refused value is, for the message: its type, and for a number of another type
    (Fraction, Decimal) what to pass instead."""
    name = type(value).__name__
    if isinstance(value, numbers.Number) and not isinstance(value, (bool, np.bool_, complex)):
        return f"{name}; pass {instead}"
    return name


def check_number(name: str, value: object, *, positive: bool = False, maximum: float | None = None) -> float:
    """Require a finite real number >= 0 (``positive``: > 0), within ``LIMITS`` for ``name``.

    Returns:
        ``value`` as a float.

    Raises:
        TypeError: ``value`` is not a real number (booleans and strings are not numbers here).
        ValueError: NaN, infinite or out of range; the message names the value and the range.
    """
    if not _is_real(value):
        raise TypeError(f"{name} must be a number, got {_show(value)} ({_kind(value)})")
    lo, hi = _limit(name) or (0.0, math.inf)
    if maximum is not None:
        hi = min(hi, maximum)
    try:
        x = float(value)
    except OverflowError:  # an integer beyond float64 (10**400)
        raise ValueError(f"{name}={_show(value)} is out of range: it must be in [{lo:g}, {hi:g}]") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if (x < 0 and lo >= 0) or (positive and x == 0):
        raise ValueError(f"{name} must be {'> 0' if positive else '>= 0'}, got {_show(value)}")
    if not lo <= x <= hi:
        raise ValueError(f"{name}={_show(value)} is out of range: it must be in [{lo:g}, {hi:g}]")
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
        raise TypeError(f"{name} must be an integer, got {_show(value)} ({_kind(value, 'an int')})")
    if isinstance(value, INTEGER_TYPES):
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
        raise ValueError(f"{name}={_show(value)} is out of range: it must be an integer in [{lo:g}, {hi:g}]")
    return n


def check_seed(value: object, name: str = "seed") -> int | None:
    """None, or an integer >= 0 (Python or numpy; not bool, float or str)."""
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):  # INTEGER_TYPES
        raise TypeError(f"{name} must be an integer or None, got {_show(value)} ({_kind(value, 'an int')})")
    if value < 0:
        raise ValueError(f"{name} must be >= 0, got {_show(value)}")
    return int(value)


def check_points(name: str, value: object, count: int | None, *, max_abs: float = MAX_POSITION) -> np.ndarray:
    """An (count, 2) array (``count`` None: any (M, 2), M >= 1) of finite real numbers with
    |entries| <= ``max_abs``.

    Returns:
        A float64 copy.

    Raises:
        TypeError: not numeric (strings, objects, booleans, complex numbers).
        ValueError: wrong shape, NaN/inf, or too large; the message names ``name``.
    """
    want = "(M, 2)" if count is None else f"({count}, 2)"
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError, OverflowError) as err:  # ragged nested lists
        raise ValueError(f"{name} must be an {want} array of numbers, got {_show(value)} ({err})") from None
    if arr.dtype == bool or not (
        np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)
    ):
        kind = "complex numbers" if np.iscomplexobj(arr) else f"dtype {arr.dtype}"
        raise TypeError(f"{name} must be an {want} array of numbers (real), got {kind}: {_show(value)}")
    if (
        arr.ndim != 2
        or arr.shape[1] != 2
        or arr.shape[0] < 1
        or (count is not None and arr.shape[0] != count)
    ):
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    arr = arr.astype(np.float64)
    if not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name} must be finite, got {arr[tuple(bad)]!r} at row {bad[0]}")
    if np.abs(arr).max(initial=0.0) > max_abs:
        raise ValueError(f"{name} entries must be within +-{max_abs:g}, got {np.abs(arr).max():g}")
    return arr


def check_point(name: str, value: object, *, max_abs: float = MAX_POSITION) -> tuple[float, float]:
    """An (x, y) pair of finite real numbers within +-``max_abs`` (metres), as floats."""
    want = f"{name} must be a finite (x, y) pair of numbers (metres) within +-{max_abs:g}"
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
        raise ValueError(f"{want}, got {_show(value)}")
    try:
        x, y = check_points(name, [value], 1, max_abs=max_abs)[0]
    except TypeError:
        raise TypeError(f"{want}, got {_show(value)}") from None
    except ValueError:
        raise ValueError(f"{want}, got {_show(value)}") from None
    return (float(x), float(y))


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


#: Bytes per node of one grid level while ``contour_field.build_table`` computes it (its
#: temporaries), and per node of the tables kept (two forces x GRID_LEVELS x (16 + 1) bytes per
#: shape), measured: 1.39 GiB peak at grid_resolution=1024, 5.41 GiB at 2048 (issue 22).
GRID_BUILD_BYTES_PER_NODE = 1400
GRID_TABLE_BYTES_PER_NODE = 136


def estimate_bytes(
    num_worlds: int,
    num_robots: int,
    num_contour_points: int,
    *,
    metric_window: int = 0,
    obstacle_points: int = 0,
    dense_pairs: bool = True,
    vertices: int = 0,
    obstacle_vertices: int = 0,
    num_neighbours: int = 0,
    num_obstacle_points: int = 0,
    grid_resolution: int = 0,
    num_shapes: int = 1,
) -> dict[str, int]:
    """Rough bytes of the arrays a configuration allocates, by the option that drives them.

    - ``num_robots``: pair arrays (E, N, N) of distances and flags (with ``dense_pairs=False``
      the cell list's pairs, a few hundred per robot at most in its blocks);
    - ``num_contour_points``: contour samples (E, K, 2), tangents, weights and their copies;
    - ``vertices``: the (E, N, M) projections onto the target's M edges (nearest point,
      inside test) and ``obstacle_vertices`` onto every obstacle edge;
    - ``obstacles``: the (E, N, P) distances to the P obstacle samples;
    - ``num_neighbours`` / ``num_obstacle_points``: the observation's (E, N, k, 5) / (E, N, m, 3)
      slots and the index, distance and relative-position arrays behind them;
    - ``grid_resolution`` (0: exact contour forces): the grid tables' build and the tables kept;
    - ``dt``: the metrics' tail ring buffer.
    """
    E, N, K = int(num_worlds), int(num_robots), int(num_contour_points)
    pairs = E * N * N * 88 if dense_pairs else E * N * 4096  # ~ten float64 and bool (E, N, N) arrays
    n2 = int(grid_resolution) ** 2
    return {
        "num_robots": pairs,
        "num_contour_points": E * K * 8 * 8,
        "vertices": E * N * int(vertices) * 64,
        "obstacles": E * N * (int(obstacle_points) * 24 + int(obstacle_vertices) * 64),
        "num_neighbours": E * N * int(num_neighbours) * 120,
        "num_obstacle_points": E * N * int(num_obstacle_points) * 64,
        "grid_resolution": n2 * (GRID_BUILD_BYTES_PER_NODE + GRID_TABLE_BYTES_PER_NODE * int(num_shapes)),
        "dt": E * int(metric_window) * 16,
    }


def check_work(parts: dict[str, int], *, limit: int = MAX_STEP_WORK, context: str = "") -> None:
    """Raise ValueError if one step of one world evaluates more than ``limit`` robot-sample pairs
    (``parts``: option name -> pairs), naming the largest part: such a step would take seconds."""
    total = sum(parts.values())
    if total > limit:
        worst = max(parts, key=parts.__getitem__)
        raise ValueError(
            f"this configuration evaluates about {total:.3g} robot-sample pairs per step and world ({context}), "
            f"more than the {limit:.3g} limit (MAX_STEP_WORK, about a second a step); most of them from {worst}: "
            "reduce it"
        )


def check_memory(parts: dict[str, int], *, limit: int = MAX_BYTES, context: str = "") -> None:
    """Raise ValueError if the estimated bytes exceed ``limit``, naming the largest part."""
    total = sum(parts.values())
    if total > limit:
        worst = max(parts, key=parts.__getitem__)
        raise ValueError(
            f"this configuration needs about {total / 2**30:.1f} GiB per step ({context}), more than the "
            f"{limit / 2**30:.0f} GiB limit; most of it from {worst}: reduce it (or the number of worlds)"
        )
