"""mission → Mission → Terrain → Plan → pieces → Trajectory → check (DESIGN §1).

:func:`compile_mission` is what ``quadc compile`` runs. A mission beyond the robot's reach
fails early with the segment named (:mod:`quadc.capability`); otherwise the planner's actions
are carried out by the gaits, the pieces are timed and sampled, and the result is checked with
the same checker as ``quadc check``. The caller decides what to do with a table that fails.
"""

from __future__ import annotations

import collections
import functools
import weakref
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from quadc import __version__
from quadc.capability import check_capability
from quadc.check import CHECKS, WITHOUT_PER_SAMPLE, CheckReport, per_sample
from quadc.check import report as check_report
from quadc.check.context import CheckContext, join_rows, take_rows
from quadc.configurations import Configuration, standard_posture
from quadc.gaits.builder import GaitBuilder, GaitError
from quadc.gaits.climbing import body_pose
from quadc.gaits.crawling import crawl_to
from quadc.gaits.motion import PathPoints, Piece, Stance
from quadc.gaits.transitions import (
    from_sprawling,
    resting_pose,
    switch_configuration,
    switch_knees,
    to_sprawling,
)
from quadc.gaits.walking import walk_to
from quadc.io.background import Encoding, Stream
from quadc.mission import Flat, Mission, load_mission
from quadc.planner import Plan, make_plan, segment_configuration, switch_for, walk_params
from quadc.robot import LEGS, Robot, pitch_quat
from quadc.terrain import Terrain
from quadc.timing import Samples, TimedPiece, body_accel, retime, retime_own, time_piece
from quadc.trajectory import TableMeta, Trajectory


@dataclass(frozen=True)
class Compiled:
    """A compiled mission.

    Attributes:
        mission, terrain, robot, plan: the inputs and the plan.
        samples: the sampled motion, with its pieces and the joint-speed bound.
        trajectory: the table.
        report: the checker's verdict on it.
        events: (body x, what) of the plan's switches, in order.
        files: the files :func:`compile_mission`'s encoders are making of the table.
    """

    mission: Mission
    terrain: Terrain
    robot: Robot
    plan: Plan
    samples: Samples
    trajectory: Trajectory
    report: CheckReport
    events: tuple[tuple[float, str], ...]
    files: Encoded = field(default_factory=lambda: Encoded({}), compare=False, repr=False)

    @property
    def duration(self) -> float:
        return float(self.trajectory.time[-1])

    @property
    def speed_bound_ratio(self) -> float:
        """Duration over the pure joint-speed bound of the same sampled path [-]."""
        return self.duration / self.samples.bound if self.samples.bound > 0 else 1.0


#: What makes a file of a table, of the table and the robot: its bytes, or what it returns
#: once it has written them itself (``quadc compile``'s write their staged files, in the
#: processes that encode them, and return the length). Its result must pickle.
Encoder = Callable[[Trajectory, Robot], Any]


class Encoded:
    """Files of a compiled table being made (:func:`compile_mission`'s ``encoders``): take
    them with :meth:`result` once the table has passed its check, or :meth:`cancel` them.

    ``made`` maps a file's name to a function that returns its encoder's result (its bytes,
    see :data:`Encoder`): at once if it was encoded elsewhere meanwhile (an
    :class:`~quadc.io.background.Encoding`), else by encoding it now. ``cancels`` stop that
    work.
    """

    def __init__(
        self,
        made: Mapping[str, Callable[[], Any]],
        cancels: tuple[Callable[[], None], ...] = (),
    ) -> None:
        self._made = dict(made)
        self._cancels = cancels
        self._cancelled = False
        # Files nobody takes are stopped when their handle goes: a process encoding one
        # would otherwise wait to hand it over for as long as the program runs.
        weakref.finalize(self, _cancel_all, cancels)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._made)

    def result(self) -> dict[str, Any]:
        """Each encoder's result (a file's bytes), in the encoders' order.

        Raises:
            whatever an encoder raised; RuntimeError if a process encoding one died.
        """
        if self._cancelled:
            raise RuntimeError("these files were cancelled")
        try:
            return {name: make() for name, make in self._made.items()}
        finally:
            self.cancel()

    def cancel(self) -> None:
        """Stop what is still being made; nothing of it is left running."""
        self._cancelled = True
        _cancel_all(self._cancels)


def _cancel_all(cancels: tuple[Callable[[], None], ...]) -> None:
    for cancel in cancels:
        cancel()


def _taken(encoding: Encoding, name: str) -> Any:
    return encoding.result()[name]


def initial_stance(robot: Robot, terrain: Terrain, mission: Mission) -> Stance:
    """The robot at its start: the standard posture of the start configuration on the terrain."""
    config = mission.start.configuration
    x = mission.start.x
    posture = standard_posture(robot, config)
    contacts = np.ones(4, dtype=bool)
    b = GaitBuilder(
        robot,
        terrain,
        Stance(
            np.array([x, 0.0, posture.base_height]),
            0.0,
            posture.feet_in_base,
            posture.knees,
            contacts,
            posture.body_contact,
            config.value,
        ),
        0.0,
    )
    feet = np.array([b.foot_on_ground(leg, x + posture.feet_in_base[leg, 0]) for leg in range(4)])
    if config is Configuration.SPRAWLING:
        base_z, pitch = resting_pose(b, x)
    else:
        base_z, pitch = body_pose(robot, feet)
    stance = Stance(
        np.array([x, 0.0, base_z]),
        pitch,
        feet,
        posture.knees.copy(),
        contacts,
        posture.body_contact,
        config.value,
    )
    stance.solve(robot, context=f"the start at x = {x:g} m")
    return stance


#: Flat ground ahead [m] on which knees walking forward turn backward (see _switch_rule).
LONG_FLAT = 2.5


def _switch_rule(b: GaitBuilder, terrain: Terrain, early_backward: bool = True):
    """Before a foot nears stairs or a slope, bend its knees the way they call for (§III).

    A front foot within a thigh's length of stairs or a slope switches the front legs; the
    hind legs switch with them — the whole robot changes configuration, as in the paper — when
    the ground from the hind feet to there is level and free of edges; otherwise (a doorsill
    still under the hind legs, say) they switch when they themselves come near. Knees that an
    obstacle ahead wants backward, and knees forward with LONG_FLAT or more of flat ahead,
    turn as soon as the whole robot stands on the flat (``early``), not at the obstacle, unless
    ``early_backward`` is False.
    """

    def early(target_x: float, lookahead: float) -> Configuration | None:
        """backward_standing once the whole robot stands on the flat before an obstacle that
        asks for it: the replay creeps ahead knees forward (~2 cm per metre) and a little
        behind knees backward, and the flips are far from the obstacle's face. After a slope
        down and 1.5 m of flat, knees forward, the body came to a doorsill 6.5 cm ahead, and
        a knee flipped backward in front of it met the sill's face: the robot fell. So too
        with the knees forward and LONG_FLAT or more of flat ahead, to the next obstacle or
        the goal: after 1 m of a 3° slope down and 9 m of flat, knees forward all the way, the
        body ended 17.9 cm ahead of its plan."""
        ahead = next(
            (p for p in terrain.placed if p.x0 > target_x and not isinstance(p.segment, Flat)),
            None,
        )
        asked = ahead is not None and (
            segment_configuration(ahead.segment) is Configuration.BACKWARD
        )
        end = terrain.goal_x if ahead is None else ahead.x0
        long_flat = bool(np.all(b.stance.knees > 0)) and end - target_x >= LONG_FLAT
        if not (asked or long_flat):
            return None
        start = float(b.stance.feet[:, 0].min()) - lookahead
        under = terrain.segment_at(np.linspace(start, target_x, 65))
        flat = all(k >= 0 and isinstance(terrain.placed[k].segment, Flat) for k in under)
        return Configuration.BACKWARD if flat else None

    def rule(leg: int, target_x: float, where: str) -> None:
        lookahead = b.robot.legs[LEGS[leg]].thigh
        wanted = switch_for(terrain, target_x, lookahead=lookahead)
        if wanted is None and early_backward:
            wanted = early(target_x, lookahead)
        if wanted is None:
            return
        front = LEGS[leg][1] == "F"
        pair = [0, 1] if front else [2, 3]
        knees = b.stance.knees.copy()
        desired = np.array([int(k) for k in wanted.knees])
        knees[pair] = desired[pair]
        if front:
            # A hind knee overhangs up to a thigh's length behind its foot.
            start = float(b.stance.feet[2:, 0].min()) - lookahead
            edges = [e for e in terrain.edges if start < e.x < target_x]
            if not edges:
                knees[[2, 3]] = desired[[2, 3]]
        if not np.array_equal(knees, b.stance.knees):
            switch_knees(b, knees, where)

    return rule


def _slope_under(terrain: Terrain, piece: Piece) -> float:
    """The steepest slope under the piece's feet, at its start or its end [rad]."""
    x = np.concatenate([piece.start.feet[:, 0], piece.end.feet[:, 0]])
    return float(np.abs(terrain.slope_angle(x)).max())


#: Rows of settled pieces whose check quantities :class:`TimeLaw` computes together: enough
#: that the arrays, not the calls, take the time. Each batch costs ~7 ms besides its rows
#: (course, the time law's work in one process, batch sizes alternated: median 2.26 s at
#: 1000 rows, 2.07 s at 2000, 1.98 s at 3000 and at 4000, 2.01 s at 8000); more rows only
#: hold more memory at once.
CHECK_BATCH = 3000
#: Rows pending at which :class:`TimeLaw` computes the quantities of a batch even with more
#: pieces waiting (:meth:`TimeLaw.idle`): what the pending pieces may hold at most.
CHECK_BACKLOG = 4 * CHECK_BATCH


def _meta(mission: Mission, robot: Robot, rate_hz: int) -> TableMeta:
    return TableMeta(
        mission=mission.name,
        robot=robot.name,
        urdf_sha256=robot.urdf_sha256,
        rate_hz=rate_hz,
        quadc_version=__version__,
    )


def _table(
    meta: TableMeta,
    base: np.ndarray,
    pitch: np.ndarray,
    joints: np.ndarray,
    contacts: np.ndarray,
    body: np.ndarray,
    configuration: np.ndarray,
    gait: np.ndarray,
) -> Trajectory:
    """The table of sampled rows."""
    return Trajectory.from_samples(
        meta,
        base_position=base,
        base_quat=pitch_quat(pitch),
        joints=joints,
        contacts=contacts,
        body_contact=body,
        configuration=np.asarray(configuration).astype(str),
        gait=np.asarray(gait).astype(str),
    )


def table_of(samples: Samples, meta: TableMeta) -> Trajectory:
    """The table of sampled motion."""
    return _table(
        meta,
        samples.base,
        samples.pitch,
        samples.joints,
        samples.contacts,
        samples.body_contact,
        samples.configuration,
        samples.gait,
    )


class TimeLaw:
    """The time law of the planner's pieces, fed as the builder settles them
    (:meth:`GaitBuilder.settle`), so that ``quadc compile`` can do it in another process
    meanwhile (:class:`~quadc.io.background.Stream`): each piece is timed as it comes, and
    evaluated at the samples it will have (:func:`~quadc.timing.sample`); :meth:`finish`
    samples the table and re-times what breaks a limit (:func:`~quadc.timing.retime`).

    On a slope a foot comes down gently (timing.TOUCHDOWN_ACCEL), and the body accelerates
    less (:func:`~quadc.timing.body_accel`).

    With ``checks``, the checks' costliest per-sample quantities (:data:`quadc.check.
    PER_SAMPLE`) are computed too, CHECK_BATCH rows at a time (:meth:`idle`), and
    :meth:`finish` gives them for the whole table, for the check
    (:func:`~quadc.check.report`); the rows of the first and the last piece (which hold the
    rests) and of any piece timed again are computed at the end.
    """

    def __init__(
        self,
        robot: Robot,
        terrain: Terrain,
        mission: Mission,
        rate_hz: int,
        *,
        checks: bool = False,
    ) -> None:
        self.robot = robot
        self.terrain = terrain
        self.mission = mission
        self.limits = mission.limits
        self.rate_hz = rate_hz
        self.meta = _meta(mission, robot, rate_hz)
        self.checks = checks
        self.timed: list[TimedPiece] = []
        self.points: dict[tuple[int, bytes], tuple[TimedPiece, PathPoints]] = {}
        self._pending: list[tuple[Piece, PathPoints, np.ndarray, np.ndarray]] = []
        #: Per piece (by id): its rows as sampled between two others, and where their
        #: quantities are: the batch (its number in ``_batches``) and its rows in it.
        self._parts: dict[int, tuple[PathPoints, np.ndarray, np.ndarray, int, slice]] = {}
        self._batches: list[dict[str, Any]] = []

    def warm(self) -> None:
        """Load what timing and checking the pieces compiles (the kernels from their cache)
        on the rest at the mission's start: in a :class:`~quadc.io.background.Stream`'s
        child, which calls it as it starts, while the planner plans (see
        :func:`compile_mission`)."""
        if not self.checks:
            return
        stance = initial_stance(self.robot, self.terrain, self.mission)
        joints = stance.solve(self.robot)
        rest = PathPoints(
            np.array([stance.base]),
            np.array([stance.pitch]),
            np.array([joints]),
            stance.contacts[None],
            np.array([stance.body_contact]),
        )
        label = np.array([stance.configuration], dtype=object)
        self._quantities([(rest, label, np.array(["stand"], dtype=object))])

    def add(self, piece: Piece) -> None:
        slope = _slope_under(self.terrain, piece)
        timed = time_piece(
            self.robot,
            piece,
            self.limits.joint_accel,
            base_accel=body_accel(self.limits.friction, slope),
            touchdown=slope > 0.0,
        )
        if timed.duration <= 0.0:
            self.timed.append(timed)
            return
        # Its samples where it lies between two others (the first and the last piece also
        # have a rest hold; they are sampled again), re-timed where they break a limit.
        timed, local, points = retime_own(self.robot, timed, self.rate_hz, self.limits.joint_accel)
        self.timed.append(timed)
        self.points[(id(timed), local.tobytes())] = timed, points
        if self.checks:
            # The labels sample() gives these rows: the piece's, all along.
            configuration = np.full(local.size, piece.configuration, dtype=object)
            gait = np.full(local.size, piece.gait, dtype=object)
            self._pending.append((piece, points, configuration, gait))
            if self._pending_rows() >= CHECK_BACKLOG:
                self._check_pending(CHECK_BATCH)

    def _pending_rows(self) -> int:
        return sum(p[1].joints.shape[0] for p in self._pending)

    def idle(self) -> bool:
        """Called between pieces when no other is waiting (a :class:`~quadc.io.background.
        Stream`'s child does): the quantities of the first CHECK_BATCH pending rows, if
        there are so many; returns whether it worked them out. While pieces wait, they are
        timed first, and a batch under way is never more than CHECK_BATCH rows: at the
        build's end the samples are known, and handed over, sooner (:meth:`finish`), and the
        quantities of the last pieces are worked out while the files are encoded from them."""
        if self._pending_rows() < CHECK_BATCH:
            return False
        self._check_pending(CHECK_BATCH)
        return True

    def _quantities(self, rows: list[tuple[PathPoints, np.ndarray, np.ndarray]]) -> dict[str, Any]:
        """The checks' per-sample quantities of rows (each sample's are its own, so any rows
        may be put together)."""
        base, pitch, joints, contacts, body = (
            np.concatenate([getattr(p, name) for p, _, _ in rows])
            for name in ("base", "pitch", "joints", "contacts", "body_contact")
        )
        if joints.shape[0] == 1:  # a table has two samples at least: the one twice
            twice = self._quantities(rows * 2)
            return {name: take_rows(value, slice(0, 1)) for name, value in twice.items()}
        table = _table(
            self.meta,
            base,
            pitch,
            joints,
            contacts,
            body,
            np.concatenate([c for _, c, _ in rows]),
            np.concatenate([g for _, _, g in rows]),
        )
        return per_sample(CheckContext(table, self.terrain, self.robot, self.limits))

    def _check_pending(self, rows: int | None = None) -> None:
        """The quantities of the pending pieces, as one batch: all of them, or the first
        that hold ``rows`` rows (at least one piece)."""
        if not self._pending:
            return
        count = len(self._pending)
        if rows is not None:
            held = np.cumsum([points.joints.shape[0] for _, points, _, _ in self._pending])
            count = min(int(np.searchsorted(held, rows)) + 1, count)
        taken, self._pending = self._pending[:count], self._pending[count:]
        self._batches.append(self._quantities([(p, c, g) for _, p, c, g in taken]))
        batch, start = len(self._batches) - 1, 0
        for piece, points, configuration, gait in taken:
            there = slice(start, start + points.joints.shape[0])
            self._parts[id(piece)] = points, configuration, gait, batch, there
            start = there.stop

    def finish(
        self, hand_over: Callable[[Samples], None] | None = None
    ) -> tuple[Samples, dict[str, Any]]:
        """The samples, and with ``checks`` the per-sample quantities of their table.
        ``hand_over`` is given the samples as soon as they are known, before the quantities
        of the pieces still to do (:meth:`~quadc.io.background.Stream.head`)."""
        samples = retime(
            self.robot, self.timed, self.rate_hz, self.limits.joint_accel, cache=self.points
        )
        if hand_over is not None:
            hand_over(samples)
        if not self.checks:
            return samples, {}
        self._check_pending()
        # The path points the samples were taken from, by piece, where a piece lies in the
        # table once: those are its batch's rows if they are the points it was added with.
        count = collections.Counter(id(timed.piece) for timed in samples.pieces)
        taken = {
            id(timed.piece): points
            for timed, points in self.points.values()
            if count[id(timed.piece)] == 1
        }
        # Each piece's quantities: the rows of its batch (a run of pieces that lie in the
        # table as in their batch takes its rows at once), or computed again.
        parts: list[dict[str, Any] | tuple[int, slice]] = []
        for timed, rows in zip(samples.pieces, samples.piece_rows(), strict=True):
            mine = PathPoints(
                samples.base[rows],
                samples.pitch[rows],
                samples.joints[rows],
                samples.contacts[rows],
                samples.body_contact[rows],
            )
            known = self._parts.get(id(timed.piece))
            if known is not None and _same_rows(
                known,
                mine,
                samples.configuration[rows],
                samples.gait[rows],
                sampled_from=taken.get(id(timed.piece)),
            ):
                batch, there = known[3], known[4]
                last = parts[-1] if parts else None
                if isinstance(last, tuple) and last[0] == batch and last[1].stop == there.start:
                    parts[-1] = batch, slice(last[1].start, there.stop)
                else:
                    parts.append((batch, there))
            else:  # the first or last piece, or timed again
                parts.append(
                    self._quantities([(mine, samples.configuration[rows], samples.gait[rows])])
                )
        values = [
            {name: take_rows(v, p[1]) for name, v in self._batches[p[0]].items()}
            if isinstance(p, tuple)
            else p
            for p in parts
        ]
        given = {name: join_rows([v[name] for v in values]) for name in values[0]}
        # What was kept to make them is let go.
        self.points.clear()
        self._parts.clear()
        self._batches.clear()
        return samples, given


def _same_rows(
    known: tuple[PathPoints, np.ndarray, np.ndarray, int, slice],
    rows: PathPoints,
    configuration: np.ndarray,
    gait: np.ndarray,
    sampled_from: PathPoints | None = None,
) -> bool:
    """Whether a piece's rows in the table are the ones its batch has (its points and
    labels). ``sampled_from``: the points the table's rows were copied from, if known; the
    same object as the batch's means the same values."""
    points, known_configuration, known_gait = known[:3]
    return (
        (
            sampled_from is points
            or all(
                np.array_equal(getattr(points, name), getattr(rows, name))
                for name in ("base", "pitch", "joints", "contacts", "body_contact")
            )
        )
        and known_configuration.tolist() == configuration.tolist()
        and known_gait.tolist() == gait.tolist()
    )


def build_pieces(
    mission: Mission,
    terrain: Terrain,
    robot: Robot,
    plan: Plan,
    early_backward: bool = True,
    on_settled: Callable[[Piece], object] | None = None,
) -> GaitBuilder:
    """Carry out the plan's actions; the builder holds the pieces. ``early_backward``: see
    :func:`_switch_rule`; ``on_settled``: called with each piece, in order, once no
    backtracking can take it back (:meth:`GaitBuilder.settle`)."""
    b = GaitBuilder(
        robot, terrain, initial_stance(robot, terrain, mission), mission.limits.stability_margin
    )
    b.on_settled = on_settled
    rule = _switch_rule(b, terrain, early_backward)
    for action in plan.actions:
        where = f"x = {b.stance.base[0]:.3f} m"
        if action.kind == "walk":
            walk_to(b, action.x, lambda x: walk_params(terrain, x), before_swing=rule)
        elif action.kind == "switch":
            assert action.configuration is not None  # the planner sets it for switches
            switch_configuration(b, action.configuration, where)
        elif action.kind == "to_sprawling":
            to_sprawling(b, where, action.x, creep=action.creep)
        elif action.kind == "crawl":
            crawl_to(b, action.x)
        elif action.kind == "from_sprawling":
            from_sprawling(b, where)
        b.settle()
    return b


def compile_mission(
    mission: Mission | str | Path,
    *,
    robot: Robot | None = None,
    rate_hz: int | None = None,
    encoders: Mapping[str, Encoder] | None = None,
    fork: bool = False,
) -> Compiled:
    """Compile a mission into a checked table.

    Args:
        encoders: files to make of the table, by name (``quadc compile`` passes its CSV and
            MCAP writers); the result's :attr:`Compiled.files` has them. With ``fork`` each
            is made in a process of its own from the moment the samples are known, while the
            time law's process works out the last of the checks' quantities and the table is
            checked. The caller takes them (:meth:`Encoded.result`) or cancels them.
        fork: time and sample the pieces in a forked process while the planner goes on,
            with the checks' costliest quantities (:class:`TimeLaw`; ``quadc compile`` does,
            on two cores): the same table and verdict, sooner (the statics QP warm-starts
            from its last solve in a process, so its figures can differ by ~1e-11).
            Not for a program whose other threads a fork would leave behind.

    Raises:
        MissionError: the mission file is malformed (exit 2).
        CapabilityError: a segment is beyond the robot's reach (exit 1).
        GaitError: the gaits cannot carry the robot somewhere (exit 1).
    """
    if not isinstance(mission, Mission):
        mission = load_mission(mission)
    robot = robot or Robot(mission.robot)
    terrain = Terrain.from_mission(mission)
    rate = rate_hz or mission.rate_hz
    meta = _meta(mission, robot, rate)
    encoders = dict(encoders or {})

    def time_law() -> Stream:
        return Stream(TimeLaw(robot, terrain, mission, rate, checks=fork), fork=fork, head=True)

    # The time law's process starts before the plan is made: it loads what it compiles
    # (TimeLaw.warm) meanwhile, on the other core.
    law = time_law()
    try:
        check_capability(mission, terrain, robot)
        plan = make_plan(mission, terrain, robot)
        try:
            builder = build_pieces(mission, terrain, robot, plan, True, law.add)
        except GaitError as err:
            # The knees turned backward early change where the feet come to the next
            # obstacle; at the edge of reach (steep stairs after a doorsill) only the other
            # way may fit.
            law.cancel()
            law = time_law()
            try:
                builder = build_pieces(mission, terrain, robot, plan, False, law.add)
            except GaitError:
                raise err from None
    except BaseException:
        law.cancel()
        raise
    made: dict[str, Callable[[], Any]] = {}
    cancels: list[Callable[[], None]] = [law.cancel]
    try:
        # The samples come first, while the time law's process works out the last of the
        # checks' quantities: the files are encoded from them meanwhile.
        samples = law.head()
        trajectory = table_of(samples, meta)
        for name, encoder in encoders.items():
            encode = functools.partial(encoder, trajectory, robot)
            if fork:
                encoding = Encoding({name: encode})
                made[name] = functools.partial(_taken, encoding, name)
                cancels.append(encoding.cancel)
            else:
                made[name] = encode
        files = Encoded(made, tuple(cancels))
        # Meanwhile the checks that need none of the quantities still to come.
        context = CheckContext(trajectory, terrain, robot, mission.limits)
        done = {name: CHECKS[name](context) for name in WITHOUT_PER_SAMPLE}
        resampled, given = law.result()
        assert resampled is samples  # handed over once: the result stands for it
        context.give(given)
        report = check_report(context, done=done)
    except BaseException:  # Ctrl-C, a failed fork, an error: nothing of it is left running
        _cancel_all(tuple(cancels))
        raise
    if not report.ok:
        files.cancel()
    return Compiled(
        mission, terrain, robot, plan, samples, trajectory, report, tuple(builder.events), files
    )


__all__ = [
    "Compiled",
    "Encoded",
    "Encoder",
    "TimeLaw",
    "build_pieces",
    "compile_mission",
    "initial_stance",
    "table_of",
]
