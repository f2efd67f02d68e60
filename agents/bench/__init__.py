"""FormationBench: tasks where the paper's controller fails in known ways, the arms that try to
beat it (PPO from scratch, residual PPO), a protocol and its statistics.

    swarm-env bench --quick                         # one task, one seed, a few thousand steps
    swarm-env bench --out docs/bench                # the whole suite (about 90 min on 2 cores)

Modules: ``scores`` (one score per episode, as rollout recorders), ``tasks`` (the tasks),
``arms`` (controller, ppo, residual and the residual ablation), ``residual`` (the levers during
training), ``protocol`` (train to budgets, evaluate on held-out seeds; resumable units),
``aggregate`` (rliable statistics), ``report`` (results.md, results.json, figures), ``cli``.
"""
