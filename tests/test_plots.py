"""The report's figures: labelled axes, failing samples marked, frames chosen, no leaks."""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable

import matplotlib
import numpy as np
import pytest
from matplotlib._pylab_helpers import Gcf
from matplotlib.axes._base import _AxesBase
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from quadc import plots
from quadc.check import CheckReport, Violation, run_checks
from tests.check_tables import flat_terrain, shift_table
from tests.report_tables import (
    DAMAGED_JOINT,
    DAMAGED_SAMPLES,
    clean_report,
    damaged_report,
    damaged_table,
    gap_compiled,
    relabelled,
)
from tests.tables import packaged_robot

FIGURES: dict[str, Callable[..., Figure]] = {
    "filmstrip": plots.filmstrip,
    "terrain_footholds": plots.terrain_footholds,
    "stability_torque": plots.stability_torque,
    "joints": plots.joints,
}
#: Axis labels each figure must carry, with their units.
LABELS: dict[str, set[str]] = {
    "filmstrip": set(),  # frames are captioned instead (see the filmstrip test)
    "terrain_footholds": {"z [m]", "x along the course [m]"},
    "stability_torque": {"stability margin [m]", "torque fraction [-]", "[Nm]", "time [s]"},
    "joints": {"LF: angle [rad]", "RH: angle [rad]", "|speed| [rad/s]", "[rpm]", "time [s]"},
}
#: The damaged stretch [s].
T0, T1 = DAMAGED_SAMPLES.start / 100, (DAMAGED_SAMPLES.stop - 1) / 100


@pytest.fixture(scope="module")
def clean() -> dict[str, Figure]:
    c = gap_compiled()
    return {
        name: make(c.trajectory, c.terrain, c.robot, clean_report(), thresholds=c.mission.limits)
        for name, make in FIGURES.items()
    }


@pytest.fixture(scope="module")
def damaged() -> dict[str, Figure]:
    c = gap_compiled()
    return {
        name: make(damaged_table(), c.terrain, c.robot, damaged_report())
        for name, make in FIGURES.items()
    }


def labels(fig: Figure) -> set[str]:
    """Every x and y axis label of a figure, secondary axes included."""
    found = set()
    for ax in fig.findobj(lambda a: isinstance(a, _AxesBase)):  # secondary axes too
        if isinstance(ax, _AxesBase):
            found |= {ax.get_xlabel(), ax.get_ylabel()}
    return found - {""}


def test_the_damage_is_a_joint_limit_violation_where_it_was_made() -> None:
    hits = [v for v in damaged_report().violations if v.kind == "joint_limit"]
    assert [(v.joint, v.time, v.time_end) for v in hits] == [(DAMAGED_JOINT, T0, T1)]


@pytest.mark.parametrize("name", FIGURES)
def test_each_figure_has_labelled_axes_with_units(clean: dict[str, Figure], name: str) -> None:
    fig = clean[name]
    assert isinstance(fig, Figure)
    assert LABELS[name] <= labels(fig)
    assert fig.get_suptitle().startswith("gap: ")


def test_filmstrip_frames_are_captioned_with_their_configuration(
    clean: dict[str, Figure],
) -> None:
    traj = gap_compiled().trajectory
    frames = plots.filmstrip_frames(traj, clean_report())
    captions = [ax.get_xlabel() for ax in clean["filmstrip"].axes if ax.get_visible()]
    assert len(captions) == len(frames) == plots.FILMSTRIP_FRAMES
    for frame, caption in zip(frames, captions, strict=True):
        name = str(traj.configuration[frame.sample]).replace("_", " ")
        assert caption.startswith(name)
        assert f"t = {traj.time[frame.sample]:.1f} s" in caption
        assert "x = " in caption and " m" in caption


@pytest.mark.parametrize("name", FIGURES)
def test_a_clean_report_marks_nothing(clean: dict[str, Figure], name: str) -> None:
    assert plots.violation_artists(clean[name]) == []


def _x_extent(artist: object) -> tuple[float, float] | None:
    """The time or x span an artist covers, from its data or its drawn extent."""
    if isinstance(artist, Line2D):
        x = np.asarray(artist.get_xdata(), dtype=float)
        return (float(x.min()), float(x.max())) if x.size else None
    if hasattr(artist, "get_x") and hasattr(artist, "get_width"):
        return float(artist.get_x()), float(artist.get_x() + artist.get_width())
    return None


@pytest.mark.parametrize("name", ["stability_torque", "joints"])
def test_time_figures_shade_the_damaged_stretch(damaged: dict[str, Figure], name: str) -> None:
    spans = [_x_extent(a) for a in plots.violation_artists(damaged[name])]
    assert any(s is not None and s[0] <= T0 and s[1] >= T1 for s in spans)


def test_the_damaged_joint_has_red_dots_on_its_own_curve(damaged: dict[str, Figure]) -> None:
    (ax,) = [a for a in damaged["joints"].axes if a.get_title() == f"{DAMAGED_JOINT} angle"]
    dots = [a for a in ax.lines if a.get_gid() == plots.VIOLATION_GID]
    assert dots
    t = np.concatenate([np.asarray(d.get_xdata(), dtype=float) for d in dots])
    q = np.concatenate([np.asarray(d.get_ydata(), dtype=float) for d in dots])
    at_limit = (t >= T0) & (t <= T1)
    assert at_limit.any() and np.all(q[at_limit] > gap_compiled().robot.upper[2])


def test_the_stability_band_names_each_failing_check(damaged: dict[str, Figure]) -> None:
    ticks = {t.get_text() for ax in damaged["stability_torque"].axes for t in ax.get_yticklabels()}
    kinds = {v.kind for v in damaged_report().violations}
    assert {f"fails: {k}" for k in kinds} <= ticks


def test_the_filmstrip_shows_the_damage_framed_red(damaged: dict[str, Figure]) -> None:
    traj = damaged_table()
    frames = plots.filmstrip_frames(traj, damaged_report())
    inside = [f for f in frames if T0 <= traj.time[f.sample] <= T1]
    assert inside and inside[0].reason == "check"
    k = [f.sample for f in frames].index(inside[0].sample)
    ax = [a for a in damaged["filmstrip"].axes if a.get_visible()][k]
    marks = [a for a in ax.get_children() if a.get_gid() == plots.VIOLATION_GID]
    texts = [a.get_text() for a in marks if hasattr(a, "get_text")]
    assert any("joint_limit" in t for t in texts)
    halos = [a for a in ax.lines if a.get_gid() == plots.VIOLATION_GID]
    assert halos  # the LF leg, whose joint fails, has a red halo


def test_the_footholds_figure_marks_the_body_path_and_the_leg(damaged: dict[str, Figure]) -> None:
    marks = plots.violation_artists(damaged["terrain_footholds"])
    assert marks
    x = damaged_table().base_position[DAMAGED_SAMPLES, 0]
    spans = [_x_extent(a) for a in marks]
    assert any(s is not None and s[0] <= x.min() + 1e-9 and s[1] >= x.max() - 1e-9 for s in spans)


def test_filmstrip_frames_include_every_switch_start_and_end() -> None:
    traj = gap_compiled().trajectory
    config = np.array(traj.configuration, dtype="<U20")
    config[1500:1800] = "switching"
    config[1800:4000] = "outward_standing"
    config[4000:4100] = "switching"  # back again: the switch ends at 4100
    table = relabelled(traj, configuration=config)
    frames = plots.filmstrip_frames(table)
    samples = [f.sample for f in frames]
    assert samples == sorted(set(samples))
    assert {0, 1800, 4100, traj.n - 1} <= set(samples)
    assert [f.reason for f in frames if f.sample in (1800, 4100)] == ["switch", "switch"]
    assert len(frames) == plots.FILMSTRIP_FRAMES
    gaps = np.diff(traj.time[samples])
    assert gaps.max() < 3 * gaps.mean()  # regular steps fill the rest evenly


def test_filmstrip_frames_never_exceed_the_maximum() -> None:
    traj = gap_compiled().trajectory
    config = np.array(traj.configuration, dtype="<U20")
    for k in range(100, traj.n - 100, 100):  # 75 switches
        config[k : k + 10] = "switching"
    frames = plots.filmstrip_frames(relabelled(traj, configuration=config))
    assert len(frames) == plots.FILMSTRIP_MAX_FRAMES
    assert frames[0].sample == 0 and frames[-1].sample == traj.n - 1


def test_pngs_are_byte_reproducible() -> None:
    c = gap_compiled()
    a, b = (
        plots.png_bytes(plots.terrain_footholds(c.trajectory, c.terrain, c.robot, clean_report()))
        for _ in range(2)
    )
    assert a == b and a.startswith(b"\x89PNG") and b"Software" not in a


def _raw(params: matplotlib.RcParams) -> dict[str, object]:
    """rcParams without resolving the backend (reading it would import pyplot)."""
    return {k: dict.__getitem__(params, k) for k in dict.keys(params)}


def test_figures_leave_no_global_state() -> None:
    c = gap_compiled()
    before = _raw(matplotlib.rcParams)
    managers = Gcf.get_num_fig_managers()
    plots.png_bytes(plots.stability_torque(c.trajectory, c.terrain, c.robot, clean_report()))
    assert Gcf.get_num_fig_managers() == managers  # no pyplot figure left open
    assert _raw(matplotlib.rcParams) == before


def test_drawing_never_imports_pyplot(monkeypatch: pytest.MonkeyPatch) -> None:
    assert not any(getattr(v, "__name__", "") == "matplotlib.pyplot" for v in vars(plots).values())
    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", None)  # importing it now fails
    table, terrain, robot = shift_table(), flat_terrain(), packaged_robot()
    report = run_checks(table, terrain, robot)
    for make in FIGURES.values():
        plots.png_bytes(make(table, terrain, robot, report))


def test_a_report_of_another_table_is_refused() -> None:
    c = gap_compiled()
    with pytest.raises(ValueError, match="stability_margin has 8 samples"):
        short = dataclasses.replace(
            clean_report(), series={k: v[:8] for k, v in clean_report().series.items()}
        )
        plots.stability_torque(c.trajectory, c.terrain, c.robot, short)


def _report_with(message: str) -> CheckReport:
    v = Violation("slip", 1.0, 1.5, "LF", None, 0.01, 0.001, message, 51)
    base = clean_report()
    return dataclasses.replace(
        base, ok=False, violations=[v], summary={**base.summary, "violations_by_kind": {"slip": 1}}
    )


def test_index_html_links_every_figure_and_escapes_messages() -> None:
    traj = gap_compiled().trajectory
    text = plots.index_html(traj, _report_with("LF <slid> & kept going"), source="gap.csv")
    for file in plots.FIGURE_FILES.values():
        assert f'src="{file}"' in text and f'href="{file}"' in text
    assert "LF &lt;slid&gt; &amp; kept going" in text and "<slid>" not in text
    assert "check failed: 1 violations (slip 1)" in text
    assert "<script" not in text and "http" not in text  # no script, no external resource
    assert "backward_standing" in text and f"{traj.duration:.2f} s" in text
