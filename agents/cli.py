"""The ``swarm-env`` command line.

    swarm-env demo                                   # the baseline on paper scenarios, metrics + figure
    swarm-env evaluate --scenario convergence --policy potential-field --variant modified --seeds 10 --out results/
    swarm-env evaluate --policy runs/NAME/model.zip --seeds 20
    swarm-env reproduce [--quick] [--out docs/reproduce]
    swarm-env render --scenario channel --policy potential-field --out channel.gif
    swarm-env train --scenario convergence --algo ppo --residual --timesteps 200000 --out runs/NAME

It lives at the top layer (agents) because ``train`` needs the RL stack; torch and SB3 are
imported only by the commands that need them.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

__all__ = ["main", "parse_overrides"]


def parse_overrides(items: list[str] | None) -> dict:
    """``["radius=50", "shape=star", "residual=true"]`` -> {"radius": 50, "shape": "star", ...}."""
    out = {}
    for item in items or []:
        if "=" not in item:
            raise SystemExit(f"--set expects key=value, got {item!r}")
        key, raw = item.split("=", 1)
        out[key.strip()] = _parse_value(raw.strip())
    return out


def _parse_value(raw: str):
    low = raw.lower()
    if low in ("true", "false"):
        return low == "true"
    if low == "none":
        return None
    for cast in (int, float):
        try:
            return cast(raw)
        except ValueError:
            pass
    return raw


def _cmd_evaluate(args) -> int:
    from baselines.evaluate import evaluate

    overrides = parse_overrides(args.set)
    seeds = range(args.seed_start, args.seed_start + args.seeds)
    for scenario in args.scenario:
        result = evaluate(
            args.policy,
            scenario,
            seeds=seeds,
            variant=args.variant,
            progress=not args.no_progress,
            **overrides,
        )
        print(result.table())
        if args.out:
            jpath, cpath = result.save(args.out)
            print(f"wrote {jpath} and {cpath}")
    return 0


def _cmd_demo(args) -> int:
    import numpy as np

    from baselines.evaluate import evaluate

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    cases = [
        ("obstacles", "basic", {}),
        ("obstacles", "modified", {}),
        ("convergence", "modified", {"shape": "pentagon"}),
        ("convergence", "field", {"shape": "pentagon"}),
    ]
    rows = []
    for scenario, variant, kw in cases:
        r = evaluate("potential-field", scenario, seeds=[0], variant=variant, progress=False, **kw)
        m = r.per_seed[0]
        rows.append((scenario + (f" ({kw['shape']})" if kw else ""), variant, m))
    print(
        f"{'case':<26} {'variant':<9} {'inside':>7} {'tail50s':>8} {'all_in_t':>9} {'collis':>7} "
        f"{'min_sep':>8} {'contacts':>8}"
    )
    for case, variant, m in rows:
        t_all = "-" if m["all_inside_time"] is None else f"{m['all_inside_time']:.1f}"
        print(
            f"{case:<26} {variant:<9} {m['inside_fraction']:>7.2f} {m['inside_fraction_tail']:>8.2f} "
            f"{t_all:>9} {m['collisions']:>7d} {m['min_separation']:>8.2f} {m['obstacle_contacts']:>8d}"
        )
    try:
        fig_path = _demo_figure(out, np)
        print(f"wrote {fig_path}")
    except ImportError as err:
        print(f"(no figure: {err})")
    print(f"done in {time.time() - t0:.1f} s")
    return 0


def _demo_figure(out: Path, np) -> Path:
    from swarm_env.plots import plot_trajectories
    from swarm_env.render import unique_vertices
    from swarm_env.vector import SwarmVectorEnv

    venv = SwarmVectorEnv(1, "obstacles", seed=0, obstacle="escape")
    venv.reset()
    traj = [venv.world.positions[0].copy()]
    for _ in range(venv.core.max_cycles - 1):
        venv.step(venv.controller_actions())
        traj.append(venv.world.positions[0].copy())
    path = out / "demo_obstacles_escape.png"
    plot_trajectories(
        np.array(traj),
        unique_vertices(venv.world.contour_vertices[0]),
        venv.world.obstacle_polygons,
        title="obstacles, escape force (eq. 41)",
        path=path,
    )
    return path


def _cmd_render(args) -> int:
    import imageio.v2 as imageio
    import numpy as np

    from baselines.evaluate import make_policy
    from swarm_env import formation_v0

    overrides = parse_overrides(args.set)
    if args.variant:
        from baselines.policies import VARIANTS

        overrides.update(VARIANTS[args.variant])
    if args.policy.endswith(".zip"):
        from agents.evaluate import policy_env_kwargs

        overrides = {**policy_env_kwargs(args.policy), **overrides}
    if args.max_cycles:
        overrides["max_cycles"] = args.max_cycles
    env = formation_v0.parallel_env(scenario=args.scenario, render_mode="rgb_array", **overrides)
    policy = make_policy(args.policy, env, seed=args.seed)
    obs, _ = env.reset(seed=args.seed)
    frames = [env.render()]
    step = 0
    while env.agents:
        agents = list(env.agents)
        actions, _ = policy.predict(np.stack([obs[a] for a in agents]))
        obs, *_ = env.step({a: actions[i] for i, a in enumerate(agents)})
        step += 1
        if step % args.every == 0:
            frames.append(env.render())
    env.close()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix == ".mp4":
        imageio.mimsave(out, frames, fps=args.fps)
    else:
        imageio.mimsave(out, frames, duration=1000 / args.fps, loop=0)
    print(f"wrote {out} ({len(frames)} frames, {step} steps)")
    return 0


def _cmd_reproduce(args) -> int:
    from baselines.reproduce import main as reproduce_main

    return reproduce_main(args.rest)


def _cmd_train(args) -> int:
    from agents.train import main as train_main

    return train_main(args.rest)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="swarm-env", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)

    d = sub.add_parser("demo", help="run the paper's controller on two paper scenarios (< 1 min)")
    d.add_argument("--out", default="results/demo")
    d.set_defaults(func=_cmd_demo)

    e = sub.add_parser("evaluate", help="evaluate a policy over seeds; metrics table, JSON and CSV")
    e.add_argument("--scenario", nargs="+", default=["convergence"])
    e.add_argument("--policy", default="potential-field", help="potential-field | random | zero | model.zip")
    e.add_argument("--variant", choices=["basic", "modified", "field"], default=None)
    e.add_argument("--seeds", type=int, default=10)
    e.add_argument("--seed-start", type=int, default=0)
    e.add_argument("--out", default=None)
    e.add_argument("--set", nargs="*", metavar="KEY=VALUE", help="scenario/env overrides")
    e.add_argument("--no-progress", action="store_true")
    e.set_defaults(func=_cmd_evaluate)

    r = sub.add_parser("render", help="write an animation (gif or mp4) of one episode")
    r.add_argument("--scenario", default="channel")
    r.add_argument("--policy", default="potential-field")
    r.add_argument("--variant", choices=["basic", "modified", "field"], default=None)
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--out", default="channel.gif")
    r.add_argument("--every", type=int, default=10, help="keep one frame every N steps")
    r.add_argument("--fps", type=float, default=20.0)
    r.add_argument("--max-cycles", type=int, default=None)
    r.add_argument("--set", nargs="*", metavar="KEY=VALUE")
    r.set_defaults(func=_cmd_render)

    rp = sub.add_parser(
        "reproduce", help="the paper's experiments: figures and a results table", add_help=False
    )
    rp.set_defaults(func=_cmd_reproduce)
    t = sub.add_parser("train", help="train a (residual) policy with Stable-Baselines3", add_help=False)
    t.set_defaults(func=_cmd_train)
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if argv and argv[0] in ("reproduce", "train"):  # these parse their own arguments
        args = argparse.Namespace(
            func=_cmd_reproduce if argv[0] == "reproduce" else _cmd_train, rest=argv[1:]
        )
        return int(args.func(args) or 0)
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    raise SystemExit(main())
