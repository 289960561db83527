"""Static stability: the centre of mass over the support polygon, with a margin (DESIGN §6).

The support polygon is the convex hull of the loaded contacts — the feet's contact points and,
while the body rests, the wheels' — projected along gravity (onto the world's x–y plane). The
margin is the signed distance from the projected centre of mass to the polygon's boundary:
positive inside, negative outside (minus the distance to the polygon). It must be at least
:attr:`~quadc.limits.Thresholds.stability_margin` (0.03 m unless the mission raises it).

Fewer than three supports, or supports on one line, span no polygon: the margin is then minus
the distance to their hull (a segment or a point, so at most 0) and it is a violation; with no
support at all it is −inf.

The hull is found without a loop over samples: with at most eight contacts there are 28
pairs, and a pair is a hull edge when every other loaded contact lies on one side of it.
"""

from __future__ import annotations

from functools import lru_cache
from itertools import combinations

import numpy as np

from quadc.check.context import CONTACT_NAMES, CheckContext
from quadc.check.violation import CheckResult, grouped

KINDS = ("stability",)

#: Points closer than this to a line count as on it [m]: a numerical tolerance.
_ON_LINE = 1e-9
_CHUNK = 8192


@lru_cache(maxsize=16)
def _pairs(count: int) -> tuple[np.ndarray, np.ndarray]:
    """Every pair (P, 2) of ``count`` contacts, and which contacts are in neither (P, count)."""
    pairs = np.array(list(combinations(range(count), 2)), dtype=int).reshape(-1, 2)
    others = np.ones((len(pairs), count), dtype=bool)
    others[np.arange(len(pairs)), pairs[:, 0]] = False
    others[np.arange(len(pairs)), pairs[:, 1]] = False
    return pairs, others


def _segment_distance(
    c: np.ndarray, a: np.ndarray, e: np.ndarray, length2: np.ndarray
) -> np.ndarray:
    """Distance from points c (N, 1, 2) to segments a + t e, t in [0, 1] (N, P, 2)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(length2 > 0, np.einsum("npi,npi->np", c - a, e) / length2, 0.0)
    t = np.clip(t, 0.0, 1.0)
    return np.linalg.norm(c - a - t[..., None] * e, axis=-1)


def margins(points: np.ndarray, loaded: np.ndarray, com: np.ndarray) -> tuple[np.ndarray, ...]:
    """Stability margin of each sample and the hull edge or supports that set it.

    Args:
        points: contact points (N, C, 2) projected along gravity [m].
        loaded: which contacts bear load (N, C).
        com: projected centres of mass (N, 2) [m].

    Returns:
        margin (N,) [m]; the nearest pair (N, 2) of contact indices; and whether the
        supports span a polygon (N,).
    """
    n, count = loaded.shape[0], loaded.sum(axis=1)
    pairs, not_in_pair = _pairs(loaded.shape[1])
    i, j = pairs[:, 0], pairs[:, 1]
    a = points[:, i]  # (N, P, 2)
    e = points[:, j] - a
    length2 = np.einsum("npi,npi->np", e, e)
    length = np.sqrt(length2)
    both = loaded[:, i] & loaded[:, j]
    # Signed distance of every contact k from the line of pair p (N, P, C).
    cross = e[..., 0, None] * (points[:, None, :, 1] - a[..., 1, None]) - e[..., 1, None] * (
        points[:, None, :, 0] - a[..., 0, None]
    )
    with np.errstate(invalid="ignore", divide="ignore"):
        side = np.where(length[..., None] > _ON_LINE, cross / length[..., None], 0.0)
    others = loaded[:, None, :] & not_in_pair
    left = np.all((side >= -_ON_LINE) | ~others, axis=2)
    right = np.all((side <= _ON_LINE) | ~others, axis=2)
    edge = both & (length > _ON_LINE) & (left | right)
    flat = np.any(edge & left & right, axis=1)  # every support on one line
    polygon = (count >= 3) & ~flat

    c = com[:, None, :]
    rel = c - a
    with np.errstate(invalid="ignore", divide="ignore"):
        to_line = np.where(
            length > _ON_LINE, (e[..., 0] * rel[..., 1] - e[..., 1] * rel[..., 0]) / length, 0.0
        )
    inward = np.where(left, to_line, -to_line)
    to_segment = _segment_distance(c, a, e, length2)

    inward_edges = np.where(edge, inward, np.inf)
    inside_margin = inward_edges.min(axis=1)
    inside = polygon & (inside_margin >= 0)
    outside_edges = np.where(edge, to_segment, np.inf)
    support_pairs = np.where(both, to_segment, np.inf)

    margin = np.where(inside, inside_margin, -outside_edges.min(axis=1))
    nearest = np.where(inside, inward_edges.argmin(axis=1), outside_edges.argmin(axis=1))
    degenerate = ~polygon
    margin = np.where(degenerate, -support_pairs.min(axis=1), margin)
    nearest = np.where(degenerate, support_pairs.argmin(axis=1), nearest)
    single = count == 1
    if single.any():
        k = loaded[single].argmax(axis=1)
        margin[single] = -np.linalg.norm(com[single] - points[single, k], axis=1)
    margin[count == 0] = -np.inf
    return margin, pairs[nearest].reshape(n, 2), polygon


def check(ctx: CheckContext) -> CheckResult:
    """Check the static stability margin of every sample."""
    threshold = ctx.thresholds.stability_margin
    points = ctx.contact_points[..., :2]
    loaded = ctx.loaded
    com = ctx.com[:, :2]
    margin = np.empty(ctx.n)
    nearest = np.empty((ctx.n, 2), dtype=int)
    polygon = np.empty(ctx.n, dtype=bool)
    for s in range(0, ctx.n, _CHUNK):
        part = slice(s, s + _CHUNK)
        # Only contacts loaded somewhere in the chunk can make an edge (wheels seldom are).
        active = np.flatnonzero(loaded[part].any(axis=0))
        if active.size < 2:  # keep a pair to reduce over; unloaded contacts change nothing
            active = np.union1d(active, np.setdiff1d(np.arange(loaded.shape[1]), active)[:2])[:2]
        m, pair, polygon[part] = margins(
            points[part][:, active], loaded[part][:, active], com[part]
        )
        margin[part] = m
        nearest[part] = active[pair]

    def supports(k: int) -> str:
        return ",".join(name for name, on in zip(CONTACT_NAMES, loaded[k], strict=True) if on)

    def label(k: int) -> str:
        if not polygon[k]:
            return supports(k) or "none"
        a, b = nearest[k]
        return f"{CONTACT_NAMES[a]}-{CONTACT_NAMES[b]}"

    def message(k: int) -> str:
        m = margin[k]
        need = f"the margin must be at least {threshold * 100:.1f} cm"
        count = int(loaded[k].sum())
        if count == 0:
            return "no contact bears load: the robot has no support"
        if not polygon[k]:
            what = (
                f"only {count} support{'s' if count > 1 else ''} ({supports(k)})"
                if count < 3
                else f"the supports {supports(k)} lie on one line"
            )
            return (
                f"{what}: no support polygon; the centre of mass is {-m * 100:.1f} cm from "
                f"their hull; a static stance needs three supports that span a polygon"
            )
        where = "inside" if m >= 0 else "outside"
        return (
            f"the centre of mass is {abs(m) * 100:.1f} cm {where} the support polygon of "
            f"{supports(k)}, nearest its edge {label(k)}; {need}"
        )

    violations = grouped(
        "stability",
        ctx.time,
        margin < threshold,
        margin,
        threshold,
        message,
        leg=label,
        worst="min",
    )
    return CheckResult(
        violations=violations,
        summary={"min_stability_margin": float(margin.min())},
        series={"stability_margin": margin},
    )


__all__ = ["KINDS", "check", "margins"]
