"""Named target shapes and polygon validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarm_env import geometry, shapes


@pytest.mark.parametrize("name", sorted(shapes.SHAPES))
@pytest.mark.parametrize("radius", [0.5, 25.0, 100.0])
def test_every_registered_shape_is_valid_ccw_and_sized_by_circumradius(name, radius):
    v = shapes.make_shape(name, radius)
    assert v.dtype == np.float64 and v.ndim == 2 and v.shape[1] == 2 and len(v) >= 3
    assert geometry.is_simple(v)
    assert geometry.signed_area(v) > 0  # counter-clockwise
    np.testing.assert_array_equal(shapes.polygon(v), v)  # already valid: returned as is
    r = np.linalg.norm(v, axis=1)
    assert r.max() == pytest.approx(radius, rel=1e-12)  # circumradius as asked, centred on o'
    _, R = geometry.smallest_enclosing_circle(v)
    assert R == pytest.approx(radius, rel=1e-9)


def test_regular_polygons_point_along_plus_y_and_have_equal_sides():
    for n in (3, 4, 5, 6, 9):
        v = shapes.regular_polygon(n, 10.0)
        np.testing.assert_allclose(v[0], [0.0, 10.0], atol=1e-12)
        sides = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)
        np.testing.assert_allclose(sides, 2 * 10.0 * math.sin(math.pi / n))
    sq = shapes.make_shape("square", math.sqrt(2))
    np.testing.assert_allclose(np.sort(np.abs(sq), axis=0), np.ones((4, 2)))  # axis-aligned
    star = shapes.make_shape("star", 10.0)
    np.testing.assert_allclose(np.linalg.norm(star, axis=1)[1::2], 5.0)  # inner radius R / 2


def test_clockwise_input_is_reoriented():
    ccw = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 1.0], [0.0, 2.0]])
    got = shapes.polygon(ccw[::-1])
    assert geometry.signed_area(got) > 0
    np.testing.assert_array_equal(got, ccw)
    np.testing.assert_array_equal(shapes.make_shape(ccw[::-1].tolist()), ccw)


@pytest.mark.parametrize(
    "vertices, message",
    [
        ([[0, 0], [1, 1], [1, 0], [0, 1]], "not simple"),  # bow-tie
        ([[0, 0], [4, 0], [4, 3], [2, -1], [0, 3]], "not simple"),
        ([[0, 0], [1, 0], [2, 0]], "degenerate"),  # collinear
        ([[0, 0], [1, 1], [2, 2], [3, 3]], "degenerate"),
        ([[0, 0], [1, 0]], "M >= 3"),
        ([[0, 0], [1, 0], [1, 1], [1, 1]], "repeated"),
        ([[0, 0], [1, np.nan], [1, 1]], "NaN"),
        ([[0, 0], [1, np.inf], [1, 1]], "NaN or infinite"),
        ([0, 1, 2, 3], "shape"),
    ],
)
def test_invalid_polygons_raise_value_error_with_a_clear_message(vertices, message):
    with pytest.raises(ValueError, match=message):
        shapes.polygon(vertices)
    with pytest.raises(ValueError, match=message):
        shapes.make_shape(np.asarray(vertices, dtype=float))


def test_unknown_name_lists_the_registered_shapes():
    with pytest.raises(ValueError, match="hexagram") as info:
        shapes.make_shape("hexagram", 1.0)
    for name in shapes.SHAPES:
        assert name in str(info.value)


@pytest.mark.parametrize("radius", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_radius_raises(radius):
    with pytest.raises(ValueError, match="radius"):
        shapes.make_shape("triangle", radius)


def test_bad_factory_arguments_raise():
    with pytest.raises(ValueError, match="sides"):
        shapes.regular_polygon(2, 1.0)
    with pytest.raises(ValueError, match="inner_radius"):
        shapes.star(1.0, inner_radius=2.0)
    with pytest.raises(ValueError, match="points"):
        shapes.star(1.0, points=2)


@settings(max_examples=40, deadline=None)
@given(st.integers(3, 40), st.floats(0.01, 1e4), st.floats(-math.pi, math.pi))
def test_regular_polygon_property(n, radius, rotation):
    v = shapes.polygon(shapes.regular_polygon(n, radius, rotation))
    assert geometry.signed_area(v) > 0
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), radius, rtol=1e-12)
    assert geometry.polygon_area(v) == pytest.approx(
        0.5 * n * radius**2 * math.sin(2 * math.pi / n), rel=1e-9
    )
