"""FormationBench v2's summary of a run: every cell against the best scripted bar, paired.

``write_summary(units, runs, out, command)`` writes ``OUT/v2_summary.md`` and
``OUT/v2_summary.json`` beside v1's report files (results.md, results.json, figures, which
``agents.bench.report`` writes for any protocol):

- per task: every scripted bar's score (base - harm), the best bar;
- per learned arm and budget: training seeds n, mean, worst seed, IQM
  (``agents.bench.v2.stats.seed_summary``), and the paired difference to the best bar and to the
  controller on the common evaluation worlds (arm episode minus bar episode, cases as strata, t
  95% over training seeds: ``paired_difference``);
- the aggregate at each arm's last budget: the mean over tasks of the score normalised to the
  task's best scripted bar (0 = the best script, 1 = perfect) and, beside it, normalised to the
  controller.
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from agents.bench.arms import get_arm
from agents.bench.protocol import read_unit_evals
from agents.bench.v2.stats import normalise_to_bar, paired_difference, seed_summary, verdict

__all__ = ["collect", "summarise", "write_summary"]


def _episodes(ev: dict) -> np.ndarray:
    """(cases, worlds) episode scores of one evaluation, cases and seeds in sorted order."""
    cases = sorted(ev["cases"])
    return np.array([[e["score"] for e in sorted(ev["cases"][c]["episodes"], key=lambda e: e["seed"])]
                     for c in cases])  # fmt: skip


def collect(units, runs, archive=None) -> dict:
    """task -> arm -> budget -> seed -> (cases, worlds) episode scores."""
    data: dict = defaultdict(lambda: defaultdict(lambda: defaultdict(dict)))
    for u in units:
        for ev in read_unit_evals(runs, u, archive):
            data[u.task][u.arm][int(ev["budget"])][u.seed] = _episodes(ev)
    return data


def _learns(arm: str) -> bool:
    try:
        return bool(get_arm(arm).learns)
    except ValueError:
        return True


def summarise(data: dict) -> dict:
    out: dict = {"tasks": {}, "aggregate": {}}
    finals: dict = defaultdict(dict)
    for task, arms in data.items():
        bars = {
            a: cells[0][0] for a, cells in arms.items() if not _learns(a) and 0 in cells and 0 in cells[0]
        }
        if not bars:
            continue
        bar_scores = {a: float(m.mean(axis=1).mean()) for a, m in bars.items()}
        best = max(bar_scores, key=lambda a: bar_scores[a])
        ctl = "controller" if "controller" in bars else best
        row: dict = {"bars": bar_scores, "best_bar": best, "arms": {}}
        for arm, cells in arms.items():
            if arm in bars:
                continue
            row["arms"][arm] = {}
            for budget in sorted(cells):
                seeds = sorted(cells[budget])
                mats = np.stack([cells[budget][s] for s in seeds])
                if mats.shape[1:] != bars[best].shape:
                    continue
                per_seed = mats.mean(axis=2).mean(axis=1)
                cell = {**seed_summary(per_seed), "seeds": seeds,
                        "vs_best_bar": paired_difference(mats, bars[best]),
                        "vs_controller": paired_difference(mats, bars[ctl])}  # fmt: skip
                cell["mark"] = verdict(cell["vs_best_bar"])
                row["arms"][arm][str(budget)] = cell
            if row["arms"][arm]:
                last = max(row["arms"][arm], key=int)
                finals[arm][task] = (row["arms"][arm][last]["mean"], bar_scores[best], bar_scores[ctl])
        out["tasks"][task] = row
    for arm, per_task in finals.items():
        s, b, c = (np.array([v[i] for v in per_task.values()]) for i in range(3))
        out["aggregate"][arm] = {
            "tasks": list(per_task),
            "to_best_bar": float(normalise_to_bar(s, b).mean()),
            "to_controller": float(normalise_to_bar(s, c).mean()),
        }
    return out


def _markdown(summary: dict, command: str, smoke: bool) -> str:
    from agents.bench.markdown import SMOKE_BANNER

    lines = [SMOKE_BANNER, ""] if smoke else []
    lines += ["# FormationBench v2: summary", "", f"Made by `{command}`.", ""]
    lines += ["| task | bars (score = base - harm) | best bar |", "|---|---|---|"]
    for t, row in summary["tasks"].items():
        bars = "; ".join(f"{a} {v:.3f}" for a, v in row["bars"].items())
        lines.append(f"| {t} | {bars} | {row['best_bar']} |")
    lines += ["", "| task | arm | budget | n | mean | worst seed | IQM | - best bar [95% t] | - controller [95% t] |",
              "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip

    def d(x):
        lo = "--" if x["low"] is None else f"[{x['low']:+.3f}, {x['high']:+.3f}]"
        return f"{x['diff']:+.3f} {lo}"

    for t, row in summary["tasks"].items():
        for arm, cells in row["arms"].items():
            for b, c in cells.items():
                lines.append(f"| {t} | {arm} | {int(b):,} | {c['n']} | {c['mean']:.3f} | {c['worst']:.3f} | "
                             f"{c['iqm']:.3f} | {d(c['vs_best_bar'])} {c['mark']} | {d(c['vs_controller'])} |")  # fmt: skip
    lines += [
        "",
        "| arm | tasks | normalised to the best bar | normalised to the controller |",
        "|---|---|---|---|",
    ]
    for arm, a in summary["aggregate"].items():
        lines.append(f"| {arm} | {len(a['tasks'])} | {a['to_best_bar']:+.3f} | {a['to_controller']:+.3f} |")
    return "\n".join(lines) + "\n"


def write_summary(units, runs, out, command: str) -> list[Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = summarise(collect(units, runs, out))
    smoke = "--quick" in command.split()
    js, md = out / "v2_summary.json", out / "v2_summary.md"
    js.write_text(json.dumps({"command": command, "smoke": smoke, **summary}, indent=1) + "\n")
    md.write_text(_markdown(summary, command, smoke))
    return [md, js]
