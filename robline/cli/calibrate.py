"""`robline calibrate STAGE`: run one calibration stage on the virtual cell, show the paper's
table (Table I for the camera, II for the tablet), and write the correction to the database.

A stage that fails a gate, loses its dot or stylus, or is stopped leaves the database as it
was (exit 1); bad options are refused before the robot moves (exit 2).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import yaml

from robline.cli.commands import help_of
from robline.cli.format import shown_path
from robline.cli.progress import move_bars
from robline.cli.reports import plain_json
from robline.cli.results import report
from robline.cli.run import add_sim_option, same_cell, virtual_cell_file
from robline.errors import RoblineError

TO_MM, TO_DEG = 1e3, 180.0 / math.pi  #: SI -> mm, rad -> deg (robline.geometry.MM is 1e-3)

EPILOG = """\
examples:
  robline calibrate camera_tcf --db scara.db                 the camera TCF (x, y, theta)
  robline calibrate camera_tcf --db scara.db -o repeats=5 -o extra=0 --dry-run
  robline calibrate camera_tcf --db ur5.db -o method=pose    the whole camera pose (six axes)
  robline calibrate tablet_tcf --tool vacuum --db scara.db   the vacuum TCF on the tablet
  robline db history --db scara.db                           each run with its statistics
  robline calibrate tcf_z --db ur5.db --from cal_dot          start with the camera above cal_dot

A stage starts from the cell's robot.home (or --from NAME): the robot moves there first, on a
collision-checked joint move, so a stage can run straight after `robline db init`.

Options (-o KEY=VALUE, the same as a task's calibrate step; lengths mm, angles deg):
  camera_tcf: tool, dot, repeats (10), move (8 mm), angle (120), extra (45), spread,
              method (lsq | closed_form), speed (50%), view_margin (1.5 mm),
              max_std {xy, theta}, max_change {xy, theta}, max_residual
              method pose (a six-axis arm: x, y, z and three angles from a dot grid in
              tilted views): tool, pattern (cal_grid), views (30), tilt (25), depth (5 mm),
              across (0.8 mm), speed, max_std {xy, theta}, max_change, max_residual
  tablet_tcf: tool, probe, tablet, repeats (10), move (20 mm), angle (90), extra (20),
              spread, turn_probe (true), hover (2 mm), edge_margin (10 mm), method, speed (80%),
              max_std {xy}, max_change {xy}, max_residual
  tcf_z:      tool, camera (or none), at (cal_dot), offset ([15, 0] mm), repeats (5),
              z_vac (skip the touch-off), clearance, overtravel, touch_speed (5 mm/s),
              focus_range (6 mm), focus_step (0.5 mm), speed, max_std_z, max_change_z,
              max_focus_mismatch
  rigid_body: frame (required), features (those under it), camera, touch (vacuum, or none),
              mode (3d | 2d), looks (8), sigma (0.1 mm), k_sigma (5), max_rotation (15),
              max_shift (5 mm)
  local_map:  region (required), features (those in its footprint, not on parts), camera,
              turns ([0, -60, -120] deg, or [0, 60, 120] where the arm moves less),
              repeats (5 sweeps), offset (4 mm: the dot off the
              image centre after the first sweep, for the camera's yaw), defocus (8 mm: the
              defocused looks, for the lean), holdout ([]), models (all), lever (true),
              search (8 mm), speed (50%), max_std {xy}, max_change {xy, theta}, max_residual
  (the defaults of gates, touch-off depths, sigma and max_shift are for a robot of 2 mm
  accuracy and 0.025 mm repeatability, and scale with the cell's robot: docs/calibration.md)
"""


def add_commands(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register `calibrate`."""
    p = sub.add_parser(
        "calibrate",
        help=help_of("calibrate"),
        description=__doc__,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "stage",
        help="the stage: tcf_z, camera_tcf, tablet_tcf, rigid_body, local_map (a touch-off is "
        "tcf_z's for a tool's Z, rigid_body's with touch for a part's height)",
    )
    p.add_argument("--db", required=True, help="the cell database to calibrate and update")
    p.add_argument("--tool", help="the tool to calibrate (default: the stage's own choice)")
    p.add_argument(
        "-o",
        "--option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a stage option (YAML value), e.g. -o repeats=5 -o 'max_std={xy: 0.01}'",
    )
    p.add_argument(
        "--from",
        dest="start",
        metavar="NAME",
        help="where the stage starts: 'home' (the cell's robot.home, the default when the "
        "cell has one) or a frame to start above (the tool 50 mm over it); the robot first "
        "moves there, collision-checked",
    )
    p.add_argument("--seed", type=int, help="seed of the virtual cell (default: the cell's)")
    add_sim_option(p)
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="measure and show the result, but do not change the database",
    )
    p.add_argument(
        "--json",
        nargs="?",
        const="-",
        metavar="FILE",
        help="the correction (statistics, raw samples) as JSON: on standard output (the report "
        "then on standard error), or into FILE",
    )
    p.set_defaults(run=_calibrate)


def parse_options(items: list[str], tool: str | None) -> dict[str, Any]:
    """`KEY=VALUE` strings (YAML values) as a stage's options."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise RoblineError(f"-o {item!r}: write an option as KEY=VALUE, e.g. -o repeats=5")
        try:
            out[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            raise RoblineError(f"-o {item!r}: the value is not valid YAML ({exc})") from None
    if tool is not None:
        out["tool"] = tool
    return out


def _calibrate(args: argparse.Namespace) -> int:
    from robline.calibration.base import StageContext, apply_correction
    from robline.calibration.moves import SPEED_SCALE, check_chain, go_to_start, start_joints
    from robline.calibration.registry import get_stage
    from robline.cell.db import CellDatabase
    from robline.errors import CalibrationError
    from robline.job.runner import stage_path_checker
    from robline.robot.cell_robot import CellRobot
    from robline.robot.collision import CollisionWorld
    from robline.sim import VirtualCell

    if not Path(args.db).exists():
        raise RoblineError(
            f"{args.db} does not exist: build it with `robline db init CELL.yaml --db {args.db}`"
        )
    options = parse_options(args.option, args.tool)
    stage = get_stage(args.stage)
    sim = virtual_cell_file(args.sim, None) if args.sim is not None else None
    with CellDatabase.open(args.db) as db:
        if sim is None:
            sim = virtual_cell_file(None, db.virtual_cell())
        same_cell(db.spec(), sim)
        robot = CellRobot(db)
        cell = VirtualCell.from_file(sim, seed=args.seed)
        tools = [n for n, t in robot.tools.items() if t.kind != "probe"]
        check = stage_path_checker(CollisionWorld.from_cell(robot.robot, db, tools=tools))
        start = args.start or ("home" if robot.home is not None else None)
        q0 = (
            cell.joints() if start is None else start_joints(robot, start, args.tool, cell.joints())
        )
        if start is not None:  # the move there, checked before anything moves
            check_chain(
                StageContext(db, robot, None, cell.joints(), check), [(q0, start)], SPEED_SCALE
            )
        stage.check(options, StageContext(db, robot, None, q0, check))
        out = sys.stderr if args.json == "-" else sys.stdout  # JSON alone on stdout
        print(
            f"robline calibrate {args.stage}: database {args.db} (revision {db.head()}); "
            f"virtual cell seed {cell.seed} ({shown_path(sim.virtual_cell)})",
            flush=True,
            file=out,
        )
        try:
            if start is not None:
                go_to_start(robot, cell, q0, check, f"the start ({start})")
            base = db.head()  # what the stage reads: its correction is checked against it
            with move_bars(args.stage) as bars:
                correction = stage.run(
                    options, StageContext(db, robot, cell, cell.joints(), check, bars)
                )
        except CalibrationError as exc:
            print(f"robline: {exc}", file=sys.stderr)
            return 1
        print(file=out)
        print("\n".join(report(correction.result)), file=out)
        if args.json == "-":
            print(json.dumps(plain_json(correction.data), indent=2))
        elif args.json:
            Path(args.json).write_text(
                json.dumps(plain_json(correction.data), indent=2), encoding="utf-8"
            )
            print(f"wrote {args.json}", file=out)
        if args.dry_run:
            print("\n--dry-run: the database is unchanged", file=out)
            return 0
        rev = apply_correction(db, correction, base)
        print(f"\nrevision {rev}: {correction.reason}", file=out)
    return 0


__all__ = ["add_commands", "parse_options"]
