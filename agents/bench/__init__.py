"""FormationBench: tasks where the paper's controller fails in known ways, the arms that try to
beat it (PPO from scratch, residual PPO), a protocol and its statistics.

    swarm-env bench --quick                         # one task, one seed, a few thousand steps
    swarm-env bench --out docs/bench                # the whole suite (about 90 min on 2 cores)

Modules: ``scores`` (one score per episode, as rollout recorders), ``tasks`` (the tasks),
``arms`` (controller, ppo, residual and the residual ablation), ``residual`` (the levers during
training), ``protocol`` (train to budgets, evaluate on held-out seeds; resumable units),
``aggregate`` (rliable statistics), ``report`` (results.md, results.json, figures), ``cli``,
``evaluate`` (``agents.bench.evaluate(policy, task)``: anyone's policy on a task's held-out seeds).
"""

from agents.bench.evaluate import evaluate, evaluate_run_or_name

__all__ = ["evaluate", "evaluate_run_or_name"]
