"""A safety filter for any policy: control barrier functions on the applied force (not in the paper).

Safety barrier certificates for double integrators (L. Wang, A. D. Ames, M. Egerstedt, "Safety
Barrier Certificates for Collisions-Free Multirobot Systems", IEEE T-RO 33(3), 2017), applied
to this env's robots, m dv/dt = u - b v with ||u|| <= m a_max (eqs. 1-4, 43). The policy's force
u (the env's applied force, after the actuator limit) is replaced by the force nearest to it
that keeps every barrier condition the robot senses:

    min ||u' - u||^2   s.t.   g_k . u' >= c_k  (each sensed pair and obstacle edge),  ||u'|| <= m a_max

| constraint            | barrier h (m/s)                                   | robot i's half-plane            |
|-----------------------|---------------------------------------------------|---------------------------------|
| robot pair i, j       | sqrt(4 a (d - D_r)) + n . dv                      | n . u_i >= m b_ij / 2 + b n.v_i |
| obstacle / wall edge  | sqrt(2 a (d - D_o)) + n . v_i                     | n . u_i >= m b_io + b n . v_i   |

with d the centre distance (to robot j, or to the nearest point z of an obstacle or wall edge),
n = (p_i - p_j) / d (or (p_i - z) / d), dv = v_i - v_j, a = a_max, D_r = collision distance +
``safety_margin`` and D_o = body radius + ``safety_margin`` (so the margin is the gap kept between
two bodies, or between a body and a wall), and the condition dh/dt >= -gamma h (gamma =
``safety_gain``, 1/s) written out for the relative acceleration dv/dt = (u_i - u_j)/m - b dv/m:

    b_ij = -gamma h - (||dv||^2 - (n.dv)^2) / d - 2 a (n.dv) / sqrt(4 a (d - D_r))
    b_io = -gamma h - a (n.v_i) / sqrt(2 a (d - D_o))          (an edge is flat: no curvature term)

h >= 0 says the two can still brake to a stop before the gap closes to the margin, at a
deceleration of a each (Wang et al.'s h_ij with alpha_i = alpha_j = a_max); the pair's condition
is split evenly, each robot taking half (Wang et al.'s decentralised form), an obstacle's is the
robot's alone. Wang et al. use the class-K function gamma h^3; we use gamma h (any extended
class-K function keeps the safe set invariant, Ames et al. 2017), whose gain has a unit (1/s)
and a meaning (the rate at which the braking slack may be used up). Inside the margin (d < D)
sqrt(.) is taken of |d - D| with the sign of d - D, so h < 0 and the condition pushes the bodies
apart.

Decentralised: robot i uses only what it senses within the sensing radius R_obs (the env's
``sensing_radius``, default R_s): the neighbours' relative positions and velocities and the
obstacle and wall edges (their nearest points). Constraints that no force within the actuator
limit can violate (c_k <= -m a_max) are dropped; of the rest a robot keeps the
``MAX_CONSTRAINTS`` most demanding (largest c_k).

Solved per robot in closed form, batched over every robot of every world at once: in the plane
the projection's active set is at most two constraints, so the optimum is among u itself, the
projections onto each line, the intersections of two lines, and the intersections of a line with
the circle ||u|| = m a_max; the nearest feasible candidate is the exact answer. When no force
within the actuator limit meets every constraint (*infeasible*), the filter relaxes every c_k by
the least common slack s that makes them feasible (found by bisection, ``BISECTION_STEPS``) and
applies the force nearest u under the relaxed constraints: the least-violating force, counted in
``filter_infeasible_rate``. A robot whose force already meets its constraints keeps it bit for
bit.

    from swarm_env import formation_v1
    env = formation_v1.parallel_env("bench_crowd", safety_filter=True, safety_margin=0.2)
    env.unwrapped.metrics()["filter_intervention_rate"]

Metrics (``swarm_env.metrics``, in every episode's ``metrics`` when the filter is on):
``filter_intervention_rate`` (fraction of robot-steps whose force it changed),
``filter_mean_correction`` (mean over robot-steps of ||u' - u|| / (m a_max)),
``filter_infeasible_rate`` (fraction of robot-steps it found infeasible).

Discrete time: the guarantee above is the continuous-time one, and the env holds the force over
a step of dt, so a gap can close by up to about a dt^2 / 2 per robot more than the barrier
foresaw (measured at dt = 0.05 s: 1-3 mm past the margin without a buffer). D_r and D_o
therefore carry a buffer of a dt^2 (pairs) and a dt^2 / 2 (walls) beyond the margin: 17.5 mm
and 8.75 mm at the default a = 7 m/s^2, dt = 0.05 s. tests/swarm_env/test_safety.py checks that
head-on pairs and robots driven into a wall keep the margin. Solid contacts (``contacts``)
stay the physics' own net under it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields

import numpy as np

from swarm_env.forces import limit_norm
from swarm_env.neighbours import PairView, pairs_within
from swarm_env.validation import check_number

__all__ = [
    "SafetyConfig",
    "SafetyFilter",
    "FilterStats",
    "SAFETY_OPTION_NAMES",
    "FILTER_METRICS",
    "DEFAULT_MARGIN",
    "DEFAULT_GAIN",
    "MAX_CONSTRAINTS",
    "MAX_GAIN_STEP",
    "BISECTION_STEPS",
]

DEFAULT_MARGIN = 0.25
"""Default ``safety_margin`` (m): the gap kept between two bodies, or a body and a wall."""

DEFAULT_GAIN = 2.0
"""Default ``safety_gain`` gamma (1/s) of the condition dh/dt >= -gamma h."""

MAX_CONSTRAINTS = 8
"""Constraints a robot keeps per step (the most demanding); the candidates grow as its square."""

MAX_GAIN_STEP = 0.25
"""Largest safety_gain * dt: dh/dt >= -gamma h held over a step of dt overshoots the margin beyond
the buffer when gamma dt is large (measured at dt = 0.05 s: gamma = 10, gamma dt = 0.5, closes
2 mm past it; gamma = 2 keeps it)."""

BISECTION_STEPS = 30
"""Bisection steps of the least common slack of an infeasible robot (to 1e-9 of the initial bracket)."""

#: the metrics the filter adds to ``env.unwrapped.metrics()`` (when it is on)
FILTER_METRICS = ("filter_intervention_rate", "filter_mean_correction", "filter_infeasible_rate")

_TOL = 1e-9  # feasibility tolerance, relative to m a_max
_SQRT_FLOOR = 1e-9  # m/s: the braking term's denominator at the margin itself


@dataclass(frozen=True)
class SafetyConfig:
    """The env options of the filter, parsed once (``SafetyConfig.from_options``).

    Attributes:
        safety_filter: apply the filter to every applied force (default False: bit for bit off).
        safety_margin: the gap (m, >= 0) kept between two bodies or a body and a wall.
        safety_gain: gamma (1/s, > 0) of dh/dt >= -gamma h; larger intervenes later.
    """

    safety_filter: bool = False
    safety_margin: float = DEFAULT_MARGIN
    safety_gain: float = DEFAULT_GAIN

    def __post_init__(self) -> None:
        if not isinstance(self.safety_filter, (bool, np.bool_)):
            raise TypeError(f"safety_filter must be True or False, got {self.safety_filter!r}")
        object.__setattr__(self, "safety_filter", bool(self.safety_filter))
        object.__setattr__(self, "safety_margin", check_number("safety_margin", self.safety_margin))
        object.__setattr__(self, "safety_gain", check_number("safety_gain", self.safety_gain, positive=True))

    @classmethod
    def from_options(cls, options: Mapping) -> SafetyConfig:
        """From the env options ``safety_filter``, ``safety_margin``, ``safety_gain`` (a subset);
        a margin or gain given without ``safety_filter=True`` raises (it would do nothing)."""
        given = {k: options[k] for k in SAFETY_OPTION_NAMES if k in options}
        config = cls(**given)  # types and ranges first
        idle = sorted(k for k in given if k != "safety_filter")
        if idle and not config.safety_filter:
            raise ValueError(f"{', '.join(idle)} given without safety_filter=True: it would have no effect")
        return config


SAFETY_OPTION_NAMES = tuple(f.name for f in fields(SafetyConfig))


@dataclass(frozen=True)
class FilterStats:
    """One filtered step of E worlds of N robots.

    Attributes:
        changed: (E, N) bool, the filter changed the robot's force.
        correction: (E, N) ||u' - u|| / (m a_max) (0 where unchanged).
        infeasible: (E, N) bool, no force within the actuator limit met the robot's constraints.
    """

    changed: np.ndarray
    correction: np.ndarray
    infeasible: np.ndarray


class SafetyFilter:
    """The barrier-certificate filter of one robot type and obstacle layout (module docstring).

    Args:
        mass, friction, a_max: the robot (kg, N s/m, m/s^2); m a_max is the actuator limit.
        collision_distance: centre distance (m) at which two robots collide (d_t or 2 r).
        body_radius: r (m); a body touches a wall at centre distance r.
        obstacles: polygons (M, 2) of the obstacles and walls (world frame, static).
        sensing_radius: R_obs (m): what a robot senses.
        margin, gain: ``safety_margin`` (m) and ``safety_gain`` (1/s).
        dt: the env's step (s): the force is held over it, so the barriers keep a buffer of
            a_max dt^2 (pairs: both may close at a_max) or a_max dt^2 / 2 (walls) beyond the margin
            (module docstring, "Discrete time"); 0 for none.

    Raises:
        ValueError: the pair distance kept (collision distance + margin) is not below the
            sensing radius (a robot could not see a neighbour before it is too close).
    """

    def __init__(
        self,
        *,
        mass: float,
        friction: float,
        a_max: float,
        collision_distance: float,
        body_radius: float,
        obstacles: Sequence[np.ndarray],
        sensing_radius: float,
        margin: float = DEFAULT_MARGIN,
        gain: float = DEFAULT_GAIN,
        dt: float = 0.0,
    ) -> None:
        self.mass, self.friction, self.a_max = float(mass), float(friction), float(a_max)
        self.max_force = self.mass * self.a_max
        self.margin = check_number("safety_margin", margin)
        self.gain = check_number("safety_gain", gain, positive=True)
        self.sensing_radius = float(sensing_radius)
        buffer = self.a_max * float(dt) ** 2
        self.pair_distance = float(collision_distance) + self.margin + buffer  # D_r
        self.wall_distance = float(body_radius) + self.margin + 0.5 * buffer  # D_o
        if not self.pair_distance < self.sensing_radius:
            raise ValueError(
                f"safety_margin={self.margin:g} m: the pair distance it keeps, collision distance "
                f"{collision_distance:g} + margin (+ a_max dt^2) = {self.pair_distance:g} m, must be below the "
                f"sensing radius {self.sensing_radius:g} m (sensing_radius=) so a robot sees a "
                "neighbour before it is too close"
            )
        if self.gain * float(dt) > MAX_GAIN_STEP:
            raise ValueError(
                f"safety_gain={self.gain:g} 1/s with dt={float(dt):g} s: gain * dt = {self.gain * dt:g} "
                f"must be at most {MAX_GAIN_STEP:g} (the barrier may not be used up faster than a step "
                f"resolves it); use safety_gain <= {MAX_GAIN_STEP / dt:g}"
            )
        polys = [np.asarray(v, dtype=np.float64) for v in obstacles]
        if polys:
            self._edge_a = np.concatenate(polys)
            self._edge_b = np.concatenate([np.roll(v, -1, axis=0) for v in polys])
        else:
            self._edge_a = self._edge_b = np.zeros((0, 2))

    @classmethod
    def for_core(cls, core, config: SafetyConfig | None = None) -> SafetyFilter:
        """The filter of a ``SwarmCore``'s robots, obstacles and walls, with its env options
        (or ``config``'s margin and gain)."""
        robot, cfg = core.scenario.robot, config or core.config.safety
        return cls(
            mass=robot.mass,
            friction=robot.friction,
            a_max=robot.a_max,
            collision_distance=robot.collision_distance,
            body_radius=robot.body_radius,
            obstacles=core.world.obstacle_polygons,
            sensing_radius=core.config.sensing_radius,
            margin=cfg.safety_margin,
            gain=cfg.safety_gain,
            dt=core.scenario.dt,
        )

    # ------------------------------------------------------------------ constraints
    def constraints(
        self, positions: np.ndarray, velocities: np.ndarray, pairs: PairView | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every robot's sensed half-planes g . u >= c that the actuator limit does not already
        satisfy: (robot, g, c) with robot (C,) flat indices e N + i, g (C, 2) unit normals and
        c (C,) N. ``pairs`` (the step's ``PairView`` of ``positions``) saves the pair search."""
        E, N, _ = positions.shape
        p = positions.reshape(-1, 2)
        v = velocities.reshape(-1, 2)
        m, b, a, F = self.mass, self.friction, self.a_max, self.max_force
        if pairs is not None and pairs.sensing_radius == self.sensing_radius:
            e, i, j, d = pairs.within(self.sensing_radius)
        else:
            e, i, j, d = pairs_within(positions, self.sensing_radius)
        ri, rj = e * N + i, e * N + j
        n = (p[ri] - p[rj]) / np.maximum(d, 1e-12)[:, None]
        dv = v[ri] - v[rj]
        ddot = (n * dv).sum(-1)
        tangential = np.maximum((dv * dv).sum(-1) - ddot * ddot, 0.0) / np.maximum(d, 1e-12)
        s = _signed_sqrt(4.0 * a * (d - self.pair_distance))
        h = s + ddot
        rate = -self.gain * h - tangential - 2.0 * a * ddot / np.maximum(np.abs(s), _SQRT_FLOOR)
        c_i = 0.5 * m * rate + b * (n * v[ri]).sum(-1)
        c_j = 0.5 * m * rate - b * (n * v[rj]).sum(-1)
        robot = [ri, rj]
        g = [n, -n]
        c = [c_i, c_j]
        if len(self._edge_a):
            r_o, g_o, c_o = self._wall_constraints(p, v)
            robot.append(r_o)
            g.append(g_o)
            c.append(c_o)
        robot_all, g_all, c_all = np.concatenate(robot), np.concatenate(g), np.concatenate(c)
        keep = c_all > -F * (1.0 - _TOL)
        return robot_all[keep], g_all[keep], c_all[keep]

    def _wall_constraints(self, p: np.ndarray, v: np.ndarray):
        """(robot, g, c) of every robot-edge pair within the sensing radius (flat robots)."""
        m, b, a = self.mass, self.friction, self.a_max
        A, B = self._edge_a, self._edge_b
        ab = B - A  # (G, 2)
        rel = p[:, None, :] - A[None]  # (R, G, 2)
        den = np.maximum((ab * ab).sum(-1), 1e-300)
        t = np.clip((rel * ab[None]).sum(-1) / den, 0.0, 1.0)
        diff = rel - t[..., None] * ab[None]
        d = np.sqrt((diff * diff).sum(-1))  # (R, G)
        r, k = np.nonzero((d < self.sensing_radius) & (d > 1e-12))
        dd = d[r, k]
        n = diff[r, k] / dd[:, None]
        ddot = (n * v[r]).sum(-1)
        s = _signed_sqrt(2.0 * a * (dd - self.wall_distance))
        h = s + ddot
        rate = -self.gain * h - a * ddot / np.maximum(np.abs(s), _SQRT_FLOOR)
        return r, n, m * rate + b * ddot

    # ------------------------------------------------------------------ the filter
    def filter(
        self,
        positions: np.ndarray,
        velocities: np.ndarray,
        force: np.ndarray,
        pairs: PairView | None = None,
    ) -> tuple[np.ndarray, FilterStats]:
        """The filtered force (E, N, 2) and its ``FilterStats``.

        Args:
            positions, velocities: (E, N, 2) the current state.
            force: (E, N, 2) the force command (before the actuator limit, which the filter
                applies first: a robot it changes gets a force within the limit).
            pairs: optional ``PairView`` of ``positions`` (the step's).

        Returns:
            (u', stats): u' is ``force`` itself, bit for bit, for every robot whose limited
            force already meets its constraints.
        """
        E, N, _ = force.shape
        F = self.max_force
        out = np.array(force, dtype=np.float64, copy=True)
        changed = np.zeros(E * N, dtype=bool)
        correction = np.zeros(E * N)
        infeasible = np.zeros(E * N, dtype=bool)
        robot, g, c = self.constraints(positions, velocities, pairs)
        if len(robot):
            rows, G, Cc = _pad_per_robot(robot, g, c, F)
            u0 = limit_norm(out.reshape(-1, 2)[rows], F)
            # only the robots whose force breaks a condition are projected (most keep theirs)
            broken = ((G * u0[:, None, :]).sum(-1) < Cc - _TOL * F).any(-1)
            rows, G, Cc, u0 = rows[broken], G[broken], Cc[broken], u0[broken]
            u, ok = _project(u0, G, Cc, F)
            bad = ~ok
            if bad.any():
                u[bad] = _least_violating(u0[bad], G[bad], Cc[bad], F)
            delta = u - u0
            norm = np.sqrt((delta * delta).sum(-1))
            moved = norm > 0.0
            flat = out.reshape(-1, 2)
            flat[rows[moved]] = u[moved]
            changed[rows] = moved
            correction[rows] = norm / F
            infeasible[rows] = bad
        stats = FilterStats(changed.reshape(E, N), correction.reshape(E, N), infeasible.reshape(E, N))
        return out, stats


def _signed_sqrt(x: np.ndarray) -> np.ndarray:
    return np.copysign(np.sqrt(np.abs(x)), x)


def _pad_per_robot(robot: np.ndarray, g: np.ndarray, c: np.ndarray, F: float):
    """Group the constraints by robot: rows (R,) the robots with any, G (R, C, 2), c (R, C),
    the ``MAX_CONSTRAINTS`` largest c of each first; padding g = 0, c = -2F (always met)."""
    order = np.lexsort((-c, robot))
    robot, g, c = robot[order], g[order], c[order]
    rows, start, count = np.unique(robot, return_index=True, return_counts=True)
    rank = np.arange(len(robot)) - np.repeat(start, count)
    C = int(min(MAX_CONSTRAINTS, count.max()))
    keep = rank < C
    slot = np.repeat(np.arange(len(rows)), count)[keep]
    G = np.zeros((len(rows), C, 2))
    Cc = np.full((len(rows), C), -2.0 * F)
    G[slot, rank[keep]] = g[keep]
    Cc[slot, rank[keep]] = c[keep]
    return rows, G, Cc


def _project(u0: np.ndarray, G: np.ndarray, c: np.ndarray, F: float) -> tuple[np.ndarray, np.ndarray]:
    """The point nearest u0 (R, 2) with G_k . u >= c_k for all k and ||u|| <= F, by enumerating
    the candidates of every active set of at most two constraints (module docstring).

    Returns (u (R, 2), feasible (R,)); where infeasible u is u0."""
    R, C = c.shape
    real = c > -1.5 * F  # not padding
    cands = [u0[:, None, :]]
    valid = [np.ones((R, 1), dtype=bool)]
    gu = (G * u0[:, None, :]).sum(-1)
    cands.append(u0[:, None, :] + (c - gu)[..., None] * G)  # onto each line
    valid.append(real)
    if C >= 2:  # two lines
        k, l = np.triu_indices(C, 1)
        gk, gl, ck, cl = G[:, k], G[:, l], c[:, k], c[:, l]
        det = gk[..., 0] * gl[..., 1] - gk[..., 1] * gl[..., 0]
        ok = (np.abs(det) > 1e-12) & real[:, k] & real[:, l]
        det = np.where(ok, det, 1.0)
        x = (ck * gl[..., 1] - cl * gk[..., 1]) / det
        y = (gk[..., 0] * cl - gl[..., 0] * ck) / det
        cands.append(np.stack([x, y], axis=-1))
        valid.append(ok)
    disc = F * F - c * c  # a line and the circle
    ok = (disc >= 0.0) & real
    t = np.sqrt(np.maximum(disc, 0.0))[..., None]
    foot = c[..., None] * G
    perp = np.stack([-G[..., 1], G[..., 0]], axis=-1)
    cands += [foot + t * perp, foot - t * perp]
    valid += [ok, ok]
    pts = np.concatenate(cands, axis=1)  # (R, Q, 2)
    usable = np.concatenate(valid, axis=1)
    slack = pts[..., 0, None] * G[:, None, :, 0] + pts[..., 1, None] * G[:, None, :, 1] - c[:, None, :]
    tol = _TOL * F
    feasible = usable & (slack >= -tol).all(-1) & ((pts * pts).sum(-1) <= (F * (1.0 + _TOL)) ** 2)
    dist = ((pts - u0[:, None, :]) ** 2).sum(-1)
    dist = np.where(feasible, dist, np.inf)
    best = np.argmin(dist, axis=1)
    found = feasible[np.arange(R), best]
    u = np.where(found[:, None], pts[np.arange(R), best], u0)
    return u, found


def _least_violating(u0: np.ndarray, G: np.ndarray, c: np.ndarray, F: float) -> np.ndarray:
    """For robots with no feasible force: the force nearest u0 under the constraints relaxed by
    the least common slack s (bisection; at s = max c + F every force in the disc meets them)."""
    real = c > -1.5 * F
    lo = np.zeros(len(u0))
    hi = np.where(real, c, -np.inf).max(axis=1) + F
    for _ in range(BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        _, ok = _project(u0, G, np.where(real, c - mid[:, None], c), F)
        hi = np.where(ok, mid, hi)
        lo = np.where(ok, lo, mid)
    u, _ = _project(u0, G, np.where(real, c - hi[:, None], c), F)
    return u
