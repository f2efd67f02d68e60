"""Fault counts of the agents side (issue 22 item 9): damaged run folders and killed trainings.

    PYTHONPATH=. python benchmarks/agents_faults.py [--kills 8] [--out results/agents_faults.json]

Every case is one damaged input to what ``swarm-env evaluate --policy RUN`` does (``resolve``,
``resolve_env``, one batch of actions): a config.json key replaced by a value of another type,
model.zip truncated at an offset or with a byte flipped, vecnormalize.json damaged; and
``--kills`` trainings SIGKILLed at random instants (half of them within 2 s of their first
checkpoint, the newest checkpoint then truncated) and resumed. A case ends as "finite" (actions
all finite), "clear error" (a ValueError / TypeError / OSError / ImportError / RecursionError:
what the CLI prints as one line, exit 2) or "crash" (anything else, or a non-finite action).
Prints the counts per family.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import traceback
from collections import Counter
from pathlib import Path

import numpy as np

CLEAR = (ValueError, TypeError, OSError, ImportError, RecursionError)
VALUES = (None, [], {}, "x", -1, 1e308, True, [[[[[]]]]], {"a": {"b": 1}})


def _evaluate_once(run: Path) -> str:
    """What happened when the policy of ``run`` was resolved and asked for actions."""
    from agents.runs.resolve import resolve, resolve_env
    from swarm_env.core import SwarmCore, make_config

    try:
        resolved = resolve(run)
        scenario, kwargs = resolve_env(resolved)
        core = SwarmCore(make_config(scenario, **kwargs), num_worlds=1)
        obs = np.asarray(core.reset(seeds=[0]), dtype=np.float32)
        actions, _ = resolved.policy.predict(obs.reshape(-1, obs.shape[-1]))
    except CLEAR as err:
        return "clear error" if "\n" not in str(err).strip() else "crash"
    except Exception:  # noqa: BLE001 -- counted
        traceback.print_exc(limit=2)
        return "crash"
    return "finite" if np.isfinite(actions).all() else "crash"


def _train(out: Path) -> Path:
    import torch

    from agents.sb3.train import TrainArgs, train

    torch.set_num_threads(1)
    args = TrainArgs(
        out=str(out), timesteps=150, num_worlds=2, overrides={"num_robots": 3, "max_cycles": 20}, n_steps=25,
        batch_size=50, n_epochs=1, net_arch=(8, 8), eval_freq=0, checkpoint_freq=0, progress_bar=False,
        norm_obs=True,
    )  # fmt: skip
    return train(args)


def config_cases(base: Path, tmp: Path) -> Counter:
    counts: Counter = Counter()
    config = json.loads((base / "config.json").read_text())
    for key in sorted(config):
        for value in VALUES:
            counts[_evaluate_damaged(base, tmp, "config.json", json.dumps({**config, key: value}))] += 1
    for text in ("[1]", "", "{", "[" * 100_000, '"x"', "null"):
        counts[_evaluate_damaged(base, tmp, "config.json", text)] += 1
    return counts


def _evaluate_damaged(base: Path, tmp: Path, name: str, content: str | bytes) -> str:
    """Copy the run ``base``, replace its file ``name`` with ``content``, evaluate it once."""
    run = Path(shutil.copytree(base, tmp / "damaged"))
    try:
        if isinstance(content, bytes):
            (run / name).write_bytes(content)
        else:
            (run / name).write_text(content)
        return _evaluate_once(run)
    finally:
        shutil.rmtree(run)


def zip_cases(base: Path, tmp: Path, rng: np.random.Generator) -> Counter:
    counts: Counter = Counter()
    raw = (base / "model.zip").read_bytes()
    offsets = sorted({int(x) for x in np.linspace(0, len(raw) - 1, 20)})
    damaged = [raw[:o] for o in offsets]
    for _ in range(40):
        b = bytearray(raw)
        i = int(rng.integers(len(b)))
        b[i] ^= 1 << int(rng.integers(8))
        damaged.append(bytes(b))
    for data in damaged:
        counts[_evaluate_damaged(base, tmp, "model.zip", data)] += 1
    for text in ("", "{", '{"mean": [1], "var": [-1]}', '{"mean": [NaN], "var": [1]}', "[]"):
        counts[_evaluate_damaged(base, tmp, "vecnormalize.json", text)] += 1
    return counts


def kill_cases(tmp: Path, kills: int, rng: np.random.Generator) -> Counter:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "agents"))
    from conftest import TinyTraining
    from test_reliability_kill import kill_and_resume

    counts: Counter = Counter()
    for i in range(kills):
        try:
            # even cases: killed 0.2-12 s after the start; odd: 0-2 s after the first checkpoint,
            # whose newest checkpoint is then truncated
            odd = i % 2
            delay = float(rng.uniform(0.0, 2.0) if odd else rng.uniform(0.2, 12.0))
            happened = kill_and_resume(tmp / f"k{i}", TinyTraining(), delay, ("none", "truncate")[odd],
                                       after_steps=150 * odd)  # fmt: skip
            counts["finite" if happened["outcome"] == "resumed" else "clear error"] += 1
        except Exception:  # noqa: BLE001 -- counted
            traceback.print_exc(limit=3)
            counts["crash"] += 1
    return counts


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--kills", type=int, default=8)
    p.add_argument("--out", default=None)
    p.add_argument("--only-kills", action="store_true", help="skip the damaged-input families")
    args = p.parse_args()
    rng = np.random.default_rng(22)
    results = {}
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if not args.only_kills:
            base = _train(tmp / "base")
            results["config.json"] = config_cases(base, tmp)
            results["model.zip / vecnormalize.json"] = zip_cases(base, tmp, rng)
        results["SIGKILL + resume"] = kill_cases(tmp, args.kills, rng)
    print(f"{'family':32} {'cases':>6} {'finite':>7} {'clear error':>12} {'crash':>6}")
    for family, c in results.items():
        total = sum(c.values())
        print(f"{family:32} {total:>6} {c['finite']:>7} {c['clear error']:>12} {c['crash']:>6}")
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps({k: dict(v) for k, v in results.items()}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
