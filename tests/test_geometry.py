"""Support polygons: the margins of many points at once are the margins one by one."""

from __future__ import annotations

import numpy as np

from quadc.geometry import convex_hull, polygon_margin, polygon_margins


def test_margins_at_once_are_the_margins_one_by_one():
    rng = np.random.default_rng(0)
    for n in (1, 2, 3, 3, 4, 5):  # a point, a segment, triangles, polygons
        for _ in range(100):
            hull = convex_hull(rng.uniform(-1.0, 1.0, (n, 2)))
            points = rng.uniform(-1.5, 1.5, (17, 2))  # inside and outside
            one_by_one = np.array([polygon_margin(hull, p) for p in points])
            assert np.array_equal(polygon_margins(hull, points), one_by_one)


def test_margin_inside_a_square_is_the_distance_to_the_nearest_side():
    hull = convex_hull(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]))
    margins = polygon_margins(hull, np.array([[0.5, 0.5], [0.1, 0.5], [2.0, 0.5], [2.0, 2.0]]))
    assert np.allclose(margins, [0.5, 0.1, -1.0, -np.sqrt(2.0)])


def _hull_with_numpy(points: np.ndarray) -> np.ndarray:
    """Andrew's chain over np.unique's rows, the NumPy code convex_hull replaced."""
    pts = np.unique(np.asarray(points, dtype=float).reshape(-1, 2), axis=0)
    if pts.shape[0] < 3:
        return pts

    def cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    lower: list[np.ndarray] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-18:
            lower.pop()
        lower.append(p)
    upper: list[np.ndarray] = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-18:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def test_the_hull_is_the_numpy_ones_vertex_for_vertex():
    # Support polygons: a few points, some repeated, some in a line, some rounded to share
    # coordinates (feet on one tread), none at all.
    rng = np.random.default_rng(3)
    for n in range(9):
        for trial in range(400):
            points = rng.uniform(-1.0, 1.0, (n, 2))
            if trial % 3 == 0:
                points = np.round(points, 1)
            if n > 2 and trial % 10 == 1:
                points[:, 1] = 0.5 * points[:, 0]
            if n > 1 and trial % 7 == 2:
                points[1] = points[0]
            hull, expected = convex_hull(points), _hull_with_numpy(points)
            assert hull.shape == expected.shape and np.array_equal(hull, expected)
            assert hull.dtype == np.float64
