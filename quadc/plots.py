"""Figures for ``quadc report``: what an engineer looks at before a table goes to the robot.

Four figures, one function each, all drawn from the table, the terrain, the robot and the
checker's report (DESIGN §1: never from the plan):

- :func:`filmstrip`: side views of the robot on the terrain, like the paper's Figs. 15 and 17,
  at every configuration switch and at regular steps, each named by its configuration;
- :func:`terrain_footholds`: the course's profile with the body path and where each foot
  stood;
- :func:`joints`: the twelve joint angles against their limits and the joint speeds against
  the 15 rpm limit;
- :func:`stability_torque`: the static stability margin and the worst torque fraction against
  their thresholds, over the configuration and gait timeline.

Wherever the check fails, the failing samples are marked on every figure in red; every
artist that marks them has the gid :data:`VIOLATION_GID`, so that ``fig.findobj`` finds them
(:func:`violation_artists`).

The figures are plain :class:`matplotlib.figure.Figure` objects on an Agg canvas: no pyplot,
so no global figure registry to leak into or to close. Every figure is drawn under the same
fixed style (:func:`style`), whatever the user's matplotlibrc says, and :func:`png_bytes`
saves it with a fixed resolution and no ``Software`` tag, so the same table gives the same
bytes on every run. :func:`write_report` writes the four PNGs and an ``index.html`` (plain
HTML and CSS, no script, no external resource) with the plan read from the table's labels,
the check summary and the violations.

Views are from the robot's left (+y towards the viewer): x forward to the right, z up. The
left legs LF and LH are the near side, drawn solid; the right legs RF and RH are the far side,
drawn lighter behind the body.
"""

from __future__ import annotations

import contextlib
import html
import io
import math
import textwrap
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection, PatchCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Polygon, Rectangle
from numpy.typing import ArrayLike

from quadc import __version__
from quadc.check import CheckReport, Violation
from quadc.check.violation import KINDS, UNITS, runs
from quadc.configurations import CONFIGURATION_NAMES
from quadc.exceptions import InputError
from quadc.io.files import refuse_existing, write_atomic
from quadc.limits import DEFAULT_THRESHOLDS, Thresholds
from quadc.robot import JOINT_KINDS, LEGS, Kinematics, Robot
from quadc.summary import configuration_sequence, configuration_timeline, gait_timeline
from quadc.terrain import FLOOR_MARGIN, Box, Terrain
from quadc.trajectory import GAITS, Trajectory

#: The gid of every artist that marks failing samples.
VIOLATION_GID = "violation"
#: Resolution of the saved PNGs [dots per inch]; with the figure sizes below, 1400–1600 px wide.
DPI = 100
#: The report's files, in the order :func:`write_report` returns them.
FIGURE_FILES: dict[str, str] = {
    "filmstrip": "filmstrip.png",
    "terrain_footholds": "terrain_footholds.png",
    "stability_torque": "stability_torque.png",
    "joints": "joints.png",
}
INDEX_FILE = "index.html"
#: Frames of the filmstrip: the target count, and the most it ever shows.
FILMSTRIP_FRAMES = 16
FILMSTRIP_MAX_FRAMES = 24
#: Frames per filmstrip row.
FILMSTRIP_COLUMNS = 4
#: Width of the course each filmstrip frame shows, centred on the body [m]: the 0.72 m body
#: and a sprawled leg's reach on either side.
FRAME_WIDTH = 1.8
#: At most this many filmstrip frames are added at the start of failing stretches.
FAILURE_FRAMES = 4

#: Colours: one per leg (also the near/far pair's shade), the failing samples, the
#: configurations and gaits of the timeline band, the terrain's kinds of box.
LEG_COLORS: dict[str, str] = {"LF": "#1f77b4", "RF": "#ff7f0e", "LH": "#2ca02c", "RH": "#9467bd"}
FAIL_COLOR = "#d62728"
CONFIG_COLORS: dict[str, str] = {
    "outward_standing": "#66c2a5",
    "inward_standing": "#fc8d62",
    "forward_standing": "#8da0cb",
    "backward_standing": "#e78ac3",
    "sprawling": "#a6d854",
    "switching": "#d9d9d9",
}
GAIT_COLORS: dict[str, str] = {
    "stand": "#f2f2f2",
    "walking": "#ffd92f",
    "climbing": "#e5c494",
    "crawling": "#80b1d3",
    "transition": "#bdbdbd",
}
TERRAIN_COLORS: dict[str, str] = {
    "ground": "#d3ccbd",
    "flat": "#d3ccbd",
    "tread": "#d3ccbd",
    "slope": "#d3ccbd",
    "slope_fill": "#d3ccbd",
    "doorsill": "#b8895a",
    "case_wall": "#9c6b3c",
    "sand": "#ecd49a",
    "stones_case": "#b5ad9d",
    "hole": "#4d4d4d",
    "stone": "#6e6e6e",
}
_TERRAIN_EDGE = "#7d7466"
_BODY_COLOR = "#4a5568"
_WHEEL_COLOR = "#333333"
_JOINT_KIND_COLORS: dict[str, str] = {"HAA": "#8c564b", "HFE": "#e377c2", "KFE": "#17becf"}
_NEAR = ("LF", "LH")
_FAR = ("RF", "RH")

#: The fixed style every figure is drawn and saved under.
_STYLE: dict[str, Any] = {
    "font.family": "DejaVu Sans",
    "font.size": 9.0,
    "axes.titlesize": 10.0,
    "axes.labelsize": 9.0,
    "xtick.labelsize": 8.0,
    "ytick.labelsize": 8.0,
    "legend.fontsize": 8.0,
    "figure.titlesize": 12.0,
    "axes.grid": False,
    "lines.solid_capstyle": "round",
    "path.simplify": True,
    "svg.hashsalt": "quadc",
}


@contextlib.contextmanager
def style() -> Iterator[None]:
    """Draw under matplotlib's defaults plus quadc's fixed style, whatever the matplotlibrc."""
    with matplotlib.rc_context():
        matplotlib.rcdefaults()
        matplotlib.rcParams.update(_STYLE)  # type: ignore[arg-type]  # keys typed as literals
        yield


def _figure(width: float, height: float) -> Figure:
    """A figure of ``width`` × ``height`` [in] on its own Agg canvas, laid out by constraint."""
    fig = Figure(figsize=(width, height), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def png_bytes(fig: Figure) -> bytes:
    """The figure as PNG bytes: :data:`DPI`, no ``Software`` tag, so byte-reproducible."""
    buffer = io.BytesIO()
    with style():
        fig.savefig(buffer, format="png", dpi=DPI, metadata={"Software": None})
    return buffer.getvalue()


def violation_artists(fig: Figure) -> list[Artist]:
    """Every artist of ``fig`` that marks failing samples (gid :data:`VIOLATION_GID`)."""
    return list(fig.findobj(lambda a: a.get_gid() == VIOLATION_GID))


# ---- reading the table ------------------------------------------------------------------


def configuration_changes(trajectory: Trajectory) -> list[int]:
    """Samples where the configuration label changes to a configuration (not ``switching``).

    A switch shows as ``switching`` samples between two configurations; the sample where it
    ends is the one named here, whether or not the configuration after it differs from the
    one before (a per-leg knee flip keeps the label).
    """
    config = trajectory.configuration
    k = np.flatnonzero((config[1:] != config[:-1]) & (config[1:] != "switching")) + 1
    return [int(i) for i in k]


def violation_samples(trajectory: Trajectory, violation: Violation) -> tuple[int, int]:
    """First and last sample (inclusive) of a violation's stretch."""
    time = trajectory.time
    tol = 0.25 * trajectory.dt
    a = int(np.searchsorted(time, violation.time - tol))
    b = int(np.searchsorted(time, violation.time_end + tol)) - 1
    return min(a, trajectory.n - 1), max(min(b, trajectory.n - 1), a)


def failing_mask(
    trajectory: Trajectory,
    report: CheckReport,
    *,
    kinds: Sequence[str] | None = None,
    joint: str | None = None,
) -> np.ndarray:
    """Samples inside a violation (N,) bool, optionally only of some kinds or one joint."""
    mask = np.zeros(trajectory.n, dtype=bool)
    for v in report.violations:
        if kinds is not None and v.kind not in kinds:
            continue
        if joint is not None and v.joint != joint:
            continue
        a, b = violation_samples(trajectory, v)
        mask[a : b + 1] = True
    return mask


def failing_spans(trajectory: Trajectory, report: CheckReport) -> list[tuple[int, int]]:
    """Merged stretches of failing samples, as (first, last) sample pairs, in time order."""
    starts, stops = runs(failing_mask(trajectory, report))
    return [(int(a), int(b) - 1) for a, b in zip(starts, stops, strict=True)]


def _failure_samples(trajectory: Trajectory, report: CheckReport) -> list[int]:
    """First samples of the violations worth a filmstrip frame, most telling first.

    The first violation of each kind (in the checker's order of kinds), then the others in
    time order, so that a check failing all along does not hide a short failure of another.
    """
    order = {kind: i for i, kind in enumerate(KINDS)}
    seen: set[str] = set()
    first: list[tuple[int, float, int]] = []
    rest: list[tuple[float, int]] = []
    for v in report.violations:
        a, _ = violation_samples(trajectory, v)
        if v.kind in seen:
            rest.append((v.time, a))
        else:
            seen.add(v.kind)
            first.append((order.get(v.kind, len(order)), v.time, a))
    samples = [a for *_, a in sorted(first)] + [a for _, a in sorted(rest)]
    return list(dict.fromkeys(samples))


def _legs_at(trajectory: Trajectory, report: CheckReport, k: int) -> set[str]:
    """The legs that a violation at sample k names (by leg, joint, edge or contact list)."""
    legs: set[str] = set()
    for v in report.violations:
        a, b = violation_samples(trajectory, v)
        if not a <= k <= b:
            continue
        who = v.joint or v.leg or ""
        legs |= {leg for leg in LEGS if leg in who}
    return legs


def _leg_failing(trajectory: Trajectory, report: CheckReport, leg: str) -> np.ndarray:
    """Samples inside a violation that names ``leg`` (N,) bool."""
    mask = np.zeros(trajectory.n, dtype=bool)
    for v in report.violations:
        if leg in (v.joint or v.leg or ""):
            a, b = violation_samples(trajectory, v)
            mask[a : b + 1] = True
    return mask


def _kinds_at(trajectory: Trajectory, report: CheckReport, k: int) -> list[str]:
    """The kinds of violation that sample k is inside, in the checker's order."""
    kinds: list[str] = []
    for v in report.violations:
        a, b = violation_samples(trajectory, v)
        if a <= k <= b and v.kind not in kinds:
            kinds.append(v.kind)
    return kinds


def _footholds(trajectory: Trajectory, robot: Robot) -> dict[str, np.ndarray]:
    """Where each foot stood: leg → (M, 4) rows of foot x, z [m], first and last sample."""
    rows: dict[str, list[tuple[int, int]]] = {}
    middles: list[int] = []
    for i, leg in enumerate(LEGS):
        starts, stops = runs(trajectory.contacts[:, i])
        rows[leg] = [(int(a), int(b) - 1) for a, b in zip(starts, stops, strict=True)]
        middles += [(a + b) // 2 for a, b in rows[leg]]
    out: dict[str, np.ndarray] = {leg: np.zeros((0, 4)) for leg in LEGS}
    if not middles:
        return out
    samples = np.array(sorted(set(middles)))
    kin = robot.kinematics(
        trajectory.base_position[samples],
        trajectory.base_quat[samples],
        trajectory.joints[samples],
    )
    where = {int(k): j for j, k in enumerate(samples)}
    for leg in LEGS:
        foot = kin.positions[f"{leg}_FOOT"]
        out[leg] = np.array(
            [
                (foot[where[(a + b) // 2], 0], foot[where[(a + b) // 2], 2], a, b)
                for a, b in rows[leg]
            ]
        ).reshape(-1, 4)
    return out


# ---- drawing helpers --------------------------------------------------------------------


def _box_outline(box: Box) -> np.ndarray:
    """A terrain box's outline in the side view (x, z) (K, 2) [m]; boxes turn about y or z."""
    center, half, rot = box.center, box.half_extents, box.rotation
    if abs(rot[2, 2]) > 1.0 - 1e-12:  # upright (possibly yawed): a rectangle in x, z
        hx = abs(rot[0, 0]) * half[0] + abs(rot[0, 1]) * half[1]
        hz = half[2]
        x, z = center[0], center[2]
        return np.array([[x - hx, z - hz], [x + hx, z - hz], [x + hx, z + hz], [x - hx, z + hz]])
    corners = np.array([[sx, 0.0, sz] for sx, sz in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    world = center + (rot @ (corners * half).T).T  # pitched about y: its x-z face
    return world[:, [0, 2]]


def _draw_terrain(ax: Axes, terrain: Terrain, x_range: tuple[float, float]) -> None:
    """Fill the course's solid boxes and the stones, and outline the support surface.

    The boxes are filled without edges (neighbouring columns and a slope's pitched box
    overlap) and the surface is drawn once on top, from :meth:`Terrain.height` sampled
    densely and at both sides of every edge, over ``x_range`` [m].
    """
    patches, colors, stone_patches = [], [], []
    slopes, slope_colors = [], []
    for box in terrain.boxes():
        poly = Polygon(_box_outline(box), closed=True)
        color = TERRAIN_COLORS.get(box.kind, TERRAIN_COLORS["ground"])
        if box.kind == "stone":
            stone_patches.append(poly)
        elif box.kind == "slope":  # under the columns, which hide its square ends
            slopes.append(poly)
            slope_colors.append(color)
        else:
            patches.append(poly)
            colors.append(color)
    for group, face, z in ((slopes, slope_colors, 0.9), (patches, colors, 1.0)):
        if group:
            ax.add_collection(
                PatchCollection(group, facecolors=face, edgecolors=face, linewidths=0.3, zorder=z)
            )
    lo, hi = x_range
    kinks = [e.x for e in terrain.edges] + [p.x0 for p in terrain.placed] + [terrain.end_x]
    inside = np.array([x for x in kinks if lo < x < hi], dtype=float)
    xs = np.sort(np.concatenate([np.linspace(lo, hi, 4001), inside - 1e-9, inside]))
    ax.plot(xs, terrain.height(xs), color=_TERRAIN_EDGE, lw=0.9, zorder=1.2)
    if stone_patches:
        ax.add_collection(
            PatchCollection(
                stone_patches,
                facecolors=TERRAIN_COLORS["stone"],
                edgecolors="#3d3d3d",
                linewidths=0.3,
                alpha=0.8,
                zorder=1.5,
            )
        )


def _side(p: np.ndarray) -> np.ndarray:
    """World points (..., 3) → side-view points (..., 2): x, z."""
    return np.asarray(p)[..., [0, 2]]


def _robot_points(kin: Kinematics, j: int, robot: Robot) -> np.ndarray:
    """Every drawn point of the robot at sample j of ``kin``, side view (K, 2) [m]."""
    names = [n for n in kin.positions if n != "base"]
    pts = [_side(kin.positions[n][j]) for n in names]
    half = 0.5 * robot.body_size
    rot = kin.rotations["base"][j]
    for sx in (-1, 1):
        for sz in (-1, 1):
            pts.append(_side(kin.positions["base"][j] + rot @ (half * [sx, 0.0, sz])))
    return np.array(pts)


def _draw_robot(
    ax: Axes, kin: Kinematics, j: int, robot: Robot, failing: frozenset[str] = frozenset()
) -> None:
    """The robot at sample j of ``kin`` from forward kinematics, in the side view.

    Args:
        ax: the axes, in world x and z [m], equal aspect.
        kin: forward kinematics of some samples.
        j: which of them.
        robot: the robot (body size, foot and wheel radii).
        failing: legs to draw with a red halo (a violation names them).
    """
    chain = ("HIP", "THIGH", "SHANK", "FOOT")

    def leg_line(leg: str, near: bool) -> None:
        pts = np.array([_side(kin.positions[f"{leg}_{link}"][j]) for link in chain])
        color = LEG_COLORS[leg]
        alpha = 1.0 if near else 0.45
        z = 6 if near else 3
        if leg in failing:
            ax.plot(
                pts[:, 0],
                pts[:, 1],
                color=FAIL_COLOR,
                lw=8.0,
                alpha=0.45,
                zorder=z - 0.1,
                gid=VIOLATION_GID,
                solid_capstyle="round",
            )
        ax.plot(pts[:, 0], pts[:, 1], color=color, lw=3.0 if near else 2.4, alpha=alpha, zorder=z)
        ax.plot(*pts[2], "o", ms=3.5, color="white", mec=color, mew=1.0, alpha=alpha, zorder=z)
        ax.add_patch(
            Circle(
                tuple(pts[3]),
                robot.foot_radius,
                facecolor=color,
                edgecolor="black" if near else color,
                lw=0.6,
                alpha=alpha,
                zorder=z + 0.5,
            )
        )

    for leg in _FAR:
        leg_line(leg, near=False)
    for leg in LEGS:
        ax.add_patch(
            Circle(
                tuple(_side(kin.positions[f"{leg}_WHEEL"][j])),
                robot.wheel_radius,
                facecolor=_WHEEL_COLOR,
                edgecolor="black",
                lw=0.5,
                zorder=4,
            )
        )
    half = 0.5 * robot.body_size
    rot = kin.rotations["base"][j]
    base = kin.positions["base"][j]
    corners = [
        _side(base + rot @ (half * [sx, 0.0, sz]))
        for sx, sz in ((-1, -1), (1, -1), (1, 1), (-1, 1))
    ]
    ax.add_patch(
        Polygon(
            np.array(corners),
            closed=True,
            facecolor=_BODY_COLOR,
            edgecolor="black",
            lw=0.8,
            zorder=5,
        )
    )
    nose = _side(base + rot @ (half * [0.8, 0.0, 0.0]))  # an arrow on the body: forward
    tail = _side(base + rot @ (half * [0.3, 0.0, 0.0]))
    ax.annotate(
        "",
        xy=tuple(nose),
        xytext=tuple(tail),
        arrowprops={"arrowstyle": "->", "color": "white", "lw": 1.2},
        zorder=5.5,
    )
    for leg in _NEAR:
        leg_line(leg, near=True)


def _mark_spans(ax: Axes, trajectory: Trajectory, spans: Sequence[tuple[int, int]]) -> None:
    """Shade the failing stretches of a time axis red (at least 0.4 % of the duration wide)."""
    time, dt = trajectory.time, trajectory.dt
    least = 0.004 * max(trajectory.duration, dt)
    for a, b in spans:
        t0, t1 = time[a] - 0.5 * dt, time[b] + 0.5 * dt
        if t1 - t0 < least:
            mid = 0.5 * (t0 + t1)
            t0, t1 = mid - 0.5 * least, mid + 0.5 * least
        ax.axvspan(t0, t1, color=FAIL_COLOR, alpha=0.18, lw=0, zorder=0.5, gid=VIOLATION_GID)


def _mark_points(
    ax: Axes, x: np.ndarray, y: np.ndarray, mask: np.ndarray, limit: int = 600
) -> None:
    """Red dots on the failing samples of a curve (evenly thinned to at most ``limit``)."""
    k = np.flatnonzero(mask & np.isfinite(y))
    if k.size == 0:
        return
    if k.size > limit:
        k = k[np.linspace(0, k.size - 1, limit).round().astype(int)]
    ax.plot(x[k], y[k], ".", ms=4, color=FAIL_COLOR, zorder=7, gid=VIOLATION_GID, linestyle="none")


def _series(trajectory: Trajectory, report: CheckReport, name: str) -> np.ndarray:
    """A per-sample curve of the report, which must be the report on this table.

    Raises:
        ValueError: the report has no such series, or it is of another length.
    """
    if name not in report.series:
        raise ValueError(f"the check report has no series {name!r}")
    values = np.asarray(report.series[name], dtype=float)
    if values.shape != (trajectory.n,):
        raise ValueError(
            f"the check report's {name} has {values.shape[0]} samples but the table has "
            f"{trajectory.n}: draw a table with the report on it"
        )
    return values


def _rad_s_to_rpm(w: ArrayLike) -> np.ndarray:
    return np.asarray(w, dtype=float) * (60.0 / (2.0 * math.pi))


def _rpm_to_rad_s(n: ArrayLike) -> np.ndarray:
    return np.asarray(n, dtype=float) * (2.0 * math.pi / 60.0)


def _fail_handle() -> Patch:
    return Patch(facecolor=FAIL_COLOR, alpha=0.35, label="check fails")


def _timeline(
    ax: Axes,
    trajectory: Trajectory,
    report: CheckReport | None = None,
    *,
    labels: bool = True,
) -> int:
    """The configuration and gait of every sample as coloured rows over time [s].

    With a report, one more row per kind of violation, red where that check fails, so that
    the figure says which check fails when.

    Args:
        ax: the axes, whose x is time [s].
        trajectory: the table.
        report: the checker's report; None for the configuration and gait rows only.
        labels: name the rows on the y axis.

    Returns:
        The number of rows drawn.
    """
    dt = trajectory.dt
    span = max(trajectory.duration, dt)
    present = {v.kind for v in report.violations} if report is not None else set()
    kinds = [k for k in KINDS if k in present]
    rows = 2 + len(kinds)
    names = ["configuration", "gait", *(f"fails: {k}" for k in kinds)]
    timelines = (configuration_timeline(trajectory), gait_timeline(trajectory))
    for row, (timeline, colors) in enumerate(
        zip(timelines, (CONFIG_COLORS, GAIT_COLORS), strict=True)
    ):
        y = rows - 1 - row
        merged = [(r.start - 0.5 * dt, r.end + 0.5 * dt, r.label) for r in timeline]
        for t0, t1, label in merged:
            ax.broken_barh(
                [(max(t0, 0.0), t1 - max(t0, 0.0))],
                (y + 0.08, 0.84),
                facecolors=colors.get(label, "#ffffff"),
                edgecolors="white",
                lw=0.5,
            )
            if _fits(ax, label, (t1 - max(t0, 0.0)) / span):
                ax.text(
                    0.5 * (t0 + t1),
                    y + 0.5,
                    label.replace("_", " "),
                    ha="center",
                    va="center",
                    fontsize=7,
                    clip_on=True,
                )
    if report is not None:
        for i, kind in enumerate(kinds):
            starts, stops = runs(failing_mask(trajectory, report, kinds=(kind,)))
            bars = [
                (trajectory.time[a] - 0.5 * dt, max(float(b - a) * dt, 0.004 * span))
                for a, b in zip(starts, stops, strict=True)
            ]
            ax.broken_barh(
                bars, (rows - 3 - i + 0.15, 0.7), facecolors=FAIL_COLOR, gid=VIOLATION_GID
            )
    ax.set_ylim(0, rows)
    ax.set_yticks([rows - 0.5 - i for i in range(rows)], names if labels else [""] * rows)
    for tick in ax.get_yticklabels()[2:]:
        tick.set_color(FAIL_COLOR)
    ax.tick_params(axis="y", length=0)
    for spine in ("top", "right", "left"):
        ax.spines[spine].set_visible(False)
    return rows


def _fits(ax: Axes, label: str, fraction: float, fontsize: float = 7.0) -> bool:
    """Whether ``label`` fits in ``fraction`` of the axes' width (DejaVu Sans, ~0.6 em/char)."""
    fig = ax.get_figure(root=True)
    width_pt = ax.get_position().width * fig.get_figwidth() * 72.0 if fig is not None else 0.0
    return fraction * width_pt > 0.62 * fontsize * len(label) + 6.0


def _row_major(handles: Sequence[Artist], ncols: int) -> list[Artist]:
    """Legend handles reordered so that matplotlib's column-major fill reads row by row."""
    rows = math.ceil(len(handles) / ncols)
    grid = [list(handles[r * ncols : (r + 1) * ncols]) for r in range(rows)]
    return [grid[r][c] for c in range(ncols) for r in range(rows) if c < len(grid[r])]


def _timeline_legend(fig: Figure, trajectory: Trajectory, extra: Sequence[Artist] = ()) -> None:
    """A legend under the figure naming the colours of the configurations and gaits used."""
    used_config = [c for c in (*CONFIGURATION_NAMES, "switching") if c in trajectory.configuration]
    used_gait = [g for g in GAITS if g in trajectory.gait]
    handles: list[Artist] = [
        Patch(facecolor=CONFIG_COLORS[c], label=c.replace("_", " ")) for c in used_config
    ]
    handles += [
        Patch(facecolor=GAIT_COLORS[g], edgecolor="#999999", label=f"{g} (gait)") for g in used_gait
    ]
    handles += list(extra)
    ncols = len(handles) if len(handles) <= 11 else math.ceil(len(handles) / 2)
    fig.legend(
        handles=_row_major(handles, ncols),
        loc="outside lower center",
        ncols=ncols,
        frameon=False,
    )


# ---- the figures ------------------------------------------------------------------------


@dataclass(frozen=True)
class Frame:
    """One filmstrip frame.

    Attributes:
        sample: the sample it shows.
        reason: ``start``, ``switch`` (a configuration switch ends here), ``check`` (a failing
            stretch starts here), ``step`` (a regular step) or ``end``.
    """

    sample: int
    reason: str


def filmstrip_frames(
    trajectory: Trajectory,
    report: CheckReport | None = None,
    *,
    frames: int = FILMSTRIP_FRAMES,
    max_frames: int = FILMSTRIP_MAX_FRAMES,
) -> list[Frame]:
    """Which samples the filmstrip shows, in time order.

    The first and last samples, each configuration switch (:func:`configuration_changes`),
    the start of up to :data:`FAILURE_FRAMES` failing stretches, then regular steps: the
    remaining frames up to ``frames`` are shared among the intervals between those in
    proportion to their length, and spaced evenly within each. Never more than
    ``max_frames``: when the events alone are more, they are thinned evenly.

    Args:
        trajectory: the table.
        report: the checker's report; None to leave failures out.
        frames: the number of frames wanted [-].
        max_frames: the most frames ever shown [-].
    """
    n = trajectory.n
    events: dict[int, str] = {}
    for k in configuration_changes(trajectory):
        events.setdefault(k, "switch")
    if report is not None:
        # Failure frames at least 2 % of the duration (and 0.5 s) from any other frame.
        near = max(0.02 * trajectory.duration, 0.5) * trajectory.rate_hz
        taken = [0, n - 1, *events]
        added = 0
        for a in _failure_samples(trajectory, report):
            if added == FAILURE_FRAMES:
                break
            if all(abs(a - b) >= near for b in taken):
                events[a] = "check"
                taken.append(a)
                added += 1
    events.pop(0, None)
    events.pop(n - 1, None)
    middle = sorted(events)
    room = max(max_frames - 2, 0)
    if len(middle) > room:
        pick: list[int] = np.linspace(0, len(middle) - 1, room).round().astype(int).tolist()
        middle = [middle[i] for i in pick] if room else []
    chosen = {0: "start", **{k: events[k] for k in middle}, n - 1: "end"}
    fixed = sorted(chosen)
    slots = max(min(frames, max_frames) - len(fixed), 0)
    time = trajectory.time
    gaps = np.diff(time[fixed])
    if slots and gaps.sum() > 0:
        ideal = slots * gaps / gaps.sum()
        count = np.floor(ideal).astype(int)
        rest = slots - int(count.sum())
        order = np.argsort(-(ideal - count), kind="stable")
        count[order[:rest]] += 1
        for i, m in enumerate(count):
            t0, g = time[fixed[i]], gaps[i]
            for j in range(m):
                k = round(float(t0 + (j + 1) * g / (m + 1)) * trajectory.rate_hz)
                chosen.setdefault(min(max(k, 0), n - 1), "step")
    return [Frame(k, chosen[k]) for k in sorted(chosen)]


def _next_configuration(trajectory: Trajectory, k: int) -> str | None:
    """The first configuration label after sample k that is not ``switching``."""
    after = np.flatnonzero(trajectory.configuration[k:] != "switching")
    return str(trajectory.configuration[k + after[0]]) if after.size else None


def filmstrip(
    trajectory: Trajectory,
    terrain: Terrain,
    robot: Robot,
    report: CheckReport | None = None,
    *,
    thresholds: Thresholds = DEFAULT_THRESHOLDS,
    frames: int = FILMSTRIP_FRAMES,
) -> Figure:
    """Side views of the robot on the terrain at the configuration switches and regular steps.

    The paper's Figs. 15 and 17 as an engineer would draw them: legs from forward
    kinematics (hip → HFE → knee → foot, feet as spheres of the foot radius), the body as a
    box of the URDF's length and height at the base pose, the wheels, and the course's boxes
    with the stones. All frames share one scale and are :data:`FRAME_WIDTH` wide, centred
    on the body; under each, its configuration, gait, time and body x. A frame inside a
    failing stretch is framed red and names what fails.

    Args:
        trajectory: the table.
        terrain: the course it runs on.
        robot: the robot it drives.
        report: the checker's report; None to mark nothing.
        thresholds: the check thresholds (unused here; every figure takes them).
        frames: the number of frames wanted (see :func:`filmstrip_frames`).

    Returns:
        The figure.
    """
    del thresholds
    chosen = filmstrip_frames(trajectory, report, frames=frames)
    samples = np.array([f.sample for f in chosen])
    kin = robot.kinematics(
        trajectory.base_position[samples], trajectory.base_quat[samples], trajectory.joints[samples]
    )
    # One height for every frame: the tallest robot plus the terrain under it.
    half_w = 0.5 * FRAME_WIDTH
    lows, highs = [], []
    for j, k in enumerate(samples):
        pts = _robot_points(kin, j, robot)
        xs = np.linspace(
            trajectory.base_position[k, 0] - half_w, trajectory.base_position[k, 0] + half_w, 181
        )
        ground = np.where(terrain.is_hole(xs), np.nan, terrain.top(xs))
        low = min(float(pts[:, 1].min()) - robot.foot_radius, float(np.nanmin(ground)))
        high = max(float(pts[:, 1].max()) + robot.foot_radius, float(np.nanmax(ground)))
        lows.append(low - 0.08)
        highs.append(high + 0.06)
    height = max(h - lo for lo, h in zip(lows, highs, strict=True))
    height = max(height, 0.6)

    columns = min(FILMSTRIP_COLUMNS, len(chosen))
    rows = math.ceil(len(chosen) / columns)
    frame_in = 15.0 / columns
    fig = _figure(16.0, 0.9 + rows * (frame_in * height / FRAME_WIDTH + 0.62))
    with style():
        axes = fig.subplots(rows, columns, squeeze=False)
        for ax in axes.flat[len(chosen) :]:
            ax.set_visible(False)
        for j, (frame, ax) in enumerate(zip(chosen, axes.flat, strict=False)):
            k = frame.sample
            bx = float(trajectory.base_position[k, 0])
            _draw_terrain(ax, terrain, (bx - half_w, bx + half_w))
            legs = _legs_at(trajectory, report, k) if report is not None else set()
            _draw_robot(ax, kin, j, robot, frozenset(legs))
            ax.set_xlim(bx - half_w, bx + half_w)
            ax.set_ylim(lows[j], lows[j] + height)
            ax.set_aspect("equal", adjustable="box")
            ax.set_xticks(
                np.arange(math.ceil((bx - half_w) / 0.5), math.floor((bx + half_w) / 0.5) + 1) * 0.5
            )
            ax.tick_params(axis="x", length=3, pad=1, labelsize=7, colors="#555555")
            ax.tick_params(axis="y", left=False, labelleft=False)
            config = str(trajectory.configuration[k])
            if config == "switching":
                target = _next_configuration(trajectory, k)
                name = f"switching → {target.replace('_', ' ')}" if target else "switching"
            else:
                name = config.replace("_", " ")
            ax.set_xlabel(
                f"{name}\n{trajectory.gait[k]}, t = {trajectory.time[k]:.1f} s, x = {bx:.2f} m",
                fontsize=9,
                labelpad=2,
            )
            if frame.reason == "switch":
                ax.xaxis.label.set_fontweight("bold")
            kinds = _kinds_at(trajectory, report, k) if report is not None else []
            if kinds:
                for spine in ax.spines.values():
                    spine.set_edgecolor(FAIL_COLOR)
                    spine.set_linewidth(2.5)
                ax.add_patch(
                    Rectangle(
                        (0, 0),
                        1,
                        1,
                        transform=ax.transAxes,
                        fill=False,
                        edgecolor=FAIL_COLOR,
                        lw=2.5,
                        gid=VIOLATION_GID,
                        zorder=10,
                        clip_on=False,
                    )
                )
                ax.text(
                    0.02,
                    0.97,
                    textwrap.fill("fails: " + ", ".join(kinds), 48),
                    transform=ax.transAxes,
                    ha="left",
                    va="top",
                    fontsize=8,
                    color="white",
                    bbox={"facecolor": FAIL_COLOR, "edgecolor": "none", "pad": 2},
                    zorder=11,
                    gid=VIOLATION_GID,
                )
        handles: list[Artist] = [
            Line2D(
                [],
                [],
                color=LEG_COLORS[leg],
                lw=3.0 if leg in _NEAR else 2.4,
                alpha=1.0 if leg in _NEAR else 0.45,
                label=f"{leg} ({'near' if leg in _NEAR else 'far'} side)",
            )
            for leg in LEGS
        ]
        if report is not None and not report.ok:
            handles.append(
                Patch(facecolor="none", edgecolor=FAIL_COLOR, lw=2.5, label="check fails")
            )
        fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), frameon=False)
        fig.suptitle(
            f"{trajectory.meta.mission}: side view from the left, x forward →, "
            f"frames {FRAME_WIDTH:g} m wide, bold = a configuration switch ends",
        )
    return fig


def terrain_footholds(
    trajectory: Trajectory,
    terrain: Terrain,
    robot: Robot,
    report: CheckReport | None = None,
    *,
    thresholds: Thresholds = DEFAULT_THRESHOLDS,
) -> Figure:
    """The course's profile with the body path and the footholds of each leg.

    Top: the terrain in the side view (true scale), the segments named along the top, the
    base path coloured by configuration, and each stance's foot centre. Bottom: one row per
    leg with its footholds along x, so that the legs' placements can be compared. Failing
    samples are red dots on the body path and red bands over their x in the rows; a stance
    that a violation names (by its leg or one of its joints) is ringed red.

    Args:
        trajectory: the table.
        terrain: the course it runs on.
        robot: the robot it drives.
        report: the checker's report; None to mark nothing.
        thresholds: the check thresholds (unused here; every figure takes them).

    Returns:
        The figure.
    """
    del thresholds
    base = trajectory.base_position
    holds = _footholds(trajectory, robot)
    xs_all = [base[:, 0]] + [h[:, 0] for h in holds.values()]
    x_lo = float(min(a.min() for a in xs_all if a.size)) - 0.5
    x_hi = float(max(a.max() for a in xs_all if a.size)) + 0.5
    grid = np.linspace(x_lo, x_hi, 2001)
    ground = np.where(terrain.is_hole(grid), np.nan, terrain.top(grid))
    z_lo = float(np.nanmin(ground)) - FLOOR_MARGIN  # the boxes reach at least this low
    z_hi = float(max(base[:, 2].max() + 0.5 * robot.body_size[2], np.nanmax(ground))) + 0.12
    length = x_hi - x_lo
    width = 15.0
    profile_h = float(np.clip(width * (z_hi - z_lo) / length, 2.2, 6.0))
    fig = _figure(16.0, profile_h + 2.8)
    with style():
        top, strip = fig.subplots(2, 1, sharex=True, height_ratios=[profile_h, 1.3])
        _draw_terrain(top, terrain, (x_lo, x_hi))
        for p in terrain.placed:
            for ax in (top, strip):
                ax.axvline(p.x0, color="#999999", lw=0.6, ls=":", zorder=0.8)
        # The body path, coloured by configuration.
        points = base[:, [0, 2]]
        segments = np.stack([points[:-1], points[1:]], axis=1)
        colors = [CONFIG_COLORS.get(str(c), "#000000") for c in trajectory.configuration[:-1]]
        top.add_collection(LineCollection(list(segments), colors=colors, linewidths=4.0, zorder=3))
        top.plot(points[:, 0], points[:, 1], color="black", lw=0.6, zorder=3.5)
        markers = {"LF": ("o", True), "RF": ("o", False), "LH": ("s", True), "RH": ("s", False)}
        for i, leg in enumerate(LEGS):
            h = holds[leg]
            marker, filled = markers[leg]
            color = LEG_COLORS[leg]
            face = color if filled else "none"
            top.plot(
                h[:, 0],
                h[:, 1],
                marker,
                ms=5,
                mfc=face,
                mec=color,
                mew=1.2,
                ls="none",
                zorder=4,
                label=f"{leg} foothold",
            )
            strip.plot(
                h[:, 0],
                np.full(h.shape[0], 3 - i),
                marker,
                ms=6,
                mfc=face,
                mec=color,
                mew=1.2,
                ls="none",
                zorder=4,
            )
            if report is not None and h.size:
                bad = _leg_failing(trajectory, report, leg)
                hit = np.array([bad[int(a) : int(b) + 1].any() for a, b in h[:, 2:]])
                if hit.any():  # the stances of this leg that a violation names
                    strip.plot(
                        h[hit, 0],
                        np.full(int(hit.sum()), 3 - i),
                        "o",
                        ms=12,
                        mfc="none",
                        mec=FAIL_COLOR,
                        mew=1.6,
                        ls="none",
                        zorder=5,
                        gid=VIOLATION_GID,
                    )
        if report is not None:
            mask = failing_mask(trajectory, report)
            _mark_points(top, base[:, 0], base[:, 2], mask)
            for a, b in failing_spans(trajectory, report):
                x0, x1 = float(base[a : b + 1, 0].min()), float(base[a : b + 1, 0].max())
                pad = max(0.0, 0.01 - 0.5 * (x1 - x0))
                strip.axvspan(
                    x0 - pad,
                    x1 + pad,
                    color=FAIL_COLOR,
                    alpha=0.25,
                    lw=0,
                    gid=VIOLATION_GID,
                    zorder=0.5,
                )
        top.set_xlim(x_lo, x_hi)
        top.set_ylim(z_lo, z_hi)
        top.set_aspect("equal", adjustable="box")
        top.set_ylabel("z [m]")
        fig.suptitle(
            f"{trajectory.meta.mission}: terrain, body path and footholds (true scale; foot "
            "centres, one foot radius above the surface)"
        )
        names = top.secondary_xaxis("top")
        mids = [0.5 * (p.x0 + p.x1) for p in terrain.placed]
        names.set_xticks(mids, [p.segment.type for p in terrain.placed])
        names.tick_params(length=0, labelsize=8, pad=2)
        strip.set_ylim(-0.6, 3.6)
        strip.set_yticks([3, 2, 1, 0], list(LEGS))
        strip.set_xlabel("x along the course [m]")
        strip.set_ylabel("leg")
        strip.grid(axis="x", color="#e5e5e5", lw=0.6)
        strip.set_axisbelow(True)
        handles: list[Artist] = [
            Line2D([], [], color="black", lw=0.6, label="base path (colour: configuration)")
        ]
        handles += [
            Line2D(
                [],
                [],
                marker=markers[leg][0],
                ms=6,
                ls="none",
                mec=LEG_COLORS[leg],
                mfc=LEG_COLORS[leg] if markers[leg][1] else "none",
                mew=1.2,
                label=f"{leg} foothold",
            )
            for leg in LEGS
        ]
        handles += [
            Patch(facecolor=CONFIG_COLORS[c], label=c.replace("_", " "))
            for c in (*CONFIGURATION_NAMES, "switching")
            if c in trajectory.configuration
        ]
        if report is not None and not report.ok:
            handles.append(
                Line2D([], [], marker=".", ms=8, ls="none", color=FAIL_COLOR, label="check fails")
            )
        fig.legend(
            handles=handles, loc="outside lower center", ncols=min(len(handles), 12), frameon=False
        )
    return fig


def _speeds(trajectory: Trajectory) -> np.ndarray:
    """Joint speeds (N, 12) [rad/s] as the checker sees them: the faster adjacent interval."""
    step = np.abs(np.diff(trajectory.joints, axis=0)) / trajectory.dt
    speed = np.zeros_like(trajectory.joints)
    speed[1:] = step
    speed[:-1] = np.maximum(speed[:-1], step)
    return speed


def joints(
    trajectory: Trajectory,
    terrain: Terrain,
    robot: Robot,
    report: CheckReport | None = None,
    *,
    thresholds: Thresholds = DEFAULT_THRESHOLDS,
) -> Figure:
    """Joint angles against their limits and joint speeds against the velocity limit.

    One row per leg: the HAA, HFE and KFE angles [rad, with degrees on the right] with the
    range beyond the URDF limits shaded, and the three joints' speeds [rad/s, rpm on the
    right] against the URDF velocity limit (15 rpm). The configuration and gait timeline runs
    under each column. Failing samples are shaded red on every panel, and the failing joint's own
    samples are red dots on its curve.

    Args:
        trajectory: the table.
        terrain: the course it runs on (unused here; every figure takes it).
        robot: the robot it drives: limits and joint names.
        report: the checker's report; None to mark nothing.
        thresholds: the check thresholds (unused here; every figure takes them).

    Returns:
        The figure.
    """
    del terrain, thresholds
    time = trajectory.time
    q = trajectory.joints
    speed = _speeds(trajectory)
    spans = failing_spans(trajectory, report) if report is not None else []
    v_max = float(np.max(robot.velocity_limit))
    fig = _figure(16.0, 12.5)
    deg_ticks = [-180, -90, 0, 90, 180]
    with style():
        grid = fig.add_gridspec(len(LEGS) + 1, 4, height_ratios=[1.0] * len(LEGS) + [0.3])
        columns: list[Axes] = []  # the top panel of each column: the others share its time
        for i, leg in enumerate(LEGS):
            for c in range(len(JOINT_KINDS)):
                j = 3 * i + c
                name = robot.joint_names[j]
                ax = fig.add_subplot(grid[i, c], sharex=columns[c] if i else None)
                if not i:
                    columns.append(ax)
                lo, hi = float(robot.lower[j]), float(robot.upper[j])
                pad = 0.08 * (hi - lo)
                ax.axhspan(hi, hi + pad, color="#bbbbbb", alpha=0.6, lw=0, zorder=0.2)
                ax.axhspan(lo - pad, lo, color="#bbbbbb", alpha=0.6, lw=0, zorder=0.2)
                ax.axhline(0.0, color="#dddddd", lw=0.6, zorder=0.3)
                _mark_spans(ax, trajectory, spans)
                ax.plot(time, q[:, j], color=LEG_COLORS[leg], lw=1.0, zorder=3)
                if report is not None:
                    _mark_points(ax, time, q[:, j], failing_mask(trajectory, report, joint=name))
                ax.set_ylim(lo - pad, hi + pad)
                ax.set_title(f"{name} angle", fontsize=9, pad=3)
                if c == 0:
                    ax.set_ylabel(f"{leg}: angle [rad]")
                deg = ax.secondary_yaxis("right", functions=(np.degrees, np.radians))
                deg.set_yticks(deg_ticks, [f"{d}°".replace("-", "−") for d in deg_ticks])
                deg.tick_params(labelsize=7)
                ax.tick_params(labelbottom=False)
            ax = fig.add_subplot(grid[i, 3], sharex=columns[3] if i else None)
            if not i:
                columns.append(ax)
            ax.axhspan(v_max, 10.0 * v_max, color="#bbbbbb", alpha=0.6, lw=0, zorder=0.2)
            ax.axhline(v_max, color="black", lw=0.8, ls="--", zorder=2)
            _mark_spans(ax, trajectory, spans)
            peak = float(speed[:, 3 * i : 3 * i + 3].max())
            top_speed = min(max(1.2 * v_max, 1.05 * peak), 3.0 * v_max)
            for c, kind in enumerate(JOINT_KINDS):
                j = 3 * i + c
                ax.plot(time, speed[:, j], color=_JOINT_KIND_COLORS[kind], lw=0.8, zorder=3)
                if report is not None:  # off-scale failures are marked at the top edge
                    _mark_points(
                        ax,
                        time,
                        np.minimum(speed[:, j], 0.98 * top_speed),
                        failing_mask(
                            trajectory, report, kinds=("joint_speed",), joint=robot.joint_names[j]
                        ),
                    )
            ax.set_ylim(0.0, top_speed)
            if peak > top_speed:  # a jump of a sample: say how fast instead of squashing all
                ax.text(
                    0.99,
                    0.97,
                    f"off scale: peak {peak:.3g} rad/s",
                    transform=ax.transAxes,
                    ha="right",
                    va="top",
                    fontsize=7,
                    color=FAIL_COLOR,
                    bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 1},
                    zorder=8,
                )
            ax.set_title(f"{leg} joint speeds", fontsize=9, pad=3)
            rpm = ax.secondary_yaxis("right", functions=(_rad_s_to_rpm, _rpm_to_rad_s))
            rpm.set_ylabel("[rpm]")
            rpm.tick_params(labelsize=7)
            ax.set_ylabel("|speed| [rad/s]")
            ax.tick_params(labelbottom=False)
            ax.text(
                0.01,
                v_max,
                f"limit {v_max * 60 / (2 * math.pi):.0f} rpm",
                transform=ax.get_yaxis_transform(),
                va="bottom",
                fontsize=7,
            )
        for c, top in enumerate(columns):
            band = fig.add_subplot(grid[len(LEGS), c], sharex=top)
            _timeline(band, trajectory, labels=c == 0)
            _mark_spans(band, trajectory, spans)
            band.set_xlabel("time [s]")
            band.set_xlim(time[0], time[-1])
        extra: list[Artist] = [
            Line2D([], [], color=_JOINT_KIND_COLORS[k], lw=1.5, label=f"{k} speed")
            for k in JOINT_KINDS
        ]
        extra.append(Patch(facecolor="#bbbbbb", alpha=0.6, label="beyond the URDF limit"))
        if spans:
            extra.append(_fail_handle())
        _timeline_legend(fig, trajectory, extra)
        fig.suptitle(f"{trajectory.meta.mission}: joint angles and speeds")
    return fig


def stability_torque(
    trajectory: Trajectory,
    terrain: Terrain,
    robot: Robot,
    report: CheckReport,
    *,
    thresholds: Thresholds = DEFAULT_THRESHOLDS,
) -> Figure:
    """The static stability margin and the worst torque fraction over time, with thresholds.

    Top: the centre of mass's distance inside the support polygon [m] (series
    ``stability_margin``; a stance with no polygon is drawn at the bottom of the panel)
    against the threshold. Middle: the largest |τ| / τ_max over the joints (series
    ``torque_fraction``; gaps where the statics QP found no balance) against 1. Bottom: the
    configuration and gait timeline. Failing samples are shaded red on every panel, and the
    failing samples of each check are red dots on its curve.

    Args:
        trajectory: the table.
        terrain: the course it runs on (unused here; every figure takes it).
        robot: the robot it drives: its effort limit labels the torque axis.
        report: the checker's report, whose series are drawn.
        thresholds: the check thresholds: ``stability_margin`` is drawn.

    Returns:
        The figure.
    """
    del terrain
    time = trajectory.time
    margin = _series(trajectory, report, "stability_margin")
    fraction = _series(trajectory, report, "torque_fraction")
    spans = failing_spans(trajectory, report)
    fig = _figure(16.0, 7.5 + 0.25 * len({v.kind for v in report.violations}))
    with style():
        kinds = {v.kind for v in report.violations}
        ax_m, ax_t, band = fig.subplots(
            3, 1, sharex=True, height_ratios=[1.0, 1.0, 0.16 * (2 + len(kinds))]
        )
        need = thresholds.stability_margin
        finite = margin[np.isfinite(margin)]
        m_lo = min(float(finite.min()) if finite.size else 0.0, 0.0)
        m_hi = max(float(finite.max()) if finite.size else need, need)
        pad = 0.08 * (m_hi - m_lo or 0.1)
        floor = m_lo - pad
        ax_m.axhspan(floor - pad, need, color="#eeeeee", lw=0, zorder=0.2)
        ax_m.axhline(need, color="black", lw=0.9, ls="--", zorder=2)
        ax_m.text(
            0.005,
            need,
            f"required {need:g} m",
            transform=ax_m.get_yaxis_transform(),
            va="bottom",
            fontsize=7,
        )
        ax_m.axhline(0.0, color="#999999", lw=0.6, zorder=0.3)
        _mark_spans(ax_m, trajectory, spans)
        shown = np.where(np.isfinite(margin), margin, floor)
        ax_m.plot(time, shown, color="#1f4e79", lw=1.0, zorder=3, label="stability margin")
        _mark_points(ax_m, time, shown, failing_mask(trajectory, report, kinds=("stability",)))
        ax_m.set_ylim(floor - 0.5 * pad, m_hi + pad)
        ax_m.set_ylabel("stability margin [m]")
        ax_m.set_title("centre of mass inside the support polygon (static stability)", pad=3)

        limit = float(np.max(robot.effort_limit))
        top = max(1.1, float(np.nanmax(fraction)) * 1.05 if np.isfinite(fraction).any() else 1.1)
        ax_t.axhspan(1.0, top + 1.0, color="#eeeeee", lw=0, zorder=0.2)
        ax_t.axhline(1.0, color="black", lw=0.9, ls="--", zorder=2)
        ax_t.text(
            0.005,
            1.0,
            f"effort limit {limit:g} Nm",
            transform=ax_t.get_yaxis_transform(),
            va="bottom",
            fontsize=7,
        )
        _mark_spans(ax_t, trajectory, spans)
        ax_t.plot(
            time, fraction, color="#7f3f00", lw=1.0, zorder=3, label="worst joint |τ| / τ_max"
        )
        _mark_points(ax_t, time, fraction, failing_mask(trajectory, report, kinds=("torque",)))
        unbalanced = failing_mask(trajectory, report, kinds=("friction",))
        _mark_points(ax_t, time, np.where(unbalanced, 1.0, np.nan), unbalanced)
        ax_t.set_ylim(0.0, top)
        ax_t.set_ylabel("torque fraction [-]")
        if np.allclose(robot.effort_limit, limit):
            nm = ax_t.secondary_yaxis("right", functions=(lambda f: f * limit, lambda t: t / limit))
            nm.set_ylabel("[Nm]")
        ax_t.set_title("largest static joint torque over the effort limit (statics QP)", pad=3)

        _timeline(band, trajectory, report)
        band.set_xlim(time[0], time[-1])
        band.set_xlabel("time [s]")
        extra: list[Artist] = [
            Line2D([], [], color="black", lw=0.9, ls="--", label="threshold"),
            Patch(facecolor="#eeeeee", edgecolor="#bbbbbb", label="beyond the threshold"),
        ]
        if spans:
            extra.append(_fail_handle())
        _timeline_legend(fig, trajectory, extra)
        fig.suptitle(f"{trajectory.meta.mission}: stability margin and torques")
    return fig


# ---- the report -------------------------------------------------------------------------

_CSS = """\
body { font-family: system-ui, -apple-system, "Segoe UI", Helvetica, Arial, sans-serif;
       margin: 1.5em auto; max-width: 1650px; padding: 0 1em; color: #222; }
h1 { margin-bottom: 0.2em; } h2 { margin-top: 1.6em; border-bottom: 1px solid #ddd; }
.verdict { font-size: 1.2em; font-weight: bold; padding: 0.4em 0.8em; display: inline-block;
           border-radius: 4px; }
.ok { background: #e3f4e3; color: #1b5e20; } .failed { background: #fde2e2; color: #b71c1c; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #f2f2f2; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr.switching td { color: #666; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { color: #555; font-size: 0.92em; }
.swatch { display: inline-block; width: 0.9em; height: 0.9em; border: 1px solid #999;
          vertical-align: middle; margin-right: 0.3em; }
nav a { margin-right: 1em; }
"""

_SUMMARY_UNITS: dict[str, str] = {
    "duration": "s",
    "max_speed_fraction": "of the velocity limit",
    "max_accel_fraction": "of the acceleration limit",
    "min_joint_limit_margin": "rad",
    "min_stability_margin": "m",
    "max_torque_fraction": "of the effort limit",
    "max_unbalanced_fraction": "of the weight",
    "statics_failures": "samples",
    "min_clearance": "m",
    "min_body_clearance": "m",
    "min_self_clearance": "m",
    "max_slip": "m",
    "max_contact_error": "m",
}

_CAPTIONS: dict[str, str] = {
    "filmstrip": "Side views at each configuration switch (bold captions) and at regular steps; "
    "near legs (LF, LH) solid, far legs (RF, RH) light; red frames fail a check.",
    "terrain_footholds": "The terrain at true scale with the base path coloured by configuration "
    "and the foot centre of every stance; below, each leg's footholds along x.",
    "stability_torque": "Static stability margin and the worst torque fraction against their "
    "thresholds, over the configuration and gait timeline; red: failing samples.",
    "joints": "Joint angles with the range beyond the URDF limits shaded, and joint speeds "
    "against the velocity limit (15 rpm); red: failing samples.",
}


def _esc(value: object) -> str:
    return html.escape(str(value), quote=True)


def _number(value: object) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return f"{float(value):.4g}" if math.isfinite(value) else str(float(value))
    return str(value)


def _verdict(report: CheckReport) -> str:
    if report.ok:
        return f"ok: {report.samples} samples pass every check"
    kinds = ", ".join(f"{k} {n}" for k, n in report.summary.get("violations_by_kind", {}).items())
    return f"check failed: {len(report.violations)} violations ({kinds})"


def index_html(
    trajectory: Trajectory,
    report: CheckReport,
    *,
    source: str | None = None,
    thresholds: Thresholds = DEFAULT_THRESHOLDS,
    figures: Sequence[str] = tuple(FIGURE_FILES),
    max_violations: int = 500,
) -> str:
    """The report's ``index.html``: plan summary, check results and the figures (relative links).

    Args:
        trajectory: the table.
        report: the checker's report on it.
        source: the table's file name, for the heading; None to leave it out.
        thresholds: the check thresholds, listed with the summary.
        figures: the figures to show, keys of :data:`FIGURE_FILES`.
        max_violations: the most violations listed [-]; the rest are counted.

    Returns:
        The HTML text (UTF-8, no script, no external resource).
    """
    meta = trajectory.meta
    base_x = trajectory.base_position[:, 0]
    switches = configuration_changes(trajectory)
    parts: list[str] = [
        "<!DOCTYPE html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        f"<title>quadc report: {_esc(meta.mission)}</title>",
        f"<style>\n{_CSS}</style>",
        "</head>",
        "<body>",
        f"<h1>quadc report: {_esc(meta.mission)}</h1>",
    ]
    if source:
        parts.append(f"<p>Table <code>{_esc(source)}</code></p>")
    state = "ok" if report.ok else "failed"
    parts.append(f'<p class="verdict {state}">{_esc(_verdict(report))}</p>')
    parts.append(
        '<nav><a href="#plan">plan</a><a href="#figures">figures</a><a href="#check">check</a>'
        '<a href="#violations">violations</a></nav>'
    )
    facts = [
        ("mission", meta.mission),
        ("robot", f"{meta.robot} (urdf_sha256 {meta.urdf_sha256[:12]}…)"),
        ("samples", f"{trajectory.n} at {meta.rate_hz} Hz"),
        ("duration", f"{trajectory.duration:.2f} s"),
        (
            "distance",
            f"{base_x[-1] - base_x[0]:+.3f} m (body x {base_x[0]:.3f} → {base_x[-1]:.3f} m)",
        ),
        ("configurations", " → ".join(configuration_sequence(trajectory))),
        ("configuration switches", str(len(switches))),
        ("written by", f"quadc {meta.quadc_version} (report by quadc {__version__})"),
    ]
    parts.append('<h2 id="plan">Plan</h2>')
    parts.append("<table>")
    parts += [f"<tr><th>{_esc(k)}</th><td>{_esc(v)}</td></tr>" for k, v in facts]
    parts.append("</table>")
    for title, timeline, colors in (
        ("Configurations", configuration_timeline(trajectory), CONFIG_COLORS),
        ("Gaits", gait_timeline(trajectory), GAIT_COLORS),
    ):
        parts.append(f"<h3>{title}, read from the table's labels</h3>")
        parts.append(
            f"<table><tr><th>#</th><th>{title[:-1].lower()}</th><th>start [s]</th>"
            "<th>end [s]</th><th>duration [s]</th><th>body x from [m]</th>"
            "<th>body x to [m]</th></tr>"
        )
        # A run lasts until the next one starts, so that the durations add up to the table's.
        ends = [r.start for r in timeline[1:]] + [trajectory.duration]
        for i, (run, until) in enumerate(zip(timeline, ends, strict=True), 1):
            color = colors.get(run.label, "#ffffff")
            row_class = ' class="switching"' if run.label in ("switching", "transition") else ""
            parts.append(
                f'<tr{row_class}><td class="num">{i}</td>'
                f'<td><span class="swatch" style="background:{color}"></span>'
                f"{_esc(run.label)}</td>"
                f'<td class="num">{run.start:.2f}</td><td class="num">{run.end:.2f}</td>'
                f'<td class="num">{until - run.start:.2f}</td>'
                f'<td class="num">{run.x_start:.3f}</td><td class="num">{run.x_end:.3f}</td></tr>'
            )
        parts.append("</table>")

    parts.append('<h2 id="figures">Figures</h2>')
    for name in figures:
        file = FIGURE_FILES[name]
        parts.append(
            f'<figure id="{_esc(name)}"><a href="{_esc(file)}"><img src="{_esc(file)}" '
            f'alt="{_esc(name.replace("_", " "))}"></a>'
            f"<figcaption>{_esc(_CAPTIONS[name])}</figcaption></figure>"
        )
    parts.append('<h2 id="check">Check</h2>')
    parts.append(f'<p class="verdict {state}">{_esc(_verdict(report))}</p>')
    parts.append("<table><tr><th>figure</th><th>value</th><th>unit</th></tr>")
    for key, value in report.summary.items():
        if isinstance(value, dict):
            text = ", ".join(f"{k} {n}" for k, n in value.items()) or "none"
            unit = ""
        else:
            text, unit = _number(value), _SUMMARY_UNITS.get(key, "")
        parts.append(
            f'<tr><td>{_esc(key)}</td><td class="num">{_esc(text)}</td><td>{_esc(unit)}</td></tr>'
        )
    parts.append("</table>")
    parts.append(
        f"<p>Thresholds: stability margin {thresholds.stability_margin:g} m, friction "
        f"{thresholds.friction:g}, joint acceleration {thresholds.joint_accel:g} rad/s²; "
        "position, velocity and effort limits from the URDF.</p>"
    )
    parts.append('<h2 id="violations">Violations</h2>')
    if not report.violations:
        parts.append("<p>None: every sample passes every check.</p>")
    else:
        parts.append(
            "<table><tr><th>kind</th><th>time [s]</th><th>samples</th><th>leg/joint</th>"
            "<th>value</th><th>limit</th><th>message</th></tr>"
        )
        for v in report.violations[:max_violations]:
            span = f"{v.time:.2f}" if v.samples == 1 else f"{v.time:.2f}–{v.time_end:.2f}"
            unit = UNITS.get(v.kind, "")
            parts.append(
                f'<tr><td>{_esc(v.kind)}</td><td class="num">{_esc(span)}</td>'
                f'<td class="num">{v.samples}</td><td>{_esc(v.joint or v.leg or "")}</td>'
                f'<td class="num">{_esc(_number(v.value))} {_esc(unit)}</td>'
                f'<td class="num">{_esc(_number(v.limit))} {_esc(unit)}</td>'
                f"<td>{_esc(v.message)}</td></tr>"
            )
        parts.append("</table>")
        if len(report.violations) > max_violations:
            parts.append(
                f"<p>… and {len(report.violations) - max_violations} more "
                "(<code>quadc check --json</code> lists them all).</p>"
            )
    parts += ["</body>", "</html>", ""]
    return "\n".join(parts)


def report_paths(out_dir: str | Path) -> list[Path]:
    """The files :func:`write_report` writes into ``out_dir``: the PNGs, then ``index.html``."""
    folder = Path(out_dir)
    return [folder / f for f in FIGURE_FILES.values()] + [folder / INDEX_FILE]


def write_report(
    trajectory: Trajectory,
    terrain: Terrain,
    robot: Robot,
    report: CheckReport,
    out_dir: str | Path,
    overwrite: bool = False,
    *,
    thresholds: Thresholds = DEFAULT_THRESHOLDS,
    source: str | None = None,
) -> list[Path]:
    """Write the four figures and ``index.html`` into ``out_dir``.

    Every figure is drawn before anything is written; each file is then written atomically.
    ``out_dir`` is made if it is missing (its parent must exist); other files in it are left
    alone.

    Args:
        trajectory: the table.
        terrain: the course it runs on.
        robot: the robot it drives.
        report: the checker's report on the table (a failing report is drawn, not refused).
        out_dir: the report's folder.
        overwrite: replace the report's files if they exist.
        thresholds: the check thresholds the report was made with (the mission's limits).
        source: the table's file name, for the page's heading.

    Returns:
        The paths written: the PNGs in :data:`FIGURE_FILES` order, then ``index.html``.

    Raises:
        OutputExistsError: a report file exists and ``overwrite`` is False.
        InputError: ``out_dir`` is a file, or its parent folder does not exist.
    """
    folder = Path(out_dir)
    if folder.exists() and not folder.is_dir():
        raise InputError(f"{folder}: is a file, not a folder for the report")
    paths = report_paths(folder)
    refuse_existing(paths, overwrite)
    parent = folder.resolve().parent
    if not folder.exists() and not parent.is_dir():
        raise InputError(f"{folder}: folder {parent} does not exist")
    makers = {
        "filmstrip": filmstrip,
        "terrain_footholds": terrain_footholds,
        "stability_torque": stability_torque,
        "joints": joints,
    }
    data: list[bytes] = []
    for name in FIGURE_FILES:
        fig = makers[name](trajectory, terrain, robot, report, thresholds=thresholds)
        data.append(png_bytes(fig))
        fig.clear()
    text = index_html(trajectory, report, source=source, thresholds=thresholds)
    data.append(text.encode("utf-8"))
    try:
        folder.mkdir(exist_ok=True)
    except OSError as err:
        raise InputError(f"{folder}: cannot make the report folder: {err.strerror}") from err
    for path, content in zip(paths, data, strict=True):
        write_atomic(path, content, overwrite=overwrite)
    return paths


__all__ = [
    "DPI",
    "FIGURE_FILES",
    "INDEX_FILE",
    "VIOLATION_GID",
    "Frame",
    "configuration_changes",
    "failing_mask",
    "failing_spans",
    "filmstrip",
    "filmstrip_frames",
    "index_html",
    "joints",
    "png_bytes",
    "report_paths",
    "stability_torque",
    "style",
    "terrain_footholds",
    "violation_artists",
    "write_report",
]
