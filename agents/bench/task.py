"""FormationBench's task record (``Task``, ``EvalCase``) and the constants every protocol
version shares: the reward and v1's held-out seeds. ``agents.bench.tasks`` (v1) and
``agents.bench.v2.tasks`` build their tasks from it; both re-export these names."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from swarm_env.scenarios import Scenario

__all__ = ["Task", "EvalCase", "REWARD_WEIGHTS", "HELD_OUT_SEEDS"]

#: The same reward for every task, fixed before any training (the residual benchmark's):
#: being inside is the measure itself; progress lets the from-scratch arm find the shape;
#: a collision costs ten steps of being inside; the team term only adds noise to
#: independent credit.
REWARD_WEIGHTS = {
    "inside": 1.0,
    "progress": 1.0,
    "collision": 10.0,
    "obstacle": 1.0,
    "effort": 0.01,
    "team": 0.0,
}

#: Evaluation seeds: 20 episodes, never seen in training (training worlds are seeded from
#: ``agents.bench.protocol.TRAIN_WORLD_SEED_BASE`` = 1,000,000 up, the ablation's from 3,000,000).
HELD_OUT_SEEDS = tuple(range(100_000, 100_020))


@dataclass(frozen=True)
class EvalCase:
    """One evaluation setting of a task: a scenario and overrides (held-out shape or size)."""

    name: str
    scenario: str
    overrides: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Task:
    """A benchmark task.

    Attributes:
        name: the task's name (``swarm-env bench --tasks NAME``).
        scenario: the registered scenario trained on.
        failure: the controller's failure this task targets, and where it is documented.
        layout: why this layout (and not another) was chosen.
        score_doc: the score's definition, fixed before any training.
        make_score: scenario -> a fresh recorder for ``baselines.rollout.rollout``.
        train_overrides: env options for training on top of the scenario (generalize's
            per-episode shape distribution).
        eval_cases: the evaluation settings (default: the scenario itself); the task's score
            is their mean.
        budgets: the evaluation budgets when not the protocol's all (generalize: its seven
            evaluation cases cost seven evaluations each, so it is evaluated at fewer points).
        held_out_seeds: the task's own evaluation seeds (v2's tasks); None: ``HELD_OUT_SEEDS``.
        score_range: the score's bounds, used to clip its interval (v2's scores have no lower
            bound: base minus an unclipped harm).
    """

    name: str
    scenario: str
    failure: str
    layout: str
    score_doc: str
    make_score: Callable[[Scenario], object]
    train_overrides: dict = field(default_factory=dict)
    eval_cases: tuple[EvalCase, ...] = ()
    budgets: tuple[int, ...] | None = None
    held_out_seeds: tuple[int, ...] | None = None
    score_range: tuple[float | None, float | None] = (0.0, 1.0)

    def cases(self) -> tuple[EvalCase, ...]:
        return self.eval_cases or (EvalCase("default", self.scenario, {}),)

    def budgets_within(self, budgets: tuple[int, ...]) -> tuple[int, ...]:
        """A run's budgets, restricted to the task's own evaluation points when it has them
        (the run's last budget when none of them is among the task's)."""
        budgets = tuple(budgets)
        if self.budgets is None or not budgets:
            return budgets
        return tuple(b for b in budgets if b in self.budgets) or (budgets[-1],)

    def eval_seeds(self) -> tuple[int, ...]:
        """The task's held-out evaluation seeds."""
        return tuple(HELD_OUT_SEEDS if self.held_out_seeds is None else self.held_out_seeds)

    def env_kwargs(self, **extra) -> dict:
        """Training env options: the reward, the task's training overrides and ``extra``."""
        return {"reward_weights": dict(REWARD_WEIGHTS), **self.train_overrides, **extra}
