"""Named target shapes as validated polygons.

Every factory returns vertices (M, 2) float64, counter-clockwise, centred on the origin of the
shape frame, sized by the circumradius ``radius`` (metres). Regular polygons have a vertex on
the +y' axis, so a triangle points along the direction of motion (section 3.3).

``polygon(vertices)`` validates any user polygon: fewer than three vertices, NaN, a zero
area or a self-intersecting outline raises ``ValueError``; a clockwise outline is
**reoriented** (reversed) to counter-clockwise rather than rejected.

User vertices (``shape=[[x', y'], ...]``) are in the **target frame**, in metres: relative to
the target's origin (where the scenario's motion -- or the ``origin=(x, y)`` override of
``make_scenario`` -- places it), with y' along the target's heading (+y for a static target).
They are used as given: ``radius`` sizes named shapes only, and giving both ``shape=``
vertices and ``radius=`` to ``make_scenario`` raises (scale the vertices yourself);
the scenario's radius then becomes the vertices' circumradius about the frame origin
(``circumradius(vertices)``), which sets the observation's distance scale.

| name       | factory                               |
|------------|---------------------------------------|
| triangle   | ``regular_polygon(3, radius)``        |
| square     | axis-aligned, ``regular_polygon(4, radius, pi/4)`` |
| pentagon   | ``regular_polygon(5, radius)``        |
| hexagon    | ``regular_polygon(6, radius)``        |
| star       | 5-point star, inner radius radius / 2 |
| circle     | 64-gon                                |
| ellipse    | 64-gon, semi-axes radius, radius / 2  |
| rectangle  | 2:1 rectangle inscribed in the circle |
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from swarm_env.geometry import _brief, as_vertices, is_simple, signed_area

__all__ = [
    "SHAPES",
    "regular_polygon",
    "star",
    "circle",
    "ellipse",
    "rectangle",
    "polygon",
    "make_shape",
    "circumradius",
]


def polygon(vertices: object) -> np.ndarray:
    """Validate a simple polygon and return it counter-clockwise.

    Raises:
        ValueError: fewer than 3 vertices, non-finite values, zero area, or self-intersection.
    """
    v = as_vertices(vertices)
    if np.any(np.all(np.isclose(v, np.roll(v, -1, axis=0), rtol=0, atol=1e-12), axis=1)):
        raise ValueError(f"polygon has repeated consecutive vertices: {_brief(v.tolist())}")
    spread = np.linalg.svd(v - v.mean(axis=0), compute_uv=False)
    if spread[-1] <= 1e-12 * max(spread[0], 1e-300):
        raise ValueError(f"polygon is degenerate (all vertices collinear, zero area): {_brief(v.tolist())}")
    if not is_simple(v):  # before the area: a bow-tie's two lobes can cancel to zero area
        raise ValueError(f"polygon is not simple (its edges cross): {_brief(v.tolist())}")
    area = signed_area(v)
    scale = np.max(np.ptp(v, axis=0)) ** 2
    if abs(area) <= 1e-12 * max(scale, 1e-300):
        raise ValueError(f"polygon is degenerate (zero area): {_brief(v.tolist())}")
    if area < 0:
        v = v[::-1].copy()
    return v


def _check_radius(radius: float) -> float:
    r = float(radius)
    if not np.isfinite(r) or r <= 0:
        raise ValueError(f"radius must be a positive finite number of metres, got {radius!r}")
    return r


def regular_polygon(sides: int, radius: float = 1.0, rotation: float = 0.0) -> np.ndarray:
    """Regular n-gon of circumradius ``radius`` with a vertex on +y', turned by ``rotation``."""
    if int(sides) != sides or sides < 3:
        raise ValueError(f"a regular polygon needs an integer number of sides >= 3, got {sides!r}")
    r = _check_radius(radius)
    ang = np.pi / 2 + rotation + 2 * np.pi * np.arange(int(sides)) / int(sides)
    return np.stack([r * np.cos(ang), r * np.sin(ang)], axis=1)


def star(radius: float = 1.0, inner_radius: float | None = None, points: int = 5) -> np.ndarray:
    """Star with ``points`` tips at ``radius`` and notches at ``inner_radius`` (default R/2)."""
    r = _check_radius(radius)
    ri = r / 2 if inner_radius is None else _check_radius(inner_radius)
    if ri >= r:
        raise ValueError(f"inner_radius {ri} must be smaller than radius {r}")
    if int(points) != points or points < 3:
        raise ValueError(f"a star needs an integer number of points >= 3, got {points!r}")
    n = 2 * int(points)
    ang = np.pi / 2 + 2 * np.pi * np.arange(n) / n
    rad = np.where(np.arange(n) % 2 == 0, r, ri)
    return np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)


def circle(radius: float = 1.0, segments: int = 64) -> np.ndarray:
    """Circle approximated by a regular ``segments``-gon."""
    return regular_polygon(segments, radius)


def ellipse(radius: float = 1.0, minor_radius: float | None = None, segments: int = 64) -> np.ndarray:
    """Ellipse with semi-axes ``radius`` (along y') and ``minor_radius`` (default R/2, along x')."""
    r = _check_radius(radius)
    rm = r / 2 if minor_radius is None else _check_radius(minor_radius)
    ang = np.pi / 2 + 2 * np.pi * np.arange(segments) / segments
    return np.stack([rm * np.cos(ang), r * np.sin(ang)], axis=1)


def rectangle(radius: float = 1.0, aspect: float = 2.0) -> np.ndarray:
    """Rectangle inscribed in the circle of radius ``radius``, height/width = ``aspect``."""
    r = _check_radius(radius)
    w = 2 * r / np.sqrt(1 + aspect**2)
    h = aspect * w
    return np.array([[-w / 2, -h / 2], [w / 2, -h / 2], [w / 2, h / 2], [-w / 2, h / 2]])


SHAPES: dict[str, Callable[[float], np.ndarray]] = {
    "triangle": lambda r: regular_polygon(3, r),
    "square": lambda r: regular_polygon(4, r, rotation=np.pi / 4),
    "pentagon": lambda r: regular_polygon(5, r),
    "hexagon": lambda r: regular_polygon(6, r),
    "star": lambda r: star(r),
    "circle": lambda r: circle(r),
    "ellipse": lambda r: ellipse(r),
    "rectangle": lambda r: rectangle(r),
}


def circumradius(vertices: np.ndarray) -> float:
    """The largest distance of a vertex from the shape frame's origin (m): for the named shapes
    the ``radius`` they were made with."""
    v = np.asarray(vertices, dtype=np.float64)
    return float(np.sqrt((v**2).sum(axis=-1)).max())


def make_shape(shape: str | object, radius: float = 1.0) -> np.ndarray:
    """A registered shape name sized by ``radius``, or user vertices in the target frame (metres,
    used as given and validated; ``radius`` does not apply to them).

    Raises:
        ValueError: an unknown name (the message lists the registered ones) or an invalid polygon.
    """
    if isinstance(shape, str):
        if shape not in SHAPES:
            import difflib

            near = difflib.get_close_matches(shape, sorted(SHAPES), n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise ValueError(f"unknown shape {shape!r}{hint}; registered shapes: {sorted(SHAPES)}")
        return polygon(SHAPES[shape](radius))
    return polygon(shape)
