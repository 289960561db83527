"""Plane geometry of support polygons: convex hulls and the stability margin.

The static stability margin (DESIGN §6) is the signed distance from the centre of mass,
projected along gravity onto the ground plane, to the nearest edge of the convex hull of the
loaded contact points: positive inside, negative outside.
"""

from __future__ import annotations

import numpy as np

#: Points closer than this to a line count as on it when testing for collinear supports [m].
COLLINEAR_TOLERANCE = 1e-9


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Vertices of the convex hull of 2-D points (M, 2), counter-clockwise (Andrew's chain).

    Fewer than three points, or collinear ones, give the hull's extreme points (1 or 2).
    """
    # Distinct points in lexicographic order, as np.unique(axis=0) gives them; Python floats,
    # since a support polygon has a handful of points and NumPy's per-call cost is the bulk.
    pts = sorted(set(map(tuple, np.asarray(points, dtype=float).reshape(-1, 2).tolist())))
    if len(pts) < 3:
        return np.array(pts, dtype=float).reshape(-1, 2)
    tolerance = COLLINEAR_TOLERANCE**2

    def chain(ordered: list[tuple[float, float]]) -> list[tuple[float, float]]:
        out: list[tuple[float, float]] = []
        for p in ordered:
            while len(out) >= 2:
                (ox, oy), (ax, ay) = out[-2], out[-1]
                if (ax - ox) * (p[1] - oy) - (ay - oy) * (p[0] - ox) > tolerance:
                    break
                out.pop()
            out.append(p)
        return out

    return np.array(chain(pts)[:-1] + chain(pts[::-1])[:-1])


def polygon_margin(hull: np.ndarray, point: np.ndarray) -> float:
    """Signed distance [m] from ``point`` to the nearest edge of a counter-clockwise hull.

    Positive inside. A hull of fewer than three vertices has no inside: the result is minus
    the distance to it (a segment or a point), so that it is never positive.
    """
    p = np.asarray(point, dtype=float)
    if hull.shape[0] == 0:
        return -np.inf
    if hull.shape[0] == 1:
        return -float(np.linalg.norm(p - hull[0]))
    if hull.shape[0] == 2:
        a, b = hull
        t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
        return -float(np.linalg.norm(p - (a + t * (b - a))))
    a = hull
    b = np.roll(hull, -1, axis=0)
    edge = b - a
    length = np.linalg.norm(edge, axis=1)
    # Inward normal of a counter-clockwise edge (ex, ey) is (-ey, ex).
    signed = (edge[:, 0] * (p[1] - a[:, 1]) - edge[:, 1] * (p[0] - a[:, 0])) / length
    if signed.min() >= 0:
        return float(signed.min())
    # Outside: the true distance to the polygon (nearest point on any edge).
    t = np.clip(np.einsum("ij,ij->i", p - a, edge) / length**2, 0.0, 1.0)
    nearest = a + t[:, None] * edge
    return -float(np.linalg.norm(p - nearest, axis=1).min())


def polygon_margins(hull: np.ndarray, points: np.ndarray) -> np.ndarray:
    """:func:`polygon_margin` of each of ``points`` (M, 2), the same numbers, at once."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if hull.shape[0] < 3:
        return np.array([polygon_margin(hull, q) for q in p])
    a = hull
    b = np.roll(hull, -1, axis=0)
    edge = b - a
    length = np.linalg.norm(edge, axis=1)
    dx = p[:, None, 0] - a[None, :, 0]  # (M, E)
    dy = p[:, None, 1] - a[None, :, 1]
    signed = (edge[:, 0] * dy - edge[:, 1] * dx) / length
    out = signed.min(axis=1)
    outside = np.flatnonzero(out < 0)
    for k in outside:  # the true distance to the polygon, as polygon_margin measures it
        out[k] = polygon_margin(hull, p[k])
    return out


def support_margin(points: np.ndarray, point: np.ndarray) -> float:
    """Stability margin [m] of ``point`` over the support polygon of contact ``points``."""
    return polygon_margin(convex_hull(points), point)


__all__ = [
    "COLLINEAR_TOLERANCE",
    "convex_hull",
    "polygon_margin",
    "polygon_margins",
    "support_margin",
]
