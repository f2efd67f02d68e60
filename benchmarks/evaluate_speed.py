"""Evaluating a trained run vs evaluating the paper's controller: same scenario, seeds, horizon.

    python benchmarks/evaluate_speed.py                          # a fresh 1-rollout SB3 run, 4 seeds
    python benchmarks/evaluate_speed.py --run runs/NAME --seeds 8
    python benchmarks/evaluate_speed.py --max-cycles 1000 --default-threads   # also torch's default threads

Issue 21 asks that ``swarm-env evaluate --policy RUN`` take at most 1.5x the controller's time.
Both evaluations go through ``baselines.evaluate.evaluate``: every seed is a world of one batched
``SwarmCore`` and the policy runs once per step on all robots of all worlds. The controller
arm is the run's own env options with the residual switched off (the controller alone, which
a residual policy's env also computes every step). The policy arm's time includes loading the
model (SB3 and torch imports, PPO setup), reported separately.

What made the reported 4:49 against ~1 min: torch's default intra-op threads (one per core).
The policy's network sees a batch of E * N rows (120 for 4 seeds of convergence); on a machine
under load 5 on 2 cores, two threads per tiny matmul made each step ~10x slower (measured with
``--default-threads``). ``swarm-env evaluate`` now runs the network on one thread
(``--torch-threads``, ``agents.evaluate.limit_torch_threads``). VecNormalize and the episode
length were not the cause: the normaliser is one vectorised numpy call per step and both arms
run the same number of steps.

Prints one line per arm (seconds, steps, seconds per step) and the ratio policy / controller.
Nothing is written to the checkout (a fresh run goes to a temporary folder).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def _fresh_run(folder: Path, scenario: str) -> Path:
    """A minimal SB3 residual run (one PPO rollout, no evaluation): its weights don't matter
    for the time an evaluation takes."""
    from agents.runs.cli import main as train_main

    out = folder / "run"
    argv = [
        "--scenario", scenario, "--residual", "--timesteps", "1", "--eval-freq", "0",
        "--no-progress-bar", "--out", str(out),
    ]  # fmt: skip
    if train_main(argv) != 0:
        raise SystemExit("training the benchmark's run failed")
    return out


def _time(fn) -> tuple[float, object]:
    t0 = time.perf_counter()
    value = fn()
    return time.perf_counter() - t0, value


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--run", default=None, help="a run folder (default: train a minimal one)")
    p.add_argument("--scenario", default="convergence", help="for the minimal run")
    p.add_argument("--seeds", type=int, default=4)
    p.add_argument("--seed-start", type=int, default=100_000)
    p.add_argument("--max-cycles", type=int, default=None, help="horizon in steps (default the scenario's)")
    p.add_argument("--default-threads", action="store_true", help="also time torch's default thread count")
    p.add_argument(
        "--out", default=None, help="also write the times as JSON (docs/speed/evaluate_speed.json)"
    )
    args = p.parse_args(argv)
    from doc_tables import machine_start, write_result

    started = machine_start()

    import torch

    from agents.evaluate import limit_torch_threads
    from agents.runs.resolve import resolve, resolve_env
    from baselines.evaluate import evaluate

    default_threads = torch.get_num_threads()
    seeds = range(args.seed_start, args.seed_start + args.seeds)
    extra = {} if args.max_cycles is None else {"max_cycles": args.max_cycles}
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(args.run) if args.run else _fresh_run(Path(tmp), args.scenario)
        limit_torch_threads(1)
        t_load, resolved = _time(lambda: resolve(run))
        scenario, kwargs = resolve_env(resolved, None, **extra)
        controller_kwargs = {k: v for k, v in kwargs.items() if k not in ("residual", "residual_scale")}
        t_ctrl, r_ctrl = _time(
            lambda: evaluate("potential-field", scenario, seeds, progress=False, **controller_kwargs)
        )
        t_pol, r_pol = _time(lambda: evaluate(resolved.policy, scenario, seeds, progress=False, **kwargs))
        rows = [("controller (potential-field)", t_ctrl), ("policy, 1 torch thread", t_pol)]
        if args.default_threads:
            limit_torch_threads(default_threads)
            t_def, _ = _time(lambda: evaluate(resolved.policy, scenario, seeds, progress=False, **kwargs))
            rows.append((f"policy, {default_threads} torch threads (torch's default)", t_def))
    horizon = _horizon(scenario, controller_kwargs)
    print(f"scenario {scenario!r}, {args.seeds} seeds from {args.seed_start}, {horizon} steps, run {run}")
    print(f"{'arm':<50} {'seconds':>8} {'ms/step':>8}")
    for name, t in rows:
        print(f"{name:<50} {t:>8.2f} {1000 * t / horizon:>8.2f}")
    print(f"model load (once per command): {t_load:.2f} s")
    print(f"ratio policy / controller: {t_pol / t_ctrl:.2f} (target <= 1.5)")
    print(f"ratio with the model load: {(t_pol + t_load) / t_ctrl:.2f}")
    assert len(r_pol.per_seed) == len(r_ctrl.per_seed) == args.seeds
    if args.out:
        arms = [{"arm": name, "seconds": t, "ms_per_step": 1000 * t / horizon} for name, t in rows]
        write_result(
            args.out, __file__, sys.argv[1:] if argv is None else argv, started, scenario=scenario,
            seeds=args.seeds, seed_start=args.seed_start, horizon=horizon, arms=arms, load_seconds=t_load,
            ratio=t_pol / t_ctrl, ratio_with_load=(t_pol + t_load) / t_ctrl,
        )  # fmt: skip
    return 0


def _horizon(scenario: str, kwargs: dict) -> int:
    from baselines.rollout import make_core

    return int(make_core(scenario, 1, **kwargs).max_cycles)


if __name__ == "__main__":
    raise SystemExit(main())
