"""quadc.terrain: the course's surfaces against hand-computed geometry (DESIGN §3)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from quadc.mission import load_mission, parse_mission
from quadc.terrain import (
    CASE_WALL,
    HOLE_DEPTH,
    STONE_FIELD_HALF_WIDTH,
    TERRAIN_WIDTH,
    Box,
    Edge,
    Terrain,
    build_terrain,
)

MISSIONS = Path(__file__).resolve().parent.parent / "missions"


def terrain_of(*segments: str, extra: str = "") -> Terrain:
    text = "schema_version: 1\n" + extra + "terrain:\n"
    text += "".join(f"  - {{{seg}}}\n" for seg in segments)
    return Terrain.from_mission(parse_mission(text, "t.yaml"))


def test_flat():
    t = terrain_of("type: flat, length: 2.0")
    x = np.array([-5.0, 0.0, 1.0, 2.0, 7.0])
    np.testing.assert_array_equal(t.height(x), 0.0)
    np.testing.assert_array_equal(t.kind(x), ["ground", "flat", "flat", "ground", "ground"])
    np.testing.assert_array_equal(t.segment_at(x), [-1, 0, 0, -1, -1])
    assert t.edges == () and t.holes == ()
    assert (t.start_x, t.end_x, t.goal_x) == (0.0, 2.0, 2.0)


def test_doorsill():
    t = terrain_of("type: flat, length: 1.0", "type: doorsill, height: 0.15, depth: 0.25")
    x = np.array([0.99, 1.0, 1.1, 1.2499, 1.25, 2.0])
    np.testing.assert_allclose(t.height(x), [0, 0.15, 0.15, 0.15, 0, 0])
    np.testing.assert_allclose(t.top(x), [0, 0.15, 0.15, 0.15, 0.15, 0])  # both sides at edges
    np.testing.assert_allclose(t.level(x), 0.0)
    assert t.edges == (
        Edge(1.0, 0.0, 0.15, "up", 1),
        Edge(1.25, 0.0, 0.15, "down", 1),
    )
    assert t.placed[1].z0 == t.placed[1].z1 == 0.0


def test_stairs_up():
    t = terrain_of("type: flat, length: 0.5", "type: stairs, steps: 3, rise: 0.15, run: 0.3")
    # Tread i at z0 + (i + 1)·rise on [x0 + i·run, x0 + (i + 1)·run]; the first riser at x0.
    x = np.array([0.49, 0.5, 0.79, 0.8, 1.1, 1.39, 1.4, 3.0])
    np.testing.assert_allclose(t.height(x), [0, 0.15, 0.15, 0.30, 0.45, 0.45, 0.45, 0.45])
    np.testing.assert_allclose(t.level(x), t.height(x))
    assert close(
        [(e.x, e.z_low, e.z_high, e.direction) for e in t.edges],
        [(0.5, 0.0, 0.15, "up"), (0.8, 0.15, 0.30, "up"), (1.1, 0.30, 0.45, "up")],
    )
    assert all(e.segment == 1 for e in t.edges)
    assert t.placed[1].z1 == pytest.approx(0.45)
    np.testing.assert_array_equal(t.slope_angle(x), 0.0)


def test_stairs_down():
    t = terrain_of("type: stairs, steps: 2, rise: -0.2, run: 0.25", "type: flat, length: 1")
    x = np.array([-0.1, 0.0, 0.24, 0.25, 0.6])
    np.testing.assert_allclose(t.height(x), [0, -0.2, -0.2, -0.4, -0.4])
    assert close(
        [(e.x, e.z_low, e.z_high, e.direction) for e in t.edges],
        [(0.0, -0.2, 0.0, "down"), (0.25, -0.4, -0.2, "down")],
    )
    np.testing.assert_allclose(t.top(0.25), -0.2)


def test_slope_by_rise_and_by_angle():
    t = terrain_of("type: slope, length: 2.0, rise: 0.5", "type: slope, length: 1, angle_deg: -45")
    x = np.array([0.0, 1.0, 2.0, 2.5, 3.0, 4.0])
    np.testing.assert_allclose(t.height(x), [0, 0.25, 0.5, 0.0, -0.5, -0.5], atol=1e-15)
    np.testing.assert_allclose(t.level(x), t.height(x))
    np.testing.assert_allclose(
        t.slope_angle(x), [math.atan(0.25)] * 2 + [-math.pi / 4] * 2 + [0.0, 0.0]
    )
    assert t.edges == ()  # kinks are not edges
    assert t.placed[1].z1 == pytest.approx(-0.5)
    assert t.height(3.0) == t.placed[1].z1  # the ends are exact, not extrapolated


def test_gap():
    t = terrain_of("type: flat, length: 1", "type: gap, width: 0.2", "type: flat, length: 1")
    x = np.array([0.99, 1.0, 1.1, 1.2, 1.5])
    np.testing.assert_allclose(t.height(x), [0, -HOLE_DEPTH, -HOLE_DEPTH, 0, 0])
    np.testing.assert_allclose(t.top(x), [0, 0, -HOLE_DEPTH, 0, 0])
    np.testing.assert_allclose(t.level(x), 0.0)
    np.testing.assert_array_equal(t.is_hole(x), [False, True, True, False, False])
    assert t.holes == ((1.0, 1.2),)
    assert [(e.x, e.direction, e.segment) for e in t.edges] == [(1.0, "down", 1), (1.2, "up", 1)]
    assert t.edges[0].height == pytest.approx(HOLE_DEPTH)


def test_adjacent_gaps_make_one_hole_and_faces_at_one_x_one_edge():
    t = terrain_of(
        "type: flat, length: 1",
        "type: gap, width: 0.2",
        "type: gap, width: 0.1",
        "type: doorsill, height: 0.1, depth: 0.2",
    )
    assert close(list(t.holes), [(1.0, 1.3)])
    assert close(
        [(e.x, e.z_low, e.z_high, e.segment) for e in t.edges],
        [(1.0, -1.0, 0.0, 1), (1.3, -1.0, 0.1, 3), (1.5, 0.0, 0.1, 3)],
    )


def test_sand():
    t = terrain_of("type: flat, length: 1", "type: sand, length: 1.5, height: 0.07, sink: 0.02")
    w = CASE_WALL
    x = np.array([0.99, 1.0, 1.0 + w / 2, 1.0 + w, 1.75, 2.5 - w / 2, 2.5])
    np.testing.assert_allclose(t.height(x), [0, 0.07, 0.07, 0.05, 0.05, 0.07, 0])
    np.testing.assert_allclose(t.top(x), [0, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07])
    np.testing.assert_allclose(t.level(x), 0.0)
    assert close(
        [(e.x, e.z_low, e.z_high, e.direction) for e in t.edges],
        [
            (1.0, 0, 0.07, "up"),
            (1 + w, 0.05, 0.07, "down"),
            (2.5 - w, 0.05, 0.07, "up"),
            (2.5, 0, 0.07, "down"),
        ],
    )
    # Without sinking, the case is one surface at its rim.
    t = terrain_of("type: sand, length: 1.0, height: 0.05, sink: 0")
    assert [e.x for e in t.edges] == [0.0, 1.0]


def test_stones_case_and_its_worst_case_top():
    t = terrain_of("type: stones, length: 1.5, height: 0.07, stone_size: 0.04, seed: 7")
    x = np.array([-0.1, 0.0, 0.7, 1.5])
    np.testing.assert_allclose(t.height(x), [0, 0.07, 0.07, 0])
    np.testing.assert_allclose(t.top(x), [0, 0.11, 0.11, 0.11])
    np.testing.assert_array_equal(t.kind(x), ["ground", "stones", "stones", "ground"])
    assert [(e.x, e.direction) for e in t.edges] == [(0.0, "up"), (1.5, "down")]


def test_scalars_in_scalars_out():
    t = terrain_of("type: doorsill, height: 0.1, depth: 0.2")
    assert float(t.height(0.1)) == 0.1 and np.ndim(t.height(0.1)) == 0
    assert t.kind(0.1) == "doorsill"
    assert int(t.segment_at(5.0)) == -1
    assert not bool(t.is_hole(0.1))
    assert t.height(np.zeros((2, 3))).shape == (2, 3)
    assert t.laid_height(np.zeros((2, 3)), 0.0).shape == (2, 3)


def test_nan_is_never_turned_into_a_number():
    t = terrain_of("type: stones, length: 1.5, height: 0.07, stone_size: 0.04")
    x = np.array([0.5, np.nan])
    for query in (t.height, t.top, t.level, t.slope_angle):
        assert np.isnan(query(x)).tolist() == [False, True]
    assert np.isnan(t.laid_height(x, 0.0)).tolist() == [False, True]
    assert np.isnan(t.laid_height(0.5, [0.0, np.nan])).tolist() == [False, True]
    for query in (t.kind, t.segment_at, t.is_hole):
        with pytest.raises(ValueError, match="NaN"):
            query(x)


@pytest.mark.parametrize("name", ["course", "sand_stones", "gap"])
def test_compiled_lookup_is_searchsorted_then_interpolation(name):
    """The one-pass lookup finds the same piece as np.searchsorted, at and between the
    pieces' ends, on either side, and gives the same bits."""
    t = Terrain.from_mission(load_mission(MISSIONS / f"{name}.yaml"))
    ends = np.concatenate([t._x0, t._x1])
    ends = ends[np.isfinite(ends)]
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.uniform(-1.0, t.end_x + 1.0, 5000), ends, np.nextafter(ends, -np.inf)])
    x = np.concatenate([x, [np.nan, -np.inf, np.inf]])
    for values in (t._h, t._t, t._l):
        for side in ("right", "left"):
            expected = t._linear(t._index(x, side), x, values)
            assert np.array_equal(t._at(x, values, side), expected, equal_nan=True)


def test_kind_in_is_isin_of_the_kinds():
    t = Terrain.from_mission(load_mission(MISSIONS / "course.yaml"))
    x = np.linspace(-1.0, t.end_x + 1.0, 5001)
    for kinds in (("stones",), ("stones", "sand"), ("gap",), ("ground", "flat")):
        assert np.array_equal(t.kind_in(x, kinds), np.isin(t.kind(x), kinds))
    assert t.kind_in(x, ("stones",)).any() and t.is_hole(x).any()
    with pytest.raises(ValueError, match="NaN"):
        t.kind_in(np.array([np.nan]), ("gap",))


def test_levels_chain_segment_to_segment():
    t = Terrain.from_mission(load_mission(MISSIONS / "course.yaml"))
    for a, b in zip(t.placed, t.placed[1:], strict=False):
        assert b.x0 == a.x1 and b.z0 == a.z1
    assert t.placed[-1].z1 == pytest.approx(0.0, abs=1e-12)
    assert build_terrain(load_mission(MISSIONS / "course.yaml")).edges == t.edges


def test_doorsill_stairs_is_the_papers_steep_flight():
    t = Terrain.from_mission(load_mission(MISSIONS / "doorsill_stairs.yaml"))
    stairs = t.placed[3]
    assert math.degrees(stairs.segment.angle) == pytest.approx(36.87, abs=0.01)
    assert stairs.z1 == pytest.approx(0.6)
    assert len([e for e in t.edges if e.direction == "up"]) == 1 + 4


def test_safe_footholds():
    t = terrain_of(
        "type: flat, length: 1",
        "type: stairs, steps: 2, rise: 0.1, run: 0.3",
        "type: gap, width: 0.2",
        "type: flat, length: 1",
    )
    m = 0.05
    got = [(f.x0, f.x1, f.kind, f.segment) for f in t.safe_footholds(m)]
    assert close(
        got,
        [
            (-math.inf, 0.0, "ground", -1),
            (0.0, 1 - m, "flat", 0),
            (1 + m, 1.3 - m, "stairs", 1),
            (1.3 + m, 1.6 - m, "stairs", 1),
            (1.8 + m, 2.8, "flat", 3),
            (2.8, math.inf, "ground", -1),
        ],
    )
    for f in t.safe_footholds(m):
        for e in t.edges:
            assert not (e.x - m < f.x0 < e.x + m or e.x - m < f.x1 < e.x + m)
        assert not any(a < (f.x0 + f.x1) / 2 < b for a, b in t.holes)
    with pytest.raises(ValueError):
        t.safe_footholds(-0.1)
    # A tread narrower than two margins holds no foothold.
    assert not [f for f in t.safe_footholds(0.16) if f.kind == "stairs"]


def test_stones_are_laid_deterministically():
    text = "type: stones, length: 1.5, height: 0.07, stone_size: 0.04, seed: {}"
    a = terrain_of("type: flat, length: 1", text.format(7))
    b = terrain_of("type: flat, length: 1", text.format(7))
    c = terrain_of("type: flat, length: 1", text.format(8))
    centres = np.array([s.center for s in a.stones])
    np.testing.assert_array_equal(centres, [s.center for s in b.stones])
    assert not np.array_equal(centres, [s.center for s in c.stones])
    assert 200 <= len(a.stones) <= 500
    size = 0.04
    for stone in a.stones:
        assert stone.kind == "stone" and stone.segment == 1
        assert np.all(stone.half_extents >= 0.25 * size - 1e-12)
        assert np.all(stone.half_extents <= 0.5 * size + 1e-12)
        assert stone.center[2] - stone.half_extents[2] == pytest.approx(0.07)  # on the floor
        corners = (
            stone.center[:2]
            + (
                stone.rotation[:2, :2]
                @ (np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]]) * stone.half_extents[:2]).T
            ).T
        )
        assert np.all((corners[:, 0] >= 1.0) & (corners[:, 0] <= 2.5))
        assert np.all(np.abs(corners[:, 1]) <= STONE_FIELD_HALF_WIDTH)
    # No two stones overlap: centres are farther apart than their half diagonals add up to.
    radius = np.array([np.hypot(*s.half_extents[:2]) for s in a.stones])
    d = np.linalg.norm(centres[:, None, :2] - centres[None, :, :2], axis=-1)
    np.fill_diagonal(d, np.inf)
    assert np.all(d > radius[:, None] + radius[None, :])


def test_laid_height_sees_the_stones():
    t = terrain_of(
        "type: flat, length: 1",
        "type: stones, length: 1.5, height: 0.07, stone_size: 0.04, seed: 7",
    )
    for stone in t.stones[:40]:
        top = stone.center[2] + stone.half_extents[2]
        assert t.laid_height(stone.center[0], stone.center[1]) == pytest.approx(top)
    x = np.linspace(1.0, 2.5, 301, endpoint=False)
    y = np.linspace(-0.6, 0.6, 121)
    xx, yy = np.meshgrid(x, y)
    z = t.laid_height(xx, yy)
    assert np.all(z >= 0.07 - 1e-12) and np.all(z <= 0.11 + 1e-12)
    assert np.any(z > 0.07)
    np.testing.assert_array_equal(z[np.abs(yy) > STONE_FIELD_HALF_WIDTH], 0.07)
    np.testing.assert_array_equal(t.laid_height(np.array([0.5, 3.0]), 0.0), [0.0, 0.0])


def _top_of_boxes(boxes: tuple[Box, ...], x: np.ndarray, y: float) -> np.ndarray:
    """Highest z inside any box on the vertical lines through (x, y), -inf where none."""
    center = np.array([b.center for b in boxes])  # (B, 3)
    rotation = np.array([b.rotation for b in boxes])  # (B, 3, 3)
    half = np.array([b.half_extents for b in boxes])  # (B, 3)
    points = np.stack([x, np.full_like(x, y), np.zeros_like(x)], axis=-1)  # (N, 3)
    origin = np.einsum("bji,nbj->nbi", rotation, points[:, None, :] - center[None])  # (N, B, 3)
    up = rotation[:, 2, :]  # the world's z in each box's axes (B, 3)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = (-half - origin) / up
        b = (half - origin) / up
    flat = np.abs(up) < 1e-15
    low = np.where(
        flat, np.where(np.abs(origin) <= half + 1e-12, -np.inf, np.inf), np.minimum(a, b)
    ).max(axis=-1)
    high = np.where(
        flat, np.where(np.abs(origin) <= half + 1e-12, np.inf, -np.inf), np.maximum(a, b)
    ).min(axis=-1)
    return np.where(high >= low, high, -np.inf).max(axis=1)


def close(got: list[tuple], want: list[tuple]) -> bool:
    """Sequences of tuples equal, floats to 1e-12."""
    if len(got) != len(want):
        return False
    for g, w in zip(got, want, strict=True):
        for a, b in zip(g, w, strict=True):
            same = math.isclose(a, b, abs_tol=1e-12) if isinstance(a, float) else a == b
            if not same:
                return False
    return True


@pytest.mark.parametrize("name", ["course.yaml", "sand_stones.yaml", "stairs_slope.yaml"])
def test_boxes_make_the_surface(name):
    t = Terrain.from_mission(load_mission(MISSIONS / name))
    boxes = t.boxes()
    assert {b.kind for b in boxes} >= {"ground"}
    for box in boxes:
        assert np.allclose(box.rotation.T @ box.rotation, np.eye(3))
        assert np.all(box.half_extents > 0)
    # Along a few lines across the course the boxes' top is the laid surface, away from
    # the vertical faces (where "the top" depends on the side).
    edges = np.array([e.x for e in t.edges])
    xs = np.linspace(-2.5, t.end_x + 2.5, 700)
    xs = xs[np.min(np.abs(xs[:, None] - edges[None, :]), axis=1) > 1e-3]
    for y in (0.0, 0.31, -0.77):
        tops = _top_of_boxes(boxes, xs, y)
        np.testing.assert_allclose(tops, t.laid_height(xs, y), atol=1e-9)
    # The column at every x reaches below the lowest hole bottom.
    assert min(b.center[2] - b.half_extents[2] for b in boxes if b.kind != "stone") < (
        min(p.z0 for p in t.placed) - 0.05
    )
    assert all(
        abs(b.half_extents[1] - TERRAIN_WIDTH / 2) < 1e-12 for b in boxes if b.kind != "stone"
    )


def test_boxes_cover_the_ground_before_and_after():
    t = terrain_of("type: gap, width: 0.3", extra="start: {x: -1.0}\ngoal_x: 2.0\n")
    boxes = t.boxes()
    ground = [b for b in boxes if b.kind == "ground"]
    assert min(b.center[0] - b.half_extents[0] for b in ground) <= -1.0 - 2.9
    assert max(b.center[0] + b.half_extents[0] for b in ground) >= 2.0 + 2.9
    hole = [b for b in boxes if b.kind == "hole"]
    assert len(hole) == 1 and hole[0].top == pytest.approx(-HOLE_DEPTH)


def test_box_arrays_are_read_only():
    box = terrain_of("type: flat, length: 1").boxes()[0]
    with pytest.raises(ValueError):
        box.center[0] = 1.0
