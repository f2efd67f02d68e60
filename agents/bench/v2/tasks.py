"""FormationBench v2's tasks: each names the competence it tests and why a script cannot have it.

v2 is a new frozen protocol beside v1 (``agents.bench.tasks``; docs/bench-v1 stays as it was
run). A review of v1 found that five of its seven tasks are solved by a five-line script
("the controller outside, hold the target's velocity inside": 0.89-1.00) and that its scores let
impacts and resting contact go unpaid. v2 keeps only tasks where the best competent scripted bar
(``agents.bench.v2.bars``) scores at most 0.8 on the held-out seeds while a privileged reference
scores clearly higher (docs/bench-v2/headroom.md, made by ``python -m agents.bench.v2.tables
headroom``), and scores every task with a base score minus an unclipped harm
(``agents.bench.v2.scores``).

| task        | competence tested                  | why a script cannot have it                        |
|-------------|------------------------------------|----------------------------------------------------|
| cover       | spread evenly over the whole shape | a robot senses 6 neighbours within 10 m and the    |
|             | at the end (coverage, not inside)  | contour: braking at the edge makes a clump, and a  |
|             |                                    | local dispersion rule does not know the density    |
|             |                                    | the whole swarm needs                              |
| cover_scale | the same, trained at 30 robots and | a rule tuned at one size over- or under-spreads at |
|             | scored at 100 and 300              | another; a policy must read density from its       |
|             |                                    | neighbours                                         |
| maze        | escape concave traps on obstacle   | the route round a cup depends on the layout; the   |
|             | fields never seen in training      | controller (eq. 41) holds robots at its bottom, a  |
|             | (held-out layouts)                 | fixed escape rule wastes time or jams; a memorised |
|             |                                    | route fails on another layout                      |

Retired from v1 (solved by a five-line script, issue 30): chatter, crowd, generalize, pursuit,
reform and corridor (hold_inside 0.89-1.00); trap is replaced by maze (three waypoints solve
v1's one fixed cup). Designed but not shipped, since they need env options that do not exist
yet: *leader* (only some robots sense the target; the rest follow their neighbours: needs a
per-robot target mask in the observation), *evade* (a manoeuvring target whose velocity is not
observed: needs an observation option dropping ``target_velocity`` and a random manoeuvre
schedule), *refill* (robots fail mid-episode and the shape is refilled: the variable-swarm
work).

Each task's evaluation worlds are its own held-out seeds (``held_out_seeds``): the first 20 seeds
from ``V2_SEED_START`` whose start has no two robot bodies overlapping and no robot inside an
obstacle in every evaluation case (tests/agents/test_bench_v2.py checks each one). Training
worlds are seeded from ``agents.bench.protocol.TRAIN_WORLD_SEED_BASE`` up, as in v1.
"""

from __future__ import annotations

import math

from agents.bench.task import EvalCase, Task
from agents.bench.v2.scores import EndCoverage, EndInside
from swarm_env.bench_scenarios import maze_layout
from swarm_env.scenarios import Layout

__all__ = [
    "V2_TASKS",
    "v2_task_names",
    "V2_SEED_START",
    "MAZE_EVAL_LAYOUTS",
    "SCALE_SIZES",
    "PROTOCOL_VERSION",
]

PROTOCOL_VERSION = 2

#: the first seed tried for v2's evaluation worlds (v1's are 100,000-100,019)
V2_SEED_START = 200_000

#: maze's held-out obstacle fields (maze_layout seeds; training is on maze_layout(0)); two, since
#: each is its own core and maze's 2,400-step episodes are the suite's most expensive
MAZE_EVAL_LAYOUTS = (101, 102)

#: cover_scale's evaluation swarm sizes (trained at 30 robots)
SCALE_SIZES = (100, 300)

#: end windows of the scores (s)
COVER_WINDOW = 10.0
MAZE_WINDOW = 10.0


def _scaled_case(n: int) -> EvalCase:
    """cover at ``n`` robots: the shape and the start box grow with sqrt(n / 30) (same density)."""
    f = math.sqrt(n / 30.0)
    return EvalCase(
        f"N={n}",
        "bench_v2_cover",
        {"num_robots": n, "radius": 50.0 * f, "layout": Layout("below", size=100.0 * f, gap=100.0 * f)},
    )


def _cover(sc) -> EndCoverage:
    return EndCoverage(COVER_WINDOW, sc.horizon)


def _maze(sc) -> EndInside:
    return EndInside(MAZE_WINDOW, sc.horizon)


#: frozen evaluation seeds (the rule in the module docstring; tests/agents/test_bench_v2.py
#: recomputes the check for each)
_SEEDS = {
    "cover": (200000, 200001, 200002, 200003, 200005, 200006, 200008, 200009, 200010, 200011,
              200012, 200013, 200014, 200015, 200017, 200018, 200019, 200020, 200021, 200022),
    "cover_scale": (200011, 200019, 200020, 200021, 200026, 200030, 200035, 200037, 200045, 200047,
                    200050, 200054, 200058, 200059, 200068, 200077, 200080, 200086, 200091, 200101),
    "maze": (200000, 200001, 200002, 200003, 200004, 200005, 200006, 200007, 200009, 200010,
             200011, 200012, 200013, 200014, 200016, 200018, 200019, 200020, 200022, 200024),
}  # fmt: skip

_TASKS = (
    Task(
        name="cover",
        scenario="bench_v2_cover",
        failure="spread evenly over the whole shape at the end: the controller rides the contour "
        "(eq. 9), hold_inside stops where it enters, a clump on the edge",
        layout="v1 chatter's case (square R = 50 m, 30 robots from a box below, 100 s), scored by coverage",
        score_doc="mean over the last 10 s of the fraction of the shape's area within the ideal "
        "hexagonal covering radius of some robot, minus the harm",
        make_score=_cover,
        held_out_seeds=_SEEDS["cover"],
        score_range=(None, 1.0),
    ),
    Task(
        name="cover_scale",
        scenario="bench_v2_cover",
        failure="cover's competence at swarm sizes never trained on",
        layout="trained on cover (30 robots); scored at 100 and 300 robots, the square and the start box "
        "grown by sqrt(N / 30)",
        score_doc="cover's score, mean over the two sizes",
        make_score=_cover,
        eval_cases=tuple(_scaled_case(n) for n in SCALE_SIZES),
        held_out_seeds=_SEEDS["cover_scale"],
        score_range=(None, 1.0),
    ),
    Task(
        name="maze",
        scenario="bench_v2_maze",
        failure="eq. 41 turns every robot the same way along an obstacle: a cup facing the swarm holds it",
        layout="a cup and two blocks drawn by swarm_env.bench_scenarios.maze_layout; trained on layout 0, "
        f"scored on layouts {MAZE_EVAL_LAYOUTS} (never trained on)",
        score_doc="mean over the last 10 s of the fraction of robots inside, minus the harm "
        "(obstacle contact and impacts included)",
        make_score=_maze,
        eval_cases=tuple(
            EvalCase(f"layout_{s}", "bench_v2_maze", {"obstacles": maze_layout(s)}) for s in MAZE_EVAL_LAYOUTS
        ),
        held_out_seeds=_SEEDS["maze"],
        score_range=(None, 1.0),
    ),
)

V2_TASKS: dict[str, Task] = {t.name: t for t in _TASKS}


def v2_task_names() -> list[str]:
    return list(V2_TASKS)
