"""`quadc validate`: exit codes, messages with file:line:col, one damaged field per case."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from quadc.cli import main

MISSIONS = Path(__file__).resolve().parent.parent / "missions"

# A good mission; each case below damages exactly one thing in it.
GOOD = """\
# a good mission, damaged one thing at a time by the tests
schema_version: 1
name: good
rate_hz: 100
start: {x: 0.0, configuration: backward_standing}
goal_x: 6.0
limits: {stability_margin: 0.04, friction: 0.5}
terrain:
  - {type: flat, length: 1.0}
  - {type: doorsill, height: 0.15, depth: 0.25}
  - {type: stairs, steps: 4, rise: 0.15, run: 0.30}
  - {type: slope, length: 1.2, rise: -0.25}
  - {type: gap, width: 0.20}
  - {type: sand, length: 1.5, height: 0.07, sink: 0.02}
  - {type: stones, length: 1.5, height: 0.07, stone_size: 0.04, seed: 7}
  - type: flat
    length: 1.0
"""


def run(*paths: Path):
    return CliRunner().invoke(main, ["validate", *map(str, paths)])


def write(tmp_path: Path, text: str | bytes, name: str = "m.yaml") -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def test_the_good_mission_validates(tmp_path):
    result = run(write(tmp_path, GOOD))
    assert result.exit_code == 0, result.output
    assert "m.yaml: ok, 8 segments over 7.85 m" in result.stdout
    assert "doorsill" in result.stdout and "stones" in result.stdout
    assert result.stderr == ""


# (what, old, new, line, the token the error points at, path, words the message must hold)
DAMAGE = [
    (
        "unknown segment type",
        "type: gap,",
        "type: hole,",
        13,
        "hole",
        "terrain.4.type",
        ["unknown segment type", "doorsill", "stairs", "stones"],
    ),
    (
        "unknown key in a segment",
        "width: 0.20}",
        "width: 0.20, depth: 1}",
        13,
        "depth",
        "terrain.4.depth",
        ["unknown key", "width"],
    ),
    (
        "unknown top-level key",
        "rate_hz: 100",
        "rate: 100",
        4,
        "rate",
        "rate",
        ["unknown key", "rate_hz"],
    ),
    (
        "missing field",
        "{type: gap, width: 0.20}",
        "{type: gap}",
        13,
        "{",
        "terrain.4.width",
        ["missing"],
    ),
    (
        "missing type",
        "{type: flat, length: 1.0}",
        "{length: 1.0}",
        9,
        "{",
        "terrain.0.type",
        ["missing", "flat"],
    ),
    (
        "missing field in a block mapping",
        "    length: 1.0\n",
        "",
        16,
        "type",
        "terrain.7.length",
        ["missing"],
    ),
    ("NaN", "length: 1.0}", "length: .nan}", 9, ".nan", "terrain.0.length", ["finite"]),
    ("Inf", "height: 0.15,", "height: .inf,", 10, ".inf", "terrain.1.height", ["finite"]),
    ("overflow", "run: 0.30", "run: 1e999", 11, "1e999", "terrain.2.run", ["finite"]),
    (
        "negative length",
        "length: 1.0}",
        "length: -1.0}",
        9,
        "-1.0",
        "terrain.0.length",
        ["positive"],
    ),
    ("zero width", "width: 0.20", "width: 0", 13, "0}", "terrain.4.width", ["positive"]),
    ("zero steps", "steps: 4", "steps: 0", 11, "0,", "terrain.2.steps", ["from 1"]),
    ("fractional steps", "steps: 4", "steps: 2.5", 11, "2.5", "terrain.2.steps", ["whole number"]),
    ("zero stairs rise", "rise: 0.15", "rise: 0", 11, "0,", "terrain.2.rise", ["zero"]),
    (
        "rise and angle_deg",
        "rise: -0.25}",
        "rise: -0.25, angle_deg: -10}",
        12,
        "angle_deg",
        "terrain.3.angle_deg",
        ["not both"],
    ),
    (
        "neither rise nor angle_deg",
        "{type: slope, length: 1.2, rise: -0.25}",
        "{type: slope, length: 1.2}",
        12,
        "{",
        "terrain.3.rise",
        ["angle_deg"],
    ),
    (
        "string for a number",
        "length: 1.2,",
        "length: '1.2',",
        12,
        "'1.2'",
        "terrain.3.length",
        ["string"],
    ),
    ("boolean for a number", "sink: 0.02", "sink: no", 14, "no}", "terrain.5.sink", ["boolean"]),
    (
        "sink not below height",
        "sink: 0.02",
        "sink: 0.07",
        14,
        "0.07}",
        "terrain.5.sink",
        ["less than", "height"],
    ),
    (
        "stone size zero",
        "stone_size: 0.04",
        "stone_size: 0",
        15,
        "0,",
        "terrain.6.stone_size",
        ["at least"],
    ),
    ("negative seed", "seed: 7", "seed: -7", 15, "-7", "terrain.6.seed", ["from 0"]),
    ("rate too low", "rate_hz: 100", "rate_hz: 5", 4, "5", "rate_hz", ["10", "1000"]),
    ("rate too high", "rate_hz: 100", "rate_hz: 2000", 4, "2000", "rate_hz", ["1000"]),
    ("boolean rate", "rate_hz: 100", "rate_hz: true", 4, "true", "rate_hz", ["boolean"]),
    (
        "unknown configuration",
        "backward_standing}",
        "crab_walk}",
        5,
        "crab_walk",
        "start.configuration",
        ["unknown configuration", "sprawling", "outward_standing"],
    ),
    ("unknown start key", "{x: 0.0,", "{y: 0.0,", 5, "y:", "start.y", ["unknown key"]),
    ("goal before start", "goal_x: 6.0", "goal_x: -1", 6, "-1", "goal_x", ["start.x"]),
    (
        "loosened friction",
        "friction: 0.5",
        "friction: 0.9",
        7,
        "0.9",
        "limits.friction",
        ["tighten", "0.6"],
    ),
    (
        "loosened margin",
        "stability_margin: 0.04",
        "stability_margin: 0.01",
        7,
        "0.01",
        "limits.stability_margin",
        ["tighten", "0.03"],
    ),
    (
        "unknown limit",
        "friction: 0.5",
        "clearance: 0.5",
        7,
        "clearance",
        "limits.clearance",
        ["stability_margin"],
    ),
    (
        "schema version 2",
        "schema_version: 1",
        "schema_version: 2",
        2,
        "2",
        "schema_version",
        ["schema_version 1"],
    ),
    ("schema version missing", "schema_version: 1\n", "", 2, "name", "schema_version", ["missing"]),
    (
        "duplicate key",
        "rate_hz: 100\n",
        "rate_hz: 100\nrate_hz: 50\n",
        5,
        "rate_hz",
        "rate_hz",
        ["duplicate", "4:1"],
    ),
    (
        "empty terrain",
        GOOD[GOOD.index("terrain:") :],
        "terrain: []\n",
        8,
        "[",
        "terrain",
        ["at least one"],
    ),
    (
        "terrain not a list",
        GOOD[GOOD.index("terrain:") :],
        "terrain: {type: flat}\n",
        8,
        "{",
        "terrain",
        ["list"],
    ),
    (
        "segment not a mapping",
        "  - {type: gap, width: 0.20}",
        "  - gap",
        13,
        "gap",
        "terrain.4",
        ["mapping"],
    ),
    (
        "robot file missing",
        "name: good\n",
        "name: good\nrobot: nothing.urdf\n",
        4,
        "nothing",
        "robot",
        ["no such robot file"],
    ),
    ("name with a space", "name: good", "name: 'my mission'", 3, "'my", "name", ["letters"]),
    (
        "explicit tag",
        "length: 1.0}",
        "length: !!str 1.0}",
        9,
        "!!str",
        "terrain.0.length",
        ["tags"],
    ),
]


@pytest.mark.parametrize(
    ("old", "new", "line", "token", "path", "words"),
    [case[1:] for case in DAMAGE],
    ids=[case[0] for case in DAMAGE],
)
def test_one_damaged_field(tmp_path, old, new, line, token, path, words):
    assert GOOD.count(old) >= 1
    text = GOOD.replace(old, new, 1)
    col = text.splitlines()[line - 1].index(token) + 1
    file = write(tmp_path, text)
    result = run(file)
    assert result.exit_code == 2, result.output
    assert result.stdout == ""
    assert result.stderr.startswith(f"error: {file}:{line}:{col}: {path}: "), result.stderr
    for word in words:
        assert word in result.stderr
    assert "Traceback" not in result.output
    assert len(result.stderr.splitlines()) == 1


def test_there_are_at_least_25_damage_cases():
    assert len(DAMAGE) >= 25


@pytest.mark.parametrize(
    ("content", "words", "where"),
    [
        (None, "no such mission file", ""),
        (b"", "empty", ""),
        (b"\x00\x01\x02binary", "binary", ""),
        (b"schema_version: 1\nname: caf\xe9\n", "not UTF-8", ":2:10"),
        (b"schema_version: 1\nname: good: bad\n", "YAML syntax error", ":2:11"),
        (b"[1, 2, 3]\n", "top level must be a mapping", ":1:1"),
    ],
    ids=["missing", "empty", "binary", "latin-1", "syntax", "a list"],
)
def test_bad_files(tmp_path, content, words, where):
    file = tmp_path / "m.yaml"
    if content is not None:
        file.write_bytes(content)
    result = run(file)
    assert result.exit_code == 2
    assert result.stderr.startswith(f"error: {file}{where}: ")
    assert words in result.stderr
    assert "Traceback" not in result.output


def test_every_reference_mission_validates():
    paths = sorted(MISSIONS.glob("*.yaml"))
    assert len(paths) >= 7
    result = run(*paths)
    assert result.exit_code == 0, result.output
    for path in paths:
        assert f"{path}: ok" in result.stdout


def test_beyond_reach_exits_1_naming_the_segment_and_line(tmp_path):
    file = write(tmp_path, GOOD.replace("height: 0.15, depth", "height: 0.30, depth"))
    result = run(file)
    assert result.exit_code == 1, result.output
    assert result.stderr.startswith(f"error: {file}:10:5: terrain.1 (doorsill): height 0.3 m")
    assert "the limit is 0.21 m" in result.stderr


def test_all_files_are_validated_and_the_worst_code_wins(tmp_path):
    good = write(tmp_path, GOOD, "good.yaml")
    far = write(tmp_path, GOOD.replace("width: 0.20", "width: 0.50"), "far.yaml")
    bad = write(tmp_path, GOOD.replace("width: 0.20", "width: -1"), "bad.yaml")
    result = run(far, good, bad)
    assert result.exit_code == 2
    assert f"{good}: ok" in result.stdout
    errors = result.stderr.splitlines()
    assert errors[0].startswith(f"error: {far}:13:5: terrain.4 (gap): width")
    assert errors[1].startswith(f"error: {bad}:13:24: terrain.4.width")
    result = run(good, far)
    assert result.exit_code == 1
    assert f"{good}: ok" in result.stdout


def test_no_files_is_a_usage_error():
    result = CliRunner().invoke(main, ["validate"])
    assert result.exit_code == 2
