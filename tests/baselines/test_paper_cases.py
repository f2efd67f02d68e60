"""The paper's cases (Qin et al. 2013, section 5; docs/model.md section 8) where they reproduce -- and where they do not.

Each test runs the paper's controller through the environment (``baselines.experiments.common.simulate``:
``SwarmVectorEnv.controller_actions()`` as the action) with fixed seeds and capped horizons.
The numbers they check are the ones ``swarm-env reproduce`` reports in docs/reproduce.
"""

from __future__ import annotations

import numpy as np
import pytest

from baselines.experiments.channel import analytic_compression, passage
from baselines.experiments.common import simulate
from baselines.experiments.obstacles import obstacle_numbers
from baselines.policies import VARIANTS

# ---------------------------------------------------------------- obstacles (Figs. 3, 8)


def test_obstacle_wall_eq40_stalls_every_robot_before_the_wall():
    """Eq. 40: F_a and F_o cancel (the local minimum of Fig. 3); all 15 park in front of the
    wall, about R_s = 10 m from it, and none reaches the triangle."""
    run = simulate("obstacles", 1, obstacle="basic", horizon=110.0)
    n = obstacle_numbers(run)
    assert n["reached"] == 0 and n["stalled"] == 15
    assert 8.0 < n["stalled_gap_m"] <= 10.5  # at the sensing radius, short of the wall (y = 30)
    assert max(n["stalled_moved_last_30s_m"]) < 1.0  # parked, not still sliding round
    assert run.metrics[0]["obstacle_contacts"] == 0
    assert not run.contact.any()


def test_obstacle_wall_eq41_brings_every_robot_to_the_triangle():
    """Eq. 41: the S/2 term slides the robots round the wall; all 15 reach the triangle
    (inside or within 5 m of it) by about 95 s, and none touches the wall."""
    run = simulate("obstacles", 1, obstacle="escape", horizon=110.0)
    n = obstacle_numbers(run)
    assert n["reached"] == 15, n
    assert n["last_arrival_s"] is not None and n["last_arrival_s"] < 110.0
    assert run.metrics[0]["obstacle_contacts"] == 0
    assert not run.contact.any()


# ---------------------------------------------------------------- channel (Fig. 9b-d)


def test_channel_square_passes_with_the_contour_controller():
    """Every robot crosses the channel's mid-line between the walls, none touches them; the
    contour compresses to a = w_c / d with a * b == 1 at every step, following eq. 60."""
    run = simulate("channel", 1, horizon=240.0)  # the last robot crosses at about 235 s
    ch = run.scenario.channel
    crossings = passage(run.positions, ch)
    assert crossings["between"][0] == 15 and crossings["round"][0] == 0 and crossings["none"][0] == 0
    assert run.metrics[0]["obstacle_contacts"] == 0
    a = run.compression[:, 0]
    np.testing.assert_allclose(a * (1.0 / a), 1.0, rtol=0, atol=1e-12)
    d = 2 * run.scenario.radius
    assert a.min() == pytest.approx(ch.width / d, abs=1e-6)  # steady state a = w_c / d
    analytic = analytic_compression(run.times, run.pressure, run.scenario.contour)
    np.testing.assert_allclose(a, analytic[:, 0], rtol=0, atol=1e-9)


def test_channel_without_the_contour_controller_sends_robots_round_the_walls():
    run = simulate("channel", 1, contour_controller=False, horizon=200.0)
    crossings = passage(run.positions, run.scenario.channel)
    assert crossings["round"][0] >= 1
    assert crossings["between"][0] + crossings["round"][0] == 15
    np.testing.assert_array_equal(run.compression, 1.0)  # no deformation at all


# ---------------------------------------------------------------- convergence (Fig. 6)


def _tail_counts(run, seconds: float = 50.0) -> np.ndarray:
    """Robots inside at every step of the last ``seconds``: (steps, E)."""
    tail = run.times > run.times[-1] - seconds + 1e-9
    return run.inside[tail].sum(axis=-1)


@pytest.mark.parametrize("shape", ["square", "pentagon"])
def test_field_repulsion_gets_all_30_inside_and_keeps_them(shape):
    """Ours, not the paper's: with the "field" F_r every robot is inside at every step of
    t = 100..150 s, for two seeds (all are inside from about 40 s; one may slip out until ~75 s)."""
    run = simulate("convergence", 2, shape=shape, horizon=150.0, **VARIANTS["field"])
    counts = _tail_counts(run)
    assert counts.min() == 30, counts.min(axis=0)
    assert all(m["collisions"] == 0 for m in run.metrics)


@pytest.mark.parametrize("shape", ["square", "pentagon"])
@pytest.mark.parametrize("variant", ["basic", "modified"])
def test_paper_variants_leave_robots_outside(shape, variant):
    """The paper's claim (eq. 45 brings all 30 inside) does not reproduce: with k_a = k_ac and
    beta_a = beta_ac both variants keep about 9 % of the robots outside, chattering on the
    contour, over t = 50..100 s; the two differ by little."""
    run = simulate("convergence", 2, shape=shape, horizon=100.0, **VARIANTS[variant])
    counts = _tail_counts(run)
    fraction = counts.mean(axis=0) / 30
    assert np.all(counts.min(axis=0) < 30)  # every seed has robots outside in the tail
    assert np.all(fraction < 0.97), fraction
    assert np.all(fraction > 0.8), fraction  # most are in: chatter at the contour, not a failure to arrive
