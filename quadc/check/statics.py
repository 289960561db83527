"""Static contact forces and joint torques: a CasADi QP per sample, solved in batches.

For each sample the robot stands still on its loaded contacts (feet, and the four wheels while
the body rests). We look for contact forces ``f_k`` that balance gravity, lie inside the
friction cones, and minimise the largest joint torque relative to its limit (DESIGN §6)::

    minimise    t + w·Σ|s| + ε·Σ|φ|²
    subject to  Σ φ_k + s_f = e_z                       (forces balance the weight)
                Σ ((p_k - c)/ℓ) × φ_k + s_m = 0          (moments about the CoM)
                φ_k·u_i <= μ cos(π/8) φ_k·n_k, i = 1..8  (inscribed octagonal cone)
                -t <= (g_j - Σ_k J_kjᵀ W φ_k)/τmax_j <= t

with ``f_k = W φ_k`` (W the robot's weight), ``ℓ`` a length that keeps the rows of one scale,
``J_k`` the Jacobian of the contact point (not the foot centre: a tangential force at the sole
acts one foot radius below it) and ``g`` the generalised gravity. The wrench slack ``s`` with
the exact-penalty weight ``w`` keeps the QP feasible for every sample, so that an unbalanced
stance is measured (the residual force that no cone-respecting forces can provide) instead of
ending in a solver status; ``w`` is far above any multiplier of the balance rows, so when
balance is possible the optimum is that of the hard-constrained problem. The tiny ``ε`` makes
the optimum unique and deterministic.

The QP has a fixed sparsity for all samples (8 contacts, absent ones bounded to zero), so one
``casadi.conic`` solver built once is mapped over batches of samples. Every answer is verified
in NumPy (cones, bounds, recomputed torques); an answer that fails verification is reported as
a solver failure, never replaced by zero forces.
"""

from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from quadc.robot import LEGS, Kinematics, Robot

N_CONTACTS = 8  # 4 feet (LEGS order) then 4 wheels
_FACES = 8
_SCALE_LENGTH = 0.3  # ℓ [m]
_PENALTY = 1e3  # w: exact penalty on the wrench slack
_EPS = 1e-7  # ε: regularisation that makes the optimum unique
_BATCH = 256
_VERIFY_TOL = 1e-6
_BALANCE_TOL = 1e-6  # normalised residual (fraction of the weight) counted as balanced

_NX = 3 * N_CONTACTS + 1 + 12  # φ, t, s+ (6), s- (6)
_T = 3 * N_CONTACTS
_SP = _T + 1
_SM = _T + 7
_ROWS_BALANCE = 6
_ROWS_CONE = _FACES * N_CONTACTS
_ROWS_TORQUE = 24
_NA = _ROWS_BALANCE + _ROWS_CONE + _ROWS_TORQUE


@dataclass(frozen=True)
class StaticsResult:
    """Static forces and torques for N samples.

    Attributes:
        forces: contact forces on the robot in the world frame (N, 8, 3): feet in LEGS order,
            then wheels [N].
        torques: joint torques (N, 12), canonical order [Nm].
        torque_fraction: largest |τ_j| / τmax_j per sample (N,) [-].
        residual: the part of the weight, as a fraction, that the loaded contacts cannot balance
            inside their friction cones (N,) [-]; 0 when a static balance exists.
        solved: the solver's answer passed verification (N,).
        contact_points: where the forces act (N, 8, 3) [m].
        failure: for samples whose answer failed verification, the constraint it broke
            (e.g. ``"friction cone"``); ``""`` otherwise (N,).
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
def _quiet_stdout():
    """qpOASES prints a licence banner to fd 1 when a solver is created; keep stdout clean."""
    try:
        fd = os.dup(1)
    except OSError:  # no usable stdout
        yield
        return
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(fd, 1)
        os.close(fd)


def _sparsity() -> ca.Sparsity:
    """Sparsity of the constraint matrix A (rows × _NX), fixed for all samples."""
    rows, cols = [], []
    for k in range(N_CONTACTS):
        for c in range(3):
            col = 3 * k + c
            for r in range(6):
                rows.append(r)
                cols.append(col)
            for f in range(_FACES):
                rows.append(_ROWS_BALANCE + _FACES * k + f)
                cols.append(col)
            if k < 4:
                for j in range(3):
                    for side in range(2):
                        rows.append(_ROWS_BALANCE + _ROWS_CONE + 2 * (3 * k + j) + side)
                        cols.append(col)
    for r in range(_ROWS_TORQUE):
        rows.append(_ROWS_BALANCE + _ROWS_CONE + r)
        cols.append(_T)
    for r in range(6):
        rows += [r, r]
        cols += [_SP + r, _SM + r]
    return ca.Sparsity.triplet(_NA, _NX, rows, cols)


@dataclass(frozen=True)
class _Solver:
    """The QP built once: a qpOASES conic solver mapped over a batch, and its sparsities."""

    mapped: ca.Function
    batch: int
    rows: np.ndarray
    cols: np.ndarray
    a_batch: ca.Sparsity
    h_batch: ca.Sparsity


@lru_cache(maxsize=4)
def _solver(batch: int) -> _Solver:
    a_sp = _sparsity()
    h_sp = ca.Sparsity.diag(_NX)
    with _quiet_stdout():
        base = ca.conic(
            "statics",
            "qpoases",
            {"h": h_sp, "a": a_sp},
            {"printLevel": "none", "error_on_fail": False, "sparse": False, "nWSR": 2000},
        )
    rows, cols = a_sp.get_triplet()
    return _Solver(
        mapped=base.map(batch),
        batch=batch,
        rows=np.asarray(rows),
        cols=np.asarray(cols),
        a_batch=ca.horzcat(*([a_sp] * batch)),
        h_batch=ca.horzcat(*([h_sp] * batch)),
    )


def _tangent_directions(normals: np.ndarray) -> np.ndarray:
    """Unit directions (M, 8, 3) at 45° steps in each contact's tangent plane."""
    helper = np.where(np.abs(normals[..., 0:1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    t1 = np.cross(normals, helper)
    t1 /= np.linalg.norm(t1, axis=-1, keepdims=True)
    t2 = np.cross(normals, t1)
    angles = 2 * np.pi * np.arange(_FACES) / _FACES
    return np.cos(angles)[:, None] * t1[..., None, :] + np.sin(angles)[:, None] * t2[..., None, :]


def contact_points(robot: Robot, kin: Kinematics, normals: np.ndarray) -> np.ndarray:
    """Where each contact force acts (N, 8, 3): feet one radius along -normal, wheel rims."""
    feet = kin.feet() - robot.foot_radius * normals[:, :4]
    return np.concatenate([feet, robot.wheel_contacts(kin)], axis=1)


def contact_jacobians(robot: Robot, kin: Kinematics, points: np.ndarray) -> np.ndarray:
    """d(contact point)/d(leg joints) (N, 4, 3, 3) for the four feet's contact points."""
    n = points.shape[0]
    out = np.zeros((n, 4, 3, 3))
    for i, leg in enumerate(LEGS):
        for j, (kind, name) in enumerate(
            zip(("HIP", "THIGH", "SHANK"), robot.legs[leg].joints, strict=True)
        ):
            out[:, i, :, j] = np.cross(
                kin.axes[name], points[:, i] - kin.positions[f"{leg}_{kind}"]
            )
    return out


def solve_statics(
    robot: Robot,
    kin: Kinematics,
    loaded: np.ndarray,
    normals: np.ndarray,
    friction: float,
    *,
    batch: int = _BATCH,
) -> StaticsResult:
    """Solve the static balance QP for N samples.

    Args:
        robot: the robot.
        kin: link poses of the N samples.
        loaded: which contacts bear load (N, 8): feet in LEGS order, then wheels.
        normals: unit surface normals at each contact (N, 8, 3).
        friction: Coulomb coefficient μ [-].
        batch: samples per solver call.
    """
    loaded = np.asarray(loaded, dtype=bool)
    n = loaded.shape[0]
    weight = robot.mass * robot.gravity
    com = robot.com(kin)
    points = contact_points(robot, kin, normals)
    jac = contact_jacobians(robot, kin, points)  # (N, 4, 3, 3)
    gravity = robot.gravity_torques(kin)  # (N, 12)
    tau_max = robot.effort_limit
    solver = _solver(batch)

    # Dense A per sample, then gathered into the fixed sparsity's nonzeros.
    a = np.zeros((n, _NA, _NX))
    arm = (points - com[:, None, :]) / _SCALE_LENGTH  # (N, 8, 3)
    for k in range(N_CONTACTS):
        for c in range(3):
            unit = np.zeros(3)
            unit[c] = 1.0
            a[:, c, 3 * k + c] = 1.0
            a[:, 3:6, 3 * k + c] = np.cross(arm[:, k], unit)
    dirs = _tangent_directions(normals)  # (N, 8, F, 3)
    mu = friction * np.cos(np.pi / _FACES)
    cone = dirs - mu * normals[:, :, None, :]  # u·φ - μ' n·φ <= 0
    for k in range(N_CONTACTS):
        a[:, _ROWS_BALANCE + _FACES * k : _ROWS_BALANCE + _FACES * (k + 1), 3 * k : 3 * k + 3] = (
            cone[:, k]
        )
    base_row = _ROWS_BALANCE + _ROWS_CONE
    jt = np.transpose(jac, (0, 1, 3, 2)) * (weight / tau_max.reshape(4, 3)[None, :, :, None])
    for k in range(4):
        for j in range(3):
            r = base_row + 2 * (3 * k + j)
            a[:, r, 3 * k : 3 * k + 3] = -jt[:, k, j]
            a[:, r + 1, 3 * k : 3 * k + 3] = jt[:, k, j]
    a[:, base_row : base_row + _ROWS_TORQUE, _T] = -1.0
    for r in range(6):
        a[:, r, _SP + r] = 1.0
        a[:, r, _SM + r] = -1.0
    nz = a[:, solver.rows, solver.cols]  # (N, nnz) in CasADi's nonzero order

    inf = np.inf
    lba = np.full((n, _NA), -inf)
    uba = np.zeros((n, _NA))
    lba[:, :6] = 0.0
    uba[:, :6] = 0.0
    lba[:, 2] = uba[:, 2] = 1.0
    g_scaled = gravity / tau_max
    uba[:, base_row : base_row + _ROWS_TORQUE : 2] = -g_scaled
    uba[:, base_row + 1 : base_row + _ROWS_TORQUE : 2] = g_scaled
    lbx = np.zeros((n, _NX))
    ubx = np.full((n, _NX), inf)
    lbx[:, :_T] = -inf
    absent = np.repeat(~loaded, 3, axis=1)
    lbx[:, :_T][absent] = 0.0
    ubx[:, :_T][absent] = 0.0
    ubx[:, :_T][~absent] = inf
    h = np.full(_NX, 2 * _EPS)
    g = np.zeros(_NX)
    g[_T] = 1.0
    g[_SP:] = _PENALTY

    h_values = ca.DM(solver.h_batch, np.tile(h, batch))
    g_values = ca.DM(np.tile(g, (batch, 1)).T)
    x = np.zeros((n, _NX))
    for start in range(0, n, batch):
        stop = min(start + batch, n)

        def block(arr: np.ndarray, start: int = start, stop: int = stop) -> np.ndarray:
            """Rows start..stop of arr, padded to a full batch with copies of the last."""
            part = arr[start:stop]
            if stop - start < batch:
                part = np.concatenate([part, np.repeat(part[-1:], batch - (stop - start), 0)])
            return part

        with _quiet_stdout():
            res = solver.mapped(
                h=h_values,
                g=g_values,
                a=ca.DM(solver.a_batch, block(nz).ravel()),
                lba=ca.DM(block(lba).T),
                uba=ca.DM(block(uba).T),
                lbx=ca.DM(block(lbx).T),
                ubx=ca.DM(block(ubx).T),
            )
        x[start:stop] = np.asarray(res["x"]).T[: stop - start]

    phi = x[:, :_T].reshape(n, N_CONTACTS, 3)
    forces = weight * phi
    torques = gravity - np.einsum("nkcj,nkc->nkj", jac, forces[:, :4]).reshape(n, 12)
    fraction = np.abs(torques / tau_max).max(axis=1)
    slack = x[:, _SP:_SM] - x[:, _SM:]
    # Verification in NumPy: bounds, cones, balance and the torque bound the solver claims.
    residual_force = phi.sum(axis=1) - np.array([0.0, 0.0, 1.0])
    residual_moment = np.cross(arm, phi).sum(axis=1)
    balance = np.concatenate([residual_force, residual_moment], axis=1) + slack
    checks = {
        "finite answer": np.isfinite(x).all(axis=1),
        "friction cone": (np.einsum("nkfc,nkc->nkf", cone, phi) <= _VERIFY_TOL).all(axis=(1, 2)),
        "unloaded contact force": (np.abs(phi) * ~loaded[:, :, None] <= _VERIFY_TOL).all(axis=(1, 2)),
        "torque bound": fraction <= x[:, _T] + _VERIFY_TOL,
        "slack sign": (x[:, _SP:] >= -_VERIFY_TOL).all(axis=1),
        "wrench balance": np.abs(balance).max(axis=1) <= _VERIFY_TOL,
    }
    failure = np.full(n, "", dtype=object)
    for name, passed in reversed(checks.items()):
        failure[~passed] = name
    ok = failure == ""
    residual = np.abs(slack).max(axis=1)
    return StaticsResult(forces, torques, fraction, residual, ok, points, failure)


__all__ = ["N_CONTACTS", "StaticsResult", "contact_jacobians", "contact_points", "solve_statics"]
