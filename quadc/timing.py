"""Time law: pieces → timed motion → samples at the mission's rate (DESIGN §1 data flow).

Each piece of a gait is a geometric path between two stances at rest. It is timed rest to
rest along its joint-space arc length λ (2-norm), time-optimally under, at every point of the
path and for every coordinate ``k`` (12 joints, base x y z, base pitch)::

    |q_k'| λ̇ <= v_k                        (speed)
    |q_k' λ̈ + q_k'' λ̇²| <= a_k             (acceleration, with the path's curvature)

where ' is d/dλ: a velocity limit curve, a forward pass that accelerates as hard as the limits
allow and a backward pass that brakes in time (the classic phase-plane method). A path goes
slowly only where it bends sharply — the top of a short, tall step — not all along.

The joint limits are the URDF velocity (15 rpm) and the documented joint acceleration limit
(:class:`~quadc.limits.Thresholds`), each scaled by a safety factor so that the *sampled*
table — which the checker differentiates numerically — stays inside them.
The base limits keep body moves quasi-static: body moves happen on four supports, where the
support rectangle leaves at least ~0.1 m around the centre of mass, and a body acceleration
of 1.5 m/s² moves the zero-moment point by a·z/g ≈ 0.07 m at most. On a slope the feet already
push along it to hold the robot against gravity, and what they can push more is what the
friction leaves, μ cos θ − sin θ of the weight instead of μ: the body accelerates less in that
proportion (:func:`body_accel`; 0.51 m/s² at 20.9° with μ = 0.6). At 1.5 m/s² on the steepest
slope of the capability the feet slipped in MuJoCo and the robot fell.

Between its grid points the time law's arc length maps to σ by a monotone cubic (C¹): with a
linear map the joints' speed would jump at every grid point, which the sampled table's second
differences see as accelerations 10 % over the limit (and a 1 kHz sampling as five times it).

Each piece is then stretched to a whole number of sample periods (at most one more, a few
per mille of a typical piece), so that it starts and ends on a sample, at rest, and its samples
are its own wherever it lies in the table; samples are taken at t = k / rate, and at each the
piece is evaluated exactly at its σ.
The first and last samples are held at rest for :data:`REST_HOLD` so a robot standing still
before and after the table sees no jump.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from quadc.gaits.motion import FeetMove, PathPoints, Piece
from quadc.jit import njit
from quadc.robot import Robot

#: Fractions of the joint speed and acceleration limits the time law plans to [-]: the
#: sampled table's finite differences differ slightly from the continuous profile.
SPEED_SAFETY = 0.97
ACCEL_SAFETY = 0.90
#: Body (base) speed and acceleration limits [m/s], [m/s²] — see the module docstring.
BASE_SPEED = 0.5
BASE_ACCEL = 1.5
#: The least share of BASE_ACCEL a body move keeps on a slope (:func:`body_accel`) [-].
BODY_ACCEL_FLOOR = 0.1
#: Body pitch rate and angular acceleration limits [rad/s], [rad/s²].
PITCH_SPEED = 0.5
PITCH_ACCEL = 2.0
#: A foot coming down on a slope comes its last TOUCHDOWN_REACH [m] at TOUCHDOWN_ACCEL of the
#: acceleration limits [-] (:func:`time_piece`, ``touchdown``): landing at full acceleration on
#: inclined ground kicks the robot down the slope. MuJoCo, two 11.9° slopes down 1.5 m apart,
#: knees forward: the body ended 14.4 cm ahead of its plan (0.156 m off it, past the 0.15 m
#: allowed); with the feet's last centimetre slowed, 10.4 cm (0.120 m), the table 6.5 % longer.
#: Everywhere, not only on slopes, it took 10 % more time on a course with two 4.1° slopes down
#: and gained no more.
TOUCHDOWN_REACH = 0.01
TOUCHDOWN_ACCEL = 0.25
#: Rest held at the start and the end of every table [s].
REST_HOLD = 0.2
#: Largest arc-length step of the grid the time law is computed on [rad].
_GRID_STEP = 0.01
_COARSE = 33


@dataclass(frozen=True)
class TimedPiece:
    """A piece with its time law.

    Attributes:
        piece: the geometric piece.
        sigma: grid of the piece's own parameter (M,).
        arc: joint-space arc length at the grid points (M,) [rad].
        times: time at the grid points (M,) [s], 0 at the start.
        speeds: path speed λ̇ at the grid points (M,) [rad/s].
        duration: [s].
        base_accel: the body's acceleration limit it was timed with (:func:`body_accel`)
            [m/s²].
        touchdown: timed with its feet's touchdown slowed (:func:`time_piece`).
        scale: the share of the acceleration limits it was timed with (:func:`time_piece`,
            :func:`retime`).
    """

    piece: Piece
    sigma: np.ndarray
    arc: np.ndarray
    times: np.ndarray
    speeds: np.ndarray
    duration: float
    base_accel: float = BASE_ACCEL
    touchdown: bool = False
    scale: float = 1.0

    @property
    def length(self) -> float:
        return float(self.arc[-1])

    def on_grid(self, rate_hz: int) -> TimedPiece:
        """The same time law stretched to a whole number of sample periods (at least one),
        every time in proportion: the piece then starts and ends on a sample, at rest."""
        periods = max(math.ceil(self.duration * rate_hz - 1e-9), 1)
        duration = periods / rate_hz
        if duration == self.duration:
            return self
        stretch = duration / self.duration
        return replace(
            self, times=self.times * stretch, speeds=self.speeds / stretch, duration=duration
        )

    def arc_at(self, t: np.ndarray) -> np.ndarray:
        """Arc length travelled after time t (M,) of the piece [rad].

        Between grid points the path acceleration is constant (the passes assume it), so the
        arc is exactly quadratic in time there: λ = λ_i + v_i τ + u_i τ² / 2. This keeps the
        speed continuous, which the sampled table's second differences need.
        """
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        if self.duration == 0.0:
            return np.zeros_like(t)
        i = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, self.times.size - 2)
        span = self.times[i + 1] - self.times[i]
        tau = t - self.times[i]
        v0 = self.speeds[i]
        v1 = self.speeds[i + 1]
        u = np.where(span > 0, (v1 - v0) / np.where(span > 0, span, 1.0), 0.0)
        return np.minimum(self.arc[i] + v0 * tau + 0.5 * u * tau * tau, self.arc[i + 1])

    def sigma_at(self, t: np.ndarray) -> np.ndarray:
        """The piece's parameter σ at time t of the piece."""
        if self.length == 0.0:
            return np.where(np.asarray(t) >= self.duration, 1.0, 0.0)
        return _pchip(self.arc, self.sigma, self.arc_at(t))


def _pchip(x: np.ndarray, y: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Monotone piecewise-cubic (Fritsch-Carlson) interpolation of increasing y(x) at ``at``."""
    h = np.diff(x)
    delta = np.diff(y) / h
    d = np.empty_like(y)
    d[0], d[-1] = delta[0], delta[-1]
    w1 = 2 * h[1:] + h[:-1]
    w2 = h[1:] + 2 * h[:-1]
    same = delta[:-1] * delta[1:] > 0
    safe0 = np.where(same, delta[:-1], 1.0)
    safe1 = np.where(same, delta[1:], 1.0)
    d[1:-1] = np.where(same, (w1 + w2) / (w1 / safe0 + w2 / safe1), 0.0)
    i = np.clip(np.searchsorted(x, at, side="right") - 1, 0, x.size - 2)
    s = np.clip((at - x[i]) / h[i], 0.0, 1.0)
    s2, s3 = s * s, s * s * s
    return (
        (2 * s3 - 3 * s2 + 1) * y[i]
        + (s3 - 2 * s2 + s) * h[i] * d[i]
        + (-2 * s3 + 3 * s2) * y[i + 1]
        + (s3 - s2) * h[i] * d[i + 1]
    )


def _coordinates(points: PathPoints) -> np.ndarray:
    """The coordinates the time law limits: joints, base x y z, pitch (M, 16)."""
    return np.concatenate([points.joints, points.base, points.pitch[:, None]], axis=1)


def body_accel(friction: float, slope: float) -> float:
    """The body's acceleration limit [m/s²] with its feet on a slope of ``slope`` [rad], up or
    down, at friction μ: :data:`BASE_ACCEL` scaled by the share of the friction left after
    holding the robot against gravity, (μ cos θ − sin |θ|) / μ, at least
    :data:`BODY_ACCEL_FLOOR` of it."""
    spare = (friction * math.cos(slope) - math.sin(abs(slope))) / friction
    return BASE_ACCEL * max(spare, BODY_ACCEL_FLOOR)


def _limits(
    robot: Robot, joint_accel: float, scale: float = 1.0, base_accel: float = BASE_ACCEL
) -> tuple[np.ndarray, np.ndarray]:
    speed = np.concatenate([robot.velocity_limit * SPEED_SAFETY, [BASE_SPEED] * 3, [PITCH_SPEED]])
    accel = np.concatenate(
        [np.full(12, joint_accel * ACCEL_SAFETY), [base_accel] * 3, [PITCH_ACCEL]]
    )
    return speed * min(1.0, np.sqrt(scale)), accel * scale


def time_piece(
    robot: Robot,
    piece: Piece,
    joint_accel: float,
    scale: float = 1.0,
    base_accel: float = BASE_ACCEL,
    touchdown: bool = False,
) -> TimedPiece:
    """Time one piece rest to rest (see the module docstring).

    ``scale`` (<= 1) shrinks the acceleration limits (and the speed limits by its square
    root), for a piece whose sampled motion broke a limit the grid could not see;
    ``base_accel`` is the body's acceleration limit where the piece stands
    (:func:`body_accel`) [m/s²]; with ``touchdown`` a swing's feet come their last
    TOUCHDOWN_REACH at TOUCHDOWN_ACCEL of the acceleration limits (:func:`_touchdown_shares`).
    """
    coarse = np.linspace(0.0, 1.0, _COARSE)
    q = _coordinates(piece.evaluate(robot, coarse))
    rough = float(np.linalg.norm(np.diff(q[:, :12], axis=0), axis=1).sum())
    if rough == 0.0 and np.abs(np.diff(q, axis=0)).max() == 0.0:
        zeros = np.zeros(_COARSE)
        return TimedPiece(piece, coarse, zeros, zeros, zeros, 0.0, base_accel, touchdown, scale)
    m = int(np.clip(np.ceil(rough / _GRID_STEP), 2 * _COARSE, 4000)) + 1
    sigma = np.linspace(0.0, 1.0, m)
    q = _coordinates(piece.evaluate(robot, sigma))
    step = np.linalg.norm(np.diff(q[:, :12], axis=0), axis=1)
    # Pieces that move only the body's pitch or height still move joints; guard anyway.
    step = np.maximum(step, 1e-12)
    arc = np.concatenate([[0.0], np.cumsum(step)])
    speed, accel = _limits(robot, joint_accel, scale, base_accel)
    if touchdown:
        accel = accel * _touchdown_shares(piece, sigma)[:, None]
    v = _path_speeds(q, arc, speed, accel, headroom=0.98)
    times = _times(arc, v)
    return TimedPiece(piece, sigma, arc, times, v, float(times[-1]), base_accel, touchdown, scale)


def _touchdown_shares(piece: Piece, sigma: np.ndarray) -> np.ndarray:
    """Share of the acceleration limits (M,) at a piece's grid points ``sigma``:
    TOUCHDOWN_ACCEL where a foot the piece moves is within TOUCHDOWN_REACH of where it comes
    down, else 1."""
    shares = np.ones(sigma.size)
    if isinstance(piece, FeetMove) and piece.moving.any():
        feet = piece.foot_paths(sigma)[:, piece.moving]
        near = (np.linalg.norm(feet - feet[-1], axis=2) < TOUCHDOWN_REACH).any(axis=1)
        near[:-1] |= near[1:]  # and the step into it, which the passes brake along
        shares[near] = TOUCHDOWN_ACCEL
    return shares


def _path_speeds(
    q: np.ndarray,
    arc: np.ndarray,
    speed: np.ndarray,
    accel: np.ndarray,
    headroom: float,
    rest: bool = True,
) -> np.ndarray:
    """The fastest path speed λ̇ (M,) along the path ``q`` (M, K) at arc lengths ``arc``
    (M,), rest to rest (or not, see :func:`_passes`), under the coordinates' ``speed`` and
    ``accel`` limits (K,), at most ``headroom`` of the velocity limit curve."""
    d1, d2 = _derivatives(q, arc)
    a1 = np.maximum(np.abs(d1), 1e-12)
    a2 = np.abs(d2)
    # Velocity limit curve: speed, and the curvature term alone, at every grid point.
    vlc = np.minimum((speed / a1).min(axis=1), np.sqrt(accel / np.maximum(a2, 1e-12)).min(axis=1))
    x_max = (headroom * vlc) ** 2
    # Path acceleration bound at x = λ̇²: |q_k' u + q_k'' x| <= a_k for every coordinate holds
    # when |u| <= min_k (a_k - |q_k''| x) / |q_k'|. Only coordinates that move matter: under the
    # velocity limit curve a_k - |q_k''| x >= 4 % of a_k, so a coordinate with a tiny slope
    # never binds.
    moving = a1 >= 1e-3 * a1.max(axis=1, keepdims=True)
    return np.sqrt(_passes(x_max, accel / a1, a2 / a1, moving, np.diff(arc), rest))


def _derivatives(q: np.ndarray, arc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.gradient(q, arc, axis=0)`` and the same of it (M, K): second-order central
    differences inside, first-order at the ends, computed as NumPy computes them, bit for bit,
    with the spacing's coefficients worked out once for both (``np.gradient`` takes ~0.1 ms
    a call, most of it checking its arguments; the time law calls it twice a piece)."""
    dx = np.diff(arc)
    interior: Callable[[np.ndarray], np.ndarray]
    if (dx == dx[0]).all():  # NumPy's uniform case

        def interior(f: np.ndarray) -> np.ndarray:
            return (f[2:] - f[:-2]) / (2.0 * dx[0])

    else:
        dx1, dx2 = dx[:-1], dx[1:]
        a = (-(dx2) / (dx1 * (dx1 + dx2)))[:, None]
        b = ((dx2 - dx1) / (dx1 * dx2))[:, None]
        c = (dx1 / (dx2 * (dx1 + dx2)))[:, None]

        def interior(f: np.ndarray) -> np.ndarray:
            return a * f[:-2] + b * f[1:-1] + c * f[2:]

    def gradient(f: np.ndarray) -> np.ndarray:
        out = np.empty_like(f)
        out[1:-1] = interior(f)
        out[0] = (f[1] - f[0]) / dx[0]  # the ends as NumPy takes them, in either case
        out[-1] = (f[-1] - f[-2]) / dx[-1]
        return out

    d1 = gradient(q)
    return d1, gradient(d1)


def _times(arc: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Time (M,) at the grid points of a path travelled at speeds ``v`` (constant path
    acceleration between them), 0 at the start [s]."""
    dt = 2.0 * np.diff(arc) / np.maximum(v[1:] + v[:-1], 1e-12)
    return np.concatenate([[0.0], np.cumsum(dt)])


def optimal_duration(
    robot: Robot, timed: list[TimedPiece], joint_accel: float, *, blended: bool = False
) -> float:
    """The least duration of any time law along the same path under the joint limits alone
    [s]: the pieces' grids joined into one joint-space path, timed with the URDF speed limit
    and ``joint_accel`` at full value, at rest only at its two ends.

    A floor for the path, not for the time law: the table's own time law adds the rests
    between pieces, the safety factors for the sampled differences and the body's limits.
    Where two pieces meet at an angle in joint space (a body shift, then a leg's swing) no
    time law passes without stopping; on the grid the passes slow there to what the
    curvature across one grid step allows, a little faster than a stop, so the figure errs
    low.

    ``blended``: each piece timed on its own, starting and ending as fast as its own path
    allows, as if the corners between pieces cost nothing. No path with those corners can
    do it; it is the floor of a gait whose phases overlap so that it passes them at speed.
    """
    paths = [t.piece.evaluate(robot, t.sigma).joints for t in timed if t.duration > 0.0]
    accel = np.full(12, joint_accel)
    if blended:
        return sum(_optimal(q, robot.velocity_limit, accel, rest=False) for q in paths)
    if not paths:
        return 0.0
    return _optimal(
        np.concatenate([paths[0]] + [p[1:] for p in paths[1:]]),
        robot.velocity_limit,
        accel,
        rest=True,
    )


def _optimal(q: np.ndarray, speed: np.ndarray, accel: np.ndarray, rest: bool) -> float:
    """Least duration along the joint path ``q`` (M, 12) [s] (:func:`optimal_duration`)."""
    step = np.linalg.norm(np.diff(q, axis=0), axis=1)
    q = q[np.concatenate([[True], step > 1e-9])]  # a grid point twice would be a kink
    if q.shape[0] < 2:
        return 0.0
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])
    v = _path_speeds(q, arc, speed, accel, headroom=1.0, rest=rest)
    return float(_times(arc, v)[-1])


@njit(cache=True)
def _passes(
    x_max: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    moving: np.ndarray,
    step: np.ndarray,
    rest: bool = True,
) -> np.ndarray:
    """Forward (accelerate) and backward (brake) passes over the grid, at rest at both ends
    (else as fast as the velocity limit curve lets it start and end).

    x = λ̇² at the grid points; between points the path acceleration u is constant, so
    x₊ = x + 2 u Δλ, with |u| <= min_k (A_k - B_k x) over the ``moving`` coordinates at the
    point (A = ``a``, B = ``b``, (M, K); see :func:`time_piece`). Compiled: a loop over the
    grid, which NumPy cannot vectorise.
    """

    def room(i: int, x: float) -> float:
        least = math.inf
        for k in range(a.shape[1]):
            if moving[i, k]:
                least = min(least, a[i, k] - b[i, k] * x)
        return max(least, 0.0)

    n = x_max.size
    x = np.zeros(n)
    if not rest:
        x[0] = x_max[0]
    for i in range(n - 1):
        x[i + 1] = min(x_max[i + 1], x[i] + 2.0 * step[i] * room(i, x[i]))
    if rest:
        x[-1] = 0.0
    for i in range(n - 2, -1, -1):
        x[i] = min(x[i], x[i + 1] + 2.0 * step[i] * room(i + 1, x[i + 1]))
    if rest:
        x[0] = 0.0
    return x


@dataclass(frozen=True)
class Samples:
    """The sampled motion: what a Trajectory is built from.

    Attributes:
        time: (N,) [s]; base: (N, 3) [m]; pitch: (N,) [rad]; joints: (N, 12) [rad];
        contacts: (N, 4); body_contact: (N,); configuration, gait: (N,) labels;
        bound: the pure joint-speed bound of the sampled path,
            Σ_k max_j |Δq_j| / v_max [s].
        piece_index: which timed piece each sample lies in (N,); -1 in the rest holds.
    """

    time: np.ndarray
    base: np.ndarray
    pitch: np.ndarray
    joints: np.ndarray
    contacts: np.ndarray
    body_contact: np.ndarray
    configuration: np.ndarray
    gait: np.ndarray
    pieces: tuple[TimedPiece, ...]
    bound: float
    piece_index: np.ndarray

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickled with its timed pieces' grids joined into one array each and their labels
        as runs (:func:`_packed_pieces`, :func:`_label_runs`): ``quadc compile``'s time-law
        process hands its Samples over this way. Pickling 670 pieces' 2,680 small arrays one
        by one took ~56 ms there and unpickling them ~26 ms; the labels, one string a sample,
        ~15 ms more. Unpickled, the same values, bit for bit."""
        fields = {
            name: getattr(self, name)
            for name in self.__dataclass_fields__
            if name not in ("pieces", "configuration", "gait")
        }
        return _unpacked_samples, (
            fields,
            _label_runs(self.configuration),
            _label_runs(self.gait),
            *_packed_pieces(self.pieces),
        )

    def piece_rows(self) -> list[slice]:
        """The rows each piece was sampled on (:func:`sample`): from its first sample to the
        next piece's, the first piece's from the table's start and the last's to its end
        (with their rest holds, whose piece_index is -1)."""
        inner = np.flatnonzero(self.piece_index >= 0)
        ordered = self.piece_index[inner[0] : inner[-1] + 1]  # sorted between the holds
        firsts = inner[0] + np.searchsorted(ordered, np.arange(1, len(self.pieces)))
        bounds = [0, *firsts.tolist(), self.time.size]
        return [slice(a, b) for a, b in itertools.pairwise(bounds)]


#: What a TimedPiece holds on its grid, joined over the pieces when Samples are pickled.
_GRIDS = ("sigma", "arc", "times", "speeds")


def _packed_pieces(
    pieces: tuple[TimedPiece, ...],
) -> tuple[list[Piece], np.ndarray, list[np.ndarray], np.ndarray, np.ndarray]:
    """Timed pieces as their pieces, their grids' sizes, each grid joined over them, and
    their (duration, base_accel, scale) and touchdown flags (:meth:`Samples.__reduce__`)."""
    sizes = np.array([t.sigma.size for t in pieces], dtype=np.int64)
    grids = [
        np.concatenate([getattr(t, name) for t in pieces]) if pieces else np.empty(0)
        for name in _GRIDS
    ]
    scalars = np.array([(t.duration, t.base_accel, t.scale) for t in pieces], dtype=float)
    touchdown = np.array([t.touchdown for t in pieces], dtype=bool)
    return [t.piece for t in pieces], sizes, grids, scalars.reshape(-1, 3), touchdown


def _label_runs(labels: np.ndarray) -> tuple[list[Any], np.ndarray]:
    """A label column as its runs: each run's label and length."""
    if labels.size == 0:
        return [], np.empty(0, dtype=np.int64)
    starts = np.flatnonzero(np.concatenate([[True], labels[1:] != labels[:-1]]))
    return labels[starts].tolist(), np.diff(np.append(starts, labels.size))


def _unpacked_samples(
    fields: dict[str, Any],
    configuration: tuple[list[Any], np.ndarray],
    gait: tuple[list[Any], np.ndarray],
    pieces: list[Piece],
    sizes: np.ndarray,
    grids: list[np.ndarray],
    scalars: np.ndarray,
    touchdown: np.ndarray,
) -> Samples:
    """:meth:`Samples.__reduce__`'s inverse; each timed piece's grids are views of the
    joined ones."""
    bounds = np.concatenate([[0], np.cumsum(sizes)]).tolist()
    sigma, arc, times, speeds = grids
    timed = tuple(
        TimedPiece(
            piece,
            sigma=sigma[a:b],
            arc=arc[a:b],
            times=times[a:b],
            speeds=speeds[a:b],
            duration=float(duration),
            base_accel=float(base_accel),
            touchdown=bool(down),
            scale=float(scale),
        )
        for piece, a, b, (duration, base_accel, scale), down in zip(
            pieces, bounds[:-1], bounds[1:], scalars.tolist(), touchdown.tolist(), strict=True
        )
    )

    def column(runs: tuple[list[Any], np.ndarray]) -> np.ndarray:
        labels = np.empty(len(runs[0]), dtype=object)
        labels[:] = runs[0]
        return np.repeat(labels, runs[1])

    return Samples(configuration=column(configuration), gait=column(gait), pieces=timed, **fields)


def sample(
    robot: Robot,
    timed: list[TimedPiece],
    rate_hz: int,
    cache: dict[tuple[int, bytes], tuple[TimedPiece, PathPoints]] | None = None,
) -> Samples:
    """Sample timed pieces at ``rate_hz``, with a rest hold at both ends.

    Each piece is stretched to a whole number of sample periods (:meth:`TimedPiece.on_grid`),
    so that it starts on a sample and its samples are its own, wherever it lies in the table:
    the first at rest where the piece before it ends (its start stance: a contact made there
    and released by the piece shows for that sample), the rest at k / rate of its own time.

    Args:
        cache: path points of timed pieces, kept between calls: a piece sampled in the call
            before is not evaluated again.
    """
    used: dict[tuple[int, bytes], tuple[TimedPiece, PathPoints]] = {}
    timed = [t for t in timed if t.duration > 0.0] or timed[:1]
    grid = [t.on_grid(rate_hz) if t.duration > 0.0 else t for t in timed]
    periods = np.array([round(t.duration * rate_hz) for t in grid], dtype=np.int64)
    hold = math.ceil(REST_HOLD * rate_hz - 1e-9)
    starts = hold + np.concatenate([[0], np.cumsum(periods)[:-1]])
    end = hold + int(periods.sum())
    count = end + hold + 1
    time = np.arange(count) / rate_hz
    base = np.empty((count, 3))
    pitch = np.empty(count)
    joints = np.empty((count, 12))
    contacts = np.empty((count, 4), dtype=bool)
    body = np.empty(count, dtype=bool)
    configuration = np.empty(count, dtype=object)
    gait = np.empty(count, dtype=object)
    # Piece k has the rows from its start to the next one's; the first also the hold before
    # it, the last the hold after it.
    bounds = np.concatenate([[0], starts[1:], [count]])
    for k, (original, piece) in enumerate(zip(timed, grid, strict=True)):
        rows = slice(int(bounds[k]), int(bounds[k + 1]))
        local = (np.arange(rows.start, rows.stop) - starts[k]) / rate_hz
        key = (id(original), local.tobytes())
        if cache is not None and key in cache:
            points = cache[key][1]
        else:
            points = piece.piece.evaluate(robot, piece.sigma_at(local))
        used[key] = original, points  # the piece kept alive with it: its id stays its own
        base[rows] = points.base
        pitch[rows] = points.pitch
        joints[rows] = points.joints
        contacts[rows] = points.contacts
        body[rows] = points.body_contact
        # A piece's first sample is the rest where the one before it ends: it is labelled as
        # the piece, so that only the holds at both ends of the table stand.
        moving = ((local > 0.0) | ((local == 0.0) & (k > 0))) & (local < piece.duration)
        if moving.all():  # every piece but the first and the last, which have the holds
            configuration[rows] = piece.piece.configuration
            gait[rows] = piece.piece.gait
            continue
        configuration[rows] = np.where(
            moving,
            piece.piece.configuration,
            np.where(local <= 0.0, piece.piece.start.configuration, piece.piece.end.configuration),
        )
        gait[rows] = np.where(moving, piece.piece.gait, "stand")
    index = np.repeat(np.arange(len(grid)), np.diff(bounds))
    # The rest holds at both ends.
    first = np.arange(count) < hold
    last = np.arange(count) >= end
    gait[first] = "stand"
    gait[last] = "stand"
    configuration[last] = grid[-1].piece.end.configuration
    if cache is not None:
        cache.clear()
        cache.update(used)
    step = np.abs(np.diff(joints, axis=0)) / robot.velocity_limit
    bound = float(step.max(axis=1).sum())
    piece_index = np.where(first | last, -1, index)
    return Samples(
        time,
        base,
        pitch,
        joints,
        contacts,
        body,
        configuration,
        gait,
        tuple(grid),
        bound,
        piece_index,
    )


def limit_ratios(samples: Samples, robot: Robot, joint_accel: float) -> np.ndarray:
    """How far each sample (N,) goes into its joints' limits: the largest of |accel| / limit
    and (|speed| / limit)² over the joints, so that > 1 is an excess and a piece re-timed with
    its accelerations scaled by 1/ratio (and so its speeds by the root) comes back inside.

    The same finite differences as the checker: speed |Δq|/dt, acceleration (q₊ − 2q + q₋)/dt²
    with the robot at rest before the first and after the last row.
    """
    return _ratios(*_differences(samples), robot, joint_accel)


def limit_excess(samples: Samples, robot: Robot, joint_accel: float) -> np.ndarray:
    """Samples (N,) at which the sampled joints exceed the speed or acceleration limits
    (the differences of :func:`limit_ratios`)."""
    return _breaks(*_differences(samples), robot, joint_accel)


def _ratios(speed: np.ndarray, accel: np.ndarray, robot: Robot, joint_accel: float) -> np.ndarray:
    """:func:`limit_ratios` of rows of differences (:func:`_joint_differences`)."""
    return np.maximum(
        (accel / joint_accel).max(axis=1), ((speed / robot.velocity_limit) ** 2).max(axis=1)
    )


def _breaks(speed: np.ndarray, accel: np.ndarray, robot: Robot, joint_accel: float) -> np.ndarray:
    """:func:`limit_excess` of rows of differences (:func:`_joint_differences`)."""
    too_fast = (speed > robot.velocity_limit).any(axis=1)
    return np.asarray(too_fast | (accel > joint_accel).any(axis=1))


def _differences(samples: Samples) -> tuple[np.ndarray, np.ndarray]:
    """|speed| and |acceleration| (N, 12) of the sampled joints, as the checker takes them."""
    return _joint_differences(samples.joints, float(samples.time[1] - samples.time[0]))


def _joint_differences(q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """|speed| and |acceleration| (N, 12) of joints ``q`` sampled every ``dt``, at rest before
    the first and after the last row."""
    padded = np.concatenate([q[:1], q, q[-1:]])
    accel = np.abs(padded[2:] - 2 * padded[1:-1] + padded[:-2]) / dt**2
    speed = np.zeros_like(q)
    speed[1:] = np.abs(np.diff(q, axis=0)) / dt
    return speed, accel


#: A re-timed piece's accelerations are scaled by this over its worst sample's ratio
#: (:func:`limit_ratios`), between the bounds below, each round [-]: a 2 % excess costs the
#: piece ~7 % of its acceleration, not 40 %.
RETIME_TARGET = 0.95
RETIME_SCALES = (0.6, 0.95)


def own_excess(joints: np.ndarray, rate_hz: int, robot: Robot, joint_accel: float) -> float:
    """The worst ratio (:func:`limit_ratios`) of the samples of a piece ``joints`` (n, 12)
    that break a limit (:func:`limit_excess`), among its rows 1 to n - 2, or 0.0 if none
    does. Those are the rows that :func:`retime` blames on this piece alone (a breaking row
    blames the pieces of the rows beside it too) and whose differences it takes from this
    piece's samples alone: the same figures as it finds for them."""
    if joints.shape[0] < 3:
        return 0.0
    # The table's time[1] - time[0] is 1 / rate_hz; rows 0 and n - 1 take the rest padding.
    speed, accel = (d[1:-1] for d in _joint_differences(joints, 1.0 / rate_hz))
    bad = _breaks(speed, accel, robot, joint_accel)
    if not bad.any():
        return 0.0
    return float(_ratios(speed[bad], accel[bad], robot, joint_accel).max())


def retime_own(
    robot: Robot, timed: TimedPiece, rate_hz: int, joint_accel: float, rounds: int = 10
) -> tuple[TimedPiece, np.ndarray, PathPoints]:
    """A piece re-timed by :func:`retime`'s rule for the samples that are its own
    (:func:`own_excess`), before the table exists: ``quadc compile`` does it piece by piece
    as the planner settles them, so that the table's :func:`retime` has only the junctions
    between pieces left to look at. Where only such samples break a limit, the table is the
    one :func:`retime` alone gives, bit for bit; where a junction breaks too, :func:`retime`
    scales the piece further from the scale it has here (by the junction's own ratio, not
    the worst of both at once, and in rounds of its own). Returns the piece timed, its
    sample times as they lie between two others (:meth:`TimedPiece.on_grid`) and its path
    points there."""
    for round_ in range(rounds + 1):
        grid = timed.on_grid(rate_hz)
        local = np.arange(round(grid.duration * rate_hz)) / rate_hz
        points = timed.piece.evaluate(robot, grid.sigma_at(local))
        ratio = own_excess(points.joints, rate_hz, robot, joint_accel)
        if ratio == 0.0 or round_ == rounds:
            break
        timed = _gentler(robot, timed, ratio, joint_accel)
    return timed, local, points


def _gentler(robot: Robot, timed: TimedPiece, ratio: float, joint_accel: float) -> TimedPiece:
    """A piece timed again with its accelerations scaled down, from the scale it has, by as
    much as its worst sample's ``ratio`` (:func:`limit_ratios`) is over RETIME_TARGET."""
    return time_piece(
        robot,
        timed.piece,
        joint_accel,
        timed.scale * float(np.clip(RETIME_TARGET / ratio, *RETIME_SCALES)),
        timed.base_accel,
        timed.touchdown,
    )


def retime(
    robot: Robot,
    timed: list[TimedPiece],
    rate_hz: int,
    joint_accel: float,
    rounds: int = 10,
    cache: dict[tuple[int, bytes], tuple[TimedPiece, PathPoints]] | None = None,
) -> Samples:
    """Sample the timed pieces; re-time, more gently, any piece whose samples break a limit.

    The time law limits every coordinate on a grid along the path; a path whose derivatives
    change faster than that grid resolves (a leg passing near its HAA singularity, the
    junction of two pieces, a swing's straight rise meeting its curve) can still break a
    limit between grid points. Each round, the pieces whose samples enter a breaking sample's
    differences (its own, and its neighbours' at a junction) are timed again with their
    accelerations scaled down by as much as the worst such sample is over
    (:data:`RETIME_TARGET`), until the samples keep the limits. ``cache``: path points
    already evaluated, as :func:`sample` takes them. A piece already re-timed on its own
    (:func:`retime_own`) keeps its scale and is scaled from there.
    """
    timed = list(timed)
    cache = {} if cache is None else cache
    samples = sample(robot, timed, rate_hz, cache)
    for _ in range(rounds):
        bad = np.flatnonzero(limit_excess(samples, robot, joint_accel))
        if bad.size == 0:
            break
        ratios = limit_ratios(samples, robot, joint_accel)
        worst: dict[int, float] = {}
        last = samples.time.size - 1
        for row in bad.tolist():
            for k in samples.piece_index[max(row - 1, 0) : min(row + 1, last) + 1]:
                if k >= 0:
                    worst[int(k)] = max(worst.get(int(k), 0.0), float(ratios[row]))
        kept = [t for t in timed if t.duration > 0.0] or timed[:1]
        for k, ratio in worst.items():
            original = timed.index(kept[k])
            timed[original] = _gentler(robot, timed[original], ratio, joint_accel)
        samples = sample(robot, timed, rate_hz, cache)
    return samples


__all__ = [
    "ACCEL_SAFETY",
    "BASE_ACCEL",
    "BASE_SPEED",
    "BODY_ACCEL_FLOOR",
    "REST_HOLD",
    "RETIME_SCALES",
    "RETIME_TARGET",
    "SPEED_SAFETY",
    "TOUCHDOWN_ACCEL",
    "TOUCHDOWN_REACH",
    "Samples",
    "TimedPiece",
    "body_accel",
    "limit_excess",
    "limit_ratios",
    "optimal_duration",
    "own_excess",
    "retime",
    "retime_own",
    "sample",
    "time_piece",
]
