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
