"""The paper's forces (eqs. 8-10, 38-48): hand cases, bounds, symmetry, convergence in K, batching."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarm_env import forces, geometry, shapes
from swarm_env.forces import ForceParams

S = np.array([[0.0, 1.0], [-1.0, 0.0]])
ESCAPE = np.eye(2) + S / 2
SECTION_5_1 = dict(
    k_a=1.0,
    k_r=2.0,
    k_m=15.0,
    k_ac=1.0,
    k_o=10.0,
    beta_a=0.1,
    beta_ac=0.1,
    beta_r=0.1,
    beta_m=0.05,
    beta_o=0.05,
)
FAST = settings(max_examples=60, deadline=None)


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


# ----------------------------------------------------------------------------- reference
# Straight transcriptions of Qin et al. 2013, eqs. 8-10, 38-41 and 45 (docs/model.md section 2), one robot and one sample at a time (slow, obviously right).


def ref_attraction(p, z, w, inside, prm, variant):
    out = np.zeros(2)
    if inside:
        return out
    for zk, wk in zip(z, w, strict=True):
        d = math.dist(zk, p)
        if d == 0:
            continue
        bracket = prm.k_a * (1 - math.exp(-prm.beta_a * d))
        if variant == "modified":
            bracket += prm.k_ac * math.exp(-prm.beta_ac * d)
        out += wk * bracket * (np.asarray(zk) - p) / d
    return out


def ref_repulsion(p, z, w, inside, prm, variant):
    out = np.zeros(2)
    if not inside:
        return out
    h = sum(w) / np.count_nonzero(np.asarray(w) > 0)
    for zk, wk in zip(z, w, strict=True):
        d = math.dist(zk, p)
        if d == 0:
            continue
        mag = prm.k_r * math.exp(-prm.beta_r * d)
        if variant == "field":
            mag *= (1 / prm.beta_r) / max(d, h)
        out += wk * mag * (p - np.asarray(zk)) / d
    return out


def ref_member(ps, i, prm, d_t):
    out = np.zeros(2)
    for j, pj in enumerate(ps):
        d = math.dist(ps[i], pj)
        if j == i or d == 0:
            continue
        out += prm.k_m * math.exp(-prm.beta_m * (d - d_t)) * (ps[i] - pj) / d
    return out


def ref_obstacle(p, z, w, prm, variant):
    out = np.zeros(2)
    for zk, wk in zip(z, w, strict=True):
        d = math.dist(zk, p)
        if d == 0 or d > prm.R_s:
            continue
        f = (p - np.asarray(zk)) / d * math.exp(-prm.beta_o * d)
        if variant == "escape":
            f = ESCAPE @ f
        out += wk * prm.k_o * f
    return out


# ----------------------------------------------------------------------------- hand cases


def test_attraction_hand_values_one_robot_two_samples():
    p = ForceParams(k_a=2.0, k_ac=3.0, beta_a=0.2, beta_ac=0.5)
    pos = np.array([[[1.0, 1.0]]])
    z = np.array([[4.0, 5.0], [-5.0, 1.0]])  # distances 5 and 6
    w = np.array([0.5, 2.0])
    outside = np.array([[False]])
    basic = 2.0 * (
        0.5 * (1 - math.exp(-0.2 * 5)) * np.array([0.6, 0.8])
        + 2.0 * (1 - math.exp(-0.2 * 6)) * np.array([-1, 0])
    )
    extra = 3.0 * (
        0.5 * math.exp(-0.5 * 5) * np.array([0.6, 0.8]) + 2.0 * math.exp(-0.5 * 6) * np.array([-1, 0])
    )
    got_b = forces.shape_attraction(pos, z, w, outside, p, variant="basic")
    got_m = forces.shape_attraction(pos, z, w, outside, p, variant="modified")
    assert got_b.shape == (1, 1, 2)
    np.testing.assert_allclose(got_b[0, 0], basic, rtol=1e-13)
    np.testing.assert_allclose(got_m[0, 0], basic + extra, rtol=1e-13)
    # n(l, p) = 1: no attraction inside, for both variants
    for variant in ("basic", "modified"):
        assert np.all(forces.shape_attraction(pos, z, w, ~outside, p, variant=variant) == 0)


def test_section_5_1_modified_bracket_is_constant():
    """With k_a = k_ac and beta_a = beta_ac (section 5.1) the eq. 45 bracket equals k_a exactly."""
    p = ForceParams()
    pos = np.array([[[0.0, 0.0]]])
    z = np.array([[3.0, 4.0], [0.0, -30.0], [12.0, 0.0]])
    w = np.array([1.0, 0.5, 2.0])
    got = forces.shape_attraction(pos, z, w, np.array([[False]]), p, variant="modified")[0, 0]
    expected = p.k_a * (1.0 * np.array([0.6, 0.8]) + 0.5 * np.array([0, -1]) + 2.0 * np.array([1, 0]))
    np.testing.assert_allclose(got, expected, rtol=1e-13)


def test_repulsion_hand_values_three_samples():
    p = ForceParams(k_r=1.5, beta_r=0.25)
    pos = np.array([[[0.0, 0.0]]])
    z = np.array([[3.0, 4.0], [0.0, -2.0], [10.0, 0.0]])
    w = np.array([1.0, 0.5, 3.0])
    inside = np.array([[True]])
    pushes = [np.array([-0.6, -0.8]), np.array([0.0, 1.0]), np.array([-1.0, 0.0])]
    dists = [5.0, 2.0, 10.0]
    paper = sum(1.5 * wk * math.exp(-0.25 * d) * u for wk, d, u in zip(w, dists, pushes, strict=True))
    h = w.sum() / 3  # c_l / K
    field = sum(
        1.5 * wk * math.exp(-0.25 * d) * 4.0 / max(d, h) * u
        for wk, d, u in zip(w, dists, pushes, strict=True)
    )
    np.testing.assert_allclose(forces.shape_repulsion(pos, z, w, inside, p, "paper")[0, 0], paper, rtol=1e-13)
    np.testing.assert_allclose(forces.shape_repulsion(pos, z, w, inside, p, "field")[0, 0], field, rtol=1e-13)
    for variant in ("paper", "field"):  # n(l, p) = 0: no repulsion outside
        assert np.all(forces.shape_repulsion(pos, z, w, ~inside, p, variant) == 0)


def test_field_repulsion_caps_the_inverse_distance_at_the_sample_spacing():
    p = ForceParams(k_r=1.0, beta_r=0.5)
    z = np.array([[0.3, 0.0], [0.0, 50.0], [50.0, 0.0]])
    w = np.array([2.0, 2.0, 2.0])  # h = 2
    pos = np.zeros((1, 1, 2))
    got = forces.shape_repulsion(pos, z, w, np.array([[True]]), p, "field")[0, 0]
    close = 2.0 * math.exp(-0.5 * 0.3) * 2.0 / 2.0 * np.array([-1.0, 0.0])  # L / max(0.3, 2)
    far = 2.0 * math.exp(-0.5 * 50) * 2.0 / 50.0
    np.testing.assert_allclose(got, close + far * np.array([-1.0, -1.0]), rtol=1e-13)


def test_member_repulsion_two_robots_eq10_and_eq38():
    p = ForceParams(k_m=15.0, beta_m=0.05)
    pos = np.array([[[0.0, 0.0], [3.0, 4.0]]])
    f10 = forces.member_repulsion(pos, p)
    e10 = 15.0 * math.exp(-0.05 * 5.0) * np.array([-0.6, -0.8])
    np.testing.assert_allclose(f10[0, 0], e10, rtol=1e-13)
    np.testing.assert_allclose(f10[0, 1], -e10, rtol=1e-13)
    f38 = forces.member_repulsion(pos, p, diameter=2.0)
    e38 = 15.0 * math.exp(-0.05 * (5.0 - 2.0)) * np.array([-0.6, -0.8])
    np.testing.assert_allclose(f38[0, 0], e38, rtol=1e-13)
    np.testing.assert_allclose(f38[0, 1], -e38, rtol=1e-13)
    assert np.all(forces.member_repulsion(pos[:, :1], p) == 0)  # a lone robot feels nothing


def test_member_repulsion_three_robots_superpose():
    p = ForceParams(k_m=2.0, beta_m=0.3)
    ps = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]])
    got = forces.member_repulsion(ps[None], p)[0]
    e0 = 2.0 * (math.exp(-0.3) * np.array([-1.0, 0]) + math.exp(-0.6) * np.array([0, -1.0]))
    np.testing.assert_allclose(got[0], e0, rtol=1e-13)
    np.testing.assert_allclose(got.sum(axis=0), 0.0, atol=1e-13)  # Newton's third law


def test_obstacle_basic_vs_escape_hand_values():
    p = ForceParams(k_o=10.0, beta_o=0.05, R_s=10.0)
    pos = np.array([[[0.0, 0.0]]])
    z = np.array([[3.0, 4.0], [0.0, 20.0]])  # the second is beyond R_s: ignored
    w = np.array([1.5, 100.0])
    basic = 10.0 * 1.5 * math.exp(-0.05 * 5.0) * np.array([-0.6, -0.8])
    got_b = forces.obstacle_repulsion(pos, z, w, p, variant="basic")[0, 0]
    got_e = forces.obstacle_repulsion(pos, z, w, p, variant="escape")[0, 0]
    np.testing.assert_allclose(got_b, basic, rtol=1e-13)
    np.testing.assert_allclose(got_e, ESCAPE @ basic, rtol=1e-13)
    np.testing.assert_allclose(got_e, basic + 0.5 * np.array([basic[1], -basic[0]]), rtol=1e-13)
    # the escape term turns the push by atan(1/2) clockwise, and scales it by sqrt(5)/2
    assert np.linalg.norm(got_e) == pytest.approx(np.linalg.norm(basic) * math.sqrt(5) / 2, rel=1e-13)
    assert basic[0] * got_e[1] - basic[1] * got_e[0] < 0


def test_obstacle_sensing_radius_is_inclusive_and_empty_obstacles_give_zero():
    p = ForceParams(k_o=1.0, beta_o=1.0, R_s=5.0)
    pos = np.zeros((1, 1, 2))
    on_edge = forces.obstacle_repulsion(pos, np.array([[5.0, 0.0]]), np.array([1.0]), p, "basic")
    assert on_edge[0, 0, 0] == pytest.approx(-math.exp(-5.0), rel=1e-13)
    beyond = forces.obstacle_repulsion(pos, np.array([[5.0 + 1e-9, 0.0]]), np.array([1.0]), p, "basic")
    assert np.all(beyond == 0)
    empty = forces.obstacle_repulsion(np.ones((2, 3, 2)), np.zeros((0, 2)), np.zeros(0), p)
    assert empty.shape == (2, 3, 2) and np.all(empty == 0)


@pytest.mark.parametrize("seed", range(4))
def test_forces_match_a_direct_transcription_of_the_paper(seed):
    rng = np.random.default_rng(seed)
    E, N, K = 2, 5, 23
    pos = rng.normal(0, 20, (E, N, 2))
    z = rng.normal(0, 20, (E, K, 2))
    w = rng.uniform(0.1, 2.0, (E, K))
    inside = rng.random((E, N)) < 0.5
    prm = ForceParams(
        k_a=1.3, k_ac=0.7, k_r=2.1, k_m=4.0, k_o=3.0, beta_a=0.07, beta_ac=0.3, beta_r=0.12, R_s=25.0
    )
    pos[0, 0] = z[0, 3]  # a robot on a sample
    pos[1, 1] = pos[1, 2]  # two robots at one place
    for variant in forces.ATTRACTION_VARIANTS:
        got = forces.shape_attraction(pos, z, w, inside, prm, variant)
        want = [
            [ref_attraction(pos[e, i], z[e], w[e], inside[e, i], prm, variant) for i in range(N)]
            for e in range(E)
        ]
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    for variant in forces.REPULSION_VARIANTS:
        got = forces.shape_repulsion(pos, z, w, inside, prm, variant)
        want = [
            [ref_repulsion(pos[e, i], z[e], w[e], inside[e, i], prm, variant) for i in range(N)]
            for e in range(E)
        ]
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    for variant in forces.OBSTACLE_VARIANTS:
        got = forces.obstacle_repulsion(pos, z, w, prm, variant)
        want = [[ref_obstacle(pos[e, i], z[e], w[e], prm, variant) for i in range(N)] for e in range(E)]
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    got = forces.member_repulsion(pos, prm, diameter=1.5)
    want = [[ref_member(pos[e], i, prm, 1.5) for i in range(N)] for e in range(E)]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


# ----------------------------------------------------------------------------- bounds (hypothesis)

coord = st.floats(-200.0, 200.0, allow_nan=False, allow_infinity=False)


@st.composite
def scenes(draw):
    """A random batch: E worlds, N robots, K samples with non-negative weights, random parameters,
    and some robots placed exactly on samples or on each other."""
    E = draw(st.integers(1, 3))
    N = draw(st.integers(1, 6))
    K = draw(st.integers(1, 30))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    spread = draw(st.sampled_from([0.5, 5.0, 50.0, 200.0]))
    pos = rng.uniform(-spread, spread, (E, N, 2))
    z = rng.uniform(-spread, spread, (E, K, 2))
    w = rng.uniform(0.0, 5.0, (E, K))
    w[:, 0] = draw(st.floats(1e-3, 5.0))  # at least one positive weight per world
    for e in range(E):
        for i in range(N):
            r = rng.random()
            if r < 0.2:
                pos[e, i] = z[e, rng.integers(K)]  # robot exactly on a contour sample
            elif r < 0.35:
                pos[e, i] = pos[e, rng.integers(N)]  # two robots at the same position
    inside = rng.random((E, N)) < 0.5
    k = st.floats(0.0, 50.0)
    beta = st.floats(1e-3, 3.0)
    prm = ForceParams(
        k_a=draw(k),
        k_ac=draw(k),
        k_r=draw(k),
        k_m=draw(k),
        k_o=draw(k),
        beta_a=draw(beta),
        beta_ac=draw(beta),
        beta_r=draw(beta),
        beta_m=draw(beta),
        beta_o=draw(beta),
        R_s=draw(st.floats(0.1, 300.0)),
    )
    return pos, z, w, inside, prm


def norms(f):
    return np.linalg.norm(f, axis=-1)


TIGHT = 1 + 1e-9


@FAST
@given(scenes(), st.sampled_from(forces.ATTRACTION_VARIANTS))
def test_attraction_bound_and_finite(scene, variant):
    pos, z, w, inside, prm = scene
    f = forces.shape_attraction(pos, z, w, inside, prm, variant)
    assert f.shape == pos.shape and np.all(np.isfinite(f))
    c_l = w.sum(axis=-1)[:, None]
    assert np.all(norms(f) <= (prm.k_a + prm.k_ac) * c_l * TIGHT)
    assert np.all(f[inside] == 0)


@FAST
@given(scenes(), st.sampled_from(forces.REPULSION_VARIANTS))
def test_repulsion_bound_and_finite(scene, variant):
    pos, z, w, inside, prm = scene
    f = forces.shape_repulsion(pos, z, w, inside, prm, variant)
    assert f.shape == pos.shape and np.all(np.isfinite(f))
    c_l = w.sum(axis=-1)
    bound = prm.k_r * c_l
    if variant == "field":
        h = c_l / np.count_nonzero(w > 0, axis=-1)  # c_l / K
        bound = prm.k_r * (1 / prm.beta_r) / h * c_l
    assert np.all(norms(f) <= bound[:, None] * TIGHT)
    assert np.all(f[~inside] == 0)


@FAST
@given(scenes(), st.floats(0.0, 10.0))
def test_member_bound_and_finite(scene, d_t):
    pos, _, _, _, prm = scene
    f = forces.member_repulsion(pos, prm, diameter=d_t)
    assert np.all(np.isfinite(f))
    N = pos.shape[1]
    assert np.all(norms(f) <= prm.k_m * (N - 1) * math.exp(prm.beta_m * d_t) * TIGHT)


@FAST
@given(scenes(), st.sampled_from(forces.OBSTACLE_VARIANTS))
def test_obstacle_bound_and_finite(scene, variant):
    pos, z, w, _, prm = scene
    f = forces.obstacle_repulsion(pos, z, w, prm, variant)
    assert np.all(np.isfinite(f))
    c_lo = w.sum(axis=-1)[:, None]
    assert np.all(norms(f) <= prm.k_o * math.sqrt(5) / 2 * c_lo * TIGHT)
    if variant == "basic":
        assert np.all(norms(f) <= prm.k_o * c_lo * TIGHT)


def test_coincident_points_contribute_exactly_zero():
    prm = ForceParams()
    z = np.array([[1.0, 2.0], [5.0, 2.0]])
    w = np.array([1.0, 1.0])
    pos = np.array([[[1.0, 2.0]]])  # on sample 0: only sample 1 acts
    for variant in forces.ATTRACTION_VARIANTS:
        only_far = forces.shape_attraction(pos, z[1:], w[1:], np.array([[False]]), prm, variant)
        got = forces.shape_attraction(pos, z, w, np.array([[False]]), prm, variant)
        np.testing.assert_array_equal(got, only_far)
    got = forces.shape_repulsion(pos, z, w, np.array([[True]]), prm, "paper")
    np.testing.assert_array_equal(got, forces.shape_repulsion(pos, z[1:], w[1:], np.array([[True]]), prm))
    same = np.array([[[3.0, 3.0], [3.0, 3.0]]])
    assert np.all(forces.member_repulsion(same, prm) == 0)
    assert np.all(forces.obstacle_repulsion(pos, z[:1], w[:1], prm) == 0)


# ----------------------------------------------------------------------------- Theorem 5


@pytest.mark.parametrize(
    "vertices, K",
    [
        (shapes.make_shape("square", 50.0), 256),
        (shapes.make_shape("triangle", 80.0), 300),
        (shapes.make_shape("pentagon", 100.0), 500),
        (shapes.make_shape("hexagon", 30.0), 240),
        (shapes.regular_polygon(7, 20.0), 350),
        (shapes.make_shape("circle", 40.0), 256),
    ],
)
@pytest.mark.parametrize("variant", forces.REPULSION_VARIANTS)
def test_theorem5_no_repulsion_at_the_centre_of_a_symmetric_shape(vertices, K, variant):
    prm = ForceParams(k_r=2.0, beta_r=0.1)
    z, w = geometry.sample_contour(vertices, K)
    f = forces.shape_repulsion(np.zeros((1, 1, 2)), z, w, np.array([[True]]), prm, variant)
    c_l = w.sum()
    bound = prm.k_r * c_l if variant == "paper" else prm.k_r * (1 / prm.beta_r) / (c_l / K) * c_l
    assert np.linalg.norm(f) <= 1e-9 * bound
    # ... and a real, non-zero push off the centre, pointing back towards it
    off = forces.shape_repulsion(np.array([[[1.0, 0.5]]]), z, w, np.array([[True]]), prm, variant)[0, 0]
    assert np.linalg.norm(off) > 1e3 * np.linalg.norm(f)
    assert np.dot(off, [1.0, 0.5]) < 0


# ----------------------------------------------------------------------------- K independence


@pytest.mark.parametrize("shape", ["square", "pentagon", "star"])
def test_k128_and_k1024_agree_within_one_percent(shape):
    vertices = shapes.make_shape(shape, 100.0)
    prm = ForceParams()
    pts = np.array([[[5.0, 8.0], [20.0, -30.0], [-25.0, 10.0], [160.0, 10.0], [0.0, -220.0], [140.0, 140.0]]])
    inside = geometry.points_in_polygon(pts, vertices)
    assert inside[0, :3].all() and not inside[0, 3:].any()
    results = {}
    for K in (128, 1024):
        z, w = geometry.sample_contour(vertices, K)
        results[K] = (
            forces.shape_attraction(pts, z, w, inside, prm, "modified"),
            forces.shape_attraction(pts, z, w, inside, prm, "basic"),
            forces.shape_repulsion(pts, z, w, inside, prm, "paper"),
        )
    for coarse, fine, mask in zip(results[128], results[1024], [~inside, ~inside, inside], strict=True):
        err = norms(coarse - fine)[mask]
        assert np.all(err <= 0.01 * norms(fine)[mask]), (shape, err / norms(fine)[mask])


# ----------------------------------------------------------------------------- eq. 50: equivariance


def rigid(points, theta, shift):
    return np.asarray(points) @ geometry.rotation_matrix(theta).T + shift


@settings(max_examples=25, deadline=None)
@given(st.floats(-math.pi, math.pi), coord, coord, st.integers(0, 1000))
def test_rotating_and_translating_the_scene_rotates_every_force(theta, tx, ty, seed):
    rng = np.random.default_rng(seed)
    pos = rng.normal(0, 15, (1, 6, 2))
    z, w = geometry.sample_contour(shapes.make_shape("pentagon", 20.0), 60)
    inside = geometry.points_in_polygon(pos, shapes.make_shape("pentagon", 20.0))
    prm = ForceParams(R_s=25.0)
    R = geometry.rotation_matrix(theta)
    shift = np.array([tx, ty])
    pos2, z2 = rigid(pos, theta, shift), rigid(z, theta, shift)
    pairs = [
        (
            forces.shape_attraction(pos, z, w, inside, prm, v),
            forces.shape_attraction(pos2, z2, w, inside, prm, v),
        )
        for v in forces.ATTRACTION_VARIANTS
    ]
    pairs += [
        (
            forces.shape_repulsion(pos, z, w, inside, prm, v),
            forces.shape_repulsion(pos2, z2, w, inside, prm, v),
        )
        for v in forces.REPULSION_VARIANTS
    ]
    pairs += [
        (forces.obstacle_repulsion(pos, z, w, prm, v), forces.obstacle_repulsion(pos2, z2, w, prm, v))
        for v in forces.OBSTACLE_VARIANTS
    ]
    pairs.append((forces.member_repulsion(pos, prm, 1.0), forces.member_repulsion(pos2, prm, 1.0)))
    for f, f2 in pairs:
        scale = max(np.abs(f).max(), 1.0)
        np.testing.assert_allclose(f2, f @ R.T, rtol=0, atol=1e-9 * scale)


# ----------------------------------------------------------------------------- batching


@pytest.mark.parametrize("shared", [False, True])
@pytest.mark.parametrize("E, N, K", [(5, 7, 31), (4, 40, 300)])  # the second spans several blocks
def test_batch_equals_separate_worlds_bit_for_bit(shared, E, N, K):
    rng = np.random.default_rng(E * 100 + N)
    pos = rng.normal(0, 20, (E, N, 2))
    z = rng.normal(0, 20, (K, 2) if shared else (E, K, 2))
    w = rng.uniform(0.1, 1.0, (K,) if shared else (E, K))
    inside = rng.random((E, N)) < 0.5
    inside[0] = True
    inside[-1] = False
    prm = ForceParams(R_s=15.0, beta_ac=0.2)

    def one(e):
        return (z, w) if shared else (z[e : e + 1], w[e : e + 1])

    calls = [
        lambda P, Z, W, I, v=v: forces.shape_attraction(P, Z, W, I, prm, v)
        for v in forces.ATTRACTION_VARIANTS
    ]
    calls += [
        lambda P, Z, W, I, v=v: forces.shape_repulsion(P, Z, W, I, prm, v) for v in forces.REPULSION_VARIANTS
    ]
    calls += [
        lambda P, Z, W, I, v=v: forces.obstacle_repulsion(P, Z, W, prm, v) for v in forces.OBSTACLE_VARIANTS
    ]
    calls += [lambda P, Z, W, I: forces.member_repulsion(P, prm, 0.5)]
    for call in calls:
        batch = call(pos, z, w, inside)
        separate = np.concatenate([call(pos[e : e + 1], *one(e), inside[e : e + 1]) for e in range(E)])
        assert np.array_equal(batch, separate)


def test_shape_errors_name_the_problem():
    prm = ForceParams()
    pos = np.zeros((2, 3, 2))
    z, w = np.zeros((5, 2)), np.ones(5)
    with pytest.raises(ValueError, match="positions"):
        forces.shape_attraction(np.zeros((3, 2)), z, w, np.zeros((1, 3), bool), prm)
    with pytest.raises(ValueError, match="weights"):
        forces.shape_attraction(pos, z, np.ones(4), np.zeros((2, 3), bool), prm)
    with pytest.raises(ValueError, match="per world"):
        forces.shape_repulsion(pos, np.zeros((3, 5, 2)), np.ones((3, 5)), np.zeros((2, 3), bool), prm)
    with pytest.raises(ValueError, match="inside"):
        forces.shape_repulsion(pos, z, w, np.zeros((2, 4), bool), prm)
    with pytest.raises(ValueError, match="attraction variant"):
        forces.shape_attraction(pos, z, w, np.zeros((2, 3), bool), prm, variant="strong")
    with pytest.raises(ValueError, match="repulsion variant"):
        forces.shape_repulsion(pos, z, w, np.zeros((2, 3), bool), prm, variant="modified")
    with pytest.raises(ValueError, match="obstacle variant"):
        forces.obstacle_repulsion(pos, z, w, prm, variant="slide")
    with pytest.raises(ValueError, match="diameter"):
        forces.member_repulsion(pos, prm, diameter=-1.0)


# ----------------------------------------------------------------------------- limit_norm


@FAST
@given(
    st.lists(st.tuples(coord, coord), min_size=1, max_size=20),
    st.one_of(st.just(0.0), st.floats(1e-6, 300.0)),
)
def test_limit_norm_clips_norm_and_keeps_direction(vecs, max_norm):
    v = np.array(vecs, dtype=float)
    out = forces.limit_norm(v, max_norm)
    n, n_out = norms(v), norms(out)
    assert np.all(n_out <= max_norm * (1 + 1e-12) + 1e-300)
    short = n <= max_norm
    np.testing.assert_array_equal(out[short], v[short])  # unchanged, bit for bit
    long = ~short
    np.testing.assert_allclose(n_out[long], max_norm, rtol=1e-12)
    if max_norm > 0:  # same direction
        cos = np.sum(out[long] * v[long], axis=-1) / (n_out[long] * n[long])
        np.testing.assert_allclose(cos, 1.0, rtol=1e-12)


def test_limit_norm_per_vector_limits_and_bad_max_norm():
    v = np.array([[3.0, 4.0], [3.0, 4.0], [0.0, 0.0]])
    np.testing.assert_allclose(forces.limit_norm(v, np.array([10.0, 1.0, 1.0])), [[3, 4], [0.6, 0.8], [0, 0]])
    for bad in (-1.0, np.nan, np.inf, np.array([1.0, -2.0, 1.0])):
        with pytest.raises(ValueError, match="max_norm"):
            forces.limit_norm(v, bad)


# ----------------------------------------------------------------------------- ForceParams


def test_force_params_defaults_are_section_5_1():
    p = ForceParams()
    for name, value in SECTION_5_1.items():
        assert getattr(p, name) == value, name
    assert p.R_s == 10.0
    assert set(p.as_dict()) == set(ForceParams.field_names())
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.k_a = 2.0  # type: ignore[misc]


@pytest.mark.parametrize(
    "name, value, error",
    [
        ("k_a", -1.0, ValueError),
        ("k_m", float("nan"), ValueError),
        ("k_o", float("inf"), ValueError),
        ("beta_r", 0.0, ValueError),
        ("beta_m", -0.1, ValueError),
        ("R_s", 0.0, ValueError),
        ("k_r", "2", TypeError),
        ("beta_a", None, TypeError),
        ("k_ac", True, TypeError),
    ],
)
def test_force_params_invalid_values_name_the_field(name, value, error):
    with pytest.raises(error, match=name):
        ForceParams(**{name: value})
    with pytest.raises(error, match=name):
        ForceParams().replace(**{name: value})


def test_force_params_replace():
    p = ForceParams().replace(k_a=3.0, beta_o=0.01)
    assert (p.k_a, p.beta_o, p.k_r) == (3.0, 0.01, 2.0)
    with pytest.raises(ValueError, match="k_x") as info:
        ForceParams().replace(k_x=1.0, k_a=2.0)
    for valid in ForceParams.field_names():
        assert valid in str(info.value)


@FAST
@given(
    st.floats(0.1, 500.0),
    st.floats(0.1, 50.0),
    st.integers(1, 50),
    st.floats(0.5, 100.0),
    st.integers(0, 10_000),
    st.sampled_from(["triangle", "square", "star", "circle"]),
)
def test_from_design_eqs_46_to_48_bound_the_shape_forces(F_upper, F_per, N, R_s, seed, shape):
    vertices = shapes.make_shape(shape, 30.0)
    z, w = geometry.sample_contour(vertices, 200)
    c_l = float(geometry.perimeter(vertices))
    p = ForceParams.from_design(F_upper, c_l, F_per, N, R_s)
    for k in (p.k_a, p.k_ac, p.k_r, p.k_o):
        assert k == pytest.approx(F_upper / c_l, rel=1e-15)  # eq. 46
    assert p.k_m == pytest.approx(N * F_per)  # eq. 47
    for b in (p.beta_a, p.beta_ac, p.beta_r, p.beta_m, p.beta_o):
        assert b == pytest.approx(1 / R_s)  # eq. 48
    assert p.R_s == R_s
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-120, 120, (1, 40, 2))
    pos[0, 0] = z[5]
    inside = geometry.points_in_polygon(pos, vertices)
    for variant in forces.ATTRACTION_VARIANTS:
        f = forces.shape_attraction(pos, z, w, inside, p, variant)
        assert np.all(norms(f) <= F_upper * TIGHT)
    assert np.all(norms(forces.shape_repulsion(pos, z, w, ~inside | inside, p, "paper")) <= F_upper * TIGHT)
    obstacle = ForceParams.from_design(
        F_upper, c_l, F_per, N, R_s, F_upper_obstacle=7.0, obstacle_length=70.0
    )
    assert obstacle.k_o == pytest.approx(0.1)
    assert np.all(
        norms(forces.obstacle_repulsion(pos, z[:70], w[:70] * 0 + 1.0, obstacle, "basic")) <= 7.0 * TIGHT
    )


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(F_upper=10.0, contour_length=0.0, F_per=1.0, num_robots=3, R_s=1.0),
        dict(F_upper=-1.0, contour_length=10.0, F_per=1.0, num_robots=3, R_s=1.0),
        dict(F_upper=10.0, contour_length=10.0, F_per=-1.0, num_robots=3, R_s=1.0),
        dict(F_upper=10.0, contour_length=10.0, F_per=1.0, num_robots=0, R_s=1.0),
        dict(F_upper=10.0, contour_length=10.0, F_per=1.0, num_robots=3, R_s=0.0),
    ],
)
def test_from_design_rejects_invalid_design_values(kwargs):
    with pytest.raises(ValueError, match="from_design"):
        ForceParams.from_design(**kwargs)


def test_limit_norm_is_idempotent_bit_for_bit():
    # limiting an already limited force changes nothing (the world re-limits a residual env's
    # corrected controller force); without the slack, rescaling a vector whose computed norm
    # rounds a ulp above the limit would move it
    rng = np.random.default_rng(0)
    v = rng.normal(size=(20_000, 2)) * rng.uniform(0.1, 100.0, size=(20_000, 1))
    once = forces.limit_norm(v, 21.0)
    np.testing.assert_array_equal(forces.limit_norm(once, 21.0), once)
    assert np.all(np.linalg.norm(once, axis=-1) <= 21.0 * (1 + 1e-14))
