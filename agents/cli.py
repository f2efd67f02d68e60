"""The ``swarm-env`` command line.

    swarm-env demo                                   # the baseline on paper scenarios, metrics + figure
    swarm-env evaluate --scenario convergence --policy potential-field --variant modified --seeds 10 --out results/
    swarm-env evaluate --policy runs/NAME --seeds 20          # a trained run, on its own scenario and options
    swarm-env evaluate --policy runs/NAME --num-robots 100 300 1000   # trained small, tested large
    swarm-env compare potential-field runs/NAME --seeds 20   # side by side on the same seeds, paired differences
    swarm-env reproduce [--quick] [--out results/reproduce]
    swarm-env render --scenario channel --policy potential-field --out channel.gif
    swarm-env train --scenario convergence --algo ppo --residual --timesteps 200000 --out runs/NAME
    swarm-env train --backend rllib --num-env-runners 2 [--address auto] --residual --out runs/NAME

A trained policy (``--policy`` a run folder or a model file in one) runs on the scenario and
options of its run's config.json (``agents.runs.resolve``); ``--scenario`` and ``--set`` override
them explicitly, and a combination the policy cannot work with is an error. ``--set`` takes
``KEY=VALUE`` items with JSON values (``swarm_env.overrides``). The model (equations, variants,
scale) is described in docs/model.md.

User errors print one line, ``swarm-env: error: ...``, and exit with status 2 (set
``SWARM_ENV_DEBUG=1`` for the traceback). It lives at the top layer (agents) because
``train`` needs the RL stack; torch and SB3 are imported only by the commands that need them.
"""

from __future__ import annotations

import argparse
import difflib
import os
import sys
import time
import warnings
from pathlib import Path

from swarm_env.extras import MissingExtraError, require
from swarm_env.overrides import OneLineParser, add_set_argument, parse_overrides

__all__ = ["main", "build_parser", "parse_overrides", "UsageError"]

PROG = "swarm-env"


class UsageError(ValueError):
    """A mistake in the command line; printed as one line, exit status 2."""


class _Parser(OneLineParser):
    """The swarm-env parser: one-line errors (``swarm_env.overrides.OneLineParser``)."""


def _did_you_mean(word: str, choices, what: str) -> str:
    """``unknown scenario 'obstacle'; did you mean 'obstacles'? (choices: ...)``"""
    choices = sorted(str(c) for c in choices)
    close = difflib.get_close_matches(str(word), choices, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return f"unknown {what} {word!r}{hint} (choices: {', '.join(choices)})"


def _check_scenario(name: str) -> str:
    from swarm_env.catalogue import scenario_names

    if name not in scenario_names():
        raise UsageError(_did_you_mean(name, scenario_names(), "scenario"))
    return name


def _check_override_names(overrides: dict) -> dict:
    from swarm_env.core import ENV_OPTION_NAMES
    from swarm_env.scenarios import override_names

    valid = set(override_names()) | set(ENV_OPTION_NAMES)
    for key in overrides:
        if key not in valid:
            raise UsageError(_did_you_mean(key, valid, "option (--set)").replace("choices:", "valid:"))
    return overrides


def _seeds(count: int, start: int) -> range:
    if count < 1:
        raise UsageError(f"--seeds must be >= 1 (the number of episodes), got {count}")
    if start < 0:
        raise UsageError(f"--seed-start must be >= 0 (seeds are non-negative), got {start}")
    return range(start, start + count)


def _policy(spec: str, scenario: str | None, overrides: dict, default_scenario: str, threads: int = 1):
    """(policy name or object, scenario, env options) for ``--policy spec``.

    A scripted policy's name runs on ``scenario`` (default ``default_scenario``) with the
    overrides; a run folder or model file runs on its run's scenario and options with the
    explicit ones on top (``agents.runs.resolve.resolve_env``), its network on ``threads`` torch
    threads (``agents.evaluate.limit_torch_threads``)."""
    from baselines.evaluate import POLICY_NAMES

    if spec in POLICY_NAMES:
        return spec, _check_scenario(scenario or default_scenario), overrides
    path = Path(spec)
    if not path.exists():
        if path.suffix == ".zip" or os.sep in spec or "/" in spec:
            raise UsageError(f"no run folder or model file at {spec}")
        raise UsageError(_did_you_mean(spec, POLICY_NAMES, "policy") + " or a run folder / model.zip")
    from agents.evaluate import limit_torch_threads
    from agents.runs.resolve import resolve, resolve_env

    if scenario is not None:
        _check_scenario(scenario)
    limit_torch_threads(threads)
    resolved = resolve(path)
    scenario, kwargs = resolve_env(resolved, scenario, **overrides)
    print(f"policy {resolved.name}: scenario {scenario!r}, options {_short(kwargs)}", file=sys.stderr)
    return resolved.policy, scenario, kwargs


def _short(kwargs: dict, limit: int = 160) -> str:
    text = ", ".join(f"{k}={v!r}" for k, v in kwargs.items())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _variant_overrides(variant: str | None) -> dict:
    if variant is None:
        return {}
    from baselines.policies import VARIANTS

    return dict(VARIANTS[variant])


# ---------------------------------------------------------------------------------- commands
def _cmd_evaluate(args) -> int:
    from baselines.evaluate import evaluate

    overrides = _check_override_names(parse_overrides(args.set))
    seeds = _seeds(args.seeds, args.seed_start)
    sizes = _check_sizes(args.num_robots, overrides)
    for scenario_arg in args.scenario or [None]:
        policy, scenario, kwargs = _policy(
            args.policy, scenario_arg, overrides, "convergence", threads=args.torch_threads
        )
        for n in sizes:
            if n is not None:  # the same observation layout at every swarm size (it is per robot)
                kwargs = {k: v for k, v in kwargs.items() if k != "num_robots_choices"} | {"num_robots": n}
                print(f"num_robots={n}")
            result = evaluate(
                policy,
                scenario,
                seeds=seeds,
                variant=args.variant,
                progress=not args.no_progress and sys.stderr.isatty(),
                **kwargs,
            )
            print(result.table())
            if args.out:
                jpath, cpath = result.save(args.out if n is None else Path(args.out) / f"num_robots_{n}")
                print(f"wrote {jpath} and {cpath}")
    return 0


def _check_sizes(sizes: list[int] | None, overrides: dict) -> list[int | None]:
    """``--num-robots`` as a list of swarm sizes >= 1 (None: the scenario's / run's own)."""
    if not sizes:
        return [None]
    if "num_robots" in overrides:
        raise UsageError("give --num-robots or --set num_robots=..., not both")
    bad = [n for n in sizes if n < 1]
    if bad:
        raise UsageError(f"--num-robots takes swarm sizes >= 1, got {bad[0]}")
    return list(sizes)


def _cmd_compare(args) -> int:
    """Every policy on the same scenario, env options and seeds; one table with paired differences."""
    from agents.evaluate import compare_table
    from baselines.evaluate import IDENTICAL_NOTE, evaluate

    if len(args.policies) < 2:
        raise UsageError(
            f"compare needs at least two policies (names or run folders), got {len(args.policies)}"
        )
    overrides = _check_override_names(parse_overrides(args.set))
    seeds = _seeds(args.seeds, args.seed_start)
    scenario, shared = _compare_env(args.policies, args.scenario, overrides)
    results, labels = [], []
    for i, spec in enumerate(args.policies):
        policy, sc, kwargs = _policy(spec, scenario, dict(shared), scenario, threads=args.torch_threads)
        if not isinstance(policy, str):  # a run: its own options (residual, ...) with the shared ones on top
            kwargs = {**kwargs, **{k: v for k, v in shared.items() if k not in kwargs}}
        result = evaluate(
            policy, sc, seeds=seeds, progress=not args.no_progress and sys.stderr.isatty(), **kwargs
        )
        results.append(result)
        labels.append(chr(ord("A") + i))
        print(f"{labels[-1]}: {spec} ({_short(kwargs, 100) or 'scenario defaults'})")
    first, last = seeds[0], seeds[-1]
    print(f"scenario {scenario!r}, seeds {first:,}..{last:,}: every policy on the same {len(seeds)} episodes")
    if all(r.identical for r in results):
        print(IDENTICAL_NOTE.format(k=len(seeds)))
    print(compare_table(results, labels=labels))
    return 0


def _compare_env(specs: list[str], scenario: str | None, overrides: dict) -> tuple[str, dict]:
    """The scenario and the env options every policy shares: explicit ones, else the first
    trained run's scenario and options without its residual (so the controller runs on the
    run's swarm, shape and horizon)."""
    from baselines.evaluate import POLICY_NAMES

    for spec in specs:
        if spec not in POLICY_NAMES and Path(spec).exists():
            from agents.evaluate import policy_env_kwargs, policy_scenario

            run_kwargs = policy_env_kwargs(spec)
            shared = {k: v for k, v in run_kwargs.items() if k not in ("residual", "residual_scale")}
            return _check_scenario(scenario or policy_scenario(spec)), {**shared, **overrides}
    return _check_scenario(scenario or "convergence"), overrides


def _cmd_demo(args) -> int:
    import numpy as np

    from baselines.evaluate import evaluate

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    cases = [  # (scenario, variant, overrides, the forces that variant uses here)
        ("obstacles", "basic", {}, "eq. 40 obstacle force"),
        ("obstacles", "modified", {}, "eq. 41 escape force"),
        ("convergence", "modified", {"shape": "pentagon"}, "eqs. 45, 9"),
        ("convergence", "field", {"shape": "pentagon"}, "eq. 45 + field F_r (ours)"),
    ]
    rows = []
    for scenario, variant, kw, forces in cases:
        r = evaluate("potential-field", scenario, seeds=[0], variant=variant, progress=False, **kw)
        m = r.per_seed[0]
        rows.append((scenario + (f" ({kw['shape']})" if kw else ""), variant, m, forces))
    print(
        f"{'case':<24} {'variant':<9} {'inside':>6} {'tail50s':>7} {'all_in':>6} {'collis':>6} "
        f"{'min_sep':>7} {'contact':>7}  forces"
    )
    print(f"{'':<24} {'':<9} {'[0-1]':>6} {'[0-1]':>7} {'[s]':>6} {'[n]':>6} {'[m]':>7} {'[n]':>7}")
    for case, variant, m, forces in rows:
        t_all = "-" if m["all_inside_time"] is None else f"{m['all_inside_time']:.1f}"
        print(
            f"{case:<24} {variant:<9} {m['inside_fraction']:>6.2f} {m['inside_fraction_tail']:>7.2f} "
            f"{t_all:>6} {m['collisions']:>6d} {m['min_separation']:>7.2f} {m['obstacle_contacts']:>7d}  {forces}"
        )
    try:
        fig_path = _demo_figure(out, np)
        print(f"wrote {fig_path}")
    except MissingExtraError as err:
        print(f"(no figure: {err})")
    print(f"done in {time.time() - t0:.1f} s")
    return 0


def _demo_figure(out: Path, np) -> Path:
    require("matplotlib", "viz", "the demo's figure")
    from baselines.policies import VARIANTS
    from swarm_env.plots import plot_trajectories
    from swarm_env.render import unique_vertices
    from swarm_env.vector import SwarmVectorEnv

    venv = SwarmVectorEnv(1, "obstacles", seed=0, **VARIANTS["modified"])
    venv.reset()
    traj = [venv.world.positions[0].copy()]
    for _ in range(venv.core.max_cycles - 1):
        venv.step(venv.controller_actions())
        traj.append(venv.world.positions[0].copy())
    path = out / "demo_obstacles_modified.png"
    plot_trajectories(
        np.array(traj),
        unique_vertices(venv.world.contour_vertices[0]),
        venv.world.obstacle_polygons,
        title="obstacles, variant 'modified': eq. 41 escape force",
        path=path,
    )
    return path


def _cmd_render(args) -> int:
    import numpy as np

    from baselines.evaluate import make_policy
    from swarm_env import formation_v1
    from swarm_env.render import AnimationWriter

    if args.every < 1:
        raise UsageError(f"--every must be >= 1 (keep one frame every N steps), got {args.every}")
    overrides = _check_override_names(parse_overrides(args.set))
    overrides.update(_variant_overrides(args.variant))
    if args.max_cycles is not None:
        overrides["max_cycles"] = args.max_cycles
    writer = AnimationWriter(args.out, fps=args.fps)  # checks the format and its writer first
    policy, scenario, kwargs = _policy(args.policy, args.scenario, overrides, "channel", args.torch_threads)
    env = formation_v1.parallel_env(scenario=scenario, render_mode="rgb_array", **kwargs)
    agent = make_policy(policy, env, seed=args.seed) if isinstance(policy, str) else policy
    obs, _ = env.reset(seed=args.seed)
    total = env.unwrapped.core.max_cycles
    bar = _progress(total, not args.no_progress, f"render {scenario}")
    step = 0
    with writer:
        writer.append(env.render())
        while env.agents:
            agents = list(env.agents)
            actions, _ = agent.predict(np.stack([obs[a] for a in agents]))
            obs, *_ = env.step({a: actions[i] for i, a in enumerate(agents)})
            step += 1
            if step % args.every == 0:
                writer.append(env.render())
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    env.close()
    print(f"wrote {writer.path} ({writer.frames} frames, {step} steps, scenario {scenario!r})")
    return 0


def _progress(total: int, enabled: bool, desc: str):
    """A tqdm bar on a terminal (stderr); None elsewhere (no carriage returns in a log file)."""
    if not enabled or not sys.stderr.isatty():
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc=desc, unit="step", leave=False)


def _cmd_reproduce(args) -> int:
    require("matplotlib", "viz", "swarm-env reproduce")
    from baselines.reproduce import main as reproduce_main

    return reproduce_main(args.rest)


def _cmd_train(args) -> int:
    from agents.runs.cli import main as train_main  # checks the chosen backend's packages first

    return train_main(args.rest)


def _cmd_bench(args) -> int:
    require("torch", "rl", "swarm-env bench")
    require("stable_baselines3", "rl", "swarm-env bench")
    require("rliable", "bench", "swarm-env bench")
    from agents.bench.cli import main as bench_main

    return bench_main(args.rest)


def _add_torch_threads(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--torch-threads", type=int, default=1,
        help="torch threads for a trained policy's network (default 1: a batch of a few hundred "
        "robots is too small to gain from more, and on a busy machine more threads are ~10x slower)",
    )  # fmt: skip


def _add_evaluation_parsers(sub, policy_help: str) -> None:
    """``swarm-env evaluate`` and ``swarm-env compare`` (held-out seeds by default)."""
    from baselines.evaluate import EVAL_SEED_START

    e = sub.add_parser("evaluate", help="evaluate a policy over seeds; metrics table, JSON and CSV")
    e.add_argument(
        "--scenario", nargs="+", default=None,
        help="scenario name(s); default convergence, or a trained run's own scenario",
    )  # fmt: skip
    e.add_argument("--policy", default="potential-field", help=policy_help)
    e.add_argument("--variant", choices=["basic", "modified", "field"], default=None)
    e.add_argument("--seeds", type=int, default=10, help="number of episodes (seeds seed-start ...)")
    e.add_argument(
        "--seed-start", type=int, default=EVAL_SEED_START,
        help=f"first episode seed (default {EVAL_SEED_START:,}: held out, no training world uses it; "
        "baselines.evaluate.EVAL_SEED_START)",
    )  # fmt: skip
    e.add_argument("--out", default=None)
    e.add_argument(
        "--num-robots", type=int, nargs="+", default=None, metavar="N",
        help="evaluate at each of these swarm sizes in turn (a policy trained at 30 robots at 100 300 "
        "1000: the observation is per robot, the same layout at every size); with --out each size "
        "writes to OUT/num_robots_N",
    )  # fmt: skip
    add_set_argument(e)
    _add_torch_threads(e)
    e.add_argument("--no-progress", action="store_true")
    e.set_defaults(func=_cmd_evaluate)

    c = sub.add_parser(
        "compare", help="several policies on the same seeds: one table, paired differences with intervals"
    )
    c.add_argument("policies", nargs="+", metavar="RUN_OR_POLICY", help=policy_help)
    c.add_argument(
        "--scenario", default=None,
        help="default: the first trained run's scenario (and its env options), else convergence",
    )  # fmt: skip
    c.add_argument("--seeds", type=int, default=10, help="number of episodes, the same for every policy")
    c.add_argument("--seed-start", type=int, default=EVAL_SEED_START, help="first episode seed (held out)")
    add_set_argument(c)
    _add_torch_threads(c)
    c.add_argument("--no-progress", action="store_true")
    c.set_defaults(func=_cmd_compare)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog=PROG,
        description=__doc__.split("\n\n")[0] + " The model: docs/model.md.",
    )
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    d = sub.add_parser(
        "demo",
        help="the paper's controller on two paper scenarios: a metrics table and a figure "
        "(a few minutes on a busy 2-core machine; it prints its own time)",
    )
    d.add_argument("--out", default="results/demo")
    d.set_defaults(func=_cmd_demo)

    policy_help = (
        "potential-field | random | zero, or a trained run: its folder or a model file in it "
        "(model.zip, checkpoints/..., best/best_model.zip)"
    )
    _add_evaluation_parsers(sub, policy_help)

    r = sub.add_parser("render", help="write an animation (gif or mp4) of one episode")
    r.add_argument("--scenario", default=None, help="default channel, or a trained run's own scenario")
    r.add_argument("--policy", default="potential-field", help=policy_help)
    r.add_argument("--variant", choices=["basic", "modified", "field"], default=None)
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--out", default="channel.gif", help="a .gif or .mp4 file")
    r.add_argument("--every", type=int, default=10, help="keep one frame every N steps")
    r.add_argument("--fps", type=float, default=20.0)
    r.add_argument("--max-cycles", type=int, default=None)
    add_set_argument(r)
    _add_torch_threads(r)
    r.add_argument("--no-progress", action="store_true")
    r.set_defaults(func=_cmd_render)

    rp = sub.add_parser(
        "reproduce", help="the paper's experiments: figures and a results table", add_help=False
    )
    rp.set_defaults(func=_cmd_reproduce)
    from agents.runs.backend import backend_names  # names only: no backend is imported

    t = sub.add_parser(
        "train",
        help=f"train a (residual) policy; --backend {' | '.join(backend_names())} (default sb3); "
        "swarm-env train [--backend NAME] --help lists its options",
        add_help=False,
    )
    t.set_defaults(func=_cmd_train)
    b = sub.add_parser(
        "bench", help="FormationBench: RL vs the paper's controller on tasks where it fails", add_help=False
    )
    b.set_defaults(func=_cmd_bench)
    return p


def _one_line(err: BaseException) -> str:
    import errno

    text = str(err).strip() or type(err).__name__
    if isinstance(err, OSError) and err.errno in (errno.ENOSPC, errno.EDQUOT):
        where = f" writing {err.filename}" if err.filename else ""
        text = f"the disk is full{where} ({err.strerror or err}); free some space and rerun (--resume continues a run)"
    elif isinstance(err, RecursionError):
        text = f"input nested too deeply to read ({err})"
    if isinstance(err, KeyError):
        text = f"missing key {text}"
    return " ".join(text.split())


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(
        f"{PROG}: warning: {_one_line(message) if isinstance(message, Warning) else message}", file=sys.stderr
    )


def main(argv: list[str] | None = None) -> int:
    """Run ``swarm-env``; returns the exit status (2 for a user error, printed in one line)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = bool(os.environ.get("SWARM_ENV_DEBUG"))
    old_show = warnings.showwarning
    if not debug:
        warnings.showwarning = _show_warning
    try:
        own = {"reproduce": _cmd_reproduce, "train": _cmd_train, "bench": _cmd_bench}
        if argv and argv[0] in own:  # these parse their own arguments
            return int(own[argv[0]](argparse.Namespace(rest=argv[1:])) or 0)
        args = build_parser().parse_args(argv)
        return int(args.func(args) or 0)
    except (UsageError, ValueError, TypeError, OSError, ImportError, RecursionError) as err:
        if debug:
            raise
        print(f"{PROG}: error: {_one_line(err)}", file=sys.stderr)
        return 2
    finally:
        warnings.showwarning = old_show


if __name__ == "__main__":
    raise SystemExit(main())
