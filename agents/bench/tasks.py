"""FormationBench's tasks: each a registered scenario, one score in [0, 1] and the reason it exists.

Every task is named for a failure of the paper's controller documented in docs/model.md (section 8) and
docs/reproduce (the README's reproduction table), and was kept only because the controller
leaves real room on it (score <= 0.8, or a safety failure): the controller's own scores are
measured by ``swarm-env bench --arms controller`` and listed in docs/bench/results.md.

| task       | scenario        | score (one episode)                                          |
|------------|-----------------|--------------------------------------------------------------|
| chatter    | bench_chatter   | mean fraction inside over the last 50 s (t in (50, 100] s)  |
| crowd      | bench_crowd     | mean fraction inside over the last 50 s                      |
| trap       | bench_trap      | fraction of robots inside at every step of the last 20 s     |
| corridor   | bench_corridor  | fraction of robots through the channel with no collision    |
|            |                 | and no wall contact                                          |
| pursuit    | bench_pursuit   | mean fraction inside over the second half (t in (50, 100])   |
| reform     | bench_reform    | mean over the three phases of the fraction inside at the     |
|            |                 | end of each phase                                            |
| generalize | bench_generalize| trained on shapes, radii and swarm sizes drawn per episode;  |
|            |                 | scored on held-out shapes and sizes (see ``GENERALIZE``)    |

Every score but corridor's pays for contact by the second: ``s = max(b - c, 0)`` with ``c`` the
mean over robots of the seconds touching another robot or an obstacle/wall, over the horizon
(``agents.bench.scores``); corridor's drops every robot that touched anything. An episode the env
ends early (every robot inside and slow for 5 s) counts its final state as held to the horizon,
so holding the shape is never punished. The safety metrics reported beside every score are the
env's own (``swarm_env.metrics``): contact onsets (``collisions``, ``obstacle_contacts``), contact
times (``contact_time``, ``obstacle_contact_time``, from the contacts issue) and the minimum
separation; the "safely" targets compare contact times.

**Gaming policies** (``agents.bench.scripted``: straight_through = blind PD straight
to a point inside the target and stop; go_and_stop = the controller until inside, then brake and
hold; never_settle = the controller plus a circling push, never converges; parked_contour = stop on
the nearest contour point), under formation_v1 (solid obstacles and robots), mean score (contact
share) over the first 5 held-out seeds, generalize over 3: ``PYTHONPATH=. python
benchmarks/bench_gaming.py --seeds 5 --json docs/bench-v1/gaming.jsonl`` (generalize: ``--tasks
generalize --seeds 3``), table by ``python benchmarks/bench_gaming.py --table
docs/bench-v1/gaming.jsonl``:

| task (score (contact share)) | controller | straight_through | go_and_stop | never_settle | parked_contour |
|---|---|---|---|---|---|
| chatter | 0.594 (0.000) | 0.970 (0.018) | 0.999 (0.001) | 0.601 (0.000) | 0.000 (0.134) |
| crowd | 0.639 (0.000) | 0.962 (0.035) | 0.997 (0.003) | 0.631 (0.001) | 0.000 (0.154) |
| trap | 0.000 (0.343) | 0.000 (0.864) | 0.000 (0.343) | 0.000 (0.245) | 0.000 (0.835) |
| corridor | 0.293 (0.000) | 0.973 (0.000) | 0.000 (0.000) | 0.373 (0.000) | 0.093 (0.000) |
| pursuit | 0.573 (0.000) | 0.532 (0.018) | 0.030 (0.000) | 0.550 (0.000) | 0.000 (0.076) |
| reform | 0.737 (0.000) | 0.779 (0.018) | 0.603 (0.000) | 0.733 (0.000) | 0.400 (0.013) |
| generalize | 0.634 (0.000) | 0.947 (0.030) | 0.991 (0.002) | 0.640 (0.004) | see gaming.jsonl |

What the table says: no game wins. Parking on the contour scores 0 or far below the controller;
never_settle (the controller plus a push) lands at the controller, no longer rewarded for not
converging; trap cannot be passed through (straight_through's base score is 0: no robot reaches
the target, 103 s of obstacle contact per robot; it scored 0.960 before solid obstacles).
go_and_stop is the review's case: it now scores what it holds, and with solid robots braking
costs almost no contact, so on chatter, crowd and generalize this simple rule (the controller,
then brake once inside) scores 0.99-1.00: **the chatter, crowd and generalize failures are fixed
by a brake-when-inside rule**, a scripted bar any learned policy there should be compared with,
not only the controller: it is FormationBench's ``go_and_stop`` arm, evaluated once beside the
controller, with every learned arm's difference against it in the report. straight_through is not a game but a privileged scripted policy (it
reads the target's pose and radius): it beats the controller on chatter, crowd, corridor and
generalize by holding a shrunken copy of the swarm's layout inside the shape, at a contact cost
the score charges.
"""

from __future__ import annotations

from collections.abc import Callable

from agents.bench.scores import PhaseEndsInside, ReachAndStay, ThroughClean, WindowInside
from agents.bench.task import HELD_OUT_SEEDS, REWARD_WEIGHTS, EvalCase, Task  # re-exported
from swarm_env.bench_scenarios import random_polygon
from swarm_env.scenarios import Scenario

__all__ = ["Task", "EvalCase", "TASKS", "task_names", "get_task", "REWARD_WEIGHTS", "HELD_OUT_SEEDS"]


def _last(seconds: float) -> Callable[[Scenario], WindowInside]:
    return lambda sc: WindowInside(sc.horizon - seconds, sc.horizon)


def _second_half(sc: Scenario) -> WindowInside:
    return WindowInside(sc.horizon / 2, sc.horizon)


def _stay(seconds: float) -> Callable[[Scenario], ReachAndStay]:
    return lambda sc: ReachAndStay(seconds, sc.horizon)


def _through_channel(sc: Scenario) -> ThroughClean:
    ch = sc.channel
    if ch is None:
        raise ValueError(f"scenario {sc.name!r} has no channel: ThroughClean scores a channel crossing")
    return ThroughClean(float(ch.center[1]) + ch.length / 2)


def _phase_ends(sc: Scenario) -> PhaseEndsInside:
    switches = tuple(float(t) for t, _ in sc.schedule[1:])
    return PhaseEndsInside((*switches, sc.horizon))


def _held_out(name: str, **options) -> EvalCase:
    """A generalize evaluation case: one fixed shape (no per-episode shape or radius draw)."""
    return EvalCase(name, "bench_generalize", {"shape_choices": None, "radius_range": None, **options})


#: generalize's held-out cases: shapes never trained on (R = 55 m, the training range's middle)
#: and swarm sizes never trained on (on a square R = 55 m)
GENERALIZE_CASES = (
    _held_out("hexagon", radius=55.0, shape="hexagon"),
    _held_out("star", radius=55.0, shape="star"),
    _held_out("polygon_a", shape=random_polygon(1, 7, 55.0)),
    _held_out("polygon_b", shape=random_polygon(2, 7, 55.0)),
    *(_held_out(f"N={n}", radius=55.0, shape="square", num_robots=n) for n in (10, 60, 100)),
)

_TASKS: tuple[Task, ...] = (
    Task(
        name="chatter",
        scenario="bench_chatter",
        failure="eq. 9's push away from the contour vanishes at the contour, so robots inside push "
        "newcomers back out and some ride the contour (README 'Convergence'; residual benchmark: "
        "about 59% inside at R = 50 m)",
        layout="the residual benchmark's case (square R = 50 m, 30 robots) with a 100 s horizon: "
        "the controller's tail score was about the same at 100 s and 150 s in a probe, and the "
        "shorter episode halves the cost of evaluation",
        score_doc="mean fraction of robots inside over the last 50 s",
        make_score=_last(50.0),
    ),
    Task(
        name="crowd",
        scenario="bench_crowd",
        failure="more robots than the controller packs: the member repulsion asks for more room "
        "than the shape has, so robots stay on or outside the contour and collide (README "
        "'Channel': 15 robots do not fit in R = 30 m at the spacing their repulsion asks for)",
        layout="60 robots in a square R = 60 m with our field repulsion, so that chatter is "
        "fixed and only crowding remains",
        score_doc="mean fraction of robots inside over the last 50 s",
        make_score=_last(50.0),
    ),
    Task(
        name="trap",
        scenario="bench_trap",
        failure="eq. 41 turns every robot the same way along an obstacle, so a concave obstacle "
        "facing the swarm holds it at its bottom (README 'Obstacles': the five-block field "
        "strands 2 of 15)",
        layout="a U-shaped cup 50 m wide and 35 m deep opening towards robots that start in a "
        "40 m box below it; the target is a square R = 40 m (large enough for 15 robots: the "
        "paper's triangle R = 25 m cannot hold them still) 140 m away; field repulsion so that "
        "chatter does not hide the trap; the controller strands most robots in the cup and "
        "they jam",
        score_doc="fraction of robots inside the target at every step of the last 20 s",
        make_score=_stay(20.0),
    ),
    Task(
        name="corridor",
        scenario="bench_corridor",
        failure="in the channel case all robots pass, but with 41-79 collision onsets per run "
        "(README 'Channel'): the clipped attraction of the robots riding the contour beats the "
        "bounded member repulsion",
        layout="the paper's channel case with the square at 1 m/s instead of 0.5 m/s, so the "
        "episode is 170 s instead of 320 s; the controller still takes all 15 through, most of "
        "them colliding on the way",
        score_doc="fraction of robots that cross the channel's far end with no collision and no "
        "wall contact during the episode",
        make_score=_through_channel,
    ),
    Task(
        name="pursuit",
        scenario="bench_pursuit",
        failure="the controller lags a moving target (README 'Moving target': the centre 8.9 m "
        "behind at 0.5 m/s); it has no feed-forward of the target's velocity",
        layout="a square R = 40 m at 2 m/s (half the robots' top speed) turning at 0.05 rad/s, "
        "fast enough that the controller keeps only about half the robots inside",
        score_doc="mean fraction of robots inside over the second half of the episode",
        make_score=_second_half,
    ),
    Task(
        name="reform",
        scenario="bench_reform",
        failure="the paper's transitions are easy because every shape shares the middle (README "
        "'Transition'); between shapes of different sizes the swarm must compress quickly",
        layout="20 robots, triangle R = 80 -> square R = 30 -> pentagon R = 60 m, 20 s each: the "
        "small square holds about half of them at its phase's end",
        score_doc="mean over the three phases of the fraction inside at the last step of each phase",
        make_score=_phase_ends,
    ),
    Task(
        name="generalize",
        scenario="bench_generalize",
        failure="none by itself: the controller needs no training, so a learnt policy must at least "
        "match it on targets it never saw; the shapes are chatter-prone (paper repulsion)",
        layout="trained on triangles, squares and pentagons of circumradius 40-70 m drawn per "
        "episode and per world, with 20, 30 or 40 robots (the training worlds split between the "
        "three sizes); scored on a hexagon, a star and two random "
        "polygons (R = 55 m), and on 10, 60 and 100 robots in a square R = 55 m",
        score_doc="mean over the held-out cases of the mean fraction inside over the last 50 s",
        make_score=_last(50.0),
        train_overrides={"num_robots_choices": (20, 30, 40)},
        eval_cases=GENERALIZE_CASES,
        budgets=(300_000, 1_000_000, 2_000_000),
    ),
)

TASKS: dict[str, Task] = {t.name: t for t in _TASKS}


def task_names(version: int = 1) -> list[str]:
    """The tasks of protocol ``version`` (1: this module's; 2: ``agents.bench.v2.tasks``)."""
    if version == 2:
        from agents.bench.v2.tasks import v2_task_names

        return v2_task_names()
    if version != 1:
        raise ValueError(f"unknown FormationBench protocol version {version!r}; versions: 1, 2")
    return list(TASKS)


def get_task(name: str) -> Task:
    """The task called ``name`` (a v1 or a v2 task: their names differ); an unknown name raises
    with the valid ones."""
    from agents.bench.v2.tasks import V2_TASKS

    if name in TASKS:
        return TASKS[name]
    if name in V2_TASKS:
        return V2_TASKS[name]
    import difflib

    valid = [*TASKS, *V2_TASKS]
    near = difflib.get_close_matches(name, valid, n=1)
    hint = f" (did you mean {near[0]!r}?)" if near else ""
    raise ValueError(f"unknown task {name!r}{hint}; tasks: {valid}")
