"""Compiled loops of the checks' geometry: spheres against sets of boxes.

NumPy measures every (sphere, box) pair as a row of temporary arrays; these loops measure one
sphere against the few boxes near it in x and keep only the answer, two orders of magnitude
less memory traffic. They are compiled by Numba on first use and cached beside this file
(``cache=True``), so a process pays the compilation once per installation, not per call.

Boxes come sorted by their smallest x (``x_lo``); a sphere at x with reach R can only meet
boxes whose ``x_lo`` lies in ``[x - R - widest, x + R]``, found by bisection and a short scan.
Ties between boxes at the same distance go to the lower index in the caller's order, as a
scan in that order would.
"""

from __future__ import annotations

import math

import numpy as np

from quadc.jit import njit


@njit(cache=True)
def _box_signed_distance(
    px: float,
    py: float,
    pz: float,
    center: np.ndarray,
    rotation: np.ndarray,
    half: np.ndarray,
    aligned: bool,
) -> float:
    """Signed distance of a point to one box (its centre (3,), axes (3, 3), half sides (3,))."""
    dx, dy, dz = px - center[0], py - center[1], pz - center[2]
    if aligned:
        q0, q1, q2 = abs(dx) - half[0], abs(dy) - half[1], abs(dz) - half[2]
    else:
        q0 = abs(dx * rotation[0, 0] + dy * rotation[1, 0] + dz * rotation[2, 0]) - half[0]
        q1 = abs(dx * rotation[0, 1] + dy * rotation[1, 1] + dz * rotation[2, 1]) - half[1]
        q2 = abs(dx * rotation[0, 2] + dy * rotation[1, 2] + dz * rotation[2, 2]) - half[2]
    return _beyond_faces(q0, q1, q2)


@njit(cache=True)
def _beyond_faces(q0: float, q1: float, q2: float) -> float:
    """Signed distance to a box from how far a point lies beyond its three face pairs
    (``|local| - half`` per axis): outside, the length of the positive parts; inside, the
    largest (nearest face) part, negative."""
    o0, o1, o2 = max(q0, 0.0), max(q1, 0.0), max(q2, 0.0)
    return np.sqrt(o0 * o0 + o1 * o1 + o2 * o2) + min(max(q0, max(q1, q2)), 0.0)


@njit(cache=True)
def _window(
    px: float, span: float, x_lo: np.ndarray, x_hi: np.ndarray, widest: float, out: np.ndarray
) -> int:
    """The boxes (sorted by ``x_lo``) within ``span`` of x = ``px``: fills ``out``, the count."""
    count = 0
    b = np.searchsorted(x_lo, px + span, side="right") - 1
    while b >= 0 and x_lo[b] >= px - span - widest:
        if x_hi[b] >= px - span:
            out[count] = b
            count += 1
        b -= 1
    return count


@njit(cache=True)
def spheres_to_boxes(
    points: np.ndarray, radii: np.ndarray, reach: float, boxes: tuple
) -> tuple[np.ndarray, np.ndarray]:
    """Smallest signed distance of each sphere to the boxes, and that box's index.

    Args:
        points: sphere centres (M, 3) [m]; radii: (M,) [m].
        reach: boxes farther than this in x are not measured; a sphere with none nearer
            gets ``inf`` and index -1 [m].
        boxes: (center, rotation, half, aligned, x_lo, x_hi) of the boxes sorted by ``x_lo``,
            each sorted box's index in the caller's order (B,), and the largest
            ``x_hi - x_lo`` [m] (:attr:`quadc.check.geometry.BoxSet.sorted_boxes`).
    """
    center, rotation, half, aligned, x_lo, x_hi, index, widest = boxes
    m = points.shape[0]
    best = np.full(m, np.inf)
    best_box = np.full(m, -1, dtype=np.int64)
    window = np.empty(x_lo.size, dtype=np.int64)
    for i in range(m):
        px, py, pz, r = points[i, 0], points[i, 1], points[i, 2], radii[i]
        for w in range(_window(px, reach + r, x_lo, x_hi, widest, window)):
            b = window[w]
            d = _box_signed_distance(px, py, pz, center[b], rotation[b], half[b], aligned[b]) - r
            if d < best[i] or (d == best[i] and index[b] < best_box[i]):
                best[i] = d
                best_box[i] = index[b]
    return best, best_box


@njit(cache=True)
def spheres_near_boxes(
    points: np.ndarray, radii: np.ndarray, cutoff: float, boxes: tuple
) -> tuple[np.ndarray, np.ndarray]:
    """Every (sphere, box) pair whose signed distance is below ``cutoff``: their indices."""
    center, rotation, half, aligned, x_lo, x_hi, index, widest = boxes
    count = 0
    found = np.empty(16, dtype=np.int64)
    found_box = np.empty(16, dtype=np.int64)
    window = np.empty(x_lo.size, dtype=np.int64)
    for i in range(points.shape[0]):
        px, py, pz, r = points[i, 0], points[i, 1], points[i, 2], radii[i]
        for w in range(_window(px, cutoff + r, x_lo, x_hi, widest, window)):
            b = window[w]
            d = _box_signed_distance(px, py, pz, center[b], rotation[b], half[b], aligned[b])
            if d - r < cutoff:
                if count == found.size:
                    found = np.concatenate((found, np.empty_like(found)))
                    found_box = np.concatenate((found_box, np.empty_like(found_box)))
                found[count] = i
                found_box[count] = index[b]
                count += 1
    return found[:count], found_box[:count]


@njit(cache=True)
def aabb_gaps(lo: np.ndarray, hi: np.ndarray, i: int, j: int, rows: np.ndarray) -> np.ndarray:
    """Distance between the axis-aligned boxes of shapes i and j (lo, hi: (G, N, 3)) at rows."""
    out = np.empty(rows.size)
    for k in range(rows.size):
        r = rows[k]
        total = 0.0
        for c in range(3):
            apart = max(lo[j, r, c] - hi[i, r, c], lo[i, r, c] - hi[j, r, c])
            if apart > 0.0:
                total += apart * apart
        out[k] = np.sqrt(total)
    return out


@njit(cache=True)
def _point_box(p: np.ndarray, half: np.ndarray) -> float:
    """Signed distance of a point p (3,), in a box's frame, to the box of half sides ``half``."""
    return _beyond_faces(abs(p[0]) - half[0], abs(p[1]) - half[1], abs(p[2]) - half[2])


@njit(cache=True)
def _segments(
    p1x: float,
    p1y: float,
    p1z: float,
    d1x: float,
    d1y: float,
    d1z: float,
    p2x: float,
    p2y: float,
    p2z: float,
    d2x: float,
    d2y: float,
    d2z: float,
) -> float:
    """Distance between segments p1 + s d1 and p2 + t d2, s, t in [0, 1] (Ericson,
    Real-Time Collision Detection §5.1.9)."""
    rx, ry, rz = p1x - p2x, p1y - p2y, p1z - p2z
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    tiny = 1e-18
    if a <= tiny and e <= tiny:
        s = t = 0.0
    elif a <= tiny:
        s = 0.0
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = d1x * rx + d1y * ry + d1z * rz
        if e <= tiny:
            t = 0.0
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = d1x * d2x + d1y * d2y + d1z * d2z
            denom = a * e - b * b
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > tiny else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t = 1.0
                s = min(max((b - c) / a, 0.0), 1.0)
    gx = rx + s * d1x - t * d2x
    gy = ry + s * d1y - t * d2y
    gz = rz + s * d1z - t * d2z
    return np.sqrt(gx * gx + gy * gy + gz * gz)


@njit(cache=True)
def segment_box_distances(a: np.ndarray, b: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Distance of segments a–b (M, 3), in a box's frame, to the box of half sides ``half``.

    Exact where the segment misses the box: the nearest points are then an end of the segment
    and the box, or the segment and one of the box's 12 edges (a segment nearest to a face's
    interior lies parallel to it, and so does one of its ends). A segment that meets the box
    gets ``-inf``, a lower bound.
    """
    m = a.shape[0]
    out = np.empty(m)
    p = np.empty(3)
    q = np.empty(3)
    for k in range(m):
        # Slab test: does the segment enter the box?
        t_lo, t_hi = 0.0, 1.0
        for c in range(3):
            e = b[k, c] - a[k, c]
            if e == 0.0:
                if abs(a[k, c]) > half[c]:
                    t_lo, t_hi = 1.0, 0.0
            else:
                t1, t2 = (-half[c] - a[k, c]) / e, (half[c] - a[k, c]) / e
                t_lo, t_hi = max(t_lo, min(t1, t2)), min(t_hi, max(t1, t2))
        if t_lo <= t_hi:
            out[k] = -np.inf
            continue
        best = min(_point_box(a[k], half), _point_box(b[k], half))
        ax, ay, az = a[k, 0], a[k, 1], a[k, 2]
        dx, dy, dz = b[k, 0] - ax, b[k, 1] - ay, b[k, 2] - az
        for axis in range(3):
            u, v = (axis + 1) % 3, (axis + 2) % 3
            for su in (-1.0, 1.0):
                for sv in (-1.0, 1.0):
                    p[u] = su * half[u]
                    p[v] = sv * half[v]
                    p[axis] = -half[axis]
                    q[:] = 0.0
                    q[axis] = 2.0 * half[axis]
                    d = _segments(ax, ay, az, dx, dy, dz, p[0], p[1], p[2], q[0], q[1], q[2])
                    best = min(best, d)
        out[k] = best
    return out


@njit(cache=True)
def _lu(matrix: np.ndarray, n: int, swaps: np.ndarray) -> bool:
    """LU factors of ``matrix[:n, :n]`` in place (partial pivoting, row ``k`` swapped with
    ``swaps[k]``); False for a singular matrix (a zero pivot)."""
    for col in range(n):
        pivot = col
        for r in range(col + 1, n):
            if abs(matrix[r, col]) > abs(matrix[pivot, col]):
                pivot = r
        if matrix[pivot, col] == 0.0:
            return False
        swaps[col] = pivot
        if pivot != col:
            for c in range(n):
                matrix[col, c], matrix[pivot, c] = matrix[pivot, c], matrix[col, c]
        for r in range(col + 1, n):
            factor = matrix[r, col] / matrix[col, col]
            matrix[r, col] = factor
            if factor != 0.0:
                for c in range(col + 1, n):
                    matrix[r, c] -= factor * matrix[col, c]
    return True


@njit(cache=True)
def _lu_solve(lu: np.ndarray, n: int, swaps: np.ndarray, rhs: np.ndarray) -> None:
    """Solve ``A x = rhs`` in place with the factors of :func:`_lu`."""
    for k in range(n):
        rhs[k], rhs[swaps[k]] = rhs[swaps[k]], rhs[k]
    for r in range(n):
        for c in range(r):
            rhs[r] -= lu[r, c] * rhs[c]
    for r in range(n - 1, -1, -1):
        for c in range(r + 1, n):
            rhs[r] -= lu[r, c] * rhs[c]
        rhs[r] /= lu[r, r]


@njit(cache=True)
def _lu_solve_transposed(lu: np.ndarray, n: int, swaps: np.ndarray, rhs: np.ndarray) -> None:
    """Solve ``Aᵀ y = rhs`` in place with the factors of :func:`_lu` (P A = L U)."""
    for r in range(n):  # Uᵀ z = rhs
        for c in range(r):
            rhs[r] -= lu[c, r] * rhs[c]
        rhs[r] /= lu[r, r]
    for r in range(n - 1, -1, -1):  # Lᵀ w = z
        for c in range(r + 1, n):
            rhs[r] -= lu[c, r] * rhs[c]
    for k in range(n - 1, -1, -1):  # y = Pᵀ w
        rhs[k], rhs[swaps[k]] = rhs[swaps[k]], rhs[k]


@njit(cache=True)
def _equality_qp(
    qp: tuple, s: int, code: np.ndarray, delta: float, x: np.ndarray, lam: np.ndarray, work: tuple
) -> bool:
    """Sample ``s``'s QP (see :func:`solve_on_active_sets`) with the constraints
    ``code != 0`` held as equalities.

    Fills ``x`` (nx,) and ``lam`` (one multiplier per constraint, 0 for inactive ones);
    returns False for a singular system. ``work`` holds scratch arrays: the active indices,
    a square matrix, a right-hand side and pivots, each big enough for the KKT system.
    """
    a, lba, uba, lbx, ubx, h, g = qp
    active, matrix, rhs, swaps = work
    na, nx = a.shape[1], a.shape[2]
    k = 0
    for r in range(na + nx):
        if code[r] != 0:
            active[k] = r
            k += 1
    square = k == nx
    n = nx if square else nx + k
    matrix[:n, :n] = 0.0
    # Active rows: in the square case the matrix is C, else the KKT [H Cᵀ; C -δI].
    base = 0 if square else nx
    for q in range(k):
        r = active[q]
        upper = code[r] != -1
        if r < na:
            for j in range(nx):
                matrix[base + q, j] = a[s, r, j]
            rhs[base + q] = uba[s, r] if upper else lba[s, r]
        else:
            matrix[base + q, r - na] = 1.0
            rhs[base + q] = ubx[r - na] if upper else lbx[r - na]
        if not math.isfinite(rhs[base + q]):  # an infinite bound cannot be active
            return False
    if not square:
        for j in range(nx):
            matrix[j, j] = h[j]
            rhs[j] = -g[j]
            for q in range(k):
                matrix[j, nx + q] = matrix[nx + q, j]
        for q in range(k):
            matrix[nx + q, nx + q] = -delta
    if not _lu(matrix, n, swaps):
        return False
    _lu_solve(matrix, n, swaps, rhs)
    lam[:] = 0.0
    if square:  # a vertex: C x = b, then Cᵀ λ = -(g + H x) with the same factors
        x[:] = rhs[:nx]
        for j in range(nx):
            rhs[j] = -(g[j] + h[j] * x[j])
        _lu_solve_transposed(matrix, n, swaps, rhs)
        for q in range(k):
            lam[active[q]] = rhs[q]
    else:
        x[:] = rhs[:nx]
        for q in range(k):
            lam[active[q]] = rhs[nx + q]
    return True


@njit(cache=True)
def solve_on_active_sets(
    qp: tuple,
    rows: np.ndarray,
    codes: np.ndarray,
    delta: float,
    primal_tol: float,
    dual_tol: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Convex QPs solved on guessed active sets, each answer certified by its KKT conditions.

    ``qp`` is ``(a, lba, uba, lbx, ubx, h, g)``: sample ``rows[i]`` is
    ``min ½xᵀdiag(h)x + gᵀx`` s.t. ``lba <= a x <= uba`` and ``lbx <= x <= ubx``.
    ``codes[i]`` guesses its active constraints (rows of ``a``, then the variables' bounds;
    2 an equality, 1 an upper bound, -1 a lower, 0 inactive), held as equalities
    (:func:`_equality_qp`). The answer is certified when the Lagrangian's gradient vanishes
    and every constraint holds within ``primal_tol``, and every multiplier has its bound's sign
    within ``dual_tol``: the KKT conditions then hold and, for a strictly convex QP (``h > 0``;
    the statics' strict layout), it is the unique optimum. NaN is never certified.
    Returns x (m, nx) and which samples are certified (m,).
    """
    a, lba, uba, lbx, ubx, h, g = qp
    m, na, nx = rows.size, a.shape[1], a.shape[2]
    x_out = np.zeros((m, nx))
    certified = np.zeros(m, dtype=np.bool_)
    x = np.empty(nx)
    lam = np.empty(na + nx)
    size = 2 * nx + na
    work = (
        np.empty(na + nx, dtype=np.int64),
        np.empty((size, size)),
        np.empty(size),
        np.empty(size, dtype=np.int64),
    )
    for i in range(m):
        s = rows[i]
        code = codes[i]
        if not _equality_qp(qp, s, code, delta, x, lam, work):
            continue
        # Stationarity H x + g + Σ λ_r ∇c_r = 0, checked rather than trusted (a near-singular
        # active set solves it only roughly); NaN fails every test below.
        good = True
        for j in range(nx):
            residual = h[j] * x[j] + g[j] + lam[na + j]
            for r in range(na):
                residual += lam[r] * a[s, r, j]
            if not abs(residual) <= primal_tol:
                good = False
        for r in range(na + nx):
            if not good:
                break
            if r < na:
                value = 0.0
                for j in range(nx):
                    value += a[s, r, j] * x[j]
                lo, hi = lba[s, r], uba[s, r]
            else:
                value, lo, hi = x[r - na], lbx[r - na], ubx[r - na]
            right_sign = (code[r] != 1 or lam[r] >= -dual_tol) and (
                code[r] != -1 or lam[r] <= dual_tol
            )
            good = right_sign and lo - primal_tol <= value <= hi + primal_tol
        x_out[i] = x
        certified[i] = good
    return x_out, certified


@njit(cache=True)
def _placed(origin: np.ndarray, rotation: np.ndarray, point: np.ndarray) -> tuple:
    """``origin + rotation @ point`` for one point (3,): its world x, y, z."""
    x = origin[0] + rotation[0, 0] * point[0] + rotation[0, 1] * point[1]
    y = origin[1] + rotation[1, 0] * point[0] + rotation[1, 1] * point[1]
    z = origin[2] + rotation[2, 0] * point[0] + rotation[2, 1] * point[1]
    return (
        x + rotation[0, 2] * point[2],
        y + rotation[1, 2] * point[2],
        z + rotation[2, 2] * point[2],
    )


@njit(cache=True)
def covers_to_boxes(
    origins: np.ndarray,
    rotations: np.ndarray,
    cover: np.ndarray,
    radius: float,
    reach: float,
    boxes: tuple,
) -> np.ndarray:
    """Smallest signed distance (m,) of each placed shape's covering spheres to the boxes.

    Shape ``i`` stands at ``origins[i]`` (3,) turned by ``rotations[i]`` (3, 3); its spheres
    of ``radius`` sit at ``cover`` (K, 3) in its frame. Boxes as in :func:`spheres_to_boxes`
    (``inf`` where none is within ``reach`` in x).
    """
    center, rotation, half, aligned, x_lo, x_hi, _, widest = boxes
    m, k = origins.shape[0], cover.shape[0]
    best = np.full(m, np.inf)
    window = np.empty(x_lo.size, dtype=np.int64)
    for i in range(m):
        for c in range(k):
            px, py, pz = _placed(origins[i], rotations[i], cover[c])
            for w in range(_window(px, reach + radius, x_lo, x_hi, widest, window)):
                b = window[w]
                d = _box_signed_distance(px, py, pz, center[b], rotation[b], half[b], aligned[b])
                best[i] = min(best[i], d - radius)
    return best


@njit(cache=True)
def covers_to_placed_box(
    origins: np.ndarray,
    rotations: np.ndarray,
    cover: np.ndarray,
    radius: float,
    box_origins: np.ndarray,
    box_rotations: np.ndarray,
    half: np.ndarray,
) -> np.ndarray:
    """Smallest signed distance (m,) of a shape's covering spheres (as in
    :func:`covers_to_boxes`) to a box that moves too: at ``box_origins[i]`` turned by
    ``box_rotations[i]``, of half sides ``half``."""
    m, k = origins.shape[0], cover.shape[0]
    best = np.full(m, np.inf)
    for i in range(m):
        box_at, box_rot = box_origins[i], box_rotations[i]
        for c in range(k):
            px, py, pz = _placed(origins[i], rotations[i], cover[c])
            d = _box_signed_distance(px, py, pz, box_at, box_rot, half, False)
            best[i] = min(best[i], d - radius)
    return best


@njit(cache=True)
def fill_balance_and_cones(
    a: np.ndarray,
    arm: np.ndarray,
    normals: np.ndarray,
    cone_cos: np.ndarray,
    cone_sin: np.ndarray,
    mu: float,
    cone_row: int,
) -> None:
    """The statics QP's balance rows and friction-cone rows, written into ``a`` (M, na, nx).

    Contact i's force φ_i takes columns 3i..3i+2. Rows 0-2: Σ φ_i; rows 3-5: Σ arm_i × φ_i;
    then per contact the faces ``u_f·φ_i - mu n_i·φ_i`` with ``u_f = cos_f t1 + sin_f t2``
    (t1, t2 the tangent basis of :func:`quadc.check.statics.tangent_basis`).
    """
    m, n = arm.shape[0], arm.shape[1]
    faces = cone_cos.size
    for s in range(m):
        for i in range(n):
            c = 3 * i
            x, y, z = arm[s, i, 0], arm[s, i, 1], arm[s, i, 2]
            for k in range(3):
                a[s, k, c + k] = 1.0
            # arm × φ: [[0, -z, y], [z, 0, -x], [-y, x, 0]]
            a[s, 3, c + 1], a[s, 3, c + 2] = -z, y
            a[s, 4, c + 0], a[s, 4, c + 2] = z, -x
            a[s, 5, c + 0], a[s, 5, c + 1] = -y, x
            nx, ny, nz = normals[s, i, 0], normals[s, i, 1], normals[s, i, 2]
            if abs(nx) < 0.9:  # t1 = n × e_x
                t1x, t1y, t1z = 0.0, nz, -ny
            else:  # t1 = n × e_y
                t1x, t1y, t1z = -nz, 0.0, nx
            norm = np.sqrt(t1x * t1x + t1y * t1y + t1z * t1z)
            t1x, t1y, t1z = t1x / norm, t1y / norm, t1z / norm
            t2x, t2y, t2z = ny * t1z - nz * t1y, nz * t1x - nx * t1z, nx * t1y - ny * t1x
            for f in range(faces):
                row = cone_row + faces * i + f
                a[s, row, c + 0] = cone_cos[f] * t1x + cone_sin[f] * t2x - mu * nx
                a[s, row, c + 1] = cone_cos[f] * t1y + cone_sin[f] * t2y - mu * ny
                a[s, row, c + 2] = cone_cos[f] * t1z + cone_sin[f] * t2z - mu * nz
