"""quadc info."""

from __future__ import annotations

import json

from click.testing import CliRunner

from quadc.cli import main


def test_info_prints_the_robot_and_the_five_configurations():
    result = CliRunner().invoke(main, ["info"])
    assert result.exit_code == 0, result.output
    for word in (
        "thu_quad2",
        "45 kg",
        "LF_HAA",
        "+180.0",
        "-165.0",
        "sprawling",
        "backward_standing",
        "0.475",
    ):
        assert word in result.output


def test_info_json():
    result = CliRunner().invoke(main, ["info", "--json"])
    assert result.exit_code == 0
    doc = json.loads(result.output)
    assert doc["robot"]["mass_kg"] == 45.0
    assert len(doc["robot"]["joints"]) == 12
    names = [c["name"] for c in doc["configurations"]]
    assert names == [
        "outward_standing",
        "inward_standing",
        "forward_standing",
        "backward_standing",
        "sprawling",
    ]
    for c in doc["configurations"]:
        assert c["worst_static_torque_nm"] <= 61.0
        assert c["stability_margin_m"] >= 0.03


def test_info_with_a_missing_robot_exits_2():
    result = CliRunner().invoke(main, ["info", "--robot", "nope.urdf"])
    assert result.exit_code == 2
    assert "nope.urdf" in result.output
