"""The paper's experiments (section 5) as data, at the scale of docs/model.md section 7.

A ``Scenario`` is a frozen dataclass: robots, initial layout, shape schedule, target motion,
obstacles, channel, parameters and horizon. ``make_scenario(name, **overrides)`` looks one up
in the registry and applies overrides; unknown names raise with the list of valid ones.

Per-episode target randomisation (the overrides ``shape_choices`` and ``radius_range``): at
every reset each world draws its own target from its own reset Generator -- first a shape
uniformly from ``shape_choices`` (registered names or (M, 2) vertex arrays in the target
frame), then a circumradius uniformly in ``radius_range`` = (lo, hi) metres (a vertex array is
scaled about the target frame's origin so that its largest vertex distance from that origin,
``shapes.circumradius``, is that radius).
Without ``radius_range`` the radius is ``radius`` (vertex arrays are used as ``shape`` uses
them); without ``shape_choices`` the shape is ``shape``. Neither combines with a shape
schedule (``schedule``): a transition already fixes the shapes, so giving both raises. Both
None (the default) is the fixed target of before.

| name              | paper      | robots | target                                          |
|-------------------|------------|--------|-------------------------------------------------|
| convergence       | Fig. 6     | 30     | static shape, R = 100 m, robots in a box below  |
| transition        | Fig. 7     | 10     | triangle -> pentagon -> square every 20 s, R=80 |
| transition_moving | Fig. 7     | 10     | the same schedule, moving at 0.5 m/s            |
| obstacles         | Figs. 3, 8 | 15     | triangle R = 25 at (0, 130) behind a wall       |
| obstacles_field   | Fig. 8     | 15     | the same behind five blocks                     |
| moving            | Fig. 9a    | 10     | square R = 80, 0.5 m/s, turning 0.02 rad/s      |
| channel           | Fig. 9b-d  | 15     | square R = 30 through a 30 m channel            |
| channel_triangle  | Fig. 9b-d  | 15     | triangle R = 30 through the same channel        |
| swarm             | (large N)  | 1,000  | square, R = 6 m sqrt(N / 2) (134 m at 1,000),   |
|                   |            |        | from a box of side 6 m sqrt(N) below; beta_m =  |
|                   |            |        | 0.5, k_m = 80.3, "field" repulsion, K = 1024    |
|                   |            |        | (``swarm_env.swarm_scenario`` says why)         |
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from swarm_env import geometry, membership
from swarm_env.controller import Variants
from swarm_env.forces import ForceParams
from swarm_env.shapes import circumradius, make_shape
from swarm_env.validation import MAX_EXPONENT, MAX_POSITION, check_int, check_number, check_point
from swarm_env.world import (
    Channel,
    RobotParams,
    TargetMotion,
    WorldConfig,
    WorldParams,
    default_num_contour_points,
)

__all__ = [
    "Layout",
    "Scenario",
    "SCENARIOS",
    "register",
    "derive",
    "make_scenario",
    "scenario_names",
    "default_num_contour_points",
    "override_names",
    "OVERRIDE_ROUTES",
    "UnknownOverrideError",
    "UnknownScenarioError",
]


@dataclass(frozen=True)
class Layout:
    """How robots start.

    kind:
        "below": uniform in a ``size`` x ``size`` box centred ``gap`` below the shape's lowest
            point (convergence);
        "box": uniform in a ``size`` x ``size`` box centred at ``center``;
        "line": evenly on y = ``center[1]`` from x = ``x_range[0]`` to ``x_range[1]``;
        "shape": uniform inside the initial target shape (rejection sampling).
    """

    kind: str = "below"
    size: float = 100.0
    gap: float = 100.0
    center: tuple[float, float] = (0.0, 0.0)
    x_range: tuple[float, float] = (-28.0, 28.0)

    def __post_init__(self) -> None:
        kinds = ("below", "box", "line", "shape")
        if self.kind not in kinds:
            raise ValueError(f"unknown layout kind {self.kind!r}; choose one of {list(kinds)}")
        for name in ("size", "gap"):
            x = check_number(
                f"layout {name}", getattr(self, name), positive=name == "size", maximum=MAX_POSITION
            )
            object.__setattr__(self, name, x)
        object.__setattr__(self, "center", check_point("layout center", self.center))
        object.__setattr__(self, "x_range", check_point("layout x_range", self.x_range))

    def sample(self, rng: np.random.Generator, n: int, vertices: np.ndarray) -> np.ndarray:
        """(n, 2) world-frame start positions; ``vertices`` is the world-frame shape at t = 0."""
        if self.kind == "line":
            x = np.linspace(self.x_range[0], self.x_range[1], n) if n > 1 else np.zeros(1)
            return np.stack([x, np.full(n, float(self.center[1]))], axis=1)
        if self.kind == "shape":
            lo, hi = vertices.min(axis=0), vertices.max(axis=0)
            out = np.empty((0, 2))
            while len(out) < n:
                cand = rng.uniform(lo, hi, size=(4 * n, 2))
                keep = geometry.points_in_polygon(cand[None], vertices[None])[0]
                out = np.vstack([out, cand[keep]])
            return out[:n]
        if self.kind == "below":
            centre = np.array([vertices[:, 0].mean(), vertices[:, 1].min() - self.gap])
        else:
            centre = np.asarray(self.center, dtype=np.float64)
        return centre + rng.uniform(-self.size / 2, self.size / 2, size=(n, 2))


@dataclass(frozen=True, kw_only=True)
class Scenario(WorldParams):
    """One experiment. ``shape``/``radius`` give the target unless ``schedule`` lists
    (start_time, shape) pairs.

    The configurations of the layers below are held, not copied. The world's fields are
    inherited from ``world.WorldParams`` (declared there once): ``num_robots``, ``robot``
    (RobotParams), ``dt``, ``substeps``, ``num_contour_points`` (None: the default rule over
    the largest contours the scenario can draw), ``motion``, ``obstacles``, ``channel``,
    ``contour`` (ContourController: lambda_c, enabled) and ``obstacle_spacing``; ``world_config``
    passes them on and adds the shapes. The scenario adds ``params`` (ForceParams) and
    ``variants`` (Variants: attraction, repulsion, obstacle). ``make_scenario`` routes the flat
    override names users pass (``k_a``, ``mass``, ``attraction``, ``lambda_c``,
    ``contour_controller``, ...) into them through ``OVERRIDE_ROUTES``.

    ``shape_choices`` (a tuple of shapes) and ``radius_range`` ((lo, hi) metres) draw the
    target per episode and per world (see the module docstring); None keeps it fixed.
    ``failure_times``, ``failure_rate``, ``failure_mode``, ``join_times`` and
    ``num_robots_choices`` make robots fail or join and draw each world's swarm size, within
    ``num_robots`` slots (``swarm_env.membership``; with ``num_robots_choices`` num_robots
    becomes the largest choice).
    All fields are keywords: ``Scenario(name="mine", num_robots=8, shape="triangle", ...)``.
    """

    name: str
    description: str = ""
    shape: str | tuple = "square"
    radius: float = 100.0
    schedule: tuple[tuple[float, str | tuple], ...] = ()
    layout: Layout = field(default_factory=Layout)
    params: ForceParams = field(default_factory=ForceParams)
    variants: Variants = field(default_factory=Variants)
    horizon: float = 300.0
    shape_choices: tuple | None = None
    radius_range: tuple[float, float] | None = None
    failure_times: tuple[float, ...] = ()
    failure_rate: float = 0.0
    failure_mode: str = "stop"
    join_times: tuple[float, ...] = ()
    num_robots_choices: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        super().__post_init__()  # the world's fields (WorldParams)
        # robots that fail or join, swarm sizes per world (swarm_env.membership)
        object.__setattr__(self, "failure_times", membership.check_times("failure_times", self.failure_times))
        object.__setattr__(self, "join_times", membership.check_times("join_times", self.join_times))
        object.__setattr__(self, "failure_rate", check_number("failure_rate", self.failure_rate))
        object.__setattr__(self, "failure_mode", membership.check_failure_mode(self.failure_mode))
        sizes = membership.check_size_choices(self.num_robots_choices)
        object.__setattr__(self, "num_robots_choices", sizes)
        if sizes is not None and self.num_robots != max(sizes):  # the slots: the largest size
            object.__setattr__(self, "num_robots", max(sizes))
        self.membership()  # validates the joiners against the smallest size
        check_number("horizon", self.horizon, positive=True)
        check_number("radius", self.radius, positive=True)
        for name, kind in (("layout", Layout), ("params", ForceParams), ("variants", Variants)):
            if not isinstance(getattr(self, name), kind):
                raise TypeError(f"{name} must be a {kind.__name__}, got {getattr(self, name)!r}")
        # normalised to nested tuples, so that the frozen dataclass compares and hashes
        object.__setattr__(self, "shape_choices", _check_shape_choices(self.shape_choices))
        object.__setattr__(self, "radius_range", _check_radius_range(self.radius_range))
        if self.randomises_target and self.schedule:
            given = [n for n in ("shape_choices", "radius_range") if getattr(self, n) is not None]
            raise ValueError(
                f"{' and '.join(given)} cannot be combined with a shape schedule (scenario {self.name!r} "
                f"has schedule {[t for t, _ in self.schedule]}); pass schedule=() to draw a static target "
                "per episode instead"
            )
        object.__setattr__(self, "schedule", _check_schedule(self.schedule))
        exponent = self.params.beta_m * self.robot.diameter  # eq. 38's largest exponent
        if exponent > MAX_EXPONENT:
            raise ValueError(
                f"beta_m={self.params.beta_m:g} x diameter={self.robot.diameter:g} = {exponent:g} exceeds "
                f"{MAX_EXPONENT:g}: eq. 38's e^(beta_m d_t) would overflow the force; lower beta_m or diameter"
            )
        self._check_travel()
        self.shape_vertices()  # validates shape, radius and schedule
        self.target_choices()  # validates the choices

    def _check_travel(self) -> None:
        """The target stays within MAX_POSITION for the whole horizon (its unicycle covers at
        most speed * horizon; with waypoints it stays on them, already bounded)."""
        m = self.motion
        if m.waypoints is not None:
            return
        reach = max(abs(m.origin[0]), abs(m.origin[1])) + m.speed * self.horizon + self.radius
        if reach > MAX_POSITION:
            raise ValueError(
                f"the target travels out of range: origin {m.origin} + speed {m.speed:g} m/s x horizon "
                f"{self.horizon:g} s (+ radius {self.radius:g} m) reaches {reach:.3g} m, beyond MAX_POSITION = "
                f"{MAX_POSITION:g} m; reduce speed, horizon (max_cycles) or the origin"
            )

    def membership(self) -> membership.Schedule:
        """The robots that fail or join and the swarm sizes (``swarm_env.membership``)."""
        return membership.Schedule(
            self.num_robots,
            self.failure_times,
            self.failure_rate,
            self.failure_mode,
            self.join_times,
            self.num_robots_choices,
        )

    @property
    def max_cycles(self) -> int:
        """Steps per episode: ceil(horizon / dt)."""
        return int(math.ceil(self.horizon / self.dt - 1e-9))

    @property
    def has_static_final_target(self) -> bool:
        return self.motion.is_static

    @property
    def randomises_target(self) -> bool:
        """True when each episode draws its own target (``shape_choices`` or ``radius_range``)."""
        return self.shape_choices is not None or self.radius_range is not None

    def shape_vertices(self) -> list[tuple[float, np.ndarray]]:
        """The schedule as (start_time, vertices (M, 2)) pairs, shape frame."""
        entries = self.schedule or ((0.0, self.shape),)
        return [(float(t), make_shape(_as_shape(s), self.radius)) for t, s in entries]

    def target_choices(self) -> list[tuple[str, np.ndarray]]:
        """The shapes an episode may draw, as (label, vertices (M, 2) in the shape frame).

        The label is the registered name, or "custom_<j>" for the j-th vertex array of
        ``shape_choices`` ("custom" for a vertex-array ``shape``). Without ``radius_range``
        the vertices are at their final size; with it a shape is drawn at circumradius 1 (a
        vertex array as given) and the episode scales it to the drawn radius.
        """
        if self.shape_choices is None:
            labelled = [(_label(self.shape, None), self.shape)]
        else:
            labelled = [(_label(s, j), s) for j, s in enumerate(self.shape_choices)]
        radius = self.radius if self.radius_range is None else 1.0
        out = []
        for j, (label, s) in enumerate(labelled):
            try:
                out.append((label, make_shape(_as_shape(s), radius)))
            except ValueError as err:
                where = "shape" if self.shape_choices is None else f"shape_choices[{j}]"
                raise ValueError(f"{where}: {err}") from None
        return out

    def shape_labels(self) -> list[str]:
        """Names of the world's shape table (``World.shape_index`` indexes it): the schedule's
        shapes, or the choices of ``target_choices``."""
        if self.randomises_target:
            return [label for label, _ in self.target_choices()]
        entries = self.schedule or ((0.0, self.shape),)
        return [_label(s, None) for _, s in entries]

    def _contour_shapes(self) -> list[np.ndarray]:
        """Every contour an episode can hold, at its largest size (to choose K)."""
        if not self.randomises_target:
            return [v for _, v in self.shape_vertices()]
        out = [v for _, v in self.target_choices()]
        if self.radius_range is not None:
            hi = float(self.radius_range[1])
            out = [v * (hi / circumradius(v)) for v in out]
        return out

    def world_config(self) -> WorldConfig:
        """The world of this scenario: its ``WorldParams`` fields as they are, the shapes (the
        schedule, or the choices drawn per episode) and K (``num_contour_points``, else the
        default rule over ``_contour_shapes``)."""
        if self.randomises_target:
            shapes: tuple = ()
            choices = tuple(v for _, v in self.target_choices())
        else:
            shapes, choices = tuple(self.shape_vertices()), ()
        k = self.num_contour_points
        if k is None:
            k = default_num_contour_points(self._contour_shapes())
        params = {**self.world_params(), "num_contour_points": k}
        return WorldConfig(**params, shapes=shapes, shape_choices=choices)

    def initial_positions(self, rng: np.random.Generator, vertices_world: np.ndarray) -> np.ndarray:
        return self.layout.sample(rng, int(self.num_robots), vertices_world)


def _as_shape(shape, name: str = "shape"):
    return shape if isinstance(shape, str) else geometry.as_vertices(shape, name)


def _check_schedule(schedule) -> tuple:
    """``schedule`` as a tuple of (start_time, shape) pairs with finite times >= 0."""
    if isinstance(schedule, (str, bytes)) or not isinstance(schedule, (tuple, list)):
        raise TypeError(f"schedule must be a list of (start_time, shape) pairs, got {schedule!r}"[:300])
    out = []
    for j, entry in enumerate(schedule):
        if isinstance(entry, (str, bytes)) or not hasattr(entry, "__len__") or len(entry) != 2:
            raise ValueError(f"schedule[{j}] must be a (start_time, shape) pair, got {entry!r}"[:300])
        t, shape = entry
        out.append((check_number(f"schedule[{j}] start_time", t), shape))
    return tuple(out)


def _label(shape, j: int | None) -> str:
    if isinstance(shape, str):
        return shape
    return "custom" if j is None else f"custom_{j}"


def _check_shape_choices(choices) -> tuple | None:
    """``shape_choices`` as a tuple of names and nested-tuple vertex arrays, or None."""
    if choices is None:
        return None
    if isinstance(choices, (str, bytes)) or not isinstance(choices, (tuple, list, np.ndarray)):
        raise ValueError(
            f"shape_choices must be a tuple or list of shapes (names or (M, 2) vertex arrays), got "
            f"{choices!r}"
        )
    if isinstance(choices, np.ndarray) and choices.ndim == 2:
        raise ValueError(
            f"shape_choices must be a list of shapes, got one (M, 2) array {choices.tolist()}; "
            "wrap it in a list, or pass it as shape="
        )
    if len(choices) == 0:
        raise ValueError("shape_choices must hold at least one shape, got an empty sequence")
    out: list[str | tuple] = []
    for j, s in enumerate(choices):
        if isinstance(s, str):
            out.append(s)
            continue
        try:
            arr = np.asarray(s, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(
                f"shape_choices[{j}] must be a shape name or an (M, 2) vertex array, got {s!r}"
            ) from None
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise ValueError(f"shape_choices[{j}] must be a shape name or an (M, 2) vertex array, got {s!r}")
        out.append(tuple(map(tuple, arr.tolist())))
    return tuple(out)


def _check_radius_range(value) -> tuple[float, float] | None:
    """``radius_range`` as (lo, hi) floats with 0 < lo <= hi, or None."""
    if value is None:
        return None
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
        raise ValueError(f"radius_range must be a pair (lo, hi) of metres, got {value!r}")
    for x in value:
        if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer, np.floating)):
            raise ValueError(f"radius_range must be a pair (lo, hi) of numbers, got {value!r}")
    try:
        lo, hi = (check_number("radius_range", x, positive=True) for x in value)
    except ValueError as err:
        raise ValueError(f"{err} (radius_range={value!r})"[:300]) from None
    if lo > hi:
        raise ValueError(f"radius_range (lo, hi) needs lo <= hi, got {value!r}")
    return (lo, hi)


SCENARIOS: dict[str, Scenario] = {}


def register(scenario: Scenario) -> Scenario:
    """Add a scenario to the registry (by its name); returns it."""
    SCENARIOS[scenario.name] = scenario
    return scenario


def derive(base: str | Scenario, name: str, description: str = "", **overrides) -> Scenario:
    """A new scenario: ``base`` (a registered name or a Scenario) with ``overrides`` applied as
    ``make_scenario`` applies them, under a new name. Register it with ``register``::

        register(derive("convergence", "convergence_small", "R = 50 m", radius=50.0, num_robots=20))
    """
    scenario = make_scenario(base, **overrides)
    return dataclasses.replace(scenario, name=name, description=description or scenario.description)


def scenario_names() -> list[str]:
    return sorted(SCENARIOS)


class UnknownScenarioError(ValueError):
    """A scenario name that is not registered; ``name`` and ``registered`` say which."""

    def __init__(self, name: str, registered: list[str]) -> None:
        self.name, self.registered = name, list(registered)
        super().__init__(
            f"unknown scenario {name!r}{_near(name, self.registered)}; registered: {self.registered}"
        )


class UnknownOverrideError(ValueError):
    """Keyword(s) no configuration takes; ``unknown`` and ``valid`` list them. Callers that
    accept more keywords (``swarm_env.core.make_config``) catch this type, not its text."""

    def __init__(self, unknown: list[str], valid: list[str], what: str = "override") -> None:
        self.unknown, self.valid = sorted(unknown), sorted(valid)
        hint = "".join(_near(str(u), self.valid) for u in self.unknown[:1])
        super().__init__(f"unknown {what}(s) {self.unknown}{hint}; valid: {self.valid}")


def _near(word: str, choices: list[str]) -> str:
    """``" (did you mean 'x'?)"`` for the closest of ``choices`` (difflib), or ``""``."""
    import difflib

    close = difflib.get_close_matches(word, [str(c) for c in choices], n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


_SCENARIO_FIELDS = tuple(f.name for f in dataclasses.fields(Scenario) if f.name != "name")

#: Flat override name -> (the Scenario field holding a configuration, that configuration's field).
OVERRIDE_ROUTES: dict[str, tuple[str, str]] = {
    **{name: ("params", name) for name in ForceParams.field_names()},
    **{f.name: ("robot", f.name) for f in dataclasses.fields(RobotParams)},
    **{f.name: ("variants", f.name) for f in dataclasses.fields(Variants)},
    "lambda_c": ("contour", "lambda_c"),
    "contour_controller": ("contour", "enabled"),
}


def override_names() -> list[str]:
    """Every keyword ``make_scenario`` accepts."""
    return sorted(set(_SCENARIO_FIELDS) | set(OVERRIDE_ROUTES) | {"max_cycles", "origin"})


def _route(base: Scenario, overrides: dict) -> None:
    """Replace the flat names of ``OVERRIDE_ROUTES`` in ``overrides`` by the configurations
    they change (built from ``overrides``' own configuration, if given, else ``base``'s)."""
    routed: dict[str, dict] = {}
    for name in [k for k in overrides if k in OVERRIDE_ROUTES]:
        holder, attr = OVERRIDE_ROUTES[name]
        routed.setdefault(holder, {})[attr] = overrides.pop(name)
    for holder, changes in routed.items():
        overrides[holder] = dataclasses.replace(overrides.get(holder, getattr(base, holder)), **changes)


def make_scenario(scenario: str | Scenario = "convergence", **overrides) -> Scenario:
    """A registered scenario (or the given one) with overrides applied.

    Overrides are Scenario fields (num_robots, shape, radius, shape_choices, radius_range,
    obstacles, horizon, dt, ...), ForceParams fields (k_a, beta_r, R_s, ...), RobotParams
    fields (mass, v_max, ...), ``max_cycles`` (steps; sets horizon = max_cycles * dt; give it
    or ``horizon``, not both) and ``origin`` ((x, y) m: where the target frame starts,
    replacing the motion's origin).

    ``shape`` is a registered name (sized by ``radius``) or vertices (M, 2) in the target
    frame, in metres (see ``swarm_env.shapes``): vertices are used as given, ``radius``
    becomes their circumradius, and giving ``radius`` too raises.

    Raises:
        UnknownScenarioError, UnknownOverrideError (both ValueError): an unknown scenario or
            override name (listing the valid ones);
            ``shape`` with ``shape_choices`` or ``radius`` with ``radius_range``; ``horizon``
            with ``max_cycles``; ``radius`` with vertex ``shape``; a bad ``origin``; an
            invalid value (named in the message).
    """
    if isinstance(scenario, Scenario):
        base = scenario
    elif isinstance(scenario, str):
        if scenario not in SCENARIOS:
            raise UnknownScenarioError(scenario, scenario_names())
        base = SCENARIOS[scenario]
    else:
        raise TypeError(f"scenario must be a name or a Scenario, got {type(scenario).__name__}")
    unknown = sorted(set(overrides) - set(override_names()))
    if unknown:
        raise UnknownOverrideError(unknown, override_names())
    for fixed, drawn in (("shape", "shape_choices"), ("radius", "radius_range")):
        if fixed in overrides and overrides.get(drawn) is not None:
            raise ValueError(
                f"{fixed}={overrides[fixed]!r} and {drawn}={overrides[drawn]!r} both given: {drawn} draws the "
                f"{fixed} per episode, so pass one of them"
            )
    max_cycles = overrides.pop("max_cycles", None)
    if max_cycles is not None and "horizon" in overrides:
        raise ValueError(
            f"give horizon (seconds) or max_cycles (steps), not both: horizon={overrides['horizon']!r}, "
            f"max_cycles={max_cycles!r}"
        )
    if "origin" in overrides:
        origin = check_point("origin", overrides.pop("origin"))
        motion = overrides.get("motion", base.motion)
        overrides["motion"] = dataclasses.replace(motion, origin=origin)
    _route(base, overrides)
    if "shape" in overrides and not isinstance(overrides["shape"], str):
        if "radius" in overrides:
            raise ValueError(
                f"radius={overrides['radius']!r} does not apply to shape= vertices (they are metres in the "
                "target frame, used as given): scale the vertices, or drop radius"
            )
        vertices = make_shape(geometry.as_vertices(overrides["shape"], "shape"))
        overrides["shape"] = tuple(map(tuple, vertices))
        overrides["radius"] = circumradius(vertices)
        overrides.setdefault("schedule", ())
    elif "shape" in overrides:
        overrides.setdefault("schedule", ())
    if max_cycles is not None:
        max_cycles = check_int("max_cycles", max_cycles)
        dt = overrides.get("dt", base.dt)
        overrides["horizon"] = max_cycles * check_number("dt", dt, positive=True)
    return dataclasses.replace(base, **overrides)


def _rect(x0: float, x1: float, y0: float, y1: float) -> tuple:
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


_OBSTACLE_PARAMS = ForceParams(k_o=100.0, beta_o=0.01, R_s=10.0)

register(
    Scenario(
        name="convergence",
        description="Fig. 6: 30 robots from a box 100 m below a static shape of circumradius 100 m.",
        num_robots=30,
        shape="square",
        radius=100.0,
        layout=Layout("below", size=100.0, gap=100.0),
        horizon=300.0,
    )
)
_TRANSITION = ((0.0, "triangle"), (20.0, "pentagon"), (40.0, "square"))
register(
    Scenario(
        name="transition",
        description="Fig. 7: 10 robots; triangle -> pentagon -> square every 20 s, R = 80 m, static.",
        num_robots=10,
        radius=80.0,
        schedule=_TRANSITION,
        # a 160 m box round the centre: about two thirds start outside the first triangle
        layout=Layout("box", size=160.0),
        horizon=60.0,
    )
)
register(
    derive(
        "transition",
        "transition_moving",
        "Fig. 7: the transition schedule on a target moving at 0.5 m/s along +y.",
        motion=TargetMotion(speed=0.5),
    )
)
register(
    Scenario(
        name="obstacles",
        description="Figs. 3, 8: 15 robots on a line, a wall [-45, 45] x [30, 40], triangle at (0, 130).",
        num_robots=15,
        shape="triangle",
        radius=25.0,
        layout=Layout("line", center=(0.0, 0.0)),
        motion=TargetMotion(origin=(0.0, 130.0)),
        obstacles=(_rect(-45, 45, 30, 40),),
        params=_OBSTACLE_PARAMS,
        horizon=150.0,
    )
)
register(
    derive(
        "obstacles",
        "obstacles_field",
        "Fig. 8: 15 robots on a line, five blocks with gaps >= 20 m, triangle at (0, 130).",
        obstacles=(
            _rect(-60, -30, 40, 55),
            _rect(-10, 10, 40, 55),
            _rect(30, 60, 40, 55),
            _rect(-36, -12, 75, 90),
            _rect(12, 36, 75, 90),
        ),
    )
)
register(
    Scenario(
        name="moving",
        description="Fig. 9a: 10 robots track a square (R = 80 m) moving at 0.5 m/s, turning 0.02 rad/s.",
        num_robots=10,
        shape="square",
        radius=80.0,
        layout=Layout("box", size=60.0),
        motion=TargetMotion(speed=0.5, turn_rate=0.02),
        horizon=200.0,
    )
)
_CHANNEL = Channel(center=(0.0, 75.0), width=30.0, length=40.0, wall_thickness=5.0, trigger_margin=10.0)
register(
    Scenario(
        name="channel",
        description="Fig. 9b-d: 15 robots in a square (R = 30 m, d = 60 m) moving at 0.5 m/s through a "
        "30 m channel.",
        num_robots=15,
        shape="square",
        radius=30.0,
        layout=Layout("shape"),
        motion=TargetMotion(speed=0.5),
        channel=_CHANNEL,
        params=_OBSTACLE_PARAMS,
        horizon=320.0,
    )
)
register(
    derive(
        "channel",
        "channel_triangle",
        "Fig. 9b-d: the channel case with a triangle (R = 30 m).",
        shape="triangle",
    )
)

# FormationBench's task scenarios (bench_chatter, ...) and the large-N "swarm" build on this
# module and register themselves when imported: ``swarm_env.catalogue`` imports all of them.
