"""FormationBench's task scenarios: layouts where the paper's controller fails in known ways.

Registered under ``bench_<task>`` (``formation_v1.parallel_env(scenario="bench_trap")``), so a
saved run names its physics in full. The tasks built on them, with their scores and the reason
each layout was chosen, are in ``agents.bench.tasks``; the controller's measured scores are in
docs/bench/results.md.

| name             | from          | robots | what is changed, and the failure it targets                       |
|------------------|---------------|--------|-------------------------------------------------------------------|
| bench_chatter    | convergence   | 30     | square R = 50 m, 100 s: eq. 9's vanishing boundary push, robots   |
|                  |               |        | ride the contour                                                 |
| bench_crowd      | convergence   | 60     | square R = 60 m, our "field" repulsion, 100 s: more robots than   |
|                  |               |        | the controller packs and collide                                   |
| bench_trap       | obstacles     | 15     | a U-shaped obstacle opening towards the swarm, square R = 40 m at  |
|                  |               |        | (0, 140), "field" repulsion, robots from a 40 m box, 120 s: eq. 41 |
|                  |               |        | strands most of them in the cup                                     |
| bench_corridor   | channel       | 15     | the channel case with the target at 1 m/s, 170 s: all pass, most   |
|                  |               |        | collide on the way                                                  |
| bench_pursuit    | moving        | 10     | square R = 40 m at 2 m/s turning 0.05 rad/s, 100 s: the swarm lags |
| bench_reform     | transition    | 20     | triangle R = 80 -> square R = 30 -> pentagon R = 60 every 20 s:    |
|                  |               |        | the small square cannot be filled in 20 s                           |
| bench_generalize | convergence   | 30     | a triangle, square or pentagon of circumradius 40-70 m drawn per   |
|                  |               |        | episode (``shape_choices``, ``radius_range``), 100 s                |

FormationBench v2 (``agents.bench.v2.tasks``) adds ``bench_v2_cover`` (30 robots, square R = 50 m,
100 s, scored by coverage; also at 100 and 300 robots) and ``bench_v2_maze`` (15 robots, square
R = 40 m at (0, 140) beyond an obstacle field of ``maze_layout``: a cup and two blocks, drawn
per seed; trained on layout 0, evaluated on others).

All use K = 256 contour samples (about 1.1-1.9 m apart; the paper's integral changes by under
1% from K = 128 to 1024, tests/swarm_env/test_forces.py), which halves the cost of a step on
these contours against the default spacing of 0.5 m.
"""

from __future__ import annotations

from swarm_env.scenarios import Layout, Scenario, derive, register
from swarm_env.shapes import make_shape
from swarm_env.world import TargetMotion

__all__ = [
    "BENCH_SCENARIOS",
    "BENCH_V2_SCENARIOS",
    "cup",
    "random_polygon",
    "maze_layout",
    "GENERALIZE_TRAIN_SHAPES",
    "MAZE_TRAIN_LAYOUT",
]

BENCH_K = 256


def cup(x0: float, x1: float, y0: float, y1: float, thickness: float) -> tuple[tuple[float, float], ...]:
    """A U-shaped obstacle opening towards -y: outer box [x0, x1] x [y0, y1], walls ``thickness``
    thick (one simple, concave polygon, counter-clockwise)."""
    t = float(thickness)
    if not (x1 - x0 > 2 * t and y1 - y0 > t and t > 0):
        raise ValueError(f"cup walls of {t} m do not fit in [{x0}, {x1}] x [{y0}, {y1}]")
    return (
        (x0, y0),
        (x0 + t, y0),
        (x0 + t, y1 - t),
        (x1 - t, y1 - t),
        (x1 - t, y0),
        (x1, y0),
        (x1, y1),
        (x0, y1),
    )


def random_polygon(seed: int, num_vertices: int = 7, radius: float = 1.0) -> tuple[tuple[float, float], ...]:
    """A random star-shaped (hence simple) polygon, vertices in metres round the target frame's
    origin: at sorted random angles (at least 20 degrees apart), at distances uniform in
    [radius / 2, radius] with the largest set to ``radius``."""
    import numpy as np

    rng = np.random.default_rng(seed)
    while True:
        angles = np.sort(rng.uniform(0.0, 2 * np.pi, num_vertices))
        gaps = np.diff(np.concatenate([angles, angles[:1] + 2 * np.pi]))
        if gaps.min() >= np.radians(20.0):
            break
    radii = rng.uniform(0.5, 1.0, num_vertices)
    radii *= radius / radii.max()
    return tuple((float(r * np.cos(a)), float(r * np.sin(a))) for r, a in zip(radii, angles, strict=True))


#: generalize's training distribution: these shapes, circumradius uniform in 40-70 m
GENERALIZE_TRAIN_SHAPES = ("triangle", "square", "pentagon")


def _named(base: str, name: str, description: str, **overrides) -> Scenario:
    # FormationBench's bodies are solid (robots and obstacles: swarm_env.contacts)
    return register(
        derive(base, name, description, num_contour_points=BENCH_K, contacts="solid", **overrides)
    )


def _schedule(*phases: tuple[float, str, float]) -> tuple:
    """(start time, shape name, circumradius) -> the schedule's (time, vertices) entries."""
    return tuple((t, tuple(map(tuple, make_shape(s, r)))) for t, s, r in phases)


BENCH_SCENARIOS: tuple[Scenario, ...] = (
    _named(
        "convergence",
        "bench_chatter",
        "FormationBench chatter: 30 robots into a square R = 50 m (paper repulsion), 100 s.",
        radius=50.0,
        num_robots=30,
        horizon=100.0,
    ),
    _named(
        "convergence",
        "bench_crowd",
        "FormationBench crowd: 60 robots into a square R = 60 m with the field repulsion, 100 s.",
        radius=60.0,
        num_robots=60,
        repulsion="field",
        horizon=100.0,
    ),
    _named(
        "obstacles",
        "bench_trap",
        "FormationBench trap: a U-shaped obstacle opening towards 15 robots, square R = 40 m beyond it.",
        shape="square",
        radius=40.0,
        repulsion="field",
        motion=TargetMotion(origin=(0.0, 140.0)),
        layout=Layout("box", size=40.0, center=(0.0, 0.0)),
        obstacles=(cup(-25.0, 25.0, 30.0, 65.0, 4.0),),
        horizon=120.0,
    ),
    _named(
        "channel",
        "bench_corridor",
        "FormationBench corridor: the channel case with the square moving at 1 m/s, 170 s.",
        motion=TargetMotion(speed=1.0),
        horizon=170.0,
    ),
    _named(
        "moving",
        "bench_pursuit",
        "FormationBench pursuit: 10 robots track a square R = 40 m at 2 m/s turning 0.05 rad/s.",
        radius=40.0,
        motion=TargetMotion(speed=2.0, turn_rate=0.05),
        horizon=100.0,
    ),
    _named(
        "transition",
        "bench_reform",
        "FormationBench reform: 20 robots, triangle R = 80 -> square R = 30 -> pentagon R = 60 every 20 s.",
        num_robots=20,
        schedule=_schedule((0.0, "triangle", 80.0), (20.0, "square", 30.0), (40.0, "pentagon", 60.0)),
        horizon=60.0,
    ),
    _named(
        "convergence",
        "bench_generalize",
        "FormationBench generalize: 30 robots; triangle, square or pentagon of circumradius 40-70 m, "
        "drawn per episode (paper repulsion), 100 s.",
        num_robots=30,
        shape_choices=GENERALIZE_TRAIN_SHAPES,
        radius_range=(40.0, 70.0),
        horizon=100.0,
    ),
)


# --------------------------------------------------------------------------- FormationBench v2
def maze_layout(seed: int) -> tuple[tuple[tuple[float, float], ...], ...]:
    """An obstacle field for FormationBench v2's maze, drawn from ``seed``: a U-shaped cup
    (``cup``) 40-60 m wide and 25-40 m deep whose mouth faces the robots' start box, its centre
    up to 12 m off the start-target line, and two square blocks (6-10 m) placed at random
    beside and beyond it (kept off the cup, the start box and the target). Every layout traps the
    paper's controller in the cup; where the way round is differs from layout to layout."""
    import numpy as np

    rng = np.random.default_rng([7_919, int(seed)])
    width, depth = rng.uniform(40.0, 60.0), rng.uniform(25.0, 40.0)
    x = rng.uniform(-12.0, 12.0)
    y0 = rng.uniform(28.0, 36.0)
    polys = [cup(x - width / 2, x + width / 2, y0, y0 + depth, 4.0)]
    boxes = [(x - width / 2 - 2, x + width / 2 + 2, y0 - 2, y0 + depth + 2)]
    while len(polys) < 3:
        s = rng.uniform(6.0, 10.0)
        bx, by = rng.uniform(-60.0, 60.0), rng.uniform(25.0, 90.0)
        box = (bx - s / 2, bx + s / 2, by - s / 2, by + s / 2)
        clear = all(
            box[1] + 6 < b[0] or box[0] - 6 > b[1] or box[3] + 6 < b[2] or box[2] - 6 > b[3] for b in boxes
        )
        if clear and box[2] > 26.0:  # above the start box (y <= 20) with a gap
            boxes.append(box)
            polys.append(((box[0], box[2]), (box[1], box[2]), (box[1], box[3]), (box[0], box[3])))
    return tuple(polys)


#: the obstacle field maze trains on (the evaluation's layouts are other seeds: ``agents.bench.v2.tasks``)
MAZE_TRAIN_LAYOUT = maze_layout(0)


BENCH_V2_SCENARIOS: tuple[Scenario, ...] = (
    _named(
        "convergence",
        "bench_v2_cover",
        "FormationBench v2 cover: 30 robots spread evenly over a square R = 50 m (paper repulsion), 100 s.",
        radius=50.0,
        num_robots=30,
        horizon=100.0,
    ),
    _named(
        "obstacles",
        "bench_v2_maze",
        "FormationBench v2 maze: 15 robots, a square R = 40 m beyond a cup and two blocks (maze_layout(0)).",
        shape="square",
        radius=40.0,
        repulsion="field",
        motion=TargetMotion(origin=(0.0, 140.0)),
        layout=Layout("box", size=40.0, center=(0.0, 0.0)),
        obstacles=MAZE_TRAIN_LAYOUT,
        horizon=120.0,
    ),
)
