"""Issue 22, item 9 (the env side): the fuzz test and the soak of the trial, kept in the suite.

- fuzz (hypothesis, derandomised): overrides of ``parallel_env`` and ``SwarmVectorEnv`` drawn
  round the edges of every range (and far outside them): every accepted configuration gives
  finite observations, rewards and state for a few steps (no NonFiniteStateError either:
  finite by construction), every rejected one a TypeError/ValueError raised by us, one line,
  naming an option it was given; a rejected action or seed changes no state.
- soak: every registered scenario, auto-resets, actions 10x outside the Box: observations
  finite and inside their Box, rewards and state finite. The fast form runs in ``make test``;
  ``test_long_soak`` (marked expensive) runs 100x longer in both contour-force modes.
"""

from __future__ import annotations

import math
import traceback

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from swarm_env import formation_v1
from swarm_env.scenarios import scenario_names
from swarm_env.validation import LIMITS, NonFiniteStateError
from swarm_env.vector import SwarmVectorEnv

FLOAT_NAMES = ["radius", "dt", "horizon", "mass", "friction", "a_max", "v_max", "body_radius", "diameter", "k_a",
               "k_ac", "k_r", "k_m", "k_o", "beta_a", "beta_ac", "beta_r", "beta_m", "beta_o", "R_s", "lambda_c",
               "residual_scale", "settle_time", "converge_speed", "sensing_radius", "distance_scale",
               "obstacle_spacing"]  # fmt: skip
INT_NAMES = ["num_robots", "substeps", "max_cycles", "num_contour_points", "num_neighbours", "num_obstacle_points",
             "grid_resolution"]  # fmt: skip
SCENARIOS = ["convergence", "obstacles", "channel", "moving", "transition"]


def _edges(name: str) -> st.SearchStrategy:
    """Values at, just inside and just outside ``LIMITS[name]``, and the hostile ones."""
    lo, hi = LIMITS.get(name, (0.0, 1e9))
    near = [lo, hi, lo * (1 + 1e-9), hi * (1 - 1e-9), lo * 0.999, hi * 1.001, -lo, 0.0]
    return st.one_of(
        st.sampled_from(near),
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(-(10**400), 10**400),
        st.sampled_from([True, None, "1", [1.0], {"a": 1}, 1j, 10**400, -(10**400)]),
    )


CHEAP = {"num_robots": st.integers(1, 12), "substeps": st.integers(1, 4), "max_cycles": st.integers(1, 6),
         "num_contour_points": st.integers(3, 600), "num_neighbours": st.integers(0, 12),
         "num_obstacle_points": st.integers(0, 12), "grid_resolution": st.integers(32, 64)}  # fmt: skip


@st.composite
def overrides(draw) -> dict:
    out: dict = {}
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from([0, 0, 0, 1, 1, 2, 3, 4]))
        if kind == 0:
            name = draw(st.sampled_from(FLOAT_NAMES))
            lo, hi = LIMITS.get(name, (0.0, 1e9))
            inside = st.floats(lo, hi) | st.floats(max(lo, 1e-3), min(hi, 1e3))
            out[name] = draw(st.one_of(_edges(name), inside, inside, inside))
        elif kind == 1:
            name = draw(st.sampled_from(INT_NAMES))
            hostile = st.sampled_from([0, -1, 10**400, 1.5, True, "3", 10**6])
            out[name] = draw(st.one_of(CHEAP[name], CHEAP[name], hostile))
        elif kind == 2:
            out["origin"] = draw(
                st.tuples(_edges("radius"), _edges("radius")) | st.sampled_from([1, "ab", (1,)])
            )
        elif kind == 3:
            out["radius_range"] = draw(
                st.tuples(_edges("radius"), _edges("radius")) | st.sampled_from([1, (1,)])
            )
        else:
            out[draw(st.sampled_from(["obstacles", "shape", "extra_rewards", "shape_choices"]))] = draw(
                st.sampled_from([1, {}, "abc", [1, 2], [[[0, 0], [1, 1], [1, 0], [0, 1]]], [[0, 0], [1j, 0], [0, 1]],
                                 [[[0, 0], [4, 0], [0, 4]]], [[0, 0], [4, 0], [0, 4]]])
            )  # fmt: skip
    if "radius_range" in out:
        out.pop("radius", None)
    out.setdefault("num_robots", 4)
    if "horizon" not in out:
        out.setdefault("max_cycles", 4)
    if out.get("contour_forces") is None and "grid_resolution" in out:
        out["contour_forces"] = "grid"
    return out


def _check_rejection(err: BaseException, kw: dict) -> None:
    frames = traceback.extract_tb(err.__traceback__)
    assert frames and "/swarm_env/" in frames[-1].filename, f"{kw}: {traceback.format_exception(err)}"
    text = str(err)
    assert "\n" not in text and len(text) < 800, f"{kw}: {text!r}"
    assert any(k in text for k in kw) or "integration" in text, f"{kw}: names no option: {text!r}"


def _finite(obs, rewards, state) -> None:
    assert np.isfinite(obs).all() and np.isfinite(rewards).all() and np.isfinite(state).all()
    assert np.abs(obs).max(initial=0.0) <= 1.0 + 1e-6  # inside the observation Box


@settings(max_examples=150, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])  # fmt: skip
@given(st.sampled_from(SCENARIOS), overrides(), st.booleans())
def test_fuzzed_overrides_are_refused_in_one_line_or_run_finite(scenario, kw, vector):
    if isinstance(kw.get("horizon"), float) and 1.0 < kw["horizon"] < math.inf:
        kw["horizon"] = 0.2  # keep accepted episodes short
    try:
        env = SwarmVectorEnv(2, scenario, **kw) if vector else formation_v1.parallel_env(scenario, **kw)
    except (TypeError, ValueError) as err:
        assert not isinstance(err, NonFiniteStateError), f"{kw}: {err}"
        _check_rejection(err, kw)
        event("rejected")
        return
    event("accepted")
    rng = np.random.default_rng(0)
    if vector:
        obs = env.reset(seed=0)
        _finite(obs, np.zeros(1), env.state())
        for _ in range(3):
            obs, rewards, *_ = env.step(rng.uniform(-10, 10, (2, env.num_robots, 2)))
            _finite(obs, rewards, env.state())
        before = env.state().copy()
        with pytest.raises(ValueError, match="not finite"):
            env.step(np.full((2, env.num_robots, 2), np.nan))
        with pytest.raises(ValueError, match="seed"):
            env.reset(seed=-1)
        assert np.array_equal(env.state(), before)  # rejected calls changed nothing
        return
    obs, _ = env.reset(seed=0)
    _finite(np.stack(list(obs.values())), np.zeros(1), env.state())
    for _ in range(3):
        if not env.agents:
            break
        obs, rewards, *_ = env.step({a: rng.uniform(-10, 10, 2).astype(np.float32) for a in env.agents})
        if obs:
            _finite(np.stack(list(obs.values())), np.array(list(rewards.values())), env.state())


# ---------------------------------------------------------------- the soak
def _soak(scenario: str, steps: int, contour_forces: str | None = None) -> int:
    """Steps a 2-world vector env with auto-resets (episodes of 40 steps) and actions 10x
    outside the Box (``contour_forces`` None: the scenario's); returns the episodes finished."""
    kw: dict = {"num_robots": 300} if scenario == "swarm" else {}  # still the cell-list path (> 256)
    if contour_forces is not None:
        kw["contour_forces"] = contour_forces
    env = SwarmVectorEnv(2, scenario, seed=7, max_cycles=40, **kw)
    rng = np.random.default_rng(1)
    obs, finished = env.reset(), 0
    _finite(obs, np.zeros(1), env.state())
    for _ in range(steps):
        obs, rewards, terminated, truncated, infos = env.step(rng.uniform(-10, 10, (2, env.num_robots, 2)))
        _finite(obs, rewards, env.state())
        finished += int((terminated | truncated).sum())
    return finished


@pytest.mark.parametrize("scenario", scenario_names())
def test_soak_every_scenario(scenario):
    steps = 15 if scenario == "swarm" else 45  # 16 scenarios x 2 worlds: ~1,400 world-steps
    assert _soak(scenario, steps) >= (0 if scenario == "swarm" else 2)


@pytest.mark.expensive
@pytest.mark.parametrize("contour_forces", ["exact", "grid"])
@pytest.mark.parametrize("scenario", scenario_names())
def test_long_soak(scenario, contour_forces):
    steps = 500 if scenario == "swarm" else 3_000  # ~70x the fast form
    assert _soak(scenario, steps, contour_forces) > 0
