"""The `robline` commands by name: the module that registers each and its one-line help.

`robline.cli.build_parser` imports only the module of the command asked for (its
arguments and its code); every other command is listed by its help alone, so that
`robline --help` and a mistyped command answer without importing Pinocchio, NumPy or
the rest. Nothing here imports more than the standard library.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

#: command -> (its module under robline.cli, its help), in the order `--help` lists them
COMMANDS: dict[str, tuple[str, str]] = {
    "check": ("run", "check a task script without moving anything"),
    "run": ("run", "plan, check and run a task on the virtual cell"),
    "calibrate": ("calibrate", "run a calibration stage and update the database"),
    "db": ("db", "build, inspect, edit and roll back the cell database"),
    "fk": ("robot", "where a tool's TCF is for given joint values"),
    "ik": ("robot", "joint values that put a tool on a target"),
    "export": ("export", "write a task as a URScript, RAPID or KRL program"),
    "plot": ("plot", "figures of the calibration and of a run (PNG and SVG)"),
    "view": ("view", "the cell, a run and its calibration in a 3-D page (HTML, opens from disk)"),
    "twin": ("twin", "the Monte Carlo of a task over many virtual cells (Dask)"),
}

#: the environment variable naming the default cell database
DB_ENV = "ROBLINE_DB"


def help_of(command: str) -> str:
    """The one-line help of `command`."""
    return COMMANDS[command][1]


def db_path(args: argparse.Namespace) -> Path:
    """The database a command works on: `--db`, else `$ROBLINE_DB`, else the only `*.db`
    here; a DatabaseError saying which to pass otherwise."""
    if args.db:
        return Path(args.db)
    if os.environ.get(DB_ENV):
        return Path(os.environ[DB_ENV])
    found = sorted(Path(".").glob("*.db"))
    if len(found) == 1:
        return found[0]
    from robline.errors import DatabaseError

    raise DatabaseError(
        "which database? pass --db PATH (or set $ROBLINE_DB)"
        + (f"; found several here: {', '.join(map(str, found))}" if found else "")
    )


__all__ = ["COMMANDS", "DB_ENV", "db_path", "help_of"]
