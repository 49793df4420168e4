"""The paper's Table III for a run on the virtual cell: the robot's error at the job's
configurations, local compensation off and on (scoring: it reads the truth).

The configurations: the camera's TCF commanded onto each target of the cell that lies in
a region (the six grips on the part board, the six holes on the assembly board: 12 for
the paper's assembly), on the arm branch of the region's map, as the planner would
command it from the database at the end of the run:

- off: the nominal IK of the goal, uncorrected;
- on: the goal pre-corrected by the region's local map (`robline.compensation.regions`,
  the planner's own code path; the same as off where the region has no map).

At each, the TRUE camera (true robot, true TCF, no repeatability noise: the systematic
error) is compared with where the camera belongs: the database's target on its board as
the board truly lies on the table (a hand-placed board sits a millimetre from where the
database has it; the target's pose on the board is the database's). Off is then the
robot's error and the board's together, which the paper's map takes out in one (its
features sit on the board); on is what is left. It is not the error of where a part
was located on its board (the placement table has that). None of these points is a
mapping feature: they are held out. ΔX, ΔY [m] in the base frame, Δθ [rad] the yaw of
the true TCF about the true goal's Z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robline.cell.snapshot import Snapshot
from robline.cell.spec import BASE
from robline.compensation.regions import Compensator
from robline.errors import RoblineError
from robline.geometry import inv
from robline.plan.targets import tcf_on_target
from robline.robot.cell_robot import CellRobot
from robline.robot.ik import Configuration
from robline.sim.cell import VirtualCell
from robline.sim.truth import Truth


@dataclass(frozen=True)
class TargetDeviation:
    """The robot's deviation at one configuration (a row of Table III; a measured deviation,
    not an exception): its target, the mapped region (None: planned uncorrected), and
    (ΔX, ΔY, Δθ) [m, m, rad] with the compensation off and on."""

    target: str
    region: str | None
    off: tuple[float, float, float]
    on: tuple[float, float, float]


@dataclass(frozen=True)
class ErrorStats:
    """Over a set of configurations, per component (ΔX, ΔY, Δθ): the worst |Δ|, the mean
    |Δ| and the population standard deviation of Δ [m, m, rad]; `n` configurations."""

    n: int
    worst: tuple[float, float, float]
    average: tuple[float, float, float]
    std: tuple[float, float, float]

    @classmethod
    def of(cls, rows: list[tuple[float, float, float]]) -> ErrorStats:
        a = np.array(rows, dtype=float).reshape(-1, 3)
        return cls(
            len(a),
            tuple(np.max(np.abs(a), axis=0)),
            tuple(np.mean(np.abs(a), axis=0)),
            tuple(np.std(a, axis=0)),
        )


def robot_errors(
    cell: VirtualCell, robot: CellRobot, snap: Snapshot, tool: str = "camera"
) -> list[TargetDeviation]:
    """Table III's rows (module docstring): `robot` and `snap` the database at the end."""
    comp = Compensator(robot.error_jacobian)
    comp.update(snap)
    truth = cell.truth
    T_e_db = robot.T_e_tcf(tool)
    T_e_true = truth.T_e_tcf(tool)
    rows: list[TargetDeviation] = []
    q = cell.joints()
    T_m_w = inv(truth.T_w_m)
    for name, rec in snap.frames.items():
        if rec.kind != "target":
            continue
        T_m_target = snap.resolve(BASE, name)
        region = comp.region_at(T_m_target)
        if region is None:
            continue
        T_goal = tcf_on_target(T_m_target)
        T_true_goal = tcf_on_target(_board_shift(snap, truth, T_m_w, name) @ T_m_target)
        try:
            sol = robot.ik_tcf(T_goal, tool, q, region.configuration)
        except RoblineError:
            continue  # not a configuration of this tool
        q = sol.q

        def solve(
            T: np.ndarray, conf: Configuration | None, seed: np.ndarray = sol.q
        ) -> np.ndarray:
            q_sol: np.ndarray = robot.solver.solve_tcf(T, T_e_db, seed, conf).q
            return q_sol

        try:
            _, q_on, c = comp.goal(
                name, T_m_target, T_goal, T_e_db, tool, sol.q, sol.configuration, solve
            )
        except RoblineError:
            continue  # the corrected goal is out of reach: not a configuration to score
        rows.append(
            TargetDeviation(
                name,
                c.region if c.corrected else None,
                _error(truth.robot.fk(sol.q) @ T_e_true, T_true_goal),
                _error(truth.robot.fk(q_on) @ T_e_true, T_true_goal),
            )
        )
    return rows


def _board_shift(snap: Snapshot, truth: Truth, T_m_w: np.ndarray, name: str) -> np.ndarray:
    """The rigid move [m] in the base frame that takes the database's board of `name` (its
    nearest `reference` ancestor) to the true board; the identity for a frame on none."""
    board = snap.frames[name].parent
    while board is not None and snap.frames[board].kind != "reference":
        board = snap.frames[board].parent
    if board is None:
        return np.eye(4)
    shift: np.ndarray = T_m_w @ truth.T_w(board) @ inv(snap.resolve(BASE, board))
    return shift


def _error(T_true: np.ndarray, T_goal: np.ndarray) -> tuple[float, float, float]:
    d = (T_true[:3, 3] - T_goal[:3, 3])[:2]
    R = T_goal[:3, :3].T @ T_true[:3, :3]
    return float(d[0]), float(d[1]), math.atan2(float(R[1, 0]), float(R[0, 0]))


def table_iii(rows: list[TargetDeviation]) -> dict[str, dict[str, ErrorStats]]:
    """{region (and 'all'): {'off': stats, 'on': stats}} over the rows."""
    out: dict[str, dict[str, ErrorStats]] = {}
    groups: dict[str, list[TargetDeviation]] = {}
    for r in rows:
        groups.setdefault(r.region or "unmapped", []).append(r)
    if len(groups) > 1:
        groups["all"] = list(rows)
    for name, rs in groups.items():
        out[name] = {
            "off": ErrorStats.of([r.off for r in rs]),
            "on": ErrorStats.of([r.on for r in rs]),
        }
    return out


__all__ = ["ErrorStats", "TargetDeviation", "robot_errors", "table_iii"]
