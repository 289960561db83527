"""The ``quadc`` command line: a thin layer that parses, calls the library, prints and exits.

Exit codes (DESIGN §5): 0 success; 1 infeasible work or a failed check or simulation; 2 bad
input; 3 internal error. Library errors are :class:`~quadc.exceptions.QuadcError`; they are
turned into one line on stderr here and nowhere else. Human output is printed with rich;
``--json`` prints one JSON document on stdout.
"""

from __future__ import annotations

import functools
import json
import sys
import traceback
from collections.abc import Callable
from typing import Any, TypeVar

import click
from rich import box
from rich.console import Console

from quadc import __version__
from quadc.allocator import without_cycle_collection
from quadc.exceptions import QuadcError

F = TypeVar("F", bound=Callable[..., Any])

#: Human-readable output; data goes to stdout, diagnostics to stderr.
out = Console(highlight=False, soft_wrap=True)
err = Console(stderr=True, highlight=False, soft_wrap=True)


class CliError(click.ClickException):
    """A library error at the command-line boundary, with its exit code."""

    def __init__(self, error: QuadcError) -> None:
        super().__init__(error.message)
        self.exit_code = error.exit_code  # type: ignore[misc]  # click: a class default, set per error

    def show(self, file: Any = None) -> None:
        click.echo(f"error: {self.message}", err=True)


class Failed(click.ClickException):
    """The work was done and its verdict is negative (a check or simulation failed): exit 1."""

    exit_code = 1

    def show(self, file: Any = None) -> None:
        if self.message:
            click.echo(f"error: {self.message}", err=True)


def _interrupted(error: BaseException) -> bool:
    """Whether an error was caused by Ctrl-C: one that comes through a compiled kernel is a
    SystemError ("returned a result with an exception set") whose cause is the interrupt, or
    one that another such SystemError caused (a kernel inside a kernel's argument unpickling)."""
    seen: set[int] = set()
    cause: BaseException | None = error
    while cause is not None and id(cause) not in seen:
        if isinstance(cause, KeyboardInterrupt):
            return True
        seen.add(id(cause))
        cause = cause.__cause__ or cause.__context__
    return False


def library_errors(func: F) -> F:
    """Turn QuadcError into CliError; anything unexpected into exit 3 with a short report."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except QuadcError as error:
            raise CliError(error) from error
        except (click.ClickException, click.exceptions.Exit, click.Abort):
            raise
        except Exception as error:  # an internal error: exit 3, never a bare traceback
            if _interrupted(error):
                raise KeyboardInterrupt from None
            trace = "".join(traceback.format_exception(error)[-3:])
            click.echo(f"internal error: {type(error).__name__}: {error}\n{trace}", err=True)
            sys.exit(3)

    return wrapper  # type: ignore[return-value]


def print_json(document: Any) -> None:
    """Print one JSON document on stdout."""
    click.echo(json.dumps(document, indent=2, sort_keys=False, allow_nan=False))


def print_violations(result: Any, title: str, shown: int = 50) -> None:
    """Print a check report's violations as a table (the first ``shown``)."""
    from rich.markup import escape
    from rich.table import Table

    from quadc.check.violation import UNITS

    if not result.violations:
        return
    listing = Table(title=escape(title), title_justify="left")
    for heading in ("kind", "time [s]", "leg/joint", "value", "limit", "message"):
        listing.add_column(escape(heading), justify="left")
    for v in result.violations[:shown]:
        span = f"{v.time:.2f}" if v.samples == 1 else f"{v.time:.2f}–{v.time_end:.2f}"
        unit = UNITS.get(v.kind, "")
        listing.add_row(
            v.kind,
            span,
            escape(v.joint or v.leg or ""),
            f"{v.value:.4g} {unit}",
            f"{v.limit:.4g} {unit}",
            escape(v.message),
        )
    out.print(listing)
    if len(result.violations) > shown:
        out.print(f"... and {len(result.violations) - shown} more (see quadc check --json)")


json_option = click.option("--json", "as_json", is_flag=True, help="Print one JSON document.")
overwrite_option = click.option("--overwrite", is_flag=True, help="Replace existing output files.")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="quadc")
def main() -> None:
    """quadc: offline motion compiler for the THU-QUAD II quadruped."""


# ---- commands ---------------------------------------------------------------------------
# Each command is one function below; the library does the work.


@main.command()
@click.option(
    "--robot",
    "urdf",
    type=click.Path(dir_okay=False),
    default=None,
    help="URDF to describe (default: the packaged THU-QUAD II).",
)
@json_option
@library_errors
def info(urdf: str | None, as_json: bool) -> None:
    """Describe the robot and its five configurations."""
    from quadc.info import describe, render

    document = describe(urdf)
    if as_json:
        print_json(document)
    else:
        render(document, out)


@main.command()
@click.argument("table", type=click.Path(dir_okay=False))
@click.option(
    "--to", "fmt", type=click.Choice(["csv", "mcap"]), required=True, help="Output format."
)
@click.option("-o", "--output", type=click.Path(dir_okay=False), required=True, help="Output file.")
@click.option(
    "--robot",
    "urdf",
    type=click.Path(dir_okay=False),
    default=None,
    help="URDF the table was made for (default: the packaged THU-QUAD II).",
)
@overwrite_option
@library_errors
def export(table: str, fmt: str, output: str, urdf: str | None, overwrite: bool) -> None:
    """Convert TABLE (.csv or .mcap) to CSV or MCAP, exactly: CSV → MCAP → CSV is identical."""
    from pathlib import Path

    from quadc.exceptions import InputError
    from quadc.io.files import refuse_existing
    from quadc.trajectory import read_table

    suffix = Path(output).suffix.lower()
    if suffix in (".csv", ".mcap") and suffix != f".{fmt}":
        raise InputError(f"{output}: the name says {suffix[1:]} but --to is {fmt}")
    refuse_existing([output], overwrite)
    traj = read_table(table)
    if fmt == "mcap" or urdf is not None:
        from quadc.robot import Robot

        robot = Robot(urdf)
        if robot.urdf_sha256 != traj.meta.urdf_sha256:
            raise InputError(
                f"{table}: the table was made for robot {traj.meta.robot} with "
                f"urdf_sha256={traj.meta.urdf_sha256}, but {robot.urdf_path} has "
                f"urdf_sha256={robot.urdf_sha256}; pass --robot URDF with the table's robot"
            )
    if fmt == "mcap":
        from quadc.io.mcap import write_mcap

        write_mcap(traj, robot, output, overwrite=overwrite)
    else:
        from quadc.io.csv import write_csv

        write_csv(traj, output, overwrite=overwrite)
    err.print(f"wrote {output}: {traj.n} samples, {traj.duration:g} s at {traj.rate_hz} Hz")


@main.command()
@click.argument("missions", nargs=-1, required=True, type=click.Path())
@library_errors
def validate(missions: tuple[str, ...]) -> None:
    """Check MISSION files: the schema, the terrain, and the robot's reach.

    Prints a table of the segments of each valid mission. Validates every file and exits with
    the worst result: 2 if a file is malformed, 1 if a mission is beyond the robot's reach.
    """
    from rich.markup import escape
    from rich.table import Table

    from quadc.capability import check_capability
    from quadc.mission import load_mission
    from quadc.robot import Robot
    from quadc.terrain import Terrain

    robots: dict[object, Robot] = {}
    worst = 0
    for path in missions:
        try:
            mission = load_mission(path)
            terrain = Terrain.from_mission(mission)
            if mission.robot not in robots:
                robots[mission.robot] = Robot(mission.robot)
            check_capability(mission, terrain, robots[mission.robot])
        except QuadcError as error:
            CliError(error).show()
            worst = max(worst, error.exit_code)
            continue
        table = Table(title=escape(f"{mission.name} ({path})"), title_justify="left")
        for heading in ("#", "type", "line", "x from [m]", "x to [m]", "level [m]", "sizes"):
            left = heading in ("type", "sizes")
            table.add_column(escape(heading), justify="left" if left else "right")
        for p in terrain.placed:
            seg = p.segment
            sizes = ", ".join(f"{f.name} {getattr(seg, f.name):g}" for f in seg.FIELDS)
            table.add_row(
                str(seg.index),
                seg.type,
                str(seg.line),
                f"{p.x0:.3f}",
                f"{p.x1:.3f}",
                f"{p.z0:+.3f} → {p.z1:+.3f}",
                sizes,
            )
        out.print(table)
        out.print(
            escape(
                f"{path}: ok, {len(terrain.segments)} segments over {terrain.end_x:g} m, "
                f"start x {terrain.start_x:g} m, goal x {terrain.goal_x:g} m"
            )
        )
    if worst:
        raise click.exceptions.Exit(worst)


@main.command("simulate")
@click.argument("table", type=click.Path(dir_okay=False))
@click.option(
    "--mission",
    "mission_file",
    type=click.Path(dir_okay=False),
    required=True,
    help="The mission the table was made for: its terrain, friction and goal.",
)
@click.option(
    "--seed",
    "seeds",
    type=click.IntRange(0, 2**63 - 1),
    multiple=True,
    help="Lay the stones from this seed (repeatable). Default: the mission's layout "
    "and one other, since the gait must not depend on where the stones lie.",
)
@click.option(
    "--goal-x",
    type=float,
    default=None,
    help="Body x the table must reach [m] (default: the mission's goal).",
)
@click.option(
    "--video",
    type=click.Path(dir_okay=False),
    default=None,
    help="Render the first run offscreen to this MP4 (skipped if no renderer).",
)
@overwrite_option
@json_option
@library_errors
def simulate_command(
    table: str,
    mission_file: str,
    seeds: tuple[int, ...],
    goal_x: float | None,
    video: str | None,
    overwrite: bool,
    as_json: bool,
) -> None:
    """Replay TABLE in MuJoCo on the mission's terrain (the physics second opinion).

    Exit 0 when every run reaches the goal within 0.15 m, tracks the planned body within
    0.15 m and 15°, does not fall, and touches the terrain only with its feet (and with its
    wheels and body while resting); 1 with the reasons otherwise.
    """
    from pathlib import Path

    from rich.markup import escape
    from rich.table import Table

    from quadc.exceptions import InputError
    from quadc.io.files import refuse_existing
    from quadc.mission import load_mission
    from quadc.robot import Robot
    from quadc.sim import alternate_seed, simulate, stone_seeds
    from quadc.terrain import Terrain
    from quadc.trajectory import read_table

    if video is not None:
        refuse_existing([video], overwrite)
        if not Path(video).resolve().parent.is_dir():
            raise InputError(f"{video}: folder {Path(video).parent} does not exist")
    mission = load_mission(mission_file)
    terrain = Terrain.from_mission(mission)
    traj = read_table(table)
    robot = Robot(mission.robot)
    layouts: list[int | None] = list(seeds) if seeds else [None]
    if not seeds and (other := alternate_seed(terrain)) is not None:
        layouts.append(other)
    reports = [
        simulate(
            traj,
            terrain,
            robot,
            goal_x=goal_x,
            friction=mission.limits.friction,
            seed=seed,
            video=video if i == 0 else None,
        )
        for i, seed in enumerate(layouts)
    ]
    ok = all(r.ok for r in reports)
    if as_json:
        print_json(
            {
                "ok": ok,
                "table": table,
                "mission": mission.name,
                "runs": [r.to_json() for r in reports],
            }
        )
    else:
        if traj.meta.mission != mission.name:
            err.print(
                escape(
                    f"note: the table is for mission {traj.meta.mission!r}, "
                    f"simulated on {mission.name!r}"
                )
            )
        result = Table(title=escape(f"simulate {table} on {mission.name}"), title_justify="left")
        result.add_column("")
        planned = stone_seeds(terrain)

        def layout(r: Any) -> str:
            if not r.stone_seeds:
                return "replay"
            text = ",".join(map(str, r.stone_seeds))
            return f"stones {text}" + ("" if r.stone_seeds == planned else " (other)")

        for r in reports:
            result.add_column(escape(layout(r)), justify="right")
        rows = (
            ("travelled / planned [m]", lambda r: f"{r.travelled:.3f} / {r.planned_travel:.3f}"),
            ("final x / goal x [m]", lambda r: f"{r.final_x:.3f} / {r.goal_x:.3f}"),
            ("max position error [m]", lambda r: f"{r.max_position_error:.3f}"),
            ("max attitude error [deg]", lambda r: f"{r.max_attitude_error_deg:.1f}"),
            ("fell", lambda r: "no" if not r.fell else f"at {r.fall_time:.2f} s"),
            ("unexpected contacts", lambda r: str(len(r.unexpected_contacts))),
            ("servos saturated [%]", lambda r: f"{100 * r.saturation_fraction:.1f}"),
            ("peak torque / limit", lambda r: f"{r.max_torque_fraction:.2f}"),
            ("real-time factor", lambda r: f"{r.real_time_factor:.1f}"),
            ("verdict", lambda r: "ok" if r.ok else "FAILED"),
        )
        for label, cell in rows:
            result.add_row(escape(label), *(cell(r) for r in reports))
        out.print(result)
        for r in reports:
            for line in (*r.reasons, *r.notes):
                out.print(escape(f"{layout(r)}: {line}" if len(reports) > 1 else line))
            if r.video:
                err.print(escape(f"wrote {r.video}"))
    if not ok:
        failed = sum(not r.ok for r in reports)
        raise Failed(f"simulation failed in {failed} of {len(reports)} runs" if not as_json else "")


@main.command("check")
@click.argument("table", type=click.Path(dir_okay=False))
@click.option(
    "--mission",
    "mission_file",
    type=click.Path(dir_okay=False),
    required=True,
    help="The mission to check against: its terrain, robot and limits.",
)
@json_option
@library_errors
@without_cycle_collection()
def check_command(table: str, mission_file: str, as_json: bool) -> None:
    """Check TABLE (.csv or .mcap) for feasibility on MISSION's terrain.

    Joint limits, speed and acceleration, static stability, torques and friction (a statics
    QP), collisions, slip and contact flags, from the table, the terrain and the robot alone.
    Exit 0 when nothing is violated, 1 with the violations, 2 for bad input.
    """
    from contextlib import nullcontext

    from rich.markup import escape
    from rich.table import Table

    from quadc.check import run_checks
    from quadc.exceptions import InputError
    from quadc.mission import load_mission
    from quadc.robot import Robot
    from quadc.terrain import Terrain
    from quadc.trajectory import read_table

    mission = load_mission(mission_file)
    traj = read_table(table)
    robot = Robot(mission.robot)
    if robot.urdf_sha256 != traj.meta.urdf_sha256:
        raise InputError(
            f"{table}: the table was made for robot {traj.meta.robot} with "
            f"urdf_sha256={traj.meta.urdf_sha256}, but the mission's robot {robot.urdf_path} "
            f"has urdf_sha256={robot.urdf_sha256}; check it with the mission of its robot"
        )
    terrain = Terrain.from_mission(mission)
    busy = err.status(f"checking {traj.n} samples") if err.is_terminal else nullcontext()
    with busy:
        result = run_checks(traj, terrain, robot, mission.limits, fork=True)
    if as_json:
        print_json(result.to_json())
    else:
        if traj.meta.mission != mission.name:
            err.print(
                escape(
                    f"note: the table is for mission {traj.meta.mission!r}, "
                    f"checked on {mission.name!r}"
                )
            )
        print_violations(result, f"check {table} on {mission.name}: violations")
        summary = Table(title=escape(f"summary of {traj.n} samples"), title_justify="left")
        summary.add_column("figure")
        summary.add_column("value", justify="right")
        for key, value in result.summary.items():
            if isinstance(value, dict):
                value = ", ".join(f"{k} {n}" for k, n in value.items()) or "none"
            elif isinstance(value, float):
                value = f"{value:.4g}"
            summary.add_row(escape(key), escape(str(value)))
        out.print(summary)
        if result.ok:
            err.print(escape(f"{table}: ok, {traj.n} samples pass every check"))
    if not result.ok:
        kinds = ", ".join(f"{k} {n}" for k, n in result.summary["violations_by_kind"].items())
        raise Failed(f"check failed: {len(result.violations)} violations ({kinds})")


@main.command("compile")
@click.argument("mission_file", metavar="MISSION.yaml", type=click.Path(dir_okay=False))
@click.option(
    "-o",
    "--out",
    "out_dir",
    type=click.Path(file_okay=False),
    default="out",
    show_default=True,
    help="Folder for the tables (created if missing).",
)
@click.option(
    "--rate",
    type=click.IntRange(10, 1000),
    default=None,
    help="Sample rate [Hz] (default: the mission's rate_hz).",
)
@click.option(
    "--format",
    "formats",
    default="csv,mcap",
    show_default=True,
    help="Comma-separated table formats: csv, mcap.",
)
@overwrite_option
@library_errors
@without_cycle_collection()
def compile_command(
    mission_file: str, out_dir: str, rate: int | None, formats: str, overwrite: bool
) -> None:
    """Compile MISSION.yaml into a checked joint-angle table.

    Plans configurations and gaits by the paper's rules, solves the IK, times the motion, checks
    it with the same checker as ``quadc check`` and writes OUT/<name>.csv and/or .mcap. An
    infeasible table is not written (exit 1, with the violations).
    """
    from contextlib import nullcontext
    from pathlib import Path

    from quadc.compiler import compile_mission
    from quadc.exceptions import InputError
    from quadc.io.csv import csv_bytes
    from quadc.io.files import Staging
    from quadc.io.mcap import mcap_bytes
    from quadc.mission import load_mission

    wanted = [f.strip().lower() for f in formats.split(",") if f.strip()]
    unknown = sorted(set(wanted) - {"csv", "mcap"})
    if not wanted or unknown:
        raise InputError(
            f"--format: {', '.join(unknown) or 'nothing'} is not a table format; "
            "use csv, mcap or csv,mcap"
        )
    mission = load_mission(mission_file)
    folder = Path(out_dir)
    targets = {fmt: folder / f"{mission.name}.{fmt}" for fmt in dict.fromkeys(wanted)}
    busy = err.status(f"compiling {mission.name}") if err.is_terminal else nullcontext()
    # The files are encoded while the table is checked, each in a process of its own from
    # the moment the samples are known (compile_mission's encoders); the check's costliest
    # parts were done while the motion was planned (TimeLaw). Each writes its file beside
    # its target there, and the files are put in place only once the table has passed its
    # check. The MCAP (the longer) starts first.
    writers = {"mcap": mcap_bytes, "csv": lambda traj, robot: csv_bytes(traj)}
    with Staging(targets.values(), overwrite=overwrite) as staging:
        encoders = {
            fmt: functools.partial(_write_into, staging.temporary[targets[fmt]], writers[fmt])
            for fmt in writers
            if fmt in targets
        }
        with busy:
            compiled = compile_mission(mission, rate_hz=rate, encoders=encoders, fork=True)
        try:
            print_plan(compiled)
            if not compiled.report.ok:
                print_violations(
                    compiled.report, f"{mission.name}: the compiled table fails its check"
                )
                raise Failed(f"{mission.name}: the table is infeasible; nothing was written")
            compiled.files.result()
        finally:
            compiled.files.cancel()
        staging.commit()
    for path in targets.values():
        err.print(f"wrote {path}")


def _write_into(path: Any, encode: Callable[[Any, Any], bytes], trajectory: Any, robot: Any) -> int:
    """``quadc compile``'s encoder: the file's bytes, written into its staged file ``path``
    (:class:`~quadc.io.files.Staging`) by the process that made them."""
    from quadc.io.files import fill

    return fill(path, encode(trajectory, robot))


def print_plan(compiled: Any) -> None:
    """Print what a compiled mission does: timeline, parameters, figures."""
    from rich.markup import escape
    from rich.table import Table

    from quadc.summary import configuration_timeline

    traj = compiled.trajectory
    timeline = Table(
        title=escape(f"{compiled.mission.name}: configuration timeline"), title_justify="left"
    )
    for heading in ("configuration", "t [s]", "body x [m]"):
        timeline.add_column(escape(heading))
    for run in configuration_timeline(traj):
        timeline.add_row(
            run.label,
            f"{run.start:7.2f} – {run.end:7.2f}",
            f"{run.x_start:6.3f} – {run.x_end:6.3f}",
        )
    out.print(timeline)
    params = Table(
        title=escape("gait parameters per segment [m]: x, walking distance d, swing clearance"),
        title_justify="left",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        collapse_padding=True,
    )
    for heading in ("segment", "x", "gait", "configuration", "d", "swing"):
        params.add_column(escape(heading), no_wrap=True)
    placed = {p.segment.index: p for p in compiled.terrain.placed}
    for seg in compiled.plan.segments:
        p = placed[seg.segment.index]
        clearance = f"{seg.clearance:.2f}" if seg.clearance else "-"
        params.add_row(
            escape(seg.segment.where),
            f"{p.x0:.2f}–{p.x1:.2f}",
            seg.gait,
            seg.configuration,
            f"{seg.stride:.2f}",
            clearance,
        )
    out.print(params)
    summary = compiled.report.summary
    out.print(
        f"duration {compiled.duration:.2f} s ({traj.n} samples at {traj.rate_hz} Hz, "
        f"{compiled.speed_bound_ratio:.2f} x the pure joint-speed bound); "
        f"body travels {traj.base_position[-1, 0] - traj.base_position[0, 0]:.3f} m; "
        f"min stability margin {summary['min_stability_margin']:.3f} m; "
        f"worst torque {summary['max_torque_fraction']:.2f} of the limit"
    )


@main.command("report")
@click.argument("table", type=click.Path(dir_okay=False))
@click.option(
    "--mission",
    "mission_file",
    type=click.Path(dir_okay=False),
    required=True,
    help="The mission the table runs on: its terrain, robot and limits.",
)
@click.option(
    "-o",
    "--output",
    "out_dir",
    type=click.Path(file_okay=False),
    required=True,
    help="Folder for the figures and index.html (made if missing; its parent must exist).",
)
@overwrite_option
@library_errors
def report_command(table: str, mission_file: str, out_dir: str, overwrite: bool) -> None:
    """Draw TABLE (.csv or .mcap) on MISSION's terrain: PNG figures and an index.html.

    A filmstrip of side views at every configuration switch, the terrain with the footholds
    and body path, joint angles and speeds against their limits, and the stability margin and
    torques over the configuration and gait timeline, with the failing samples of the check
    marked. Exit 0 when the report is written, whatever the check says (the report shows the
    failures); 2 for bad input or an existing report without --overwrite.
    """
    from contextlib import nullcontext
    from pathlib import Path

    from rich.markup import escape

    from quadc.check import run_checks
    from quadc.exceptions import InputError
    from quadc.io.files import refuse_existing
    from quadc.mission import load_mission
    from quadc.plots import report_paths, write_report
    from quadc.robot import Robot
    from quadc.terrain import Terrain
    from quadc.trajectory import read_table

    refuse_existing(report_paths(out_dir), overwrite)  # before the slow part
    mission = load_mission(mission_file)
    traj = read_table(table)
    robot = Robot(mission.robot)
    if robot.urdf_sha256 != traj.meta.urdf_sha256:
        raise InputError(
            f"{table}: the table was made for robot {traj.meta.robot} with "
            f"urdf_sha256={traj.meta.urdf_sha256}, but the mission's robot {robot.urdf_path} "
            f"has urdf_sha256={robot.urdf_sha256}; report it with the mission of its robot"
        )
    terrain = Terrain.from_mission(mission)
    if traj.meta.mission != mission.name:
        err.print(
            escape(
                f"note: the table is for mission {traj.meta.mission!r}, drawn on {mission.name!r}"
            )
        )
    busy = (
        err.status(f"checking and drawing {traj.n} samples") if err.is_terminal else nullcontext()
    )
    with busy:
        result = run_checks(traj, terrain, robot, mission.limits)
        paths = write_report(
            traj,
            terrain,
            robot,
            result,
            out_dir,
            overwrite=overwrite,
            thresholds=mission.limits,
            source=Path(table).name,
        )
    if result.ok:
        verdict = f"ok, {traj.n} samples pass every check"
    else:
        kinds = ", ".join(f"{k} {n}" for k, n in result.summary["violations_by_kind"].items())
        verdict = f"check failed: {len(result.violations)} violations ({kinds})"
    out.print(escape(f"{table}: {verdict}; report {paths[-1]}"))


def run() -> None:
    """The ``quadc`` script (and ``python -m quadc``): the command, then at once the exit.

    A compile leaves the interpreter half a gigabyte of objects (pieces, tables, compiled
    kernels); freeing them one by one as Python shuts down took 0.33 s of the user's wait on
    course and does nothing that the process's end does not. So once the command is done,
    its files written and closed, what Python's exit does that matters still runs (the
    atexit handlers: multiprocessing's, which stops any background process an error left
    behind, matplotlib's removal of its temporary folder, coverage's data; then the wait
    for other threads) and the output is flushed; then the process ends without the
    teardown, with the command's exit code.

    The allocator keeps the memory a command frees for its next arrays
    (:func:`~quadc.allocator.keep_freed_memory`).
    """
    import atexit
    import os
    import threading

    from quadc.allocator import keep_freed_memory

    keep_freed_memory()
    try:
        main(prog_name="quadc")
        code: object = 0
    except SystemExit as done:
        code = done.code
    if code is None:
        code = 0
    elif not isinstance(code, int):
        click.echo(str(code), err=True)  # as Python prints a non-integer exit code
        code = 1
    atexit._run_exitfuncs()
    getattr(threading, "_shutdown", lambda: None)()
    for stream in (sys.stdout, sys.stderr):
        try:
            if stream is not None:
                stream.flush()
        except (OSError, ValueError):  # a closed or full output: Python's exit says 120
            code = code or 120
    os._exit(code if 0 <= code <= 255 else 1)


if __name__ == "__main__":  # pragma: no cover
    run()
