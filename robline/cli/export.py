"""`robline export TASK --format urscript|rapid|krl`: the task as a program for a real
controller, planned against the database's head (after calibration)."""

from __future__ import annotations

import argparse
import sys
from datetime import UTC, datetime
from pathlib import Path

from robline.cli.commands import help_of
from robline.cli.format import shown_path
from robline.cli.run import database_of, parse_or_report
from robline.errors import ExportError

DESCRIPTION = """\
Plan a task against the cell database's head revision, as `robline run` would just before
each step, and write it as a program for a real controller: URScript (a UR arm), RAPID
(ABB) or KRL (KUKA, a .src and its .dat). The targets carry every correction the database
holds, the local maps' pre-correction included; the program's header names the database
revision and every calibration it depends on.

`calibrate` steps cannot run on a controller: export from a database in which they ran
(`robline run TASK --db DB` first). They are listed in the header as skipped; a step
whose stage has never run on the database is refused. A step the language cannot express
is an error naming the step (exit 2); nothing is written, and files are written whole or
not at all.
"""

EPILOG = """\
examples:
  robline run tasks/ur5_assembly.yaml --db ur5.db            calibrate and run first
  robline export tasks/ur5_assembly.yaml --db ur5.db -o ur5  -> ur5.script (URScript)
  robline export tasks/assembly.yaml --db scara.db --format krl -o assembly
                                                             -> assembly.src, assembly.dat
The default format is the cell's `robot.controller`. docs/export.md lists what each
program assumes about the controller.
"""


def add_commands(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register `robline export`."""
    p = sub.add_parser(
        "export",
        help=help_of("export"),
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("task", help="the task script (YAML)")
    p.add_argument("--db", help="the calibrated database (default: the task's db or cell)")
    p.add_argument(
        "--format",
        choices=("urscript", "rapid", "krl"),
        help="the controller's language (default: the cell's robot.controller)",
    )
    p.add_argument(
        "-o",
        "--output",
        metavar="FILE",
        help="where to write, the suffix the language's (default: robline_<task> here)",
    )
    p.set_defaults(run=_export)


def _export(args: argparse.Namespace) -> int:
    from robline.export import render, write_files

    script = parse_or_report(args.task)
    if script is None:
        return 2
    with database_of(script, args.db, create=False) as (db, note):
        language = args.format or db.spec().robot.controller
        if language is None:
            print(
                f"robline: the cell {db.spec().name!r} names no controller (robot.controller): "
                "say which with --format urscript|rapid|krl; nothing was written",
                file=sys.stderr,
            )
            return 2
        try:
            program, texts = render(script, db, language, datetime.now(UTC), shown_path(db.path))
        except ExportError as exc:
            print(f"{exc} ({language}); nothing was written", file=sys.stderr)
            return 2
    base = Path(args.output) if args.output else Path(f"robline_{program.task}")
    if not base.resolve().parent.is_dir():
        print(f"robline: {base.parent} is not a folder; nothing was written", file=sys.stderr)
        return 2
    paths = write_files(base, texts)
    moves = sum(1 for i in program.instructions if hasattr(i, "duration"))
    print(
        f"wrote {', '.join(shown_path(p) for p in paths)}: {language} program of "
        f"{program.task!r} ({moves} motions) from {note} at revision {program.revision}, "
        f"{len(program.calibrations)} calibration revision(s) in its header"
        + (f", {len(program.skipped)} calibration step(s) skipped" if program.skipped else "")
    )
    return 0


__all__ = ["add_commands"]
