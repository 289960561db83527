"""quadc.mission: schema v1 parsed into frozen objects, errors with file:line:col."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from quadc.capability import capability_violations
from quadc.configurations import CONFIGURATION_NAMES, Configuration
from quadc.exceptions import MissionError
from quadc.limits import DEFAULT_THRESHOLDS, MISSION_OVERRIDABLE
from quadc.mission import (
    SEGMENT_TYPES,
    START_FIELDS,
    TOP_LEVEL_FIELDS,
    Doorsill,
    Flat,
    Gap,
    Sand,
    Stairs,
    Stones,
    limit_fields,
    load_mission,
    parse_mission,
    schema_markdown,
)
from quadc.robot import Robot
from quadc.terrain import Terrain

REPO = Path(__file__).resolve().parent.parent
MISSIONS = REPO / "missions"

GOOD = """\
schema_version: 1
name: every_type
rate_hz: 250
start: {x: -0.5, configuration: outward_standing}
goal_x: 9.0
limits: {stability_margin: 0.05, friction: 0.5, joint_accel: 8}
terrain:
  - {type: flat, length: 1.0}
  - {type: doorsill, height: 0.15, depth: 0.25}
  - {type: stairs, steps: 4, rise: 0.15, run: 0.30}
  - {type: slope, length: 1.2, rise: -0.25}
  - type: slope
    length: 1.0
    angle_deg: 10
  - {type: gap, width: 0.20}
  - {type: sand, length: 1.5, height: 0.07, sink: 0.02}
  - {type: stones, length: 1.5, height: 0.07, stone_size: 0.04, seed: 7}
"""

MINIMAL = "schema_version: 1\nterrain: [{type: flat, length: 2}]\n"


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot()


def parse(text: str, file: str | Path = "m.yaml"):
    return parse_mission(text, file)


def error_of(text: str, file: str | Path = "m.yaml") -> MissionError:
    with pytest.raises(MissionError) as info:
        parse_mission(text, file)
    return info.value


# --- a good mission --------------------------------------------------------------------
def test_every_field_is_read():
    m = parse(GOOD)
    assert m.file == Path("m.yaml")
    assert m.name == "every_type"
    assert m.robot is None
    assert m.rate_hz == 250
    assert m.start.x == -0.5
    assert m.start.configuration is Configuration.OUTWARD
    assert m.goal_x == 9.0
    assert m.limits == dataclasses.replace(
        DEFAULT_THRESHOLDS, stability_margin=0.05, friction=0.5, joint_accel=8.0
    )
    flat, sill, stairs, slope, slope2, gap, sand, stones = m.terrain
    assert flat == Flat(index=0, line=8, col=5, length=1.0)
    assert sill == Doorsill(index=1, line=9, col=5, height=0.15, depth=0.25)
    assert stairs == Stairs(index=2, line=10, col=5, steps=4, rise=0.15, run=0.30)
    assert (slope.length, slope.rise) == (1.2, -0.25)
    assert slope.angle == pytest.approx(math.atan2(-0.25, 1.2), abs=1e-15)
    assert slope2.angle_deg == pytest.approx(10.0)
    assert slope2.rise == pytest.approx(math.tan(math.radians(10.0)))
    assert (slope2.line, slope2.col) == (12, 5)
    assert slope2.mark("angle_deg") == (14, 5)
    assert gap == Gap(index=5, line=15, col=5, width=0.2)
    assert sand == Sand(index=6, line=16, col=5, length=1.5, height=0.07, sink=0.02)
    assert stones == Stones(
        index=7, line=17, col=5, length=1.5, height=0.07, stone_size=0.04, seed=7
    )
    assert stairs.where == "terrain.2 (stairs)"
    assert isinstance(stairs.steps, int) and isinstance(flat.length, float)
    assert isinstance(m.limits.joint_accel, float)


def test_defaults():
    m = parse(MINIMAL, "some/dir/my-run.v2.yaml")
    assert m.name == "my-run.v2"
    assert m.robot is None
    assert m.rate_hz == 100
    assert m.start.x == 0.0 and m.start.configuration == "backward_standing"
    assert m.goal_x == m.end_x == 2.0
    assert m.limits == DEFAULT_THRESHOLDS
    assert (
        parse(
            MINIMAL.replace("length: 2}", "length: 2, seed: 3}").replace(
                "flat", "stones, height: 0.05, stone_size: 0.03"
            )
        )
        .terrain[0]
        .seed
        == 3
    )
    assert (
        parse(MINIMAL.replace("flat", "stones, height: 0.05, stone_size: 0.03")).terrain[0].seed
        == 0
    )


def test_default_name_replaces_characters_a_csv_comment_cannot_hold():
    assert parse(MINIMAL, "my mission (2).yaml").name == "my_mission__2_"


def test_objects_are_frozen():
    m = parse(GOOD)
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.rate_hz = 10  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.terrain[0].length = 3.0  # type: ignore[misc]
    assert isinstance(m.terrain, tuple)


def test_goal_defaults_to_the_end_of_the_course_bit_for_bit():
    m = parse(GOOD.replace("goal_x: 9.0\n", ""))
    assert m.goal_x == m.end_x == Terrain.from_mission(m).end_x
    assert m.end_x == pytest.approx(1.0 + 0.25 + 1.2 + 1.2 + 1.0 + 0.2 + 1.5 + 1.5)


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("1e1", 10.0),
        ("1E-2", 0.01),
        ("2.5e-1", 0.25),
        ("+1.5", 1.5),
        ("3", 3.0),
        (".5", 0.5),
        ("5.", 5.0),
        ("012", 12.0),
        ("1.5E+1", 15.0),
    ],
)
def test_yaml12_numbers_are_floats(text, value):
    length = parse(MINIMAL.replace("length: 2", f"length: {text}")).terrain[0].length
    assert length == value and isinstance(length, float)
    rise = (
        parse(MINIMAL.replace("flat, length: 2", f"slope, length: 50, rise: {text}"))
        .terrain[0]
        .rise
    )
    assert rise == value


def test_yaml11_strings_like_1e3_are_numbers():
    m = parse(MINIMAL + "limits: {stability_margin: 1e3, joint_accel: 5E0}\n")
    assert (m.limits.stability_margin, m.limits.joint_accel) == (1000.0, 5.0)


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        (".nan", "finite"),
        (".inf", "finite"),
        ("-.inf", "finite"),
        (".NaN", "finite"),
        ("yes", "boolean"),
        ("true", "boolean"),
        ("off", "boolean"),
        ("'1.0'", "string"),
        ('"2"', "string"),
        ("0x10", "decimal"),
        ("1:30", "decimal"),
        ("1_000", "decimal"),
        ("~", "empty"),
        ("", "empty"),
        ("[1]", "list"),
        ("{a: 1}", "mapping"),
        ("1e999", "finite"),
        ("!!str 1", "tags"),
        ("one", "not a string"),
        ("2001-01-01", "date"),
    ],
)
def test_refused_numbers(text, problem):
    err = error_of(MINIMAL.replace("length: 2", f"length: {text}"))
    assert err.path == "terrain.0.length"
    assert problem in err.problem
    # An empty value has no text of its own: the mark is just after the colon.
    assert (err.line, err.col) == (2, 32 if text else 31)


def test_anchors_and_aliases_are_allowed():
    text = "schema_version: 1\nterrain:\n  - &s {type: flat, length: 0.5}\n  - *s\n"
    m = parse(text)
    assert [s.length for s in m.terrain] == [0.5, 0.5]
    assert [s.index for s in m.terrain] == [0, 1]


def test_a_recursive_alias_is_an_error_not_a_hang():
    err = error_of("schema_version: 1\nterrain: &t [*t]\n")
    assert err.path == "terrain.0"


# --- errors ----------------------------------------------------------------------------
def test_error_fields_and_message():
    err = error_of(GOOD.replace("run: 0.30", "run: -0.30"), "dir/x.yaml")
    assert (err.file, err.line, err.col, err.path) == ("dir/x.yaml", 10, 47, "terrain.2.run")
    assert str(err) == "dir/x.yaml:10:47: terrain.2.run: must be positive (got -0.30)"
    assert err.exit_code == 2


def test_missing_field_points_at_the_mapping():
    err = error_of(GOOD.replace("    angle_deg: 10\n", ""))
    assert (err.line, err.col, err.path) == (12, 5, "terrain.4.rise")
    assert "angle_deg" in err.problem


def test_unknown_key_points_at_the_key_and_suggests():
    err = error_of(GOOD.replace("height: 0.15, depth", "height: 0.15, dpeth"))
    assert (err.line, err.col, err.path) == (9, 36, "terrain.1.dpeth")
    assert "did you mean depth" in err.problem


def test_both_rise_and_angle_is_refused():
    err = error_of(GOOD.replace("rise: -0.25}", "rise: -0.25, angle_deg: -5}"))
    assert err.path == "terrain.3.angle_deg" and "not both" in err.problem


def test_limits_may_only_tighten():
    err = error_of(GOOD.replace("friction: 0.5", "friction: 0.61"))
    assert err.path == "limits.friction" and "0.6" in err.problem and "tighten" in err.problem
    err = error_of(GOOD.replace("stability_margin: 0.05", "stability_margin: 0.01"))
    assert err.path == "limits.stability_margin" and "0.03" in err.problem
    err = error_of(GOOD.replace("joint_accel: 8", "joint_accel: 0"))
    assert err.path == "limits.joint_accel" and "positive" in err.problem
    err = error_of(GOOD.replace("joint_accel: 8", "slip_tolerance: 0.0001"))
    assert err.path == "limits.slip_tolerance" and "not a mission setting" in err.problem
    m = parse(GOOD.replace("friction: 0.5", "friction: 0.6"))  # the default is fine
    assert m.limits.friction == 0.6


def test_start_must_lie_before_the_goal():
    err = error_of(MINIMAL + "start: {x: 2.0}\n")
    assert err.path == "start.x" and (err.line, err.col) == (3, 12)
    err = error_of(MINIMAL + "goal_x: 0\n")
    assert err.path == "goal_x" and (err.line, err.col) == (3, 9)


def test_robot_is_resolved_against_the_mission_folder(tmp_path):
    (tmp_path / "sub").mkdir()
    urdf = tmp_path / "robots" / "r.urdf"
    urdf.parent.mkdir()
    urdf.write_text("<robot/>")
    mission = tmp_path / "sub" / "m.yaml"
    mission.write_text(MINIMAL + "robot: ../robots/r.urdf\n")
    assert load_mission(mission).robot == tmp_path / "sub" / ".." / "robots" / "r.urdf"
    mission.write_text(MINIMAL + "robot: r.urdf\n")
    with pytest.raises(MissionError) as info:
        load_mission(mission)
    assert (info.value.path, info.value.line, info.value.col) == ("robot", 3, 8)
    assert "no such robot file" in info.value.problem


def test_file_level_errors(tmp_path):
    def load_error(data: bytes | None, name: str = "m.yaml") -> MissionError:
        path = tmp_path / name
        if data is not None:
            path.write_bytes(data)
        with pytest.raises(MissionError) as info:
            load_mission(path)
        return info.value

    assert "no such mission file" in load_error(None, "absent.yaml").problem
    assert "folder" in load_error(None, ".").problem
    assert "empty" in load_error(b"").problem
    assert "empty" in load_error(b"# only a comment\n\n").problem
    assert "binary" in load_error(b"\x89PNG\r\n\x1a\n\x00\x00").problem
    err = load_error(b"schema_version: 1\nname: caf\xe9\n")
    assert "UTF-8" in err.problem and (err.line, err.col) == (2, 10)
    err = load_error(b"schema_version: 1\nname: good: bad\n")
    assert "YAML syntax error" in err.problem and (err.line, err.col) == (2, 11)
    err = load_error(b"schema_version: 1\nname: a\x07b\n")
    assert "#x0007" in err.problem and (err.line, err.col) == (2, 8)
    err = load_error(b"- 1\n- 2\n")
    assert "top level must be a mapping" in err.problem and (err.line, err.col) == (1, 1)
    err = load_error(b"a: 1\n---\nb: 2\n")
    assert "YAML syntax error" in err.problem
    # A UTF-8 byte-order mark is fine.
    path = tmp_path / "bom.yaml"
    path.write_bytes(b"\xef\xbb\xbf" + MINIMAL.encode())
    assert load_mission(path).terrain[0].length == 2.0


def test_deep_nesting_is_an_error_not_a_crash():
    err = error_of("schema_version: 1\nterrain: " + "[" * 600 + "]" * 600 + "\n")
    assert "nested too deeply" in err.problem


# --- property tests --------------------------------------------------------------------
def _num(draw, low: float, high: float) -> float:
    return draw(st.floats(low, high, allow_nan=False, allow_infinity=False))


@st.composite
def segments(draw):
    kind = draw(st.sampled_from(sorted(SEGMENT_TYPES)))
    fields: dict[str, object] = {"type": kind}
    if kind == "flat":
        fields["length"] = _num(draw, 1e-3, 5.0)
    elif kind == "doorsill":
        fields |= {"height": _num(draw, 1e-3, 0.5), "depth": _num(draw, 1e-3, 1.0)}
    elif kind == "stairs":
        rise = _num(draw, 0.01, 0.4) * draw(st.sampled_from([-1, 1]))
        fields |= {"steps": draw(st.integers(1, 8)), "rise": rise, "run": _num(draw, 0.02, 0.6)}
    elif kind == "slope":
        fields["length"] = _num(draw, 0.05, 3.0)
        if draw(st.booleans()):
            fields["rise"] = _num(draw, -1.0, 1.0)
        else:
            fields["angle_deg"] = _num(draw, -40.0, 40.0)
    elif kind == "gap":
        fields["width"] = _num(draw, 1e-3, 0.6)
    elif kind == "sand":
        height = _num(draw, 0.005, 0.3)
        fields |= {
            "length": _num(draw, 0.01, 3.0),
            "height": height,
            "sink": height * _num(draw, 0.0, 0.95),
        }
    else:
        fields |= {
            "length": _num(draw, 0.01, 2.0),
            "height": _num(draw, 0.005, 0.2),
            "stone_size": _num(draw, 0.01, 0.1),
        }
        if draw(st.booleans()):
            fields["seed"] = draw(st.integers(0, 2**40))
    return fields


def _scalar(value: object) -> str:
    return repr(value) if isinstance(value, float) else str(value)


@st.composite
def missions(draw):
    terrain = draw(st.lists(segments(), min_size=1, max_size=6))
    top: dict[str, object] = {"schema_version": 1}
    if draw(st.booleans()):
        top["name"] = draw(st.from_regex(r"[A-Za-z0-9_.-]{1,12}", fullmatch=True))
    if draw(st.booleans()):
        top["rate_hz"] = draw(st.integers(10, 1000))
    start_x = _num(draw, -1.0, 0.0) if draw(st.booleans()) else None
    config = draw(st.none() | st.sampled_from(CONFIGURATION_NAMES))
    limits = {}
    for name, direction in MISSION_OVERRIDABLE.items():
        if draw(st.booleans()):
            default = getattr(DEFAULT_THRESHOLDS, name)
            limits[name] = default * (
                _num(draw, 1.0, 2.0) if direction > 0 else _num(draw, 0.1, 1.0)
            )
    lines = [f"{k}: {_scalar(v)}" for k, v in top.items()]
    start = {}
    if start_x is not None:
        start["x"] = start_x
    if config is not None:
        start["configuration"] = config
    if start:
        lines.append("start: {" + ", ".join(f"{k}: {_scalar(v)}" for k, v in start.items()) + "}")
    if limits:
        lines.append("limits:")
        lines += [f"  {k}: {_scalar(v)}" for k, v in limits.items()]
    if draw(st.booleans()):
        lines.append(f"goal_x: {_scalar(_num(draw, 0.01, 3.0))}")
    lines.append("terrain:")
    for seg in terrain:
        if draw(st.booleans()):
            lines.append("  - {" + ", ".join(f"{k}: {_scalar(v)}" for k, v in seg.items()) + "}")
        else:
            items = [f"{k}: {_scalar(v)}" for k, v in seg.items()]
            lines.append("  - " + items[0])
            lines += ["    " + item for item in items[1:]]
    return "\n".join(lines) + "\n", terrain, start_x, limits


@settings(suppress_health_check=[HealthCheck.too_slow])
@given(missions())
def test_random_valid_missions_load(case):
    text, terrain, start_x, limits = case
    m = parse(text)
    assert len(m.terrain) == len(terrain)
    for seg, fields in zip(m.terrain, terrain, strict=True):
        assert seg.type == fields["type"]
        for key, value in fields.items():
            if key == "type":
                continue
            assert getattr(seg, key) == pytest.approx(value, rel=1e-12, abs=1e-15)
    assert m.start.x == (start_x if start_x is not None else 0.0)
    for key, value in limits.items():
        assert getattr(m.limits, key) == value
    assert m.goal_x > m.start.x


_SNIPPETS = [
    "{",
    "}",
    "[",
    "]",
    ":",
    ": ",
    "-",
    " - ",
    " ",
    "  ",
    "\n",
    "#",
    ",",
    "&a ",
    "*a",
    "!!str ",
    "!!float ",
    "'",
    '"',
    "1e3",
    ".nan",
    ".inf",
    "yes",
    "~",
    "\t",
    "\x00",
    "é",
    "<<: ",
    "type: ",
    "0",
    "-1",
    "1e999",
    "9" * 30,
    "?",
    "|",
    ">",
    "%",
    "@",
    "`",
    "\\",
    "\ufeff",
    "length: 1",
    "steps: 0",
    "type: gap",
    "rise: 0",
    "terrain:",
    "schema_version: 2",
]


@st.composite
def mutated(draw):
    text = draw(missions())[0]
    for _ in range(draw(st.integers(1, 3))):
        op = draw(
            st.sampled_from(["delete", "insert", "replace", "dup_line", "drop_line", "swap_lines"])
        )
        n = len(text)
        if op in ("delete", "insert", "replace"):
            i = draw(st.integers(0, max(n - 1, 0)))
            j = min(n, i + draw(st.integers(0, 12)))
            new = "" if op == "delete" else draw(st.sampled_from(_SNIPPETS) | st.text(max_size=3))
            text = text[:i] + new + (text[j:] if op != "insert" else text[i:])
        else:
            lines = text.split("\n")
            k = draw(st.integers(0, len(lines) - 1))
            if op == "dup_line":
                lines.insert(k, lines[k])
            elif op == "drop_line":
                del lines[k]
            else:
                m = draw(st.integers(0, len(lines) - 1))
                lines[k], lines[m] = lines[m], lines[k]
            text = "\n".join(lines)
    return text


@settings(max_examples=150, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutated_missions_raise_only_mission_errors(robot, text):
    try:
        m = parse(text)
    except MissionError as err:
        assert err.exit_code == 2
        assert str(err).startswith("m.yaml")
        return
    terrain = Terrain.from_mission(m)
    capability_violations(m, terrain, robot)
    terrain.height([m.start.x, m.goal_x])


# --- the README ------------------------------------------------------------------------
README = (MISSIONS / "README.md").read_text(encoding="utf-8")


def test_readme_schema_block_is_generated_from_the_code():
    block = re.search(r"<!-- schema:begin -->\n(.*)<!-- schema:end -->", README, re.S)
    assert block is not None, "missions/README.md lost its schema markers"
    assert block.group(1) == schema_markdown(), (
        "missions/README.md drifted from quadc/mission.py; regenerate its schema block with "
        'python -c "from quadc.mission import schema_markdown; print(schema_markdown())"'
    )


def test_readme_documents_every_field_and_type_and_nothing_else():
    documented = set(re.findall(r"^### `(?:type: )?([a-z_]+)`|^### (Top level)", README, re.M))
    sections = {a or b for a, b in documented}
    assert sections == {"Top level", "start", "limits", *SEGMENT_TYPES}
    rows = set(re.findall(r"^\| `([a-z_]+)` \|", README, re.M))
    in_code = {f.name for f in TOP_LEVEL_FIELDS + START_FIELDS + limit_fields()}
    for cls in SEGMENT_TYPES.values():
        in_code |= {f.name for f in cls.FIELDS}
    assert rows == in_code
    assert {f.name for f in limit_fields()} == set(MISSION_OVERRIDABLE)
    for kind in SEGMENT_TYPES:
        assert f"- **{kind}**:" in README, f"the Geometry section does not describe {kind}"


def test_readme_lists_every_reference_mission():
    listed = set(re.findall(r"^\| `([a-z_]+\.yaml)` \|", README, re.M))
    assert listed == {p.name for p in MISSIONS.glob("*.yaml")}


def test_readme_example_is_valid():
    example = re.search(r"## An example\n\n```yaml\n(.*?)```", README, re.S)
    assert example is not None
    m = parse(example.group(1), MISSIONS / "example.yaml")
    assert m.robot is not None and m.robot.is_file()


@pytest.mark.parametrize("path", sorted(MISSIONS.glob("*.yaml")), ids=lambda p: p.name)
def test_reference_missions_load_and_explain_themselves(path):
    m = load_mission(path)
    assert m.name == path.stem
    assert path.read_text(encoding="utf-8").startswith("# ")
