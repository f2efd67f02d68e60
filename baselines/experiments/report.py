"""The results table and results.md of ``swarm-env reproduce``."""

from __future__ import annotations

import textwrap

from baselines.experiments.common import FIRST_SEED, TAIL_SECONDS

__all__ = ["results_table", "results_markdown", "terminal_table"]


def _fmt(stat: dict, digits: int = 2, integer: bool = False) -> str:
    """ "mean ± std" (std with ddof = 1); the mean alone for one run or, for a count, no spread."""
    if stat["mean"] is None:
        return "--"
    if stat["std"] is None or (integer and stat["std"] == 0):
        return f"{stat['mean']:.{0 if integer else digits}f}"
    return f"{stat['mean']:.{digits}f} ± {stat['std']:.{digits}f}"


def results_table(rows: list[dict]) -> str:
    """The markdown table of the standard metrics (mean ± std over seeds) and case numbers."""
    head = (
        f"| case | variant | runs | inside, last {TAIL_SECONDS:.0f} s | inside at end | all inside (runs, mean t) | "
        "collisions | min sep (m) | obstacle contacts | uniformity | case-specific |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for r in rows:
        st = r["stats"]
        t_all = st["all_inside_time"]
        all_in = f"{t_all['n']}/{t_all['of']}" + (f", {t_all['mean']:.1f} s" if t_all["n"] else "")
        lines.append(
            f"| {r['case']} | {r['variant']} | {r['runs']} | {_fmt(st['inside_fraction_tail'], 3)} | "
            f"{_fmt(st['inside_fraction'], 3)} | {all_in} | {_fmt(st['collisions'], 1, True)} | "
            f"{_fmt(st['min_separation'], 2)} | {_fmt(st['obstacle_contacts'], 1, True)} | "
            f"{_fmt(st['uniformity'], 2)} | {r['extra_text']} |"
        )
    return head + "\n".join(lines) + "\n"


def terminal_table(rows: list[dict], width: int = 100) -> str:
    """The standard metrics for a terminal: one aligned line per run (mean ± std over seeds),
    the case-specific numbers wrapped below it, no line longer than ``width``."""
    head = (
        f"{'case':<13} {'variant':<22} {'runs':>4} {'inside tail':>13} {'inside end':>13} "
        f"{'collisions':>11} {'min sep m':>11}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        st = r["stats"]
        lines.append(
            f"{str(r['case'])[:13]:<13} {str(r['variant'])[:22]:<22} {r['runs']:>4} "
            f"{_fmt(st['inside_fraction_tail'], 3):>13} {_fmt(st['inside_fraction'], 3):>13} "
            f"{_fmt(st['collisions'], 1, True):>11} {_fmt(st['min_separation'], 2):>11}"
        )
        if r.get("extra_text"):
            lines.extend(
                textwrap.wrap(str(r["extra_text"]), width, initial_indent="    ", subsequent_indent="    ")
            )
    return "\n".join(lines) + "\n"


def results_markdown(report: dict, collision_distance: float, contact_distance: float) -> str:
    """results.md: the command, settings, the table, the notes and the figures."""
    s = report["settings"]
    lines = [
        "# Reproducing Qin et al. 2013 (docs/model.md section 8)",
        "",
        f"Produced by `{report['command']}` in {report['runtime_s']:.0f} s ({report['jobs']} worker processes).",
        "",
        f"Seeds per run: {s['seeds']} (world i seeded {FIRST_SEED} + i; the obstacle cases start from a fixed "
        f"line, so one run each). Horizons (s): convergence {s['convergence_horizon']:.0f}, transition "
        f"{s['transition_horizon']:.0f}, obstacles {s['obstacles_horizon']:.0f}, moving "
        f"{s['moving_horizon']:.0f}, channel {s['channel_horizon']:.0f}."
        + (" **Quick run: short horizons, not results.**" if s["quick"] else ""),
        "",
        f'Table: mean ± std over seeds (sample std, ddof = 1, from `baselines.stats`; a single run shows its value). "inside, last {TAIL_SECONDS:.0f} s" is the mean fraction of robots inside '
        f'the target over the last {TAIL_SECONDS:.0f} s of the horizon; "all inside" counts the runs in which every '
        "robot was inside at some instant and the mean first such time; collisions are onsets of two robots "
        f"closer than {collision_distance:g} m; min sep is the closest two robots came, from t = 0 (so often the "
        f"random start); obstacle contacts are onsets of a robot within {contact_distance:g} m of (or inside) an "
        "obstacle or wall; uniformity is the coefficient of variation of the nearest-neighbour distances inside "
        "(lower is more even).",
        "",
        results_table(report["rows"]),
        "## Paper vs. ours",
        "",
    ]
    lines += [f"- {n}" for n in report["notes"]]
    lines += ["", "## Figures", ""]
    lines += [f"- [{f}]({f})" for f in report["figures"]]
    return "\n".join(lines) + "\n"
