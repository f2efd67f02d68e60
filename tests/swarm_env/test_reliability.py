"""Issue 22, the env side: every value validation accepts stays finite, memory and time are
bounded before they are spent, and every user error is one line naming the option.

Each case of the issue is reproduced here first as the user met it (``parallel_env`` or
``--set``), then the fuzz test and the soak: the fast forms run in ``make test``, the long soak
is marked ``expensive``.
"""

from __future__ import annotations

import math
import time
import traceback

import numpy as np
import pytest

from swarm_env import contour_field, formation_v1
from swarm_env.overrides import parse_overrides
from swarm_env.scenarios import Layout, Scenario, make_scenario
from swarm_env.validation import LIMITS, MAX_VERTICES, NonFiniteStateError
from swarm_env.vector import SwarmVectorEnv
from swarm_env.world import Channel, TargetMotion

SMALL = {"num_robots": 4, "max_cycles": 5}
HUGE = 10**400  # what `--set k_a=1000...` (401 digits) parses to


def _one_line_by_us(err: BaseException, *words: str) -> None:
    """Our TypeError/ValueError, raised in swarm_env, one line, naming every word."""
    frames = traceback.extract_tb(err.__traceback__)
    assert frames and "/swarm_env/" in frames[-1].filename, traceback.format_exception(err)
    text = str(err)
    assert "\n" not in text and len(text) < 600, text
    for w in words:
        assert w in text, f"{w!r} not in {text!r}"


def _run_finite(env, steps: int = 3) -> None:
    """Reset and step ``env`` (PettingZoo) with actions outside the Box: obs, rewards, state finite."""
    obs, _ = env.reset(seed=0)
    assert all(np.isfinite(o).all() for o in obs.values())
    assert np.isfinite(env.state()).all()
    rng = np.random.default_rng(0)
    for _ in range(steps):
        if not env.agents:
            break
        obs, rewards, *_ = env.step({a: rng.uniform(-10, 10, 2).astype(np.float32) for a in env.agents})
        assert all(np.isfinite(o).all() for o in obs.values())
        assert all(math.isfinite(r) for r in rewards.values())
        assert np.isfinite(env.state()).all()


# ---------------------------------------------------------------- item 2: finite by construction
@pytest.mark.parametrize(
    ("overrides", "words"),
    [
        ({"sensing_radius": 1e-308}, ["sensing_radius", "out of range"]),  # 344 NaN observations before
        ({"radius_range": (1e-300, 1e-300)}, ["radius_range", "out of range"]),  # inf in state() before
        ({"origin": (1e300, 0)}, ["origin", "1e+07"]),  # inf, blamed on dt, substeps, radius before
        ({"distance_scale": 1e-300}, ["distance_scale"]),
    ],
)
def test_values_that_overflowed_are_refused_naming_the_option(overrides, words):
    with pytest.raises(ValueError) as err:
        formation_v1.parallel_env("convergence", **overrides, **SMALL)
    _one_line_by_us(err.value, *words)


def test_a_target_that_travels_out_of_range_is_refused():
    with pytest.raises(ValueError) as err:
        make_scenario("moving", motion=TargetMotion(speed=1e5), horizon=1e3)
    _one_line_by_us(err.value, "speed", "horizon", "MAX_POSITION")


def test_eq_38_overflow_is_refused_naming_both_parameters():
    with pytest.raises(ValueError) as err:
        formation_v1.parallel_env("convergence", beta_m=900.0, diameter=9000.0, **SMALL)
    _one_line_by_us(err.value, "beta_m", "diameter", "eq. 38")


@pytest.mark.parametrize(
    "overrides",
    [
        {"sensing_radius": LIMITS["sensing_radius"][0]},
        {"distance_scale": LIMITS["distance_scale"][0]},
        {"radius_range": (LIMITS["radius"][0], LIMITS["radius"][0])},
        {"origin": (1e7 - 200.0, -1e7 + 200.0)},
        {"beta_m": 0.3, "diameter": 1000.0},
        {"sensing_radius": LIMITS["sensing_radius"][1], "distance_scale": LIMITS["distance_scale"][1]},
    ],
)
def test_the_edges_of_the_ranges_stay_finite(overrides):
    _run_finite(formation_v1.parallel_env("convergence", **overrides, **SMALL))


def test_non_finite_observations_are_caught_with_the_state_and_name_the_overrides(monkeypatch):
    import swarm_env.core as core_module

    env = formation_v1.parallel_env("convergence", k_a=2.0, sensing_radius=30.0, **SMALL)
    env.reset(seed=0)
    observe = core_module.observe

    def overflowing(*args, **kw):  # what an observation overflowing float32 would give
        out = observe(*args, **kw)
        out[0, 0, 0] = np.inf
        return out

    monkeypatch.setattr(core_module, "observe", overflowing)
    with pytest.raises(NonFiniteStateError) as err:
        env.step({a: np.zeros(2, np.float32) for a in env.agents})
    _one_line_by_us(err.value, "(observations)", "'convergence'", "k_a=2.0", "sensing_radius=30.0")
    assert "substeps" not in str(err.value)  # only what differs from the scenario


# ---------------------------------------------------------------- item 3: memory and time
@pytest.mark.parametrize(
    ("overrides", "words"),
    [
        ({"contour_forces": "grid", "grid_resolution": 2048}, ["grid_resolution", "512"]),  # 5.41 GiB, 387 s
        ({"contour_forces": "grid", "grid_resolution": 1024}, ["grid_resolution"]),  # 1.39 GiB, 94 s
        ({"contour_forces": "grid", "grid_resolution": 512, "num_contour_points": 8192}, ["MAX_BUILD_WORK"]),
        ({"num_robots": 10_000, "num_neighbours": 10_000}, ["GiB", "num_neighbours"]),  # 2.98 GiB
        ({"num_robots": 10_000, "num_contour_points": 65_536}, ["MAX_STEP_SECONDS", "num_contour_points"]),  # 91 s
        ({"num_robots": 10_000, "num_obstacle_points": 10_000}, ["GiB", "num_obstacle_points"]),
        ({"shape": np.stack([np.cos(a := np.linspace(0, 6.28, 100_000, endpoint=False)), np.sin(a)], 1)},
         ["100000 vertices", "MAX_VERTICES"]),  # 9.3 GiB asked before
        ({"shape_choices": [np.zeros((10_000, 2))]}, ["10000 vertices", "MAX_VERTICES"]),
        ({"obstacles": [np.zeros((10_000, 2))]}, ["obstacles[0]", "MAX_VERTICES"]),
    ],
)  # fmt: skip
def test_oversized_configurations_are_refused_in_under_a_second(overrides, words):
    t0 = time.perf_counter()
    with pytest.raises(ValueError) as err:
        formation_v1.parallel_env("convergence", **overrides)
    assert time.perf_counter() - t0 < 1.0
    _one_line_by_us(err.value, *words)


def test_the_largest_polygon_is_checked_quickly():
    a = np.linspace(0, 2 * np.pi, MAX_VERTICES, endpoint=False)
    big = np.stack([100 * np.cos(a), 100 * np.sin(a)], 1)
    t0 = time.perf_counter()
    scenario = make_scenario("convergence", shape=big, num_robots=4)
    assert time.perf_counter() - t0 < 1.0
    assert len(scenario.shape) == MAX_VERTICES
    crossed = big.copy()
    crossed[[10, 2000]] = crossed[[2000, 10]]  # two far edges now cross
    with pytest.raises(ValueError, match="not simple"):
        make_scenario("convergence", shape=crossed, num_robots=4)


def test_the_memory_estimate_counts_what_a_configuration_allocates():
    from swarm_env.core import check_budget, make_config

    base = make_config("convergence", num_robots=300)
    check_budget(base, base.scenario.world_config(), 1000, metric_window=10, dense_pairs=False)  # fits
    for kw, part in (
        ({"num_neighbours": 99}, "num_neighbours"),
        ({"num_obstacle_points": 99}, "num_obstacle_points"),
    ):
        cfg = make_config("convergence", num_robots=300, **kw)
        with pytest.raises(ValueError, match=f"most of it .* from {part}="):
            check_budget(cfg, cfg.scenario.world_config(), 1000, metric_window=10, dense_pairs=False)


def test_grid_resolution_range_is_what_fits():
    assert contour_field.MAX_RESOLUTION == 512
    assert contour_field.MAX_RESOLUTION**2 * 4096 <= contour_field.MAX_BUILD_WORK  # every default K fits


# ---------------------------------------------------------------- item 5: one-line errors
NUMERIC = ["radius", "dt", "horizon", "mass", "friction", "a_max", "v_max", "body_radius", "diameter", "k_a",
           "k_ac", "k_r", "k_m", "k_o", "beta_a", "beta_ac", "beta_r", "beta_m", "beta_o", "R_s", "lambda_c",
           "residual_scale", "settle_time", "converge_speed", "sensing_radius", "distance_scale",
           "obstacle_spacing", "num_robots", "substeps", "max_cycles", "num_contour_points", "num_neighbours",
           "num_obstacle_points", "grid_resolution"]  # fmt: skip


@pytest.mark.parametrize("name", NUMERIC)
@pytest.mark.parametrize("sign", [1, -1])
def test_a_400_digit_integer_is_out_of_range_in_one_line(name, sign):
    kw = dict(SMALL)
    kw[name] = sign * HUGE
    with pytest.raises(ValueError) as err:
        formation_v1.parallel_env("convergence", **kw)
    _one_line_by_us(err.value, name)


def test_a_400_digit_integer_through_set_names_the_option():
    assert parse_overrides([f"k_a={HUGE}"]) == {"k_a": HUGE}
    with pytest.raises(ValueError) as err:  # beyond Python's 4300-digit int limit
        parse_overrides(["k_a=" + "9" * 5000])
    assert "k_a" in str(err.value) and "\n" not in str(err.value) and len(str(err.value)) < 400
    with pytest.raises(ValueError, match="k_a"):
        SwarmVectorEnv(2, "convergence", **parse_overrides([f"k_a={HUGE}"]), **SMALL)


@pytest.mark.parametrize(
    ("overrides", "error", "words"),
    [
        (parse_overrides(["obstacles=1"]), TypeError, ["obstacles", "list of polygons", "1"]),
        (parse_overrides(["obstacles=[1, 2]"]), ValueError, ["obstacles[0]"]),
        (parse_overrides(["obstacles=[[[0,0],[1,0]]]"]), ValueError, ["obstacles[0]", "M >= 3"]),
        (
            parse_overrides(["obstacles=[[[0,0],[1,1],[1,0],[0,1]]]"]),
            ValueError,
            ["obstacles[0]", "not simple"],
        ),
        (parse_overrides(["shape={}"]), TypeError, ["shape", "{}"]),
        (parse_overrides(['shape={"a": 1}']), TypeError, ["shape"]),
        ({"extra_rewards": "abc"}, TypeError, ["extra_rewards", "'abc'"]),
        ({"extra_rewards": [1, 2]}, TypeError, ["extra_rewards"]),
        ({"schedule": 3}, TypeError, ["schedule"]),
        ({"schedule": ((math.nan, "square"),)}, ValueError, ["schedule[0] start_time", "finite"]),
        ({"schedule": ((0.0, "square"), (-1.0, "triangle"))}, ValueError, ["schedule[1] start_time"]),
        ({"shape": [[0, 0], [1j, 0], [0, 1]]}, TypeError, ["shape", "complex"]),
        ({"shape_choices": [[[0, 0], [1 + 1j, 0], [0, 1]]]}, ValueError, ["shape_choices[0]"]),
        ({"obstacles": [[[0, 0], [1j, 0], [0, 1]]]}, TypeError, ["obstacles[0]", "complex"]),
    ],
)
def test_user_errors_are_one_line_naming_the_option(overrides, error, words):
    with pytest.raises(error) as err:
        formation_v1.parallel_env("convergence", **overrides, **SMALL)
    _one_line_by_us(err.value, *words)


# ---------------------------------------------------------------- item 6: config objects
@pytest.mark.parametrize(
    ("build", "error", "words"),
    [
        (lambda: TargetMotion(waypoints=((math.nan, 0),)), ValueError, ["waypoints", "finite"]),
        (lambda: TargetMotion(waypoints=((1e300, 0),)), ValueError, ["waypoints", "1e+07"]),
        (lambda: TargetMotion(waypoints=((1j, 0),)), TypeError, ["waypoints", "complex"]),
        (lambda: TargetMotion(waypoints=((0, 0, 0),)), ValueError, ["waypoints", "shape"]),
        (lambda: TargetMotion(waypoints=()), ValueError, ["waypoints"]),
        (lambda: TargetMotion(origin=(math.nan, 0)), ValueError, ["origin"]),
        (lambda: TargetMotion(origin="ab"), ValueError, ["origin"]),
        (lambda: TargetMotion(heading=math.inf), ValueError, ["heading"]),
        (lambda: TargetMotion(turn_rate=math.nan), ValueError, ["turn_rate"]),
        (lambda: TargetMotion(speed=HUGE), ValueError, ["speed", "out of range"]),
        (lambda: Layout("box", size=math.nan), ValueError, ["layout size"]),
        (lambda: Layout("below", gap=math.nan), ValueError, ["layout gap"]),
        (lambda: Layout("box", center=(math.nan, 0)), ValueError, ["layout center"]),
        (lambda: Layout("line", x_range=(0, math.inf)), ValueError, ["layout x_range"]),
        (lambda: Layout("line", x_range=(0, 1j)), TypeError, ["layout x_range"]),
        (lambda: Channel(center=(math.nan, 0)), ValueError, ["channel center"]),
        (lambda: Channel(axis_angle=math.nan), ValueError, ["axis_angle"]),
        (lambda: Scenario(name="s", schedule=((math.nan, "square"),)), ValueError, ["schedule[0]"]),
        (lambda: Scenario(name="s", shape=((0, 0), (1j, 0), (0, 1))), TypeError, ["shape", "complex"]),
        (lambda: Scenario(name="s", obstacles=((0, 0), (1, 0), (0, 1))), ValueError, ["obstacles[0]"]),
    ],
)
def test_config_objects_validate_on_construction(build, error, words):
    with pytest.raises(error) as err:
        build()
    _one_line_by_us(err.value, *words)


def test_valid_config_objects_are_normalised():
    m = TargetMotion(origin=(1, 2), waypoints=[[0, 0], [3, 4]])
    assert m.origin == (1.0, 2.0) and m.waypoints == ((0.0, 0.0), (3.0, 4.0))
    assert hash(m) == hash(TargetMotion(origin=(1.0, 2.0), waypoints=((0.0, 0.0), (3.0, 4.0))))
    assert Channel(center=[0, 75]).center == (0.0, 75.0)
    sc = make_scenario("obstacles", obstacles=[[[0, 0], [0, 1], [1, 0]]])  # clockwise: reoriented
    assert sc.obstacles == (((1.0, 0.0), (0.0, 1.0), (0.0, 0.0)),)
    assert sc == make_scenario("obstacles", obstacles=np.array([[[0, 0], [0, 1], [1, 0]]]))
    assert hash(sc) == hash(make_scenario("obstacles", obstacles=[[[0, 0], [0, 1], [1, 0]]]))
    wc = sc.world_config()
    assert wc.obstacles[0].dtype == np.float64 and wc.obstacles[0].shape == (3, 2)


def test_registered_scenarios_compare_and_hash():
    for name in ("obstacles", "obstacles_field", "channel", "convergence"):
        assert make_scenario(name) == make_scenario(name)
        assert hash(make_scenario(name)) == hash(make_scenario(name))


@pytest.mark.parametrize(("seeds", "error", "words"), [([0, -1], ValueError, ["seeds[1]", ">= 0"]),
                                                        ([1.5], TypeError, ["seeds[0]"]),
                                                        ([None], TypeError, ["seeds[0]"]),
                                                        (5, TypeError, ["seeds"])])  # fmt: skip
def test_evaluate_refuses_bad_seeds_in_one_line(seeds, error, words):
    from baselines.evaluate import evaluate

    with pytest.raises(error) as err:
        evaluate("potential-field", "convergence", seeds=seeds, progress=False, **SMALL)
    text = str(err.value)
    assert "\n" not in text and all(w in text for w in words), text
