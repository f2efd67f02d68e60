"""Residual PPO on top of the paper's controller vs PPO from scratch vs the controller alone.

    python benchmarks/residual.py                       # 30 minutes of training in all
    python benchmarks/residual.py --minutes 1 --eval-freq 250000 --eval-worlds 1   # smoke run
    python benchmarks/residual.py --timesteps 5000000   # a fixed budget per arm instead

The case: convergence, square of circumradius R = 50 m, N = 30 robots (m = 3 kg), modified
attraction (eq. 45), paper repulsion (eq. 9): an independent implementation of the same
specification (docs/model.md section 8) measured that the controller keeps only about 58-66%
of the robots inside over the last 50 s here, because the boundary repulsion vanishes at the
contour and robots ride it. A residual policy sees everything a
fix needs (signed distance, nearest contour point, neighbours, the controller's own force).

Arms, the same budget each:
(a) residual PPO: applied force = controller + s a m a_max (``residual=True``), s =
    ``--residual-scale`` (default 1.0: with s = 0.3 the correction, at most 6.3 N, cannot
    cancel the member repulsion of up to k_m = 15 N that pushes the contour riders out; in a
    4-minute probe, run when the correction was still added before the controller's actuator
    limit, s = 0.3 stayed at the controller's 0.59 while s = 1.0 rose to 0.73);
(b) PPO from scratch: applied force = a m a_max (``residual=False``);
(c) the baseline: the controller, i.e. (a)'s env with a zero residual (policy "zero").

Budget: ``--minutes`` is the wall-clock training time of both arms together; arm (a) gets
half of it, and arm (b) then trains for the *same number of timesteps* (robot-steps) that (a)
reached (rounded up to a whole PPO rollout). ``--timesteps`` instead gives both exactly that.

Episodes: training and evaluation use one horizon for every arm, ``--horizon`` seconds
(default 150 s, max_cycles = 3000 at dt = 0.05 s; the paper's convergence case runs 300 s),
so inside_fraction_tail is the mean fraction inside over t in (100 s, 150 s]. Every arm is
evaluated on the same 20 held-out seeds (1000..1019; training worlds use seeds 0..E-1 and
the periodic evaluation 10000..), deterministic actions.

Rewards (``reward_weights``): inside 1.0 per robot-step inside (the measure itself), progress
1.0 per metre gained towards the shape (what lets the from-scratch arm find the shape),
collision 10.0 per robot-step closer than 1 m to another (so a collision costs ten steps of
being inside: pushing robots inward must not pack them into each other), effort 0.01, team 0
(the shared team term is the same for every robot and only adds noise to independent
credit). VecNormalize scales the rewards; observations are not normalised.

Writes to ``--out`` (default docs/residual): results.md (table), results.json (settings,
per-seed metrics), learning_curve.png (eval inside_fraction_tail over training, mean and
min-max over the eval worlds, the baseline as a line) and learning_curve_collisions.png.
Training runs (checkpoints, TensorBoard) go to ``--runs`` (default runs/residual).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from agents.evaluate import evaluate_metrics, load_policy, policy_env_kwargs
from agents.sb3.train import TrainArgs, train
from baselines.stats import summarize_rows

SCENARIO = "convergence"
CASE = {"radius": 50.0, "num_robots": 30}
REWARD_WEIGHTS = {"inside": 1.0, "progress": 1.0, "collision": 10.0, "effort": 0.01, "team": 0.0}
HELD_OUT = list(range(1000, 1020))
METRICS = ("inside_fraction_tail", "inside_fraction", "collisions", "min_separation")
DT = 0.05


def _train_args(name: str, residual: bool, timesteps: int, max_minutes: float | None, opts) -> TrainArgs:
    return TrainArgs(
        scenario=SCENARIO,
        algo="ppo",
        residual=residual,
        residual_scale=opts.residual_scale,
        timesteps=timesteps,
        max_minutes=max_minutes,
        seed=opts.seed,
        num_worlds=opts.num_worlds,
        overrides={**CASE, "max_cycles": int(round(opts.horizon / DT)), "reward_weights": REWARD_WEIGHTS},
        out=str(Path(opts.runs) / name),
        n_steps=128,
        batch_size=2048,
        n_epochs=5,
        learning_rate=3e-4,
        net_arch=(64, 64),
        eval_freq=opts.eval_freq,
        eval_worlds=opts.eval_worlds,
        checkpoint_freq=max(opts.eval_freq, 1_000_000),
        progress_bar=not opts.no_progress_bar,
        overwrite=True,  # the benchmark retrains from scratch each time it runs
    )


def _curve(run: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Eval curves of a run: timesteps (T,) and metric -> (eval worlds, T)."""
    path = run / "eval" / "metrics.jsonl"
    if not path.exists():
        return np.zeros(0), {}
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    steps = np.array([r["timesteps"] for r in rows], dtype=np.float64)
    out = {}
    for name in ("inside_fraction_tail", "collisions"):
        out[name] = np.array([[float(w[name]) for w in r["worlds"]] for r in rows]).T
    return steps, out


def _stats(results: list[dict]) -> dict:
    """``baselines.stats`` summaries (mean, std with ddof = 1, 95% interval) plus min and max."""
    out = {}
    for name, summary in summarize_rows(results, METRICS).items():
        v = [float(r[name]) for r in results if r[name] is not None]
        out[name] = {**summary.to_dict(), "min": min(v, default=None), "max": max(v, default=None)}
    out["episodes_with_collision"] = int(sum(r["collisions"] > 0 for r in results))
    return out


def _markdown(summary: dict) -> str:
    s = summary["settings"]
    lines = [
        "# Residual PPO vs PPO from scratch vs the paper's controller",
        "",
        f"Convergence, square R = {CASE['radius']:g} m, N = {CASE['num_robots']} robots, horizon {s['horizon_s']:g} s "
        f"(max_cycles {s['max_cycles']}, the same for training and for all three in evaluation), "
        f"{len(HELD_OUT)} held-out seeds {HELD_OUT[0]}..{HELD_OUT[-1]}. Mean +- std (ddof = 1) over seeds; "
        "inside_fraction_tail is the mean fraction inside over the last 50 s of the horizon.",
        "",
        "| policy | timesteps | inside_fraction_tail | inside_fraction (end) | collisions / episode | "
        "episodes with a collision | min_separation mean (min) m |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, label in (
        ("baseline", "controller (zero residual)"),
        ("residual", "residual PPO"),
        ("scratch", "PPO from scratch"),
    ):
        r = summary["results"][name]
        t = summary["training"].get(name, {}).get("num_timesteps")
        m = r["stats"]
        lines.append(
            f"| {label} | {'--' if t is None else f'{t:,}'} | "
            f"{m['inside_fraction_tail']['mean']:.3f} +- {m['inside_fraction_tail']['std']:.3f} | "
            f"{m['inside_fraction']['mean']:.3f} +- {m['inside_fraction']['std']:.3f} | "
            f"{m['collisions']['mean']:.2f} +- {m['collisions']['std']:.2f} | "
            f"{m['episodes_with_collision']}/{len(HELD_OUT)} | "
            f"{m['min_separation']['mean']:.2f} ({m['min_separation']['min']:.2f}) |"
        )
    tr = summary["training"]
    lines += [
        "",
        "Training: PPO, MLP (64, 64), n_steps 128 x "
        f"{s['num_worlds']} worlds x {CASE['num_robots']} robots per rollout, batch 2048, 5 epochs, lr 3e-4, "
        f"gamma 0.99, VecNormalize on rewards; residual scale {s['residual_scale']:g}; reward weights {json.dumps(REWARD_WEIGHTS)}. "
        f"Budget: {s['budget']}.",
        "",
        *(
            f"- {k}: {v['num_timesteps']:,} timesteps in {v['seconds'] / 60:.1f} min "
            f"({v['timesteps_per_second'] or 0:,.0f} timesteps/s incl. periodic evaluation)"
            for k, v in tr.items()
        ),
        "",
        "An independent implementation (docs/model.md section 8) measured 0.58-0.66 for the controller at R = 50 (300 s horizon).",
        "Figures: learning_curve.png (eval inside_fraction_tail), learning_curve_collisions.png.",
        "",
    ]
    return "\n".join(lines)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--minutes", type=float, default=30.0, help="wall-clock training time of both arms together"
    )
    parser.add_argument(
        "--timesteps", type=int, default=None, help="a fixed budget per arm (overrides --minutes)"
    )
    parser.add_argument(
        "--horizon", type=float, default=150.0, help="episode horizon (s), training and evaluation"
    )
    parser.add_argument("--num-worlds", type=int, default=8, help="training worlds (E); E * 30 slots")
    parser.add_argument(
        "--eval-freq", type=int, default=2_000_000, help="periodic evaluation every this many timesteps"
    )
    parser.add_argument("--eval-worlds", type=int, default=4, help="worlds per periodic evaluation")
    parser.add_argument("--residual-scale", type=float, default=1.0, help="s of arm (a), in units of m a_max")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--collision-weight",
        type=float,
        default=REWARD_WEIGHTS["collision"],
        help="reward weight of the collision term, both arms",
    )
    parser.add_argument("--out", default="docs/residual", help="folder for results.md/json and the figures")
    parser.add_argument("--runs", default="runs/residual", help="folder for the two training runs")
    parser.add_argument("--no-progress-bar", action="store_true")
    return parser


def _learning_curves(out: Path, run_a: Path, run_b: Path, env_a: dict, opts) -> None:
    """learning_curve*.png from the periodic evaluations (same eval seeds for both arms)."""
    from agents.plots import plot_learning_curves

    baseline_eval = evaluate_metrics("zero", range(10_000, 10_000 + opts.eval_worlds), SCENARIO, **env_a)
    for metric, path, ylabel in (
        ("inside_fraction_tail", out / "learning_curve.png", "fraction inside, last 50 s (eval worlds)"),
        ("collisions", out / "learning_curve_collisions.png", "collisions per episode (eval worlds)"),
    ):
        curves = {}
        top = 1.0
        for name, run in (("residual PPO", run_a), ("PPO from scratch", run_b)):
            steps, values = _curve(run)
            if len(steps):
                curves[name] = (steps, values[metric])
                top = max(top, float(steps[-1]))
        b = np.mean([float(m[metric]) for m in baseline_eval])
        curves["controller (zero residual)"] = (np.array([0.0, top]), np.array([b, b]))
        plot_learning_curves(
            curves, ylabel, path, title=f"convergence, R = 50 m, N = 30, horizon {opts.horizon:g} s"
        )


def main(argv: list[str] | None = None) -> int:
    opts = _parser().parse_args(argv)
    REWARD_WEIGHTS["collision"] = opts.collision_weight
    torch.set_num_threads(1)
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)

    # ---- train: (a) residual for half the wall-clock budget, (b) scratch for as many steps
    if opts.timesteps is not None:
        budget = f"{opts.timesteps:,} timesteps per arm"
        run_a = train(_train_args("residual", True, opts.timesteps, None, opts))
    else:
        budget = f"{opts.minutes:g} min of training in all: residual for {opts.minutes / 2:g} min, scratch for as many timesteps"
        cap = int(opts.minutes / 2 * 60 * 200_000)  # far above any reachable rate; time stops it
        run_a = train(_train_args("residual", True, cap, opts.minutes / 2, opts))
    summary_a = json.loads((run_a / "train_summary.json").read_text())
    run_b = train(_train_args("scratch", False, opts.timesteps or summary_a["num_timesteps"], None, opts))
    summary_b = json.loads((run_b / "train_summary.json").read_text())

    # ---- evaluate the three on the held-out seeds, one horizon for all
    env_a, env_b = policy_env_kwargs(run_a), policy_env_kwargs(run_b)
    assert env_a["max_cycles"] == env_b["max_cycles"]
    t0 = time.monotonic()
    results = {
        "baseline": evaluate_metrics("zero", HELD_OUT, SCENARIO, **env_a),
        "residual": evaluate_metrics(load_policy(run_a), HELD_OUT, SCENARIO, **env_a),
        "scratch": evaluate_metrics(load_policy(run_b), HELD_OUT, SCENARIO, **env_b),
    }
    eval_seconds = time.monotonic() - t0
    horizons = {round(r["time"], 6) for rs in results.values() for r in rs if not r["converged"]}
    summary = {
        "settings": {
            "scenario": SCENARIO,
            **CASE,
            "horizon_s": opts.horizon,
            "max_cycles": env_a["max_cycles"],
            "num_worlds": opts.num_worlds,
            "residual_scale": opts.residual_scale,
            "held_out_seeds": HELD_OUT,
            "reward_weights": REWARD_WEIGHTS,
            "budget": budget,
            "episode_times_s": sorted(horizons),
            "eval_seconds": eval_seconds,
        },
        "training": {"residual": summary_a, "scratch": summary_b},
        "results": {k: {"stats": _stats(v), "per_seed": v} for k, v in results.items()},
    }
    (out / "results.json").write_text(json.dumps(summary, indent=2))
    (out / "results.md").write_text(_markdown(summary))

    _learning_curves(out, run_a, run_b, env_a, opts)
    print(_markdown(summary))
    print(f"wrote {out / 'results.md'}, {out / 'results.json'}, {out / 'learning_curve.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
