"""`robline view`: the cell, a run and the calibration in one self-contained HTML page."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from robline.cli.commands import db_path, help_of
from robline.errors import RoblineError

EPILOG = """\
examples:
  robline run tasks/assembly.yaml --db scara.db --report run.json --trajectory run.csv
  robline view --db scara.db --report run.json --trajectory run.csv -o scara.html
  robline view --db ur5.db --run tasks/ur5_assembly.yaml -o ur5.html

The page opens from disk in any browser, with no server and no network (three.js is in
it). Drag to orbit, right-drag to pan, scroll to zoom; hover over anything for its name.
The timeline plays and scrubs the whole job, calibration moves included: the steps as
bands, picks (green), places (blue) and touches (red) as marks, held parts moving with the
tool. Layers: the robot and cell; frames (the --frames ones, or every frame); what
calibration changed, each nominal frame (grey) beside its corrected one with the offset
magnified (--magnify); each local map's error as the camera saw it at each feature
(orange), the map's own at the same looks (blue) and its field over the board (purple),
magnified (--magnify-map); and with a report,
each part's placement error against its hole's tolerance circle (x100).

Exit status: 0, or with --run the run's own (1: a tolerance missed; the page is written).
"""


def add_commands(sub: Any) -> None:
    """Register `robline view` (`robline.cli.commands.db_path` finds the database)."""
    p = sub.add_parser(
        "view",
        help=help_of("view"),
        description="Write one self-contained HTML page: the cell as the database holds "
        "it at a revision, drawn in 3-D, and a run played on a timeline.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=EPILOG,
    )
    p.add_argument("--db", help="the cell database (with --run: used, or made, as robline run)")
    p.add_argument("--revision", type=int, help="draw the cell at this revision (default: head)")
    p.add_argument("--report", help="a `robline run --report` file: the placements")
    p.add_argument("--trajectory", metavar="T.csv", help="a `robline run --trajectory` file")
    p.add_argument(
        "--run",
        dest="task",
        metavar="TASK",
        help="run this task on the virtual cell first (as robline run, on --db) and show that "
        "run; its report and trajectory are kept beside the page (FILE.json, FILE.csv)",
    )
    p.add_argument("--seed", type=int, help="with --run: the virtual cell's seed")
    p.add_argument(
        "--frames",
        nargs="+",
        default=[],
        metavar="NAME",
        help="frames drawn from the start (default: world and the tools' TCFs)",
    )
    p.add_argument(
        "--magnify",
        type=float,
        default=20.0,
        help="how much calibration's offsets are magnified (default 20)",
    )
    p.add_argument(
        "--magnify-map",
        type=float,
        metavar="K",
        help="how much the local maps' errors are magnified (default: the longest arrow "
        "most of the field's spacing, a factor of 1, 2 or 5 x 10^n)",
    )
    p.add_argument(
        "--fps",
        type=float,
        default=25.0,
        help="frames a second of the motion stored in the page (default 25)",
    )
    p.add_argument("-o", "--output", required=True, metavar="FILE.html", help="the page")
    p.set_defaults(run=_view)


def _view(args: argparse.Namespace) -> int:
    from robline.cell.db import CellDatabase
    from robline.cli.run import run_recorded
    from robline.plots.build import read_report
    from robline.trajectory.csvio import read_trajectory
    from robline.view.motion import motion_of
    from robline.view.page import scene_data, write_page
    from robline.view.scene import build_scene, placements_of

    if not (math.isfinite(args.magnify) and 1.0 <= args.magnify <= 10_000.0):
        raise RoblineError(f"--magnify is a factor in [1, 10000], found {args.magnify}")
    if args.magnify_map is not None and not (
        math.isfinite(args.magnify_map) and 1.0 <= args.magnify_map <= 10_000.0
    ):
        raise RoblineError(f"--magnify-map is a factor in [1, 10000], found {args.magnify_map}")
    if not (math.isfinite(args.fps) and 1.0 <= args.fps <= 200.0):
        raise RoblineError(f"--fps is in [1, 200] frames a second, found {args.fps}")
    out = Path(args.output)
    if not out.resolve().parent.is_dir():
        raise RoblineError(f"-o {out}: no such folder")
    if args.task and (args.report or args.trajectory):
        raise RoblineError("--run records its own report and trajectory: give them or --run")
    for option, path in (("--report", args.report), ("--trajectory", args.trajectory)):
        if path is not None and not Path(path).is_file():
            raise RoblineError(f"{option} {path}: no such file")
    if args.task and out.suffix.lower() in (".json", ".csv"):
        raise RoblineError(f"-o {out}: the page is an .html file (--run keeps its .json, .csv)")
    if args.task and not args.db:
        raise RoblineError(
            "--run needs --db: the database the run calibrates (made from the task's cell "
            "if it does not exist) is the cell the page draws"
        )
    status = 0
    report_path, trajectory_path = args.report, args.trajectory
    if args.task:  # the run's own files beside the page: FILE.json, FILE.csv (+ .csv.json)
        report_path, trajectory_path = str(out.with_suffix(".json")), str(out.with_suffix(".csv"))
        Path(trajectory_path).unlink(missing_ok=True)
        status = run_recorded(args.task, args.db, report_path, trajectory_path, args.seed)
        if not Path(trajectory_path).exists():
            trajectory_path = None  # nothing moved (the plan failed)
    report = read_report(Path(report_path)) if report_path else None
    trajectory = read_trajectory(trajectory_path) if trajectory_path else None
    with CellDatabase.open(db_path(args)) as db:
        scene = build_scene(db, args.revision, args.magnify, map_magnify=args.magnify_map)
        if report is not None:
            scene.placements = placements_of(report, db.snapshot(scene.revision))
    motion = motion_of(scene, trajectory, 1.0 / args.fps) if trajectory else None
    shown = args.frames or ["world", *scene.tcf]
    page = write_page(out, scene_data(scene, motion, shown))
    size = page.stat().st_size / 1e6
    what = f"{motion.duration:.1f} s of motion, {len(motion.t)} frames" if motion else "no motion"
    print(f"wrote {page} ({size:.1f} MB: {scene.title}, {what}); open it in a browser")
    return status


__all__ = ["add_commands"]
