"""``swarm-env bench``: run FormationBench (or a part of it) and write its report.

    swarm-env bench --quick --out /tmp/bench          # CI smoke (protocol v2): one task, one seed, a few thousand steps
    swarm-env bench --out results/bench-v2            # v2: every task x arm x 5 seeds to 2 M timesteps
    swarm-env bench --protocol 1 --arms ... --runs runs/bench-v1 --out docs/bench-v1 --report-only
                                                      # v1's committed report (docs/bench-v1), rebuilt
    swarm-env bench --tasks chatter,trap --arms controller,residual --train-seeds 1
    swarm-env bench --ablation --out docs/bench/ablation   # the residual levers, on training seeds
    swarm-env bench --report-only --out docs/bench    # rebuild the report from the runs on disk
                                                      # (or from docs/bench/units, the committed copies)
    swarm-env bench --policy runs/my-run --tasks chatter,trap   # score your own policy

Units (task, arm, seed) are independent and resumable: rerunning the same command skips what
is done and continues an interrupted unit from its newest evaluated checkpoint. ``--workers``
processes run units side by side (default 2, one per core, torch at one thread each);
``--time-limit MINUTES`` starts no unit after that (for a session or a cluster job of fixed
length: what is running finishes, the rest waits for the rerun).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import sys
import time
from pathlib import Path

from agents.bench.arms import ABLATION_ARMS, ARMS, V2_DEFAULT_ARMS, get_arm
from agents.bench.tasks import HELD_OUT_SEEDS, get_task, task_names
from swarm_env.overrides import OneLineParser

__all__ = ["build_parser", "main", "plan_units"]

QUICK_BUDGETS = (2_048, 4_096)
#: the quick run's task per protocol version, and its evaluation worlds
QUICK_TASK = {1: "chatter", 2: "cover"}
QUICK_EVAL_SEEDS = 2
#: v2's headline comparison (issue 30 item 4): these arms get V2_HEADLINE_SEEDS training seeds by default
V2_HEADLINE_ARMS = ("ppo", "residual")
V2_HEADLINE_SEEDS = 10
#: the ablation chooses settings on these seeds, never on the held-out ones
ABLATION_EVAL_SEEDS = tuple(range(5_000, 5_010))
ABLATION_TASKS = ("chatter", "trap")


def _csv(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def build_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    p = parser or OneLineParser(prog="swarm-env bench", description=__doc__.split("\n")[0])
    p.add_argument(
        "--protocol",
        type=int,
        choices=(1, 2),
        default=2,
        help="FormationBench version (default 2: agents.bench.v2; 1: v1's frozen tasks, docs/bench-v1)",
    )
    p.add_argument(
        "--tasks",
        type=_csv,
        default=None,
        help=f"comma-separated tasks (default: all of the protocol's: v2 {','.join(task_names(2))}; "
        f"v1 {','.join(task_names(1))})",
    )
    p.add_argument(
        "--arms",
        type=_csv,
        default=None,
        help=f"comma-separated arms (default: v2 {','.join(V2_DEFAULT_ARMS)}; v1 {','.join(ARMS)})",
    )
    p.add_argument(
        "--train-seeds",
        type=int,
        default=None,
        help="training seeds per learning arm (default: v2 10 for the headline arms ppo and residual, 5 for "
        "the others; v1 5)",
    )
    p.add_argument(
        "--budget", type=int, default=2_000_000, help="largest budget in timesteps (default 2,000,000)"
    )
    p.add_argument(
        "--eval-seeds",
        type=int,
        default=len(HELD_OUT_SEEDS),
        help="held-out episodes per evaluation (default 20)",
    )
    p.add_argument("--workers", type=int, default=2, help="processes running units side by side (default 2)")
    p.add_argument(
        "--time-limit",
        type=float,
        default=None,
        metavar="MINUTES",
        help="start no unit after this many minutes (running units finish; rerunning the command resumes): "
        "for sessions or cluster jobs of fixed length",
    )
    p.add_argument(
        "--quick", action="store_true", help="one task, one seed, a few thousand steps (CI smoke run)"
    )
    p.add_argument(
        "--ablation",
        action="store_true",
        help="the residual levers on training seeds (chatter, trap; 200k and 500k timesteps)",
    )
    p.add_argument(
        "--runs", default=None, help="where units are trained (default runs/bench, runs/bench-quick)"
    )
    p.add_argument(
        "--out",
        default="results/bench",
        help="report folder: results.md, results.json, figures (default results/bench, git-ignored; "
        "--out docs/bench regenerates the committed report)",
    )
    p.add_argument(
        "--policy",
        default=None,
        help="score one policy instead of running the arms: a run folder, a model file, or controller / zero / "
        "random / go_and_stop (agents.bench.evaluate on the tasks' held-out seeds; prints a table, writes nothing)",
    )
    p.add_argument(
        "--readme-section",
        default=None,
        metavar="README",
        help="also rewrite README's FormationBench section (between its bench-section markers) from OUT/results.json",
    )
    p.add_argument("--report-only", action="store_true", help="only rebuild the report from the runs on disk")
    return p


def plan_units(args: argparse.Namespace) -> list:
    """The units of a run, cheapest first: the scripted arms, then seed by seed over tasks."""
    from agents.bench.protocol import (
        ABLATION_WORLD_SEED_BASE,
        BUDGETS,
        TRAIN_WORLD_SEED_BASE,
        PPOSettings,
        Unit,
        untrainable,
        why_untrainable,
    )

    if args.train_seeds is not None and args.train_seeds < 1:
        raise ValueError(f"--train-seeds must be >= 1, got {args.train_seeds}")
    if args.eval_seeds < 1:
        raise ValueError(f"--eval-seeds must be >= 1, got {args.eval_seeds}")
    if args.budget < 1:
        raise ValueError(f"--budget must be >= 1 timestep, got {args.budget}")
    if getattr(args, "time_limit", None) is not None and not args.time_limit > 0:
        raise ValueError(f"--time-limit must be > 0 minutes, got {args.time_limit}")
    version = int(getattr(args, "protocol", 2))
    default_arms = list(V2_DEFAULT_ARMS) if version == 2 else list(ARMS)
    if args.ablation:
        tasks = args.tasks or list(ABLATION_TASKS)
        arms = args.arms or ["controller", "residual", *ABLATION_ARMS]
        eval_seeds = ABLATION_EVAL_SEEDS
        budgets: tuple[int, ...] = (200_000, min(args.budget, 500_000))
    elif args.quick:
        tasks = args.tasks or [QUICK_TASK[version]]
        arms = args.arms or default_arms
        eval_seeds = None  # each task's own first QUICK_EVAL_SEEDS held-out seeds
        budgets = QUICK_BUDGETS
    else:
        tasks = args.tasks or task_names(version)
        arms = args.arms or default_arms
        eval_seeds = None
        budgets = tuple(b for b in BUDGETS if 0 < b <= args.budget) or (args.budget,)
        if budgets[-1] != args.budget:
            budgets = (*budgets, args.budget)
    for t in tasks:
        get_task(t)
    for a in arms:
        get_arm(a)

    def seeds_for(arm: str) -> range:
        if args.quick:
            return range(1)
        if args.train_seeds is not None:
            return range(args.train_seeds)
        headline = version == 2 and not args.ablation and arm in V2_HEADLINE_ARMS
        return range(V2_HEADLINE_SEEDS if headline else 5)

    # the quick run's PPO collects small rollouts (2 worlds x 32 steps), so it stops near its budgets
    ppo = PPOSettings(num_worlds=2, n_steps=32) if args.quick else PPOSettings()
    # the scripted arms (the controller, the go_and_stop bar): one evaluation at budget 0 each
    n_eval = QUICK_EVAL_SEEDS if args.quick else args.eval_seeds

    def seeds_of(t: str) -> tuple[int, ...]:
        return tuple(eval_seeds) if eval_seeds is not None else get_task(t).eval_seeds()[:n_eval]

    units = [Unit(t, a, 0, (0,), seeds_of(t)) for t in tasks for a in arms if not get_arm(a).learns]
    learners = [a for a in arms if get_arm(a).learns]
    base = ABLATION_WORLD_SEED_BASE if args.ablation else TRAIN_WORLD_SEED_BASE  # disjoint training worlds
    units += [
        Unit(t, a, s, get_task(t).budgets_within(budgets), seeds_of(t), ppo, world_seed_base=base)
        for s in range(max(len(seeds_for(a)) for a in learners) if learners else 0)
        for t in tasks for a in learners
        if s < len(seeds_for(a)) and why_untrainable(get_task(t), get_arm(a)) is None
    ]  # fmt: skip
    if not units:
        why = "; ".join(f"{d['arm']} on {d['task']}: {d['reason']}" for d in untrainable(tasks, arms))
        raise ValueError(f"nothing to run: {why or 'no task or arm'}")
    return units


def score_policy(policy: str, tasks: list[str], num_seeds: int) -> int:
    """``swarm-env bench --policy``: the policy's score and safety on each task (its first
    ``num_seeds`` held-out seeds), one row each."""
    from agents.bench.evaluate import evaluate_run_or_name
    from agents.bench.markdown import number

    for t in tasks:
        get_task(t)
    if num_seeds < 1:
        raise ValueError(f"--eval-seeds must be >= 1, got {num_seeds}")
    print(f"| task | score [95% CI] | n | contact time (s) | obstacle contact time (s) |  ({policy})")
    print("|---|---|---|---|---|")
    for t in tasks:
        out = evaluate_run_or_name(policy, t, get_task(t).eval_seeds()[:num_seeds])
        ci = "--" if out["ci"] is None else f"[{out['ci'][0]:.3f}, {out['ci'][1]:.3f}]"
        contact, obstacle = number(out["contact_time"], 2), number(out["obstacle_contact_time"], 2)
        print(f"| {t} | {out['score']:.3f} {ci} | {out['n']} | {contact} | {obstacle} |", flush=True)
    return 0


def _run_arguments(given: list[str]) -> list[str]:
    """The arguments that define the run (what the report names): without --report-only and
    --readme-section (how this report was written, not what was run)."""
    out, skip = [], False
    for a in given:
        if skip:
            skip = False
        elif a == "--readme-section":
            skip = True
        elif a != "--report-only" and not a.startswith("--readme-section="):
            out.append(a)
    return out


def _archived_complete(unit, out: Path) -> bool:
    """The report folder's copy of the unit holds every budget (another machine or session ran
    it and committed OUT/units): nothing to train. A partial copy is run again (its run folder,
    with the checkpoints to resume from, is not committed)."""
    from agents.bench.protocol import archive_path
    from agents.runs.files import read_jsonl

    path = archive_path(out, unit)
    return path.exists() and set(unit.budgets) <= {int(e["budget"]) for e in read_jsonl(path)}


def _run(job: tuple) -> tuple:
    unit, runs, deadline = job
    from agents.bench.protocol import run_unit

    if deadline is not None and time.time() > deadline:
        return unit, None  # past --time-limit: not started
    try:
        run_unit(unit, runs, log=lambda msg: print(msg, flush=True))
    except Exception as err:  # one failed unit must not stop the others; the report says which
        print(f"FAILED {unit.task} {unit.arm} s{unit.seed}: {type(err).__name__}: {err}", flush=True)
        return unit, f"{unit.task}/{unit.arm}/s{unit.seed}: {type(err).__name__}: {err}"
    return unit, ""


def _run_units(units: list, runs: Path, out: Path, workers: int, deadline: float | None = None) -> list[str]:
    """Run the units (``workers`` processes side by side); each finished unit's evaluations are
    copied into ``out/units`` at once (``protocol.archive_unit``), so a long run can be committed
    unit by unit and a report rebuilt from the copies. No unit starts after ``deadline`` (a
    ``time.time()``; None: no limit)."""
    from agents.bench.protocol import archive_unit

    jobs = [(u, str(runs), deadline) for u in units]
    failures: list[str] = []
    skipped: list = []

    def done(result: tuple) -> None:
        unit, failure = result
        if failure is None:
            skipped.append(unit)
            return
        archive_unit(runs, unit, out)
        if failure:
            failures.append(failure)

    if workers <= 1:
        for job in jobs:
            done(_run(job))
    else:
        with mp.get_context("spawn").Pool(workers, maxtasksperchild=1) as pool:
            for result in pool.imap_unordered(_run, jobs):
                done(result)
    if skipped:
        print(
            f"bench: --time-limit reached, {len(skipped)} units not started; rerun the command to continue",
            flush=True,
        )
    return failures


def main(argv: list[str] | None = None, args: argparse.Namespace | None = None) -> int:
    if args is None:
        args = build_parser().parse_args(argv)
    if args.policy is not None:
        tasks = args.tasks or task_names(args.protocol)
        return score_policy(args.policy, tasks, args.eval_seeds)
    runs = Path(
        args.runs
        or ("runs/bench-quick" if args.quick else "runs/bench-ablation" if args.ablation else "runs/bench")
    )
    units = plan_units(args)
    from agents.bench.protocol import untrainable

    for d in untrainable(
        sorted({u.task for u in units}, key=[*task_names(1), *task_names(2)].index), args.arms or []
    ):
        print(f"bench: {d['arm']} is not run on {d['task']}: {d['reason']}", flush=True)
    failures: list[str] = []
    if not args.report_only:
        t0 = time.perf_counter()
        print(f"bench: {len(units)} units in {runs} with {args.workers} worker(s)", flush=True)
        todo = [u for u in units if not _archived_complete(u, Path(args.out))]
        if len(todo) < len(units):
            print(
                f"bench: {len(units) - len(todo)} units already recorded in {args.out}/units, skipped "
                "(their result files stand, with or without their run folders)",
                flush=True,
            )
        deadline = None if args.time_limit is None else time.time() + 60.0 * args.time_limit
        failures = _run_units(todo, runs, Path(args.out), args.workers, deadline)
        print(f"bench: done in {time.perf_counter() - t0:.0f} s", flush=True)
    from agents.bench.report import write_report

    given = list(sys.argv[1:] if argv is None else argv)
    # the report names the command that produces the runs (a --report-only rebuild reads them)
    command = " ".join(["swarm-env", "bench", *_run_arguments(given)])
    paths = write_report(units, runs, Path(args.out), command=command)
    if args.protocol == 2 and not args.ablation:
        from agents.bench.v2.report import write_summary

        paths += write_summary(units, runs, Path(args.out), command)
    for p in paths:
        print(f"wrote {p}")
    if args.readme_section:
        from agents.bench.markdown import update_readme

        changed = update_readme(args.readme_section, Path(args.out) / "results.json")
        print(f"{'rewrote' if changed else 'unchanged:'} the bench section of {args.readme_section}")
    if failures:
        print("bench: failed units:\n  " + "\n  ".join(failures), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
