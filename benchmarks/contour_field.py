"""contour_forces="grid" against "exact": error over the whole domain, build cost, step cost.

    .venv/bin/python benchmarks/contour_field.py           # every shape, R = 100 m; ~3-5 minutes
    .venv/bin/python benchmarks/contour_field.py --quick   # square and star, fewer points

Three tables (one CPU, BLAS at one thread, CPU time, medians of ``--repeats``):

1. Error. For each registered shape at R = 100 m (the convergence scenario's K) and the default
   variants, F_a + F_r at random points -- far (within 4 R), near the contour (within 10 m)
   and round the vertices (within 15 m) -- from the grid mode (table, else exact) against
   the exact K-point sums. ``err/bound`` is the largest |F_grid - F_exact| over the documented
   bound 1e-3 max(|F_exact|, 0.01 N) (<= 1 meets it); ``limited`` the largest difference after
   the actuator limit (eq. 43) over m a_max; ``served`` the share of points the table serves
   (the rest get the exact sum); ``build s`` the seconds to tabulate both fields.
2. Step cost of the controller's force (``potential_field_force``) on the convergence
   scenario after 200 controller steps, exact vs grid, at several (E, N).
3. Deformation (the channel's contour controller, eq. 62): the seconds to re-tabulate one
   compressed contour against one exact step of its world -- how many exact steps one
   re-tabulation costs, which is why deformed contours use the exact sum.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

from swarm_env import contour_field, forces, geometry  # noqa: E402
from swarm_env.controller import Variants, potential_field_force  # noqa: E402
from swarm_env.core import SwarmCore, make_config  # noqa: E402
from swarm_env.forces import limit_norm  # noqa: E402
from swarm_env.scenarios import make_scenario  # noqa: E402
from swarm_env.shapes import SHAPES  # noqa: E402
from swarm_env.world import World  # noqa: E402

clock = time.process_time


def _probes(
    vertices: np.ndarray, radius: float, count: int, rng: np.random.Generator
) -> dict[str, np.ndarray]:
    far = rng.uniform(-4 * radius, 4 * radius, size=(count, 2))
    e = rng.integers(len(vertices), size=count)
    on = vertices[e] + rng.uniform(size=(count, 1)) * (np.roll(vertices, -1, axis=0)[e] - vertices[e])
    near = on + rng.uniform(-10.0, 10.0, size=(count, 2))
    corners = vertices[rng.integers(len(vertices), size=count)] + rng.uniform(-15, 15, size=(count, 2))
    return {"far": far, "near": near, "corners": corners}


def error_table(shapes: list[str], count: int, resolution: int) -> list[dict]:
    rows = []
    for shape in shapes:
        sc = make_scenario("convergence", shape=shape)
        w = World(sc.world_config())
        m = int(w.shape_vertex_counts[0])
        points, weights, vertices = w.shape_points[0], w.shape_weights[0], w.shape_vertices[0, :m]
        v, p = sc.variants, sc.params
        contour_field.clear_cache()
        start = clock()
        ta = contour_field.tabulated(points, weights, vertices, p, "attraction", v.attraction, resolution)
        tr = contour_field.tabulated(points, weights, vertices, p, "repulsion", v.repulsion, resolution)
        build = clock() - start
        tables = contour_field.ContourTables.of(ta, tr)
        row = {"shape": shape, "K": len(points), "build s": build, "MB": (ta.nbytes + tr.nbytes) / 2**20}
        for zone, q in _probes(vertices, float(w.radius[0]), count, np.random.default_rng(0)).items():
            inside = geometry.points_in_polygon(q[None], vertices)[0]
            exact = forces.shape_attraction(q[None], points, weights, inside[None], p, v.attraction)[0]
            exact += forces.shape_repulsion(q[None], points, weights, inside[None], p, v.repulsion)[0]
            f, ok = tables.lookup(q, inside)
            grid = np.where(ok[:, None], f, exact)
            err = np.linalg.norm(grid - exact, axis=1)
            scale = np.maximum(np.linalg.norm(exact, axis=1), contour_field.FORCE_FLOOR)
            f_max = sc.robot.max_force
            limited = np.linalg.norm(limit_norm(grid, f_max) - limit_norm(exact, f_max), axis=1) / f_max
            row[f"{zone} err/bound"] = float(np.max(err / (contour_field.FORCE_RTOL * scale)))
            row[f"{zone} limited"] = float(np.max(limited))
            row[f"{zone} served"] = float(ok.mean())
        rows.append(row)
    return rows


def _median_seconds(fn, repeats: int, calls: int) -> float:
    fn()  # builds the tables outside the timing
    times = []
    for _ in range(repeats):
        start = clock()
        for _ in range(calls):
            fn()
        times.append((clock() - start) / calls)
    return statistics.median(times)


def step_table(cases: list[tuple[int, int]], repeats: int, resolution: int) -> list[dict]:
    rows = []
    for num_worlds, num_robots in cases:
        core = SwarmCore(make_config("convergence", num_robots=num_robots), num_worlds)
        core.reset(seeds=list(range(num_worlds)))
        for _ in range(200):
            core.step(core.controller_actions())
        w, p, v = core.world, core.scenario.params, core.variants
        grid = Variants(
            v.attraction, v.repulsion, v.obstacle, contour_forces="grid", grid_resolution=resolution
        )
        calls = max(1, 3000 // (num_worlds * num_robots) + 1)
        t_exact = _median_seconds(lambda w=w, p=p, v=v: potential_field_force(w, p, v), repeats, calls)
        t_grid = _median_seconds(lambda w=w, p=p, g=grid: potential_field_force(w, p, g), repeats, calls)
        rows.append(
            {
                "E": num_worlds,
                "N": num_robots,
                "exact ms": 1e3 * t_exact,
                "grid ms": 1e3 * t_grid,
                "speed-up": t_exact / t_grid,
                "grid robot-steps/s": num_worlds * num_robots / t_grid,
            }
        )
    return rows


def deformation_table(resolution: int, repeats: int) -> dict:
    sc = make_scenario("channel")
    w = World(sc.world_config(), 1)
    rng = np.random.default_rng(0)
    w.reset(w.origin[:, None, :] + rng.uniform(-30, 30, (1, sc.num_robots, 2)))
    w.deformation[:] = [0.3, 0.0]  # a = 0.7, as in the channel
    w._update_target(np.arange(1))
    m = int(w.shape_vertex_counts[0])
    a = np.array([float(w.compression[0])])
    points = geometry.compress(w.shape_points[0], a)[0]
    vertices = geometry.compress(w.shape_vertices[0, :m], a)[0]
    weights = w.contour_weights[0]
    v, p = sc.variants, sc.params
    start = clock()
    contour_field.build_table(points, weights, vertices, p, "attraction", v.attraction, resolution)
    contour_field.build_table(points, weights, vertices, p, "repulsion", v.repulsion, resolution)
    build = clock() - start
    step = _median_seconds(lambda: potential_field_force(w, p, v), repeats, 50)
    return {"re-tabulate s": build, "exact step ms": 1e3 * step, "steps/re-tab": build / step}


def _print(rows: list[dict], title: str) -> None:
    print(f"\n{title}")
    keys = list(rows[0])
    print(" | ".join(f"{k:>15s}" for k in keys))
    for r in rows:
        cells = []
        for k in keys:
            x = r[k]
            if isinstance(x, float):
                cells.append(f"{x:15.3g}" if abs(x) < 1e4 else f"{x:15,.0f}")
            else:
                cells.append(f"{x!s:>15s}")
        print(" | ".join(cells))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="two shapes, fewer points and repeats")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--resolution", type=int, default=contour_field.DEFAULT_RESOLUTION)
    parser.add_argument(
        "--out", default=None, help="also write the three tables as JSON (docs/speed/contour_field.json)"
    )
    args = parser.parse_args(argv)
    from doc_tables import machine_start, write_result

    started = machine_start()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    shapes = ["square", "star"] if args.quick else sorted(SHAPES)
    count = 2000 if args.quick else 20000
    repeats = 3 if args.quick else args.repeats
    print(f"grid_resolution {args.resolution}, {contour_field.GRID_LEVELS} levels, one CPU, CPU time")
    error = error_table(shapes, count, args.resolution)
    _print(error, "1. error against the exact sums (R = 100 m)")
    cases = [(1, 30), (64, 30), (1024, 30), (1, 1000)] if not args.quick else [(1, 30), (64, 30)]
    step = step_table(cases, repeats, args.resolution)
    _print(step, "2. controller force per step, convergence")
    deformation = deformation_table(args.resolution, repeats)
    _print([deformation], "3. a deformed contour (channel, a = 0.7)")
    if args.out:
        settings = {"resolution": args.resolution, "points": count, "repeats": repeats}
        write_result(args.out, __file__, sys.argv[1:] if argv is None else argv, started,
                     settings=settings, error=error, step=step, deformation=deformation)  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
