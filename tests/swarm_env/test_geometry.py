"""Contour geometry: sampling (eqs. 33-34), containment, distances, centroid (eq. 11), R, poses."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarm_env import geometry, shapes

FAST = settings(max_examples=50, deadline=None)
TRI_345 = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]])
UNIT_SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
L_SHAPE = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=float)


def arc_position(vertices, point):
    """Arc length from vertex 0 to ``point`` along the closed polygon (point must lie on it)."""
    v = np.vstack([vertices, vertices[:1]])
    s = 0.0
    for a, b in itertools.pairwise(v):
        ab, ap = b - a, point - a
        seg = np.linalg.norm(ab)
        t = np.dot(ap, ab) / seg**2
        if -1e-12 <= t <= 1 + 1e-12 and abs(ab[0] * ap[1] - ab[1] * ap[0]) <= 1e-9 * seg:
            return s + t * seg
        s += seg
    raise AssertionError(f"{point} is not on the contour")


# ----------------------------------------------------------------------------- area, perimeter


def test_area_and_perimeter_of_known_shapes():
    assert geometry.polygon_area(TRI_345) == pytest.approx(6.0)
    assert geometry.perimeter(TRI_345) == pytest.approx(12.0)
    assert geometry.signed_area(TRI_345[::-1]) == pytest.approx(-6.0)
    assert geometry.polygon_area(L_SHAPE) == pytest.approx(3.0)
    assert geometry.perimeter(L_SHAPE) == pytest.approx(8.0)
    R = 10.0
    sq = shapes.make_shape("square", R)
    assert geometry.polygon_area(sq) == pytest.approx(2 * R**2)
    assert geometry.perimeter(sq) == pytest.approx(4 * math.sqrt(2) * R)
    n = 64
    circ = shapes.make_shape("circle", R)
    assert geometry.polygon_area(circ) == pytest.approx(0.5 * n * R**2 * math.sin(2 * math.pi / n))
    assert geometry.perimeter(circ) == pytest.approx(2 * n * R * math.sin(math.pi / n))
    # batched
    both = np.stack([UNIT_SQUARE, UNIT_SQUARE * 2])
    np.testing.assert_allclose(geometry.polygon_area(both), [1.0, 4.0])
    np.testing.assert_allclose(geometry.perimeter(both), [4.0, 8.0])


# ----------------------------------------------------------------------------- sampling


@pytest.mark.parametrize("vertices", [TRI_345, L_SHAPE, shapes.make_shape("star", 5.0)])
@pytest.mark.parametrize("K", [3, 7, 50, 256])
def test_sample_contour_equal_arc_spacing_and_weights_sum_to_perimeter(vertices, K):
    z, w = geometry.sample_contour(vertices, K)
    c_l = geometry.perimeter(vertices)
    assert z.shape == (K, 2) and w.shape == (K,)
    np.testing.assert_allclose(w, c_l / K, rtol=1e-14)
    assert w.sum() == pytest.approx(c_l, rel=1e-12)
    np.testing.assert_array_equal(z[0], vertices[0])
    s = np.array([arc_position(vertices, p) for p in z])
    np.testing.assert_allclose(s, np.arange(K) * c_l / K, atol=1e-9 * c_l)


def test_sample_contour_rejects_bad_counts():
    for bad in (2, 0, 3.5):
        with pytest.raises(ValueError, match="num_points"):
            geometry.sample_contour(UNIT_SQUARE, bad)


def test_sample_tangents_are_unit_edge_directions():
    t = geometry.sample_tangents(UNIT_SQUARE, 8)
    np.testing.assert_allclose(
        t, [[1, 0], [1, 0], [0, 1], [0, 1], [-1, 0], [-1, 0], [0, -1], [0, -1]], atol=1e-15
    )


def test_contour_centroid_eq11():
    # the centroid of the wire (not of the area): edge midpoints weighted by edge length
    z, w = geometry.sample_contour(TRI_345, 1200)
    np.testing.assert_allclose(geometry.contour_centroid(z, w), [1.5, 1.0], atol=1e-3)
    for name in ("triangle", "pentagon", "star", "circle"):
        z, w = geometry.sample_contour(shapes.make_shape(name, 7.0), 960)  # K a multiple of the sides
        np.testing.assert_allclose(geometry.contour_centroid(z, w), 0.0, atol=1e-12)
    z, w = geometry.sample_contour(UNIT_SQUARE + [3.0, -2.0], 4)  # the corners
    np.testing.assert_allclose(geometry.contour_centroid(z, w), [3.5, -1.5])
    # batched, with zero-weight padding ignored
    zb = np.stack([z, z * 0 + 100.0])
    wb = np.stack([w, w])
    wb[1, 1:] = 0.0
    np.testing.assert_allclose(geometry.contour_centroid(zb, wb), [[3.5, -1.5], [100.0, 100.0]])


# ----------------------------------------------------------------------------- containment, distance


def test_points_in_polygon_hand_cases():
    pts = np.array([[0.5, 0.5], [1.5, 1.5], [0.5, 1.5], [1.5, 0.5], [3.0, 0.5], [-0.1, 1.0], [0.99, 1.99]])
    expected = [True, False, True, True, False, False, True]
    np.testing.assert_array_equal(geometry.points_in_polygon(pts[None], L_SHAPE)[0], expected)
    # a point level with a vertex (the ray passes through it) is still counted once
    tri = np.array([[0.0, 0.0], [2.0, 1.0], [0.0, 2.0]])
    np.testing.assert_array_equal(
        geometry.points_in_polygon(np.array([[[1.0, 1.0], [3.0, 1.0], [-1.0, 1.0]]]), tri)[0],
        [True, False, False],
    )


def test_points_in_polygon_batched_per_world_and_padded():
    verts = geometry.pad_vertices([UNIT_SQUARE, TRI_345, L_SHAPE])  # (3, 6, 2)
    pts = np.array([[[0.5, 0.5], [2.0, 2.0]], [[0.9, 0.9], [3.0, 2.0]], [[1.5, 1.5], [0.5, 1.5]]])
    got = geometry.points_in_polygon(pts, verts)
    np.testing.assert_array_equal(got, [[True, False], [True, False], [False, True]])
    for e, v in enumerate([UNIT_SQUARE, TRI_345, L_SHAPE]):
        np.testing.assert_array_equal(got[e], geometry.points_in_polygon(pts[e : e + 1], v)[0])
    shared = geometry.points_in_polygon(pts, UNIT_SQUARE)  # one polygon for every world
    assert shared.shape == (3, 2)
    np.testing.assert_array_equal(shared, [[True, False], [True, False], [False, False]])


def test_nearest_on_contour_and_signed_distance_hand_cases():
    pts = np.array([[[0.5, 0.25], [2.0, 0.5], [-1.0, -1.0], [0.5, 1.0], [1.5, 1.5]]])
    nearest, dist = geometry.nearest_on_contour(pts, UNIT_SQUARE)
    np.testing.assert_allclose(nearest[0], [[0.5, 0.0], [1.0, 0.5], [0.0, 0.0], [0.5, 1.0], [1.0, 1.0]])
    np.testing.assert_allclose(dist[0], [0.25, 1.0, math.sqrt(2), 0.0, math.sqrt(0.5)])
    sd = geometry.signed_distance(pts, UNIT_SQUARE)[0]
    assert sd[0] == pytest.approx(-0.25)  # negative inside
    np.testing.assert_allclose(sd[1:], [1.0, math.sqrt(2), 0.0, math.sqrt(0.5)])
    # the concave corner of the L
    sd_l = geometry.signed_distance(np.array([[[1.2, 1.2], [0.8, 0.8]]]), L_SHAPE)[0]
    np.testing.assert_allclose(sd_l, [0.2, -math.hypot(0.2, 0.2)])


@FAST
@given(st.integers(0, 10_000))
def test_signed_distance_sign_matches_containment(seed):
    rng = np.random.default_rng(seed)
    verts = shapes.make_shape(["star", "triangle", "ellipse"][seed % 3], 10.0)
    pts = rng.uniform(-15, 15, (2, 30, 2))
    inside = geometry.points_in_polygon(pts, verts)
    sd = geometry.signed_distance(pts, verts)
    assert np.all((sd < 0) == inside)
    nearest, dist = geometry.nearest_on_contour(pts, verts)
    np.testing.assert_allclose(np.abs(sd), dist)
    np.testing.assert_allclose(np.linalg.norm(pts - nearest, axis=-1), dist, atol=1e-12)
    # no contour sample is nearer than the nearest point
    z, _ = geometry.sample_contour(verts, 500)
    dz = np.linalg.norm(pts[..., None, :] - z, axis=-1).min(axis=-1)
    assert np.all(dist <= dz + 1e-12)


# ----------------------------------------------------------------------------- enclosing circle


def brute_force_circle(points):
    """Smallest of the circles through 2 or 3 of the points that contain them all."""
    best = (None, math.inf)
    cands = []
    for a, b in itertools.combinations(points, 2):
        cands.append(((a + b) / 2, np.linalg.norm(a - b) / 2))
    for a, b, c in itertools.combinations(points, 3):
        d = 2 * ((b - a)[0] * (c - a)[1] - (b - a)[1] * (c - a)[0])
        if abs(d) < 1e-12:
            continue
        bb, cc = (b - a) @ (b - a), (c - a) @ (c - a)
        u = np.array([(c - a)[1] * bb - (b - a)[1] * cc, (b - a)[0] * cc - (c - a)[0] * bb]) / d
        cands.append((a + u, np.linalg.norm(u)))
    for centre, r in cands:
        if r < best[1] and np.all(np.linalg.norm(points - centre, axis=1) <= r * (1 + 1e-9) + 1e-12):
            best = (centre, r)
    return best


def test_smallest_enclosing_circle_triangle_and_square():
    c, r = geometry.smallest_enclosing_circle(shapes.make_shape("triangle", 25.0))
    np.testing.assert_allclose(c, 0.0, atol=1e-12)
    assert r == pytest.approx(25.0)
    c, r = geometry.smallest_enclosing_circle(UNIT_SQUARE)
    np.testing.assert_allclose(c, [0.5, 0.5])
    assert r == pytest.approx(math.sqrt(0.5))
    # obtuse triangle: the longest side is a diameter, not the circumcircle
    c, r = geometry.smallest_enclosing_circle(np.array([[0.0, 0.0], [10.0, 0.0], [5.0, 1.0]]))
    np.testing.assert_allclose(c, [5.0, 0.0])
    assert r == pytest.approx(5.0)
    c, r = geometry.smallest_enclosing_circle(shapes.make_shape("ellipse", 8.0))
    assert r == pytest.approx(8.0)


@FAST
@given(st.integers(0, 100_000), st.integers(3, 9))
def test_smallest_enclosing_circle_is_minimal_against_brute_force(seed, n):
    pts = np.random.default_rng(seed).normal(0, 10, (n, 2))
    c, r = geometry.smallest_enclosing_circle(pts)
    assert np.all(np.linalg.norm(pts - c, axis=1) <= r * (1 + 1e-9) + 1e-9)
    _, r_best = brute_force_circle(pts)
    assert r == pytest.approx(r_best, rel=1e-9)


def test_smallest_enclosing_circle_collinear_and_duplicates():
    c, r = geometry.smallest_enclosing_circle(np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0], [1.0, 0.0]]))
    np.testing.assert_allclose(c, [1.5, 0.0])
    assert r == pytest.approx(1.5)


# ----------------------------------------------------------------------------- transforms


def test_rotation_matrix():
    np.testing.assert_allclose(geometry.rotation_matrix(math.pi / 2), [[0, -1], [1, 0]], atol=1e-15)
    R = geometry.rotation_matrix(np.array([0.3, -1.2]))
    assert R.shape == (2, 2, 2)
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(2), (2, 2, 2)), atol=1e-15)


@FAST
@given(st.integers(0, 10_000))
def test_pose_transforms_round_trip(seed):
    rng = np.random.default_rng(seed)
    E, K = 3, 11
    shape_pts = rng.normal(0, 10, (E, K, 2))
    origin = rng.normal(0, 100, (E, 2))
    theta = rng.uniform(-7, 7, E)
    world = geometry.pose_to_world(shape_pts, origin, theta)
    np.testing.assert_allclose(geometry.world_to_pose(world, origin, theta), shape_pts, atol=1e-10)
    # p = R(theta) p~ + o'  (eq. 49)
    for e in range(E):
        R = geometry.rotation_matrix(theta[e])
        np.testing.assert_allclose(world[e], shape_pts[e] @ R.T + origin[e], atol=1e-10)
    # distances are invariant (eq. 50)
    d0 = np.linalg.norm(shape_pts[:, :, None] - shape_pts[:, None], axis=-1)
    d1 = np.linalg.norm(world[:, :, None] - world[:, None], axis=-1)
    np.testing.assert_allclose(d1, d0, atol=1e-9)
    # shared (K, 2) points broadcast over the worlds
    shared = geometry.pose_to_world(shape_pts[0], origin, theta)
    np.testing.assert_allclose(shared[1], geometry.pose_to_world(shape_pts[0], origin[1:2], theta[1:2])[0])


def test_y_axis_of_the_shape_frame_points_along_the_heading():
    theta = np.array([0.0, math.pi / 2])
    tip = geometry.pose_to_world(np.array([[0.0, 1.0]]), np.zeros((2, 2)), theta)[:, 0]
    np.testing.assert_allclose(tip, [[0.0, 1.0], [-1.0, 0.0]], atol=1e-15)


@FAST
@given(st.floats(0.05, 20.0), st.sampled_from(sorted(shapes.SHAPES)))
def test_compress_preserves_area_theorem_6(a, name):
    v = shapes.make_shape(name, 10.0)
    c = geometry.compress(v, np.array([a]))[0]
    assert geometry.polygon_area(c) == pytest.approx(geometry.polygon_area(v), rel=1e-12)
    np.testing.assert_allclose(c[:, 0], a * v[:, 0], rtol=1e-15)  # a across (x')
    np.testing.assert_allclose(c[:, 1], v[:, 1] / a, rtol=1e-15)  # 1/a along (y')
    assert np.ptp(c[:, 0]) == pytest.approx(a * np.ptp(v[:, 0]))


def test_pad_vertices_keeps_containment_and_distances():
    padded = geometry.pad_vertices([TRI_345, L_SHAPE])
    assert padded.shape == (2, 6, 2)
    np.testing.assert_array_equal(padded[0, 3:], np.repeat(TRI_345[-1:], 3, axis=0))
    pts = np.random.default_rng(0).uniform(-1, 5, (1, 200, 2))
    np.testing.assert_array_equal(
        geometry.points_in_polygon(pts, padded[0]), geometry.points_in_polygon(pts, TRI_345)
    )
    np.testing.assert_allclose(
        geometry.signed_distance(pts, padded[0]), geometry.signed_distance(pts, TRI_345)
    )


def test_is_simple_and_as_vertices():
    assert geometry.is_simple(L_SHAPE)
    assert not geometry.is_simple(np.array([[0, 0], [1, 1], [1, 0], [0, 1]], dtype=float))
    assert not geometry.is_simple(np.array([[0, 0], [4, 0], [4, 2], [2, 0.0], [0, 2]], dtype=float))
    with pytest.raises(ValueError, match="M >= 3"):
        geometry.as_vertices([[0, 0], [1, 1]])
    with pytest.raises(ValueError, match="NaN"):
        geometry.as_vertices([[0, 0], [1, np.nan], [1, 1]])


def test_unique_vertices_undoes_pad_vertices():
    from swarm_env.geometry import pad_vertices, unique_vertices

    tri = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    padded = pad_vertices([tri, sq])
    assert padded.shape == (2, 4, 2)
    np.testing.assert_array_equal(unique_vertices(padded[0]), tri)
    np.testing.assert_array_equal(unique_vertices(padded[1]), sq)


def test_pairwise_distances_batched_with_inf_diagonal():
    pts = np.array([[[0.0, 0.0], [3.0, 4.0], [0.0, 1.0]], [[1.0, 1.0], [1.0, 1.0], [4.0, 5.0]]])
    d = geometry.pairwise_distances(pts)
    assert d.shape == (2, 3, 3)
    assert np.all(np.isinf(d[:, [0, 1, 2], [0, 1, 2]]))
    assert d[0, 0, 1] == 5.0 and d[0, 1, 0] == 5.0 and d[0, 0, 2] == 1.0
    assert d[1, 0, 1] == 0.0 and d[1, 1, 2] == 5.0  # coincident robots are at distance 0, not inf
