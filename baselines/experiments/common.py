"""What every experiment shares: the settings, one batched run of the paper's controller, the
standard metrics over seeds, and the figure helpers.

Every run drives the paper's controller through the environment, in the one loop
``baselines.rollout.rollout``: the action is ``SwarmCore.controller_actions()`` (the
controller's force after the actuator limit, over m a_max, in float64), so the applied force is
exactly the paper's controller. All seeds of a run are one batched ``SwarmCore`` with
E = seeds (world i seeded ``FIRST_SEED + i``).
Episodes run the full horizon (``converge_speed = 0`` disables the env's early termination on
convergence, an RL convenience), so that "inside over the last 50 s" is the measure of docs/model.md section 8.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from baselines.rollout import make_core, rollout
from baselines.stats import METRIC_RANGES, summarize
from swarm_env import geometry
from swarm_env.controller import Variants, potential_field_components

__all__ = [
    "FIRST_SEED",
    "TAIL_SECONDS",
    "PLOT_EVERY",
    "STANDARD_METRICS",
    "Settings",
    "Run",
    "simulate",
    "ExactController",
    "StateRecorder",
    "first_true",
    "mean_std",
    "summarise",
    "row",
    "find",
    "figure",
    "save",
    "trajectory_figure",
    "subsampled",
]

FIRST_SEED = 0  # world i of every run is seeded FIRST_SEED + i
TAIL_SECONDS = 50.0  # the metrics' inside_fraction_tail window
PLOT_EVERY = 4  # keep one recorded state in PLOT_EVERY for trajectory figures


@dataclass(frozen=True)
class Settings:
    """What to run. ``quick`` shortens horizons and uses fewer seeds (a smoke run, not results).

    Attributes:
        seeds: worlds per run (E), seeded FIRST_SEED, FIRST_SEED + 1, ...
        quick: the quick variant (see ``for_mode``).
        convergence_horizon, transition_horizon, obstacles_horizon, moving_horizon,
        channel_horizon: seconds per episode of each case.
        shapes: the convergence shapes.
        channel_shapes: the shapes sent through the channel.
        dpi: resolution of the PNG figures.
        overrides: scenario overrides every run takes (``--set``, e.g. contacts="solid").
        contour_forces: "exact" (the K-point sums) or "grid" (the tabulated fields,
            ``swarm_env.contour_field``); the verdicts must agree.
    """

    seeds: int = 5
    quick: bool = False
    convergence_horizon: float = 300.0
    transition_horizon: float = 60.0
    obstacles_horizon: float = 150.0
    moving_horizon: float = 200.0
    channel_horizon: float = 320.0
    shapes: tuple[str, ...] = ("triangle", "square", "pentagon", "star")
    channel_shapes: tuple[str, ...] = ("square", "triangle")
    dpi: int = 90
    contour_forces: str = "exact"
    overrides: dict = field(default_factory=dict)

    @classmethod
    def for_mode(
        cls, quick: bool = False, seeds: int | None = None, contour_forces: str = "exact"
    ) -> Settings:
        """The full settings, or the quick ones (2 seeds, horizons cut to about a third)."""
        Variants(contour_forces=contour_forces)  # validates it, with the env's own message
        if quick:
            return cls(
                seeds=2 if seeds is None else int(seeds),
                quick=True,
                contour_forces=contour_forces,
                convergence_horizon=60.0,
                transition_horizon=60.0,
                obstacles_horizon=120.0,
                moving_horizon=100.0,
                channel_horizon=280.0,
            )
        return cls(seeds=5 if seeds is None else int(seeds), contour_forces=contour_forces)


#: overrides every simulated run of this process takes (``swarm-env reproduce --set``, e.g.
#: {"contacts": "solid"}); set by ``baselines.reproduce`` from ``Settings.overrides``
WORLD_OVERRIDES: dict[str, Any] = {}


@dataclass
class Run:
    """The record of one batched run of the paper's controller.

    Shapes: times (T + 1,); positions (T + 1, E, N, 2); inside, contact (T + 1, E, N) bool;
    contours (T + 1, E, M, 2) world-frame vertices (padded); origin, velocity (T + 1, E, 2);
    compression, pressure (T + 1, E); probe name -> (T + 1,) force magnitudes of one robot;
    final_forces name -> (E, N, 2) the controller's components at the end.
    """

    scenario: Any
    times: np.ndarray
    positions: np.ndarray
    inside: np.ndarray
    contact: np.ndarray
    contours: np.ndarray
    origin: np.ndarray
    velocity: np.ndarray
    compression: np.ndarray
    pressure: np.ndarray
    metrics: list[dict]
    obstacles: list[np.ndarray]
    probe: dict[str, np.ndarray] = field(default_factory=dict)
    final_forces: dict[str, np.ndarray] = field(default_factory=dict)
    seconds: float = 0.0


PROBE_FORCES = ("attraction", "repulsion", "member", "obstacle", "total")


class ExactController:
    """The paper's controller as a policy for ``baselines.rollout``: the core's own float64
    ``controller_actions()`` (``PotentialFieldPolicy`` reads the same force from the float32
    observation; the experiments keep the full precision)."""

    def __init__(self, core) -> None:
        self.core = core

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        return self.core.controller_actions().reshape(-1, 2), state


class StateRecorder:
    """A ``baselines.rollout`` recorder of the whole state of every world at every step (see
    ``Run``), and optionally the force components of one (world, robot)."""

    def __init__(self, core, probe: tuple[int, int] | None = None) -> None:
        T, E, N = core.max_cycles, core.num_worlds, core.num_robots
        M = core.world.contour_vertices.shape[1]
        self.probe = probe
        self.k = 0
        self.times = np.empty(T + 1)
        self.arrays = {
            "positions": np.empty((T + 1, E, N, 2)),
            "inside": np.empty((T + 1, E, N), dtype=bool),
            "contact": np.empty((T + 1, E, N), dtype=bool),
            "contours": np.empty((T + 1, E, M, 2)),
            "origin": np.empty((T + 1, E, 2)),
            "velocity": np.empty((T + 1, E, 2)),
            "compression": np.empty((T + 1, E)),
            "pressure": np.empty((T + 1, E)),
        }
        self.forces = {k: np.empty(T + 1) for k in PROBE_FORCES} if probe is not None else {}

    def start(self, core) -> None:
        self.k = 0
        self._record(core)

    def step(self, core, active: np.ndarray) -> None:
        self.k += 1
        self._record(core)

    def finish(self, core, world: int) -> dict:
        return {}

    def _record(self, core) -> None:
        k, w, rec = self.k, core.world, self.arrays
        self.times[k] = w.time[0]
        rec["positions"][k] = w.positions
        rec["inside"][k] = w.inside
        rec["contact"][k] = core.obstacle_contact
        rec["contours"][k] = w.contour_vertices
        rec["origin"][k] = w.origin
        rec["velocity"][k] = w.target_velocity
        rec["compression"][k] = w.compression
        rec["pressure"][k] = w.pressure
        if self.probe is not None:
            e, r = self.probe
            comps = potential_field_components(w, core.scenario.params, core.scenario.variants)
            for name in PROBE_FORCES[:-1]:
                self.forces[name][k] = np.linalg.norm(comps[name][e, r])
            self.forces["total"][k] = np.linalg.norm(sum(comps[n][e, r] for n in comps))


def simulate(scenario: str, seeds: int, probe: tuple[int, int] | None = None, **overrides) -> Run:
    """Run the paper's controller on ``seeds`` worlds of a scenario for its whole horizon.

    One ``baselines.rollout.rollout`` of ``ExactController`` with a ``StateRecorder``.

    Args:
        scenario: a registered scenario name.
        seeds: E, the number of worlds (world i seeded FIRST_SEED + i).
        probe: (world, robot) whose force components are recorded each step (Figs. 3, 8b).
        overrides: scenario overrides (shape, horizon, attraction, ...).
    """
    start = time.perf_counter()
    core = make_core(scenario, seeds, converge_speed=0.0, **{**WORLD_OVERRIDES, **overrides})
    recorder = StateRecorder(core, probe)
    metrics = rollout(
        core, ExactController(core), range(FIRST_SEED, FIRST_SEED + seeds), recorders=[recorder]
    )
    world, sc = core.world, core.scenario
    return Run(
        scenario=sc,
        times=recorder.times,
        metrics=metrics,
        obstacles=[np.array(o) for o in world.obstacle_polygons],
        probe=recorder.forces,
        final_forces=potential_field_components(world, sc.params, sc.variants),  # (E, N, 2) each
        seconds=time.perf_counter() - start,
        **recorder.arrays,
    )


def first_true(mask: np.ndarray, times: np.ndarray) -> np.ndarray:
    """First time each column of ``mask`` (T, ...) is True, NaN if never."""
    any_ = mask.any(axis=0)
    idx = np.argmax(mask, axis=0)
    return np.where(any_, times[idx], np.nan)


def subsampled(positions: np.ndarray) -> np.ndarray:
    """Every PLOT_EVERY-th recorded state of one world's paths (T + 1, N, 2), and the last."""
    return np.concatenate([positions[::PLOT_EVERY], positions[-1:]])


# ====================================================================== statistics (baselines.stats)
def mean_std(values, low: float | None = None, high: float | None = None) -> dict[str, Any]:
    """``baselines.stats.summarize`` of the runs whose value is defined (None and non-finite
    values left out), as a JSON-ready dict: mean, std (ddof = 1; None for one run), n, the 95%
    interval low/high clipped to [low, high], its method, and ``of``, the number of runs."""
    kept = [None if v is None or not math.isfinite(float(v)) else float(v) for v in values]
    d = summarize(kept, low=low, high=high).to_dict()
    d["of"] = len(kept)
    return {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in d.items()}


STANDARD_METRICS = (
    "inside_fraction_tail",
    "inside_fraction",
    "all_inside_time",
    "collisions",
    "min_separation",
    "obstacle_contacts",
    "uniformity",
)


def summarise(metrics: list[dict]) -> dict[str, dict]:
    """The standard metrics over seeds (``mean_std``, intervals clipped to each metric's range
    from ``baselines.stats.METRIC_RANGES``): name -> {"mean", "std", "n", "low", "high", ...}."""
    return {
        name: mean_std([m[name] for m in metrics], *METRIC_RANGES.get(name, (None, None)))
        for name in STANDARD_METRICS
    }


def row(case: str, variant: str, run: Run, extra: dict[str, Any], note: str = "") -> dict[str, Any]:
    """One row of the results table: the standard metrics over seeds and the case's numbers."""
    return {
        "case": case,
        "variant": variant,
        "runs": len(run.metrics),
        "horizon_s": float(run.scenario.horizon),
        "stats": summarise(run.metrics),
        "per_seed": run.metrics,
        "extra": extra,
        "extra_text": note,
        "seconds": round(run.seconds, 1),
    }


def find(rows: list[dict], case: str, variant: str | None = None) -> list[dict]:
    """The rows of a case (and of a variant, by prefix)."""
    return [r for r in rows if r["case"] == case and (variant is None or r["variant"].startswith(variant))]


# ====================================================================== figures
def figure(figsize: tuple[float, float], dpi: float):
    """A headless matplotlib Figure (no pyplot)."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, dpi=dpi, layout="constrained")


def save(fig, out: Path, name: str) -> str:
    """Write ``fig`` to out/name at its own dpi; returns ``name``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / name, dpi=fig.dpi)
    return name


def trajectory_figure(
    traj: np.ndarray,
    contours: list[np.ndarray],
    labels: list[str],
    obstacles: list[np.ndarray],
    inside: np.ndarray,
    title: str,
    out: Path,
    name: str,
    dpi: float,
    extra=None,
) -> str:
    """One world's paths with ``swarm_env.plots.plot_trajectories`` (Figs. 6-9 style); the
    contours after the first in distinct colours; ``extra(ax)`` draws more."""
    from swarm_env.plots import plot_trajectories

    fig = plot_trajectories(
        traj,
        [geometry.unique_vertices(c) for c in contours],
        obstacles,
        title,
        contour_labels=labels,
        inside=inside,
        figsize=(5.5, 5.5),
        dpi=dpi,
    )
    ax = fig.axes[0]
    ax.title.set_fontsize("small")
    styles = (("tab:green", "--"), ("tab:purple", "-."), ("tab:brown", ":"), ("0.45", "--"))
    for line, (colour, ls) in zip(ax.lines[1 : len(contours)], styles, strict=False):
        line.set_color(colour)  # tell the earlier contours apart
        line.set_linestyle(ls)
    if extra is not None:
        extra(ax)
    ax.legend(loc="best", fontsize="x-small", framealpha=0.8)
    return save(fig, out, name)
