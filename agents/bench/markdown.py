"""FormationBench's results.md and the README's bench section, formatted from the analysis
(no number typed in).

    from agents.bench.markdown import readme_section
    print(readme_section("docs/bench/results.json"))     # the README's bench section, regenerated

    swarm-env bench --report-only --out docs/bench-v1 --readme-section README.md   # rewrite it in place

The README holds the section between ``<!-- bench-section: PATH/results.json -->`` and
``<!-- /bench-section -->``; ``update_readme`` rewrites what lies between from that results.json
and ``tests/agents/test_readme.py`` checks that the committed README is its output.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from agents.bench.aggregate import COMPLETE_SEEDS, best_arm, has_interval
from agents.bench.tasks import TASKS

__all__ = [
    "results_markdown", "summary_table", "readme_section", "budget_label", "SMOKE_BANNER", "update_readme",
    "readme_section_source", "suite_cpu_hours", "findings_lines", "number",
]  # fmt: skip

#: issue 18 item 6: the default suite's wall time on the cores of the reference machine
COST_TARGET_HOURS = 3.0
REFERENCE_CORES = 2

_SECTION = re.compile(
    r"(<!-- bench-section: (?P<path>[^ ]+) -->\n)(?P<body>.*?)(<!-- /bench-section -->)", re.S
)

#: the first line of every output of ``swarm-env bench --quick``
SMOKE_BANNER = "**Smoke run, not results**: `--quick` trains one task for a few thousand steps to check the pipeline; no number here says anything about the methods."


def _learners(arms) -> list[str]:
    from agents.bench.arms import learns

    return [a for a in arms if learns(a)]


def _bars(analysis, tasks) -> list[str]:
    """The scripted bars (``go_and_stop``) evaluated on any of ``tasks``."""
    return list(dict.fromkeys(b for t in tasks for b in analysis["tasks"][t].get("scripted", {})))


def number(x, digits: int = 3) -> str:
    """``x`` with ``digits`` decimals, or "--" for a missing value."""
    return "--" if x is None else f"{x:.{digits}f}"


def _k(b) -> str:
    b = int(b)
    if b >= 1_000_000:
        return f"{b / 1_000_000:.3g}M"
    return f"{b / 1000:.3g}k" if b >= 1000 else str(b)


def budget_label(analysis: dict, b) -> str:
    """A budget named by the timesteps its runs actually trained (``215k``; a span when runs differ)."""
    span = analysis.get("budget_timesteps", {}).get(str(b))
    if not span:
        return _k(b)
    lo, hi = span
    return _k(lo) if _k(lo) == _k(hi) else f"{_k(lo)}-{_k(hi)}"


def _interval(cell) -> str:
    if cell.get("low") is None:
        return f"{cell['iqm']:.3f}"
    return f"{cell['iqm']:.3f} [{cell['low']:.3f}, {cell['high']:.3f}]"


def _safety(cell) -> str:
    """Contact times (s per robot) when measured, else contact onsets per episode."""
    if cell.get("contact_time") is not None:
        return f"{cell['contact_time']:.2f} s / {number(cell.get('obstacle_contact_time'), 2)} s contact"
    return (
        f"{number(cell.get('collisions'), 2)} coll. / {number(cell.get('obstacle_contacts'), 2)} obst. onsets"
    )


def _cell(cell) -> str:
    if cell is None:
        return "--"
    mark = {"+": " (+)", "-": " (-)"}.get(cell.get("mark", ""), "")
    return f"{_interval(cell)}{mark}; {_safety(cell)} (n={cell['seeds']})"


def _controller_cell(c) -> str:
    return "--" if c is None else f"{c['score']:.3f} [{c['low']:.3f}, {c['high']:.3f}]; {_safety(c)}"


def summary_table(analysis, tasks, arms, budgets, at=(300_000, 2_000_000)) -> list[str]:
    """task x arm at the given budgets: score IQM [95% CI] (+)/(-), contact, n."""
    learners = _learners(arms)
    if not budgets or not learners:
        at = []
    else:
        at = list(dict.fromkeys([b for b in at if b in budgets] + [budgets[-1]]))
    bars = _bars(analysis, tasks)
    head = ["task", "controller", *bars] + [
        f"{a} @ {budget_label(analysis, b)}" for b in at for a in learners
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for t in tasks:
        row = analysis["tasks"][t]
        cells = [t, _controller_cell(row["controller"])]
        cells += [_controller_cell(row.get("scripted", {}).get(b)) for b in bars]
        cells += [_cell(row["arms"].get(a, {}).get(str(b))) for b in at for a in learners]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _task_table(analysis, tasks) -> list[str]:
    lines = ["| task | scenario | targets (the controller's failure) | layout, and why | score | controller: score [95% CI]; contact |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for t in tasks:
        task = TASKS.get(t)
        c = analysis["tasks"][t]["controller"]
        if task is None:
            lines.append(f"| {t} | -- | -- | -- | -- | {_controller_cell(c)} |")
            continue
        lines.append(
            f"| {t} | `{task.scenario}` | {task.failure} | {task.layout} | {task.score_doc} | {_controller_cell(c)} |"
        )
    return lines


def _aggregate_table(analysis, arms, budgets) -> list[str]:
    learners = _learners(arms)
    lines = [
        "| arm | " + " | ".join(budget_label(analysis, b) for b in budgets) + " |",
        "|---|" + "---|" * len(budgets),
    ]

    def fmt(agg: dict) -> str:
        runs = sum(agg["runs"].values())
        ci = "" if agg["low"] is None else f" [{agg['low']:+.2f}, {agg['high']:+.2f}]"
        return f"{agg['iqm']:+.2f}{ci} ({len(agg['tasks'])} tasks, {runs} runs)"

    for a in learners:
        agg = analysis["aggregate"].get(a, {})
        lines.append(
            f"| {a} | " + " | ".join(fmt(agg[str(b)]) if str(b) in agg else "--" for b in budgets) + " |"
        )
    return lines


def _efficiency_table(analysis, arms) -> list[str]:
    learners = _learners(arms)
    head = (
        ["task"]
        + [f"{a}: beats controller from" for a in learners]
        + [f"{a}: 90% of best final at" for a in learners]
    )
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def when(row, a, key, unreached="never"):
        if a not in row:
            return "--"
        return unreached if row[a][key] is None else budget_label(analysis, row[a][key])

    for t, row in analysis["efficiency"].items():
        cells = [t] + [
            when(row, a, "exceeds_controller_at", "never" if row.get(a, {}).get("decided", True) else "n<3")
            for a in learners
        ]
        cells += [when(row, a, "reaches_90pct_best_at") for a in learners]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _safety_table(analysis, tasks, arms, budgets) -> list[str]:
    learners = _learners(arms)
    lines = [
        "| task | arm | " + " | ".join(budget_label(analysis, b) for b in budgets) + " |",
        "|---|---|" + "---|" * len(budgets),
    ]
    for t in tasks:
        scripted = {
            "controller": analysis["tasks"][t]["controller"],
            **analysis["tasks"][t].get("scripted", {}),
        }
        for name, c in scripted.items():
            if c is not None:
                lines.append(f"| {t} | {name} | " + " | ".join([_safety(c)] * len(budgets)) + " |")
        for a in learners:
            cells = analysis["tasks"][t]["arms"].get(a, {})
            lines.append(
                f"| {t} | {a} | "
                + " | ".join(_safety(cells[str(b)]) if str(b) in cells else "--" for b in budgets)
                + " |"
            )
    return lines


def _cases_table(analysis, task, arms, budgets) -> list[str]:
    row = analysis["tasks"][task]
    c = row["controller"]
    if c is None or not budgets:
        return []
    learners = _learners(arms)
    bars = {b: row["scripted"][b] for b in _bars(analysis, [task])}
    final = str(budgets[-1])
    lines = ["| case | controller | " + "".join(f"{b} | " for b in bars)
             + " | ".join(f"{a} @ {budget_label(analysis, final)}" for a in learners) + " |",
             "|---|---|" + "---|" * (len(bars) + len(learners))]  # fmt: skip
    for n in c["cases"]:
        cells = [f"{c['cases'][n]:.3f}"] + [f"{bar['cases'][n]:.3f}" for bar in bars.values()]
        for a in learners:
            cell = row["arms"].get(a, {}).get(final)
            cells.append("--" if cell is None else f"{cell['cases'][n]:.3f}")
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    return lines


def _verdict(d: dict) -> str:
    if not d:
        return "not measured (missing arms, budgets or seeds: an interval needs 3 seeds)"
    missed = [k for k, v in d.items() if not v]
    return f"{len(d) - len(missed)}/{len(d)} tasks" + (f"; missed on {', '.join(missed)}" if missed else "")


def _beaters(t: dict) -> str:
    """Which arms met the safe-beat target per task, and the strict reading's verdict."""
    beaters = t.get("safe_beaters") or {}
    named = "; ".join(f"{task}: {', '.join(arms)}" for task, arms in beaters.items() if arms)
    strict = t.get("top_arm_beats_controller_safely") or {}
    out = f"; met by {named}" if named else ""
    if strict:
        out += f"; by the arm with the highest score itself: {_verdict(strict)}"
    return out


def _targets_lines(analysis) -> list[str]:
    t = analysis["targets"]
    if not t:
        return ["- no learning arm: no target measured."]
    keys = ", ".join(t.get("safety_keys", [])) or "contact"
    return [
        f"- The best learned arm beats the controller (lower bound of the difference > 0) at the final budget with no more {keys}: {_verdict(t['best_beats_controller_safely'])} (target: 6 of 7){_beaters(t)}.",
        f"- Residual PPO never below the controller (no point whose difference interval lies below 0): {_verdict(t['residual_never_below_controller'])}; with the lower bound >= 0 at every point: {_verdict(t['residual_never_below_controller_strict'])}.",
        f"- Residual PPO reaches 90% of scratch PPO's final score in at most a quarter of scratch's timesteps: {_verdict(t['residual_90pct_of_scratch_within_quarter'])} (target: 3 of 7).",
    ]


def _seeds(seeds: list[int]) -> str:
    from agents.bench.tasks import HELD_OUT_SEEDS

    if not seeds:
        return "no evaluation seeds"
    span = f"seeds {seeds[0]}..{seeds[-1]}"
    if set(seeds) <= set(HELD_OUT_SEEDS):
        return f"{span} (held out: never used for training or for choosing settings)"
    return f"{span} (not the held-out seeds {HELD_OUT_SEEDS[0]}..{HELD_OUT_SEEDS[-1]}: these choose settings)"


def _intro(meta, analysis, budgets) -> list[str]:
    seeds = ", ".join(str(s) for s in meta["train_seeds"])
    head = [SMOKE_BANNER, ""] if meta.get("smoke") else []
    return head + [
        "# FormationBench results",
        "",
        f"Produced by `{meta['command']}` at commit {meta['commit']} ({meta['date']}). Budgets named by the "
        f"timesteps (robot-steps) actually trained: {', '.join(budget_label(analysis, b) for b in budgets) or 'none'}; "
        f"training seeds {seeds or 'none'}; "
        f"{'/'.join(str(n) for n in meta['eval_episodes'])} evaluation episodes per point, {_seeds(meta['eval_seeds'])}. "
        "Scores: IQM over training seeds with a stratified-bootstrap 95% interval (rliable), given from 3 seeds on; "
        "the controller: mean over its episodes with a t95 interval clipped to [0, 1]. (+)/(-): the 95% interval "
        "of the difference arm - controller (a two-level bootstrap over training seeds, then their episodes, against "
        "the controller's episodes) lies above/below 0; none below 3 seeds. n = training seeds in the cell. Contact: "
        "seconds per robot touching another robot / an obstacle or wall (onsets where the env reports no times).",
        "",
    ]


def results_markdown(meta, analysis, tasks, arms, budgets) -> str:
    lines = [
        *_intro(meta, analysis, budgets),
        "## Tasks",
        "",
        *_task_table(analysis, tasks),
        "",
        "## Summary (score IQM [95% CI] (+)/(-); contact)",
        "",
        *summary_table(analysis, tasks, arms, budgets),
        "",
        *_not_trainable_lines(analysis),
        "![learning curves](learning_curves.png)",
        "",
        "![learning curves against training wall-clock](learning_curves_wallclock.png)",
        "",
        "## Aggregate over tasks: IQM of the controller-normalised score (score - controller) / (1 - controller)",
        "",
        "0 is the controller, 1 a perfect score. Each arm's curve uses one fixed task set (every task it has "
        "run) and every run of it; a budget some task of the set lacks has no point.",
        "",
        *_aggregate_table(analysis, arms, budgets),
        "",
        "![aggregate](aggregate.png) ![performance profile](performance_profile.png)",
        "",
        "## Sample efficiency (beats the controller: the first budget whose difference's lower bound is above 0)",
        "",
        *_efficiency_table(analysis, arms),
        "",
        "never: no budget's lower bound is above 0; n<3: no budget of the arm has 3 training seeds "
        "yet, so no verdict; 90% of best final: the first budget whose IQM reaches 90% of the best "
        "arm's IQM at the last budget (point estimates).",
        "",
        "## Safety at every evaluation point",
        "",
        *_safety_table(analysis, tasks, arms, budgets),
        "",
    ]
    if "generalize" in tasks:
        lines += [
            "## generalize: held-out cases",
            "",
            *_cases_table(analysis, "generalize", arms, budgets),
            "",
        ]
    cost_target = _cost_target_line(analysis, arms)
    lines += ["## Targets", "", *_targets_lines(analysis), *([cost_target] if cost_target else []), ""]
    lines += ["## What the run says", "", *findings_lines(analysis), ""]
    lines += ["## Cost", "", *_cost_lines(analysis, arms), ""]
    lines += ["## Arms", "", "| arm | settings |", "|---|---|"]
    for a, d in meta["arms"].items():
        lines.append(f"| {a} | " + ", ".join(f"{k}={v}" for k, v in d.items() if k != "name") + " |")
    return "\n".join(lines) + "\n"


def _not_trainable_lines(analysis) -> list[str]:
    """One line per (task, arm) the plan leaves out, with why (``protocol.why_untrainable``)."""
    return [
        f"Not run: {d['arm']} on {d['task']} ({d['reason']})." for d in analysis.get("not_trainable", [])
    ] + ([""] if analysis.get("not_trainable") else [])


def _protocol_flag(meta: dict) -> str:
    """`` --protocol 1`` for a report of FormationBench v1 (its results.json predates the
    ``protocol`` key; ``swarm-env bench`` runs v2 by default)."""
    return " --protocol 1" if int(meta.get("protocol", 1)) == 1 else ""


def readme_section(results: str | Path | dict, link: str = "docs/bench/results.md") -> str:
    """The README's FormationBench section from results.json (a path or the loaded dict): the
    summary table at the final budget, the targets and the command that produced it."""
    res = json.loads(Path(results).read_text()) if not isinstance(results, dict) else results
    meta = res["meta"]
    budgets = [int(b) for b in meta["budgets"]]
    tasks = list(res["tasks"])
    arms = list(meta["arms"])
    lines = [SMOKE_LINE] if meta.get("smoke") else []
    comp = res.get("completeness") or {}
    if comp and not comp.get("complete") and not meta.get("smoke"):
        lines += [f"**Partial run, provisional**: {comp['under_5_seeds']} of {comp['cells']} learning cells have fewer than {COMPLETE_SEEDS} "
                  f"training seeds (fewest {comp['fewest_seeds']}); `--`: not run yet. Rerunning the command resumes it.", ""]  # fmt: skip
    lines += [
        f"Generated from {Path(link).parent.as_posix()}/results.json by `swarm-env bench{_protocol_flag(meta)} --report-only --out "
        f"{Path(link).parent.as_posix()} --readme-section README.md` (the run: "
        f"`{meta['command']}`, commit {meta['commit']}, {meta['date']}); every cell in [{link}]({link}).",
        "",
        *summary_table(res, tasks, arms, budgets, at=()),
        "",
        *_not_trainable_lines(res),
        *_targets_lines(res),
    ]
    return "\n".join(lines) + "\n"


SMOKE_LINE = "**Smoke run, not results** (`--quick`)."


def readme_section_source(readme: str | Path) -> tuple[Path, str]:
    """The results.json the README's bench section names (relative to the README) and the
    section's current text; a README without the markers raises."""
    text = Path(readme).read_text()
    m = _SECTION.search(text)
    if m is None:
        raise ValueError(
            f"{readme} has no '<!-- bench-section: PATH/results.json -->' ... '<!-- /bench-section -->' markers"
        )
    return Path(readme).parent / m.group("path"), m.group("body")


def update_readme(readme: str | Path, results: str | Path | None = None) -> bool:
    """Rewrite the README's bench section from ``results`` (default: the results.json its marker
    names; another path also rewrites the marker). True when the file changed."""
    readme = Path(readme)
    text = readme.read_text()
    source, _ = readme_section_source(readme)
    path = source if results is None else Path(results)
    rel = Path(path).resolve().relative_to(readme.parent.resolve()).as_posix()
    body = readme_section(path, link=str(Path(rel).with_name("results.md").as_posix()))
    new = _SECTION.sub(lambda m: f"<!-- bench-section: {rel} -->\n{body}{m.group(4)}", text, count=1)
    if new != text:
        readme.write_text(new)
    return new != text


def suite_cpu_hours(
    cost: dict, arms: list[str], seeds: int = COMPLETE_SEEDS, parts: tuple[str, ...] = ("train", "eval")
) -> float | None:
    """Projected CPU hours of ``arms`` x every task in ``cost`` x ``seeds`` training seeds (the
    controller once) from results.json's median unit costs; None when a (task, arm) has none.
    ``parts=("eval",)`` counts the evaluations only."""
    from agents.bench.arms import learns

    bad = set(parts) - {"train", "eval"}
    if bad or not parts:
        raise ValueError(f"parts must be a non-empty subset of ('train', 'eval'), got {parts!r}")
    total = 0.0
    for row in cost.values():
        for a in arms:
            if a not in row:
                return None
            c = row[a]
            total += sum(c[f"{p}_cpu_seconds"] for p in parts) * (seeds if learns(a) else 1)
    return total / 3600.0


def _default_suite(arms) -> list[str]:
    from agents.bench.arms import ARMS

    return [a for a in ARMS if a in arms]


def _cost_target_line(analysis, arms) -> str | None:
    """The cost target (issue 18 item 6) against this run's measured unit costs."""
    cost, default = analysis.get("cost") or {}, _default_suite(arms)
    hours = suite_cpu_hours(cost, default) if cost else None
    if hours is None:
        return None
    evals = suite_cpu_hours(cost, default, parts=("eval",)) or 0.0
    wall = hours / REFERENCE_CORES
    verdict = "met" if wall <= COST_TARGET_HOURS else "missed"
    return (
        f"- The default suite ({', '.join(default)}) x {len(cost)} tasks x {COMPLETE_SEEDS} seeds in at most "
        f"{COST_TARGET_HOURS:g} h of wall time on {REFERENCE_CORES} cores: projected {wall:.1f} h from the median unit costs "
        f"(section Cost), {verdict}; evaluation is {100 * evals / hours:.0f}% of it."
    )


def _cost_lines(analysis, arms) -> list[str]:
    cost = analysis.get("cost") or {}
    if not cost:
        return ["No unit with CPU times recorded."]
    lines = [
        "Median CPU seconds per unit (training to the last budget + every evaluation; torch at one thread, so a "
        "unit's CPU time is what it costs on one core whatever the machine's load). \"(units)\" is how many "
        "finished units the median is over: those that recorded their CPU seconds (units run before the field "
        "existed did not).",
        "",
        "| task | " + " | ".join(f"{a}: train + eval (units)" for a in arms) + " |",
        "|---|" + "---|" * len(arms),
    ]
    for t, row in cost.items():
        cells = [
            f"{row[a]['train_cpu_seconds']:.0f} + {row[a]['eval_cpu_seconds']:.0f} ({row[a]['units']})"
            if a in row
            else "--"
            for a in arms
        ]
        lines.append(f"| {t} | " + " | ".join(cells) + " |")
    default = _default_suite(arms)
    for name, chosen in (
        ("the default suite (" + ", ".join(default) + ")", default),
        ("this run's arms", list(arms)),
    ):
        h = suite_cpu_hours(cost, chosen)
        if h is not None:
            lines.append("")
            lines.append(
                f"Projected for {name} x {len(cost)} tasks x {COMPLETE_SEEDS} seeds: {h:.1f} CPU hours, {h / REFERENCE_CORES:.1f} h of wall time on {REFERENCE_CORES} cores (target for the default suite: {COST_TARGET_HOURS:g} h)."
            )
    return lines


def _fmt_diff(cell) -> str:
    d = cell.get("diff")
    if not has_interval(d):
        return f"{cell['iqm']:.3f} (n={cell['seeds']}, no interval)"
    return f"{cell['iqm']:.3f}, difference {d['diff']:+.3f} [{d['low']:+.3f}, {d['high']:+.3f}] (n={cell['seeds']})"


def findings_lines(analysis) -> list[str]:
    """What the run says per task, in words, from the analysis (no number typed in): the best arm
    at the final budget against the controller with its contact, the first budget each arm beats
    the controller, and where the residual helps."""
    rows, eff = analysis["tasks"], analysis.get("efficiency", {})
    comp = analysis.get("completeness") or {}
    lines = []
    if comp and not comp.get("complete"):
        lines += [
            f"**Partial run**: {comp['under_5_seeds']} of {comp['cells']} learning cells have fewer than {COMPLETE_SEEDS} training seeds (fewest: {comp['fewest_seeds']}); every statement below is provisional.",
            "",
        ]
    for t, row in rows.items():
        c, top = row["controller"], best_arm(row["arms"])
        if c is None or top is None:
            continue
        best, final = top
        cell = row["arms"][best][final]
        if not has_interval(cell.get("diff")):
            verdict = "gives no verdict (fewer than 3 seeds) against"
        else:
            verdict = {"+": "beats", "-": "is below"}.get(
                cell.get("mark") or "", "is not distinguishable from"
            )
        beats = [
            f"{a} at {budget_label(analysis, b)}"
            for a, e in eff.get(t, {}).items()
            if (b := e.get("exceeds_controller_at"))
        ]
        if not beats and not any(e.get("decided", True) for e in eff.get(t, {}).values()):
            beats = ["undecided (no budget of any arm has 3 seeds)"]
        res = row["arms"].get("residual", {})
        below = [budget_label(analysis, b) for b, v in res.items() if v.get("mark") == "-"]
        if res and not below and not any(has_interval(v.get("diff")) for v in res.values()):
            below = ["undecided (no budget has 3 seeds)"]
        lines.append(
            f"- **{t}**: the controller scores {c['score']:.3f}. Best at the last budget: {best} "
            f"{_fmt_diff(cell)}, which {verdict} the controller, at {number(cell.get('contact_time'), 2)} s robot contact and "
            f"{number(cell.get('obstacle_contact_time'), 2)} s obstacle contact per robot (controller: {number(c.get('contact_time'), 2)} s, "
            f"{number(c.get('obstacle_contact_time'), 2)} s). First budget beating the controller: {', '.join(beats) or 'none'}. "
            f"Residual below the controller at: {', '.join(below) or 'no point'}."
            + "".join(_bar_words(name, bar, best) for name, bar in row.get("scripted", {}).items())
        )
    return lines or ["No learning cell yet."]


def _bar_words(name: str, bar: dict, best: str) -> str:
    """One sentence on a scripted bar: its score against the controller (paired on the same
    episodes) and the best learned arm against it (two-level bootstrap, from 3 seeds)."""
    vs = bar.get("vs_controller") or {}
    ctl = (
        ""
        if vs.get("low") is None
        else f", {vs['diff']:+.3f} [{vs['low']:+.3f}, {vs['high']:+.3f}] against the controller"
    )
    d = bar.get("learners", {}).get(best)
    if d is None:
        against = f"{best} has no evaluation at the last budget to compare"
    elif d.get("low") is None:
        against = f"{best} differs from it by {d['diff']:+.3f} (n={d['n']}, no verdict below 3 seeds)"
    else:
        word = {"+": "beats it", "-": "is below it"}.get(d["mark"], "is not distinguishable from it")
        against = f"{best} {word}: {d['diff']:+.3f} [{d['low']:+.3f}, {d['high']:+.3f}]"
    return (f" Scripted bar {name} (the controller, then brake once inside): {bar['score']:.3f}{ctl}, "
            f"{number(bar.get('contact_time'), 2)} s robot contact; {against}.")  # fmt: skip
