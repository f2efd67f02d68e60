"""One work and memory model of a configuration, checked before anything is built.

``SwarmCore`` calls ``check(estimate(...))`` before it allocates a world: a configuration whose
arrays would need more than ``validation.MAX_BYTES`` (2 GiB), or whose step of one world is
estimated at more than ``MAX_STEP_SECONDS`` of CPU on the reference machine, is refused in one
line naming the option that drives the largest part and the estimate. A reset costs at most
``RESET_FACTOR`` steps without their sub-steps (the same pair queries, the start layout), so
the step's bound bounds it too (``Estimate.reset_seconds``).

What is counted (E worlds, N robots, K contour samples, S shapes, M target vertices, P obstacle
samples, G obstacle and wall edges, k / m neighbour / obstacle slots, h sub-steps):

| part (the option named)   | memory                                  | CPU per step of one world             |
|---------------------------|-----------------------------------------|---------------------------------------|
| num_robots                | dense (E, N, N) pair arrays (N <= 256), | N^2 dense pair entries (N <= 256);    |
|                           | else the cell list's bounded blocks     | N per-robot bookkeeping               |
| num_contour_points        | (E, K) samples and the (S, K) tables     | N K robot-sample pairs (eqs. 33-34)   |
| vertices                  | (E, N, M) projections                   | N M                                   |
| obstacles                 | (E, N, P) distances, (E, N, G) edges     | N P samples (eqs. 40-41) + N G edges  |
| beta_m (member repulsion) | cell list blocks                        | N n(r_c) / 2 pairs within r_c (eq. 10)|
| sensing_radius            | the k nearest's blocks                  | N n(max(R_obs, d_coll)) ordered pairs |
| body_radius (contacts)    | N n(2 r) / 2 overlapping pairs, and     | the same pairs at every step and      |
|                           | N n(2.2 r) / 2 solid contact pairs       | reset (``World._observe_contacts``)   |
| substeps                  | --                                      | ``contact_seconds``: h x (the Euler   |
|                           |                                         | update, and with solid contacts the   |
|                           |                                         | pair search and the sweeps)           |
| num_neighbours, ...       | (E, N, k) / (E, N, m) observation slots  | (in the per-robot part)               |
| grid_resolution           | the grid tables' build and tables       | (``contour_field.check_build``)       |
| safety_filter             | --                                      | N + N n(R_obs) sensed pairs + N G     |
|                           |                                         | edges (``swarm_env.safety``)          |
| state                     | per robot: state, view, metrics, and    | --                                    |
|                           | the (E, N, D) observations' features    |                                       |
| dt                        | the metrics' tail ring buffer           | --                                    |

n(c), the robots within c of one robot, is the model's one assumption about where robots are
(``Crowding``): never denser than their start layout (a box of side ``size``, a line of
length L, the target) or their smallest target (the whole swarm inside it). Solid bodies do not
overlap once resolved, so inside the target at most ``PACKED_CONTACTS`` partners are within
2.2 r of a robot. Positions handed to ``set_state`` are not foreseen by the model.

The CPU costs per unit (``COSTS``, nanoseconds) were measured on the reference machine (2 cores,
one thread, process time) by ``python benchmarks/work_model.py``, which prints the estimate
against the measured CPU time and peak RSS of each configuration it runs;
``tests/swarm_env/test_reliability_budget.py`` checks the issue's worst cases are refused in
well under a second, and (marked expensive) that estimates bound the measured peak RSS.
The contact solver's cost is counted in one function, ``contact_seconds``: change it with the
solver (``swarm_env.contacts``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarm_env import contacts, geometry, neighbours
from swarm_env.validation import MAX_BYTES
from swarm_env.world import obstacle_sample_count

__all__ = [
    "Crowding",
    "crowding",
    "Estimate",
    "estimate",
    "check",
    "contact_seconds",
    "COSTS",
    "BYTES",
    "MAX_STEP_SECONDS",
    "RESET_FACTOR",
    "PACKED_CONTACTS",
]

MAX_STEP_SECONDS = 1.0
"""The most CPU one world's step (or reset) may be estimated to take on the reference machine
(2 cores, numpy on one thread): about a second a step. Above it ``check`` refuses."""

RESET_FACTOR = 2.0
"""A reset costs at most this many times a step without its sub-steps (measured up to about
that in the pair-heavy cases of docs/work_model.txt); so an accepted configuration's reset is
estimated at most ``RESET_FACTOR * MAX_STEP_SECONDS``."""

PACKED_CONTACTS = 9.0
"""Solid discs of radius r whose centres lie within 2.2 r of one robot, at most (the area of a
disc of radius 3.2 r over a body's, less the robot itself)."""

#: CPU nanoseconds per unit of work (measured by benchmarks/work_model.py, see the module docstring)
COSTS: dict[str, float] = {
    "step": 2.0e6,  # a step's fixed cost (Python, small arrays), per world-step
    "robot": 2.0e3,  # per robot: observations, rewards, metrics, the view
    "sample": 15.0,  # per robot and contour sample (eqs. 33-34, exact)
    "grid_robot": 2.0e3,  # per robot with grid contour forces (interpolation)
    "obstacle_sample": 45.0,  # per robot and obstacle sample (eqs. 40-41)
    "vertex": 30.0,  # per robot and polygon vertex (nearest point, inside test, edges)
    "dense_pair": 150.0,  # per (i, j) entry of the dense (N, N) arrays, N <= 256
    "member_pair": 75.0,  # per pair within r_c of the cell list's member repulsion
    "summary_pair": 100.0,  # per ordered pair within max(R_obs, d_coll) (the k nearest)
    "collision_pair": 200.0,  # per ordered pair closer than the collision distance (counts, keys)
    "overlap_pair": 250.0,  # per pair within 2 r found for the contact state, every step and reset
    "safety_robot": 60.0e3,  # safety_filter=True: per robot (its constraints, the closed-form solve)
    "safety_pair": 200.0,  # per ordered pair within the sensing radius (a barrier constraint)
    "safety_edge": 40.0e3,  # per robot and obstacle or wall edge (the edge constraints)
    "substep": 16.0e3,  # per sub-step: the Euler update (eq. 20)
    "substep_robot": 20.0,  # per robot and sub-step
    "solid_round": 1.2e6,  # per robot pass of the solid contact solver (find pairs, colour, sweep)
    "solid_robot": 300.0,  # per robot and pass (the cell list of the pair search)
    "solid_pair": 4.0e3,  # per contact pair and pass, times its robots' partners (the sweeps)
}

#: bytes per unit of memory
BYTES: dict[str, float] = {
    "dense_pair": 88.0,  # ~ten float64 / bool (E, N, N) arrays
    "cell_blocks": 200.0 * neighbours.MAX_PAIRS,  # the cell list's block temporaries (bounded)
    "overlap_pair": 220.0,  # a pair within 2 r: keys, distances, sort, outputs
    "solid_pair": 400.0,  # a contact pair in the solver (indices, normals, colours, groups)
    "collision_pair": 24.0,  # a colliding pair's key in the step's pairs
    "sample": 64.0,  # per world and contour sample
    "shape_sample": 40.0,  # per shape and sample of the shape table
    "vertex": 64.0,
    "obstacle_sample": 24.0,
    "obstacle_edge": 64.0,
    "neighbour": 120.0,
    "obstacle_slot": 64.0,
    "robot": 2048.0,  # per world and robot: state, view, metrics
    "feature": 16.0,  # per world, robot and observation feature (float32 and its copies)
}


@dataclass(frozen=True)
class Crowding:
    """Where the model assumes robots are: ``num_robots`` N, spread at most as densely as their
    start (``start_area`` m^2, or ``start_length`` m for a line) or their smallest target
    (``target_area`` m^2)."""

    num_robots: int
    start_area: float | None
    start_length: float | None
    target_area: float

    def within(self, distance: float, packed: float | None = None) -> float:
        """n(c): the robots within ``distance`` of one robot (at most N - 1). ``packed``: the
        most a robot has inside the target (solid bodies), None for no such bound."""
        others = self.num_robots - 1
        if others <= 0:
            return 0.0
        disc = math.pi * float(distance) ** 2
        if self.start_length is not None:
            start = others * min(1.0, 2.0 * float(distance) / max(self.start_length, 1e-12))
        else:
            start = others * min(1.0, disc / max(self.start_area or 0.0, 1e-12))
        target = others * min(1.0, disc / max(self.target_area, 1e-12))
        if packed is not None:
            target = min(target, packed)
        return max(start, target)


def crowding(scenario, shapes: list[np.ndarray]) -> Crowding:
    """The ``Crowding`` of a scenario whose world holds ``shapes`` (shape frame, (M, 2) each,
    at their largest size) -- with ``radius_range`` the smallest is lo / hi of it."""
    areas = [float(abs(geometry.polygon_area(v))) for v in shapes]
    smallest = min(areas)
    if scenario.radius_range is not None:
        lo, hi = scenario.radius_range
        smallest *= (lo / hi) ** 2
    layout = scenario.layout
    length = area = None
    if layout.kind == "line":
        length = abs(layout.x_range[1] - layout.x_range[0])
    elif layout.kind == "shape":
        area = areas[0]
    else:
        area = layout.size**2
    return Crowding(int(scenario.num_robots), area, length, smallest)


def contact_seconds(
    num_robots: int, substeps: int, solid: bool, contact_pairs: float, partners: float, rounds: int
) -> float:
    """CPU seconds of one world's sub-steps in a step: ``substeps`` x (the Euler update, and
    with ``solid`` contacts ``rounds`` robot passes of the solver: the pair search over N
    robots, and the sweeps over ``contact_pairs`` pairs, whose number grows with the contact
    ``partners`` of a robot: a crowd takes up to ``contacts.ROBOT_ITERATIONS`` sweeps, a sparse
    swarm one or two). The one place the contact solver's cost is counted
    (``swarm_env.contacts``: ``ROUNDS`` passes with obstacles, else one)."""
    c = COSTS
    per = c["substep"] + c["substep_robot"] * num_robots
    if solid:
        sweeps = max(1.0, partners)
        per += rounds * (
            c["solid_round"] + c["solid_robot"] * num_robots + c["solid_pair"] * contact_pairs * sweeps
        )
    return substeps * per * 1e-9


@dataclass(frozen=True)
class Estimate:
    """Bytes (by the option that drives them) and CPU seconds of one world's step (likewise),
    and a description of the configuration for messages."""

    bytes: dict[str, float]
    seconds: dict[str, float]
    context: str
    notes: dict[str, str]

    @property
    def total_bytes(self) -> float:
        return float(sum(self.bytes.values()))

    @property
    def total_seconds(self) -> float:
        return float(sum(self.seconds.values()))

    @property
    def reset_seconds(self) -> float:
        """A reset's CPU: ``RESET_FACTOR`` x the step without its sub-steps (the same pair
        queries and contact state, the start layout, first touches of the arrays); at most
        ``RESET_FACTOR * MAX_STEP_SECONDS`` for an accepted configuration."""
        return RESET_FACTOR * (self.total_seconds - self.seconds.get("substeps", 0.0))


def estimate(config, wc, num_worlds: int, *, metric_window: int, observation_size: int) -> Estimate:
    """The memory and the CPU per world-step of ``config`` (an ``EnvConfig``) on the world
    ``wc`` (its ``WorldConfig``) with ``num_worlds`` worlds and ``observation_size`` features
    per robot (``core.observation_size``; passed in, since core imports this module)."""
    sc, obs = config.scenario, config.observation
    E, N = int(num_worlds), int(sc.num_robots)
    assert wc.num_contour_points is not None
    K = int(wc.num_contour_points)
    shapes = [v for _, v in wc.shapes] or list(wc.shape_choices)
    outlines = list(wc.obstacles) + (wc.channel.walls() if wc.channel is not None else [])
    M = max(len(v) for v in shapes)
    G = sum(len(v) for v in outlines)
    P = sum(obstacle_sample_count(v, wc.obstacle_spacing) for v in outlines)
    grid = sc.variants.contour_forces == "grid"
    dense = not neighbours.uses_cells(N)
    robot = sc.robot
    r, d_coll = float(robot.body_radius), float(robot.collision_distance)
    sensing = float(config.sensing_radius)
    r_c = neighbours.member_cutoff(sc.params.beta_m, robot.diameter)
    where = crowding(sc, sc._contour_shapes())
    solid = wc.contacts == "solid"
    n_overlap = where.within(2.0 * r * (1.0 + contacts.TOUCH_SLOP))
    n_solid = where.within(2.0 * r * (1.0 + contacts.PAIR_MARGIN), PACKED_CONTACTS) if solid else 0.0
    overlap_pairs, solid_pairs = N * n_overlap / 2.0, N * n_solid / 2.0
    collision_pairs = N * where.within(d_coll) / 2.0
    D = int(observation_size)
    b, c = BYTES, COSTS

    size = {
        "num_robots": E * N * N * b["dense_pair"] if dense else b["cell_blocks"],
        "num_contour_points": E * K * b["sample"] + len(shapes) * K * b["shape_sample"],
        "vertices": E * N * M * b["vertex"],
        "obstacles": E * N * (P * b["obstacle_sample"] + G * b["obstacle_edge"]),
        # the slots, and their features in the observations (5 per neighbour, 3 per obstacle point)
        "num_neighbours": E * N * obs.num_neighbours * (b["neighbour"] + 5 * b["feature"]),
        "num_obstacle_points": E * N * obs.num_obstacle_points * (b["obstacle_slot"] + 3 * b["feature"]),
        "body_radius": E * max(overlap_pairs * b["overlap_pair"], solid_pairs * b["solid_pair"])
        + E * collision_pairs * b["collision_pair"],
        "state": E
        * N
        * (b["robot"] + b["feature"] * (D - 5 * obs.num_neighbours - 3 * obs.num_obstacle_points)),
        "dt": E * metric_window * 16.0,
    }
    if grid:
        from swarm_env.validation import GRID_BUILD_BYTES_PER_NODE, GRID_TABLE_BYTES_PER_NODE

        n2 = int(sc.variants.grid_resolution) ** 2
        size["grid_resolution"] = n2 * (GRID_BUILD_BYTES_PER_NODE + GRID_TABLE_BYTES_PER_NODE * len(shapes))

    if dense:
        member = summary = 0.0
        pairs_dense = N * N * c["dense_pair"]
    else:
        member = N * where.within(r_c) / 2.0 * c["member_pair"]
        summary = N * where.within(max(sensing, d_coll)) * c["summary_pair"]
        summary += 2.0 * collision_pairs * c["collision_pair"]
        pairs_dense = 0.0
    rounds = contacts.ROUNDS if outlines else 1
    ns = {
        "num_robots": c["step"] + N * c["robot"] + pairs_dense,
        "num_contour_points": N * (c["grid_robot"] if grid else K * c["sample"]),
        "vertices": N * M * c["vertex"],
        "obstacles": N * (P * c["obstacle_sample"] + G * c["vertex"]),
        "beta_m": member,
        "sensing_radius": summary,
        "body_radius": overlap_pairs * c["overlap_pair"],
    }
    safety = getattr(config, "safety", None)
    if safety is not None and safety.safety_filter:  # swarm_env.safety, on every applied force
        ns["safety_filter"] = N * (
            c["safety_robot"] + where.within(sensing) * c["safety_pair"] + G * c["safety_edge"]
        )
    seconds = {k: v * 1e-9 for k, v in ns.items()}
    seconds["substeps"] = contact_seconds(N, int(wc.substeps), solid, solid_pairs, n_solid, rounds)
    notes = _notes(
        sc, wc, obs, N, K, M, P, G, D, r_c, where, solid, solid_pairs, overlap_pairs, sensing, r, d_coll
    )
    context = f"num_worlds={E}, num_robots={N}, num_contour_points={K}"
    return Estimate(size, seconds, context, notes)


def _notes(sc, wc, obs, N, K, M, P, G, D, r_c, where, solid, solid_pairs, overlap_pairs, sensing, r, d_coll):
    """The one-line description of each part of an estimate (named in a refusal)."""
    return {
        "num_robots": f"num_robots={N}",
        "num_contour_points": f"num_contour_points={K} x num_robots={N}",
        "vertices": f"{M} target vertices x num_robots={N}",
        "obstacles": f"{P} obstacle samples and {G} edges x num_robots={N}",
        "num_neighbours": f"num_neighbours={obs.num_neighbours} x num_robots={N}",
        "num_obstacle_points": f"num_obstacle_points={obs.num_obstacle_points} x num_robots={N}",
        "beta_m": f"beta_m={sc.params.beta_m:g}: member repulsion over {N * where.within(r_c) / 2:.3g} pairs "
        f"within r_c = {r_c:.3g} m (num_robots={N})",
        "sensing_radius": f"sensing_radius={sensing:g}: {N * where.within(max(sensing, d_coll)):.3g} "
        f"neighbour pairs (num_robots={N})",
        "body_radius": f"body_radius={r:g}: {max(overlap_pairs, solid_pairs):.3g} robot contact pairs "
        f"(num_robots={N})",
        "substeps": f"substeps={int(wc.substeps)}"
        + (f" with contacts='solid' ({solid_pairs:.3g} contact pairs, num_robots={N})" if solid else ""),
        "state": f"num_robots={N} (state, observations of size {D})",
        "dt": f"dt={sc.dt:g} (the metrics' window)",
        "safety_filter": f"safety_filter=True over {N * where.within(sensing):.3g} sensed pairs and {G} edges "
        f"(num_robots={N}, sensing_radius={sensing:g})",
        "grid_resolution": f"grid_resolution={sc.variants.grid_resolution}",
    }


def check(est: Estimate, *, max_bytes: float = MAX_BYTES, max_seconds: float = MAX_STEP_SECONDS) -> None:
    """Raise ValueError (one line) if ``est`` exceeds the memory cap or the seconds-per-step
    bound, naming the option of the largest part and the estimate."""
    if est.total_bytes > max_bytes:
        worst = max(est.bytes, key=est.bytes.__getitem__)
        raise ValueError(
            f"this configuration needs about {est.total_bytes / 2**30:.3g} GiB ({est.context}), more than the "
            f"{max_bytes / 2**30:.3g} GiB limit (MAX_BYTES); most of it ({est.bytes[worst] / 2**30:.3g} GiB) "
            f"from {est.notes.get(worst, worst)}: reduce it (or the number of worlds)"
        )
    if est.total_seconds > max_seconds:
        worst = max(est.seconds, key=est.seconds.__getitem__)
        raise ValueError(
            f"this configuration's step would take about {est.total_seconds:.3g} s of CPU per world "
            f"({est.context}), more than the {max_seconds:g} s bound (budget.MAX_STEP_SECONDS); most of it "
            f"({est.seconds[worst]:.3g} s) from {est.notes.get(worst, worst)}: reduce it"
        )
