"""Extension points: observation and reward terms registered from user code.

The env's own observation layout (``swarm_env.observations``) and reward terms
(``swarm_env.rewards``) are fixed and documented; a researcher adds more without editing
``core.py``, the way VMAS scenarios add ``observation`` / ``reward`` hooks:

    from swarm_env import formation_v1, terms

    def depth(view):                        # (E, N) per robot, unweighted
        return -view.signed_distance / view.distance_scale[:, None]

    def clock(view):                        # (E, N, 1) in [-1, 1]
        t = view.time / view.scenario.horizon
        return np.broadcast_to(t[:, None, None], (view.num_worlds, view.num_robots, 1))

    terms.register_reward_term("depth", depth)
    terms.register_observation_term("clock", 1, clock)

    env = formation_v1.parallel_env("convergence", extra_rewards={"depth": 0.5}, extra_observations=("clock",))

A term is opt-in per env (``extra_observations``: names, appended in that order after the
built-in layout, so every built-in slice keeps its index; ``extra_rewards``: name -> weight,
added to the reward and reported in ``infos``' ``reward_terms``), so registering one never
changes an env that does not ask for it. Term functions receive the step's
``swarm_env.step.StepView``, a frozen dataclass of read-only arrays with declared fields
(``positions``, ``velocities``, ``inside``, ``signed_distance``, ``nearest_contour``,
``obstacle_contact``, ``controller_force``, ``controller_action``, ``pairs``, ``time``,
``distance_scale``, ``scenario`` ...; docs/extending.md lists them), and must be batched (no
Python loop over robots). New scenarios need no hook: ``swarm_env.scenarios.register`` /
``derive`` (see docs/extending.md).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from swarm_env.step import StepView

__all__ = [
    "ObservationTerm",
    "RewardTerm",
    "OBSERVATION_TERMS",
    "REWARD_TERMS",
    "register_observation_term",
    "register_reward_term",
    "observation_term",
    "reward_term",
    "evaluate_observation_term",
    "evaluate_reward_term",
]


@dataclass(frozen=True)
class ObservationTerm:
    """``fn(view) -> (E, N, size)`` values in [-1, 1], appended to every robot's observation
    (``view`` the step's ``StepView``)."""

    name: str
    size: int
    fn: Callable[[StepView], np.ndarray]


@dataclass(frozen=True)
class RewardTerm:
    """``fn(view) -> (E, N)`` per-robot values (``view`` the step's ``StepView``); the env
    multiplies them by their weight."""

    name: str
    fn: Callable[[StepView], np.ndarray]


OBSERVATION_TERMS: dict[str, ObservationTerm] = {}
REWARD_TERMS: dict[str, RewardTerm] = {}


def _check_name(name: str, taken: dict, kind: str, reserved: tuple[str, ...] = ()) -> None:
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"a {kind} term name must be an identifier, got {name!r}")
    if name in reserved:
        raise ValueError(f"{name!r} is a built-in {kind} term; choose another name")
    if name in taken:
        raise ValueError(f"{kind} term {name!r} is already registered; pass replace=True to redefine it")


def register_observation_term(
    name: str, size: int, fn: Callable[[StepView], np.ndarray], *, replace: bool = False
) -> ObservationTerm:
    """Make an observation term available to envs under ``name`` (enable it per env with
    ``extra_observations=(name, ...)``). ``size`` features per robot; returns the term."""
    if not replace:
        _check_name(name, OBSERVATION_TERMS, "observation")
    if isinstance(size, bool) or int(size) != size or size < 1:
        raise ValueError(f"observation term {name!r}: size must be a positive integer, got {size!r}")
    if not callable(fn):
        raise TypeError(f"observation term {name!r}: fn must be callable view -> (E, N, size), got {fn!r}")
    term = ObservationTerm(name, int(size), fn)
    OBSERVATION_TERMS[name] = term
    return term


def register_reward_term(
    name: str, fn: Callable[[StepView], np.ndarray], *, replace: bool = False
) -> RewardTerm:
    """Make a reward term available to envs under ``name`` (enable it per env with
    ``extra_rewards={name: weight}``); returns the term."""
    from swarm_env.rewards import RewardWeights

    if not replace:
        _check_name(name, REWARD_TERMS, "reward", tuple(RewardWeights.__dataclass_fields__))
    if not callable(fn):
        raise TypeError(f"reward term {name!r}: fn must be callable view -> (E, N), got {fn!r}")
    term = RewardTerm(name, fn)
    REWARD_TERMS[name] = term
    return term


def _lookup(name: str, registry: dict, kind: str):
    if name not in registry:
        import difflib

        near = difflib.get_close_matches(str(name), sorted(registry), n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise ValueError(
            f"unknown {kind} term {name!r}{hint}; registered: {sorted(registry)} (see swarm_env.terms)"
        )
    return registry[name]


def observation_term(name: str) -> ObservationTerm:
    """The registered observation term ``name``; ValueError listing the registered ones."""
    return _lookup(name, OBSERVATION_TERMS, "observation")


def reward_term(name: str) -> RewardTerm:
    """The registered reward term ``name``; ValueError listing the registered ones."""
    return _lookup(name, REWARD_TERMS, "reward")


def _checked(name: str, values: Any, shape: tuple[int, ...]) -> np.ndarray:
    a = np.asarray(values, dtype=np.float64)
    if a.shape != shape:
        raise ValueError(f"term {name!r} returned shape {a.shape}, expected {shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"term {name!r} returned non-finite values")
    return a


def evaluate_observation_term(term: ObservationTerm, view: StepView) -> np.ndarray:
    """``term.fn(view)`` checked: shape (E, N, size), finite and inside [-1, 1] (the
    observation space's bounds: out-of-range values raise rather than being clipped; only
    round-off of 1e-9 beyond a bound is)."""
    a = _checked(term.name, term.fn(view), (view.num_worlds, view.num_robots, term.size))
    if np.abs(a).max(initial=0.0) > 1.0 + 1e-9:  # beyond round-off (a clock at t = horizon)
        raise ValueError(
            f"observation term {term.name!r} returned values outside [-1, 1] (max |x| = {np.abs(a).max():g}); "
            "scale it into the observation space"
        )
    return np.clip(a, -1.0, 1.0)  # only round-off is clipped


def evaluate_reward_term(term: RewardTerm, view: StepView) -> np.ndarray:
    """``term.fn(view)`` checked: shape (E, N) and finite."""
    return _checked(term.name, term.fn(view), (view.num_worlds, view.num_robots))
