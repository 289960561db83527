"""Static stability margin: the polygon of the loaded contacts, the CoM, the mission's margin."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from quadc.check import run_checks, stability
from quadc.check.context import CheckContext
from quadc.geometry import support_margin
from quadc.limits import Thresholds
from tests.check_tables import (
    damaged,
    flat_terrain,
    kinds,
    mission,
    shift_table,
    sprawl_table,
)
from tests.tables import packaged_robot


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull, counter-clockwise (Andrew's monotone chain), collinear points dropped."""
    pts = sorted(map(tuple, points))

    def half(seq: list[tuple[float, float]]) -> list[tuple[float, float]]:
        out: list[tuple[float, float]] = []
        for p in seq:
            while len(out) >= 2:
                (ax, ay), (bx, by) = out[-2], out[-1]
                if (bx - ax) * (p[1] - ay) - (by - ay) * (p[0] - ax) > 1e-12:
                    break
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _reference_margin(points: np.ndarray, com: np.ndarray) -> float:
    """Signed distance from com to the boundary of the hull of points (2-D), by brute force."""
    hull = _hull(points)
    edges = list(zip(hull, np.roll(hull, -1, axis=0), strict=True))
    inside = all(
        (b[0] - a[0]) * (com[1] - a[1]) - (b[1] - a[1]) * (com[0] - a[0]) >= 0 for a, b in edges
    )

    def seg(a: np.ndarray, b: np.ndarray) -> float:
        e = b - a
        t = min(1.0, max(0.0, float(np.dot(com - a, e) / np.dot(e, e))))
        return float(np.linalg.norm(com - a - t * e))

    d = min(seg(a, b) for a, b in edges)
    return d if inside else -d


def test_clean_table_margin_is_the_distance_to_the_nearest_edge_of_the_feet_rectangle() -> None:
    table = shift_table()
    ctx = CheckContext(table, flat_terrain(), packaged_robot())
    result = stability.check(ctx)
    assert result.violations == []
    feet = ctx.contact_points[:, :4, :2]
    half_width = feet[:, :, 1].max(axis=1) - ctx.com[:, 1]  # nearest: the left edge
    # The planted feet roll a little as the body shifts, so the four contacts are a
    # quadrilateral, not quite a rectangle: measure it with the planner's own polygon code.
    expected = np.array([support_margin(f, c[:2]) for f, c in zip(feet, ctx.com, strict=True)])
    assert np.allclose(result.series["stability_margin"], expected, atol=1e-12)
    rectangle = np.minimum.reduce(
        [
            feet[:, :, 1].max(axis=1) - ctx.com[:, 1],
            ctx.com[:, 1] - feet[:, :, 1].min(axis=1),
            feet[:, :, 0].max(axis=1) - ctx.com[:, 0],
            ctx.com[:, 0] - feet[:, :, 0].min(axis=1),
        ]
    )
    assert np.allclose(expected, rectangle, atol=1e-4)  # rolling moves the soles < 0.1 mm apart
    assert half_width.min() > 0.03


def test_the_checks_centre_of_mass_is_pinocchios() -> None:
    robot = packaged_robot()
    table = shift_table()
    ctx = CheckContext(table, flat_terrain(), robot)
    for k in (0, 80, table.n - 1):
        q = robot.q_pin(table.base_position[k], table.base_quat[k], table.joints[k])[0]
        assert np.allclose(ctx.com[k], robot.pin_com(q), atol=1e-12)


def test_a_mission_with_a_larger_margin_is_a_stability_violation() -> None:
    table = shift_table()
    strict = mission(
        "schema_version: 1\nlimits: {stability_margin: 0.2}\nterrain:\n"
        "  - {type: flat, length: 2.0}\n"
    )
    report = run_checks(table, flat_terrain(), packaged_robot(), strict.limits)
    assert kinds(report) == {"stability"}
    (v,) = report.violations
    assert v.limit == 0.2 and v.value == report.summary["min_stability_margin"] < 0.2
    assert v.leg is not None and "-" in v.leg  # the nearest edge, e.g. RF-RH
    assert (v.samples, v.time_end) == (table.n, table.duration)


def test_fewer_than_three_supports_is_a_violation_naming_them() -> None:
    table = shift_table()
    contacts = table.contacts.copy()
    contacts[:, 1:3] = False  # only LF and RH bear load
    result = stability.check(
        CheckContext(damaged(table, contacts=contacts), flat_terrain(), packaged_robot())
    )
    (v,) = result.violations
    assert v.leg == "LF,RH" and "only 2 supports" in v.message
    assert v.value <= 0


def test_no_support_gives_minus_infinity_and_null_in_json() -> None:
    table = shift_table()
    report = run_checks(
        damaged(table, contacts=np.zeros_like(table.contacts)), flat_terrain(), packaged_robot()
    )
    stab = [v for v in report.violations if v.kind == "stability"]
    assert stab[0].value == -math.inf
    assert stab[0].to_json()["value"] is None
    assert report.to_json()["summary"]["min_stability_margin"] is None


def test_wheels_count_while_the_body_rests() -> None:
    table = sprawl_table()
    ctx = CheckContext(table, flat_terrain(), packaged_robot())
    with_wheels = stability.check(ctx).series["stability_margin"]
    no_feet = damaged(table, contacts=np.zeros_like(table.contacts))
    wheels_only = stability.check(CheckContext(no_feet, flat_terrain(), packaged_robot()))
    assert wheels_only.violations == []  # the four wheels alone hold the body up
    assert (with_wheels > wheels_only.series["stability_margin"]).all()


def test_collinear_supports_span_no_polygon() -> None:
    points = np.array([[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [5.0, 5.0]]])
    loaded = np.array([[True, True, True, False]])
    margin, _, polygon = stability.margins(points, loaded, np.array([[1.0, 0.5]]))
    assert not polygon[0] and math.isclose(margin[0], -0.5)


coordinate = st.floats(-1.0, 1.0, allow_nan=False)


@given(
    st.lists(st.tuples(coordinate, coordinate), min_size=3, max_size=8),
    st.lists(st.booleans(), min_size=8, max_size=8),
    st.tuples(coordinate, coordinate),
)
def test_margin_is_the_signed_distance_to_the_hull(points, mask, com) -> None:
    pts = np.array(points)
    loaded = np.array(mask[: len(points)])
    if loaded.sum() < 3:
        loaded[:3] = True
    hull_points = pts[loaded]
    area = _hull(hull_points)
    if len(area) < 3 or _area(area) < 1e-6:
        return  # degenerate: covered by the collinear test
    c = np.array(com)
    margin, _, polygon = stability.margins(pts[None], loaded[None], c[None])
    assert polygon[0]
    assert math.isclose(margin[0], _reference_margin(hull_points, c), abs_tol=1e-9)


def _area(hull: np.ndarray) -> float:
    x, y = hull[:, 0], hull[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def test_thresholds_default_margin_is_3_cm() -> None:
    assert Thresholds().stability_margin == 0.03
