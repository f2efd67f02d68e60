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

from agents.bench.aggregate import first_budget_at_least, iqm_interval, normalise
from agents.bench.arms import get_arm
from agents.bench.protocol import read_evals, unit_dir
from agents.bench.tasks import get_task
from agents.runs.files import atomic_write_text
from baselines.stats import summarize

__all__ = ["load_results", "write_report"]


def _episode_stats(result: dict) -> dict:
    """Mean score and safety over every episode of every case of one evaluation."""
    eps = [e for c in result["cases"].values() for e in c["episodes"]]
    seps = [e["min_separation"] for e in eps if e["min_separation"] is not None]
    return {
        "score": float(result["score"]),
        "collisions": float(np.mean([e["collisions"] for e in eps])),
        "obstacle_contacts": float(np.mean([e["obstacle_contacts"] for e in eps])),
        "min_separation_mean": float(np.mean(seps)) if seps else None,
        "min_separation_min": float(np.min(seps)) if seps else None,
        "episodes": len(eps),
        "cases": {k: float(c["score"]) for k, c in result["cases"].items()},
        "episode_scores": [float(e["score"]) for e in eps],
        "episode_collisions": [float(e["collisions"]) for e in eps],
    }


def load_results(units, runs: str | Path) -> dict:
    """task -> arm -> seed -> budget -> evaluation stats (with the timesteps reached)."""
    data: dict = defaultdict(lambda: defaultdict(dict))
    for unit in units:
        for ev in read_evals(unit_dir(runs, unit)):
            stats = _episode_stats(ev)
            stats["timesteps"] = int(ev["timesteps"])
            stats["train_seconds"] = float(ev.get("train_seconds", 0.0))
            data[unit.task][unit.arm].setdefault(unit.seed, {})[int(ev["budget"])] = stats
    return data


# --------------------------------------------------------------------------- analysis
def _controller(data, task) -> dict | None:
    runs = data[task].get("controller", {})
    return runs.get(0, {}).get(0)


def _cell(data, task, arm, budget) -> dict | None:
    """IQM over training seeds of the score at ``budget`` with its interval, and the mean safety."""
    per_seed = [runs[budget] for runs in data[task].get(arm, {}).values() if budget in runs]
    if not per_seed:
        return None
    scores = np.array([r["score"] for r in per_seed])
    point, (lo, hi) = iqm_interval(scores)
    return {
        "iqm": point,
        "low": lo,
        "high": hi,
        "seeds": len(per_seed),
        "seed_scores": scores.tolist(),
        "collisions": float(np.mean([r["collisions"] for r in per_seed])),
        "obstacle_contacts": float(np.mean([r["obstacle_contacts"] for r in per_seed])),
        "min_separation_min": _min_or_none([r["min_separation_min"] for r in per_seed]),
        "timesteps": int(np.mean([r["timesteps"] for r in per_seed])),
        "cases": {k: float(np.mean([r["cases"][k] for r in per_seed])) for k in per_seed[0]["cases"]},
    }


def _min_or_none(values):
    vals = [v for v in values if v is not None]
    return float(min(vals)) if vals else None


def _analyse(data, tasks, arms, budgets) -> dict:
    learners = [a for a in arms if get_arm(a).learns]
    out: dict = {"tasks": {}, "aggregate": {}, "targets": {}}
    controller = {}
    for t in tasks:
        c = _controller(data, t)
        entry: dict = {"controller": None, "arms": {}}
        if c is not None:
            s = summarize(c["episode_scores"], low=0.0, high=1.0)
            entry["controller"] = {**{k: c[k] for k in ("score", "collisions", "obstacle_contacts",
                                   "min_separation_mean", "min_separation_min", "cases")},
                                   "low": s.low, "high": s.high, "episodes": c["episodes"]}  # fmt: skip
            controller[t] = c["score"]
        for a in learners:
            cells = {b: _cell(data, t, a, b) for b in budgets}
            entry["arms"][a] = {str(b): v for b, v in cells.items() if v is not None}
        out["tasks"][t] = entry
    out["controller_scores"] = controller
    out["aggregate"] = _aggregate(data, tasks, learners, budgets, controller)
    out["efficiency"] = _efficiency(out["tasks"], learners, budgets, controller)
    out["targets"] = _targets(out, tasks, learners, budgets)
    return out


def _aggregate(data, tasks, learners, budgets, controller) -> dict:
    """IQM of the controller-normalised score over (seeds x tasks) per arm and budget.

    rliable needs a full runs x tasks matrix: at each budget an arm is aggregated over the
    tasks it has that budget on (generalize is evaluated at fewer budgets; a partial suite
    may miss some), with as many runs as its least-run task has; both counts are recorded."""
    tasks = [t for t in tasks if t in controller and controller[t] < 1.0]
    agg: dict = {}
    for a in learners:
        agg[a] = {}
        for b in budgets:
            cols = {t: [r[b]["score"] for r in data[t].get(a, {}).values() if b in r] for t in tasks}
            cols = {t: c for t, c in cols.items() if c}
            if not cols:
                continue
            n = min(len(c) for c in cols.values())
            m = np.array([c[:n] for c in cols.values()]).T  # (runs, tasks)
            norm = normalise(m, np.array([controller[t] for t in cols]))
            point, (lo, hi) = iqm_interval(norm)
            agg[a][str(b)] = {"iqm": point, "low": lo, "high": hi, "runs": n, "tasks": list(cols), "normalised": norm.tolist()}
    return agg


def _efficiency(task_rows, learners, budgets, controller) -> dict:
    out = {}
    for t, row in task_rows.items():
        if t not in controller:
            continue
        finals = [row["arms"][a][str(budgets[-1])]["iqm"] for a in learners if str(budgets[-1]) in row["arms"][a]]
        best = max(finals) if finals else None
        out[t] = {}
        for a in learners:
            cells = row["arms"][a]
            bs = [b for b in budgets if str(b) in cells]
            means = [cells[str(b)]["iqm"] for b in bs]
            if not bs:
                continue
            out[t][a] = {
                "exceeds_controller_at": first_budget_at_least(bs, means, controller[t], strict=True),
                "reaches_90pct_best_at": None if best is None else first_budget_at_least(bs, means, 0.9 * best),
            }
    return out


def _targets(out, tasks, learners, budgets) -> dict:
    final = str(budgets[-1])
    rows = out["tasks"]
    res: dict = {"best_beats_controller_safely": {}, "residual_never_below_controller": {},
                 "residual_reaches_scratch_final_within_quarter": {}, "residual_beats_scratch_final": {}}  # fmt: skip
    for t in tasks:
        c = rows[t]["controller"]
        if c is None:
            continue
        best_ok = False
        for a in learners:
            cell = rows[t]["arms"][a].get(final)
            if cell and cell["iqm"] > c["score"] and cell["collisions"] <= c["collisions"]:
                best_ok = True
        res["best_beats_controller_safely"][t] = best_ok
        res_arm = rows[t]["arms"].get("residual", {})
        if res_arm:
            res["residual_never_below_controller"][t] = all(v["high"] >= c["low"] for v in res_arm.values())
        scratch = rows[t]["arms"].get("ppo", {}).get(final)
        if res_arm and scratch:
            quarter = [b for b in budgets if b <= budgets[-1] / 4]
            res["residual_reaches_scratch_final_within_quarter"][t] = any(
                str(b) in res_arm and res_arm[str(b)]["iqm"] >= scratch["iqm"] for b in quarter
            )
            if final in res_arm:
                res["residual_beats_scratch_final"][t] = res_arm[final]["iqm"] > scratch["iqm"]
    return res


# --------------------------------------------------------------------------- writing
def _git_commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def write_report(units, runs: str | Path, out: Path, command: str) -> list[Path]:
    """Write results.json, results.md and the figures for ``units`` from ``runs``."""
    tasks = list(dict.fromkeys(u.task for u in units))
    arms = list(dict.fromkeys(u.arm for u in units))
    budgets = sorted({b for u in units if get_arm(u.arm).learns for b in u.budgets})
    data = load_results(units, runs)
    analysis = _analyse(data, tasks, arms, budgets)
    meta = {
        "command": command,
        "commit": _git_commit(),
        "date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "budgets": budgets,
        "eval_episodes": sorted({len(u.eval_seeds) for u in units}),
        "eval_seeds": sorted({s for u in units for s in u.eval_seeds}),
        "train_seeds": sorted({u.seed for u in units if get_arm(u.arm).learns}),
        "arms": {a: get_arm(a).to_dict() for a in arms},
    }
    out.mkdir(parents=True, exist_ok=True)
    written = [atomic_write_text(out / "results.json", json.dumps({"meta": meta, **analysis}, indent=1))]
    from agents.bench.figures import write_figures
    from agents.bench.markdown import results_markdown

    written += write_figures(data, analysis, tasks, arms, budgets, out)
    written.append(atomic_write_text(out / "results.md", results_markdown(meta, analysis, tasks, arms, budgets)))
    return written


def task_doc(name: str) -> dict:
    t = get_task(name)
    return {"failure": t.failure, "layout": t.layout, "score": t.score_doc, "scenario": t.scenario}
