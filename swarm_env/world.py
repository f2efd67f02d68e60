"""The batched world: E independent worlds of N point-mass robots, a moving and deforming target.

``World.step(u)`` applies the forces it is given; it never computes the controller. Order of
one step (written out once, here):

1. clip ||u_i|| to m a_max (eq. 43);
2. for each of ``substeps`` sub-steps of dt / substeps, semi-implicit Euler:
   v += h (u - b v) / m, clip ||v|| to v_max (eq. 44), p += h v (eqs. 1-4, 20); then the
   contacts (``swarm_env.contacts``): solid obstacles and walls along the motion (swept), and
   with ``contacts="solid"`` solid robot bodies, then the obstacles again;
3. advance time;
4. advance the contour controller (eqs. 57-60) exactly over dt with the channel pressure F_C
   held constant at its value for the target pose at the start of the step (zero-order hold),
   giving the compression a = 1 - x1, b = 1 / a (eq. 62);
5. move the target frame along its trajectory to the new time (section 3.3, eqs. 49-52),
   switch to the scheduled shape (section 5.2), and recompute the world-frame contour, its
   samples and the inside flags n(l, p).

Shapes of the state: positions, velocities (E, N, 2); time (E,); target origin (E, 2) and
angle (E,); deformation x (E, 2) = (x1, x2); shape index (E,) and shape scale (E,).

Per-world targets: with ``WorldConfig.shape_choices`` each world holds its own shape (an index
into the table of choices) and scale, set by ``reset(..., shapes=, scales=)`` and fixed for the
episode; every contour is sampled at the same K points and every polygon padded to the same
M vertices (``geometry.pad_vertices``), so the per-world arrays stay (E, K, 2), (E, K) and
(E, M, 2) and the step never loops over worlds.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from swarm_env import contacts as contact_model
from swarm_env import geometry
from swarm_env.shapes import circumradius, polygon
from swarm_env.validation import (
    MAX_CONTOUR_POINTS,
    check_int,
    check_integrator,
    check_number,
    check_point,
    check_points,
)

__all__ = [
    "RobotParams",
    "TargetMotion",
    "Channel",
    "ContourController",
    "WorldParams",
    "WorldConfig",
    "World",
    "default_num_contour_points",
    "obstacle_sample_count",
]


@dataclass(frozen=True)
class RobotParams:
    """The robot (docs/model.md sections 1 and 7): mass m (kg), friction b = k_f (N s/m), actuator
    limit a_max (m/s^2, eq. 43), speed limit v_max (m/s, eq. 44), body radius (m), and the
    operational diameter d_t = tau_t l_m (m, eq. 38; 0 selects eq. 10)."""

    mass: float = 3.0
    friction: float = 5.0
    a_max: float = 7.0
    v_max: float = 4.0
    body_radius: float = 0.5
    diameter: float = 0.0

    def __post_init__(self) -> None:
        for name in ("mass", "a_max", "v_max", "body_radius"):
            check_number(name, getattr(self, name), positive=True)
        check_number("friction", self.friction)
        check_number("diameter", self.diameter)

    @property
    def max_force(self) -> float:
        """m a_max, the actuator limit on ||u|| (N)."""
        return self.mass * self.a_max

    @property
    def collision_distance(self) -> float:
        """Robots closer than this collide: d_t, or two body radii when d_t = 0."""
        return self.diameter if self.diameter > 0 else 2.0 * self.body_radius


def _check_angle(name: str, value: object) -> float:
    """A finite angle in radians, |value| <= 1e6 (TypeError / ValueError naming ``name``)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a number of radians, got {value!r}")
    try:
        x = float(value)
    except OverflowError:
        x = math.inf
    if not (math.isfinite(x) and abs(x) <= 1e6):
        raise ValueError(f"{name} must be a finite angle within +-1e6 rad, got {value!r}"[:200])
    return x


@dataclass(frozen=True)
class TargetMotion:
    """Trajectory of the shape frame x'o'y' (section 3.3).

    A unicycle: heading theta(t) = heading + turn_rate t, speed constant; the frame's y'-axis
    points along the velocity, (-sin theta, cos theta). With ``waypoints`` the origin instead
    runs through them at ``speed``, heading along each segment, and stops at the last one.
    speed = 0 and turn_rate = 0 is a static target.
    """

    origin: tuple[float, float] = (0.0, 0.0)
    speed: float = 0.0
    heading: float = 0.0
    turn_rate: float = 0.0
    waypoints: tuple[tuple[float, float], ...] | None = None

    def __post_init__(self) -> None:
        check_number("speed", self.speed)
        check_number("turn_rate", self.turn_rate)
        _check_angle("heading", self.heading)
        object.__setattr__(self, "origin", check_point("origin", self.origin))
        if self.waypoints is not None:
            if not hasattr(self.waypoints, "__len__") or len(self.waypoints) < 1:
                raise ValueError(f"waypoints must hold at least one (x, y) point, got {self.waypoints!r}")
            pts = check_points("waypoints", self.waypoints, None)
            object.__setattr__(self, "waypoints", tuple(map(tuple, pts.tolist())))

    @classmethod
    def constant_velocity(cls, origin, velocity, turn_rate: float = 0.0) -> TargetMotion:
        """Move at ``velocity`` (m/s), heading along it, optionally turning at ``turn_rate``."""
        vx, vy = float(velocity[0]), float(velocity[1])
        return cls(check_point("origin", origin), math.hypot(vx, vy), math.atan2(-vx, vy), turn_rate)

    @property
    def is_static(self) -> bool:
        return self.speed == 0.0 and self.turn_rate == 0.0 and self.waypoints is None

    def pose(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """origin (E, 2), angle theta (E,) and velocity (E, 2) of the frame at times t (E,)."""
        t = np.asarray(t, dtype=np.float64)
        o = np.asarray(self.origin, dtype=np.float64)
        if self.waypoints is not None:
            return self._waypoint_pose(t, o)
        theta = self.heading + self.turn_rate * t
        v, w = self.speed, self.turn_rate
        if w == 0.0:
            disp = v * t[:, None] * np.array([-math.sin(self.heading), math.cos(self.heading)])
        else:
            disp = (v / w) * np.stack(
                [np.cos(theta) - math.cos(self.heading), np.sin(theta) - math.sin(self.heading)], -1
            )
        vel = v * np.stack([-np.sin(theta), np.cos(theta)], -1)
        return o + disp, theta, vel

    def _waypoint_pose(self, t, o):
        pts = np.vstack([o, np.asarray(self.waypoints, dtype=np.float64)])
        seg = np.diff(pts, axis=0)
        seg_len = np.linalg.norm(seg, axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg_len)])
        s = np.clip(self.speed * t, 0.0, cum[-1])
        idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
        frac = np.where(seg_len[idx] > 0, (s - cum[idx]) / np.where(seg_len[idx] > 0, seg_len[idx], 1), 0)
        origin = pts[idx] + frac[:, None] * seg[idx]
        theta = np.arctan2(-seg[idx, 0], seg[idx, 1])
        moving = (self.speed * t < cum[-1])[:, None]
        vel = np.where(moving, self.speed * np.stack([-np.sin(theta), np.cos(theta)], -1), 0.0)
        return origin, theta, vel


@dataclass(frozen=True)
class Channel:
    """Two parallel walls, a passage ``width`` wide and ``length`` long (section 4).

    The walls are rectangles ``wall_thickness`` thick on either side of the passage, centred at
    ``center``, the passage running along ``axis_angle`` (radians from +y, like a heading). The
    pressure F_C acts while the target's enclosing circle is within ``trigger_margin`` of the
    channel along its axis and overlaps it across.
    """

    center: tuple[float, float] = (0.0, 0.0)
    width: float = 30.0
    length: float = 60.0
    axis_angle: float = 0.0
    wall_thickness: float = 5.0
    trigger_margin: float = 10.0

    def __post_init__(self) -> None:
        for name in ("width", "length", "wall_thickness"):
            check_number(name, getattr(self, name), positive=True)
        check_number("trigger_margin", self.trigger_margin)
        object.__setattr__(self, "center", check_point("channel center", self.center))
        _check_angle("channel axis_angle", self.axis_angle)

    @property
    def axis(self) -> np.ndarray:
        return np.array([-math.sin(self.axis_angle), math.cos(self.axis_angle)])

    @property
    def normal(self) -> np.ndarray:
        return np.array([math.cos(self.axis_angle), math.sin(self.axis_angle)])

    def walls(self) -> list[np.ndarray]:
        """The two walls as counter-clockwise rectangles (4, 2) in the world frame."""
        c, ax, nm = np.asarray(self.center, float), self.axis, self.normal
        half_l, w0, w1 = self.length / 2, self.width / 2, self.width / 2 + self.wall_thickness
        out = []
        for side in (1.0, -1.0):
            corners = [(-half_l, w0), (half_l, w0), (half_l, w1), (-half_l, w1)]
            rect = np.array([c + a * ax + side * n * nm for a, n in corners])
            out.append(polygon(rect))
        return out

    def pressure_active(self, centre: np.ndarray, radius: np.ndarray) -> np.ndarray:
        """(E,) bool: the enclosing circle (centre (E, 2), radius (E,)) is at the channel."""
        rel = np.asarray(centre) - np.asarray(self.center)
        along, across = rel @ self.axis, rel @ self.normal
        near = np.abs(along) <= self.length / 2 + radius + self.trigger_margin
        return near & (np.abs(across) <= self.width / 2 + radius)


@dataclass(frozen=True)
class ContourController:
    """The deformable contour of section 4: a second-order controller on x1 = 1 - a (eq. 60).

    dx1/dt = x2, dx2/dt = -lambda_c x1 - b_c x2 + F_C, with b_c = sqrt(4 lambda_c + 1)
    (the friction factor), F_C = lambda_c (d - w_c) / d when w_c < d (eq. 58) and F_T =
    lambda_c x1 (eq. 57). The poles (-b_c +- 1) / 2 are real and distinct for every
    lambda_c > 0, so the step is integrated exactly by the matrix exponential.
    """

    lambda_c: float = 15.0
    enabled: bool = True

    def __post_init__(self) -> None:
        check_number("lambda_c", self.lambda_c, positive=True)

    @property
    def b_c(self) -> float:
        return math.sqrt(4.0 * self.lambda_c + 1.0)

    @property
    def poles(self) -> tuple[float, float]:
        return ((-self.b_c + 1.0) / 2.0, (-self.b_c - 1.0) / 2.0)

    def pressure(self, d: np.ndarray, w_c: float | np.ndarray) -> np.ndarray:
        """F_C (eq. 58): lambda_c (d - w_c) / d if w_c < d, else 0."""
        d, w_c = np.asarray(d, float), np.asarray(w_c, float)
        return np.where(w_c < d, self.lambda_c * (d - w_c) / d, 0.0)

    def discretize(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact zero-order-hold step: x(t + dt) = Phi x(t) + Gamma F_C."""
        lam = self.lambda_c
        A = np.array([[0.0, 1.0], [-lam, -self.b_c]])
        p1, p2 = self.poles
        V = np.array([[1.0, 1.0], [p1, p2]])
        Phi = V @ np.diag([math.exp(p1 * dt), math.exp(p2 * dt)]) @ np.linalg.inv(V)
        Gamma = np.linalg.solve(A, (Phi - np.eye(2)) @ np.array([0.0, 1.0]))
        return Phi, Gamma

    def step_response(self, t: np.ndarray, F_C: float) -> np.ndarray:
        """Analytic x1(t) from rest under constant F_C (for tests and figures)."""
        p1, p2 = self.poles
        t = np.asarray(t, float)
        x_inf = F_C / self.lambda_c
        return x_inf * (1.0 + (p2 * np.exp(p1 * t) - p1 * np.exp(p2 * t)) / (p1 - p2))


CONTOUR_SPACING = 0.5  # m between contour samples by default (docs/model.md section 7)
MIN_CONTOUR_POINTS = 256


def default_num_contour_points(shapes: list[np.ndarray]) -> int:
    """The default K for shapes (M, 2) an episode can hold: samples CONTOUR_SPACING apart on
    the longest contour, at least MIN_CONTOUR_POINTS (docs/model.md section 7: K = c_l / 0.5, at
    least 256). The one place this rule is written."""
    longest = max(float(geometry.perimeter(v)) for v in shapes)
    # capped: beyond MAX_CONTOUR_POINTS the spacing grows with the contour (bounded cost per step)
    return min(MAX_CONTOUR_POINTS, max(MIN_CONTOUR_POINTS, int(math.ceil(longest / CONTOUR_SPACING))))


def obstacle_sample_count(vertices: np.ndarray, spacing: float) -> int:
    """Samples of one obstacle outline (eqs. 40-41): ``spacing`` apart, at least 8 and at most
    MAX_CONTOUR_POINTS (beyond it the spacing grows)."""
    return min(MAX_CONTOUR_POINTS, max(8, int(math.ceil(float(geometry.perimeter(vertices)) / spacing))))


def _check_obstacles(obstacles: object) -> tuple:
    """``obstacles`` as a tuple of polygons, each a tuple of (x, y) float pairs (nested tuples, so
    that a frozen scenario compares and hashes; ``WorldConfig`` holds them as float64 (M, 2)
    arrays), counter-clockwise; anything else raises naming it."""
    if isinstance(obstacles, np.ndarray) and obstacles.ndim == 3:
        obstacles = list(obstacles)
    if isinstance(obstacles, (str, bytes, np.ndarray)) or not isinstance(obstacles, (tuple, list)):
        raise TypeError(
            f"obstacles must be a list of polygons ((M, 2) vertex arrays, metres), got {obstacles!r}"[:300]
        )
    out = []
    for j, o in enumerate(obstacles):
        try:
            out.append(tuple(map(tuple, polygon(geometry.as_vertices(o, f"obstacles[{j}]")).tolist())))
        except ValueError as err:
            raise ValueError(f"obstacles[{j}]: {err}"[:400]) from None
    return tuple(out)


@dataclass(frozen=True)
class WorldParams:
    """What a world is made of besides its target shapes: robots, time step, contour sampling,
    target motion, obstacles, an optional channel and the contour controller.

    The fields are declared here once. ``WorldConfig`` adds the shapes; a scenario
    (``swarm_env.scenarios.Scenario``) inherits these fields, so ``num_robots=``, ``dt=``,
    ``motion=``, ``obstacles=`` ... are scenario overrides, and ``world_params()`` hands them to
    the ``WorldConfig`` it builds, unchanged.

    Fields:
        num_robots: N robots per world.
        robot: the robot (RobotParams: mass, friction, limits, body radius, d_t).
        dt: the step (s); ``substeps`` semi-implicit Euler sub-steps of dt / substeps each.
        num_contour_points: K samples of every contour (eqs. 33-34); None applies
            ``default_num_contour_points`` to the largest contours the world can hold.
        motion: the target frame's trajectory (section 3.3).
        obstacles: polygons (M, 2) in the world frame (eqs. 40-41).
        channel: two walls and the contour controller's pressure F_C (section 4), or None.
        contour: the contour controller (eqs. 57-60); ``enabled=False`` keeps a = 1.
        obstacle_spacing: metres between the samples of an obstacle's boundary.
        contacts: "none" (the paper's point masses: bodies may overlap) or "solid" (robot
            bodies do not interpenetrate; ``swarm_env.contacts``). Obstacles and walls are
            always solid.
        restitution: e in [0, 1] of every contact (0: plastic, the default).
        contact_friction: Coulomb mu >= 0 of every contact (0: frictionless sliding).
    """

    num_robots: int = 30
    robot: RobotParams = field(default_factory=RobotParams)
    dt: float = 0.05
    substeps: int = 1
    num_contour_points: int | None = None
    motion: TargetMotion = field(default_factory=TargetMotion)
    obstacles: tuple = ()
    channel: Channel | None = None
    contour: ContourController = field(default_factory=ContourController)
    obstacle_spacing: float = 0.5
    contacts: str = "none"
    restitution: float = 0.0
    contact_friction: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.contacts, str) or self.contacts not in contact_model.CONTACT_MODES:
            raise ValueError(
                f"contacts must be one of {list(contact_model.CONTACT_MODES)}, got {self.contacts!r}"
            )
        check_number("restitution", self.restitution)
        check_number("contact_friction", self.contact_friction)
        for name in ("num_robots", "substeps"):  # normalised: 30.0 -> 30
            object.__setattr__(self, name, check_int(name, getattr(self, name)))
        check_number("dt", self.dt, positive=True)
        if self.num_contour_points is not None:
            k = check_int("num_contour_points", self.num_contour_points, minimum=3)
            object.__setattr__(self, "num_contour_points", k)
        for name, kind in (("robot", RobotParams), ("motion", TargetMotion), ("contour", ContourController)):
            if not isinstance(getattr(self, name), kind):
                raise TypeError(f"{name} must be a {kind.__name__}, got {getattr(self, name)!r}")
        if self.channel is not None and not isinstance(self.channel, Channel):
            raise TypeError(f"channel must be a Channel or None, got {self.channel!r}")
        if not isinstance(self.contour.enabled, (bool, np.bool_)):
            raise TypeError(f"contour_controller must be True or False, got {self.contour.enabled!r}")
        check_integrator(self.robot.mass, self.robot.friction, self.dt, int(self.substeps))
        check_number("obstacle_spacing", self.obstacle_spacing, positive=True)
        object.__setattr__(self, "obstacles", _check_obstacles(self.obstacles))

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """The names of WorldParams' own fields (those a scenario passes to its world)."""
        return tuple(f.name for f in dataclasses.fields(WorldParams))

    def world_params(self) -> dict:
        """These fields by name, to build a ``WorldConfig`` (``WorldConfig(**p.world_params(),
        shapes=...)``)."""
        return {name: getattr(self, name) for name in WorldParams.field_names()}


@dataclass(frozen=True, kw_only=True)
class WorldConfig(WorldParams):
    """Everything the world needs: ``WorldParams`` (robots, time step, motion, obstacles, channel,
    contour controller) and the target's shapes.

    ``shapes`` is a tuple of (start_time, vertices (M, 2) in the shape frame); the first must
    start at 0. ``num_contour_points`` None applies ``default_num_contour_points`` to these
    shapes (the one default and its rule). ``shape_choices`` instead (a tuple of vertices
    (M, 2), with ``shapes`` empty) gives each world one shape of the table per episode, chosen
    at ``World.reset`` (per-episode target randomisation). Obstacles are stored as float64
    arrays (M, 2).
    """

    shapes: tuple[tuple[float, np.ndarray], ...]
    shape_choices: tuple[np.ndarray, ...] = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "obstacles", tuple(np.asarray(o, dtype=np.float64) for o in self.obstacles))
        if self.shape_choices:
            if self.shapes:
                raise ValueError(
                    "give either shapes (a schedule) or shape_choices (drawn per episode), not both"
                )
        elif not self.shapes or self.shapes[0][0] != 0:
            raise ValueError(
                f"shapes must be a non-empty schedule whose first entry starts at 0, got times "
                f"{[s[0] for s in self.shapes]}"
            )
        times = [s[0] for s in self.shapes]
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise ValueError(f"shape schedule times must increase, got {times}")
        if self.num_contour_points is None:  # the one default: the rule below, over the shapes
            given = [v for _, v in self.shapes] or list(self.shape_choices)
            object.__setattr__(self, "num_contour_points", default_num_contour_points(given))


class World:
    """E batched worlds. Construct, then ``reset(positions)``, then ``step(u)`` repeatedly.

    Attributes (read them, do not write them):
        positions, velocities: (E, N, 2) float64, world frame.
        time: (E,) seconds since each world's reset.
        origin, theta, target_velocity: the target frame's pose (E, 2), (E,), (E, 2).
        deformation: (E, 2) state (x1, x2) of the contour controller.
        shape_index: (E,) index into the shape table (the schedule, or the shape choices).
        shape_scale: (E,) factor on the table's shape (1 unless ``reset`` set another).
        radius: (E,) circumradius of each world's target now: its largest vertex distance from
            the target frame's origin (``shapes.circumradius``; a named shape's ``radius``).
        contour_points, contour_weights: (E, K, 2), (E, K) world-frame samples now.
        contour_vertices: (E, M, 2) world-frame polygon now (padded).
        inside: (E, N) bool, n(l, p_i).
    """

    def __init__(self, config: WorldConfig, num_worlds: int = 1) -> None:
        if int(num_worlds) != num_worlds or num_worlds < 1:
            raise ValueError(f"num_worlds must be a positive integer, got {num_worlds!r}")
        self.config = config
        self.num_worlds = E = int(num_worlds)
        N, K = config.num_robots, config.num_contour_points
        assert K is not None, "WorldConfig.__post_init__ sets num_contour_points"
        self.per_world_shapes = bool(config.shape_choices)
        if self.per_world_shapes:
            shapes = [polygon(v) for v in config.shape_choices]
            self.shape_times = np.zeros(1)
        else:
            shapes = [polygon(v) for _, v in config.shapes]
            self.shape_times = np.array([t for t, _ in config.shapes], dtype=np.float64)
        self.shape_vertex_counts = np.array([len(v) for v in shapes], dtype=np.int64)  # (S,)
        sampled = [geometry.sample_contour(v, K) for v in shapes]
        self.shape_points = np.stack([s[0] for s in sampled])  # (S, K, 2), shape frame
        self.shape_weights = np.stack([s[1] for s in sampled])  # (S, K)
        self.shape_tangents = np.stack([geometry.sample_tangents(v, K) for v in shapes])
        self.shape_vertices = geometry.pad_vertices(shapes)  # (S, M, 2)
        circles = [geometry.smallest_enclosing_circle(v) for v in shapes]
        self.shape_circle_centre = np.stack([c for c, _ in circles])  # (S, 2)
        self.shape_circle_radius = np.array([r for _, r in circles])  # (S,)
        self.shape_circumradius = np.array([circumradius(v) for v in shapes])  # (S,), about the origin
        self.shape_perimeter = np.array([geometry.perimeter(v) for v in shapes])
        self._phi, self._gamma = config.contour.discretize(config.dt)

        obstacles = [polygon(v) for v in config.obstacles]
        if config.channel is not None:
            obstacles += config.channel.walls()
        self.obstacle_polygons: list[np.ndarray] = obstacles
        self.obstacle_edges = contact_model.obstacle_edges(obstacles)  # solid bodies (contacts.py)
        if obstacles:
            pts, wts = [], []
            for v in obstacles:
                p, w = geometry.sample_contour(v, obstacle_sample_count(v, config.obstacle_spacing))
                pts.append(p)
                wts.append(w)
            self.obstacle_points = np.concatenate(pts)  # (P, 2)
            self.obstacle_weights = np.concatenate(wts)  # (P,)
            self.obstacle_vertices = geometry.pad_vertices(obstacles)  # (O, M, 2)
        else:
            self.obstacle_points = np.zeros((0, 2))
            self.obstacle_weights = np.zeros((0,))
            self.obstacle_vertices = np.zeros((0, 3, 2))

        self.positions = np.zeros((E, N, 2))
        self.velocities = np.zeros((E, N, 2))
        self.time = np.zeros(E)
        self.deformation = np.zeros((E, 2))
        self.shape_index = np.zeros(E, dtype=np.int64)
        self.shape_scale = np.ones(E)
        self.origin = np.zeros((E, 2))
        self.theta = np.zeros(E)
        self.target_velocity = np.zeros((E, 2))
        self.pressure = np.zeros(E)
        self._contour_key: tuple[np.ndarray, ...] | None = None  # what the contour was built from
        self._update_target(np.arange(E))
        # no contacts before the robots are placed (all at the origin until ``reset``)
        # who is in the world (swarm_env.membership): set by the core, all True by default
        self.alive = np.ones((E, N), dtype=bool)
        self.present = np.ones((E, N), dtype=bool)
        self.robot_touching = np.zeros((E, N), dtype=bool)
        self.robot_penetration = np.zeros(E)
        self.obstacle_depth = np.full((E, N), -np.inf)
        self.obstacle_penetration = np.zeros(E)

    # ----------------------------------------------------------------- properties
    @property
    def num_robots(self) -> int:
        return self.config.num_robots

    @property
    def compression(self) -> np.ndarray:
        """a = 1 - x1 (E,), the contour's compression across the channel (eq. 62)."""
        return 1.0 - self.deformation[:, 0]

    @property
    def radius(self) -> np.ndarray:
        """(E,) circumradius of each world's current shape about the target frame's origin
        (``shapes.circumradius``: a named shape's ``radius``). The channel pressure uses the
        smallest enclosing circle instead (``shape_circle_radius``, section 4's R)."""
        return self.shape_circumradius[self.shape_index] * self.shape_scale

    def shape_frame_vertices(self, world: int) -> list[np.ndarray]:
        """The shapes world ``world`` can hold this episode, (M, 2) each in the shape frame,
        unpadded: every scheduled shape, or its own drawn one (scaled)."""
        scale = self.shape_scale[world]
        if self.per_world_shapes:
            s = int(self.shape_index[world])
            return [self.shape_vertices[s, : self.shape_vertex_counts[s]] * scale]
        return [v[:m] * scale for v, m in zip(self.shape_vertices, self.shape_vertex_counts, strict=True)]

    def target_vertices(self, world: int) -> np.ndarray:
        """(M, 2) world ``world``'s target polygon now (moved and deformed), unpadded."""
        m = int(self.shape_vertex_counts[self.shape_index[world]])
        return self.contour_vertices[world, :m].copy()

    # state the world changes in place (``reset``, ``_update_target``): ``snapshot`` copies these
    _IN_PLACE_STATE = (
        "positions",
        "velocities",
        "time",
        "deformation",
        "shape_index",
        "shape_scale",
        "origin",
        "theta",
        "target_velocity",
        "pressure",
    )

    def snapshot(self) -> World:
        """A frozen copy of the current state for a later read (the step view's controller,
        computed when first read): a shallow copy whose arrays that the world writes in place
        are copied (the others -- the contour, the inside flags, the tables -- are replaced,
        never written, by a step, so they are shared)."""
        snap = object.__new__(type(self))
        snap.__dict__.update(self.__dict__)
        for name in self._IN_PLACE_STATE:
            setattr(snap, name, getattr(self, name).copy())
        return snap

    def target_is_fixed(self) -> bool:
        """True when a step cannot move, switch or deform the target: a static motion, one
        shape (not a schedule of several; or a shape drawn per world), no channel pressure
        and no deformation left. Then ``step`` keeps the contour and only recomputes the
        inside flags (the pose of a static motion is its constant origin and heading, the
        very numbers ``_update_target`` would write again)."""
        cfg = self.config
        if not cfg.motion.is_static:
            return False
        if cfg.channel is not None and cfg.contour.enabled:
            return False
        if not self.per_world_shapes and len(self.shape_times) > 1:
            return False
        return not self.deformation.any()

    # ----------------------------------------------------------------- state changes
    def reset(
        self,
        positions: np.ndarray,
        velocities: np.ndarray | None = None,
        worlds: np.ndarray | None = None,
        shapes: np.ndarray | None = None,
        scales: np.ndarray | None = None,
    ) -> None:
        """Put the selected worlds (default all) back at t = 0 with the given robot states.

        Args:
            positions: (len(worlds), N, 2) world-frame positions.
            velocities: same shape, default zero.
            worlds: indices of the worlds to reset.
            shapes: (len(worlds),) indices into ``shape_choices`` (only with shape choices);
                None keeps each world's shape.
            scales: (len(worlds),) factors > 0 on those shapes; None keeps each world's scale.
        """
        idx = np.arange(self.num_worlds) if worlds is None else np.asarray(worlds, dtype=np.int64)
        pos = np.asarray(positions, dtype=np.float64)
        expected = (len(idx), self.num_robots, 2)
        if pos.shape != expected:
            raise ValueError(f"reset positions must have shape {expected}, got {pos.shape}")
        if not np.all(np.isfinite(pos)):
            raise ValueError("reset positions contain NaN or infinite values")
        vel = np.zeros_like(pos) if velocities is None else np.asarray(velocities, dtype=np.float64)
        if vel.shape != expected:
            raise ValueError(f"reset velocities must have shape {expected}, got {vel.shape}")
        if shapes is not None:
            if not self.per_world_shapes:
                raise ValueError(
                    "reset(shapes=...) needs a world with shape_choices (its shapes follow the schedule)"
                )
            sh = np.asarray(shapes)
            if sh.shape != (len(idx),) or sh.dtype.kind not in "iu":
                raise ValueError(f"reset shapes must be {len(idx)} integer indices, got {shapes!r}")
            if np.any((sh < 0) | (sh >= len(self.shape_vertex_counts))):
                raise ValueError(
                    f"reset shapes must index the {len(self.shape_vertex_counts)} shape choices, got {shapes!r}"
                )
        if scales is not None:
            sc = np.asarray(scales, dtype=np.float64)
            if sc.shape != (len(idx),) or not np.all(np.isfinite(sc) & (sc > 0)):
                raise ValueError(f"reset scales must be {len(idx)} finite factors > 0, got {scales!r}")
        if shapes is not None:
            self.shape_index[idx] = sh
        if scales is not None:
            self.shape_scale[idx] = sc
        self.positions[idx] = pos
        self.velocities[idx] = vel
        self.time[idx] = 0.0
        self.deformation[idx] = 0.0
        self.pressure[idx] = 0.0
        self._update_target(idx)
        self._observe_contacts()

    @property
    def masked(self) -> bool:
        """True when some slot is not an alive robot (``alive``, ``present``)."""
        return not self.alive.all()

    def set_membership(self, alive: np.ndarray, present: np.ndarray) -> None:
        """Set the (E, N) masks (``swarm_env.membership``): robots that are not alive are not
        actuated and do not move (velocity zero); those not present are in no pair or contact.
        A robot leaving ``alive`` is stopped at once (velocity zero)."""
        alive, present = np.asarray(alive, dtype=bool), np.asarray(present, dtype=bool)
        if alive.shape != self.alive.shape or present.shape != self.alive.shape or (alive & ~present).any():
            raise ValueError(
                f"membership masks must be {self.alive.shape} bool with alive a subset of present, got "
                f"{alive.shape} and {present.shape}"
            )
        self.alive, self.present = alive, present
        if not alive.all():
            self.velocities = np.where(alive[..., None], self.velocities, 0.0)
        self._observe_contacts()

    def set_scales(self, scales: np.ndarray) -> None:
        """Scale every world's target by ``scales`` (E,) without touching the robots (before the
        first ``reset``: the robots all sit at the origin, and their contacts are not computed)."""
        sc = np.asarray(scales, dtype=np.float64)
        if sc.shape != (self.num_worlds,) or not np.all(np.isfinite(sc) & (sc > 0)):
            raise ValueError(f"scales must be {self.num_worlds} finite factors > 0, got {scales!r}")
        self.shape_scale[:] = sc
        self._update_target(np.arange(self.num_worlds))

    def step(self, u: np.ndarray) -> None:
        """Advance every world by dt under control forces u (E, N, 2) in newtons. Robots that
        are not ``alive`` stay where they are, at rest (a stopped robot is a static body)."""
        u = np.asarray(u, dtype=np.float64)
        if u.shape != self.positions.shape:
            raise ValueError(f"u must have shape {self.positions.shape}, got {u.shape}")
        if not np.all(np.isfinite(u)):
            raise ValueError("u contains NaN or infinite values")
        from swarm_env.forces import limit_norm

        cfg = self.config
        rp = cfg.robot
        u = limit_norm(u, rp.max_force)
        h = cfg.dt / cfg.substeps
        v, p = self.velocities, self.positions
        solid = cfg.contacts == "solid"
        e, mu = float(cfg.restitution), float(cfg.contact_friction)
        edges, r = self.obstacle_edges, rp.body_radius
        masked = self.masked  # robots failed, not joined or padding (swarm_env.membership)
        still = ~self.alive[..., None] if masked else None
        members = self.present if masked else None
        for _ in range(cfg.substeps):
            v = limit_norm(v + h * (u - rp.friction * v) / rp.mass, rp.v_max)
            if still is not None:
                v = np.where(still, 0.0, v)
            moved, v, held = contact_model.resolve_obstacles(p, p + h * v, v, edges, r, e, mu)
            # without obstacles one robot pass is all there is to do
            for _ in range((contact_model.ROUNDS if edges is not None else 1) if solid else 0):
                # robots, then the obstacles again (a crowd never pushes a body into a wall)
                start = moved
                pinned = held if still is None else held | still[..., 0]  # a stopped robot is static
                moved, v = contact_model.resolve_robots(
                    start, v, r, e, mu, pinned=pinned, edges=edges, members=members
                )
                moved, v, held = contact_model.resolve_obstacles(start, moved, v, edges, r, e, mu)
            if still is not None:
                moved, v = np.where(still, p, moved), np.where(still, 0.0, v)
            p = moved
        self.velocities, self.positions = v, p
        fixed = self.target_is_fixed()  # decided before time advances
        self.time = self.time + cfg.dt
        if fixed:  # the contour and the pose stay as they are: only the robots moved
            self.inside = geometry.points_in_polygon(self.positions, self.contour_vertices)
        else:
            self._advance_contour()
            self._update_target(np.arange(self.num_worlds))
        self._observe_contacts()

    def _advance_contour(self) -> None:
        ctl = self.config.contour
        if self.config.channel is None or not ctl.enabled:
            self.pressure = np.zeros(self.num_worlds)
        else:
            self.pressure = self._channel_pressure()
        # x <- Phi x + Gamma F_C, written out per component: a matrix product over the batch
        # (deformation @ Phi.T) rounds differently with E (BLAS picks its kernel by the row
        # count), so a world's result would depend on how many worlds are stepped together.
        (p00, p01), (p10, p11) = self._phi
        g0, g1 = self._gamma
        x0, x1 = self.deformation[:, 0], self.deformation[:, 1]
        f = self.pressure
        self.deformation = np.stack([(p00 * x0 + p01 * x1) + f * g0, (p10 * x0 + p11 * x1) + f * g1], axis=-1)

    def _channel_pressure(self) -> np.ndarray:
        """F_C (E,) from the channel ahead of the formation (eq. 58)."""
        ch = self.config.channel
        assert ch is not None
        s, scale = self.shape_index, self.shape_scale
        centre = geometry.pose_to_world(
            (self.shape_circle_centre[s] * scale[:, None])[:, None, :], self.origin, self.theta
        )[:, 0]
        radius = self.shape_circle_radius[s] * scale
        active = ch.pressure_active(centre, radius)
        return np.where(active, self.config.contour.pressure(2 * radius, ch.width), 0.0)

    def _update_target(self, idx: np.ndarray) -> None:
        origin, theta, vel = self.config.motion.pose(self.time[idx])
        self.origin[idx], self.theta[idx], self.target_velocity[idx] = origin, theta, vel
        if not self.per_world_shapes:  # with shape choices each world keeps its drawn shape
            self.shape_index[idx] = np.searchsorted(self.shape_times, self.time[idx] + 1e-9, side="right") - 1
        s, scale = self.shape_index, self.shape_scale
        a = self.compression
        key = (s, scale, a, self.origin, self.theta)
        cached = self._contour_key
        if cached is None or not all(np.array_equal(x, y) for x, y in zip(key, cached, strict=True)):
            # the contour changes only with the pose, the shape or the deformation (a static,
            # undeformed target keeps the very same samples, so they are not recomputed)
            self._contour_key = tuple(np.copy(x) for x in key)
            # scale * x is exact for the default scale 1, so a fixed target is bit for bit as before
            self.contour_points = geometry.pose_to_world(
                geometry.compress(self.shape_points[s] * scale[:, None, None], a), self.origin, self.theta
            )
            self.contour_weights = self.shape_weights[s] * scale[:, None] * self._arc_scale(s, a)
            self.contour_vertices = geometry.pose_to_world(
                geometry.compress(self.shape_vertices[s] * scale[:, None, None], a), self.origin, self.theta
            )
        self.inside = geometry.points_in_polygon(self.positions, self.contour_vertices)

    def _arc_scale(self, s: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Weight factor ||diag(a, 1/a) t_k|| of each sample of the deformed contour, (E, K).

        Arc length on an edge of unit tangent t scales by ||diag(a, 1/a) t|| under eq. 62, so
        the weights still sum to the deformed contour's length c_l (eq. 33).
        """
        t = self.shape_tangents[s]
        a = a[:, None]
        return np.sqrt((a * t[..., 0]) ** 2 + (t[..., 1] / a) ** 2)

    # ----------------------------------------------------------------- queries
    def _observe_contacts(self) -> None:
        """The contact state of the current positions (docs/model.md, "Contacts"):
        ``robot_touching`` (E, N) bool and ``robot_penetration`` (E,) m, the deepest robot-robot
        overlap 2 r - d; ``obstacle_depth`` (E, N) m (r minus the signed distance to the nearest
        obstacle, <= 0 when clear) and ``obstacle_penetration`` (E,) m, its largest value (>= 0)."""
        r = self.config.robot.body_radius
        members = self.present if not self.present.all() else None
        self.robot_touching, self.robot_penetration = contact_model.robot_overlap(self.positions, r, members)
        self.obstacle_depth = contact_model.obstacle_depth(self.positions, self.obstacle_edges, r)
        if members is not None:  # an absent robot touches nothing
            self.obstacle_depth = np.where(members, self.obstacle_depth, -np.inf)
        self.obstacle_penetration = np.maximum(self.obstacle_depth.max(axis=-1), 0.0)

    def obstacle_contact(self) -> np.ndarray:
        """(E, N) bool: a robot's body touches an obstacle or wall (its centre inside one, or
        within its body radius of one, to ``contacts.TOUCH_SLOP``: a body resting against a
        solid wall touches it)."""
        return self.obstacle_depth > -contact_model.TOUCH_SLOP * self.config.robot.body_radius
