"""Motion pieces: the geometric paths the gaits are made of.

A gait is a sequence of :class:`Piece` objects, each a path from one :class:`Stance` to the
next, parametrised by σ ∈ [0, 1] and evaluated *exactly* at any σ (inverse kinematics at every
point, never interpolation of joint angles over a stance), so that a planted foot does not
drift by a micrometre however the path is timed. Three kinds:

* :class:`BodyMove` — the loaded feet stay where they are; the body moves in a straight line
  in position and pitch (body shifts, Rules 1 and 2, lowering onto the wheels).
* :class:`FeetMove` — the body stays; some feet travel along lift–carry–lower curves that
  clear the terrain (leg swings, the crawling gait's feet).
* :class:`JointMove` — some legs' joints move linearly in joint space while the body and the
  other feet stay (the knee flip of Eq. (1), which no Cartesian path can describe).

Pieces are timed later (:mod:`quadc.timing`) rest to rest.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from quadc.ik import _REACH_SLACK, _leg_table, _solve_feet, solve_legs
from quadc.jit import njit
from quadc.robot import (
    LEGS,
    Robot,
    _quat_to_matrix,
    _shank_rotations,
    cross,
    pitch_quat,
    quat_to_matrix,
)
from quadc.terrain import _find


@dataclass(frozen=True)
class Stance:
    """Where the robot is between two pieces (at rest).

    Attributes:
        base: base position in the world (3,) [m].
        pitch: rotation of the base about +y [rad]; positive lowers the nose (REP-103), so a
            body climbing a slope has a negative pitch.
        feet: foot centres in the world (4, 3), LEGS order [m].
        knees: knee directions (4,), +1 forward / -1 backward.
        contacts: loaded feet (4,).
        body_contact: the body rests on its wheels.
        configuration: configuration label (one of the five, or ``switching``).
        gait: gait label of the motion that led here.
        joints: the 12 joint angles [rad], when known exactly (after a joint-space move).
    """

    base: np.ndarray
    pitch: float
    feet: np.ndarray
    knees: np.ndarray
    contacts: np.ndarray
    body_contact: bool
    configuration: str
    gait: str = "stand"
    joints: np.ndarray | None = field(default=None, compare=False)

    def with_(self, **changes: object) -> Stance:
        """A copy with fields replaced (joints are recomputed unless given)."""
        if "joints" not in changes:
            changes["joints"] = None
        return replace(self, **changes)  # type: ignore[arg-type]

    @property
    def quat(self) -> np.ndarray:
        return pitch_quat(np.array([self.pitch]))[0]

    def feet_in_base(self) -> np.ndarray:
        rot = quat_to_matrix(self.quat[None])[0]
        return (self.feet - self.base) @ rot

    def solve(self, robot: Robot, context: str = "") -> np.ndarray:
        """The joint angles of this stance (12,)."""
        if self.joints is not None:
            return self.joints
        return solve_legs(robot, self.feet_in_base(), self.knees, context=context)[0]


@dataclass(frozen=True)
class PathPoints:
    """A piece evaluated at M values of σ.

    Attributes:
        base: (M, 3) [m]; pitch: (M,) [rad]; joints: (M, 12) [rad];
        contacts: (M, 4) loaded feet; body_contact: (M,).
    """

    base: np.ndarray
    pitch: np.ndarray
    joints: np.ndarray
    contacts: np.ndarray
    body_contact: np.ndarray


class Piece:
    """A path from ``start`` to ``end`` (both at rest), evaluated exactly at any σ.

    Subclasses implement ``_evaluate``; :meth:`evaluate` remembers the answers for the few
    small σ grids the planner asks for again and again (balance, reach, clearance).
    """

    start: Stance
    end: Stance
    gait: str
    configuration: str
    #: Feet that travel during the piece (unloaded in between).
    moving: np.ndarray = np.zeros(4, dtype=bool)

    #: What pieces remember of the planner's questions (:meth:`evaluate`, :meth:`flags`, the
    #: builder's kinematics): not pickled, since another process asks its own.
    _MEMOS = ("_memo", "_flags_memo", "_kinematics")

    def __getstate__(self) -> dict[str, object]:
        return {k: v for k, v in self.__dict__.items() if k not in self._MEMOS}

    def evaluate(self, robot: Robot, sigma: np.ndarray) -> PathPoints:
        sigma = np.asarray(sigma, dtype=float)
        if sigma.shape[0] > _MEMO_POINTS:
            return self._evaluate(robot, sigma)
        memo = self.__dict__.setdefault("_memo", {})
        key = (id(robot), sigma.tobytes())
        if key not in memo:
            memo[key] = self._evaluate(robot, sigma)
        return memo[key]

    def _evaluate(self, robot: Robot, sigma: np.ndarray) -> PathPoints:  # pragma: no cover
        raise NotImplementedError

    def body_path(self, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Base position (M, 3) and pitch (M,) at σ, without the legs: the body stays where
        it starts unless the piece moves it."""
        m = np.asarray(sigma).shape[0]
        return np.tile(self.start.base, (m, 1)), np.full(m, self.start.pitch)

    def flags(self, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Loaded feet (M, 4) and body resting (M,) at σ: a moving foot is loaded only at the
        ends where it touches (σ = 0, 1); the body rests in between only if it rests at both.

        Remembered, read-only, for the small σ grids the planner asks for again and again.
        """
        if sigma.shape[0] > _MEMO_POINTS:
            return self._flags(sigma)
        memo = self.__dict__.setdefault("_flags_memo", {})
        key = sigma.tobytes()
        if key not in memo:
            contacts, body = self._flags(sigma)
            contacts.flags.writeable = False
            body.flags.writeable = False
            memo[key] = contacts, body
        return memo[key]

    def _flags(self, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        moving = self.moving
        m = sigma.shape[0]
        contacts = np.tile(self.start.contacts & ~moving, (m, 1))
        at_start = sigma <= 0.0
        at_end = sigma >= 1.0
        contacts[at_start] |= self.start.contacts & moving
        contacts[at_end] |= self.end.contacts & moving
        body = np.full(m, self.start.body_contact and self.end.body_contact)
        body[at_start] = self.start.body_contact
        body[at_end] = self.end.body_contact
        return contacts, body


#: Grids up to this many points are remembered by :meth:`Piece.evaluate`.
_MEMO_POINTS = 80


def _smooth(sigma: np.ndarray) -> np.ndarray:
    """σ itself: pieces are straight in their own coordinates and timed rest to rest later."""
    return np.asarray(sigma, dtype=float)


#: σ samples on which a BodyMove integrates its feet's rolling (each step a fraction of a degree).
_ROLL_GRID = np.linspace(0.0, 1.0, 129)


class SurfaceNormals:
    """The support surface's unit normals in the x–z plane, one per piece of the profile.

    Piece k starts at ``starts[k]`` (sorted) and has the normal ``normals[k]`` (a slope's
    tilt, else straight up); x belongs to the last piece starting at or before it, the
    terrain's own rule (:meth:`~quadc.terrain.Terrain.slope_angle`). NaN gives NaN.

    Args:
        starts: where the pieces start (P,) [m].
        gradients: their slopes dz/dx (P,) [-].
    """

    def __init__(self, starts: np.ndarray, gradients: np.ndarray) -> None:
        self.starts = np.ascontiguousarray(starts, dtype=float)
        angle = np.arctan(np.asarray(gradients, dtype=float))
        self.normals = np.stack([-np.sin(angle), np.zeros_like(angle), np.cos(angle)], axis=-1)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Normals (..., 3) under foot centres at x (...)."""
        x = np.asarray(x, dtype=float)
        index = np.searchsorted(self.starts, x, side="right") - 1
        out = self.normals[np.minimum(np.maximum(index, 0), self.starts.size - 1)]
        out[np.isnan(x)] = (np.nan, 0.0, np.nan)
        return out


@njit(cache=True)
def _piece_normal(starts: np.ndarray, normals: np.ndarray, x: float) -> np.ndarray:
    """:class:`SurfaceNormals` at one x (not NaN): the terrain's own piece search."""
    return normals[_find(starts, x, True)]


@njit(cache=True)
def _roll_over_kinks(
    feet0: np.ndarray,
    rolling: np.ndarray,
    steps: np.ndarray,
    starts: np.ndarray,
    normals: np.ndarray,
) -> np.ndarray:
    """:meth:`BodyMove._over_kinks`'s loop, compiled: feet (G, 4, 3) rolled by ``steps``
    (G-1, 4, 3) [rad] each by ``rolling`` (4,) [m], with the normal averaged over each step."""
    feet = np.empty((steps.shape[0] + 1, 4, 3))
    feet[0] = feet0
    normal = np.empty((4, 3))
    for leg in range(4):
        normal[leg] = _piece_normal(starts, normals, feet0[leg, 0])
    for k in range(1, steps.shape[0] + 1):
        for leg in range(4):
            w = steps[k - 1, leg]
            n = normal[leg]
            r = rolling[leg]
            guess_x = feet[k - 1, leg, 0] + r * (w[1] * n[2] - w[2] * n[1])
            after = _piece_normal(starts, normals, guess_x)
            m0 = 0.5 * (n[0] + after[0])
            m1 = 0.5 * (n[1] + after[1])
            m2 = 0.5 * (n[2] + after[2])
            feet[k, leg, 0] = feet[k - 1, leg, 0] + r * (w[1] * m2 - w[2] * m1)
            feet[k, leg, 1] = feet[k - 1, leg, 1] + r * (w[2] * m0 - w[0] * m2)
            feet[k, leg, 2] = feet[k - 1, leg, 2] + r * (w[0] * m1 - w[1] * m0)
            normal[leg] = _piece_normal(starts, normals, feet[k, leg, 0])
    return feet


@njit(cache=True)
def _roll_turns(
    sigma: np.ndarray,
    base: tuple[np.ndarray, np.ndarray],
    pitch: tuple[float, float],
    feet0: np.ndarray,
    knees: np.ndarray,
    rolling: np.ndarray,
    normals: np.ndarray,
    legs: np.ndarray,
    slack: float,
    chain: tuple[np.ndarray, np.ndarray, np.ndarray],
    iterations: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:meth:`BodyMove._turns`'s fixed point, compiled: the body from ``base[0]`` and
    ``pitch[0]`` to ``base[1]``, ``pitch[1]`` at ``sigma`` (G,), the feet ``feet0`` (4, 3)
    rolled by ``rolling`` (4,) [m] on ``normals`` (4, 3). Returns the turns (G, 4, 3), the
    last pass's steps (G-1, 4, 3) and, where the IK refused a target, the feet in the base
    frame it was given (G, 4, 3), for :func:`~quadc.ik.solve_legs` to report (else empty)."""
    g = sigma.size
    body = np.empty((g, 3))
    quat = np.zeros((g, 4))
    for k in range(g):
        for r in range(3):
            body[k, r] = base[0][r] + sigma[k] * (base[1][r] - base[0][r])
        half = 0.5 * (pitch[0] + sigma[k] * (pitch[1] - pitch[0]))
        quat[k, 1] = math.sin(half)
        quat[k, 3] = math.cos(half)
    rot = _quat_to_matrix(quat)
    knee_rows = np.empty((g, 4))
    for k in range(g):
        knee_rows[k] = knees
    feet = np.empty((g, 4, 3))
    for k in range(g):
        feet[k] = feet0
    turn = np.zeros((g, 4, 3))
    steps = np.zeros((g - 1, 4, 3))
    in_base = np.empty((g, 4, 3))
    m = np.empty((3, 3))
    for _ in range(iterations):
        for k in range(g):
            for leg in range(4):
                for i in range(3):
                    in_base[k, leg, i] = (
                        rot[k, 0, i] * (feet[k, leg, 0] - body[k, 0])
                        + rot[k, 1, i] * (feet[k, leg, 1] - body[k, 1])
                        + rot[k, 2, i] * (feet[k, leg, 2] - body[k, 2])
                    )
        joints, bad = _solve_feet(in_base, knee_rows, legs, slack)
        if bad.any():
            return turn, steps, in_base
        rots = _shank_rotations(quat, joints, chain[2])
        for k in range(g - 1):
            for leg in range(4):
                a, b = rots[k + 1, leg], rots[k, leg]
                for i in range(3):
                    for j in range(3):
                        m[i, j] = a[i, 0] * b[j, 0] + a[i, 1] * b[j, 1] + a[i, 2] * b[j, 2]
                w0 = 0.5 * (m[2, 1] - m[1, 2])
                w1 = 0.5 * (m[0, 2] - m[2, 0])
                w2 = 0.5 * (m[1, 0] - m[0, 1])
                sin = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
                cos = 0.5 * (m[0, 0] + m[1, 1] + m[2, 2] - 1.0)
                scale = math.atan2(sin, cos) / sin if sin > 1e-12 else 1.0
                steps[k, leg, 0] = w0 * scale
                steps[k, leg, 1] = w1 * scale
                steps[k, leg, 2] = w2 * scale
        for k in range(1, g):
            for leg in range(4):
                for i in range(3):
                    turn[k, leg, i] = turn[k - 1, leg, i] + steps[k - 1, leg, i]
        for k in range(g):
            for leg in range(4):
                t0, t1, t2 = turn[k, leg, 0], turn[k, leg, 1], turn[k, leg, 2]
                n0, n1, n2 = normals[leg, 0], normals[leg, 1], normals[leg, 2]
                r = rolling[leg]
                feet[k, leg, 0] = feet0[leg, 0] + r * (t1 * n2 - t2 * n1)
                feet[k, leg, 1] = feet0[leg, 1] + r * (t2 * n0 - t0 * n2)
                feet[k, leg, 2] = feet0[leg, 2] + r * (t0 * n1 - t1 * n0)
    return turn, steps, np.empty((0, 4, 3))


class BodyMove(Piece):
    """The body moves in a straight line (position and pitch); the loaded feet roll.

    A foot is a sphere fixed to its shank (DESIGN §2): planted, it cannot slide, so as the
    shank turns by a rotation vector Δθ the sphere *rolls* and its centre moves by
    r (Δθ × n) along the surface of normal n — about 5 mm for a 0.1 m body shift. The centres
    of the loaded feet follow that; a foot in the air stays where it is.

    Args:
        start: the stance before.
        base: the base position after [m].
        pitch: the pitch after [rad].
        gait: gait label.
        robot: the robot (for the rolling feet).
        normals: surface normals under the feet (4, 3).
        normal_at: the surface normals under foot centres, where a rolling foot may cross a
            slope's kink (a slope meeting a flat or another slope); None: the normals above
            hold all along.
        configuration: configuration label while moving.
        body_contact: whether the body rests on its wheels at the end (the start's value is
            kept at σ = 0; in between the body is off its wheels unless both ends rest).
    """

    _ROLL_ITERATIONS = 3  # each pass cuts the error ~20×: 3 leave ~10 µm of a 2.5 cm roll

    def __init__(
        self,
        start: Stance,
        base: np.ndarray,
        pitch: float,
        *,
        gait: str,
        robot: Robot,
        normals: np.ndarray,
        normal_at: SurfaceNormals | None = None,
        configuration: str | None = None,
        body_contact: bool | None = None,
    ) -> None:
        self.start = start
        self.normal_at = normal_at
        self.gait = gait
        self.configuration = configuration or start.configuration
        self.normals = np.asarray(normals, dtype=float)
        self._base_end = np.asarray(base, dtype=float)
        self._pitch_end = float(pitch)
        self._turn_grid: np.ndarray | None = None
        self._path_grid: np.ndarray | None = None
        self.end = start.with_(
            base=self._base_end,
            pitch=self._pitch_end,
            gait=gait,
            body_contact=start.body_contact if body_contact is None else body_contact,
        )
        feet, joints = self._solve(robot, np.array([1.0]))
        self.end = self.end.with_(feet=feet[0], joints=joints[0])

    def body_path(self, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = _smooth(sigma)
        base = self.start.base + np.outer(s, self._base_end - self.start.base)
        pitch = self.start.pitch + s * (self._pitch_end - self.start.pitch)
        return base, pitch

    def _ik(self, robot: Robot, sigma: np.ndarray, feet: np.ndarray) -> np.ndarray:
        base, pitch = self.body_path(sigma)
        rot = quat_to_matrix(pitch_quat(pitch))
        feet_in_base = np.einsum("mji,mkj->mki", rot, feet - base[:, None, :])
        return solve_legs(robot, feet_in_base, self.start.knees, context=self.gait)

    def _turns(self, robot: Robot) -> np.ndarray:
        """The shanks' rolled rotation vectors on :data:`_ROLL_GRID` (G, 4, 3), from σ = 0.

        Rolling is path-dependent when the shank turns about more than one axis (a body
        shift with a pitch change): the contact point moves by the integral of r (ω × n), so
        the turns are summed over small steps, as the slip check sums them, not taken as one
        finite rotation. A fixed point: each pass moves the feet by less than
        r/leg ≈ 1/20 of the last correction.
        """
        if self._turn_grid is None:
            turn, steps, refused = _roll_turns(
                _ROLL_GRID,
                (np.asarray(self.start.base, dtype=float), self._base_end),
                (float(self.start.pitch), self._pitch_end),
                np.ascontiguousarray(self.start.feet, dtype=float),
                np.asarray(self.start.knees, dtype=float),
                self.start.contacts.astype(float) * robot.foot_radius,
                np.ascontiguousarray(self.normals),
                _leg_table(robot),
                _REACH_SLACK,
                robot.chain,
                self._ROLL_ITERATIONS,
            )
            if refused.size:  # the IK refused a target: solve_legs says which, and why
                solve_legs(robot, refused, self.start.knees, context=self.gait)
            self._turn_grid = turn
            self._path_grid = self._over_kinks(robot, steps) if self._near_kink() else None
        return self._turn_grid

    def _near_kink(self) -> bool:
        """Whether a loaded foot may roll across a change of the surface normal."""
        if self.normal_at is None:
            return False
        x = self.start.feet[:, 0][self.start.contacts]
        around = self.normal_at(np.concatenate([x - 0.03, x + 0.03]))
        return not np.allclose(around, around[:1], atol=1e-12, rtol=0.0)

    def _over_kinks(self, robot: Robot, steps: np.ndarray) -> np.ndarray:
        """Foot centres on the grid (G, 4, 3), rolled step by step with the normal under
        each foot as it goes (the average of the normals before and after each step, as
        the slip check takes them)."""
        assert self.normal_at is not None
        rolling = self.start.contacts.astype(float) * robot.foot_radius
        return _roll_over_kinks(
            np.ascontiguousarray(self.start.feet, dtype=float),
            rolling,
            np.ascontiguousarray(steps),
            self.normal_at.starts,
            self.normal_at.normals,
        )

    def _rolled(self, robot: Robot, turn: np.ndarray) -> np.ndarray:
        rolling = self.start.contacts.astype(float)[None, :, None] * robot.foot_radius
        return self.start.feet + rolling * cross(turn, self.normals[None])

    def _solve(self, robot: Robot, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rolled foot centres (M, 4, 3) and joints (M, 12) along the move: the turns of
        :meth:`_turns`, interpolated in σ."""
        grid = self._turns(robot)
        if self._path_grid is not None:  # over a kink: the rolled path itself
            grid = self._path_grid
        flat = grid.reshape(grid.shape[0], -1)
        values = np.stack(
            [np.interp(sigma, _ROLL_GRID, flat[:, j]) for j in range(flat.shape[1])], axis=-1
        ).reshape(sigma.size, 4, 3)
        feet = values if self._path_grid is not None else self._rolled(robot, values)
        # The joints are those of the feet returned, so that pieces join exactly.
        return feet, self._ik(robot, sigma, feet)

    def _evaluate(self, robot: Robot, sigma: np.ndarray) -> PathPoints:
        base, pitch = self.body_path(sigma)
        _, joints = self._solve(robot, sigma)
        contacts, body = self.flags(sigma)
        return PathPoints(base, pitch, joints, contacts, body)


def bezier_swing(
    start: np.ndarray, end: np.ndarray, lift: float, land: float, bow: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Control points of a cubic Bézier foot path that leaves and lands vertically.

    Args:
        start: foot centre at lift-off (3,) [m].
        end: foot centre at touch-down (3,) [m].
        lift: height of the first control point above ``start`` [m].
        land: height of the second control point above ``end`` [m].
        bow: sideways offset of both middle control points, away from the course's centre
            line y = 0 (towards the side of ``start``) when positive [m]; the path bows out by
            3/4 of it.
    """
    up = np.array([0.0, 0.0, 1.0])
    if bow == 0.0:
        return start, start + lift * up, end + land * up, end
    side = np.array([0.0, bow if start[1] >= 0.0 else -bow, 0.0])
    return start, start + lift * up + side, end + land * up + side, end


def bezier(points: tuple[np.ndarray, ...], s: np.ndarray) -> np.ndarray:
    """Points (M, 3) of a cubic Bézier curve at parameters s (M,)."""
    p0, p1, p2, p3 = (np.asarray(p, dtype=float) for p in points)
    return _bezier(np.ascontiguousarray(s, dtype=float), p0, p1, p2, p3)


@njit(cache=True)
def _bezier(
    s: np.ndarray, p0: np.ndarray, p1: np.ndarray, p2: np.ndarray, p3: np.ndarray
) -> np.ndarray:
    """:func:`bezier`, compiled: the NumPy expression (1 - s)³ p0 + 3 (1 - s)² s p1 +
    3 (1 - s) s² p2 + s³ p3, operation for operation, the cubes by the C library's ``pow``.
    That is NumPy's own power on most CPUs, so the points are NumPy's bit for bit there;
    where NumPy takes its powers from SVML (AVX-512) they may differ in the last bit."""
    out = np.empty((s.size, 3))
    for k in range(s.size):
        u = 1.0 - s[k]
        a = math.pow(u, 3.0)
        b = 3.0 * (u * u) * s[k]
        c = 3.0 * u * (s[k] * s[k])
        d = math.pow(s[k], 3.0)
        for r in range(3):
            out[k, r] = a * p0[r] + b * p1[r] + c * p2[r] + d * p3[r]
    return out


@dataclass(frozen=True)
class SwingCurve:
    """A foot's swing path at s ∈ [0, 1]: up by ``rise`` [m] (straight, or moving away from
    where it goes by ``retreat``), then the cubic Bézier of ``points`` (whose first point is
    the top of that rise), then straight down by ``drop`` [m] (the Bézier's last point is
    that high above the landing).

    A retreating rise is a cubic Bézier that leaves back and up at 45° and arrives at its top
    vertically, ``retreat`` behind the start: a foot lifting off against the face it climbs
    (a replay that crept ahead of its plan) comes away from the face at once, and rises clear
    of it.

    The rise and the drop take the shares of s that make the foot's speed along the path the
    same on both sides of each join (both parts are vertical there; the Bézier leaves at
    3 |P1 − P0| and arrives at 3 |P3 − P2|, the rise and the drop move ``rise`` and ``drop``
    per unit of their own parameters), so the path is C¹ in s and a time law along it keeps
    the joint velocities continuous.
    """

    points: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    rise: float = 0.0
    #: Horizontal offset (3,) of the rise's top from the start [m]; None: straight up.
    retreat: np.ndarray | None = None
    drop: float = 0.0

    def at(self, s: np.ndarray) -> np.ndarray:
        """Points (M, 3) of the path at s (M,)."""
        if self.rise <= 0.0 and self.drop <= 0.0:
            return bezier(self.points, s)
        p0, p1, p2, p3 = self.points
        # The rise ends at a and the drop starts at b: with A = 3 |P1 - P0| and C = 3 |P3 - P2|
        # the shares are rise : 1 : drop as rise / A : 1 : drop / C.
        leave, arrive = (3.0 * float(np.linalg.norm(q)) for q in (p1 - p0, p3 - p2))
        a = self.rise / (self.rise + leave + self.drop * leave / arrive) if self.rise > 0.0 else 0.0
        b = 1.0 - (
            self.drop / (self.drop + arrive + self.rise * arrive / leave)
            if self.drop > 0.0
            else 0.0
        )
        up, down = s < a, s > b
        mid = ~(up | down)
        out = np.empty((s.shape[0], 3))
        if up.any():
            if self.retreat is not None:
                out[up] = bezier(self._rising(), s[up] / a)
            else:
                out[up] = p0 + np.outer(s[up] / a - 1.0, [0.0, 0.0, self.rise])
        out[mid] = bezier(self.points, (s[mid] - a) / (b - a))
        if down.any():
            out[down] = p3 - np.outer((s[down] - b) / (1.0 - b), [0.0, 0.0, self.drop])
        return out

    def _rising(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Control points of the retreating rise: back and up at 45° from the start, then
        vertical into the top of the rise at ``rise`` per unit of its parameter."""
        assert self.retreat is not None
        top = self.points[0]
        third = np.array([0.0, 0.0, self.rise / 3.0])
        start = top - 3.0 * third - self.retreat
        back = float(np.linalg.norm(self.retreat))
        lean = np.array([0.0, 0.0, min(back, self.rise / 3.0)])
        return start, start + self.retreat + lean, top - third, top


def swing_curve(
    start: np.ndarray,
    end: np.ndarray,
    lift: float,
    land: float,
    bow: float = 0.0,
    rise: float = 0.0,
    back: float = 0.0,
    drop: float = 0.0,
) -> SwingCurve:
    """The swing from ``start`` to ``end``: :func:`bezier_swing`'s curve, or with ``rise`` > 0 a
    rise of that height first (straight up, or ``back`` away from ``end`` horizontally, see
    :class:`SwingCurve`) and the curve from its top, whose first control point stays ``lift``
    above ``start``, and at least 2 cm above the top of the rise; with ``drop`` > 0 the curve
    ends that high above ``end``, its last control point ``land`` above ``end`` and at least
    2 cm above the top of the drop, and the foot comes straight down from there."""
    if rise <= 0.0 and drop <= 0.0:
        return SwingCurve(bezier_swing(start, end, lift, land, bow))
    up = np.array([0.0, 0.0, 1.0])
    top = start + rise * up
    retreat = None
    if rise > 0.0 and back > 0.0:
        ahead = np.array([end[0] - start[0], end[1] - start[1], 0.0])
        retreat = -back * ahead / max(float(np.linalg.norm(ahead)), 1e-12)
        top = top + retreat
    above = end + drop * up
    points = bezier_swing(top, above, max(lift - rise, 0.02), max(land - drop, 0.02), bow)
    return SwingCurve(points, rise, retreat, drop)


class FeetMove(Piece):
    """Some feet move along vertical-ended Bézier curves; the body and other feet stay.

    Args:
        start: the stance before.
        moves: leg index → (target foot centre (3,), lift [m], land [m]), and optionally a
            sideways bow [m] (:func:`bezier_swing`), a rise first [m], its retreat [m] and a
            drop last [m] (:func:`swing_curve`).
        gait: gait label.
        configuration: configuration label while moving.
        contacts: loaded feet at the end (default: the moving feet land loaded).
        knees: knee directions for the whole move (default: the start's).
    """

    def __init__(
        self,
        start: Stance,
        moves: Mapping[
            int,
            tuple[np.ndarray, float, float]
            | tuple[np.ndarray, float, float, float]
            | tuple[np.ndarray, float, float, float, float]
            | tuple[np.ndarray, float, float, float, float, float]
            | tuple[np.ndarray, float, float, float, float, float, float],
        ],
        *,
        gait: str,
        configuration: str | None = None,
        contacts: np.ndarray | None = None,
        knees: np.ndarray | None = None,
    ) -> None:
        self.start = start
        self.gait = gait
        self.configuration = configuration or start.configuration
        self.moving = np.zeros(4, dtype=bool)
        self.curves: dict[int, SwingCurve] = {}
        #: leg → (lift, land, bow) as given
        self.shapes: dict[int, tuple[float, float, float]] = {}
        feet = start.feet.copy()
        for leg, (target, lift, land, *shape) in moves.items():
            self.moving[leg] = True
            self.curves[leg] = swing_curve(start.feet[leg], np.asarray(target), lift, land, *shape)
            self.shapes[leg] = (lift, land, shape[0] if shape else 0.0)
            feet[leg] = target
        end_contacts = start.contacts | self.moving if contacts is None else np.asarray(contacts)
        self.knees = start.knees if knees is None else np.asarray(knees)
        self.end = start.with_(feet=feet, contacts=end_contacts, gait=gait, knees=self.knees)

    def foot_paths(self, sigma: np.ndarray) -> np.ndarray:
        """Foot centres in the world (M, 4, 3) along the move."""
        s = _smooth(sigma)
        feet = np.tile(self.start.feet, (s.shape[0], 1, 1))
        for leg, curve in self.curves.items():
            feet[:, leg] = curve.at(s)
        return feet

    def _evaluate(self, robot: Robot, sigma: np.ndarray) -> PathPoints:
        feet = self.foot_paths(sigma)
        rot = quat_to_matrix(self.start.quat[None])[0]
        feet_in_base = (feet - self.start.base) @ rot
        joints = solve_legs(robot, feet_in_base, self.knees, context=self.gait)
        contacts, body = self.flags(sigma)
        return PathPoints(*self.body_path(sigma), joints, contacts, body)


class JointMove(Piece):
    """Some legs move linearly in joint space; the body and the other legs stay.

    Args:
        start: the stance before (its joints are solved if not known).
        joints: the joint angles at the end (12,) [rad].
        end_feet: foot centres at the end (4, 3) [m] (the gait knows them from FK).
        knees: knee directions at the end.
        gait, configuration: labels.
        start_joints: the start's joint angles, when the caller has them.
    """

    def __init__(
        self,
        start: Stance,
        joints: np.ndarray,
        end_feet: np.ndarray,
        knees: np.ndarray,
        *,
        gait: str,
        configuration: str | None = None,
        start_joints: np.ndarray,
        contacts: np.ndarray | None = None,
    ) -> None:
        self.start = start
        self.q0 = np.asarray(start_joints, dtype=float)
        self.q1 = np.asarray(joints, dtype=float)
        self.gait = gait
        self.configuration = configuration or start.configuration
        moved = np.abs(self.q1 - self.q0).reshape(4, 3).max(axis=1) > 0
        self.moving = moved
        self.end = start.with_(
            feet=np.asarray(end_feet, dtype=float),
            knees=np.asarray(knees),
            gait=gait,
            joints=self.q1,
            contacts=start.contacts if contacts is None else np.asarray(contacts),
        )

    def _evaluate(self, robot: Robot, sigma: np.ndarray) -> PathPoints:
        s = _smooth(sigma)
        joints = self.q0 + np.outer(s, self.q1 - self.q0)
        contacts, body = self.flags(sigma)
        return PathPoints(*self.body_path(sigma), joints, contacts, body)


def feet_world(robot: Robot, stance: Stance, joints: np.ndarray) -> np.ndarray:
    """Foot centres in the world (4, 3) of a stance's body pose with the given joints."""
    kin = robot.kinematics(stance.base[None], stance.quat[None], joints[None])
    return kin.feet()[0]


__all__ = [
    "LEGS",
    "BodyMove",
    "FeetMove",
    "JointMove",
    "PathPoints",
    "Piece",
    "Stance",
    "SwingCurve",
    "bezier",
    "bezier_swing",
    "feet_world",
    "swing_curve",
]
