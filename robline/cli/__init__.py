"""The `robline` command: build and inspect the live cell database.

Every mistake of the user's (a malformed cell file, an unknown frame, a
revision that does not exist) prints one line and exits with status 2; no
traceback. Output is plain tables; `--json` gives the same data for tools.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from collections.abc import Sequence

# robline's matrices are small (a map's Jacobian is a few hundred rows by tens of columns):
# OpenBLAS's threads only contend for a busy machine's cores with the process's own work
# (and with a twin's Dask workers, which inherit this). Set before numpy loads it; a user's
# own setting wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from robline import __version__
from robline.errors import CellFileError, RoblineError, shortened

EXIT_USER_ERROR = 2

DESCRIPTION = """\
robline: off-line programming for robot workcells, with the calibration that
makes the program's model of the cell match the real cell (Red & Wang 1997).

The cell lives in a database (SQLite, one file per cell) built from a cell
file (YAML, mm and deg). Every change to a frame - nominal, calibration,
manual edit, rollback - is a revision with its source, time and reason.
"""

EPILOG = """\
examples:
  robline check tasks/assembly.yaml                         plan and check, move nothing
  robline run tasks/assembly.yaml --seed 1 --report r.json  run on the virtual cell
  robline db init cells/scara_assembly.yaml --db scara.db   build the database
  robline db show --db scara.db                             frames, tools, robot
  robline db show --db scara.db --frame a_region/a1         one frame, in world
  robline db set p_ref --db scara.db --xyz 10 10.2 12 --reason "re-measured"
  robline calibrate camera_tcf --db scara.db               calibrate the camera TCF
  robline db history p_ref --db scara.db                    what changed, when
  robline db rollback 1 --db scara.db --reason "undo"       back to revision 1
  robline db export --db scara.db -o cell.yaml              back to a cell file
  robline ik a_region/hole3 --tool vacuum --offset 0 0 10 --db scara.db
                                        joint values, every branch, 10 mm above hole3
  robline fk 10 45 -120 30 --tool camera --db scara.db      where the camera TCF is
  robline plot --db scara.db --report r.json -o figures     the calibration and the run, drawn

Run `robline db --help` or `robline db COMMAND --help` for each command.
Lengths on the command line are in mm, angles in deg.
"""


def _command_in(argv: Sequence[str]) -> str | None:
    """The command `argv` asks for (its first word that is not an option), or None."""
    return next((a for a in argv if not a.startswith("-")), None)


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser of every robline command; given `argv`, only the module of the
    command it asks for is imported (`robline.cli.commands`), the others are listed by
    their help: `robline --help` imports none of them."""
    import importlib

    from robline.cli.commands import COMMANDS

    parser = argparse.ArgumentParser(
        prog="robline",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"robline {__version__}")
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="log more (-v info, -vv debug)"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    asked = None if argv is None else _command_in(argv)
    wanted = {m for m, _ in COMMANDS.values()} if argv is None else set()
    if asked in COMMANDS:
        wanted.add(COMMANDS[asked][0])
    done: set[str] = set()
    for name, (module, text) in COMMANDS.items():
        if module not in wanted:
            sub.add_parser(name, help=text, add_help=False)
        elif module not in done:
            done.add(module)
            importlib.import_module(f"robline.cli.{module}").add_commands(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `robline` console script; returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=[logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)],
        format="%(levelname)s %(name)s: %(message)s",
    )
    if not getattr(args, "run", None):
        parser.print_help()
        return EXIT_USER_ERROR if args.command is None else 0
    try:
        return int(args.run(args) or 0)
    except RoblineError as exc:
        located = isinstance(exc, CellFileError) and exc.mark is not None
        text = "\n".join(shortened(line) for line in str(exc).splitlines())  # short excerpts
        print(text if located else f"robline: error: {text}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("robline: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug of robline's, not the user's: say so, briefly
        if args.verbose:
            raise
        print(
            f"robline: internal error: {type(exc).__name__}: {exc} (run with -v for the "
            "traceback, and please report it)",
            file=sys.stderr,
        )
        return 1
