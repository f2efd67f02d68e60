"""The numbers in docs/speed.md, docs/rllib.md and docs/rllib/README.md, generated from the JSON the benchmarks wrote.

    python benchmarks/doc_tables.py            # rewrite every generated section (`make docs` runs it)
    python benchmarks/doc_tables.py --check    # exit 1 naming each section that differs from its JSON

No number in those pages is typed by hand: each one sits between ``<!-- NAME -->`` and
``<!-- /NAME -->`` and is rendered here (``SECTIONS``) from a JSON file a benchmark wrote with
``--out`` (``docs/speed/*.json``, ``docs/rllib/*.json``); the command that wrote a file is in it
(``"command"``), with the machine's load average before and after the run (``"machine"``:
the project's machine is shared, so the numbers are measured under load and say so).
``tests/test_docs_numbers.py`` fails when a page and its JSON disagree, and when a page has a
number outside its generated sections.

The benchmarks use ``machine_start`` / ``write_result`` (stdlib only; this module imports
nothing else) to record the machine next to their numbers.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------ what the benchmarks record
def machine_start() -> dict:
    """The machine before a benchmark runs: CPU count, load average, date, versions."""
    return {
        "cpus": os.cpu_count(),
        "load_average_start": [round(x, 2) for x in os.getloadavg()],
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "python": platform.python_version(),
    }


def write_result(path: str | os.PathLike, script: str, argv: list[str], started: dict, **payload) -> None:
    """Write a benchmark's result: its command, the machine (load average before and now), ``payload``."""
    machine = {**started, "load_average_end": [round(x, 2) for x in os.getloadavg()]}
    try:
        import numpy

        machine["numpy"] = numpy.__version__
    except ImportError:  # pragma: no cover - every benchmark has numpy
        pass
    command = " ".join(["python", f"benchmarks/{Path(script).name}", *argv])
    record = {"command": command, "machine": machine, **payload}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1) + "\n")
    print(f"wrote {path}")


# ------------------------------------------------------------------------------- formatting
def n0(x: float) -> str:
    """A rate with thousands separators: 31,289."""
    return f"{x:,.0f}"


def g3(x: float) -> str:
    """Three significant digits, thousands separated above 1,000: 0.44, 30.2, 413, 1,313."""
    if abs(x) >= 1000:
        return f"{x:,.0f}"
    return f"{float(f'{x:.3g}'):g}"


def load_note(doc: dict) -> str:
    """The run's date, command and load: "Measured 2026-12-18 ... under load (load average ...)"."""
    m = doc.get("machine") or {  # rllib_throughput.py's older files keep the load in the summary
        "load_average_start": doc["summary"]["load_average_before"],
        "load_average_end": doc["summary"]["load_average_after"],
    }
    start, end = m["load_average_start"], m["load_average_end"]
    when = f" {m['date']}" if "date" in m else ""
    cores = f"{m['cpus']} cores" if "cpus" in m else "the machine"
    return (
        f"Measured{when} by `{doc['command']}` on {cores} shared with other jobs "
        f"(load average {start[0]:.1f} before, {end[0]:.1f} after; 5-minute {end[1]:.1f}): under load, "
        "so absolute rates are lower than on an idle machine."
    )


def _loads(doc: dict) -> str:
    m = doc["machine"]
    return f"{m['load_average_start'][0]:.1f} before, {m['load_average_end'][0]:.1f} after"


def table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _load(name: str) -> dict:
    return json.loads((ROOT / name).read_text())


# ------------------------------------------------------------------------- docs/speed.md
def speed_evaluate() -> str:
    doc = _load("docs/speed/evaluate_speed.json")
    rows = [[a["arm"], f"{a['seconds']:.2f}", f"{a['ms_per_step']:.2f}"] for a in doc["arms"]]
    return "\n".join([
        load_note(doc), "",
        f"Scenario `{doc['scenario']}`, {doc['seeds']} seeds from {doc['seed_start']:,}, {doc['horizon']:,} steps:", "",
        table(["arm", "seconds", "ms/step"], rows), "",
        f"Policy / controller: **{doc['ratio']:.2f}** (target <= 1.5: {'met' if doc['ratio'] <= 1.5 else 'missed'}); "
        f"with the model load ({doc['load_seconds']:.2f} s, once per command) {doc['ratio_with_load']:.2f}.",
    ])  # fmt: skip


def speed_core() -> str:
    doc = _load("docs/speed/core.json")
    rows = []
    for r in doc["rows"]:
        target = (
            ""
            if r["target"] is None
            else f">= {n0(r['target'])} ({'met' if r['rate'] >= r['target'] else 'missed'})"
        )
        rows.append(
            [str(r["E"]), n0(r["rate"]), n0(r["reference"]), f"{r['rate'] / r['reference']:.2f}", target]
        )
    return "\n".join(
        [load_note(doc), "", table(["E", "robot-steps/s", "reference", "ratio", "target"], rows)]
    )


def _env_rows(doc: dict) -> list[list[str]]:
    rows = []
    for r in doc["rows"]:
        peers = [n0(r[k]) if r.get(k) is not None else "-" for k in ("spread", "formation")]
        rows.append(
            [str(r["N"]), n0(r["api"]), n0(r["api"] * r["N"]), n0(r["vec64"]), n0(r["vec1024"]), *peers]
        )
    return rows


def speed_env() -> str:
    doc = _load("docs/speed/env.json")
    header = ["N", "PettingZoo API env-steps/s", "agent-steps/s", "vector E = 64 agent-steps/s",
              "E = 1024 agent-steps/s", "mpe2 simple_spread env-steps/s", "mpe2 simple_formation env-steps/s"]  # fmt: skip
    out = [load_note(doc), f"Peers: {doc.get('peers') or 'not installed (columns empty)'}.", "",
           table(header, _env_rows(doc))]  # fmt: skip
    by_n = {r["N"]: r for r in doc["rows"]}
    if 30 in by_n:
        r = by_n[30]
        verdict = "met" if r["api"] >= 1000 else "missed in this run"
        ratio = f", {r['api'] / r['spread']:.1f}x mpe2's simple_spread" if r.get("spread") else ""
        out += [
            "",
            f"At N = 30 the PettingZoo API gives {n0(r['api'])} env-steps/s{ratio} (target >= 1,000: {verdict}).",
        ]
    return "\n".join(out)


def speed_env_grid() -> str:
    exact, grid = _load("docs/speed/env_exact30.json"), _load("docs/speed/env_grid30.json")
    rows = []
    for label, doc in (("exact", exact), ("grid", grid)):
        (r,) = [r for r in doc["rows"] if r["N"] == 30]
        rows.append([label, n0(r["api"]), n0(r["vec64"]), n0(r["vec1024"])])
    (g,) = [r for r in grid["rows"] if r["N"] == 30]
    targets = (
        f"Targets: 300,000 agent-steps/s at E = 1024 ({'met' if g['vec1024'] >= 300_000 else 'missed'}), "
        f"2,500 env-steps/s through the API ({'met' if g['api'] >= 2500 else '**missed**'})."
    )
    return "\n".join([
        load_note(exact) + f" Then `{grid['command']}` (load average {_loads(grid)}).", "",
        table(["contour_forces", "PettingZoo API env-steps/s", "vector E = 64 agent-steps/s",
               "E = 1024 agent-steps/s"], rows),
        "", targets,
    ])  # fmt: skip


def speed_sb3() -> str:
    doc = _load("docs/speed/sb3_throughput.json")
    s = doc["settings"]
    text = (
        f"SB3 PPO, MLP (64, 64), n_steps 128, torch 1 thread: {n0(doc['swarm'])} timesteps/s through "
        f"`SwarmVecEnv` (E = {s['worlds']}, N = {s['robots']}, {doc['swarm_slots']} slots; the env alone "
        f"{n0(doc['env_only'])} robot-steps/s)"
    )
    if doc.get("mpe") is not None:
        text += (
            f" against {n0(doc['mpe'])} on mpe2 simple_spread through SuperSuit (N = 3, {doc['mpe_slots']} slots) "
            f"in the same run: {doc['swarm'] / doc['mpe']:.1f}x."
        )
    else:
        text += "; the mpe2 / SuperSuit row was skipped (not installed)."
    return load_note(doc) + "\n\n" + text


def contour_error() -> str:
    doc = _load("docs/speed/contour_field.json")
    rows = []
    for r in doc["error"]:
        zones = ("far", "near", "corners")
        limited = max(r[f"{z} limited"] for z in zones)
        rows.append([r["shape"], str(r["K"]), f"{r['build s']:.1f}", *[f"{r[f'{z} err/bound']:.2f}" for z in zones],
                     f"{limited:.1e}", " / ".join(f"{r[f'{z} served']:.2f}" for z in zones)])  # fmt: skip
    header = ["shape", "K", "build s (both tables)", "far (4 R) err/bound", "near (10 m) err/bound",
              "corners (15 m) err/bound", "max limited", "served far / near / corners"]  # fmt: skip
    return "\n".join([load_note(doc), "", table(header, rows)])


def contour_step() -> str:
    doc = _load("docs/speed/contour_field.json")
    rows = [
        [str(r["E"]), str(r["N"]), g3(r["exact ms"]), g3(r["grid ms"]), f"{r['speed-up']:.2g}x"]
        for r in doc["step"]
    ]
    d = doc["deformation"]
    return "\n".join([
        table(["E", "N", "exact ms", "grid ms", "speed-up"], rows), "",
        f"A deformed contour (the channel at a = 0.7): re-tabulating its two fields costs {d['re-tabulate s']:.2g} s, "
        f"{n0(d['steps/re-tab'])} exact steps of that world ({d['exact step ms']:.2g} ms each), so deformed (and "
        "per-episode rescaled) contours use the exact sum.",
    ])  # fmt: skip


def speed_scale() -> str:
    doc = _load("docs/speed/scale.json")
    cells: dict[tuple[int, str], dict] = {}
    for r in doc["rows"]:
        cells.setdefault((r["n"], r["pairs"]), {})[r["contour"]] = r
    rows = []
    for (n, pairs), by in cells.items():
        row = [f"{n:,}", pairs]
        for contour in ("exact", "grid"):
            r = by.get(contour)
            if r is None or r["status"] != "ok":
                row += [r["status"] if r else "-", "", ""] + ([""] if contour == "grid" else [])
                continue
            row += [g3(r["ms"]), g3(1e3 / r["ms"])] + ([n0(n * 1e3 / r["ms"])] if contour == "grid" else [])
            row.append(f"{r['rss']:.0f} MB")
        rows.append(row)
    header = ["N", "pairs", "exact ms/step", "exact steps/s", "exact peak RSS", "grid ms/step", "grid steps/s",
              "grid robot-steps/s", "grid peak RSS"]  # fmt: skip
    out = [load_note(doc), "", table(header, rows)]
    best = {}
    for (n, pairs), by in cells.items():
        for contour, r in by.items():
            if pairs == "cells" and r["status"] == "ok":
                best[(n, contour)] = r
    lines = []
    for n, rate_min in ((10_000, 10), (1000, 100)):
        for contour in ("grid", "exact"):
            r = best.get((n, contour))
            if r:
                rate = 1e3 / r["ms"]
                verdict = "met" if rate >= rate_min and (n < 10_000 or r["rss"] <= 1536) else "missed"
                lines.append(
                    f"N = {n:,} {contour}: {g3(rate)} steps/s, peak RSS {r['rss']:.0f} MB (target {rate_min} steps/s: {verdict})"
                )
    if lines:
        out += ["", "Targets, cell list: " + "; ".join(lines) + "."]
    return "\n".join(out)


# ------------------------------------------------------------------------- docs/rllib.md
def _cases(doc: dict) -> dict[str, dict]:
    return {c["case"]: c for c in doc["cases"]}


def rllib_throughput_summary() -> str:
    doc = _load("docs/rllib/throughput.json")
    s, c = doc["summary"], _cases(doc)
    one, two = c["rllib pettingzoo, 1 env runner"], c["rllib pettingzoo, 2 env runners"]
    sb3 = c["sb3 SwarmVecEnv (E=8, 240 slots)"]
    env_us = 1e6 / doc["env_alone"]["pettingzoo_env_robot_steps_per_s"]
    two_vs_one = s["two_vs_one_runner_sampling"]
    return "\n".join([
        load_note(doc), "",
        f"- One RLlib env runner samples {n0(one['sampling_robot_steps_per_s'])} robot-steps/s "
        f"({n0(one['sampling_env_steps_per_s'])} env-steps/s), two {n0(two['sampling_robot_steps_per_s'])}: "
        f"**x{two_vs_one:.2f}, {'meeting' if two_vs_one >= 1.6 else 'short of'} the 1.6x target** (the two runners "
        f"got {s['cores_used_by_2_runners']:.2f} cores together; from their CPU time, two runners with a core "
        f"each would sample x{s['two_vs_one_runner_cpu_bound_estimate']:.2f} of one -- an estimate).",
        f"- {_overhead(s['rllib_overhead_us_per_robot_step'], env_us)}; SB3 through the batched SwarmVecEnv samples {s['sb3_vs_rllib_1_runner_sampling']:.1f}x "
        f"faster ({n0(sb3['sampling_robot_steps_per_s'])} robot-steps/s) and trains "
        f"{sb3['training_robot_steps_per_s'] / one['training_robot_steps_per_s']:.1f}x faster "
        f"({n0(sb3['training_robot_steps_per_s'])} vs {n0(one['training_robot_steps_per_s'])}).",
        f"- A MultiAgentEnv straight over the batched core (`--adapter core`) samples "
        f"x{s['core_vs_pettingzoo_adapter_sampling']:.2f} of RLlib's `ParallelPettingZooEnv`"
        + (", which stays the default: the per-robot dict bookkeeping is RLlib's."
           if s["core_vs_pettingzoo_adapter_sampling"] < 1.1 else " in this run."),
    ])  # fmt: skip


def _overhead(us: float, env_us: float) -> str:
    """RLlib's CPU per robot-step over the env's, or why this run could not separate it."""
    if us > 0:
        return f"RLlib costs about {us:.0f} us per robot-step on top of the env's {env_us:.0f} us"
    return (
        f"RLlib's share per robot-step is not separable in this run: the env alone, timed after RLlib under a "
        f"heavier load, took {env_us:.0f} us per robot-step, more than an env runner's whole step"
    )


def rllib_throughput_table() -> str:
    doc = _load("docs/rllib/throughput.json")
    names = {
        "rllib pettingzoo, 1 env runner": "RLlib, PettingZoo wrapper, 1 env runner",
        "rllib core, 1 env runner": "RLlib, MultiAgentEnv over the core, 1 env runner",
        "rllib pettingzoo, 2 env runners": "RLlib, PettingZoo wrapper, 2 env runners",
        "rllib core, 2 env runners": "RLlib, MultiAgentEnv over the core, 2 env runners",
        "sb3 SwarmVecEnv (E=8, 240 slots)": "SB3 PPO through SwarmVecEnv (E = 8, 240 slots)",
    }
    rows = []
    for case in doc["cases"]:
        cores = case.get("cores_used_while_sampling")
        per_cpu = case.get("robot_steps_per_runner_cpu_second")
        rows.append([names.get(case["case"], case["case"]), n0(case["sampling_robot_steps_per_s"]),
                     n0(case["training_robot_steps_per_s"]), "" if cores is None else f"{cores:.2f}",
                     "" if per_cpu is None else n0(per_cpu)])  # fmt: skip
    header = ["case", "sampling robot-steps/s", "training robot-steps/s", "cores the runners got",
              "robot-steps per runner CPU-second"]  # fmt: skip
    env = doc["env_alone"]
    return "\n".join([
        load_note(doc), "", table(header, rows), "",
        f"The env alone: the PettingZoo env {n0(env['pettingzoo_env_robot_steps_per_s'])} robot-steps/s with random "
        f"actions, SwarmVecEnv (E = 8) {n0(env['swarmvecenv_E8_robot_steps_per_s'])}.",
    ])  # fmt: skip


def _chatter_row(doc: dict, timesteps_min: int) -> dict:
    return min((r for r in doc["rows"] if r["timesteps"] >= timesteps_min), key=lambda r: r["timesteps"])


def rllib_throughput_quiet() -> str:
    doc = _load("docs/rllib/throughput_2.json")
    s, c = doc["summary"], _cases(doc)
    one, two = c["rllib pettingzoo, 1 env runner"], c["rllib pettingzoo, 2 env runners"]
    return (
        f"  load average {s['load_average_before'][0]:.1f} before, {s['load_average_after'][0]:.1f} after: the two "
        f"runners got {s['cores_used_by_2_runners']:.2f} cores and sampled x{s['two_vs_one_runner_sampling']:.2f} of "
        f"one runner ({n0(two['sampling_robot_steps_per_s'])} vs {n0(one['sampling_robot_steps_per_s'])} robot-steps/s); "
        f"per CPU-second each of two concurrent runners sampled {n0(two['robot_steps_per_runner_cpu_second'])} "
        f"robot-steps against {n0(one['robot_steps_per_runner_cpu_second'])} for one alone "
        f"(x{s['two_vs_one_runner_cpu_bound_estimate']:.2f} estimated with a core each)."
    )


def rllib_chatter(link: str = "rllib/") -> str:
    doc, probe = _load("docs/rllib/chatter.json"), _load("docs/rllib/chatter_sb3_loss.json")
    rows = doc["rows"]
    pairs = ", ".join(f"{r['rllib_mean']:.3f} vs {r['sb3_iqm']:.3f} at {n0(r['timesteps'])}" for r in rows)
    missed = [r for r in rows if max(r["rllib_seed_scores"]) < min(r["sb3_seed_scores"])]
    first_missed = (
        "at " + ", ".join(n0(r["timesteps"]) for r in missed) + " timesteps" if missed else "at no budget"
    )
    p = probe["rows"][-1]
    return "\n".join([
        f"From `{doc['command']}` ([chatter.md]({link}chatter.md); {len(rows[0]['rllib_seed_scores'])} RLlib "
        f"training seeds, FormationBench's evaluation on {len(doc['eval_seeds'])} held-out seeds; the controller "
        f"scores {doc['controller_score']:.3f}). RLlib mean vs the SB3 arm's IQM: {pairs}.",
        f"Every RLlib seed below every SB3 seed: {first_missed}. RLlib has no reward normalisation and no critic "
        "warm-up (the SB3 arm has both), and which of these causes the gap was not measured; SB3's value "
        f"coefficient and gradient clipping (0.5, 0.5), tried on one seed (`{probe['command']}`), scored "
        f"{p['rllib_mean']:.3f} at {n0(p['timesteps'])} (without them {_chatter_row(doc, p['timesteps'])['rllib_seed_scores'][0]:.3f}), "
        "so RLlib's defaults stay.",
    ])  # fmt: skip


TARGET_FILES = (
    "docs/speed/targets_api.json",
    "docs/speed/targets_vector.json",
    "docs/speed/targets_eval.json",
)
_TARGET_WHAT = {
    "api3": "PettingZoo API, N = 3, env-steps/s",
    "api30": "PettingZoo API, N = 30, env-steps/s",
    "chatter": "vector bench_chatter E = 1024, agent-steps/s",
    "chatter_blind": "the same, observe_controller=False",
    "swarm": "swarm N = 10,000, residual zero, steps/s",
    "bench_eval": "bench evaluation (chatter, 1 seed), CPU s",
    "bench_eval_blind": "the same, observe_controller=False",
    "bench_eval_residual": "the same, residual=True",
}


def _target_cell(r: dict) -> str:
    verdict = {True: "met", False: "missed", None: "n/a"}[r.get("met")]
    if r["target_unit"] == "x mpe2":
        got = (
            f"{r['vs_mpe2']:.2f}x mpe2 (main {r['reference_vs_mpe2']:.2f}x)" if "vs_mpe2" in r else "no mpe2"
        )
        return f">= {g3(r['target'])}x mpe2: {got}, {verdict}"
    if r["target_unit"] == "x reference CPU s":
        return f"<= {g3(r['target'])}x main's CPU s: {r['vs_reference']:.2f}x, {verdict}"
    return f">= {n0(r['target'])}: {verdict}"


def speed_targets() -> str:
    out = []
    for name in TARGET_FILES:
        doc = _load(name)
        rows = []
        for r in doc["rows"]:
            m = r["median"]
            figures = r.get("cpu_seconds", m)
            rows.append([
                _TARGET_WHAT[r["probe"]],
                g3(figures["this"]),
                g3(figures["reference"]) if "reference" in figures else "-",
                g3(figures["mpe2"]) if "mpe2" in figures else "-",
                f"{r['vs_reference']:.2f}" if "vs_reference" in r else "-",
                _target_cell(r),
            ])  # fmt: skip
        out += [
            load_note(doc),
            f"Medians of {doc['rounds']} interleaved rounds{' (--quick)' if doc['quick'] else ''}.",
            "",
            table(["what", "this", "main", "mpe2", "this / main", "target"], rows),
            "",
        ]
    return "\n".join(out[:-1])


@dataclass(frozen=True)
class Section:
    """One generated section: the page, its marker name, the JSON files it is rendered from."""

    doc: str
    name: str
    sources: tuple[str, ...]
    render: Callable[[], str]


SECTIONS: tuple[Section, ...] = (
    Section("docs/speed.md", "speed-evaluate", ("docs/speed/evaluate_speed.json",), speed_evaluate),
    Section("docs/speed.md", "speed-core", ("docs/speed/core.json",), speed_core),
    Section("docs/speed.md", "speed-env", ("docs/speed/env.json",), speed_env),
    Section("docs/speed.md", "speed-env-grid", ("docs/speed/env_exact30.json", "docs/speed/env_grid30.json"), speed_env_grid),
    Section("docs/speed.md", "speed-sb3", ("docs/speed/sb3_throughput.json",), speed_sb3),
    Section("docs/speed.md", "contour-error", ("docs/speed/contour_field.json",), contour_error),
    Section("docs/speed.md", "contour-step", ("docs/speed/contour_field.json",), contour_step),
    Section("docs/speed.md", "speed-scale", ("docs/speed/scale.json",), speed_scale),
    Section("docs/speed.md", "speed-targets", TARGET_FILES, speed_targets),
    Section("docs/rllib.md", "rllib-throughput", ("docs/rllib/throughput.json",), rllib_throughput_summary),
    Section("docs/rllib.md", "rllib-chatter", ("docs/rllib/chatter.json", "docs/rllib/chatter_sb3_loss.json"), rllib_chatter),
    Section("docs/rllib/README.md", "rllib-chatter-readme", ("docs/rllib/chatter.json", "docs/rllib/chatter_sb3_loss.json"),
            lambda: rllib_chatter(link="")),
    Section("docs/rllib/README.md", "rllib-throughput-table", ("docs/rllib/throughput.json",), rllib_throughput_table),
    Section("docs/rllib/README.md", "rllib-throughput-quiet", ("docs/rllib/throughput_2.json",), rllib_throughput_quiet),
)  # fmt: skip


def section_text(doc_text: str, name: str) -> str | None:
    """The text between ``<!-- name -->`` and ``<!-- /name -->`` (None if the markers are missing)."""
    found = re.findall(rf"<!-- {re.escape(name)} -->\n(.*?)<!-- /{re.escape(name)} -->", doc_text, flags=re.S)
    return found[0].removesuffix("\n") if len(found) == 1 else None


def replace_section(doc_text: str, name: str, body: str) -> str:
    if section_text(doc_text, name) is None:
        raise ValueError(f"no single '<!-- {name} -->' ... '<!-- /{name} -->' section")
    pattern = rf"(<!-- {re.escape(name)} -->\n).*?(<!-- /{re.escape(name)} -->)"
    return re.sub(pattern, lambda m: m.group(1) + body + "\n" + m.group(2), doc_text, count=1, flags=re.S)


def stale_sections() -> list[str]:
    """The sections whose page text differs from what their JSON renders to."""
    stale = []
    for s in SECTIONS:
        if section_text((ROOT / s.doc).read_text(), s.name) != s.render():
            stale.append(f"{s.doc}: {s.name} (from {', '.join(s.sources)})")
    return stale


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if a page differs from its JSON")
    args = parser.parse_args(argv)
    if args.check:
        stale = stale_sections()
        for line in stale:
            print(f"stale: {line}; run `make docs` (python benchmarks/doc_tables.py)", file=sys.stderr)
        return 1 if stale else 0
    for doc in dict.fromkeys(s.doc for s in SECTIONS):
        path = ROOT / doc
        text = path.read_text()
        for s in SECTIONS:
            if s.doc == doc:
                text = replace_section(text, s.name, s.render())
        path.write_text(text)
        print(f"wrote {doc}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
