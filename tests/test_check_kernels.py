"""The compiled geometry loops against brute force in NumPy."""

from __future__ import annotations

import numpy as np

from quadc.check import kernels
from quadc.check.geometry import BoxSet
from quadc.terrain import Box


def _box_distance(local: np.ndarray, half: np.ndarray) -> np.ndarray:
    q = np.abs(local) - half
    return np.sqrt(np.square(np.maximum(q, 0.0)).sum(axis=-1)) + np.minimum(q.max(axis=-1), 0.0)


def test_segment_box_distance_is_exact_and_minus_inf_only_for_segments_that_enter() -> None:
    rng = np.random.default_rng(0)
    half = np.array([0.3, 0.12, 0.06])
    a = rng.uniform(-0.6, 0.6, (4000, 3))
    b = a + rng.normal(0.0, 0.2, (4000, 3))
    b[:200] = a[:200]  # points
    b[200:400, 1:] = a[200:400, 1:]  # parallel to the x axis
    d = kernels.segment_box_distances(a, b, half)
    t = np.linspace(0.0, 1.0, 2001)
    along = _box_distance(a[:, None] + t[None, :, None] * (b - a)[:, None], half).min(axis=1)
    finite = np.isfinite(d)
    step = np.linalg.norm(b - a, axis=1) / 2000  # the sampled minimum is within half a step
    assert np.all(d[finite] <= along[finite] + 1e-12)
    assert np.all(d[finite] >= along[finite] - step[finite] / 2 - 1e-12)
    assert np.all(along[~finite] <= step[~finite])  # the segment meets the box
    assert finite.sum() > 3000 and (~finite).sum() > 100


def test_sphere_queries_match_every_box_measured() -> None:
    rng = np.random.default_rng(1)
    boxes = []
    for k in range(40):
        angle = rng.uniform(-0.4, 0.4) if k % 3 == 0 else 0.0
        c, s = np.cos(angle), np.sin(angle)
        rotation = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
        boxes.append(
            Box(
                center=np.array([rng.uniform(0, 8), 0.0, rng.uniform(-0.2, 0.2)]),
                half_extents=np.array([rng.uniform(0.01, 1.0), 1.0, rng.uniform(0.02, 0.2)]),
                rotation=rotation,
                kind="flat",
                segment=k,
            )
        )
    boxes.append(boxes[5])  # a tie: the lower index wins
    box_set = BoxSet.of(boxes)
    points = rng.uniform([-0.5, -1.5, -0.3], [8.5, 1.5, 0.6], (5000, 3))
    radii = rng.uniform(0.0, 0.1, 5000)
    every = (
        np.stack(
            [
                _box_distance(
                    (points - b.center) @ np.asarray(b.rotation), np.asarray(b.half_extents)
                )
                for b in boxes
            ],
            axis=1,
        )
        - radii[:, None]
    )
    reach = 0.3
    d, index = box_set.nearest(points, radii, reach)
    near = every.min(axis=1) <= reach
    assert np.allclose(d[near], every.min(axis=1)[near], atol=1e-12)
    assert np.array_equal(index[near], every.argmin(axis=1)[near])
    assert not np.any(index == len(boxes) - 1)
    assert np.all(d[~near] > reach)  # beyond the reach: larger, or inf
    spheres, hit = box_set.near(points, radii, 0.05)
    expected = set(zip(*np.nonzero(every < 0.05), strict=True))
    assert set(zip(spheres.tolist(), hit.tolist(), strict=True)) == expected


def test_an_active_set_with_an_infinite_bound_or_a_nan_is_never_certified() -> None:
    """The statics' shortcut keeps an answer only where its KKT conditions hold; an active set
    that holds a row at an infinite bound, or data with NaN, must fall back to qpOASES."""
    a = np.array([[[1.0, 1.0], [1.0, -1.0]]])
    h, g = np.full(2, 1e-6), np.array([1.0, 0.0])
    lbx, ubx = np.full(2, -np.inf), np.full(2, np.inf)
    both_upper = np.array([[1, 1, 0, 0]], dtype=np.int8)
    infinite = (a, np.zeros((1, 2)), np.full((1, 2), np.inf), lbx, ubx, h, g)
    _, certified = kernels.solve_on_active_sets(
        infinite, np.array([0]), both_upper, 1e-14, 1e-7, 1e-9
    )
    assert not certified[0]
    # min x0 s.t. x0 + x1 >= 0, x0 - x1 >= 0: the vertex x = 0 with both rows at their
    # lower bounds (multipliers of the lower sign) is the optimum...
    finite = (a, np.zeros((1, 2)), np.full((1, 2), np.inf), lbx, ubx, np.zeros(2), g)
    both_lower = np.array([[-1, -1, 0, 0]], dtype=np.int8)
    x, certified = kernels.solve_on_active_sets(
        finite, np.array([0]), both_lower, 1e-14, 1e-7, 1e-9
    )
    assert certified[0] and np.allclose(x[0], 0.0)
    # ... and not once a row's data is NaN.
    broken = (a.copy(), *finite[1:])
    broken[0][0, 1, 1] = np.nan
    _, certified = kernels.solve_on_active_sets(
        broken, np.array([0]), both_lower, 1e-14, 1e-7, 1e-9
    )
    assert not certified[0]
