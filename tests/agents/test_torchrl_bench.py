"""FormationBench's TorchRL arms (mappo, ippo, mappo_residual): a tiny unit of each trains through
the run layer's torchrl backend and evaluates like the other arms."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from agents.bench.arms import ARMS, TORCHRL_ARMS, Arm, get_arm  # noqa: E402
from agents.bench.protocol import PPOSettings, Unit, run_unit, train_args, unit_dir  # noqa: E402
from agents.bench.tasks import HELD_OUT_SEEDS, get_task  # noqa: E402

TINY = PPOSettings(num_worlds=2, n_steps=8, n_minibatches=2, n_epochs=1, net_arch=(8, 8))


@pytest.mark.parametrize("arm", ["mappo", "ippo", "mappo_residual"])
def test_a_tiny_torchrl_unit_trains_and_evaluates(tmp_path, arm, short_chatter):  # chatter on short episodes
    from agents.runs.config import read_config
    from agents.runs.resolve import resolve

    torch.set_num_threads(1)
    unit = Unit("chatter", arm, 0, budgets=(0, 900), eval_seeds=HELD_OUT_SEEDS[:1], ppo=TINY)
    evals = run_unit(unit, tmp_path, log=lambda _line: None)
    assert [e["budget"] for e in evals] == [0, 900]
    assert evals[0]["timesteps"] < evals[1]["timesteps"]  # the second budget resumed the first
    assert all(0.0 <= e["score"] <= 1.0 for e in evals)
    folder = unit_dir(tmp_path, unit)
    config = read_config(folder)
    assert config.backend == "torchrl" and config.options["algo"] == get_arm(arm).algo
    assert config.extra["arm"] == arm and config.options["world_seed"] is not None
    resolved = resolve(folder)
    assert resolved.model_path.name == "model.pt" and resolved.residual == get_arm(arm).residual
    assert run_unit(unit, tmp_path, log=lambda _line: None) == evals  # a rerun has nothing left to do


def test_torchrl_arms_get_the_same_settings_as_ppo(tmp_path):
    task = get_task("chatter")
    unit = Unit("chatter", "mappo", 3)
    mappo = train_args(unit, task, get_arm("mappo"), tmp_path, 200_000)
    ppo = train_args(Unit("chatter", "ppo", 3), task, ARMS["ppo"], tmp_path, 200_000)
    same = ("scenario", "residual", "timesteps", "seed", "overrides", "learning_rate", "gamma", "net_arch",
            "log_std_init", "num_worlds", "world_seed", "n_steps", "n_epochs", "norm_reward")  # fmt: skip
    assert {k: getattr(mappo, k) for k in same} == {k: getattr(ppo, k) for k in same}
    assert mappo.algo == "mappo" and mappo.critic_input == "state"  # the centralised critic on env.state()
    assert train_args(unit, task, get_arm("ippo"), tmp_path, 1).algo == "ippo"
    assert set(TORCHRL_ARMS) == {"mappo", "ippo", "mappo_residual"}


@pytest.mark.parametrize(
    "changes,match",
    [({"critic_warmup": 50_000}, "critic_warmup"), ({"scale_ramp": (0.3, 1000)}, "scale_ramp"),
     ({"algo": "ppo"}, "algo 'ppo'"), ({"residual": True, "zero_init": False}, "zero_init")],
)  # fmt: skip
def test_a_torchrl_arm_with_a_lever_the_backend_lacks_raises(changes, match):
    base = dict(backend="torchrl", algo="mappo", residual=False, zero_init=False, critic_warmup=0)
    with pytest.raises(ValueError, match=match):
        Arm("x", **{**base, **changes})
