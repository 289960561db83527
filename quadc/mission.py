"""Mission files: YAML text → a validated, frozen :class:`Mission` (DESIGN §3, schema version 1).

A mission describes the course ahead of the robot as segments laid end to end from x = 0
(:mod:`quadc.terrain` turns them into surfaces), where the robot starts, where it stops, the
output rate and the check thresholds it tightens. The file is parsed once, here, into frozen
dataclasses; no later stage sees a raw dict.

The YAML is read node by node (``yaml.compose``) rather than with ``yaml.safe_load`` so that
every value keeps its line and column and every error can point at the offending key (an
unknown or duplicate key), value (a bad value) or item (a missing field: the start of the
mapping that lacks it). The message reads ``FILE:LINE:COL: terrain.3.rise: problem (got
VALUE)``, lines and columns counted from 1, segments counted from 0.

Numbers follow YAML 1.2's core schema rather than PyYAML's YAML 1.1 rules: ``1e3``, ``1E-2``
and ``-2.5e-1`` are floats (YAML 1.1 reads them as strings), while ``.nan``, ``.inf``,
booleans (``true``, ``yes``, ``on``), quoted strings, sexagesimal ``1:30`` and hexadecimal
numbers are refused where a number is wanted. Explicit YAML tags (``!!str 5``) and merge
keys (``<<``) are not part of the schema either.

The schema itself is data: :data:`TOP_LEVEL_FIELDS`, :data:`START_FIELDS`,
:func:`limit_fields` and each segment class's ``FIELDS``. :func:`schema_markdown` renders it
for ``missions/README.md``, and a test fails when the README drifts from it.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, NoReturn

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from quadc.configurations import CONFIGURATION_NAMES, Configuration
from quadc.exceptions import MissionError
from quadc.limits import DEFAULT_THRESHOLDS, MISSION_OVERRIDABLE, Thresholds

#: The one schema version this module reads.
SCHEMA_VERSION = 1
#: Output sample rate [Hz]: default and allowed range (DESIGN §3).
DEFAULT_RATE_HZ = 100
RATE_RANGE_HZ = (10, 1000)
#: Largest length, height, rise or width of one segment [m]: a mission describes a room or a
#: yard, and the bound keeps a typo (``length: 1e6``) from building a course of a million
#: boxes.
MAX_SIZE = 100.0
#: Most steps of one flight of stairs [-].
MAX_STEPS = 1000
#: Smallest stone size [m]; smaller stones are gravel, better described as sand. The bound
#: also caps the number of stones :mod:`quadc.terrain` lays.
MIN_STONE_SIZE = 0.01
#: Largest stone-layout seed (numpy's generators take any non-negative int; 2**63 - 1 keeps
#: the seed a signed 64-bit integer for other tools).
MAX_SEED = 2**63 - 1
#: Allowed characters of a mission name: it is written into a CSV comment line (DESIGN §4).
NAME_PATTERN = re.compile(r"[A-Za-z0-9_.-]+")

_INT = re.compile(r"[-+]?[0-9]+")
_FLOAT = re.compile(r"[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?")
_INF = re.compile(r"[-+]?\.(?:inf|Inf|INF)")
_NAN = re.compile(r"\.(?:nan|NaN|NAN)")
_TAG = "tag:yaml.org,2002:"
_RESOLVER = yaml.resolver.Resolver()


# --- the schema as data ------------------------------------------------------------------
@dataclass(frozen=True)
class FieldSpec:
    """One field of the schema, as documented in ``missions/README.md``.

    Attributes:
        name: the key.
        kind: ``number``, ``integer``, ``string``, ``path``, ``mapping`` or ``list``.
        unit: SI unit, ``deg`` for ``_deg`` fields, ``-`` when dimensionless.
        default: human text of the default, or None when the field is required.
        allowed: human text of the allowed values.
        doc: one line on what the field means.
        check: for numbers and integers, returns what is wrong with a value (None if fine).
    """

    name: str
    kind: str
    unit: str
    default: str | None
    allowed: str
    doc: str
    check: Callable[[Any], str | None] | None = field(default=None, compare=False, repr=False)

    @property
    def required(self) -> bool:
        return self.default is None


def _positive(value: float) -> str | None:
    if value <= 0:
        return "must be positive"
    if value > MAX_SIZE:
        return f"must be at most {MAX_SIZE:g} m"
    return None


def _size(value: float) -> str | None:
    if abs(value) > MAX_SIZE:
        return f"must lie within ±{MAX_SIZE:g} m"
    return None


def _nonzero_size(value: float) -> str | None:
    if value == 0:
        return "must not be zero (negative for stairs down)"
    return _size(value)


def _angle_deg(value: float) -> str | None:
    if not -90.0 < value < 90.0:
        return "must lie strictly between -90 and 90 deg"
    return None


def _steps(value: int) -> str | None:
    if not 1 <= value <= MAX_STEPS:
        return f"must be a whole number from 1 to {MAX_STEPS}"
    return None


def _seed(value: int) -> str | None:
    if not 0 <= value <= MAX_SEED:
        return "must be a whole number from 0 to 2**63 - 1"
    return None


def _stone_size(value: float) -> str | None:
    if value < MIN_STONE_SIZE:
        return f"must be at least {MIN_STONE_SIZE:g} m (smaller stones are sand)"
    return _positive(value)


def _sink(value: float) -> str | None:
    if value < 0:
        return "must not be negative"
    return None


def _rate(value: int) -> str | None:
    low, high = RATE_RANGE_HZ
    if not low <= value <= high:
        return f"must be from {low} to {high} Hz"
    return None


def _schema_version(value: int) -> str | None:
    if value != SCHEMA_VERSION:
        return f"unsupported schema version; this quadc reads schema_version {SCHEMA_VERSION}"
    return None


def _length(doc: str) -> FieldSpec:
    return FieldSpec(
        name="length",
        kind="number",
        unit="m",
        default=None,
        allowed=f"> 0, ≤ {MAX_SIZE:g}",
        doc=doc,
        check=_positive,
    )


#: Top-level keys, in the order the README lists them.
TOP_LEVEL_FIELDS: tuple[FieldSpec, ...] = (
    FieldSpec(
        name="schema_version",
        kind="integer",
        unit="-",
        default=None,
        allowed="1",
        doc="version of this schema",
        check=_schema_version,
    ),
    FieldSpec(
        name="name",
        kind="string",
        unit="-",
        default="the file's stem",
        allowed="`[A-Za-z0-9_.-]+`",
        doc="mission name, written into the tables' comment lines",
    ),
    FieldSpec(
        name="robot",
        kind="path",
        unit="-",
        default="the packaged THU-QUAD II",
        allowed="an existing file",
        doc="URDF of the robot, relative to the mission file's folder",
    ),
    FieldSpec(
        name="rate_hz",
        kind="integer",
        unit="Hz",
        default=str(DEFAULT_RATE_HZ),
        allowed=f"{RATE_RANGE_HZ[0]}..{RATE_RANGE_HZ[1]}",
        doc="output sample rate",
        check=_rate,
    ),
    FieldSpec(
        name="start",
        kind="mapping",
        unit="-",
        default="{x: 0.0, configuration: backward_standing}",
        allowed="see `start`",
        doc="where the robot starts and in which configuration",
    ),
    FieldSpec(
        name="goal_x",
        kind="number",
        unit="m",
        default="end of the last segment",
        allowed="> start.x",
        doc="body centre x where the motion ends",
    ),
    FieldSpec(
        name="limits",
        kind="mapping",
        unit="-",
        default="{}",
        allowed="see `limits`",
        doc="check thresholds this mission tightens",
    ),
    FieldSpec(
        name="terrain",
        kind="list",
        unit="-",
        default=None,
        allowed="a non-empty list of segments",
        doc="the course, laid end to end from x = 0",
    ),
)

_TOP = {spec.name: spec for spec in TOP_LEVEL_FIELDS}

START_FIELDS: tuple[FieldSpec, ...] = (
    FieldSpec(
        name="x",
        kind="number",
        unit="m",
        default="0.0",
        allowed=f"within ±{MAX_SIZE:g}",
        doc="body centre x at the start",
        check=_size,
    ),
    FieldSpec(
        name="configuration",
        kind="string",
        unit="-",
        default=Configuration.BACKWARD.value,
        allowed=", ".join(CONFIGURATION_NAMES),
        doc="first leg configuration (Table II)",
    ),
)

#: Unit and meaning of the thresholds a mission may tighten (quadc.limits documents them).
_LIMIT_DOCS: dict[str, tuple[str, str]] = {
    "stability_margin": ("m", "least distance of the CoM from the support polygon's edge"),
    "friction": ("-", "Coulomb friction coefficient of feet and wheels"),
    "joint_accel": ("rad/s²", "joint acceleration limit"),
}


def limit_fields() -> tuple[FieldSpec, ...]:
    """The ``limits:`` keys: every field of :data:`quadc.limits.MISSION_OVERRIDABLE`."""
    specs = []
    for name, direction in MISSION_OVERRIDABLE.items():
        default = getattr(DEFAULT_THRESHOLDS, name)
        unit, doc = _LIMIT_DOCS.get(name, ("", "see quadc.limits.Thresholds"))
        allowed = f"≥ {default:g}" if direction > 0 else f"> 0, ≤ {default:g}"
        specs.append(
            FieldSpec(
                name=name,
                kind="number",
                unit=unit,
                default=f"{default:g}",
                allowed=allowed,
                doc=doc,
            )
        )
    return tuple(specs)


class _FieldProblem(Exception):
    """A cross-field rule broken inside a segment; the parser adds file, line and column."""

    def __init__(self, name: str, problem: str, at: str = "value") -> None:
        super().__init__(problem)
        self.name = name
        self.problem = problem
        self.at = at  # point at the field's "value", its "key", or the segment ("item")


# --- segments ----------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class Segment:
    """A piece of the course (DESIGN §3); the concrete kinds follow.

    Attributes:
        index: position in ``terrain:``, from 0.
        line: 1-based line of the segment's mapping in the mission file.
        col: 1-based column of it.
        marks: ``(field, line, col)`` of each field given in the file.
    """

    type: ClassVar[str]
    FIELDS: ClassVar[tuple[FieldSpec, ...]]
    DOC: ClassVar[str]

    index: int
    line: int
    col: int
    marks: tuple[tuple[str, int, int], ...] = field(default=(), compare=False, repr=False)

    @property
    def where(self) -> str:
        """The segment's name in messages, e.g. ``terrain.3 (stairs)``."""
        return f"terrain.{self.index} ({self.type})"

    @property
    def extent(self) -> float:
        """Horizontal length the segment occupies along x [m]."""
        raise NotImplementedError

    @property
    def level_change(self) -> float:
        """Level after the segment minus the level before it [m]."""
        return 0.0

    def mark(self, name: str) -> tuple[int, int]:
        """Line and column of field ``name`` (the segment's own when not given) [-]."""
        for key, line, col in self.marks:
            if key == name:
                return line, col
        return self.line, self.col

    @classmethod
    def resolve(cls, values: dict[str, Any]) -> dict[str, Any]:
        """Cross-field rules and derived fields; raises :class:`_FieldProblem`."""
        return values


@dataclass(frozen=True, kw_only=True)
class Flat(Segment):
    """Level ground: surface z0 on [x0, x0 + length].

    Attributes:
        length: along x [m].
    """

    type: ClassVar[str] = "flat"
    DOC: ClassVar[str] = "level ground at the current level"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (_length("along x"),)

    length: float

    @property
    def extent(self) -> float:
        return self.length


@dataclass(frozen=True, kw_only=True)
class Doorsill(Segment):
    """A block across the course: surface z0 + height on [x0, x0 + depth]; level after: z0.

    Attributes:
        height: above the level before it [m].
        depth: along x [m]; a sill narrower than a foot is stepped over, not stood on.
    """

    type: ClassVar[str] = "doorsill"
    DOC: ClassVar[str] = "a block across the course; the level after it is the level before"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (
        FieldSpec(
            name="height",
            kind="number",
            unit="m",
            default=None,
            allowed=f"> 0, ≤ {MAX_SIZE:g}",
            doc="top above the level before it",
            check=_positive,
        ),
        FieldSpec(
            name="depth",
            kind="number",
            unit="m",
            default=None,
            allowed=f"> 0, ≤ {MAX_SIZE:g}",
            doc="along x",
            check=_positive,
        ),
    )

    height: float
    depth: float

    @property
    def extent(self) -> float:
        return self.depth


@dataclass(frozen=True, kw_only=True)
class Stairs(Segment):
    """A flight of stairs: tread i at z0 + (i + 1)·rise on [x0 + i·run, x0 + (i + 1)·run].

    The first riser stands at x0; the level after is z0 + steps·rise.

    Attributes:
        steps: number of risers (and treads) [-].
        rise: height of one riser [m]; negative for stairs down.
        run: depth of one tread along x [m].
    """

    type: ClassVar[str] = "stairs"
    DOC: ClassVar[str] = "a flight of equal steps; the first riser stands at the start"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (
        FieldSpec(
            name="steps",
            kind="integer",
            unit="-",
            default=None,
            allowed=f"1..{MAX_STEPS}",
            doc="number of risers",
            check=_steps,
        ),
        FieldSpec(
            name="rise",
            kind="number",
            unit="m",
            default=None,
            allowed=f"≠ 0, within ±{MAX_SIZE:g}",
            doc="height of one riser; negative: stairs down",
            check=_nonzero_size,
        ),
        FieldSpec(
            name="run",
            kind="number",
            unit="m",
            default=None,
            allowed=f"> 0, ≤ {MAX_SIZE:g}",
            doc="depth of one tread along x",
            check=_positive,
        ),
    )

    steps: int
    rise: float
    run: float

    @property
    def extent(self) -> float:
        return self.steps * self.run

    @property
    def level_change(self) -> float:
        return self.steps * self.rise

    @property
    def angle(self) -> float:
        """Pitch of the line of nosings [rad], negative going down."""
        return math.atan2(self.rise, self.run)


@dataclass(frozen=True, kw_only=True)
class Slope(Segment):
    """An incline: surface linear from z0 to z0 + rise on [x0, x0 + length].

    Given in the file by ``rise`` or by ``angle_deg``, exactly one; both are stored.

    Attributes:
        length: horizontal length along x [m].
        rise: level change over the slope [m], negative downhill.
        angle: inclination [rad], positive uphill in +x.
    """

    type: ClassVar[str] = "slope"
    DOC: ClassVar[str] = "a plane incline; give rise or angle_deg, not both"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (
        _length("horizontal, along x"),
        FieldSpec(
            name="rise",
            kind="number",
            unit="m",
            default="from angle_deg",
            allowed=f"within ±{MAX_SIZE:g}",
            doc="level change over the slope; negative: downhill",
            check=_size,
        ),
        FieldSpec(
            name="angle_deg",
            kind="number",
            unit="deg",
            default="from rise",
            allowed="(-90, 90)",
            doc="inclination, positive uphill",
            check=_angle_deg,
        ),
    )

    length: float
    rise: float
    angle: float

    @property
    def extent(self) -> float:
        return self.length

    @property
    def level_change(self) -> float:
        return self.rise

    @property
    def angle_deg(self) -> float:
        """Inclination [deg], positive uphill."""
        return math.degrees(self.angle)

    @classmethod
    def resolve(cls, values: dict[str, Any]) -> dict[str, Any]:
        length = values["length"]
        if "rise" in values and "angle_deg" in values:
            raise _FieldProblem("angle_deg", "give either rise or angle_deg, not both", "key")
        if "rise" in values:
            rise = values["rise"]
            angle = math.atan2(rise, length)
        elif "angle_deg" in values:
            angle = math.radians(values.pop("angle_deg"))
            rise = length * math.tan(angle)
            if abs(rise) > MAX_SIZE:
                raise _FieldProblem(
                    "angle_deg",
                    f"gives a rise of {rise:.4g} m, beyond ±{MAX_SIZE:g} m",
                )
        else:
            raise _FieldProblem("rise", "missing: give rise [m] or angle_deg [deg]", "item")
        return {"length": length, "rise": rise, "angle": angle}


@dataclass(frozen=True, kw_only=True)
class Gap(Segment):
    """A hole across the course: no surface on [x0, x0 + width], at least 1 m deep.

    Attributes:
        width: along x [m].
    """

    type: ClassVar[str] = "gap"
    DOC: ClassVar[str] = "a hole at least 1 m deep; the level after it is the level before"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (
        FieldSpec(
            name="width",
            kind="number",
            unit="m",
            default=None,
            allowed=f"> 0, ≤ {MAX_SIZE:g}",
            doc="along x",
            check=_positive,
        ),
    )

    width: float

    @property
    def extent(self) -> float:
        return self.width


@dataclass(frozen=True, kw_only=True)
class Sand(Segment):
    """A case of sand: loaded surface z0 + height − sink on [x0, x0 + length]; level after z0.

    Attributes:
        length: of the case along x [m].
        height: of the case's rim (and of the unloaded sand) above the level [m].
        sink: how deep a loaded foot sinks into the sand [m], 0 ≤ sink < height.
    """

    type: ClassVar[str] = "sand"
    DOC: ClassVar[str] = "a case filled with sand to its rim; feet sink in by `sink`"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (
        _length("of the case along x"),
        FieldSpec(
            name="height",
            kind="number",
            unit="m",
            default=None,
            allowed=f"> 0, ≤ {MAX_SIZE:g}",
            doc="rim and unloaded sand above the level",
            check=_positive,
        ),
        FieldSpec(
            name="sink",
            kind="number",
            unit="m",
            default=None,
            allowed="≥ 0, < height",
            doc="depth a loaded foot sinks into the sand",
            check=_sink,
        ),
    )

    length: float
    height: float
    sink: float

    @property
    def extent(self) -> float:
        return self.length

    @classmethod
    def resolve(cls, values: dict[str, Any]) -> dict[str, Any]:
        if values["sink"] >= values["height"]:
            raise _FieldProblem(
                "sink",
                f"must be less than the case height {values['height']:g} m",
            )
        return values


@dataclass(frozen=True, kw_only=True)
class Stones(Segment):
    """A case of floor z0 + height covered by loose stones up to ``stone_size`` high.

    The layout (from ``seed``) is unknown to the robot: the gait must not depend on it.

    Attributes:
        length: of the case along x [m].
        height: of the case floor above the level [m].
        stone_size: largest side and height of a stone [m].
        seed: seed of the stone layout [-].
    """

    type: ClassVar[str] = "stones"
    DOC: ClassVar[str] = "a case covered by loose stones laid at random from `seed`"
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = (
        _length("of the case along x"),
        FieldSpec(
            name="height",
            kind="number",
            unit="m",
            default=None,
            allowed=f"> 0, ≤ {MAX_SIZE:g}",
            doc="case floor above the level",
            check=_positive,
        ),
        FieldSpec(
            name="stone_size",
            kind="number",
            unit="m",
            default=None,
            allowed=f"≥ {MIN_STONE_SIZE:g}, ≤ {MAX_SIZE:g}",
            doc="largest side and height of a stone",
            check=_stone_size,
        ),
        FieldSpec(
            name="seed",
            kind="integer",
            unit="-",
            default="0",
            allowed="0 .. 2^63 − 1",
            doc="seed of the stone layout",
            check=_seed,
        ),
    )

    length: float
    height: float
    stone_size: float
    seed: int = 0

    @property
    def extent(self) -> float:
        return self.length


#: Segment classes by their ``type:``.
SEGMENT_TYPES: dict[str, type[Segment]] = {
    cls.type: cls for cls in (Flat, Doorsill, Stairs, Slope, Gap, Sand, Stones)
}


# --- the mission -------------------------------------------------------------------------
@dataclass(frozen=True)
class Start:
    """Where the robot starts.

    Attributes:
        x: body centre x [m].
        configuration: first leg configuration.
    """

    x: float = 0.0
    configuration: Configuration = Configuration.BACKWARD


@dataclass(frozen=True)
class Mission:
    """A validated mission (DESIGN §3).

    Attributes:
        file: the mission file, as given.
        name: mission name ([A-Za-z0-9_.-]+).
        robot: the robot URDF, resolved against the mission's folder; None: the packaged one.
        rate_hz: output sample rate [Hz].
        start: start position and configuration.
        goal_x: body centre x where the motion ends [m].
        limits: check thresholds, the defaults tightened by the mission.
        terrain: the segments, laid end to end from x = 0.
    """

    file: Path
    name: str
    robot: Path | None
    rate_hz: int
    start: Start
    goal_x: float
    limits: Thresholds
    terrain: tuple[Segment, ...]

    @property
    def end_x(self) -> float:
        """x at the end of the last segment [m]."""
        return _end_x(self.terrain)


def _end_x(terrain: tuple[Segment, ...]) -> float:
    # The same running sum as quadc.terrain's layout, so that both agree to the last bit.
    x = 0.0
    for seg in terrain:
        x += seg.extent
    return x


# --- reading YAML nodes ------------------------------------------------------------------
class _Raw:
    """An offending value shown as its YAML source text."""

    def __init__(self, text: str) -> None:
        self.text = " ".join(text.split()) or "''"

    def __repr__(self) -> str:
        return self.text


class _Reader:
    """Builds values from the node tree of one document, raising MissionError with marks."""

    def __init__(self, file: str | Path, text: str) -> None:
        self.file = file
        self.text = text

    # -- errors -------------------------------------------------------------------------
    def fail(
        self, node: Node, path: str, problem: str, value: Any = MissionError._MISSING
    ) -> NoReturn:
        mark = node.start_mark
        raise MissionError(
            self.file, problem, line=mark.line + 1, col=mark.column + 1, path=path, value=value
        )

    def raw(self, node: Node) -> _Raw:
        return _Raw(self.text[node.start_mark.index : node.end_mark.index])

    def what(self, node: Node) -> str:
        """How a node reads to a user: 'a list', 'a string', 'a boolean', ..."""
        if isinstance(node, SequenceNode):
            return "a list"
        if isinstance(node, MappingNode):
            return "a mapping"
        if isinstance(node, ScalarNode) and node.style is not None:
            return "a string"
        return {
            "bool": "a boolean",
            "null": "empty",
            "str": "a string",
            "timestamp": "a date",
        }.get(node.tag.removeprefix(_TAG), "a number")

    def _check_tag(self, node: Node, path: str) -> None:
        if isinstance(node, ScalarNode):
            implicit = _RESOLVER.resolve(ScalarNode, node.value, (node.style is None, True))
            if node.tag != implicit:
                self.fail(node, path, "YAML tags are not part of the schema", self.raw(node))
        elif node.tag not in (_TAG + "map", _TAG + "seq"):
            self.fail(node, path, "YAML tags are not part of the schema", self.raw(node))

    # -- containers ---------------------------------------------------------------------
    def mapping(self, node: Node, path: str, what: str) -> dict[str, tuple[Node, Node]]:
        """The entries of a mapping node by key, refusing duplicate and non-string keys."""
        self._check_tag(node, path)
        if not isinstance(node, MappingNode):
            self.fail(
                node, path, f"{what} must be a mapping, not {self.what(node)}", self.raw(node)
            )
        entries: dict[str, tuple[Node, Node]] = {}
        for key_node, value_node in node.value:
            sub = f"{path}." if path else ""
            if not isinstance(key_node, ScalarNode) or key_node.tag == _TAG + "null":
                self.fail(key_node, path or "(top level)", "keys must be names", self.raw(key_node))
            key = key_node.value
            if key_node.tag == _TAG + "merge":
                self.fail(key_node, sub + key, "YAML merge keys are not part of the schema")
            if key in entries:
                first = entries[key][0].start_mark
                self.fail(
                    key_node,
                    sub + key,
                    f"duplicate key (first given at {first.line + 1}:{first.column + 1})",
                )
            entries[key] = (key_node, value_node)
        return entries

    def unknown_keys(
        self, entries: dict[str, tuple[Node, Node]], path: str, allowed: list[str], what: str
    ) -> None:
        for key, (key_node, _) in entries.items():
            if key not in allowed:
                hint = difflib.get_close_matches(key, allowed, n=1)
                problem = f"unknown key in {what}; allowed: {', '.join(allowed)}"
                if hint:
                    problem += f" (did you mean {hint[0]}?)"
                self.fail(key_node, f"{path}.{key}" if path else key, problem)

    def missing(
        self, node: Node, path: str, problem: str = "required field is missing"
    ) -> NoReturn:
        self.fail(node, path, problem)

    # -- scalars ------------------------------------------------------------------------
    def number(self, node: Node, path: str, *, integer: bool = False) -> float | int:
        """A finite number (YAML 1.2 core syntax) or, with ``integer``, a whole number."""
        self._check_tag(node, path)
        wanted = "a whole number" if integer else "a number"
        if not isinstance(node, ScalarNode) or node.style is not None:
            self.fail(node, path, f"must be {wanted}, not {self.what(node)}", self.raw(node))
        text = node.value
        if _NAN.fullmatch(text) or _INF.fullmatch(text):
            self.fail(node, path, "must be a finite number", self.raw(node))
        decimal = bool(_INT.fullmatch(text) or _FLOAT.fullmatch(text))
        if not decimal:
            if node.tag in (_TAG + "int", _TAG + "float"):
                problem = "must be a plain decimal number (hex, octal, 1:30 and 1_000 are not)"
            else:
                problem = f"must be {wanted}, not {self.what(node)}"
            self.fail(node, path, problem, self.raw(node))
        if integer:
            if not _INT.fullmatch(text):
                self.fail(node, path, "must be a whole number", self.raw(node))
            try:
                return int(text, 10)
            except ValueError:  # more digits than Python converts
                self.fail(node, path, "is too large", self.raw(node))
        value = float(text)
        if not math.isfinite(value):
            self.fail(node, path, "must be a finite number (it overflows)", self.raw(node))
        return value

    def string(self, node: Node, path: str) -> str:
        """A scalar's text; numbers are taken as text, booleans and empty values are not."""
        self._check_tag(node, path)
        if not isinstance(node, ScalarNode) or (
            node.style is None and node.tag in (_TAG + "bool", _TAG + "null")
        ):
            self.fail(node, path, f"must be a string, not {self.what(node)}", self.raw(node))
        return node.value

    def spec_value(self, spec: FieldSpec, node: Node, path: str) -> Any:
        """The value of a number or integer field, checked by its spec."""
        value = self.number(node, path, integer=spec.kind == "integer")
        problem = spec.check(value) if spec.check else None
        if problem:
            self.fail(node, path, problem, self.raw(node))
        return value


# --- parsing -----------------------------------------------------------------------------
def _code(character: int | str) -> int:
    return character if isinstance(character, int) else ord(character)


def _compose(file: str | Path, text: str) -> Node | None:
    try:
        return yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        problem = err.problem or "cannot be read"
        if err.context:
            problem = f"{problem} ({err.context})"
        line = mark.line + 1 if mark else None
        col = mark.column + 1 if mark else None
        raise MissionError(file, f"YAML syntax error: {problem}", line=line, col=col) from None
    except yaml.reader.ReaderError as err:
        line = text.count("\n", 0, err.position) + 1
        col = err.position - (text.rfind("\n", 0, err.position) + 1) + 1
        raise MissionError(
            file,
            f"character #x{_code(err.character):04x} is not allowed in YAML text",
            line=line,
            col=col,
        ) from None
    except yaml.YAMLError as err:
        raise MissionError(file, f"YAML error: {err}") from None
    except RecursionError:
        raise MissionError(file, "YAML is nested too deeply") from None


def parse_mission(text: str, file: str | Path) -> Mission:
    """Parse and validate a mission from its text.

    Args:
        text: the YAML text.
        file: where the text came from: used in messages, and its folder resolves ``robot:``.

    Returns:
        The validated mission.

    Raises:
        MissionError: the text is not a valid schema-1 mission; the message says where.
    """
    file = Path(file)
    root = _compose(file, text)
    if root is None:
        raise MissionError(file, "the file is empty; a mission needs schema_version and terrain")
    reader = _Reader(file, text)
    top = reader.mapping(root, "", "the top level")

    # The version first, so that a newer file is told it is newer rather than malformed.
    if "schema_version" not in top:
        reader.missing(root, "schema_version", f"required field is missing (use {SCHEMA_VERSION})")
    reader.spec_value(_TOP["schema_version"], top["schema_version"][1], "schema_version")
    reader.unknown_keys(top, "", [f.name for f in TOP_LEVEL_FIELDS], "a mission")

    name = _parse_name(reader, top, file)
    robot = _parse_robot(reader, top, file)
    rate_hz = DEFAULT_RATE_HZ
    if "rate_hz" in top:
        rate_hz = reader.spec_value(_TOP["rate_hz"], top["rate_hz"][1], "rate_hz")
    start, start_node = _parse_start(reader, top, root)
    limits = _parse_limits(reader, top)
    if "terrain" not in top:
        reader.missing(root, "terrain")
    terrain = _parse_terrain(reader, top["terrain"][1])

    end_x = _end_x(terrain)
    if "goal_x" in top:
        goal_node = top["goal_x"][1]
        goal_x = float(reader.number(goal_node, "goal_x"))
        if goal_x > end_x + MAX_SIZE:
            reader.fail(
                goal_node,
                "goal_x",
                f"must lie at most {MAX_SIZE:g} m beyond the end of the course at {end_x:g} m",
                reader.raw(goal_node),
            )
        if goal_x <= start.x:
            reader.fail(
                goal_node,
                "goal_x",
                f"must lie beyond start.x = {start.x:g} m",
                reader.raw(goal_node),
            )
    else:
        goal_x = end_x
        if goal_x <= start.x:
            reader.fail(
                start_node,
                "start.x",
                f"must lie before the goal, the end of the course at {end_x:g} m; "
                "set goal_x or move the start",
                start.x,
            )
    return Mission(file, name, robot, rate_hz, start, goal_x, limits, terrain)


def load_mission(path: str | Path) -> Mission:
    """Read, parse and validate a mission file.

    Args:
        path: the mission file (UTF-8 YAML).

    Returns:
        The validated mission.

    Raises:
        MissionError: the file is missing, unreadable, binary, not UTF-8, or not a valid
            schema-1 mission.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise MissionError(path, "no such mission file") from None
    except IsADirectoryError:
        raise MissionError(path, "is a folder, not a mission file") from None
    except OSError as err:
        raise MissionError(path, f"cannot read the file: {err.strerror or err}") from None
    if b"\x00" in data:
        raise MissionError(path, "is a binary file, not YAML text")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        col = err.start - (data.rfind(b"\n", 0, err.start) + 1) + 1
        raise MissionError(
            path, f"is not UTF-8 text (byte 0x{data[err.start]:02x})", line=line, col=col
        ) from None
    return parse_mission(text, path)


def _parse_name(reader: _Reader, top: dict[str, tuple[Node, Node]], file: Path) -> str:
    if "name" not in top:
        # The stem may hold characters the CSV comment line cannot; replace them.
        return re.sub(r"[^A-Za-z0-9_.-]", "_", file.stem) or "mission"
    node = top["name"][1]
    name = reader.string(node, "name")
    if not NAME_PATTERN.fullmatch(name):
        reader.fail(
            node, "name", "may hold only letters, digits, '_', '.' and '-'", reader.raw(node)
        )
    return name


def _parse_robot(reader: _Reader, top: dict[str, tuple[Node, Node]], file: Path) -> Path | None:
    if "robot" not in top:
        return None
    node = top["robot"][1]
    text = reader.string(node, "robot")
    if not text.strip():
        reader.fail(node, "robot", "must name a URDF file", reader.raw(node))
    robot = Path(text).expanduser()
    if not robot.is_absolute():
        robot = file.parent / robot
    if not robot.is_file():
        reader.fail(node, "robot", f"no such robot file: {robot}", reader.raw(node))
    return robot


def _parse_start(
    reader: _Reader, top: dict[str, tuple[Node, Node]], root: Node
) -> tuple[Start, Node]:
    """The start, and the node an error about start.x points at."""
    if "start" not in top:
        return Start(), root
    node = top["start"][1]
    entries = reader.mapping(node, "start", "start")
    reader.unknown_keys(entries, "start", [f.name for f in START_FIELDS], "start")
    x = 0.0
    x_node: Node = node
    if "x" in entries:
        x_node = entries["x"][1]
        x = float(reader.spec_value(START_FIELDS[0], x_node, "start.x"))
    configuration = Configuration.BACKWARD
    if "configuration" in entries:
        config_node = entries["configuration"][1]
        name = reader.string(config_node, "start.configuration")
        if name not in CONFIGURATION_NAMES:
            reader.fail(
                config_node,
                "start.configuration",
                f"unknown configuration; known: {', '.join(CONFIGURATION_NAMES)}",
                reader.raw(config_node),
            )
        configuration = Configuration(name)
    return Start(x, configuration), x_node


def _parse_limits(reader: _Reader, top: dict[str, tuple[Node, Node]]) -> Thresholds:
    if "limits" not in top:
        return DEFAULT_THRESHOLDS
    entries = reader.mapping(top["limits"][1], "limits", "limits")
    allowed = list(MISSION_OVERRIDABLE)
    fixed = {f.name for f in dataclasses.fields(Thresholds)} - set(allowed)
    for key, (key_node, _) in entries.items():
        if key in fixed:
            reader.fail(
                key_node,
                f"limits.{key}",
                f"is not a mission setting; a mission may tighten {', '.join(allowed)}",
            )
    reader.unknown_keys(entries, "limits", allowed, "limits")
    overrides: dict[str, float] = {}
    for key, (_, node) in entries.items():
        path = f"limits.{key}"
        value = float(reader.number(node, path))
        default = getattr(DEFAULT_THRESHOLDS, key)
        if MISSION_OVERRIDABLE[key] > 0 and value < default:
            reader.fail(
                node,
                path,
                f"would loosen the check; a mission may only tighten it: "
                f"at least the default {default:g}",
                reader.raw(node),
            )
        if MISSION_OVERRIDABLE[key] < 0:
            if value > default:
                reader.fail(
                    node,
                    path,
                    f"would loosen the check; a mission may only tighten "
                    f"it: at most the default {default:g}",
                    reader.raw(node),
                )
            if value <= 0:
                reader.fail(node, path, "must be positive", reader.raw(node))
        overrides[key] = value
    return DEFAULT_THRESHOLDS.tightened(**overrides)


def _parse_terrain(reader: _Reader, node: Node) -> tuple[Segment, ...]:
    reader._check_tag(node, "terrain")
    if not isinstance(node, SequenceNode):
        reader.fail(
            node,
            "terrain",
            f"must be a list of segments, not {reader.what(node)}",
            reader.raw(node),
        )
    if not node.value:
        reader.fail(node, "terrain", "must hold at least one segment", reader.raw(node))
    return tuple(_parse_segment(reader, item, i) for i, item in enumerate(node.value))


def _parse_segment(reader: _Reader, node: Node, index: int) -> Segment:
    path = f"terrain.{index}"
    known = ", ".join(SEGMENT_TYPES)
    entries = reader.mapping(node, path, "a segment")
    if "type" not in entries:
        reader.missing(node, f"{path}.type", f"required field is missing; known types: {known}")
    type_node = entries["type"][1]
    name = reader.string(type_node, f"{path}.type")
    cls = SEGMENT_TYPES.get(name)
    if cls is None:
        hint = difflib.get_close_matches(name, list(SEGMENT_TYPES), n=1)
        problem = f"unknown segment type; known types: {known}"
        if hint:
            problem += f" (did you mean {hint[0]}?)"
        reader.fail(type_node, f"{path}.type", problem, reader.raw(type_node))
    reader.unknown_keys(entries, path, ["type", *(f.name for f in cls.FIELDS)], f"a {name} segment")
    values: dict[str, Any] = {}
    for spec in cls.FIELDS:
        if spec.name in entries:
            value_node = entries[spec.name][1]
            values[spec.name] = reader.spec_value(spec, value_node, f"{path}.{spec.name}")
        elif spec.required:
            reader.missing(node, f"{path}.{spec.name}")
    try:
        values = cls.resolve(values)
    except _FieldProblem as problem:
        where = f"{path}.{problem.name}"
        if problem.at == "item" or problem.name not in entries:
            reader.missing(node, where, problem.problem)
        key_node, value_node = entries[problem.name]
        if problem.at == "key":
            reader.fail(key_node, where, problem.problem)
        reader.fail(value_node, where, problem.problem, reader.raw(value_node))
    marks = tuple(
        (key, k.start_mark.line + 1, k.start_mark.column + 1) for key, (k, _) in entries.items()
    )
    mark = node.start_mark
    return cls(index=index, line=mark.line + 1, col=mark.column + 1, marks=marks, **values)


# --- documentation -----------------------------------------------------------------------
def _table(specs: tuple[FieldSpec, ...]) -> list[str]:
    rows = [
        "| field | type | unit | default | allowed | meaning |",
        "|---|---|---|---|---|---|",
    ]
    for spec in specs:
        default = "**required**" if spec.default is None else spec.default
        rows.append(
            f"| `{spec.name}` | {spec.kind} | {spec.unit} | {default} | {spec.allowed} | "
            f"{spec.doc} |"
        )
    return rows


def schema_markdown() -> str:
    """The schema's reference tables, as ``missions/README.md`` holds them (Markdown).

    Regenerate the README's block with
    ``python -c "from quadc.mission import schema_markdown; print(schema_markdown())"``.
    """
    lines = [
        "### Top level",
        "",
        *_table(TOP_LEVEL_FIELDS),
        "",
        "### `start`",
        "",
        *_table(START_FIELDS),
        "",
        "### `limits`",
        "",
        "A mission may only tighten these thresholds (quadc/limits.py).",
        "",
        *_table(limit_fields()),
        "",
    ]
    for name, cls in SEGMENT_TYPES.items():
        lines += [
            f"### `type: {name}`",
            "",
            cls.DOC[0].upper() + cls.DOC[1:] + ".",
            "",
            *_table(cls.FIELDS),
            "",
        ]
    return "\n".join(lines).rstrip() + "\n"


__all__ = [
    "DEFAULT_RATE_HZ",
    "MAX_SIZE",
    "MAX_STEPS",
    "MIN_STONE_SIZE",
    "RATE_RANGE_HZ",
    "SCHEMA_VERSION",
    "SEGMENT_TYPES",
    "START_FIELDS",
    "TOP_LEVEL_FIELDS",
    "Doorsill",
    "FieldSpec",
    "Flat",
    "Gap",
    "Mission",
    "Sand",
    "Segment",
    "Slope",
    "Stairs",
    "Start",
    "Stones",
    "limit_fields",
    "load_mission",
    "parse_mission",
    "schema_markdown",
]
