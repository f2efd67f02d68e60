"""FormationBench's report: results.json, results.md and figures from the units on disk.

Works on whatever has been run so far (a partial suite reports how many training seeds each
cell has); ``swarm-env bench --report-only`` rebuilds it without training.
"""

from __future__ import annotations

import datetime as _dt
import json
import subprocess
from collections import defaultdict
from pathlib import Path

import numpy as np

from agents.bench.aggregate import (
    COMPLETE_SEEDS,
    MIN_SEEDS,
    best_arm,
    difference_interval,
    first_budget_at_least,
    first_budget_beating,
    has_interval,
    iqm_interval,
    iqm_interval_ragged,
    normalise,
    verdict,
)
from agents.bench.arms import get_arm, learns, scripted_bars
from agents.bench.markdown import SMOKE_BANNER
from agents.bench.protocol import archive_unit, read_unit_evals, untrainable
from agents.bench.tasks import TASKS
from agents.runs.files import atomic_write_text
from baselines.stats import summarize
from swarm_env.metrics import CONTACT_METRICS

__all__ = ["load_results", "write_report", "analyse", "SMOKE_BANNER", "COMPLETE_SEEDS"]


#: safety metrics kept per evaluation (means over its episodes; None when the env reports none):
#: onsets, contact times and depths (``swarm_env.metrics.CONTACT_METRICS``)
SAFETY_KEYS = CONTACT_METRICS

#: the "safely" targets compare contact *time*; onsets only when an evaluation has no times
SAFETY_PAIRS = (("contact_time", "collisions"), ("obstacle_contact_time", "obstacle_contacts"))


def _mean_key(eps: list[dict], key: str) -> float | None:
    vals = [e[key] for e in eps if e.get(key) is not None]
    return float(np.mean(vals)) if vals else None


def _episode_stats(result: dict) -> dict:
    """Mean score and safety over every episode of every case of one evaluation."""
    eps = [e for c in result["cases"].values() for e in c["episodes"]]
    seps = [e["min_separation"] for e in eps if e.get("min_separation") is not None]
    return {
        "score": float(result["score"]),
        **{k: _mean_key(eps, k) for k in SAFETY_KEYS},
        "min_separation_mean": float(np.mean(seps)) if seps else None,
        "min_separation_min": float(np.min(seps)) if seps else None,
        "episodes": len(eps),
        "cases": {k: float(c["score"]) for k, c in result["cases"].items()},
        "episode_scores": [float(e["score"]) for e in eps],
    }


def load_results(units, runs: str | Path, archive: str | Path | None = None) -> dict:
    """task -> arm -> seed -> budget -> evaluation stats (with the timesteps reached), from each
    unit's run folder or, when that has none, the report folder ``archive``'s copy."""
    data: dict = defaultdict(lambda: defaultdict(dict))
    for unit in units:
        for ev in read_unit_evals(runs, unit, archive):
            stats = _episode_stats(ev)
            stats["timesteps"] = int(ev["timesteps"])
            stats["train_seconds"] = float(ev.get("train_seconds", 0.0))
            for key in ("train_cpu_seconds", "eval_cpu_seconds"):  # absent in runs before they were recorded
                stats[key] = None if ev.get(key) is None else float(ev[key])
            data[unit.task][unit.arm].setdefault(unit.seed, {})[int(ev["budget"])] = stats
    return data


# --------------------------------------------------------------------------- analysis
def _controller(data, task, arm: str = "controller") -> dict | None:
    """The evaluation of a scripted arm (the controller by default): seed 0, budget 0."""
    runs = data[task].get(arm, {})
    return runs.get(0, {}).get(0)


def _cell(data, task, arm, budget, controller: dict | None) -> dict | None:
    """One task x arm x budget over its training seeds: the IQM (its interval from 3 seeds on),
    the difference against the controller (two-level bootstrap) and the mean safety."""
    runs = {s: r[budget] for s, r in sorted(data[task].get(arm, {}).items()) if budget in r}
    if not runs:
        return None
    per_seed = list(runs.values())
    scores = np.array([r["score"] for r in per_seed])
    point, (low, high) = iqm_interval(scores)
    enough = len(per_seed) >= MIN_SEEDS
    lo, hi = (low, high) if enough else (None, None)
    diff = None
    if controller is not None:
        diff = _difference(per_seed, controller["episode_scores"])
    return {
        "iqm": point,
        "low": lo,
        "high": hi,
        "seeds": len(per_seed),
        "seed_ids": list(runs),
        "seed_scores": scores.tolist(),
        "diff": diff,
        "mark": verdict(diff),
        **{k: _mean_or_none([r.get(k) for r in per_seed]) for k in SAFETY_KEYS},
        "min_separation_min": _min_or_none([r["min_separation_min"] for r in per_seed]),
        "timesteps": int(np.mean([r["timesteps"] for r in per_seed])),
        "seed_timesteps": [int(r["timesteps"]) for r in per_seed],
        "seed_train_seconds": [float(r.get("train_seconds", 0.0)) for r in per_seed],
        "cases": {k: float(np.mean([r["cases"][k] for r in per_seed])) for k in per_seed[0]["cases"]},
    }


def _difference(per_seed: list[dict], reference_episodes) -> dict:
    """The seeds' episodes (cut to the fewest any seed has) minus a reference's (the controller's
    or a scripted bar's): ``aggregate.difference_interval``."""
    k = min(len(r["episode_scores"]) for r in per_seed)
    return difference_interval([r["episode_scores"][:k] for r in per_seed], reference_episodes)


def _mean_or_none(values):
    vals = [v for v in values if v is not None]
    return float(np.mean(vals)) if vals else None


def _min_or_none(values):
    vals = [v for v in values if v is not None]
    return float(min(vals)) if vals else None


def _controller_entry(c: dict) -> dict:
    s = summarize(c["episode_scores"], low=0.0, high=1.0)
    keep = ("score", *SAFETY_KEYS, "min_separation_mean", "min_separation_min", "cases", "episode_scores")
    return {**{k: c.get(k) for k in keep}, "low": s.low, "high": s.high, "episodes": c["episodes"]}


def _scripted_entry(
    data, task, bar: str, controller: dict | None, learners, final: int | None
) -> dict | None:
    """A scripted bar (``go_and_stop``) on ``task``: its score and safety as the controller's, the
    paired difference against the controller on the same episodes (mean and t95 interval of the
    per-episode differences), and each learned arm's difference against it at the final budget
    (the two-level bootstrap of ``_cell``, from 3 training seeds)."""
    s = _controller(data, task, bar)
    if s is None:
        return None
    out = _controller_entry(s)
    if controller is not None and len(controller["episode_scores"]) == len(s["episode_scores"]):
        d = summarize(np.subtract(s["episode_scores"], controller["episode_scores"]))
        out["vs_controller"] = {"diff": d.mean, "low": d.low, "high": d.high, "n": d.n}
    out["learners"] = {}
    if final is None:
        return out
    for a in learners:
        runs = [r[final] for r in data[task].get(a, {}).values() if final in r]
        if runs:
            diff = _difference(runs, s["episode_scores"])
            out["learners"][a] = {**diff, "budget": int(final), "mark": verdict(diff)}
    return out


def _analyse(data, tasks, arms, budgets) -> dict:
    learners = [a for a in arms if learns(a)]
    out: dict = {"tasks": {}, "aggregate": {}, "targets": {}}
    controller = {}
    for t in tasks:
        c = _controller(data, t)
        entry: dict = {"controller": None if c is None else _controller_entry(c), "scripted": {}, "arms": {}}
        if c is not None:
            controller[t] = c["score"]
        for bar in scripted_bars(arms):
            e = _scripted_entry(data, t, bar, c, learners, _final_budget(t, budgets))
            if e is not None:
                entry["scripted"][bar] = e
        for a in learners:
            cells = {b: _cell(data, t, a, b, c) for b in budgets}
            entry["arms"][a] = {str(b): v for b, v in cells.items() if v is not None}
        out["tasks"][t] = entry
    out["controller_scores"] = controller
    out["budget_timesteps"] = _budget_timesteps(out["tasks"], learners, budgets)
    out["aggregate"] = _aggregate(data, tasks, learners, budgets, controller)
    out["efficiency"] = _efficiency(out["tasks"], learners, budgets, controller) if budgets else {}
    out["targets"] = _targets(out, tasks, learners, budgets) if budgets else {}
    out["cells"] = _cells_list(data, out["tasks"], tasks, arms, budgets)
    out["cost"] = _cost(data, tasks, arms, budgets)
    out["not_trainable"] = untrainable(tasks, learners)
    out["completeness"] = _completeness(out["tasks"], tasks, learners, budgets, out["not_trainable"])
    return out


def _completeness(rows, tasks, learners, budgets, not_trainable) -> dict:
    """How many of the run's learning cells (every task x learning arm x the task's budgets, but
    the pairs no arm can train) hold fewer than ``COMPLETE_SEEDS`` seeds; a cell not run yet
    counts with 0 (a partial run)."""
    skip = {(d["task"], d["arm"]) for d in not_trainable}
    counts = []
    for t in tasks:
        kept = TASKS[t].budgets_within(tuple(budgets)) if t in TASKS else tuple(budgets)
        for a in learners:
            if (t, a) not in skip:
                counts += [rows[t]["arms"].get(a, {}).get(str(b), {}).get("seeds", 0) for b in kept]
    short = [n for n in counts if n < COMPLETE_SEEDS]
    return {"cells": len(counts), "under_5_seeds": len(short), "complete": bool(counts) and not short,
            "fewest_seeds": min(counts, default=0)}  # fmt: skip


def _final_budget(task: str, budgets: list[int]) -> int | None:
    """The last budget a learning unit of ``task`` trains to (``Task.budgets_within``; a task
    this checkout does not define, read from results, trains to the run's last)."""
    kept = TASKS[task].budgets_within(tuple(budgets)) if task in TASKS else tuple(budgets)
    return max(kept, default=None)


def _cost(data, tasks, arms, budgets) -> dict:
    """CPU seconds per unit (training + every evaluation of it), per task and arm, over the units
    that reached their final budget (``_final_budget``; the controller's is 0) with CPU times
    recorded: the suite's cost on any machine load (wall time depends on
    what else runs)."""
    out: dict = {}
    for t in tasks:
        for a in arms:
            units = []
            cell = data[t].get(a, {})
            final = _final_budget(t, budgets) if learns(a) else 0
            for runs in cell.values():
                if not runs or max(runs) != final:
                    continue  # a unit still training
                evs = list(runs.values())
                train = [e.get("train_cpu_seconds") for e in evs]
                evals = [e.get("eval_cpu_seconds") for e in evs]
                if evs and None not in train and None not in evals:
                    units.append((float(sum(train)), float(sum(evals))))
            if units:
                tr, ev = np.median([u[0] for u in units]), np.median([u[1] for u in units])
                out.setdefault(t, {})[a] = {
                    "units": len(units),
                    "train_cpu_seconds": float(tr),
                    "eval_cpu_seconds": float(ev),
                }
    return out


def _budget_timesteps(rows, learners, budgets) -> dict:
    """budget -> [fewest, most] timesteps actually trained by any run at it (PPO stops at the
    first rollout boundary at or after a budget, so "200k" may be 215,040)."""
    out = {}
    for b in budgets:
        ts = [
            t
            for row in rows.values()
            for a in learners
            for t in row["arms"][a].get(str(b), {}).get("seed_timesteps", [])
        ]
        if ts:
            out[str(b)] = [int(min(ts)), int(max(ts))]
    return out


def _cells_list(data, rows, tasks, arms, budgets) -> list[dict]:
    """results.json's ``cells``: one per task x arm x budget, the training seeds and their scores."""
    cells = []
    for t in tasks:
        scripted = {"controller": rows[t]["controller"], **rows[t].get("scripted", {})}
        for a, c in scripted.items():
            if a in arms and c is not None:
                cells.append(
                    {"task": t, "arm": a, "budget": 0, "timesteps": [0], "seeds": [0], "scores": [c["score"]]}
                )
        for a in [a for a in arms if learns(a)]:
            for b in budgets:
                cell = rows[t]["arms"][a].get(str(b))
                if cell is not None:
                    cells.append({"task": t, "arm": a, "budget": int(b), "timesteps": cell["seed_timesteps"],
                                  "seeds": cell["seed_ids"], "scores": cell["seed_scores"]})  # fmt: skip
    return cells


def _aggregate(data, tasks, learners, budgets, controller) -> dict:
    """IQM of the controller-normalised score over every run of a fixed task set, per arm and budget.

    The task set of an arm's curve is fixed: every task with a controller score < 1 on which the
    arm has run; the curve has a point at each budget every task of the set has a run at (so a
    point never changes the tasks it averages). Every run counts (``iqm_interval_ragged``)."""
    tasks = [t for t in tasks if t in controller and controller[t] < 1.0]
    agg: dict = {}
    for a in learners:
        agg[a] = {}
        task_set = [t for t in tasks if data[t].get(a)]
        for b in budgets:
            cols = {t: [r[b]["score"] for r in data[t][a].values() if b in r] for t in task_set}
            if not task_set or not all(cols.values()):
                continue
            norm = [normalise(np.array(c)[:, None], np.array([controller[t]]))[:, 0] for t, c in cols.items()]
            point, ci = iqm_interval_ragged(norm)
            agg[a][str(b)] = {"iqm": point, "low": None if ci is None else ci[0], "high": None if ci is None else ci[1],
                              "runs": {t: len(c) for t, c in cols.items()}, "tasks": task_set,
                              "normalised": {t: n.tolist() for t, n in zip(cols, norm, strict=True)}}  # fmt: skip
    return agg


def _efficiency(task_rows, learners, budgets, controller) -> dict:
    out: dict[str, dict] = {}
    for t, row in task_rows.items():
        if t not in controller:
            continue
        finals = [
            row["arms"][a][str(budgets[-1])]["iqm"] for a in learners if str(budgets[-1]) in row["arms"][a]
        ]
        best = max(finals) if finals else None
        out[t] = {}
        for a in learners:
            cells = row["arms"][a]
            bs = [b for b in budgets if str(b) in cells]
            if not bs:
                continue
            means = [cells[str(b)]["iqm"] for b in bs]
            diffs = [cells[str(b)]["diff"] for b in bs]
            out[t][a] = {
                "exceeds_controller_at": first_budget_beating(bs, diffs),
                # False while no budget has an interval (3 seeds): "never" would be a verdict
                "decided": any(has_interval(d) for d in diffs),
                "reaches_90pct_best_at": None
                if best is None
                else first_budget_at_least(bs, means, 0.9 * best),
            }
    return out


def _no_less_safe(cell: dict, c: dict) -> tuple[bool, list[str]]:
    """The cell has no more contact time (onsets where times are not measured) than the controller."""
    ok, used = True, []
    for time_key, onset_key in SAFETY_PAIRS:
        key = time_key if cell.get(time_key) is not None and c.get(time_key) is not None else onset_key
        used.append(key)
        ok &= cell.get(key) is not None and c.get(key) is not None and cell[key] <= c[key]
    return bool(ok), used


def _targets(out, tasks, learners, budgets) -> dict:
    final = str(budgets[-1])
    rows = out["tasks"]
    res: dict = {"best_beats_controller_safely": {}, "safe_beaters": {}, "top_arm_beats_controller_safely": {},
                 "residual_never_below_controller": {}, "residual_never_below_controller_strict": {},
                 "residual_90pct_of_scratch_within_quarter": {}, "safety_keys": []}  # fmt: skip
    for t in tasks:
        c = rows[t]["controller"]
        if c is None:
            continue
        cells = {
            a: cell
            for a in learners
            if (cell := rows[t]["arms"][a].get(final)) and has_interval(cell["diff"])
        }
        if not cells:  # a verdict needs a cell with an interval (3 seeds) at the final budget
            continue
        beaters = []
        for a, cell in cells.items():
            if cell["mark"] == "+":
                safe, used = _no_less_safe(cell, c)
                res["safety_keys"] = sorted(set(res["safety_keys"]) | set(used))
                if safe:
                    beaters.append(a)
        # "the best learned arm": any arm that beats the controller with no more contact; the
        # strict reading (the findings' "best at the last budget" itself) is reported beside it
        res["best_beats_controller_safely"][t] = bool(beaters)
        res["safe_beaters"][t] = beaters
        res["top_arm_beats_controller_safely"][t] = best_arm(rows[t]["arms"]) in {(a, final) for a in beaters}
        res_arm = {b: v for b, v in rows[t]["arms"].get("residual", {}).items() if has_interval(v["diff"])}
        if res_arm:
            res["residual_never_below_controller"][t] = all(v["mark"] != "-" for v in res_arm.values())
            res["residual_never_below_controller_strict"][t] = all(
                v["diff"]["low"] >= 0.0 for v in res_arm.values()
            )
        reached = _residual_90pct_quarter(rows[t]["arms"], final)
        if reached is not None:
            res["residual_90pct_of_scratch_within_quarter"][t] = reached
    return res


def _residual_90pct_quarter(arms_rows: dict, final: str) -> bool | None:
    """Residual reaches 90% of scratch PPO's final IQM in at most a quarter of scratch's timesteps."""
    scratch = arms_rows.get("ppo", {}).get(final)
    residual = arms_rows.get("residual", {})
    if not scratch or not residual:
        return None
    limit = scratch["timesteps"] / 4
    return any(v["timesteps"] <= limit and v["iqm"] >= 0.9 * scratch["iqm"] for v in residual.values())


# --------------------------------------------------------------------------- writing
def _git_commit() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _arm_settings(arm: str) -> dict:
    try:
        return get_arm(arm).to_dict()
    except ValueError:
        return {"name": arm}


def analyse(data: dict, tasks: list[str], arms: list[str], budgets: list[int]) -> dict:
    """The statistics of ``data`` (task -> arm -> seed -> budget -> evaluation stats, as
    ``load_results`` gives it): per cell, aggregate, efficiency, targets and results.json's cells."""
    return _analyse(data, list(tasks), list(arms), sorted(int(b) for b in budgets))


def write_report(units, runs: str | Path, out: Path, command: str, smoke: bool | None = None) -> list[Path]:
    """Write results.json, results.md and the figures for ``units`` from ``runs``.

    ``smoke`` (default: ``--quick`` in ``command``) puts ``SMOKE_BANNER`` at the top of
    results.md and ``"smoke": true`` in results.json."""
    tasks = list(dict.fromkeys(u.task for u in units))
    arms = list(dict.fromkeys(u.arm for u in units))
    budgets = sorted({b for u in units if learns(u.arm) for b in u.budgets})
    for unit in units:  # the committed copies of the units' evaluations (``archive_unit``)
        archive_unit(runs, unit, out)
    data = load_results(units, runs, out)
    analysis = _analyse(data, tasks, arms, budgets)
    meta = {
        "command": command,
        "smoke": bool("--quick" in command.split() if smoke is None else smoke),
        "protocol": 1 if all(t in TASKS for t in tasks) else 2,
        "commit": _git_commit(),
        "date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "budgets": budgets,
        "eval_episodes": sorted({len(u.eval_seeds) for u in units}),
        "eval_seeds": sorted({s for u in units for s in u.eval_seeds}),
        "train_seeds": sorted({u.seed for u in units if learns(u.arm)}),
        "arms": {a: _arm_settings(a) for a in arms},
    }
    out.mkdir(parents=True, exist_ok=True)
    written = [atomic_write_text(out / "results.json", json.dumps({"meta": meta, **analysis}, indent=1))]
    from agents.bench.figures import write_figures
    from agents.bench.markdown import results_markdown

    written += write_figures(data, analysis, tasks, arms, budgets, out)
    written.append(
        atomic_write_text(out / "results.md", results_markdown(meta, analysis, tasks, arms, budgets))
    )
    return written
