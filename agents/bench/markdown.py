"""FormationBench's results.md, formatted from the analysis (no number typed in)."""

from __future__ import annotations

from agents.bench.arms import get_arm
from agents.bench.tasks import get_task

__all__ = ["results_markdown", "summary_table"]


def _f(x, digits: int = 3) -> str:
    return "--" if x is None else f"{x:.{digits}f}"


def _k(b) -> str:
    b = int(b)
    return f"{b // 1_000_000}M" if b >= 1_000_000 and b % 1_000_000 == 0 else f"{b // 1000}k" if b >= 1000 else str(b)


def _cell(cell, c=None) -> str:
    if cell is None:
        return "--"
    mark = ""
    if c is not None and cell["low"] > c["high"]:
        mark = " (+)"
    elif c is not None and cell["high"] < c["low"]:
        mark = " (-)"
    return f"{cell['iqm']:.3f} [{cell['low']:.3f}, {cell['high']:.3f}]{mark}; {cell['collisions']:.2f} coll. (n={cell['seeds']})"


def summary_table(analysis, tasks, arms, budgets, at=(200_000, 2_000_000)) -> list[str]:
    """task x arm at the given budgets: score IQM [95% CI] and collision onsets per episode."""
    learners = [a for a in arms if get_arm(a).learns]
    at = list(dict.fromkeys([b for b in at if b in budgets] + [budgets[-1]]))
    head = ["task", "controller"] + [f"{a} @ {_k(b)}" for b in at for a in learners]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for t in tasks:
        row = analysis["tasks"][t]
        c = row["controller"]
        cells = [t, "--" if c is None else f"{c['score']:.3f} [{c['low']:.3f}, {c['high']:.3f}]; {c['collisions']:.2f} coll."]
        for b in at:
            for a in learners:
                cells.append(_cell(row["arms"].get(a, {}).get(str(b)), c))
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _task_table(analysis, tasks) -> list[str]:
    lines = ["| task | scenario | targets (the controller's failure) | layout, and why | score | controller: score [95% CI]; collisions; obstacle contacts; min separation (m) |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for t in tasks:
        task = get_task(t)
        c = analysis["tasks"][t]["controller"]
        ctl = "--" if c is None else (
            f"{c['score']:.3f} [{c['low']:.3f}, {c['high']:.3f}]; {c['collisions']:.2f}; {c['obstacle_contacts']:.2f}; "
            f"{_f(c['min_separation_mean'], 2)} (min {_f(c['min_separation_min'], 2)})"
        )
        lines.append(f"| {t} | `{task.scenario}` | {task.failure} | {task.layout} | {task.score_doc} | {ctl} |")
    return lines


def _aggregate_table(analysis, arms, budgets) -> list[str]:
    learners = [a for a in arms if get_arm(a).learns]
    lines = ["| arm | " + " | ".join(_k(b) for b in budgets) + " |", "|---|" + "---|" * len(budgets)]
    for a in learners:
        agg = analysis["aggregate"].get(a, {})
        cells = [
            f"{agg[str(b)]['iqm']:+.2f} [{agg[str(b)]['low']:+.2f}, {agg[str(b)]['high']:+.2f}] "
            f"({len(agg[str(b)]['tasks'])} tasks x {agg[str(b)]['runs']})" if str(b) in agg else "--"
            for b in budgets
        ]
        lines.append(f"| {a} | " + " | ".join(cells) + " |")
    return lines


def _efficiency_table(analysis, arms) -> list[str]:
    learners = [a for a in arms if get_arm(a).learns]
    head = ["task"] + [f"{a}: > controller at" for a in learners] + [f"{a}: 90% of best final at" for a in learners]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    def when(row, a, key):
        if a not in row:
            return "--"
        return "never" if row[a][key] is None else _k(row[a][key])

    for t, row in analysis["efficiency"].items():
        cells = [t] + [when(row, a, "exceeds_controller_at") for a in learners]
        cells += [when(row, a, "reaches_90pct_best_at") for a in learners]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _safety_table(analysis, tasks, arms, budgets) -> list[str]:
    learners = [a for a in arms if get_arm(a).learns]
    lines = ["| task | arm | " + " | ".join(_k(b) for b in budgets) + " |", "|---|---|" + "---|" * len(budgets)]
    for t in tasks:
        c = analysis["tasks"][t]["controller"]
        if c is not None:
            lines.append(f"| {t} | controller | " + " | ".join([f"{c['collisions']:.2f} / {c['obstacle_contacts']:.2f} / {_f(c['min_separation_min'], 2)}"] * len(budgets)) + " |")
        for a in learners:
            cells = analysis["tasks"][t]["arms"].get(a, {})
            lines.append(f"| {t} | {a} | " + " | ".join(
                f"{cells[str(b)]['collisions']:.2f} / {cells[str(b)]['obstacle_contacts']:.2f} / {_f(cells[str(b)]['min_separation_min'], 2)}"
                if str(b) in cells else "--" for b in budgets) + " |")  # fmt: skip
    return lines


def _cases_table(analysis, task, arms, budgets) -> list[str]:
    row = analysis["tasks"][task]
    c = row["controller"]
    if c is None:
        return []
    learners = [a for a in arms if get_arm(a).learns]
    final = str(budgets[-1])
    names = list(c["cases"])
    lines = ["| case | controller | " + " | ".join(f"{a} @ {_k(final)}" for a in learners) + " |", "|---|---|" + "---|" * len(learners)]
    for n in names:
        cells = [f"{c['cases'][n]:.3f}"]
        for a in learners:
            cell = row["arms"].get(a, {}).get(final)
            cells.append("--" if cell is None else f"{cell['cases'][n]:.3f}")
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    return lines


def _targets_lines(analysis) -> list[str]:
    t = analysis["targets"]
    out = []

    def verdict(d: dict) -> str:
        if not d:
            return "not measured (missing arms or budgets)"
        met = [k for k, v in d.items() if v]
        missed = [k for k, v in d.items() if not v]
        return f"{len(met)}/{len(d)} tasks" + (f"; missed on {', '.join(missed)}" if missed else "")

    out.append(f"- Best RL arm beats the controller's score at the final budget with no more collision onsets: {verdict(t['best_beats_controller_safely'])}.")
    out.append(f"- Residual PPO never below the controller (its interval's top >= the controller's interval's bottom) at any evaluation point: {verdict(t['residual_never_below_controller'])}.")
    q = t["residual_reaches_scratch_final_within_quarter"]
    out.append(f"- Residual PPO reaches scratch PPO's final score within a quarter of the budget: {verdict(q)} (target: at least half of the tasks).")
    out.append(f"- Residual PPO beats scratch PPO at the final budget: {verdict(t['residual_beats_scratch_final'])} (target: trap and corridor).")
    return out


def _seeds(seeds: list[int]) -> str:
    from agents.bench.tasks import HELD_OUT_SEEDS

    span = f"seeds {seeds[0]}..{seeds[-1]}"
    if set(seeds) <= set(HELD_OUT_SEEDS):
        return f"{span} (held out: never used for training or for choosing settings)"
    return f"{span} (not the held-out seeds {HELD_OUT_SEEDS[0]}..{HELD_OUT_SEEDS[-1]}: these choose settings)"


def results_markdown(meta, analysis, tasks, arms, budgets) -> str:
    seeds = ", ".join(str(s) for s in meta["train_seeds"])
    lines = [
        "# FormationBench results",
        "",
        f"Produced by `{meta['command']}` at commit {meta['commit']} ({meta['date']}). Budgets "
        f"{', '.join(_k(b) for b in budgets)} timesteps (robot-steps); training seeds {seeds}; "
        f"{'/'.join(str(n) for n in meta['eval_episodes'])} evaluation episodes per point, {_seeds(meta['eval_seeds'])}. "
        "Scores: IQM over training seeds with a stratified-bootstrap "
        "95% interval (rliable); the controller: mean over its episodes with a t95 interval clipped to "
        "[0, 1] (baselines.stats). (+)/(-): the arm's interval lies wholly above/below the controller's. "
        "n = training seeds in the cell (a partial suite has fewer than asked).",
        "",
        "## Tasks",
        "",
        *_task_table(analysis, tasks),
        "",
        "## Summary (score IQM [95% CI]; collision onsets per episode)",
        "",
        *summary_table(analysis, tasks, arms, budgets),
        "",
        "![learning curves](learning_curves.png)",
        "",
        "## Aggregate over tasks: IQM of the controller-normalised score (score - controller) / (1 - controller)",
        "",
        "0 is the controller, 1 a perfect score; (k tasks x n runs): the tasks the arm has at that "
        "budget, with as many runs as its least-run task (rliable needs a full runs x tasks matrix).",
        "",
        *_aggregate_table(analysis, arms, budgets),
        "",
        "![aggregate](aggregate.png) ![performance profile](performance_profile.png)",
        "",
        "## Sample efficiency (first budget at which the IQM score passes the mark)",
        "",
        *_efficiency_table(analysis, arms),
        "",
        "## Safety at every evaluation point (collision onsets / obstacle contacts per episode / smallest separation in m)",
        "",
        *_safety_table(analysis, tasks, arms, budgets),
        "",
    ]
    if "generalize" in tasks:
        lines += ["## generalize: held-out cases", "", *_cases_table(analysis, "generalize", arms, budgets), ""]
    lines += ["## Targets", "", *_targets_lines(analysis), ""]
    lines += ["## Arms", "", "| arm | settings |", "|---|---|"]
    for a, d in meta["arms"].items():
        lines.append(f"| {a} | " + ", ".join(f"{k}={v}" for k, v in d.items() if k != "name") + " |")
    return "\n".join(lines) + "\n"
