"""Physical contacts: solid obstacles and walls, and the optional robot-robot contact model.

The paper's robots are point masses (section 2, eqs. 1-4): bodies may overlap and obstacles are
felt only through the repulsion of eqs. 40-41. Here a robot is a disc of ``body_radius`` r and
``World.step`` resolves contacts inside every sub-step, after the semi-implicit Euler update
(eq. 20) has predicted the new positions:

1. obstacles and walls (always), step 3 below, first;
2. robot-robot (``contacts="solid"`` only): the pairs closer than 2 r (1 + ``PAIR_MARGIN``)
   are split into matchings (``_colours``: no robot twice in one), and Gauss-Seidel sweeps
   visit the matchings in turn, pushing every overlapping pair apart along its centre line by
   half the overlap each (equal masses: the pair's centre of mass does not move; a robot held
   by an obstacle is of infinite mass, its partner takes the whole overlap); every sweep ends
   with one projection of the robots near an obstacle out of it, and a robot touching one is
   held from then on, so the wall pushes back through a stack within the sub-step. At most
   ``ROBOT_ITERATIONS`` sweeps, fewer once the deepest overlap is below ``ROBOT_TOLERANCE``
   2 r. Then ``VELOCITY_ITERATIONS`` Gauss-Seidel sweeps of equal and opposite normal
   impulses remove each touching pair's approaching relative velocity (times 1 + e,
   restitution e), so each contact conserves momentum; Coulomb friction (``contact_friction``
   mu) takes at most mu times the normal impulse off the tangential relative velocity; each
   sweep ends with the walls' impulses on the robots touching one, so a jam comes to rest.
3. obstacles and walls (always, and again after step 2): a swept test along each robot's motion of the sub-step (its
   centre's segment from the start of the sub-step to the predicted position) against every
   obstacle edge; a robot whose centre would cross an edge stops just before the first
   crossing. This is what prevents tunnelling: it holds for any speed, ``dt`` and
   ``substeps`` validation accepts and for walls of any thickness, with no extra sub-steps.
   Then ``OBSTACLE_ITERATIONS`` projections push the disc out of its deepest edge (alternating
   projections: a concave corner is resolved in two), removing the normal velocity into the
   edge (times 1 + e) and at most mu (1 + e) |v_n| of the tangential one. A robot still deeper
   than ``FALLBACK_DEPTH`` r after them (a corner sharper than the iterations resolve) goes
   back to where it started the sub-step, at rest.

Obstacles win over robots: they are resolved last, so a crowd can never push a robot into a
wall. Restitution e in [0, 1] (0: plastic, the default) and mu >= 0 (0: frictionless sliding,
the default); neither can add speed.

Every function is batched over worlds and robots (flat (M, 2) arrays, M = E N) and obstacle
edges (G); the only Python loops are over the fixed number of iterations. Robot pairs come
from ONE function, ``find_pairs``: the dense (E, N, N) distances up to
``neighbours.DENSE_MAX_ROBOTS`` robots, the cell list above (O(N)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_env import neighbours

__all__ = [
    "CONTACT_MODES",
    "ROBOT_ITERATIONS",
    "OBSTACLE_ITERATIONS",
    "FALLBACK_DEPTH",
    "TOUCH_SLOP",
    "ObstacleEdges",
    "obstacle_edges",
    "find_pairs",
    "resolve_robots",
    "resolve_obstacles",
    "obstacle_depth",
    "robot_overlap",
]

CONTACT_MODES = ("none", "solid")
ROBOT_ITERATIONS = 64  # at most this many Gauss-Seidel sweeps of the robot-robot position correction
ROBOT_TOLERANCE = 0.002  # x 2 r: the sweeps stop once the deepest overlap is below this
MAX_COLOURS = 16  # matchings the Gauss-Seidel sweeps visit in turn (more pairs: one shared group)
ROUNDS = 2  # robot passes per sub-step, each followed by an obstacle pass (the held set updated)
VELOCITY_ITERATIONS = 8  # Gauss-Seidel sweeps of the robot-robot velocity impulses (at most)
OBSTACLE_ITERATIONS = 4  # projections out of the deepest edge per sub-step
FALLBACK_DEPTH = 0.005  # x r: deeper than this after the projections -> back to the sub-step start
TOUCH_SLOP = 1e-6  # x r: a body within this of touching counts as touching (resting contact)
PAIR_MARGIN = 0.1  # pairs are found within 2 r (1 + PAIR_MARGIN) (the corrections move robots)


@dataclass(frozen=True)
class ObstacleEdges:
    """Every obstacle and wall edge of a world, flattened: ``a``, ``b`` (G, 2) the endpoints,
    ``normal`` (G, 2) the outward unit normals (polygons counter-clockwise), ``starts`` (O,)
    the first edge of each obstacle (edges of one obstacle are contiguous), ``lo``, ``hi``
    (O, 2) each obstacle's bounding box."""

    a: np.ndarray
    b: np.ndarray
    normal: np.ndarray
    starts: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    @property
    def thinnest(self) -> float:
        """The smallest bounding-box side of any obstacle (m), for documentation."""
        return float(np.min(self.hi - self.lo))


def obstacle_edges(polygons: list[np.ndarray]) -> ObstacleEdges | None:
    """The edges of counter-clockwise polygons (M_o, 2), or None without obstacles."""
    if not polygons:
        return None
    a = np.concatenate([np.asarray(v, dtype=np.float64) for v in polygons])
    b = np.concatenate([np.roll(np.asarray(v, dtype=np.float64), -1, axis=0) for v in polygons])
    e = b - a
    length = np.hypot(e[:, 0], e[:, 1])
    normal = np.stack([e[:, 1], -e[:, 0]], axis=-1) / length[:, None]
    counts = np.array([len(v) for v in polygons])
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    lo = np.stack([np.min(v, axis=0) for v in polygons])
    hi = np.stack([np.max(v, axis=0) for v in polygons])
    return ObstacleEdges(a, b, normal, starts, lo, hi)


# ----------------------------------------------------------------------------- obstacles
def _near_boxes(lo: np.ndarray, hi: np.ndarray, edges: ObstacleEdges) -> np.ndarray:
    """(M,) bool: the box [lo, hi] (M, 2) overlaps some obstacle's bounding box."""
    ov = (lo[:, None, :] <= edges.hi[None]) & (hi[:, None, :] >= edges.lo[None])
    return np.any(ov[..., 0] & ov[..., 1], axis=1)


def _nearest_edge(points: np.ndarray, edges: ObstacleEdges):
    """For points (m, 2): the distance to the nearest edge (m,), the nearest point (m, 2), that
    edge's outward normal (m, 2), and whether the point is inside an obstacle (m,)."""
    ab = edges.b - edges.a  # (G, 2)
    rel = points[:, None, :] - edges.a[None]  # (m, G, 2)
    den = np.maximum(ab[:, 0] ** 2 + ab[:, 1] ** 2, 1e-300)
    s = np.clip((rel[..., 0] * ab[:, 0] + rel[..., 1] * ab[:, 1]) / den, 0.0, 1.0)  # (m, G)
    dx = rel[..., 0] - s * ab[:, 0]
    dy = rel[..., 1] - s * ab[:, 1]
    d2 = dx * dx + dy * dy
    k = np.argmin(d2, axis=1)
    rows = np.arange(len(points))
    d = np.sqrt(d2[rows, k])
    q = edges.a[k] + s[rows, k][:, None] * ab[k]
    # crossing number per obstacle: a horizontal ray to +x from the point
    ay, by = edges.a[:, 1], edges.b[:, 1]
    py = points[:, 1:2]
    straddle = (ay[None] > py) != (by[None] > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = edges.a[:, 0] + (py - ay) * ab[:, 0] / np.where(by != ay, by - ay, 1.0)
    crossing = straddle & (points[:, 0:1] < x_cross)
    inside = np.any(np.add.reduceat(crossing.astype(np.int64), edges.starts, axis=1) % 2 == 1, axis=1)
    return d, q, edges.normal[k], inside


def _first_crossing(p0: np.ndarray, p1: np.ndarray, edges: ObstacleEdges) -> np.ndarray:
    """(m,) the fraction t in [0, 1] of the segment p0 -> p1 (m, 2) where it first crosses an
    edge, inf where it crosses none (parallel segments do not cross)."""
    d = p1 - p0  # (m, 2)
    e = edges.b - edges.a  # (G, 2)
    w = edges.a[None] - p0[:, None, :]  # (m, G, 2)
    den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    ok = den != 0
    safe = np.where(ok, den, 1.0)
    t = (w[..., 0] * e[None, :, 1] - w[..., 1] * e[None, :, 0]) / safe
    s = (w[..., 0] * d[:, None, 1] - w[..., 1] * d[:, None, 0]) / safe
    hit = ok & (t >= 0) & (t <= 1) & (s >= 0) & (s <= 1)
    return np.min(np.where(hit, t, np.inf), axis=1)


def _bounce(v: np.ndarray, n: np.ndarray, on: np.ndarray, restitution: float, friction: float) -> np.ndarray:
    """Velocities (m, 2) after a contact of normal n (m, 2) where ``on``: the approaching
    normal component reversed times e, the tangential one reduced by mu (1 + e) |v_n| (>= 0)."""
    vn = v[:, 0] * n[:, 0] + v[:, 1] * n[:, 1]
    hit = on & (vn < 0)
    if not hit.any():
        return v
    jn = np.where(hit, -(1.0 + restitution) * vn, 0.0)  # >= 0, the normal impulse per unit mass
    out = v + jn[:, None] * n
    if friction > 0:
        vt = out - (out[:, 0] * n[:, 0] + out[:, 1] * n[:, 1])[:, None] * n
        speed = np.hypot(vt[:, 0], vt[:, 1])
        keep = np.where(
            speed > 0, np.maximum(speed - friction * jn, 0.0) / np.where(speed > 0, speed, 1.0), 1.0
        )
        out = out - (1.0 - keep)[:, None] * vt
    return out


def resolve_obstacles(
    p0: np.ndarray,
    p1: np.ndarray,
    v: np.ndarray,
    edges: ObstacleEdges | None,
    radius: float,
    restitution: float = 0.0,
    friction: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions and velocities (E, N, 2) after the sub-step's move p0 -> p1 against solid
    obstacles (module docstring, step 2), and (E, N) bool: the body touches one. Only robots
    whose swept box reaches an obstacle's bounding box are tested."""
    touch = np.zeros(p1.shape[:-1], dtype=bool)
    if edges is None:
        return p1, v, touch
    shape = p1.shape
    P0, P1, V = p0.reshape(-1, 2), p1.reshape(-1, 2), v.reshape(-1, 2)
    r = float(radius)
    idx = np.flatnonzero(_near_boxes(np.minimum(P0, P1) - r, np.maximum(P0, P1) + r, edges))
    if idx.size == 0:
        return p1, v, touch
    q0, q, w = P0[idx], P1[idx], V[idx]
    step = q - q0
    length = np.hypot(step[:, 0], step[:, 1])
    t = _first_crossing(q0, q, edges)
    hit = np.isfinite(t)
    if hit.any():
        back = np.where(length > 0, 1e-6 * r / np.where(length > 0, length, 1.0), 0.0)
        frac = np.where(hit, np.maximum(t - back, 0.0), 1.0)
        q = q0 + frac[:, None] * step
    for _ in range(OBSTACLE_ITERATIONS):
        d, near, normal, inside = _nearest_edge(q, edges)
        depth = np.where(inside, r + d, r - d)
        touching = depth > -TOUCH_SLOP * r
        if not touching.any():
            break
        away = q - near
        n = np.where((d > 0)[:, None], away / np.where(d > 0, d, 1.0)[:, None], normal)
        n = np.where(inside[:, None], -n, n)
        q = q + np.where(depth > 0, depth, 0.0)[:, None] * n
        w = _bounce(w, n, touching, restitution, friction)
    d, _, _, inside = _nearest_edge(q, edges)
    stuck = inside | (r - d > FALLBACK_DEPTH * r)
    if stuck.any():
        q = np.where(stuck[:, None], q0, q)
        w = np.where(stuck[:, None], 0.0, w)
    P, Vo = P1.copy(), V.copy()
    P[idx], Vo[idx] = q, w
    touch.reshape(-1)[idx] = np.where(inside, r + d, r - d) > -TOUCH_SLOP * r
    return P.reshape(shape), Vo.reshape(shape), touch


def obstacle_depth(positions: np.ndarray, edges: ObstacleEdges | None, radius: float) -> np.ndarray:
    """(E, N) how deep each body is in an obstacle or wall: r - (signed distance of its centre
    from the nearest obstacle, negative inside); <= 0 when clear (-inf far from every one)."""
    E, N, _ = positions.shape
    out = np.full(E * N, -np.inf)
    if edges is None:
        return out.reshape(E, N)
    P = positions.reshape(-1, 2)
    r = float(radius)
    idx = np.flatnonzero(_near_boxes(P - 2 * r, P + 2 * r, edges))
    if idx.size:
        d, _, _, inside = _nearest_edge(P[idx], edges)
        out[idx] = np.where(inside, r + d, r - d)
    return out.reshape(E, N)


# ----------------------------------------------------------------------------- robots
def find_pairs(
    positions: np.ndarray, cutoff: float, members: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Every pair of robots of one world closer than ``cutoff`` (m), as flat indices a < b
    into the (E N) robots, world-major: ``neighbours.pairs_within`` (the pair seam, which
    alone chooses the dense distances or the cell list) flattened. ``members`` (E, N) bool:
    only pairs of these robots (the bodies in the world, ``swarm_env.membership``)."""
    E, N, _ = positions.shape
    if N < 2:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    e, i, j, _ = neighbours.pairs_within(positions, cutoff)
    a, b = e * N + i, e * N + j
    if members is not None:
        m = np.asarray(members, dtype=bool).reshape(-1)
        keep = m[a] & m[b]
        a, b = a[keep], b[keep]
    return a, b


def _pair_normals(P: np.ndarray, a: np.ndarray, b: np.ndarray):
    """Unit normals a -> b (K, 2) and centre distances (K,); coincident centres get +x."""
    delta = P[b] - P[a]
    d = np.hypot(delta[:, 0], delta[:, 1])
    n = np.where((d > 0)[:, None], delta / np.where(d > 0, d, 1.0)[:, None], np.array([1.0, 0.0]))
    return n, d


def _scatter(
    M: int, a: np.ndarray, b: np.ndarray, vec: np.ndarray, vec_a: np.ndarray | None = None
) -> np.ndarray:
    """(M, 2): -vec summed onto robots a, +vec onto robots b (equal and opposite), or -vec_a
    onto a when given."""
    vec_a = vec if vec_a is None else vec_a
    out = np.empty((M, 2))
    for c in (0, 1):
        out[:, c] = np.bincount(b, vec[:, c], minlength=M) - np.bincount(a, vec_a[:, c], minlength=M)
    return out


def _share(M: int, a: np.ndarray, b: np.ndarray, active: np.ndarray) -> np.ndarray:
    """(K,) 1 / (the larger contact count of the pair's two robots): Jacobi sweeps that never
    over-correct a robot in several contacts, and stay symmetric (momentum is conserved)."""
    count = np.bincount(a[active], minlength=M) + np.bincount(b[active], minlength=M)
    return 1.0 / np.maximum(np.maximum(count[a], count[b]), 1)


def _push_out(q: np.ndarray, edges: ObstacleEdges, r: float) -> tuple[np.ndarray, np.ndarray]:
    """Points (m, 2) moved out of their nearest obstacle edge to a distance r (one projection,
    as in ``resolve_obstacles``), and (m,) bool: the body touches an obstacle there."""
    d, near, normal, inside = _nearest_edge(q, edges)
    depth = np.where(inside, r + d, r - d)
    n = np.where((d > 0)[:, None], (q - near) / np.where(d > 0, d, 1.0)[:, None], normal)
    n = np.where(inside[:, None], -n, n)
    return q + np.where(depth > 0, depth, 0.0)[:, None] * n, depth > -TOUCH_SLOP * r


def _parts(pin: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(K,) the share of a pair's overlap robot a moves: 1/2, 0 if only a is held by a wall
    (infinite mass), 1 if only b is."""
    return np.where(pin[a] & ~pin[b], 0.0, np.where(pin[b] & ~pin[a], 1.0, 0.5))


def _colours(M: int, N: int, a: np.ndarray, b: np.ndarray) -> list[np.ndarray]:
    """The pairs split into matchings (no robot in two pairs of one matching), greedily: in each
    pass every uncoloured pair that is the lowest-numbered uncoloured pair of both its robots
    joins the pass's matching. At most ``MAX_COLOURS`` passes; the rest form one last group
    (still correct, as a Jacobi group with shared corrections)."""
    # a fixed pseudo-random priority (a hash of the pair): the lowest-numbered pair would pick
    # only a handful per pass, as pair numbers follow the robots'
    # of the pair's robots within its world (N robots each), so a world's matchings do not depend
    # on the worlds stepped beside it
    la, lb = (a % N).astype(np.uint64), (b % N).astype(np.uint64)
    key = (la * np.uint64(2654435761) + lb * np.uint64(40503)) % np.uint64(2**31)
    key = (a // N).astype(np.uint64) * np.uint64(2**31) + key
    rank = np.empty(len(a), dtype=np.int64)
    rank[np.argsort(key, kind="stable")] = np.arange(len(a))
    left = np.arange(len(a))
    out = []
    for _ in range(MAX_COLOURS):
        if left.size == 0:
            break
        first = np.full(M, len(a))
        np.minimum.at(first, a[left], rank[left])
        np.minimum.at(first, b[left], rank[left])
        pick = (first[a[left]] == rank[left]) & (first[b[left]] == rank[left])
        out.append(left[pick])
        left = left[~pick]
    if left.size:
        out.append(left)
    return out


def _project_positions(
    P: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    contact: float,
    pin: np.ndarray,
    edges: ObstacleEdges | None,
    r: float,
    groups: list[np.ndarray],
    N: int,
) -> np.ndarray:
    """Positions (M, 2) with the pairs' overlaps projected out: Gauss-Seidel sweeps over the
    pairs' matchings (``_colours``: within one, every robot is in at most one pair, so each
    pair's overlap is removed whole, half by each robot) until the deepest overlap is below
    ``ROBOT_TOLERANCE`` x 2 r or after ``ROBOT_ITERATIONS`` sweeps. A robot held by a wall is
    of infinite mass (its partner takes the whole overlap). With ``edges``, every sweep ends
    with one projection of the robots near an obstacle out of it, and a robot touching one is
    held from then on: the wall pushes back through the stack within the sub-step."""
    M = len(P)
    near = np.zeros(0, dtype=np.int64)
    if edges is not None:
        near = np.flatnonzero(_near_boxes(P - 3.0 * r, P + 3.0 * r, edges))
    pin = pin.copy()
    done = np.zeros(M // N, dtype=bool)  # worlds whose sweeps have converged stay as they are
    # per group, fixed over the sweeps: its pairs' robots and worlds, and whether it is a matching
    # (the last group is not when there are more than MAX_COLOURS: ``_colours``)
    rest = len(groups) > MAX_COLOURS
    split = [(a[g], b[g], a[g] // N, not (rest and k == len(groups) - 1)) for k, g in enumerate(groups)]
    parts = [_parts(pin, ga, gb) for ga, gb, _, _ in split]  # change only when pin does
    world_of_pair = a // N
    for _ in range(ROBOT_ITERATIONS):
        for (ga, gb, wa, matching), part_a in zip(split, parts, strict=True):
            n, d = _pair_normals(P, ga, gb)
            active = (d < contact) & ~done[wa]
            corr = np.where(active, contact - d, 0.0)
            if not matching:
                corr = corr * _share(M, ga, gb, active)
            vec, vec_a = ((1.0 - part_a) * corr)[:, None] * n, (part_a * corr)[:, None] * n
            P += _scatter(M, ga, gb, vec, vec_a)
        if near.size and edges is not None:  # near is empty without edges
            live = near[~done[near // N]]
            P[live], touching = _push_out(P[live], edges, r)
            held = pin[live] | touching
            if (held != pin[live]).any():
                pin[live] = held
                parts = [_parts(pin, ga, gb) for ga, gb, _, _ in split]
        _, d = _pair_normals(P, a, b)
        worst = np.zeros(M // N)
        np.maximum.at(worst, world_of_pair, contact - d)
        done |= worst <= ROBOT_TOLERANCE * contact
        if done.all():
            break
    return P


def _solve_velocities(
    P: np.ndarray,
    V: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    contact: float,
    groups: list[np.ndarray],
    edges: ObstacleEdges | None,
    r: float,
    restitution: float,
    friction: float,
) -> np.ndarray:
    """Velocities (M, 2) after Gauss-Seidel sweeps (over the matchings ``groups``) of equal and
    opposite normal impulses that remove each touching pair's approaching relative velocity
    (times 1 + e; Coulomb friction mu on the tangential one), each sweep ending with the walls'
    impulses on the robots touching one (``_bounce``), so a jam against a wall comes to rest."""
    M = len(P)
    n_all, d_all = _pair_normals(P, a, b)
    touching_all = d_all < contact * (1.0 + TOUCH_SLOP)
    wall = None
    if edges is not None:
        near = np.flatnonzero(_near_boxes(P - 1.5 * r, P + 1.5 * r, edges))
        if near.size:
            d, q, normal, inside = _nearest_edge(P[near], edges)
            n = np.where((d > 0)[:, None], (P[near] - q) / np.where(d > 0, d, 1.0)[:, None], normal)
            on = np.where(inside, r + d, r - d) > -TOUCH_SLOP * r
            wall = (near[on], np.where(inside[:, None], -n, n)[on])
    touching_groups = []  # per group, fixed over the sweeps: its touching pairs, their normals and shares
    for g in groups:
        g = g[touching_all[g]]
        if g.size:
            ga, gb = a[g], b[g]
            touching_groups.append((ga, gb, n_all[g], _share(M, ga, gb, np.ones(len(g), dtype=bool))))
    for _ in range(VELOCITY_ITERATIONS):
        changed = False
        for ga, gb, n, share in touching_groups:
            rel = V[gb] - V[ga]
            vn = rel[:, 0] * n[:, 0] + rel[:, 1] * n[:, 1]
            hit = vn < 0
            if not hit.any():
                continue
            changed = True
            jn = np.where(hit, -0.5 * (1.0 + restitution) * vn * share, 0.0)  # per robot, >= 0
            impulse = jn[:, None] * n
            if friction > 0:
                vt = rel - vn[:, None] * n
                speed = np.hypot(vt[:, 0], vt[:, 1])
                jt = np.minimum(friction * jn, 0.5 * speed * share)
                impulse -= (jt / np.where(speed > 0, speed, 1.0))[:, None] * vt
            V += _scatter(M, ga, gb, impulse)
        if wall is not None and wall[0].size:
            V[wall[0]] = _bounce(
                V[wall[0]], wall[1], np.ones(len(wall[0]), dtype=bool), restitution, friction
            )
        if not changed:
            break
    return V


def resolve_robots(
    p: np.ndarray,
    v: np.ndarray,
    radius: float,
    restitution: float = 0.0,
    friction: float = 0.0,
    pinned: np.ndarray | None = None,
    edges: ObstacleEdges | None = None,
    members: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities (E, N, 2) with solid robot-robot contacts resolved (module
    docstring, step 2). ``pinned`` (E, N) bool: robots resting on an obstacle, which the
    position correction does not move (their partner takes the whole overlap: the wall holds
    them). ``edges``: the obstacles, projected out inside every sweep (robots reaching one are
    held from then on); None leaves them to the caller's ``resolve_obstacles`` pass.
    ``members`` (E, N) bool: only these robots are bodies (``find_pairs``); a failed, stopped
    robot is a member and ``pinned`` (a static body, ``swarm_env.membership``)."""
    shape = p.shape
    M = shape[0] * shape[1]
    contact = 2.0 * float(radius)
    a, b = find_pairs(p, contact * (1.0 + PAIR_MARGIN), members)
    if a.size == 0:
        return p, v
    P, V = p.reshape(-1, 2).copy(), v.reshape(-1, 2).copy()
    pin = np.zeros(M, dtype=bool) if pinned is None else pinned.reshape(-1)
    groups = _colours(M, shape[1], a, b)
    P = _project_positions(P, a, b, contact, pin, edges, float(radius), groups, shape[1])
    V = _solve_velocities(P, V, a, b, contact, groups, edges, float(radius), restitution, friction)
    return P.reshape(shape), V.reshape(shape)


def robot_overlap(
    positions: np.ndarray, radius: float, members: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(E, N) bool: the robot touches another (centre distance < 2 r, within ``TOUCH_SLOP``);
    (E,) the largest overlap 2 r - d of a pair (0 if none); ``members`` as in ``find_pairs``."""
    E, N, _ = positions.shape
    contact = 2.0 * float(radius)
    a, b = find_pairs(positions, contact * (1.0 + TOUCH_SLOP), members)
    touching = np.zeros(E * N, dtype=bool)
    deepest = np.zeros(E)
    if a.size:
        touching[a] = touching[b] = True
        P = positions.reshape(-1, 2)
        _, d = _pair_normals(P, a, b)
        np.maximum.at(deepest, a // N, np.maximum(contact - d, 0.0))
    return touching.reshape(E, N), deepest
