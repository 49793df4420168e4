"""`robline fk` and `robline ik`: the cell's robot, tool by tool, against the live database."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from robline.cell.db import CellDatabase
from robline.cli.commands import db_path, help_of
from robline.cli.format import pose_json, rpy_deg, table, terminal_width, xyz_mm
from robline.errors import IKError, RoblineError, SourceMark, TaskFileError
from robline.geometry import DEG, MM
from robline.plan.targets import tcf_on_target
from robline.robot.cell_robot import CellRobot
from robline.robot.ik import Configuration
from robline.task import values
from robline.task.steps import Offset

#: where a --configuration value "stands" (values.configuration wants a mark; never printed)
_ARGUMENT = SourceMark("<command line>", 1, 1)


def add_commands(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register `robline fk` and `robline ik` (`robline.cli.commands.db_path` finds the
    database)."""
    p = sub.add_parser(
        "fk",
        help=help_of("fk"),
        description="Forward kinematics of a tool's TCF (its frame in the database "
        "now) for joint values in deg (mm for prismatic joints).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  robline fk --db scara.db --tool vacuum 10 45 -120 30\n"
        "  robline fk --db scara.db --tool vacuum --frame a_ref 10 45 -120 30",
    )
    p.add_argument("joints", nargs="+", type=float, help="joint values [deg | mm], base to flange")
    p.add_argument("--tool", required=True, help="the tool whose TCF to report")
    p.add_argument(
        "--frame",
        default="base",
        help="report the TCF in this frame: base (the robot's, default), world, or any frame "
        "of the cell (a board's reference, a target)",
    )
    p.add_argument("--db", help="the cell database")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(run=lambda a: _fk(a, db_path(a)))

    p = sub.add_parser(
        "ik",
        help=help_of("ik"),
        description="Inverse kinematics: put TOOL's TCF on TARGET (any frame, or a "
        "path like a_region/hole1), its Z axis along the target's -Z, optionally "
        "offset in the target's axes (--offset 0 0 10 = 10 mm above). Lists every "
        "branch within joint limits, with what it collides with there (a tool on its "
        "target touches it: offset the goal for the approach) and whether the joint move "
        "from the robot's home reaches it collision-free; or says how far out of reach the "
        "pose is.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  robline ik a_region/hole3 --tool vacuum --offset 0 0 10 "
        "--db scara.db\n  robline ik p1 --tool camera --configuration elbow=left "
        "--db scara.db",
    )
    p.add_argument("target", help="the target frame")
    p.add_argument("--tool", required=True, help="the tool to put there")
    p.add_argument(
        "--offset",
        nargs=3,
        type=float,
        metavar=("X", "Y", "Z"),
        default=(0, 0, 0),
        help="offset in the target's axes [mm]",
    )
    p.add_argument(
        "--configuration",
        default="",
        help="a branch, e.g. 'elbow=up,shoulder=left,wrist=noflip' (UR) or 'elbow=left' (SCARA)",
    )
    p.add_argument("--db", help="the cell database")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(run=lambda a: _ik(a, db_path(a)))


def _units(cr: CellRobot) -> list[float]:
    return [MM if k == "prismatic" else DEG for k in cr.robot.limits.kinds]


def _fk(args: argparse.Namespace, path: Path) -> int:
    with CellDatabase.open(path) as db:
        cr = CellRobot(db)
        if len(args.joints) != cr.robot.nq:
            raise RoblineError(
                f"the robot has {cr.robot.nq} joints "
                f"({', '.join(cr.robot.limits.names)}); {len(args.joints)} given"
            )
        bad = [v for v in args.joints if not math.isfinite(v)]
        if bad:
            raise RoblineError(
                f"joint values must be finite numbers [deg | mm], found "
                f"{' '.join(f'{v:g}' for v in args.joints)}"
            )
        q = np.array(args.joints) * _units(cr)
        T = cr.fk_tcf(q, args.tool)  # in the base frame m
        frame = args.frame
        if frame != "base":  # T_frame_tcf = T_frame_base T_base_tcf
            T = db.resolve(frame, "base") @ T
        excess, joint = cr.robot.limit_violation(q)
        if args.json:
            print(
                json.dumps(
                    {
                        "tool": args.tool,
                        "frame": frame,
                        f"T_{frame}_tcf": pose_json(T),
                        "within_limits": excess == 0.0,
                    },
                    indent=2,
                )
            )
            return 0
        print(f"{args.tool} TCF in {frame}: xyz [mm] {xyz_mm(T)}   rpy [deg] {rpy_deg(T)}")
        if excess > 0:
            print(f"note: joint {joint} is outside its limits")
    return 0


def _configuration(text: str) -> Configuration | None:
    """--configuration as a task script's `configuration:` is read (one unlocated line)."""
    if not text.strip():
        return None
    try:
        return Configuration(**values.configuration(text, _ARGUMENT, "--configuration"))
    except TaskFileError as exc:
        raise RoblineError(exc.errors[0][1]) from exc


def _ik(args: argparse.Namespace, path: Path) -> int:
    with CellDatabase.open(path) as db:
        cr = CellRobot(db)
        if not all(math.isfinite(v) for v in args.offset):
            raise RoblineError(
                f"--offset must be finite numbers [mm], found "
                f"{' '.join(f'{v:g}' for v in args.offset)}"
            )
        x, y, z = (float(v) * MM for v in args.offset)
        offset = Offset((x, y, z))
        T_m_tcf = tcf_on_target(cr.T_m_frame(args.target), offset)
        wanted = _configuration(args.configuration)
        T_m_e = T_m_tcf @ np.linalg.inv(cr.T_e_tcf(args.tool))
        if hasattr(cr.solver, "solve_all") and wanted is None:
            solutions = cr.solver.solve_all(T_m_e)
            if not solutions:  # let solve() say why (limits, reach)
                solutions = [cr.solver.solve(T_m_e)]
        else:
            solutions = [cr.solver.solve(T_m_e, configuration=wanted)]
        units = _units(cr)
        names = cr.robot.limits.names
        checks = [_assess(cr, db, s.q) for s in solutions]
        if args.json:
            print(
                json.dumps(
                    {
                        "target": args.target,
                        "tool": args.tool,
                        "solutions": [
                            {
                                "configuration": {
                                    k: getattr(s.configuration, k)
                                    for k in ("shoulder", "elbow", "wrist")
                                    if getattr(s.configuration, k)
                                },
                                "joints": dict(
                                    zip(names, (float(v) / u for v, u in zip(s.q, units)))
                                ),
                                "at_goal": at,
                                "from_home": home,
                            }
                            for s, (at, home) in zip(solutions, checks)
                        ],
                    },
                    indent=2,
                )
            )
            return 0
        print(
            f"{args.tool} on {args.target} (offset {tuple(args.offset)} mm): "
            f"{len(solutions)} solution(s) within joint limits"
        )
        heads = ["branch"] + [f"{n} [{'mm' if u == MM else 'deg'}]" for n, u in zip(names, units)]
        heads += ["at the goal", "from home"]
        rows = [
            [str(s.configuration)] + [f"{v / u:.3f}" for v, u in zip(s.q, units)] + list(c)
            for s, c in zip(solutions, checks)
        ]
        print(table(heads, rows, right=list(range(1, len(names) + 1)), width=terminal_width()))
    return 0


def _assess(cr: CellRobot, db: CellDatabase, q: np.ndarray) -> tuple[str, str]:
    """What a branch meets: the colliding pairs at its joints (a tool on its target touches
    it: offset the goal to see the approach), and whether the joint move from the robot's
    home gets there without a collision ("free", the first collision, or why not)."""
    from robline.robot.collision import CollisionWorld
    from robline.trajectory.joint import plan_joint_move

    world = CollisionWorld.from_cell(cr.robot, db)
    pairs = world.check(q).pairs
    at = "free" if not pairs else ", ".join(f"{a} with {b}" for a, b in pairs)
    try:
        traj = plan_joint_move(cr.parked, q, cr.robot.limits, 0.5)
    except RoblineError as exc:
        return at, f"cannot be planned: {exc}"
    hit = world.check_path(traj.q[:-1]) if len(traj.q) > 1 else None
    if hit is None:
        return at, "free"
    first = ", ".join(f"{a} with {b}" for a, b in hit.report.pairs)
    return at, f"collides {traj.t[hit.index]:.2f} s in: {first}"


__all__ = ["IKError", "add_commands"]
