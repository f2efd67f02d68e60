"""FormationBench's arms: the paper's controller, PPO from scratch, and residual PPO with the
levers the residual-RL literature uses, each named so that the ablation can compare them.

| arm               | applied force                         | what differs                                 |
|-------------------|---------------------------------------|----------------------------------------------|
| controller        | the controller's (a zero residual)    | no learning; evaluated once                  |
| go_and_stop       | the controller's until inside, then a | no learning; evaluated once: the scripted    |
|                   | brake (``agents.bench.scripted``)     | bar (a one-line rule a learned arm should    |
|                   |                                       | also beat; it reads the controller's state)  |
| ppo               | a m a_max                             | PPO from scratch, log std 0                  |
| ppo_blind         | a m a_max                             | as ``ppo``, the controller's force zeroed in |
|                   |                                       | the observation (it cannot see the controller)|
| residual          | controller + s a m a_max, s = 1       | zero-initialised action mean, log std -1.5,  |
|                   |                                       | critic warm-up over the first 50,000         |
|                   |                                       | timesteps, residual effort 0.1               |
| residual_s0.3     | s = 0.3                               | otherwise as ``residual``                    |
| residual_ramp     | s grows 0.3 -> 1 over 1,000,000 steps | otherwise as ``residual``                    |
| residual_nowarmup | no critic warm-up                     | otherwise as ``residual``                    |
| residual_noeffort | residual effort 0                     | otherwise as ``residual``                    |
| residual_explore  | log std 0 (std 1, as scratch PPO)     | otherwise as ``residual``                    |
| residual_plain    | s = 1, SB3's default initialisation   | what benchmarks/residual.py ran: no zero     |
|                   | (gain 0.01), log std -1, no warm-up,  | init, no warm-up, no residual effort         |
|                   | no residual effort                    |                                              |
| mappo             | a m a_max                             | TorchRL MAPPO from scratch (shared actor,    |
|                   |                                       | centralised critic on ``env.state()``),      |
|                   |                                       | otherwise as ``ppo``                         |
| ippo              | a m a_max                             | TorchRL IPPO from scratch (per-robot critic) |
| mappo_residual    | controller + s a m a_max, s = 1       | MAPPO with ``residual``'s levers but no      |
|                   |                                       | critic warm-up (the TorchRL backend has none)|

Every arm trains through its ``backend`` of the run layer (``agents.runs.backend``): "sb3"
(PPO, ``agents.sb3``) or "torchrl" (``algo`` "mappo" / "ippo", ``agents.torchrl``), with the same
budgets, network sizes, rollout sizes and evaluation (``agents.bench.protocol``). The TorchRL
backend has no critic warm-up or scale ramp: an arm asking for them there raises.

The levers, as Residual Policy Learning (Silver et al. 2018) and residual RL (Johannink et al.
2019) use them:
- *zero-initialised last layer*: the action mean's weights and bias are 0, so before any update
  the deterministic policy *is* the controller, bit for bit;
- *small initial exploration*: log std -1.5 (std 0.22 of s m a_max);
- *residual scale* s, fixed or ramped (``scale_ramp``: s grows linearly from the first value
  to ``residual_scale`` over the second value's timesteps);
- *critic warm-up* (RPL's burn-in): for the first ``critic_warmup`` timesteps only the value
  function learns (the actor's parameters are frozen), on rollouts of the
  controller with the small exploration noise;
- *residual effort*: the reward term ``residual_effort`` = -w ||c||^2 on the correction c
  itself (``swarm_env.rewards``), not on the applied force.

The main ``residual`` arm's settings were fixed *before* any run, from the literature above (not
tuned on any seed); the ablation (``swarm-env bench --ablation``) measures each lever on
training seeds only (``agents.bench.cli.ABLATION_EVAL_SEEDS``), never on the held-out
evaluation seeds.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

__all__ = [
    "Arm", "ARMS", "V2_BAR_ARMS", "V2_DEFAULT_ARMS", "TORCHRL_ARMS", "ABLATION_ARMS", "FILTERED_ARMS",
    "get_arm", "arm_names", "learns", "scripted_bars",
]  # fmt: skip


@dataclass(frozen=True)
class Arm:
    """One way of controlling the swarm.

    Attributes:
        name: the arm's name.
        learns: False for the scripted controller.
        residual: the action is a correction on top of the controller.
        residual_scale: s, the correction's share of m a_max (the final one with a ramp).
        scale_ramp: (s0, timesteps): s grows linearly from s0 to ``residual_scale`` over the
            first ``timesteps`` of training; None keeps s fixed. Absolute timesteps, so a run
            with another budget follows the same protocol (issue 18 item 6).
        zero_init: zero the action mean's last layer (the policy starts as the controller).
        log_std_init: initial log standard deviation of the Gaussian policy.
        critic_warmup: timesteps at the start of training with the actor frozen (value
            function only).
        residual_effort: weight of the reward term -||c||^2 on the correction c.
        backend: the run layer's backend it trains with ("sb3" or "torchrl").
        algo: the backend's algorithm ("ppo"; "mappo" or "ippo" on torchrl).
        observe_controller: False zeroes the controller's force in the observation
            (``ppo_blind``: scratch PPO that cannot see the controller; issue 18 item 4).
        scripted: the ``agents.bench.scripted.SCRIPTED`` policy a non-learning arm runs
            (None: the controller, a zero residual).
        filtered_from: the arm whose trained policy this arm evaluates through the safety
            filter (``FILTERED_ARMS``); None for an arm that is its own policy.
    """

    name: str
    learns: bool = True
    residual: bool = True
    residual_scale: float = 1.0
    scale_ramp: tuple[float, int] | None = None
    zero_init: bool = True
    log_std_init: float = -1.5
    critic_warmup: int = 50_000
    residual_effort: float = 0.1
    backend: str = "sb3"
    algo: str = "ppo"
    observe_controller: bool = True
    scripted: str | None = None
    filtered_from: str | None = None

    def __post_init__(self) -> None:
        if self.scripted is not None:
            from agents.bench.scripted import scripted_policy

            scripted_policy(self.scripted)  # unknown names raise
            if self.learns or self.residual:
                raise ValueError(f"arm {self.name!r}: a scripted arm neither learns nor is residual")
        algos = {"sb3": ("ppo",), "torchrl": ("mappo", "ippo")}
        if self.algo not in algos.get(self.backend, ()):
            raise ValueError(f"arm {self.name!r}: backend {self.backend!r} with algo {self.algo!r}; "
                             f"choose one of {algos}")  # fmt: skip
        if self.backend == "torchrl" and (
            self.scale_ramp or self.critic_warmup or self.zero_init != self.residual
        ):
            raise ValueError(
                f"arm {self.name!r}: the torchrl backend has no scale_ramp or critic_warmup and "
                "zero-initialises the action mean exactly when residual (zero_init must equal residual)"
            )

    def env_kwargs(self) -> dict:
        """The env options this arm needs (residual flag and scale, the residual effort weight
        is merged into the task's reward weights by the protocol)."""
        blind = {} if self.observe_controller else {"observe_controller": False}
        if not self.residual:
            return {"residual": False, **blind}
        start = self.scale_ramp[0] if self.scale_ramp else self.residual_scale
        return {"residual": True, "residual_scale": float(start), **blind}

    def eval_env_options(self) -> dict:
        """The env options added at evaluation only: ``safety_filter=True`` for a filtered arm
        (``agents.bench.evaluate(..., env_options=...)``), nothing otherwise."""
        return {"safety_filter": True} if self.filtered_from is not None else {}

    def scale_at(self, timesteps: int) -> float:
        """s after ``timesteps`` of training (the ramp, or the fixed scale)."""
        if self.scale_ramp is None:
            return self.residual_scale
        s0, length = self.scale_ramp
        x = min(1.0, timesteps / max(1.0, float(length)))
        return float(s0 + (self.residual_scale - s0) * x)

    def to_dict(self) -> dict:
        return asdict(self)


_RESIDUAL = Arm("residual")
ARMS: dict[str, Arm] = {
    "controller": Arm("controller", learns=False, residual=True, critic_warmup=0, residual_effort=0.0),
    # the scripted bar: the controller, then brake once inside (issue 18's go-and-stop case)
    "go_and_stop": Arm(
        "go_and_stop",
        learns=False,
        residual=False,
        zero_init=False,
        log_std_init=0.0,
        critic_warmup=0,
        residual_effort=0.0,
        scripted="go_and_stop",
    ),  # fmt: skip
    "ppo": Arm(
        "ppo", residual=False, zero_init=False, log_std_init=0.0, critic_warmup=0, residual_effort=0.0
    ),
    # scratch PPO that cannot see the controller: its force slice of the observation is zero
    "ppo_blind": Arm(
        "ppo_blind",
        residual=False,
        zero_init=False,
        log_std_init=0.0,
        critic_warmup=0,
        residual_effort=0.0,
        observe_controller=False,
    ),  # fmt: skip
    "residual": _RESIDUAL,
}


def _bar(name: str) -> Arm:
    return Arm(name, learns=False, residual=False, zero_init=False, log_std_init=0.0, critic_warmup=0,
               residual_effort=0.0, scripted=name)  # fmt: skip


#: FormationBench v2's scripted bars beside the controller (``agents.bench.v2.bars``: observation
#: only): hold_inside, and the per-task rule (spread on cover, wall_follow on maze)
V2_BAR_ARMS: dict[str, Arm] = {"hold_inside": _bar("hold_inside"), "task_rule": _bar("task_rule")}
#: ``swarm-env bench``'s default arms under protocol v2
V2_DEFAULT_ARMS = ("controller", "hold_inside", "task_rule", "ppo", "residual")

#: the TorchRL arms (issue 20): ``--arms ...,mappo,ippo,mappo_residual`` (not in the default arms:
#: they need the torchrl extra)
TORCHRL_ARMS: dict[str, Arm] = {
    # scratch PPO's settings (``ARMS["ppo"]``) on the TorchRL backend
    "mappo": replace(ARMS["ppo"], name="mappo", backend="torchrl", algo="mappo"),
    "ippo": replace(ARMS["ppo"], name="ippo", backend="torchrl", algo="ippo"),
    "mappo_residual": Arm("mappo_residual", backend="torchrl", algo="mappo", critic_warmup=0),
}
ABLATION_ARMS: dict[str, Arm] = {
    "residual_s0.3": Arm("residual_s0.3", residual_scale=0.3),
    "residual_ramp": Arm("residual_ramp", scale_ramp=(0.3, 1_000_000)),
    "residual_nowarmup": Arm("residual_nowarmup", critic_warmup=0),
    "residual_noeffort": Arm("residual_noeffort", residual_effort=0.0),
    "residual_explore": Arm("residual_explore", log_std_init=0.0),
    "residual_plain": Arm(
        "residual_plain", zero_init=False, log_std_init=-1.0, critic_warmup=0, residual_effort=0.0
    ),
}

#: The safety-filtered arms (issue 35): the same policy as ``filtered_from``, its forces passed
#: through ``swarm_env.safety`` (``safety_filter=True``) *at evaluation only*. Filtered at
#: evaluation, not trained with the filter, because (1) it costs no training: the base arm's
#: trained units are evaluated again, so the filtered and unfiltered numbers are of one policy
#: and differ only by the filter; (2) the filter is then a certificate a user adds to any trained
#: policy, which is the claim to test; training through it would change what the policy learns
#: (a policy may learn to lean on the filter) and need its own budget of units. The protocol
#: runs them from the base arm's checkpoints with ``eval_env_options()`` merged into the
#: evaluation options; they are not among ``arm_names()`` until it does.
FILTERED_ARMS: dict[str, Arm] = {
    f"{base}_filtered": replace(ARMS[base], name=f"{base}_filtered", filtered_from=base)
    for base in ("controller", "ppo", "residual")
}


def arm_names(ablation: bool = False) -> list[str]:
    """The main arms, the TorchRL arms and (``ablation``) the ablation arms."""
    return list(ARMS) + list(V2_BAR_ARMS) + list(TORCHRL_ARMS) + (list(ABLATION_ARMS) if ablation else [])


def get_arm(name: str) -> Arm:
    """The arm called ``name`` (a main arm or an ablation arm); unknown names raise."""
    found = ARMS.get(name) or V2_BAR_ARMS.get(name) or TORCHRL_ARMS.get(name) or ABLATION_ARMS.get(name)
    if found is None:
        import difflib

        valid = arm_names(ablation=True)
        near = difflib.get_close_matches(name, valid, n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise ValueError(f"unknown arm {name!r}{hint}; arms: {valid}")
    return found


def learns(arm: str) -> bool:
    """True for a learning arm; an arm this checkout does not define (``ppo_blind``, ``mappo``,
    ``ippo`` from other branches, read from results) learns unless it is the controller."""
    try:
        return bool(get_arm(arm).learns)
    except ValueError:
        return arm != "controller"


def scripted_bars(arms) -> list[str]:
    """The scripted arms among ``arms`` other than the controller (the bars a learned arm is
    also held against; ``go_and_stop``)."""
    out = []
    for a in arms:
        try:
            if get_arm(a).scripted is not None:
                out.append(a)
        except ValueError:  # an arm this checkout does not define, read from results
            pass
    return out
