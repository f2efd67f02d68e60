"""The safety filter outside the env: a PettingZoo wrapper that filters any policy's actions.

``safety_filter=True`` filters inside the core, for every front end; this wrapper is for an env
built without it (one you do not construct yourself, or to compare filtered and unfiltered runs
of one env). Before each step it reads the env's current state, passes the actions' forces
through ``swarm_env.safety.SafetyFilter`` and hands the env the filtered actions (force over
m a_max; an action the filter leaves alone is passed on unchanged, bit for bit).

    from swarm_env import formation_v1
    from swarm_env.safety_wrapper import SafetyFilterWrapper
    env = SafetyFilterWrapper(formation_v1.parallel_env("bench_crowd"), safety_margin=0.25)
    obs, infos = env.reset(seed=0)
    obs, rewards, terms, truncs, infos = env.step({a: env.action_space(a).sample() for a in env.agents})
    env.filter_metrics()  # {"filter_intervention_rate": ..., "filter_mean_correction": ..., ...}

Only for envs whose action is the force (``residual=False``): a residual env's action is a scaled
correction bounded to [-1, 1], which cannot carry an arbitrary filtered force; use
``safety_filter=True`` there.
"""

from __future__ import annotations

import numpy as np
from pettingzoo.utils.wrappers import BaseParallelWrapper

from swarm_env.safety import DEFAULT_GAIN, DEFAULT_MARGIN, FILTER_METRICS, SafetyConfig, SafetyFilter

__all__ = ["SafetyFilterWrapper"]


class SafetyFilterWrapper(BaseParallelWrapper):
    """Filter the actions of a ``formation_v1.parallel_env`` through the barrier certificates.

    Args:
        env: a ``formation_v1.parallel_env`` (or a wrapper of one) with ``residual=False`` and
            without ``safety_filter=True``.
        safety_margin, safety_gain: as the env options of that name (``swarm_env.safety``).

    Raises:
        ValueError: a residual env, an env already filtered, or a bad margin or gain.
    """

    def __init__(self, env, *, safety_margin: float = DEFAULT_MARGIN, safety_gain: float = DEFAULT_GAIN):
        super().__init__(env)
        core = env.unwrapped.core
        if core.config.residual:
            raise ValueError(
                "SafetyFilterWrapper needs residual=False (a residual action cannot carry the filtered "
                "force); build the env with safety_filter=True instead"
            )
        if core.safety_filter is not None:
            raise ValueError("the env already filters its forces (safety_filter=True)")
        config = SafetyConfig(safety_filter=True, safety_margin=safety_margin, safety_gain=safety_gain)
        self.safety = SafetyFilter.for_core(core, config)
        self._counts = np.zeros(4)  # robot-steps, changed, correction sum, infeasible

    def reset(self, seed=None, options=None):
        self._counts[:] = 0.0
        return self.env.reset(seed=seed, options=options)

    def step(self, actions: dict):
        core = self.env.unwrapped.core
        agents = list(self.env.agents)
        if not isinstance(actions, dict) or sorted(actions) != sorted(agents):
            return self.env.step(actions)  # the env's own checks raise, naming the problem
        batch = core.validate_actions(np.asarray([actions[a] for a in agents], dtype=np.float64)[None])
        view = core.view
        force = core.applied_force(batch)
        filtered, stats = self.safety.filter(view.positions, view.velocities, force, view.pairs)
        changed = stats.changed[0]
        self._counts += (len(agents), changed.sum(), stats.correction[0].sum(), stats.infeasible[0].sum())
        out = {a: filtered[0, i] / core.max_force if changed[i] else actions[a] for i, a in enumerate(agents)}
        return self.env.step(out)

    def filter_metrics(self) -> dict[str, float]:
        """The episode's ``FILTER_METRICS`` so far, as ``safety_filter=True`` reports them."""
        steps, changed, correction, infeasible = self._counts
        total = max(steps, 1.0)
        return dict(
            zip(
                FILTER_METRICS,
                (float(changed / total), float(correction / total), float(infeasible / total)),
                strict=True,
            )
        )
