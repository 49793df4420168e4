"""The oracle of `robline twin --oracle`: a task planned with the TRUE cell.

Scoring code of the command line: it reads a virtual cell's truth (`VirtualCell.truth`,
there for the scoring and this oracle only), which nothing in robline that plans or
calibrates may do (tests/sim/test_sim_boundary.py). What the
oracle plans with, and how it gets it into robline's own planner:

- **Frames**: every frame whose true pose differs from the nominal one (the parts as
  delivered, the tools' true TCFs, the stylus's misalignment) is written into a fresh
  database in its parent's frame, in one revision (`write_truth`). The planner then reads
  the true targets and TCFs from the database as it reads any calibrated value.
- **Kinematics**: the true robot is the nominal Pinocchio model with placement errors
  (link lengths, axis tilts) and joint zero offsets added to the commanded q
  (the virtual cell's true robot). `true_robot_model` folds each offset into its joint's
  placement (`M_i · exp(S_i · offset_i)`), so that the model's FK of the COMMANDED q is the
  true flange pose: `fk(q) == TrueRobot.fk(q)`; the planner and the controller keep
  talking about the same commanded joints and limits. The job's `CellRobot` gets this
  model (FK, collision world, line checks) and the solver below.
- **IK**: robline's solvers cannot serve. The analytic solvers assume ideal geometry,
  and the numeric one insists on the full 6-D pose, while the true SCARA, its axes tilted
  by a few 0.01°, reaches no pose with its tool exactly vertical: it refuses every
  target. A 4-axis robot controls a point and a yaw; `TrueKinematicsIK` solves for
  exactly that (Newton on the 4x4 system: the point's position and the yaw about the
  goal's Z) and leaves the tilt to the robot. A six- or seven-axis arm reaches the full
  pose: Newton on the point's position and the rotation's log (6 rows; the least-norm
  step for a redundant arm). Either is seeded by the nominal solver's solution
  (`make_solver(nominal)`: analytic for the SCARA and the UR5, numeric for the Panda),
  which also names the arm's branch. Which point: the tool's TCF, except while a step
  places a held part: then the held part's own frame (`OraclePlanner`). The tilt of the
  quill differs by about 2 mrad between the two boards, so a part 20 mm tall whose cup
  is put on the target would land 0.04 mm off, as much as the cylinder's tolerance:
  that is kinematics the oracle knows, not repeatability.
- Because the robot cannot reach the planner's exact 6-D goals, `OraclePlanner` replaces
  each motion's goal pose by the one its joints reach (FK of `q_goal`), so that a
  straight line runs to where the planner's IK put the robot and the line checks compare
  the TCF with that line.

Only the repeatability noise is then left between plan and truth. The oracle task must
use one tool (the task's `tool:`); a motion with another is refused (`PlanError`).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pinocchio as pin

from robline.cell.db import CellDatabase
from robline.cell.spec import FLANGE, ROOTS, WORLD, CellSpec
from robline.errors import JointLimitError, PlanError, UnreachableError
from robline.geometry import inv
from robline.job.runner import Job
from robline.plan.motion import Action, Motion, PlannedStep, PlanState
from robline.plan.planner import Planner
from robline.robot.cell_robot import CellRobot
from robline.robot.ik import Configuration, IKSolution, IKSolver, make_solver
from robline.robot.model import RobotModel
from robline.task import steps as st
from robline.task.steps import TaskScript
from robline.tolerances import (
    ORACLE_ACCEPT_POSITION,
    ORACLE_ACCEPT_YAW,
    ORACLE_CONVERGED,
    ORACLE_LIMIT_TOL,
    ORACLE_WRITE_TOL,
)

MAX_ITERATIONS = 25  #: of the true-kinematics Newton (tolerances: robline.tolerances)


def true_robot_model(truth: Any) -> RobotModel:
    """A `RobotModel` of the true robot whose FK of the commanded q is the true flange pose
    (the joint offsets folded into the joint placements); `truth` is the virtual cell's
    (`VirtualCell.truth`)."""
    nominal: RobotModel = truth.nominal
    true = truth.robot
    model = pin.Model(true.model)  # a copy: the truth stays untouched
    offsets = np.asarray(true.offsets, dtype=float)  # a full q vector (model order)
    for i in range(1, model.njoints):
        jm = model.joints[i]
        jd = jm.createData()
        jm.calc(jd, offsets)  # the joint's own motion at its offset (it reads q[idx_q])
        model.jointPlacements[i] = model.jointPlacements[i] * jd.M
    return RobotModel(model, nominal.flange, nominal.limits, f"{nominal.name} (true)", nominal.urdf)


def _root(spec: CellSpec, name: str) -> str:
    while name not in ROOTS:
        name = spec.frames[name].parent
    return name


def write_truth(db: CellDatabase, truth: Any) -> int:
    """Write every frame's true pose (in its parent's frame) that differs from the
    database's into one new revision; returns it."""
    spec = db.spec()

    def true_pose(name: str) -> np.ndarray:  # in the frame's root
        if name in ROOTS:
            return np.eye(4)
        return truth.T_w(name) if _root(spec, name) == WORLD else truth.T_e_tcf(name)

    changes = {}
    for name, frame in spec.frames.items():
        T = inv(true_pose(frame.parent)) @ true_pose(name)
        if np.max(np.abs(T - frame.T)) > ORACLE_WRITE_TOL:
            changes[name] = T
    return db.apply(changes, "manual", "oracle: the truth")


def _vertical(T: np.ndarray) -> np.ndarray:
    """`T` turned to its nearest pose with Z along the base's ±Z, the yaw of its X axis kept
    (what the nominal SCARA can reach: the seed of the true solve)."""
    n = math.hypot(T[0, 0], T[1, 0])
    c, s = T[0, 0] / n, T[1, 0] / n
    z = 1.0 if T[2, 2] >= 0.0 else -1.0
    out = np.eye(4)
    out[:3, :3] = ((c, -z * s, 0.0), (s, z * c, 0.0), (0.0, 0.0, z))  # columns x, z × x, z
    out[:3, 3] = T[:3, 3]
    return out


class TrueKinematicsIK(IKSolver):
    """IK of the true robot (`true_robot_model`) for what it controls: a 4-axis robot the
    position of a control frame's origin and its yaw about the goal's Z, an arm of six
    axes or more the control frame's whole pose.

    The control frame (in the flange frame e) is the one `aim` set, else the TCF passed
    to `solve_tcf`, else (`solve`, the flange poses of a straight line) the bound tool's
    TCF `T_e_tcf`. The nominal analytic solver gives the seed (the branch nearest the
    caller's seed, or the one asked for) and the branch label; Newton then converges in two
    or three iterations to 1e-12 m and rad. In the `IKSolution`, `position_error` is the
    point's and `angle_error` the yaw's residual: the tilt is the robot's own.
    """

    def __init__(self, robot: RobotModel, nominal: RobotModel, T_e_tcf: np.ndarray) -> None:
        super().__init__(robot)
        self.seeder = make_solver(nominal)
        self.full = robot.model.nv >= 6  #: the whole pose (else the point and the yaw)
        self.T_e_tcf = np.array(T_e_tcf, dtype=float)
        self._aim: np.ndarray | None = None
        self._data = robot.model.createData()
        self._fid = robot.flange_id

    def aim(self, T_e_c: np.ndarray | None) -> None:
        """Control this frame (in the flange frame) from now on; None: the TCF."""
        self._aim = None if T_e_c is None else np.array(T_e_c, dtype=float)

    def solve(
        self,
        T_m_e: np.ndarray,
        seed: np.ndarray | None = None,
        configuration: Configuration | None = None,
    ) -> IKSolution:
        control = self.T_e_tcf if self._aim is None else self._aim
        return self._solve(np.asarray(T_m_e, dtype=float), control, seed, configuration)

    def solve_tcf(
        self,
        T_m_tcf: np.ndarray,
        T_e_tcf: np.ndarray,
        seed: np.ndarray | None = None,
        configuration: Configuration | None = None,
    ) -> IKSolution:
        control = np.asarray(T_e_tcf, dtype=float) if self._aim is None else self._aim
        return self._solve(
            np.asarray(T_m_tcf, dtype=float) @ inv(T_e_tcf), control, seed, configuration
        )

    def _solve(
        self,
        T_m_e: np.ndarray,
        T_e_c: np.ndarray,
        seed: np.ndarray | None,
        configuration: Configuration | None,
    ) -> IKSolution:
        first = self.seeder.solve(T_m_e if self.full else _vertical(T_m_e), seed, configuration)
        goal = T_m_e @ T_e_c
        p_goal, R_goal = goal[:3, 3], goal[:3, :3]
        z_goal = R_goal[:, 2]
        model, data, fid = self.robot.model, self._data, self._fid
        q = first.q.copy()
        rows = 6 if self.full else 4
        r = np.empty(rows)  # the point's position error [m], the rotation's (or yaw's) [rad]
        A = np.empty((rows, model.nv))  # their Jacobian
        pos = yaw = math.inf
        its = 0  # iterations run
        for _ in range(MAX_ITERATIONS):
            its += 1
            pin.computeJointJacobians(model, data, q)
            T = pin.updateFramePlacement(model, data, fid).homogeneous @ T_e_c
            r[:3] = T[:3, 3] - p_goal
            if self.full:  # the rotation error in the base frame: log(R R_goal^T)
                r[3:] = pin.log3(T[:3, :3] @ R_goal.T)
                yaw = float(np.linalg.norm(r[3:]))
            else:
                M = R_goal.T @ T[:3, :3]
                r[3] = math.atan2(M[1, 0], M[0, 0])
                yaw = abs(r[3])
            pos = math.sqrt(r[0] ** 2 + r[1] ** 2 + r[2] ** 2)
            if pos <= ORACLE_CONVERGED and yaw <= ORACLE_CONVERGED:
                break
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            d0, d1, d2 = (T[:3, 3] - data.oMf[fid].translation).tolist()
            Jw = J[3:]
            # the control point's velocity v_e + w x d = v_e - [d]x w; the yaw rate z_goal . w
            A[:3] = J[:3] - np.array(((0.0, -d2, d1), (d2, 0.0, -d0), (-d1, d0, 0.0))) @ Jw
            if self.full:
                A[3:] = Jw
                q = q - np.linalg.lstsq(A, r, rcond=None)[0]  # least-norm for a redundant arm
            else:
                A[3] = z_goal @ Jw
                q = q - np.linalg.solve(A, r)
        if pos > ORACLE_ACCEPT_POSITION or yaw > ORACLE_ACCEPT_YAW:
            raise UnreachableError(
                f"true robot {self.robot.name!r}: no convergence after {its} iterations "
                f"(point {pos * 1e3:.3g} mm, yaw {math.degrees(yaw):.3g} deg off)",
                distance=pos,
                angle=yaw,
            )
        lo, hi = self.robot.lower, self.robot.upper
        excess = np.maximum(lo - q, q - hi)
        j = int(np.argmax(excess))
        if excess[j] > ORACLE_LIMIT_TOL:
            raise JointLimitError(
                f"true robot {self.robot.name!r}: joint {self.robot.limits.names[j]!r} "
                f"{excess[j]:.3g} beyond its limit",
                float(excess[j]),
                self.robot.limits.names[j],
            )
        return IKSolution(np.clip(q, lo, hi), first.configuration, pos, yaw, its)


class OracleCellRobot(CellRobot):
    """The cell's robot with the true kinematics and their IK (frames from the database)."""

    def __init__(self, db: CellDatabase, robot: RobotModel, solver: TrueKinematicsIK) -> None:
        super().__init__(db)
        self.robot = robot
        self.solver = solver


class OraclePlanner(Planner):
    """robline's planner, aiming the true IK at what each step must put in place (module
    docstring) and setting each motion's goal pose to the one its joints reach."""

    def __init__(self, robot: OracleCellRobot, solver: TrueKinematicsIK, tool: str) -> None:
        super().__init__(robot)
        self.ik = solver
        self.tool = tool

    def plan_step(
        self, index: int, step: st.Step, state: PlanState
    ) -> tuple[PlannedStep, PlanState]:
        held = state.held.get(getattr(step, "tool", None) or state.tool)
        self.ik.aim(held.T_e_part if isinstance(step, st.Place) and held is not None else None)
        try:
            planned, after = super().plan_step(index, step, state)
        finally:
            self.ik.aim(None)
        items: list[Motion | Action] = []
        for item in planned.items:
            if not isinstance(item, Motion):
                items.append(item)
                continue
            if item.tool != self.tool:
                raise PlanError(
                    f"{item.label}: the oracle moves the task's tool "
                    f"{self.tool!r} only, not {item.tool!r}",
                    step.mark,
                )
            items.append(replace(item, T_m_tcf_goal=self.cr.robot.fk(item.q_goal) @ item.T_e_tcf))
        return replace(planned, items=tuple(items)), after


class OracleJob(Job):
    """A `Job` planned with the true cell: `db` must hold the truth (`write_truth`)."""

    def __init__(self, script: TaskScript, db: CellDatabase, truth: Any) -> None:
        super().__init__(script, db)
        model = true_robot_model(truth)
        solver = TrueKinematicsIK(model, self.robot.robot, db.resolve(FLANGE, script.tool))
        self.robot = OracleCellRobot(db, model, solver)
        self.planner = OraclePlanner(self.robot, solver, script.tool)


__all__ = [
    "OracleCellRobot",
    "OracleJob",
    "OraclePlanner",
    "TrueKinematicsIK",
    "true_robot_model",
    "write_truth",
]
