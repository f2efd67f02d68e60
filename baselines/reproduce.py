"""Reproduce the paper's experiments (docs/model.md section 8): figures, a results table, notes.

    swarm-env reproduce [--out results/reproduce] [--quick] [--seeds 5] [--cases convergence ...]
    python -m baselines.reproduce --quick --out /tmp/reproduce

The cases live in ``baselines.experiments`` (one module per case: ``run``, ``figures``,
``notes``). This module is the task list and its command line: it runs the cases' pieces in
worker processes, draws each case's figures, and writes results.md and results.json.
Nothing here changes the equations or their parameters: where a result differs from the
paper, the table and notes say so, with the numbers.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, replace
from pathlib import Path

from baselines.evaluate import jsonable
from baselines.experiments import EXPERIMENTS, Settings, common
from baselines.experiments.report import results_markdown, terminal_table
from swarm_env.contour_field import CONTOUR_FORCE_MODES
from swarm_env.core import make_config
from swarm_env.overrides import OneLineParser, add_set_argument, parse_overrides
from swarm_env.world import RobotParams

__all__ = ["CASES", "TASK_ORDER", "Settings", "tasks", "reproduce", "main"]

CASES = tuple(EXPERIMENTS)
TASK_ORDER = ("convergence", "channel", "obstacles", "moving", "transition", "profile")  # longest first


def tasks(settings: Settings, cases: Sequence[str]) -> list[tuple[str, Settings]]:
    """(case, settings) pieces in rough order of cost, longest first: a case with ``split``
    runs as one piece per part (the convergence shapes, the channel shapes)."""
    out = []
    for case in TASK_ORDER:
        if case in cases:
            module = EXPERIMENTS[case]
            pieces = module.split(settings) if hasattr(module, "split") else [settings]
            out += [(case, piece) for piece in pieces]
    return out


def _check(
    quick: bool, seeds: int | None, cases: Sequence[str] | None, jobs: int | None, contour_forces: str
):
    """The chosen cases, the settings and the worker count; bad values raise ValueError."""
    chosen = list(CASES) if not cases else list(cases)
    unknown = sorted(set(chosen) - set(CASES))
    if unknown:
        raise ValueError(f"unknown case(s) {unknown}; choose from {list(CASES)}")
    if seeds is not None and (int(seeds) != seeds or seeds < 1):
        raise ValueError(f"seeds must be a positive integer, got {seeds!r}")
    jobs = min(2, os.cpu_count() or 1) if jobs is None else int(jobs)
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    return chosen, Settings.for_mode(quick, seeds, contour_forces), jobs


def _run(case: str, settings: Settings) -> tuple[dict, float]:
    common.WORLD_OVERRIDES.clear()
    common.WORLD_OVERRIDES.update(settings.overrides)  # in this (worker) process
    start = time.perf_counter()
    return EXPERIMENTS[case].run(settings), time.perf_counter() - start


def _figures(case: str, result: dict, out: Path) -> list[str]:
    return EXPERIMENTS[case].figures(result, out)


def _merge(case: str, results: list[dict]) -> dict:
    module = EXPERIMENTS[case]
    return module.merge(results) if hasattr(module, "merge") else results[0]


def reproduce(
    out: str | Path = "results/reproduce",
    quick: bool = False,
    seeds: int | None = None,
    cases: Sequence[str] | None = None,
    jobs: int | None = None,
    verbose: bool = True,
    contour_forces: str = "exact",
    overrides: dict | None = None,
) -> dict:
    """Run the paper's cases, write figures, results.md and results.json into ``out``.

    Args:
        out: output folder (created; default results/reproduce, git-ignored: the committed
            docs/reproduce is regenerated only when named, ``--out docs/reproduce`` / ``make docs``).
        quick: fewer seeds and shorter horizons (a smoke run; its numbers are not results).
        seeds: worlds per run (default 5, or 2 with ``quick``).
        cases: a subset of ``CASES`` (default all).
        jobs: worker processes (default min(2, CPU count)); 1 runs everything in this process.
        verbose: print progress and the table.
        contour_forces: "exact" or "grid" (how F_a and F_r are evaluated; the verdicts agree).
        overrides: scenario overrides every run takes (``--set contacts=solid``); checked
            against the convergence scenario before anything runs.

    Returns:
        The results dict written to results.json.
    """
    out = Path(out)
    chosen, settings, jobs = _check(quick, seeds, cases, jobs, contour_forces)
    if overrides:
        make_config("convergence", **overrides)  # a bad key or value raises here, naming it
        settings = replace(settings, overrides=dict(overrides))
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    pieces = tasks(settings, chosen)
    if verbose:
        print(
            f"reproduce: {len(pieces)} tasks, {settings.seeds} seeds, quick={quick}, jobs={jobs} -> {out}",
            flush=True,
        )
    pool = ProcessPoolExecutor(max_workers=jobs) if jobs > 1 and len(pieces) > 1 else None
    try:
        submit = pool.submit if pool is not None else _Now
        runs = [submit(_run, case, piece) for case, piece in pieces]
        parts: dict[str, list[dict]] = {}
        for (case, _), future in zip(pieces, runs, strict=True):
            result, seconds = future.result()
            parts.setdefault(case, []).append(result)
            if verbose:
                print(f"  {case}: {seconds:.0f} s", flush=True)
        results = {case: _merge(case, rs) for case, rs in parts.items()}
        drawn = [submit(_figures, case, result, out) for case, result in results.items()]
        figures = [name for future in drawn for name in future.result()]
    finally:
        if pool is not None:
            pool.shutdown()
    rows = [row for result in results.values() for row in result["rows"]]
    notes = [n for case, result in results.items() for n in EXPERIMENTS[case].notes(result)]
    elapsed = time.perf_counter() - start
    report = {
        "command": _command(quick, settings.seeds, chosen if cases else None, contour_forces, overrides, out),
        "settings": asdict(settings),
        "runtime_s": round(elapsed, 1),
        "jobs": jobs,
        "rows": rows,
        "profile": results["profile"]["profile"] if "profile" in results else None,
        "figures": figures,
        "notes": notes,
    }
    (out / "results.json").write_text(json.dumps(jsonable(report, digits=6), indent=1) + "\n")
    robot = RobotParams()
    (out / "results.md").write_text(results_markdown(report, robot.collision_distance, robot.body_radius))
    if verbose:
        print(terminal_table(rows))
        print(f"\nwrote {len(figures)} figures, results.md and results.json to {out} in {elapsed:.0f} s")
    return report


def _command(quick, seeds, cases, contour_forces, overrides, out) -> str:
    """The command line that reproduces this run (written into results.json)."""
    return (
        "swarm-env reproduce"
        + (" --quick" if quick else "")
        + f" --seeds {seeds}"
        + (f" --cases {' '.join(cases)}" if cases else "")
        + (f" --contour-forces {contour_forces}" if contour_forces != "exact" else "")
        + "".join(
            f" --set {k}={json.dumps(v) if not isinstance(v, str) else v}"
            for k, v in (overrides or {}).items()
        )
        + f" --out {out}"
    )


class _Now:
    """A finished future: runs ``fn(*args)`` at once (``jobs=1``)."""

    def __init__(self, fn, *args) -> None:
        self._value = fn(*args)

    def result(self):
        return self._value


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="swarm-env reproduce",
        description="Run the paper's experiments (docs/model.md section 8): figures, results.md, results.json.",
    )
    p.add_argument(
        "--out",
        default="results/reproduce",
        help="output folder (default results/reproduce; `--out docs/reproduce` regenerates the committed docs)",
    )
    p.add_argument("--quick", action="store_true", help="fewer seeds, shorter horizons (~2-3 min)")
    p.add_argument("--seeds", type=int, default=None, help="worlds per run (default 5; 2 with --quick)")
    p.add_argument("--cases", nargs="+", choices=CASES, default=None, help="a subset of the cases")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default min(2, CPUs))")
    p.add_argument(
        "--contour-forces",
        choices=CONTOUR_FORCE_MODES,
        default="exact",
        help="F_a and F_r from the exact K-point sums or the tabulated fields (default exact)",
    )
    add_set_argument(p, help="scenario overrides of every run, e.g. contacts=solid")
    return p


def main(argv: list[str] | None = None) -> int:
    """``swarm-env reproduce``: parse the arguments, run, print the table. Returns 0."""
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    if args.seeds is not None and args.seeds < 1:
        raise SystemExit(f"--seeds must be >= 1, got {args.seeds}")
    if args.jobs is not None and args.jobs < 1:
        raise SystemExit(f"--jobs must be >= 1, got {args.jobs}")
    reproduce(
        args.out,
        quick=args.quick,
        seeds=args.seeds,
        cases=args.cases,
        jobs=args.jobs,
        contour_forces=args.contour_forces,
        overrides=parse_overrides(args.set),
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
