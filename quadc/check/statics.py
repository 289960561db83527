"""Static contact forces and joint torques: a CasADi QP per sample, solved in batches.

For each sample the robot stands still on its loaded contacts (feet, and the four wheels while
the body rests). We look for contact forces ``f_k = W φ_k`` (W the robot's weight) that
balance gravity, lie inside the friction cones, and minimise the largest joint torque relative
to its limit (DESIGN §6)::

    minimise    t + ε·(|φ|² + t²)
    subject to  Σ φ_k = e_z                               (forces balance the weight)
                Σ ((p_k - c)/ℓ) × φ_k = 0                 (moments about the CoM)
                φ_k·u_i <= μ cos(π/8) φ_k·n_k, i = 1..8   (inscribed octagonal cone)
                -t <= (g_j - Σ_k J_kjᵀ W φ_k)/τmax_j <= t  (joints of loaded legs)

with ``ℓ`` a length that keeps the rows of one scale, ``J_k`` the Jacobian of the contact
point (a tangential force at the sole acts one foot radius below the foot centre) and ``g``
the generalised gravity. The octagon inscribed in the Coulomb cone is conservative by
1 - cos(π/8) = 7.6 %. The joints of a leg without a loaded foot carry only their gravity
torque, a constant taken outside the QP. The tiny ``ε`` makes the optimum unique.

Build once, solve many: samples are grouped by their set of loaded contacts; for each set one
qpOASES ``casadi.conic`` with exactly those variables is built, cached, and mapped over batches.
Neighbouring samples share their optimal active set, mostly: qpOASES solves one sample in
64, the others are solved on the active set of a solved neighbour by one small linear solve
each and accepted only where their KKT conditions certify the optimum (``_solve_all``); the
rest are seeded again more densely, and what remains goes to qpOASES too. Every answer is
verified in NumPy (balance, cones, recomputed torques against ``t``).

When no balancing forces exist (the centre of mass outside the support, or a slope steeper
than friction allows) the QP is infeasible. Such samples — and any whose answer fails
verification — are solved again, one by one, with the balance relaxed by a slack under an
exact L1 penalty: the smallest unbalanced part of the weight is then measured (``residual``),
and a sample whose relaxed problem balances exactly yet whose strict QP failed is reported as
a solver failure (``solved`` False, ``failure`` naming the constraint) — never as zero forces.
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import io
import os
from collections.abc import Iterator
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from quadc.check import kernels
from quadc.robot import LEGS, Kinematics, Robot, cross

if TYPE_CHECKING:
    import casadi as ca

N_CONTACTS = 8  # 4 feet (LEGS order) then 4 wheels
CONTACT_NAMES: tuple[str, ...] = (*LEGS, *(f"{leg}_WHEEL" for leg in LEGS))
_FACES = 8
_SCALE_LENGTH = 0.3  # ℓ [m]
_EPS = 1e-7  # ε
_PENALTY = 1e3  # exact-penalty weight of the balance slack (far above any multiplier)
_BATCH = 128
_VERIFY_TOL = 1e-7
_BALANCE_TOL = 1e-6  # unbalanced fraction of the weight still counted as balanced
_SEED_STRIDES = (64, 8)  # qpOASES seeds: every 64th sample, then every 8th of those left
_ACTIVE_TOL = 1e-10  # a multiplier beyond this marks its constraint active
_DUAL_TOL = 1e-9  # a multiplier of the wrong sign within this is taken as zero
_CHUNK = 2048  # samples assembled and solved together
_KKT_DELTA = 1e-14  # the regularisation δ of the KKT system's multiplier block


@dataclass(frozen=True)
class StaticsResult:
    """Static forces and torques for N samples.

    Attributes:
        forces: contact forces on the robot in the world frame (N, 8, 3): feet in LEGS order,
            then wheels [N].
        torques: joint torques (N, 12), canonical order [Nm].
        torque_fraction: largest |τ_j| / τmax_j per sample (N,) [-].
        residual: the part of the weight that the loaded contacts cannot balance inside their
            friction cones (N,) [-]; 0 when a static balance exists.
        solved: the answer passed verification (N,).
        contact_points: where the forces act (N, 8, 3) [m].
        failure: the constraint a failed answer broke, e.g. ``"friction cone"``; ``""`` for
            samples that solved (N,).
    """

    forces: np.ndarray
    torques: np.ndarray
    torque_fraction: np.ndarray
    residual: np.ndarray
    solved: np.ndarray
    contact_points: np.ndarray
    failure: np.ndarray

    @property
    def balanced(self) -> np.ndarray:
        """Samples where cone-respecting forces balance gravity (N,)."""
        return self.solved & (self.residual <= _BALANCE_TOL)


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """qpOASES prints a licence banner when first used; keep stdout for data.

    CasADi sends it through Python's ``sys.stdout`` (its own output stream), and a plain
    C build would write it to file descriptor 1: both are silenced.
    """
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            saved = os.dup(1)
        except OSError:  # no stdout to protect
            yield
            return
        try:
            with open(os.devnull, "wb") as null:
                os.dup2(null.fileno(), 1)
                yield
                _flush_c_stdio()  # the banner may still sit in C's buffer: drop it here
        finally:
            os.dup2(saved, 1)
            os.close(saved)


def _flush_c_stdio() -> None:
    """fflush(NULL): write out C stdio buffers (where qpOASES's banner waits)."""
    with contextlib.suppress(OSError, AttributeError):  # no C library: nothing to flush
        ctypes.CDLL(None).fflush(None)


def tangent_basis(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (..., 3) that span each contact's tangent plane, right-handed with n."""
    nx, ny, nz = normals[..., 0], normals[..., 1], normals[..., 2]
    # n × e_x where n is not near e_x, else n × e_y
    use_x = np.abs(nx) < 0.9
    zero = np.zeros_like(nx)
    t1 = np.stack(
        [np.where(use_x, zero, -nz), np.where(use_x, nz, zero), np.where(use_x, -ny, nx)],
        axis=-1,
    )
    t1 /= np.linalg.norm(t1, axis=-1, keepdims=True)
    t2 = np.stack(
        [
            ny * t1[..., 2] - nz * t1[..., 1],
            nz * t1[..., 0] - nx * t1[..., 2],
            nx * t1[..., 1] - ny * t1[..., 0],
        ],
        axis=-1,
    )
    return t1, t2


def _face_angles(faces: int) -> tuple[np.ndarray, np.ndarray]:
    angles = 2 * np.pi * np.arange(faces) / faces
    return np.cos(angles), np.sin(angles)


def cone_values(normals: np.ndarray, forces: np.ndarray, friction: float) -> np.ndarray:
    """``u_i·f - μ cos(π/8) n·f`` (..., faces) of the octagonal cones: ``<= 0`` inside."""
    t1, t2 = tangent_basis(normals)
    cos, sin = _face_angles(_FACES)
    along = (t1 * forces).sum(axis=-1), (t2 * forces).sum(axis=-1), (normals * forces).sum(axis=-1)
    return (
        cos * along[0][..., None]
        + sin * along[1][..., None]
        - friction * np.cos(np.pi / _FACES) * along[2][..., None]
    )


def contact_points(robot: Robot, kin: Kinematics, normals: np.ndarray) -> np.ndarray:
    """Where each contact force acts (N, 8, 3): feet one radius along -normal, wheel rims [m]."""
    feet = kin.feet() - robot.foot_radius * normals[:, :4]
    return np.concatenate([feet, robot.wheel_contacts(kin)], axis=1)


def contact_jacobians(robot: Robot, kin: Kinematics, points: np.ndarray) -> np.ndarray:
    """d(foot contact point)/d(leg joints) (N, 4, 3, 3): [sample, leg, xyz, joint]."""
    out = np.zeros((points.shape[0], 4, 3, 3))
    for i, leg in enumerate(LEGS):
        links = (f"{leg}_HIP", f"{leg}_THIGH", f"{leg}_SHANK")
        for j, (link, joint) in enumerate(zip(links, robot.legs[leg].joints, strict=True)):
            out[:, i, :, j] = cross(kin.axes[joint], points[:, i] - kin.positions[link])
    return out


def _inside_cones(
    loaded: np.ndarray, normals: np.ndarray, phi: np.ndarray, friction: float
) -> np.ndarray:
    """Samples whose loaded contacts' forces lie in their cones (unloaded ones carry none)."""
    rows, contacts = np.nonzero(loaded)
    values = cone_values(normals[rows, contacts], phi[rows, contacts], friction)
    inside = np.ones(loaded.shape[0], dtype=bool)
    np.logical_and.at(inside, rows, (values <= _VERIFY_TOL).all(axis=1))
    return inside


# --- the QP of one contact set -----------------------------------------------------------
@dataclass(frozen=True)
class _Layout:
    """Variables and rows of the QP for one set of loaded contacts."""

    contacts: tuple[int, ...]  # loaded contact indices
    legs: tuple[int, ...]  # loaded feet (leg indices)
    relaxed: bool  # with the balance slack (s+, s-) columns

    @property
    def n(self) -> int:
        return len(self.contacts)

    @property
    def nx(self) -> int:
        return 3 * self.n + 1 + (12 if self.relaxed else 0)

    @property
    def t(self) -> int:
        return 3 * self.n

    @property
    def cone_row(self) -> int:
        return 6

    @property
    def torque_row(self) -> int:
        return 6 + _FACES * self.n

    @property
    def na(self) -> int:
        return self.torque_row + 6 * len(self.legs)


@dataclass(frozen=True)
class _Conic:
    """A qpOASES conic of one layout mapped over ``batch`` instances, with a zero-copy buffer."""

    function: ca.Function
    buffer: object
    evaluate: object


@lru_cache(maxsize=256)
def _conic(layout: _Layout, batch: int) -> _Conic:
    """The qpOASES solver of a layout, mapped over ``batch`` instances (built once)."""
    # CasADi is imported where a QP is first solved: ``quadc compile``'s planner process,
    # whose check is given the statics (compiler.TimeLaw), never does, and its start-up is
    # 20 ms shorter.
    import casadi as ca

    with _quiet_stdout():
        solver = ca.conic(
            "statics",
            "qpoases",
            {"h": ca.Sparsity.diag(layout.nx), "a": ca.Sparsity.dense(layout.na, layout.nx)},
            {"printLevel": "none", "error_on_fail": False, "sparse": False, "nWSR": 5000},
        )
    function = solver if batch == 1 else solver.map(batch)
    with _quiet_stdout():  # the buffer allocates qpOASES's memory, which prints the banner
        buffer, evaluate = function.buffer()
    return _Conic(function, buffer, evaluate)


@dataclass(frozen=True)
class _Answer:
    """qpOASES's answers for M samples: the variables and the multipliers of rows and bounds."""

    x: np.ndarray  # (M, nx)
    lam_a: np.ndarray  # (M, na)
    lam_x: np.ndarray  # (M, nx)


@dataclass(frozen=True)
class _Problem:
    """Numeric data of the QPs of M samples sharing one layout."""

    layout: _Layout
    a: np.ndarray  # (M, na, nx)
    lba: np.ndarray  # (M, na)
    uba: np.ndarray  # (M, na)
    h: np.ndarray  # (nx,)
    g: np.ndarray  # (nx,)
    lbx: np.ndarray  # (nx,)
    ubx: np.ndarray  # (nx,)


def _build(
    layout: _Layout,
    arm: np.ndarray,
    normals: np.ndarray,
    jac_scaled: np.ndarray,
    gravity_scaled: np.ndarray,
    friction: float,
) -> _Problem:
    """Assemble the QPs of M samples.

    Args:
        layout: the contact set.
        arm: (contact point - CoM)/ℓ of the loaded contacts (M, n, 3).
        normals: surface normals of the loaded contacts (M, n, 3).
        jac_scaled: W Jᵀ/τmax of the four feet (M, 4, 3 joints, 3 xyz).
        gravity_scaled: g/τmax (M, 12).
        friction: μ.
    """
    m = arm.shape[0]
    a = np.zeros((m, layout.na, layout.nx))
    cos, sin = _face_angles(_FACES)
    kernels.fill_balance_and_cones(
        a,
        np.ascontiguousarray(arm),
        np.ascontiguousarray(normals),
        cos,
        sin,
        friction * np.cos(np.pi / _FACES),
        layout.cone_row,
    )
    lba = np.full((m, layout.na), -np.inf)
    uba = np.zeros((m, layout.na))
    lba[:, :6] = uba[:, :6] = 0.0
    lba[:, 2] = uba[:, 2] = 1.0
    row = layout.torque_row
    for leg in layout.legs:
        i = layout.contacts.index(leg)
        for j in range(3):
            a[:, row, 3 * i : 3 * i + 3] = -jac_scaled[:, leg, j]
            a[:, row + 1, 3 * i : 3 * i + 3] = jac_scaled[:, leg, j]
            a[:, row : row + 2, layout.t] = -1.0
            uba[:, row] = -gravity_scaled[:, 3 * leg + j]
            uba[:, row + 1] = gravity_scaled[:, 3 * leg + j]
            row += 2
    h = np.full(layout.nx, 2 * _EPS)
    g = np.zeros(layout.nx)
    g[layout.t] = 1.0
    lbx = np.full(layout.nx, -np.inf)
    ubx = np.full(layout.nx, np.inf)
    lbx[layout.t] = 0.0
    if layout.relaxed:
        s = layout.t + 1
        for r in range(6):
            a[:, r, s + r] = 1.0
            a[:, r, s + 6 + r] = -1.0
        g[s:] = _PENALTY
        lbx[s:] = 0.0
        h[s:] = 0.0
    return _Problem(layout, a, lba, uba, h, g, lbx, ubx)


def _solve_block(problem: _Problem, rows: np.ndarray) -> _Answer | None:
    """Solve the samples ``rows`` of a problem in one mapped call.

    Returns None when the mapped call fails as a whole (CasADi's map stops at the first
    instance whose QP is infeasible); a single sample always gets an answer. qpOASES's own
    status is not trusted either way: answers are verified afterwards. The inputs go to
    CasADi through its zero-copy function buffer, in CasADi's column-major layout.
    """
    layout = problem.layout
    given = rows.shape[0]
    batch = 1 << (given - 1).bit_length()  # a power of two: few mapped solvers to build
    rows = np.concatenate([rows, np.repeat(rows[-1:], batch - given)])
    conic = _conic(layout, batch)
    inputs = [
        np.tile(problem.h, batch),  # h: diagonal, nx per instance
        np.tile(problem.g, batch),  # g: nx × batch
        np.ascontiguousarray(problem.a[rows].transpose(0, 2, 1)).ravel(),  # a, column-major
        np.ascontiguousarray(problem.lba[rows]).ravel(),
        np.ascontiguousarray(problem.uba[rows]).ravel(),
        np.tile(problem.lbx, batch),
        np.tile(problem.ubx, batch),
    ]
    x = np.zeros(layout.nx * batch)
    lam_a = np.zeros(layout.na * batch)
    lam_x = np.zeros(layout.nx * batch)
    buffer = conic.buffer
    for i, values in enumerate(inputs):
        buffer.set_arg(i, memoryview(values))  # type: ignore[attr-defined,arg-type]
    for i, values in ((0, x), (2, lam_a), (3, lam_x)):  # outputs: x, cost, lam_a, lam_x
        buffer.set_res(i, memoryview(values))  # type: ignore[attr-defined,arg-type]
    with _quiet_stdout():
        conic.evaluate()  # type: ignore[operator]
    if buffer.ret() != 0 and batch > 1:  # type: ignore[attr-defined]
        return None
    return _Answer(
        x.reshape(batch, layout.nx)[:given],
        lam_a.reshape(batch, layout.na)[:given],
        lam_x.reshape(batch, layout.nx)[:given],
    )


def _verify(problem: _Problem, x: np.ndarray) -> np.ndarray:
    """Samples whose answer satisfies every row and bound of their QP (to _VERIFY_TOL)."""
    ax = np.einsum("mrc,mc->mr", problem.a, np.nan_to_num(x, nan=np.inf))
    ok = np.isfinite(x).all(axis=1)
    ok &= (ax >= problem.lba - _VERIFY_TOL).all(axis=1) & (ax <= problem.uba + _VERIFY_TOL).all(
        axis=1
    )
    ok &= (x >= problem.lbx - _VERIFY_TOL).all(axis=1) & (x <= problem.ubx + _VERIFY_TOL).all(
        axis=1
    )
    return ok


def _solve_rows(problem: _Problem, rows: np.ndarray, batch: int) -> _Answer:
    """qpOASES's answers for the samples ``rows``, in mapped calls of ``batch`` samples.

    A batch whose mapped call fails is bisected until the failing samples stand alone, so a
    good table costs one call per batch and a bad one a few more.
    """
    layout = problem.layout
    out = _Answer(
        np.empty((rows.size, layout.nx)),
        np.empty((rows.size, layout.na)),
        np.empty((rows.size, layout.nx)),
    )
    pending = [np.arange(s, min(s + batch, rows.size)) for s in range(0, rows.size, batch)][::-1]
    while pending:
        part = pending.pop()
        answer = _solve_block(problem, rows[part])
        if answer is None:
            half = part.shape[0] // 2
            pending += [part[half:], part[:half]]
        else:
            out.x[part], out.lam_a[part], out.lam_x[part] = answer.x, answer.lam_a, answer.lam_x
    return out


def _active_sets(problem: _Problem, answer: _Answer) -> np.ndarray:
    """The active constraints of qpOASES's answers (M, na + nx), one code per row.

    Rows are the constraint rows, then the variable bounds: ``2`` an equality, ``1`` an
    active upper bound (positive multiplier), ``-1`` an active lower bound, ``0`` inactive.
    """
    equal = np.concatenate([problem.lba == problem.uba, np.zeros_like(answer.lam_x, dtype=bool)], 1)
    lam = np.concatenate([answer.lam_a, answer.lam_x], axis=1)
    codes = np.where(lam > _ACTIVE_TOL, 1, np.where(lam < -_ACTIVE_TOL, -1, 0))
    return np.where(equal, 2, codes).astype(np.int8)


def _solve_on_active_set(problem: _Problem, rows: np.ndarray, codes: np.ndarray) -> np.ndarray:
    """The QPs of ``rows`` solved from guessed active sets ``codes`` (m, na + nx; see
    :func:`_active_sets`): the answers (m, nx), NaN where they are not certified optimal.

    Holding its active constraints ``C`` as equalities, a sample's optimum solves the KKT
    system ``[H Cᵀ; C -δI] [x; λ] = [-g; b]`` (δ tiny, which keeps it regular when rows are
    dependent); where the active rows are as many as the variables (a vertex, the usual case)
    it splits into ``C x = b`` and ``Cᵀ λ = -(g + H x)``. Where ``x`` satisfies every other
    constraint and each multiplier has its bound's sign, the KKT conditions hold and, the QP
    being strictly convex, ``x`` is its unique optimum. The small dense solves run compiled
    (:func:`quadc.check.kernels.solve_on_active_sets`).
    """
    qp = (problem.a, problem.lba, problem.uba, problem.lbx, problem.ubx, problem.h, problem.g)
    x, certified = kernels.solve_on_active_sets(
        qp,
        rows.astype(np.int64),
        np.ascontiguousarray(codes),
        _KKT_DELTA,
        _VERIFY_TOL,
        _DUAL_TOL,
    )
    x[~certified] = np.nan
    return x


def _subproblem(problem: _Problem, rows: np.ndarray) -> _Problem:
    """The samples ``rows`` of a problem."""
    return dataclasses.replace(
        problem, a=problem.a[rows], lba=problem.lba[rows], uba=problem.uba[rows]
    )


def _solve_all(problem: _Problem, batch: int) -> tuple[np.ndarray, np.ndarray]:
    """Solve every sample; returns the answers and which failed verification.

    Neighbouring samples of a table differ little, and so do their optimal active sets.
    qpOASES solves every 64th sample (a seed); each other sample is solved on the active set
    of the seed before it, then of the one after it (:func:`_solve_on_active_set`), and kept
    where its KKT conditions certify the optimum. Of the samples left, every 8th becomes a
    seed in turn, and what is still left goes to qpOASES. Every answer is verified against its
    QP afterwards.
    """
    m = problem.a.shape[0]
    x = np.zeros((m, problem.layout.nx))
    pending = np.arange(m)
    if not problem.layout.relaxed:
        for stride in _SEED_STRIDES:
            if pending.size <= stride:
                break
            at = np.arange(0, pending.size, stride)
            seeds = pending[at]
            seeded = _solve_rows(problem, seeds, batch)
            x[seeds] = seeded.x
            codes = _active_sets(_subproblem(problem, seeds), seeded)
            position = np.setdiff1d(np.arange(pending.size), at)
            for after in (0, 1):
                rows = pending[position]
                seed = np.minimum(position // stride + after, seeds.size - 1)
                x[rows] = _solve_on_active_set(problem, rows, codes[seed])
                position = position[np.isnan(x[rows, 0])]
            pending = pending[position]
    if pending.size:
        x[pending] = _solve_rows(problem, pending, batch).x
    return x, ~_verify(problem, x)


def solve_statics(
    robot: Robot,
    kin: Kinematics,
    loaded: np.ndarray,
    normals: np.ndarray,
    friction: float,
    *,
    batch: int = _BATCH,
    com: np.ndarray | None = None,
) -> StaticsResult:
    """Solve the static balance QP for N samples.

    Args:
        robot: the robot.
        kin: link poses of the N samples.
        loaded: which contacts bear load (N, 8): feet in LEGS order, then wheels.
        normals: unit surface normals at each contact (N, 8, 3).
        friction: Coulomb coefficient μ [-].
        batch: samples per solver call.
        com: the robot's centre of mass (N, 3), when the caller has it [m].
    """
    loaded = np.asarray(loaded, dtype=bool)
    n = loaded.shape[0]
    weight = robot.mass * robot.gravity
    tau_max = robot.effort_limit
    com = robot.com(kin) if com is None else com
    points = contact_points(robot, kin, normals)
    jac = contact_jacobians(robot, kin, points)  # (N, 4, 3 xyz, 3 joints)
    gravity = robot.gravity_torques(kin)
    arm_all = (points - com[:, None, :]) / _SCALE_LENGTH
    jac_scaled = np.transpose(jac, (0, 1, 3, 2)) * (weight / tau_max.reshape(1, 4, 3, 1))
    gravity_scaled = gravity / tau_max

    phi = np.zeros((n, N_CONTACTS, 3))
    slack = np.zeros((n, 6))
    t_solver = np.zeros(n)
    unsolved = np.zeros(n, dtype=bool)
    codes = loaded.astype(np.int64) @ (1 << np.arange(N_CONTACTS))  # the set as a bit pattern
    for code in np.unique(codes).tolist():
        contacts = tuple(k for k in range(N_CONTACTS) if code >> k & 1)
        every = np.flatnonzero(codes == code)
        if not contacts:  # nothing holds the robot: all of its weight is unbalanced
            slack[every, 2] = 1.0
            continue
        layout = _Layout(contacts, tuple(k for k in contacts if k < 4), relaxed=False)
        idx = list(contacts)

        def build(layout: _Layout, rows: np.ndarray, idx: list[int] = idx) -> _Problem:
            return _build(
                layout,
                arm_all[rows][:, idx],
                normals[rows][:, idx],
                jac_scaled[rows],
                gravity_scaled[rows],
                friction,
            )

        for start in range(0, every.size, _CHUNK):  # chunks that stay in the cache
            rows = every[start : start + _CHUNK]
            x, failed = _solve_all(build(layout, rows), batch)
            if failed.any():
                # Relaxed balance for the failures, one at a time: measures the residual.
                relaxed = _Layout(contacts, layout.legs, relaxed=True)
                sub = rows[failed]
                rx, rfailed = _solve_all(build(relaxed, sub), 1)
                s0 = relaxed.t + 1
                slack[sub] = rx[:, s0 : s0 + 6] - rx[:, s0 + 6 :]
                x[failed] = rx[:, : layout.nx]
                unsolved[sub[rfailed]] = True
            phi[rows[:, None], np.array(idx)[None, :]] = x[:, : 3 * layout.n].reshape(
                -1, layout.n, 3
            )
            t_solver[rows] = x[:, layout.t]

    forces = weight * phi
    torques = gravity - np.einsum("nkcj,nkc->nkj", jac, forces[:, :4]).reshape(n, 12)
    fraction = np.abs(torques / tau_max).max(axis=1)
    loaded_joints = np.repeat(loaded[:, :4], 3, axis=1)
    fraction_loaded = np.where(loaded_joints, np.abs(torques / tau_max), 0.0).max(axis=1)

    # Verification in NumPy of what the solver claims.
    balance = (
        np.concatenate(
            [phi.sum(axis=1) - np.array([0.0, 0.0, 1.0]), np.cross(arm_all, phi).sum(axis=1)],
            axis=1,
        )
        + slack
    )
    checks = {
        "finite answer": np.isfinite(phi).all(axis=(1, 2)) & np.isfinite(t_solver),
        "friction cone": _inside_cones(loaded, normals, phi, friction),
        "torque bound": fraction_loaded <= t_solver + 1e-6,
        "wrench balance": np.abs(balance).max(axis=1) <= 1e-6,
    }
    failure = np.full(n, "", dtype=object)
    for name, passed in reversed(checks.items()):
        failure[~passed] = name
    failure[unsolved] = "solver failed"
    residual = np.where(unsolved, 1.0, np.abs(slack).max(axis=1))
    ok = failure == ""
    return StaticsResult(forces, torques, fraction, residual, ok, points, failure)


__all__ = [
    "CONTACT_NAMES",
    "N_CONTACTS",
    "StaticsResult",
    "contact_jacobians",
    "contact_points",
    "solve_statics",
    "tangent_basis",
]
