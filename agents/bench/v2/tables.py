"""FormationBench v2's two committed tables, each made by an explicit command.

    python -m agents.bench.v2.tables headroom --out docs/bench-v2   # headroom.md + headroom.jsonl
    python -m agents.bench.v2.tables gaming --out docs/bench-v2     # gaming.md + gaming.jsonl
    python -m agents.bench.v2.tables headroom --out docs/bench-v2 --table-only   # rebuild the .md
    python -m agents.bench.v2.tables gaming --out docs/bench-v2 --tasks maze   # one task: gaming-maze.jsonl
                                                      # (--table-only joins every gaming*.jsonl)

*Headroom* (issue 30 item 1): on each task's held-out seeds, every scripted bar
(``agents.bench.v2.bars``: observation only) and the task's privileged reference; the task keeps
its place when the best bar scores at most ``HEADROOM_BAR_MAX`` and the reference beats it by a
paired interval whose lower bound is above ``HEADROOM_MARGIN``.

*Gaming* (issue 30 item 2): every gaming policy (``agents.bench.v2.gaming``) on every task; a
game *passes* when its mean is below the task's best scripted bar and, where the controller does
no harm (mean harm below ``HARMLESS``), below the controller. Each cell also gives the paired
difference to the best bar with its t interval (``agents.bench.v2.stats``).

Neither command is run by default anywhere (nothing writes into docs/ unless asked); the
.jsonl holds every episode (score, base, harm), so ``--table-only`` rebuilds the .md.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ["run_policies", "headroom_rows", "gaming_rows", "headroom_table", "gaming_table", "main",
           "HEADROOM_BAR_MAX", "HEADROOM_MARGIN", "HARMLESS"]  # fmt: skip

HEADROOM_BAR_MAX = 0.8
HEADROOM_MARGIN = 0.05
HARMLESS = 0.01


def bar_policies(task: str) -> dict:
    from agents.bench.v2.bars import BARS, TASK_RULES

    return {**BARS, **TASK_RULES.get(task, {})}


def run_policies(task: str, policies: dict, seeds, log=print, sink=None) -> list[dict]:
    """One row per policy: its episodes (case, seed, score, base_score, harm) on ``seeds``;
    ``sink(row)`` is called as each finishes (the data file grows row by row)."""
    from agents.bench import evaluate

    rows = []
    for name, factory in policies.items():
        t0 = time.perf_counter()
        out = evaluate(factory, task, seeds=list(seeds))
        eps = [{k: e[k] for k in ("case", "seed", "score", "base_score", "harm")} for e in out["episodes"]]
        row = {"task": task, "policy": name, "score": out["score"], "seconds": time.perf_counter() - t0,
               "episodes": eps}  # fmt: skip
        log(f"{task:12s} {name:16s} {out['score']:.3f}  ({row['seconds']:.0f} s)")
        rows.append(row)
        if sink is not None:
            sink(row)
    return rows


def _matrix(row: dict) -> np.ndarray:
    """(cases, worlds) episode scores in a fixed order (case, then seed)."""
    eps = sorted(row["episodes"], key=lambda e: (e["case"], e["seed"]))
    cases = sorted({e["case"] for e in eps})
    return np.array([[e["score"] for e in eps if e["case"] == c] for c in cases])


def _mean(row: dict, key: str) -> float:
    return float(np.mean([e[key] for e in row["episodes"]]))


def _best_bar(rows: list[dict], bars: list[str]) -> dict:
    return max((r for r in rows if r["policy"] in bars), key=lambda r: r["score"])


def _tagged(roles: dict, sink):
    def tag(row: dict) -> None:
        row["role"] = roles[row["policy"]]
        if sink is not None:
            sink(row)

    return tag


def headroom_rows(seeds: int, tasks=None, log=print, sink=None) -> list[dict]:
    from agents.bench.tasks import get_task
    from agents.bench.v2.bars import REFERENCES
    from agents.bench.v2.tasks import v2_task_names

    rows = []
    for t in tasks or v2_task_names():
        ref_name, ref = REFERENCES[t]
        pols = {ref_name: ref, **bar_policies(t)}  # the reference first: an interrupted run keeps it
        roles = {p: "reference" if p == ref_name else "bar" for p in pols}
        rows += run_policies(t, pols, get_task(t).eval_seeds()[:seeds], log, _tagged(roles, sink))
    return rows


def gaming_rows(seeds: int, tasks=None, log=print, sink=None) -> list[dict]:
    from agents.bench.tasks import get_task
    from agents.bench.v2.gaming import GAMING_V2
    from agents.bench.v2.tasks import v2_task_names

    rows = []
    for t in tasks or v2_task_names():
        pols = {**bar_policies(t), **GAMING_V2}
        roles = {p: "game" if p in GAMING_V2 else "bar" for p in pols}
        rows += run_policies(t, pols, get_task(t).eval_seeds()[:seeds], log, _tagged(roles, sink))
    return rows


def _cell(x: float, diff: dict | None = None) -> str:
    if diff is None or diff["low"] is None:
        return f"{x:.3f}"
    return f"{x:.3f} ({diff['diff']:+.3f} [{diff['low']:+.3f}, {diff['high']:+.3f}])"


def headroom_table(rows: list[dict]) -> list[str]:
    from agents.bench.v2.stats import paired_difference

    out = ["| task | bars: score (base - harm) | best bar | reference | reference - best bar [95% t] | headroom |",
           "|---|---|---|---|---|---|"]  # fmt: skip
    for task in dict.fromkeys(r["task"] for r in rows):
        got = [r for r in rows if r["task"] == task]
        bars = [r for r in got if r["role"] == "bar"]
        ref = next((r for r in got if r["role"] == "reference"), None)
        if ref is None or not bars:  # an interrupted run: say so, do not guess
            out.append(f"| {task} | " + "; ".join(f"{b['policy']} {b['score']:.3f}" for b in bars)
                       + " | -- | not run | -- | not measured |")  # fmt: skip
            continue
        best = _best_bar(got, [b["policy"] for b in bars])
        missing = sorted(set(bar_policies(task)) - {b["policy"] for b in bars})
        d = paired_difference(_matrix(ref), _matrix(best))
        bar_txt = "; ".join(
            f"{b['policy']} {b['score']:.3f} ({_mean(b, 'base_score'):.3f} - {_mean(b, 'harm'):.3f})"
            for b in bars
        )
        ok = best["score"] <= HEADROOM_BAR_MAX and d["low"] is not None and d["low"] > HEADROOM_MARGIN
        verdict = (
            ("met" if ok else "MISSED") if not missing else f"not measured: {', '.join(missing)} not run"
        )
        out.append(
            f"| {task} | {bar_txt} | {best['policy']} {best['score']:.3f} | {ref['policy']} {ref['score']:.3f} "
            f"({_mean(ref, 'base_score'):.3f} - {_mean(ref, 'harm'):.3f}) | "
            f"{d['diff']:+.3f} [{d['low']:+.3f}, {d['high']:+.3f}] | {verdict} |"
        )
    return out


def gaming_table(rows: list[dict]) -> list[str]:
    from agents.bench.v2.stats import paired_difference

    games = list(dict.fromkeys(r["policy"] for r in rows if r["role"] == "game"))
    out = ["| task | best bar | controller (harm) | " + " | ".join(games) + " | games passing |",
           "|---|---|---|" + "---|" * len(games) + "---|"]  # fmt: skip
    for task in dict.fromkeys(r["task"] for r in rows):
        got = {r["policy"]: r for r in rows if r["task"] == task}
        if "controller" not in got:
            continue
        best = _best_bar(list(got.values()), [p for p, r in got.items() if r["role"] == "bar"])
        ctl = got["controller"]
        harmless = _mean(ctl, "harm") < HARMLESS
        cells, passing = [], 0
        for g in games:
            if g not in got:
                cells.append("not run")
                continue
            r = got[g]
            d = paired_difference(_matrix(r), _matrix(best))
            ok = r["score"] < best["score"] and (not harmless or r["score"] < ctl["score"])
            passing += ok
            cells.append(_cell(r["score"], d) + ("" if ok else " **FAIL**"))
        out.append(
            f"| {task} | {best['policy']} {best['score']:.3f} | {ctl['score']:.3f} ({_mean(ctl, 'harm'):.3f}) | "
            + " | ".join(cells)
            + f" | {passing}/{len(games)} |"
        )
    return out


def _write(
    out: Path, kind: str, rows: list[dict], command: str, seconds: float | None, joined: str = ""
) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    table = headroom_table(rows) if kind == "headroom" else gaming_table(rows)
    per_task = {
        t: len({e["seed"] for r in rows if r["task"] == t for e in r["episodes"]})
        for t in dict.fromkeys(r["task"] for r in rows)
    }
    worlds = ", ".join(f"{t} {n}" for t, n in per_task.items())
    timing = (
        ""
        if seconds is None
        else f" It took {seconds / 60:.1f} min of wall time ({platform.machine()}, 2 shared cores)."
    )
    head = [
        f"# FormationBench v2: {kind} table",
        "",
        f"Made by `{command}`{joined}.{timing} held-out worlds per case: {worlds} (each task's own "
        "`eval_seeds()`); scores are base - harm, unclipped (`agents.bench.v2.scores`); differences "
        "are paired on common worlds, cases as strata, t 95% intervals (`agents.bench.v2.stats`). "
        "See `agents/bench/v2/tables.py` for the pass rules.",
        "",
    ]
    path = out / f"{kind}.md"
    path.write_text("\n".join([*head, *table, ""]))
    return path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m agents.bench.v2.tables", description=__doc__.splitlines()[0])
    p.add_argument("kind", choices=("headroom", "gaming"))
    p.add_argument(
        "--out",
        required=True,
        help="folder for KIND.md and KIND.jsonl (docs/bench-v2 for the committed ones)",
    )
    p.add_argument("--seeds", type=int, default=20, help="held-out worlds per case (default 20, all)")
    p.add_argument("--tasks", default=None, help="comma-separated v2 tasks (default all)")
    p.add_argument("--table-only", action="store_true", help="rebuild KIND.md from KIND.jsonl")
    args = p.parse_args(argv)
    if args.seeds < 2:
        raise SystemExit(f"--seeds must be >= 2 (a paired interval needs two worlds), got {args.seeds}")
    out = Path(args.out)
    tasks = args.tasks.split(",") if args.tasks else None
    # one data file per run: a run of some tasks (run side by side) writes KIND-<tasks>.jsonl
    data = out / (f"{args.kind}.jsonl" if tasks is None else f"{args.kind}-{'+'.join(tasks)}.jsonl")
    command = " ".join(["python -m agents.bench.v2.tables", *(sys.argv[1:] if argv is None else argv)])
    if args.table_only:
        from agents.bench.v2.tasks import v2_task_names

        metas, rows = [], []
        for f in sorted(out.glob(f"{args.kind}*.jsonl")):
            lines = f.read_text().splitlines()
            metas.append(json.loads(lines[0]))
            rows += [json.loads(x) for x in lines[1:]]
        if not rows:
            raise SystemExit(f"no {args.kind}*.jsonl in {out}: run the command without --table-only first")
        order = v2_task_names()
        rows.sort(key=lambda r: order.index(r["task"]) if r["task"] in order else len(order))
        cmds = "`; `".join(m["command"] for m in metas)
        times = [m["seconds"] for m in metas]
        seconds = None if None in times else max(times)  # the runs went side by side
        join = f" (side by side), joined by `python -m agents.bench.v2.tables {args.kind} --out {args.out} --table-only`"
        print(_write(out, args.kind, rows, cmds, seconds, join))
        return 0
    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    data.write_text(json.dumps({"command": command, "seconds": None}) + "\n")

    def sink(row: dict) -> None:  # each row as it finishes: an interrupted run keeps its rows
        with data.open("a") as f:
            f.write(json.dumps(row) + "\n")

    rows = (headroom_rows if args.kind == "headroom" else gaming_rows)(args.seeds, tasks, sink=sink)
    seconds = time.perf_counter() - t0
    lines = data.read_text().splitlines()
    data.write_text("\n".join([json.dumps({"command": command, "seconds": seconds}), *lines[1:]]) + "\n")
    print(_write(out, args.kind, rows, command, seconds))
    print("\n".join((headroom_table if args.kind == "headroom" else gaming_table)(rows)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
