"""`robline db ...`: build, inspect, edit and roll back the live cell database."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from robline.cell.db import CellDatabase
from robline.cell.export import export_cell
from robline.cell.fields import MAX_OFFSET
from robline.cell.loader import load_cell_file
from robline.cell.snapshot import Revision
from robline.cli.commands import DB_ENV, db_path, help_of
from robline.cli.format import delta, pose_json, rpy_deg, shown_path, table, xyz_mm
from robline.errors import DatabaseError
from robline.geometry import DEG, MM, pose, rpy_to_matrix


def add_commands(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register `robline db` and its subcommands."""
    db = sub.add_parser(
        "db",
        help=help_of("db"),
        description="The live cell database: one SQLite file per cell. Every "
        "change is a revision with its source, time and reason; nothing is "
        "overwritten.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    dsub = db.add_subparsers(dest="db_command", metavar="COMMAND")

    def cmd(
        name: str,
        func: Callable[[argparse.Namespace], int],
        help: str,
        description: str = "",
    ) -> argparse.ArgumentParser:
        p = dsub.add_parser(
            name,
            help=help,
            description=description or help,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        p.set_defaults(run=func)
        if name != "init":
            p.add_argument(
                "--db",
                help=f"the cell database (default: ${DB_ENV}, or the only "
                "*.db file in the current folder)",
            )
        return p

    p = cmd(
        "init",
        _init,
        "create a cell database from a cell file",
        "Check a cell file (YAML, mm and deg) and create its database. A malformed file "
        "is reported as file:line:col: message, and no database is created. The database "
        "records which cell file's virtual cell it runs on: this one (for an export, the "
        "one its `virtual_cell:` names); its simulation section stays in the file.",
    )
    p.add_argument("cell", help="the cell file, e.g. cells/scara_assembly.yaml")
    p.add_argument("--db", help="database file to create (default: CELLNAME.db here)")
    p.add_argument("--force", action="store_true", help="replace an existing database file")

    p = cmd("show", _show, "list frames, tools and the robot")
    p.add_argument(
        "--frame",
        help="show one frame (a name or a path like a_region/a1) "
        "resolved in the world (or flange) frame",
    )
    p.add_argument("--revision", type=int, help="show the cell as it was at this revision")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")

    p = cmd(
        "history",
        _history,
        "list revisions, or one frame's changes",
        "Every revision, oldest first: who changed what (nominal, calibration, manual, "
        "rollback), when and why. With FRAME: that frame's values and how far each moved.",
    )
    p.add_argument("frame", nargs="?", help="only revisions that changed this frame")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")

    p = cmd(
        "export",
        _export,
        "write the current cell back as a cell file",
        "Write the head revision (or --revision) as cell YAML that `db init` accepts again. "
        "It holds the database's values, not a virtual cell: no simulation section, but "
        "`virtual_cell:` naming the cell file whose virtual cell the database runs on, so that "
        "a database made from the export runs on the same one.",
    )
    p.add_argument("-o", "--output", help="file to write (default: standard output)")
    p.add_argument("--revision", type=int, help="export the cell as it was at this revision")

    p = cmd(
        "set",
        _set,
        "edit a frame's pose by hand (a new revision)",
        "Set FRAME's pose in its parent frame. Give --xyz and/or --rpy; what is not given "
        "keeps its current value. A reason is required: it is kept in the history.",
    )
    p.add_argument("frame", help="the frame to change")
    p.add_argument("--xyz", nargs=3, type=float, metavar=("X", "Y", "Z"), help="position [mm]")
    p.add_argument(
        "--rpy",
        nargs=3,
        type=float,
        metavar=("R", "P", "Y"),
        help="roll, pitch, yaw [deg] (fixed axes X, Y, Z)",
    )
    p.add_argument("--reason", required=True, help="why (kept in the history)")

    p = cmd(
        "rollback",
        _rollback,
        "return frames to their values at a revision",
        "Append a revision that sets every frame changed since REV back to its value at "
        "REV. Nothing is deleted: the rollback itself can be rolled back.",
    )
    p.add_argument("revision", type=int, help="the revision to return to")
    p.add_argument("--reason", default="", help="why (default: 'rollback to REV')")

    def help_only(_args: argparse.Namespace) -> int:
        db.print_help()
        return 0

    db.set_defaults(run=help_only)


def _open(args: argparse.Namespace) -> CellDatabase:
    return CellDatabase.open(db_path(args))


def _init(args: argparse.Namespace) -> int:
    cell = load_cell_file(args.cell)
    spec = cell.spec
    path = Path(args.db or f"{spec.name}.db")
    if os.path.lexists(path) and not args.force:
        raise DatabaseError(f"{path} already exists: pass --force to replace it")
    with CellDatabase.create(
        path,
        spec,
        reason=f"db init {args.cell}",
        overwrite=args.force,
        virtual_cell=cell.virtual_cell,
    ) as db:
        print(
            f"created {path}: cell {spec.name!r}, robot {spec.robot.name!r}, "
            f"{len(spec.tools)} tools, {len(spec.frames)} frames, revision {db.head()}; "
            f"virtual cell {shown_path(cell.virtual_cell)}"
        )
    return 0


def _show(args: argparse.Namespace) -> int:
    with _open(args) as db:
        snap = db.snapshot(args.revision)
        if args.frame:
            rec = snap.frame(args.frame)
            root = snap.root(rec.name)
            T = snap.pose(rec.name)
            if args.json:
                print(
                    json.dumps(
                        {
                            "frame": rec.name,
                            "kind": rec.kind,
                            "parent": rec.parent,
                            "revision": rec.revision,
                            "in_parent": pose_json(rec.T),
                            f"in_{root}": pose_json(T),
                            "attrs": rec.attrs,
                        },
                        indent=2,
                    )
                )
                return 0
            print(f"{rec.name} ({rec.kind}), parent {rec.parent}, set in revision {rec.revision}")
            print(f"  in {rec.parent}: xyz [mm] {xyz_mm(rec.T)}   rpy [deg] {rpy_deg(rec.T)}")
            if root != rec.parent:  # a frame right under world / flange: said once
                print(f"  in {root}: xyz [mm] {xyz_mm(T)}   rpy [deg] {rpy_deg(T)}")
            return 0
        spec = db.spec(args.revision)
        frames = [r for r in snap.frames.values() if r.parent is not None]
        if args.json:
            print(
                json.dumps(
                    {
                        "cell": spec.name,
                        "revision": snap.revision,
                        "head": db.head(),
                        "robot": {
                            "name": spec.robot.name,
                            "model": spec.robot.model,
                            "urdf": spec.robot.urdf,
                            "flange": spec.robot.flange,
                            "repeatability_mm": spec.robot.repeatability / MM,
                        },
                        "tools": {
                            n: {"kind": t.kind, "params": t.params} for n, t in spec.tools.items()
                        },
                        "frames": {
                            r.name: {
                                "kind": r.kind,
                                "parent": r.parent,
                                "revision": r.revision,
                                **pose_json(r.T),
                                "attrs": r.attrs,
                            }
                            for r in frames
                        },
                    },
                    indent=2,
                )
            )
            return 0
        src = (spec.robot.model and f"example-robot-data {spec.robot.model}") or spec.robot.urdf
        print(f"cell {spec.name}  (revision {snap.revision} of {db.head()}, {db.path})")
        print(
            f"robot {spec.robot.name}: {src}, flange {spec.robot.flange}, "
            f"repeatability {spec.robot.repeatability / MM:g} mm, "
            f"joints {', '.join(j.name for j in spec.robot.joints)}"
        )
        print()
        print(
            table(
                ["tool", "kind", "tcf xyz [mm]", "tcf rpy [deg]", "rev"],
                [
                    [
                        n,
                        t.kind,
                        xyz_mm(snap.frame(n).T),
                        rpy_deg(snap.frame(n).T),
                        snap.frame(n).revision,
                    ]
                    for n, t in spec.tools.items()
                ],
                right=[4],
            )
        )
        print()
        rows = [
            [r.name, r.kind, r.parent, xyz_mm(r.T), rpy_deg(r.T), r.revision]
            for r in frames
            if r.name not in spec.tools
        ]
        print(
            table(
                ["frame", "kind", "parent", "xyz in parent [mm]", "rpy [deg]", "rev"],
                rows,
                right=[5],
            )
        )
    return 0


def _history(args: argparse.Namespace) -> int:
    with _open(args) as db:
        if args.frame:
            name = db.frame(args.frame).name  # checks the name, resolves a path
        revs = db.history(name if args.frame else None)
        if args.json:
            print(
                json.dumps(
                    [
                        {
                            "revision": r.id,
                            "time": r.time,
                            "source": r.source,
                            "reason": r.reason,
                            "data": r.data,
                            "changes": [
                                {
                                    "frame": c.frame,
                                    "old": None if c.old is None else pose_json(c.old),
                                    "new": pose_json(c.new),
                                }
                                for c in r.changes
                                if not args.frame or c.frame == name
                            ],
                            "models": [
                                {"region": m.region, "old": m.old, "new": m.new}
                                for m in r.models
                                if not args.frame or m.region == name
                            ],
                        }
                        for r in revs
                    ],
                    indent=2,
                )
            )
            return 0
        if args.frame:
            rows = []
            for r in revs:
                c = next((c for c in r.changes if c.frame == name), None)
                if c is None:  # a revision that set only the region's local error model
                    m = next(m for m in r.models if m.region == name)
                    what = "model removed" if m.new is None else f"model {m.new.get('model', '?')}"
                    rows.append([r.id, r.time[:19], r.source, what, "", "", r.reason])
                    continue
                rows.append(
                    [
                        r.id,
                        r.time[:19],
                        r.source,
                        xyz_mm(c.new),
                        rpy_deg(c.new),
                        delta(c.old, c.new),
                        r.reason,
                    ]
                )
            print(f"history of {name}")
            print(
                table(
                    ["rev", "time (UTC)", "source", "xyz [mm]", "rpy [deg]", "moved by", "reason"],
                    rows,
                    right=[0],
                )
            )
        else:

            def changed(r: Revision) -> str:
                names = [c.frame for c in r.changes] + [f"model {m.region}" for m in r.models]
                return ", ".join(names[:4]) + (" ..." if len(names) > 4 else "")

            rows = [
                [r.id, r.time[:19], r.source, len(r.changes), changed(r), r.reason] for r in revs
            ]
            print(
                table(
                    ["rev", "time (UTC)", "source", "frames", "changed", "reason"],
                    rows,
                    right=[0, 3],
                )
            )
            from robline.cli.results import calibration_summary

            stats = [(r.id, calibration_summary(r.data)) for r in revs if r.source == "calibration"]
            for rev, line in stats:
                if line:
                    print(f"  rev {rev}: {line}")
    return 0


def _export(args: argparse.Namespace) -> int:
    with _open(args) as db:
        # paths relative to the file written; absolute on standard output (redirected anywhere)
        dest = Path(args.output).resolve().parent if args.output else None
        virtual_cell = db.virtual_cell()
        text = export_cell(db.spec(args.revision), dest, virtual_cell)
    if virtual_cell is None:
        print(
            "robline: note: the database records no virtual cell file: the export names none "
            "(a database made from it would run on its values with the default error model)",
            file=sys.stderr,
        )
    if args.output:
        Path(args.output).write_text(text, encoding="utf-8")
        print(f"wrote {args.output}")
    else:
        print(text, end="")
    return 0


def _check_pose_args(xyz: list[float] | None, rpy: list[float] | None) -> None:
    """--xyz and --rpy as the cell loader would accept them (finite; |xyz| <= MAX_OFFSET per
    axis), so that `db export` then `db init` reads back what `db set` wrote."""
    for flag, values, unit in (("--xyz", xyz, "mm"), ("--rpy", rpy, "deg")):
        if values is not None and not all(math.isfinite(v) for v in values):
            raise DatabaseError(
                f"{flag} must be finite numbers [{unit}], found "
                f"{' '.join(f'{v:g}' for v in values)}"
            )
    if xyz is not None and any(abs(v) * MM > MAX_OFFSET for v in xyz):
        raise DatabaseError(
            f"--xyz {' '.join(f'{v:g}' for v in xyz)} mm is not plausible (expected a magnitude "
            f"of 0 to {MAX_OFFSET / MM:g} mm per axis, as in a cell file): check the unit (mm)"
        )


def _set(args: argparse.Namespace) -> int:
    if args.xyz is None and args.rpy is None:
        raise DatabaseError("nothing to set: give --xyz X Y Z [mm] and/or --rpy R P Y [deg]")
    _check_pose_args(args.xyz, args.rpy)
    with _open(args) as db:
        snap = db.snapshot()  # the frame and the head it was read at, one transaction
        rec = snap.frame(args.frame)
        R = rec.T[:3, :3] if args.rpy is None else rpy_to_matrix(*(np.array(args.rpy) * DEG))
        p = rec.T[:3, 3] if args.xyz is None else np.array(args.xyz) * MM
        new = pose(R, p)
        rev = db.set_frame(rec.name, new, args.reason, base=snap.revision)
        print(f"revision {rev}: {rec.name} moved by {delta(rec.T, new)}")
    return 0


def _rollback(args: argparse.Namespace) -> int:
    with _open(args) as db:
        rev = db.rollback(args.revision, args.reason or f"rollback to revision {args.revision}")
        changed = db.changes(rev)  # this revision's, not the newest (another writer's)
        print(
            f"revision {rev}: {len(changed)} frames back to their values at revision "
            f"{args.revision}" + (f" ({', '.join(c.frame for c in changed)})" if changed else "")
        )
    return 0
