"""Physical contacts: solid obstacles and walls, and the optional robot-robot contact model.

The paper's robots are point masses (section 2, eqs. 1-4): bodies may overlap and obstacles are
felt only through the repulsion of eqs. 40-41. Here a robot is a disc of ``body_radius`` r and
``World.step`` resolves contacts inside every sub-step (``substep``), after the semi-implicit
Euler update (eq. 20) has predicted the motion p -> p + h v (contacts v2, issue 32):

1. ``contacts="none"``: only the obstacles and walls, step 3.
2. ``contacts="solid"``: (a) the pairs within 2 r plus twice the largest motion of the
   sub-step (so no pair can be missed, at any dt and v_max) get their time of impact under
   the predicted motion (``_pair_toi``: continuous collision) and the normal at that time;
   sequential impulses (``_impulses``: Gauss-Seidel over matchings, accumulated, clamped >= 0)
   give a pair that hits a separating normal velocity of e times its approach and let a pair
   that does not hit close at most its gap in the sub-step (a speculative contact), and a
   robot whose disc would meet a wall loses its approach to it; each robot moves with its old
   velocity up to its earliest impact, with the new one after it. (b) Step 3 on that motion.
   (c) The remaining overlaps are projected out (``resolve_robots``: Gauss-Seidel sweeps over
   matchings, half the overlap each, a robot held by a wall of infinite mass), every sweep's
   corrections swept against the walls, on pairs found afresh at the corrected positions, up
   to ``REFRESHES`` times, until the deepest overlap is below ``ROBOT_TOLERANCE`` 2 r.
   (d) ``_settle``: the velocities made consistent with the positions (no pair within 2 r (1
   + ``PAIR_MARGIN``), nor a robot near a wall, approaches faster than its gap closes in one
   sub-step): a pile at rest reports no velocity.
3. Obstacles and walls (always): the swept disc, not only its centre (``_disc_toi``: every
   edge's outer face and every vertex), along the motion; a disc stops where it first touches
   one, its approaching velocity removed along the normal at that time (times 1 + e, Coulomb mu
   on the tangential part) and slides on with the rest of its motion, for at most
   ``SLIDE_ITERATIONS`` contacts (still meeting one after them: wedged, at rest). A disc that
   meets nothing ends exactly at p + h v (the paper's cases are unchanged bit for bit). A disc
   that starts deeper than ``FALLBACK_DEPTH`` r in an obstacle is first pushed out, swept too.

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
    "SLIDE_ITERATIONS",
    "FALLBACK_DEPTH",
    "TOUCH_SLOP",
    "CONTACT_TOLERANCE",
    "contact_pairs",
    "ObstacleEdges",
    "obstacle_edges",
    "find_pairs",
    "resolve_robots",
    "resolve_obstacles",
    "substep",
    "obstacle_depth",
    "robot_overlap",
]

CONTACT_MODES = ("none", "solid")
ROBOT_ITERATIONS = 64  # at most this many Gauss-Seidel sweeps of the robot-robot position correction
ROBOT_TOLERANCE = 0.002  # x 2 r: the sweeps stop once the deepest overlap is below this
MAX_COLOURS = 16  # matchings the Gauss-Seidel sweeps visit in turn (more pairs: one shared group)
VELOCITY_ITERATIONS = 8  # Gauss-Seidel sweeps of the robot-robot velocity impulses (at most)
FALLBACK_DEPTH = 0.005  # x r: a disc starting deeper than this in an obstacle is pushed out first
TOUCH_SLOP = 1e-6  # x r: a body within this of touching counts as touching (resting contact)
#: x 2 r: the metrics' contact band. A pair (or a body and a wall) is in contact for the contact
#: time while d <= 2 r (1 + CONTACT_TOLERANCE) (resting contact as the solver holds it included);
#: an onset is counted when d < 2 r (1 + TOUCH_SLOP) and the contact ends only above the band
#: (hysteresis: no in-out-in flicker of a resting pair counts twice)
CONTACT_TOLERANCE = 1e-3
PAIR_MARGIN = 0.1  # pairs are found within 2 r (1 + PAIR_MARGIN) (the corrections move robots)
SLIDE_ITERATIONS = 4  # obstacle contacts a swept disc meets (and slides on from) per motion
APPROACH = 1e-9  # a motion whose normal part is below this share of its length is not an approach
SKIN = 1e-7  # x r: a swept disc stops this far (along its motion) before touching
SWEEP_MIN = 1e-3  # x r: smaller projection corrections are not swept inside the sweeps
REFRESHES = 3  # position passes per sub-step at most, each on pairs found afresh
ROUNDS = REFRESHES  # the same bound, under the name ``swarm_env.budget`` reads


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


def _disc_toi(p0: np.ndarray, d: np.ndarray, edges: ObstacleEdges, r: float):
    """The swept disc (not only its centre) against every edge and corner: (m,) the first
    fraction t in [0, 1] of the motion p0 -> p0 + d (m, 2) at which a disc of radius r touches
    an edge's outer face or a vertex while approaching it (inf if none; 0 if it already touches
    one it moves into), and (m, 2) the contact normal at that time (out of the obstacle)."""
    m = len(p0)
    a, n = edges.a, edges.normal
    ab = edges.b - a  # (G, 2)
    rel = p0[:, None, :] - a[None]  # (m, G, 2)
    s0 = rel[..., 0] * n[:, 0] + rel[..., 1] * n[:, 1]  # centre's signed distance from the edge line
    dn = d[:, None, 0] * n[:, 0] + d[:, None, 1] * n[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        # the face: s0 + t dn = r while approaching (dn < 0), the centre on the outer side
        # (a motion along the surface, rounded to a hair into it, is not an approach)
        A = d[:, 0] ** 2 + d[:, 1] ** 2  # (m,)
        into = -APPROACH * np.sqrt(A)[:, None]
        tf = np.where((dn < into) & (s0 >= 0), np.maximum((s0 - r) / np.where(dn < 0, -dn, 1.0), 0.0), np.inf)
        tf = np.minimum(tf, 2.0)
        cx = rel[..., 0] + tf * d[:, None, 0]
        cy = rel[..., 1] + tf * d[:, None, 1]
        den = np.maximum(ab[:, 0] ** 2 + ab[:, 1] ** 2, 1e-300)
        u = (cx * ab[:, 0] + cy * ab[:, 1]) / den
        tf = np.where((u >= 0) & (u <= 1) & (tf <= 1), tf, np.inf)
        # the vertex a of every edge (each vertex starts one edge): |rel + t d| = r, approaching
        B = rel[..., 0] * d[:, None, 0] + rel[..., 1] * d[:, None, 1]
        C = rel[..., 0] ** 2 + rel[..., 1] ** 2 - r * r
        disc = B * B - A[:, None] * C
        tv = (-B - np.sqrt(np.maximum(disc, 0.0))) / np.where(A > 0, A, 1.0)[:, None]
        tv = np.where(C <= 0, 0.0, tv)
        tv = np.where((B < into * r) & (disc >= 0) & (tv <= 1), np.maximum(tv, 0.0), np.inf)
    face = tf <= tv
    t_all = np.where(face, tf, tv)
    k = np.argmin(t_all, axis=1)
    rows = np.arange(m)
    t = t_all[rows, k]
    at = rel[rows, k] + np.where(np.isfinite(t), t, 0.0)[:, None] * d
    dist = np.hypot(at[:, 0], at[:, 1])
    radial = at / np.where(dist > 0, dist, 1.0)[:, None]
    normal = np.where(face[rows, k][:, None] | (dist == 0)[:, None], n[k], radial)
    return t, normal


def _sweep(
    p0: np.ndarray,
    p1: np.ndarray,
    v: np.ndarray | None,
    edges: ObstacleEdges,
    r: float,
    restitution: float,
    friction: float,
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Discs (m, 2) moved p0 -> p1 against the obstacles: each stops where it first touches
    an edge or corner (``_disc_toi``, the normal taken at that time), loses its approaching
    velocity there (``_bounce``) and slides on with the rest of its motion (its normal part
    removed, reflected times e) for at most ``SLIDE_ITERATIONS`` contacts; and (m,) bool: it
    met an obstacle. A disc that meets none ends exactly at p1."""
    q = p0.copy()
    rest = p1 - p0
    w = None if v is None else v.copy()
    met = np.zeros(len(p0), dtype=bool)
    act = np.arange(len(p0))
    for _ in range(SLIDE_ITERATIONS):
        d = rest[act]
        t, n = _disc_toi(q[act], d, edges, r)
        hit = np.isfinite(t)
        free = act[~hit]
        q[free] += rest[free]  # the rest of the motion is clear
        rest[free] = 0.0
        act, d, t, n = act[hit], d[hit], t[hit], n[hit]
        if act.size == 0:
            break
        met[act] = True
        length = np.hypot(d[:, 0], d[:, 1])
        back = np.where(length > 0, SKIN * r / np.where(length > 0, length, 1.0), 0.0)
        frac = np.maximum(t - back, 0.0)
        q[act] += frac[:, None] * d
        left = (1.0 - frac)[:, None] * d
        ln = left[:, 0] * n[:, 0] + left[:, 1] * n[:, 1]
        left -= ((1.0 + restitution) * np.minimum(ln, 0.0))[:, None] * n
        rest[act] = left
        if w is not None:
            w[act] = _bounce(w[act], n, np.ones(len(act), dtype=bool), restitution, friction)
    if act.size:
        # the last slide is not swept again: it is dropped
        rest[act] = 0.0
    if act.size and w is not None:
        # still meeting obstacles after every slide (wedged in a corner or a notch): at rest
        w[act] = 0.0
    # the discs that never met an obstacle keep p1 bit for bit (q = p0 + (p1 - p0) rounds)
    q = np.where(met[:, None], q, p1)
    return q, w, met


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


def _depenetrate(q: np.ndarray, edges: ObstacleEdges, r: float) -> np.ndarray:
    """Discs (m, 2) that start overlapping an obstacle (a reset inside a wall) pushed out of
    their nearest edge, swept (``_sweep``: the push never crosses another plate)."""
    d, near, normal, inside = _nearest_edge(q, edges)
    depth = np.where(inside, r + d, r - d)
    deep = depth > FALLBACK_DEPTH * r
    if not deep.any():
        return q
    n = np.where((d > 0)[:, None], (q - near) / np.where(d > 0, d, 1.0)[:, None], normal)
    n = np.where(inside[:, None], -n, n)
    out = q.copy()
    target = q[deep] + (depth[deep] + SKIN * r)[:, None] * n[deep]
    out[deep], _, _ = _sweep(q[deep], target, None, edges, r, 0.0, 0.0)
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
    obstacles (module docstring, step 3: the swept disc), and (E, N) bool: the body touches
    one. Only robots whose swept box reaches an obstacle's bounding box are tested."""
    touch = np.zeros(p1.shape[:-1], dtype=bool)
    if edges is None:
        return p1, v, touch
    shape = p1.shape
    P0, P1, V = p0.reshape(-1, 2), p1.reshape(-1, 2), v.reshape(-1, 2)
    r = float(radius)
    idx = np.flatnonzero(_near_boxes(np.minimum(P0, P1) - r, np.maximum(P0, P1) + r, edges))
    if idx.size == 0:
        return p1, v, touch
    q0 = _depenetrate(P0[idx], edges, r)
    q, w, _ = _sweep(q0, P1[idx] + (q0 - P0[idx]), V[idx], edges, r, restitution, friction)
    assert w is not None
    d, _, _, inside = _nearest_edge(q, edges)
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
    of infinite mass (its partner takes the whole overlap). With ``edges``, every sweep's
    corrections of the robots near an obstacle are swept discs (``_sweep``: a correction stops
    where the body meets a wall and never crosses a plate), and a robot that meets one is held
    from then on: the wall pushes back through the stack within the sub-step."""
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
        before = P[near]
        for (ga, gb, wa, matching), part_a in zip(split, parts, strict=True):
            n, d = _pair_normals(P, ga, gb)
            active = (d < contact) & ~done[wa]
            corr = np.where(active, contact - d, 0.0)
            if not matching:
                corr = corr * _share(M, ga, gb, active)
            vec, vec_a = ((1.0 - part_a) * corr)[:, None] * n, (part_a * corr)[:, None] * n
            P += _scatter(M, ga, gb, vec, vec_a)
        if near.size and edges is not None:  # near is empty without edges
            # corrections below SWEEP_MIN r are left to the sub-step's final obstacle sweep
            step = P[near] - before
            moved = step[:, 0] ** 2 + step[:, 1] ** 2 > (SWEEP_MIN * r) ** 2
            live = near[moved]
            if live.size:
                P[live], _, met = _sweep(before[moved], P[live], None, edges, r, 0.0, 0.0)
                held = pin[live] | met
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


def _pair_toi(dp: np.ndarray, dd: np.ndarray, contact: float) -> np.ndarray:
    """(K,) the first fraction t in [0, 1] of a sub-step at which two discs of relative
    position dp (K, 2) and relative motion dd (K, 2) come within ``contact`` while approaching
    (0 if they already touch and approach), inf if they do not (continuous collision)."""
    A = dd[:, 0] ** 2 + dd[:, 1] ** 2
    B = dp[:, 0] * dd[:, 0] + dp[:, 1] * dd[:, 1]
    C = dp[:, 0] ** 2 + dp[:, 1] ** 2 - contact * contact
    disc = B * B - A * C
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (-B - np.sqrt(np.maximum(disc, 0.0))) / np.where(A > 0, A, 1.0)
    t = np.where(C <= 0, 0.0, t)
    return np.where((B < 0) & (disc >= 0) & (t <= 1), np.maximum(t, 0.0), np.inf)


def _impulses(
    V: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    n: np.ndarray,
    target: np.ndarray,
    walls: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
    N: int,
    friction: float,
    static: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Sequential impulses: velocities (M, 2) after Gauss-Seidel sweeps over the pairs'
    matchings (``_colours``) of accumulated, clamped (>= 0) equal and opposite normal impulses
    that bring each pair's relative normal velocity along n (K, 2) up to at least ``target``
    (K,) (Coulomb friction mu bounds the tangential ones by mu times the normal), each sweep
    ending with the walls' (robots, normals, targets): infinite mass. Stops once no impulse
    changes at all, after ``VELOCITY_ITERATIONS`` sweeps at most;
    and (K,) the pairs' accumulated impulses (> 0: the contact pushed)."""
    M = len(V)
    groups = _colours(M, N, a, b)
    rest = len(groups) > MAX_COLOURS
    lam = np.zeros(len(a))
    lam_t = np.zeros(len(a))
    tangent = np.stack([-n[:, 1], n[:, 0]], axis=-1)
    plan = []
    for k, g in enumerate(groups):
        share = _share(M, a[g], b[g], np.ones(len(g), dtype=bool)) if rest and k == len(groups) - 1 else 1.0
        # inverse masses: a static robot (``static`` (M,) bool) is of infinite mass
        wa = np.ones(len(g)) if static is None else np.where(static[a[g]], 0.0, 1.0)
        wb = np.ones(len(g)) if static is None else np.where(static[b[g]], 0.0, 1.0)
        scale = np.where(wa + wb > 0, 1.0 / np.maximum(wa + wb, 1e-300), 0.0) * share
        plan.append((g, a[g], b[g], n[g], tangent[g], target[g], scale, wa, wb))
    V = V.copy()
    for _ in range(VELOCITY_ITERATIONS):
        biggest = 0.0
        for g, ga, gb, gn, gt, gtarget, share, wa, wb in plan:
            rel = V[gb] - V[ga]
            vn = rel[:, 0] * gn[:, 0] + rel[:, 1] * gn[:, 1]
            new = np.maximum(lam[g] + (gtarget - vn) * share, 0.0)
            dl = new - lam[g]
            lam[g] = new
            impulse = dl[:, None] * gn
            if friction > 0:
                vt = rel[:, 0] * gt[:, 0] + rel[:, 1] * gt[:, 1]
                bound = friction * new
                new_t = np.clip(lam_t[g] + vt * share, -bound, bound)
                impulse += (new_t - lam_t[g])[:, None] * gt
                lam_t[g] = new_t
            if dl.size:
                biggest = max(biggest, float(np.abs(dl).max()))
            V += _scatter(M, ga, gb, wb[:, None] * impulse, wa[:, None] * impulse)
        if walls is not None:
            idx, nw, tw = walls
            vn = V[idx, 0] * nw[:, 0] + V[idx, 1] * nw[:, 1]
            push = np.maximum(tw - vn, 0.0)
            V[idx] += push[:, None] * nw
            biggest = max(biggest, float(push.max()))
        if biggest == 0.0:  # (a tolerance would make a world's sweeps depend on the others)
            break
    return V, lam


def _unit(x: np.ndarray) -> np.ndarray:
    """Rows of x (K, 2) scaled to unit length; zero rows give +x."""
    d = np.hypot(x[:, 0], x[:, 1])
    return np.where((d > 0)[:, None], x / np.where(d > 0, d, 1.0)[:, None], np.array([1.0, 0.0]))


def _impact_solve(
    P0: np.ndarray,
    D: np.ndarray,
    V: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    contact: float,
    h: float,
    N: int,
    edges: ObstacleEdges | None,
    r: float,
    restitution: float,
    friction: float,
    static: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The sub-step's impacts (module docstring, step 2a): positions and velocities (M, 2).

    Every listed pair's time of impact under the predicted motion D = h v (``_pair_toi``)
    gives its contact normal at that time; sequential impulses (``_impulses``) bring a pair
    that hits to a separating normal velocity of e times its approach, and let a pair that
    does not hit close at most its gap in the sub-step (a speculative contact: no pair passes
    another, no robot keeps driving into a layer it hovers over); a robot whose disc would meet
    a wall in the sub-step loses its approach to it the same way. A robot then moves with its
    old velocity up to its earliest impact and with the new one after it."""
    M = len(P0)
    dp, dd = P0[b] - P0[a], D[b] - D[a]
    toi = _pair_toi(dp, dd, contact)
    hit = np.isfinite(toi)
    n = _unit(dp + np.where(hit, toi, 0.0)[:, None] * dd)
    gap = dp[:, 0] * n[:, 0] + dp[:, 1] * n[:, 1] - contact
    rel0 = V[b] - V[a]
    vn0 = rel0[:, 0] * n[:, 0] + rel0[:, 1] * n[:, 1]
    target = np.where(hit, -restitution * np.minimum(vn0, 0.0), -np.maximum(gap, 0.0) / h)
    # pairs that can matter: those that hit, and those whose gap their own motion could close
    reach = np.hypot(dd[:, 0], dd[:, 1])
    keep = hit | (gap < reach + PAIR_MARGIN * contact)
    a, b, n, toi, target = a[keep], b[keep], n[keep], toi[keep], target[keep]
    walls = None
    t_robot = np.ones(M)
    if edges is not None:
        near = np.flatnonzero(_near_boxes(np.minimum(P0, P0 + D) - r, np.maximum(P0, P0 + D) + r, edges))
        if near.size:
            tw, nw = _disc_toi(P0[near], D[near], edges, r)
            on = np.isfinite(tw)
            if on.any():
                vw = V[near[on]]
                vnw = vw[:, 0] * nw[on, 0] + vw[:, 1] * nw[on, 1]
                walls = (near[on], nw[on], -restitution * np.minimum(vnw, 0.0))
                np.minimum.at(t_robot, near[on], tw[on])
    if a.size == 0 and walls is None:
        return P0 + D, V
    V, lam = _impulses(V, a, b, n, target, walls, N, friction, static)
    # each robot moves with its old velocity until its earliest impact, then with the new one
    active = lam > 0
    t_pair = np.where(np.isfinite(toi), toi, 0.0)[active]
    np.minimum.at(t_robot, a[active], t_pair)
    np.minimum.at(t_robot, b[active], t_pair)
    P = P0 + t_robot[:, None] * D + ((1.0 - t_robot) * h)[:, None] * V
    return P, V


def _settle(
    P: np.ndarray,
    V: np.ndarray,
    contact: float,
    h: float,
    N: int,
    edges: ObstacleEdges | None,
    r: float,
    friction: float,
    shape: tuple[int, ...],
    members: np.ndarray | None = None,
    static: np.ndarray | None = None,
) -> np.ndarray:
    """Velocities (M, 2) consistent with the positions P after the corrections (module
    docstring, step 4): no pair within 2 r (1 + ``PAIR_MARGIN``) approaches faster than it
    closes its gap in one sub-step h (touching pairs: not at all), nor a robot near a wall;
    the speculative contacts of ``_impact_solve`` at rest (no phantom velocity in a pile)."""
    a, b = find_pairs(P.reshape(shape), contact * (1.0 + PAIR_MARGIN), members)
    walls = None
    if edges is not None:
        near = np.flatnonzero(_near_boxes(P - 1.5 * r, P + 1.5 * r, edges))
        if near.size:
            d, q, normal, inside = _nearest_edge(P[near], edges)
            nw = np.where((d > 0)[:, None], (P[near] - q) / np.where(d > 0, d, 1.0)[:, None], normal)
            gap = np.where(inside, -r - d, d - r)
            on = gap < PAIR_MARGIN * r
            if on.any():
                nw = np.where(inside[:, None], -nw, nw)[on]
                walls = (near[on], nw, -np.maximum(gap[on], 0.0) / h)
    if a.size == 0 and walls is None:
        return V
    n = _unit(P[b] - P[a])
    gap = np.hypot(*(P[b] - P[a]).T) - contact
    V, _ = _impulses(V, a, b, n, -np.maximum(gap, 0.0) / h, walls, N, friction, static)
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
    """Positions and velocities (E, N, 2) with solid robot-robot overlaps resolved (module
    docstring, step 2b): the position projection over the pairs within 2 r (1 +
    ``PAIR_MARGIN``), then the touching pairs' velocity impulses. ``pinned`` (E, N) bool:
    robots resting on an obstacle, which the position correction does not move (their partner
    takes the whole overlap: the wall holds them). ``edges``: the obstacles, which every
    sweep's corrections are swept against (robots reaching one are held from then on).
    ``members`` (E, N) bool: only these robots are bodies (``find_pairs``)."""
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
    V = _solve_velocities(P, V, a, b, contact, groups, edges, float(radius), 0.0, friction)
    return P.reshape(shape), V.reshape(shape)


def substep(
    p0: np.ndarray,
    v: np.ndarray,
    h: float,
    edges: ObstacleEdges | None,
    radius: float,
    mode: str,
    restitution: float = 0.0,
    friction: float = 0.0,
    members: np.ndarray | None = None,
    still: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """One sub-step's motion p0 -> p0 + h v (E, N, 2) with the contacts of ``mode`` (module
    docstring): positions and velocities (E, N, 2). ``members`` (E, N) bool: only these robots
    are bodies; ``still`` (E, N) bool: stopped robots (static bodies, ``swarm_env.membership``)."""
    r = float(radius)
    if mode != "solid" or p0.shape[1] < 2:
        p, v, _ = resolve_obstacles(p0, p0 + h * v, v, edges, r, restitution, friction)
        return p, v
    shape = p0.shape
    E, N, _ = shape
    contact = 2.0 * r
    P0, V0 = p0.reshape(-1, 2), v.reshape(-1, 2)
    D = h * V0
    # each world's own margin (a world's result never depends on the worlds stepped beside it)
    step = np.hypot(D[:, 0], D[:, 1]).reshape(E, N).max(axis=1)
    margin = 2.0 * (1.0 + PAIR_MARGIN) * step + PAIR_MARGIN * contact
    a, b = find_pairs(p0, contact + float(margin.max()), members)
    if a.size:
        _, d0 = _pair_normals(P0, a, b)
        mine = d0 < contact + margin[a // N]
        a, b = a[mine], b[mine]
        order = np.lexsort((b, a))
        a, b = a[order], b[order]
    if a.size:
        still_flat = None if still is None else still.reshape(-1)
        P1, V1 = _impact_solve(P0, D, V0, a, b, contact, h, N, edges, r, restitution, friction, still_flat)
    else:
        P1, V1 = P0 + D, V0
    p1, v1 = P1.reshape(shape), V1.reshape(shape)
    p, v1, held = resolve_obstacles(p0, p1, v1, edges, r, restitution, friction)
    todo = np.arange(E)
    for _ in range(REFRESHES):
        # on pairs found afresh each time, for the worlds still deeper than the tolerance
        start = p[todo]
        pin = held if still is None else held | still
        q, w = resolve_robots(
            start,
            v1[todo],
            r,
            restitution,
            friction,
            pinned=pin[todo],
            edges=edges,
            members=None if members is None else members[todo],
        )
        if edges is not None:
            q, w, held_now = resolve_obstacles(start, q, w, edges, r, 0.0, friction)
            held = held.copy()
            held[todo] = held_now
        p, v1 = p.copy(), v1.copy()
        p[todo], v1[todo] = q, w
        _, deepest = robot_overlap(q, r, None if members is None else members[todo])
        todo = todo[deepest > ROBOT_TOLERANCE * contact]
        if todo.size == 0:
            break
    V = _settle(
        p.reshape(-1, 2),
        v1.reshape(-1, 2),
        contact,
        h,
        N,
        edges,
        r,
        friction,
        shape,
        members,
        None if still is None else still.reshape(-1),
    )
    return p, V.reshape(shape)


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


def contact_pairs(
    positions: np.ndarray, radius: float, members: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The pairs within the metrics' contact band, d <= 2 r (1 + ``CONTACT_TOLERANCE``):
    sorted int64 keys (e N + i) N + j, i < j, and their centre distances d (m)."""
    E, N, _ = positions.shape
    a, b = find_pairs(positions, 2.0 * float(radius) * (1.0 + CONTACT_TOLERANCE), members)
    if a.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    P = positions.reshape(-1, 2)
    _, d = _pair_normals(P, a, b)
    keys = (a // N * N + a % N) * N + b % N
    order = np.argsort(keys, kind="stable")
    return keys[order], d[order]
