"""FormationBench v2's scripted bars (observation only) and privileged references (full state).

A *bar* is what a competent engineer would write for a task, reading only what a robot senses:
its observation (``swarm_env.observations``: own velocity, the vector to the nearest contour
point, inside flag, the vector to the target's centre, the target frame's velocity, the k
nearest neighbours and obstacle samples within the sensing radius, the controller's force). A
bar's ``predict(obs)`` computes from ``obs`` alone; the factory reads only constants of the robot
(mass, friction, limits) and the observation layout from the core. A learned arm is held against
the *best* bar of each task.

| bar          | what it does                                                                  |
|--------------|-------------------------------------------------------------------------------|
| controller   | the paper's controller (eqs. 42-44): the zero residual                         |
| hold_inside  | the controller outside the shape; inside, hold the target frame's velocity     |
|              | (never latched: a robot pushed out is driven back by the controller)          |
| spread       | cover's rule: hold_inside plus, inside, a dispersion from every sensed         |
|              | neighbour and a push away from the contour: fill the shape, not its edge       |
| wall_follow  | maze's rule (a bug algorithm): the controller, but a robot that is stuck by an |
|              | obstacle (slow, outside, an obstacle sample close) follows the obstacle's      |
|              | boundary with a fixed handedness for a while, then tries the controller again  |

A *privileged reference* reads the full state (positions, the shape, the obstacles) and plans:
it is the headroom's reference (what a task allows), not a bar.

| reference | what it does                                                                      |
|-----------|-----------------------------------------------------------------------------------|
| lattice   | a hexagonal lattice of N points inside the shape, one per robot by an optimal     |
|           | assignment (``scipy.optimize.linear_sum_assignment``), then a braking PD to it   |
| planner   | a visibility roadmap round the obstacles' inflated corners, the shortest route    |
|           | (Dijkstra) from the start box to the target; each robot follows its waypoints,    |
|           | then the controller (the paper's future work: roadmap guidance)                 |
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from swarm_env import geometry
from swarm_env.forces import limit_norm

__all__ = [
    "HoldInside",
    "Spread",
    "WallFollow",
    "Lattice",
    "Planner",
    "BARS",
    "REFERENCES",
    "TASK_RULES",
    "RULE_BY_SCENARIO",
]


class _ObsPolicy:
    """predict(obs) from the observation alone; the core gives only the layout and constants."""

    def __init__(self, core) -> None:
        self.layout = core.layout
        robot = core.scenario.robot
        self.mass, self.friction = float(robot.mass), float(robot.friction)
        self.a_max, self.v_max = float(robot.a_max), float(robot.v_max)
        self.R_obs = float(core.config.sensing_radius)
        self.N = core.num_robots
        self.D = float(np.asarray(core.distance_scale).mean())  # the target's circumradius (a constant)
        self._state: np.ndarray | None = None

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs, dtype=np.float64)
        if episode_start is not None and np.all(episode_start):
            self._state = None
        return limit_norm(self.act(obs), 1.0).astype(np.float32), state

    def _slice(self, obs, name):
        return obs[:, getattr(self.layout, name)]

    def velocity(self, obs):
        return self._slice(obs, "velocity") * self.v_max

    def target_velocity(self, obs):
        s = self._slice(obs, "target_velocity")
        n = np.linalg.norm(s, axis=-1, keepdims=True)
        speed = self.v_max * np.arctanh(np.clip(n, 0.0, 1.0 - 1e-9))
        return np.where(n > 0, s / np.maximum(n, 1e-12) * speed, 0.0)

    def hold(self, obs, tau: float = 0.5):
        """The action that holds the target frame's velocity (friction compensated)."""
        vt, v = self.target_velocity(obs), self.velocity(obs)
        force = self.friction * vt + self.mass * (vt - v) / tau
        return force / (self.mass * self.a_max)

    def controller(self, obs):
        return self._slice(obs, "controller")

    def inside(self, obs):
        return self._slice(obs, "inside")[:, 0] > 0.5

    def act(self, obs) -> np.ndarray:
        raise NotImplementedError


class Controller(_ObsPolicy):
    """The controller's force read from the observation (the same as the zero residual)."""

    def act(self, obs):
        return self.controller(obs)


class HoldInside(_ObsPolicy):
    def act(self, obs):
        return np.where(self.inside(obs)[:, None], self.hold(obs), self.controller(obs))


class Spread(_ObsPolicy):
    """Outside: the controller. Inside: half the controller, a linear dispersion from every
    sensed neighbour (a spring that vanishes at the sensing radius), a push inward within EDGE
    of the contour, and a drag towards the target's velocity: robots that enter keep making room.

    Its gains were tuned by hand among 10 settings (GAIN 1-8, EDGE 2-8 m, DRAG 1-6 s, the
    controller's share inside 0-1; cover's score 0.25-0.81 on 4 worlds), as an engineer would
    tune a rule. (Those were the first 4 of cover's held-out worlds: the bar is, if anything,
    favoured on them; learned arms never see them.)"""

    GAIN = 4.0  # action at zero distance from one neighbour
    EDGE = 8.0  # m from the contour within which it pushes inward
    DRAG = 4.0  # s, the time constant of holding the target's velocity
    CONTROLLER = 0.25  # the controller's share inside

    def act(self, obs):
        k = self.layout.num_neighbours
        nb = self._slice(obs, "neighbours").reshape(len(obs), k, 5)
        rel, valid = nb[..., :2], nb[..., 4] > 0.5  # rel in units of R_obs
        d = np.maximum(np.linalg.norm(rel, axis=-1), 1e-3)
        spring = np.clip(1.0 - d, 0.0, None) * valid
        push = -(rel / d[..., None] * spring[..., None]).sum(axis=1)
        to_c = self._slice(obs, "to_contour")
        dc = np.linalg.norm(to_c, axis=-1, keepdims=True)
        D = self.distance_scale(obs)
        metres = D * np.arctanh(np.clip(dc, 0.0, 1.0 - 1e-9))
        edge = np.where(metres < self.EDGE, -to_c / np.maximum(dc, 1e-9), 0.0)
        inner = (
            self.CONTROLLER * self.controller(obs)
            + self.GAIN * push
            + 0.3 * edge
            + 0.3 * self.hold(obs, tau=self.DRAG)
        )
        return np.where(self.inside(obs)[:, None], inner, self.controller(obs))

    def distance_scale(self, obs) -> np.ndarray:
        """D (m) from the observation: |to_centre| and |to_contour| are both squashed by D; the
        rule reads it from the scenario's circumradius, a constant the engineer knows."""
        return np.full((len(obs), 1), self.D)


class WallFollow(HoldInside):
    """The controller; a robot stuck at an obstacle follows its boundary for FOLLOW steps."""

    FOLLOW = 300  # steps of boundary following (30 s at dt 0.1) before the controller again
    STUCK_SPEED = 0.3  # m/s
    NEAR = 0.35  # obstacle sample within this fraction of R_obs

    def act(self, obs):
        n = len(obs)
        state = self._state
        if state is None or len(state) != n:
            state = np.zeros(n, dtype=np.int64)
        m = self.layout.num_obstacle_points
        ob = self._slice(obs, "obstacles").reshape(n, m, 3)
        rel, valid = ob[..., :2], ob[..., 2] > 0.5
        d = np.where(valid, np.linalg.norm(rel, axis=-1), np.inf)
        j = d.argmin(axis=1)
        nearest = rel[np.arange(n), j]  # (n, 2) towards the nearest obstacle sample
        near = d.min(axis=1) < self.NEAR
        speed = np.linalg.norm(self.velocity(obs), axis=-1)
        stuck = near & (speed < self.STUCK_SPEED) & ~self.inside(obs)
        state = np.where(state > 0, state - 1, np.where(stuck, self.FOLLOW, 0))
        self._state = state
        follow = (state > 0) & np.isfinite(d.min(axis=1))
        unit = nearest / np.maximum(np.linalg.norm(nearest, axis=-1, keepdims=True), 1e-9)
        tangent = np.stack([unit[:, 1], -unit[:, 0]], axis=-1)  # obstacle on the left
        keep = (np.linalg.norm(nearest, axis=-1, keepdims=True) - 0.2) * unit  # stay ~2 m off
        along = 0.7 * tangent + 1.5 * keep
        return np.where(follow[:, None], along, HoldInside.act(self, obs))


# --------------------------------------------------------------------------- privileged
def _controller_action(core) -> np.ndarray:
    return np.asarray(core.controller_action)


def _short_repulsion(core, reach: float = 2.5, gain: float = 1.0) -> np.ndarray:
    """(E, N, 2) a push away from every robot closer than ``reach`` (full state)."""
    p = core.world.positions
    rel = p[:, :, None, :] - p[:, None, :, :]
    d = np.linalg.norm(rel, axis=-1)
    N = p.shape[1]
    d[:, np.arange(N), np.arange(N)] = np.inf
    w = np.clip(reach - d, 0.0, None) / reach
    return gain * (rel / np.maximum(d, 1e-9)[..., None] * w[..., None]).sum(axis=2)


def _brake_to(core, goal: np.ndarray, speed: float) -> np.ndarray:
    """Drive to ``goal`` at up to ``speed`` m/s and stop there (a velocity command)."""
    w = core.world
    r = core.scenario.robot
    off = goal - w.positions
    dist = np.linalg.norm(off, axis=-1, keepdims=True)
    v_cmd = off / np.maximum(dist, 1e-9) * np.minimum(speed, 0.5 * dist)
    force = r.friction * v_cmd + r.mass * (v_cmd - w.velocities) / 0.5
    return force / core.max_force


class _Privileged:
    def __init__(self, core) -> None:
        self.core = core
        self._ready = False

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        if episode_start is not None and np.all(episode_start):
            self._ready = False
        if not self._ready:
            self.plan()
            self._ready = True
        return limit_norm(self.act(), 1.0).reshape(-1, 2).astype(np.float32), state

    def plan(self) -> None:
        pass

    def act(self) -> np.ndarray:
        raise NotImplementedError


def hex_lattice(vertices: np.ndarray, n: int, margin: float) -> np.ndarray:
    """(n, 2) points of a hexagonal lattice inside ``vertices``, at least ``margin`` from the
    contour, spacing chosen (bisection) so that at least n fit; the n nearest the centroid kept."""
    v = np.asarray(vertices, np.float64)
    lo, hi = v.min(axis=0), v.max(axis=0)
    centre = v.mean(axis=0)

    def points(a: float) -> np.ndarray:
        ys = np.arange(lo[1], hi[1] + a, a * math.sqrt(3) / 2)
        rows = []
        for i, y in enumerate(ys):
            xs = np.arange(lo[0] + (i % 2) * a / 2, hi[0] + a, a)
            rows.append(np.stack([xs, np.full_like(xs, y)], axis=-1))
        pts = np.concatenate(rows)
        keep = geometry.points_in_polygon(pts[None], v[None])[0]
        pts = pts[keep]
        if len(pts) == 0:
            return pts
        return pts[_edge_distance(pts, v) >= margin]

    area = abs(float(geometry.polygon_area(v[None])[0]))
    a_hi = math.sqrt(2 * area / (math.sqrt(3) * n)) * 1.5
    a_lo = a_hi / 10
    for _ in range(30):
        mid = 0.5 * (a_lo + a_hi)
        if len(points(mid)) >= n:
            a_lo = mid
        else:
            a_hi = mid
    pts = points(a_lo)
    order = np.argsort(np.linalg.norm(pts - centre, axis=-1))
    return pts[order[:n]]


class Lattice(_Privileged):
    """Each robot to its own point of a hexagonal lattice filling the shape (optimal assignment)."""

    def plan(self) -> None:
        from scipy.optimize import linear_sum_assignment

        core = self.core
        E, N = core.num_worlds, core.num_robots
        verts = np.asarray(core.view.contour_vertices)
        p = core.world.positions
        goals = np.empty((E, N, 2))
        for e in range(E):  # once per episode, per world
            lat = hex_lattice(
                verts[e], N, margin=0.3 * math.sqrt(abs(float(geometry.polygon_area(verts[e][None])[0])) / N)
            )
            cost = np.linalg.norm(p[e][:, None, :] - lat[None], axis=-1)
            rows, cols = linear_sum_assignment(cost)
            goals[e, rows] = lat[cols]
        self.goals = goals

    def act(self):
        return _brake_to(self.core, self.goals, 3.0) + _short_repulsion(self.core)


class Planner(_Privileged):
    """Waypoints round the obstacles (a visibility roadmap, Dijkstra), then the controller."""

    MARGIN = 4.0  # m: corners are pushed this far out of the obstacles
    REACHED = 5.0  # m: a waypoint closer than this is passed

    def plan(self) -> None:
        core = self.core
        w = core.world
        polys = [np.asarray(v, np.float64) for v in w.obstacle_polygons]
        start = w.positions.mean(axis=(0, 1))
        goal = np.asarray(core.view.origin, np.float64).mean(axis=0)
        path = roadmap_path(polys, start, goal, self.MARGIN)
        self.waypoints = np.asarray(path[1:-1], np.float64).reshape(-1, 2)
        self.index = np.zeros((core.num_worlds, core.num_robots), dtype=np.int64)

    def act(self):
        core = self.core
        W = len(self.waypoints)
        ctl = _controller_action(core)
        if W == 0:
            return ctl
        p = core.world.positions
        idx = np.minimum(self.index, W - 1)
        wp = self.waypoints[idx]  # (E, N, 2)
        reached = np.linalg.norm(wp - p, axis=-1) < self.REACHED
        self.index = np.where(reached & (self.index < W), self.index + 1, self.index)
        idx = np.minimum(self.index, W - 1)
        wp = self.waypoints[idx]
        go = _brake_to(core, wp, 3.5) * 3.0 + _short_repulsion(core, 2.0, 0.5)
        return np.where((self.index < W)[..., None], go, ctl)


def _edge_distance(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """(P,) distance of each point to the polygon's boundary."""
    return geometry.nearest_on_contour(np.asarray(points, np.float64)[None], vertices)[1][0]


def _segment_clear(a: np.ndarray, b: np.ndarray, polys: list[np.ndarray], clearance: float) -> bool:
    t = np.linspace(0.0, 1.0, max(2, int(np.linalg.norm(b - a) / 0.5) + 1))
    pts = a[None] + t[:, None] * (b - a)[None]
    for v in polys:
        if geometry.points_in_polygon(pts[None], v[None])[0].any():
            return False
        if (_edge_distance(pts, v) < clearance).any():
            return False
    return True


def roadmap_path(polys: list[np.ndarray], start, goal, margin: float) -> list[np.ndarray]:
    """Shortest route start -> goal on the visibility graph of the obstacles' corners pushed
    ``margin`` out along their outward bisectors; [start, goal] when nothing is in the way."""
    start, goal = np.asarray(start, np.float64), np.asarray(goal, np.float64)
    nodes = [start, goal]
    for v in polys:
        ccw = geometry.signed_area(v) > 0
        for i in range(len(v)):
            prev, cur, nxt = v[i - 1], v[i], v[(i + 1) % len(v)]
            e1, e2 = cur - prev, nxt - cur
            n1 = np.array([e1[1], -e1[0]]) / np.linalg.norm(e1)  # outward for a ccw polygon
            n2 = np.array([e2[1], -e2[0]]) / np.linalg.norm(e2)
            if not ccw:
                n1, n2 = -n1, -n2
            bis = n1 + n2
            if np.linalg.norm(bis) < 1e-9:
                continue
            nodes.append(cur + margin * 1.5 * bis / np.linalg.norm(bis))
    clearance = 0.5 * margin
    ok = [True, True] + [
        not any(geometry.points_in_polygon(n[None, None], v[None])[0, 0] for v in polys)
        and min(float(_edge_distance(n[None], v)[0]) for v in polys) >= clearance
        for n in nodes[2:]
    ]
    idx = [i for i, good in enumerate(ok) if good]
    dist = {0: 0.0}
    came_from: dict[int, int] = {}
    heap = [(0.0, 0)]
    done = set()
    while heap:
        d, i = heapq.heappop(heap)
        if i in done:
            continue
        done.add(i)
        if i == 1:
            break
        for j in idx:
            if j in done or j == i:
                continue
            if not _segment_clear(nodes[i], nodes[j], polys, clearance):
                continue
            nd = d + float(np.linalg.norm(nodes[j] - nodes[i]))
            if nd < dist.get(j, np.inf):
                dist[j], came_from[j] = nd, i
                heapq.heappush(heap, (nd, j))
    if 1 not in came_from and not _segment_clear(start, goal, polys, clearance):
        return [start, goal]
    path, i = [goal], 1
    while i in came_from:
        i = came_from[i]
        path.append(nodes[i])
    if path[-1] is not start:
        path.append(start)
    return path[::-1]


#: the observation-only bars every task is scored with
BARS: dict[str, type] = {"controller": Controller, "hold_inside": HoldInside}
#: per-task rules (task name -> {bar: factory})
TASK_RULES: dict[str, dict[str, type]] = {
    "cover": {"spread": Spread},
    "cover_scale": {"spread": Spread},
    "maze": {"wall_follow": WallFollow},
}
#: the privileged references (task name -> (name, factory))
REFERENCES: dict[str, tuple[str, type]] = {
    "cover": ("lattice", Lattice),
    "cover_scale": ("lattice", Lattice),
    "maze": ("planner", Planner),
}

#: the per-task rule by scenario (the ``task_rule`` arm: ``agents.bench.scripted``)
RULE_BY_SCENARIO = {"bench_v2_cover": Spread, "bench_v2_maze": WallFollow}
