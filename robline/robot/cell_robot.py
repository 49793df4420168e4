"""The cell's robot with its tools: FK and IK of any tool's TCF, frames from the live database.

Tool frames and targets are read from the database at each call (late
binding): a calibration committed a moment ago is what the next call uses.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from robline.cell.db import CellDatabase
from robline.cell.spec import BASE, FLANGE
from robline.errors import FrameNotFoundError
from robline.robot.error_jacobian import ErrorJacobian
from robline.robot.ik import Configuration, IKSolution, IKSolver, make_solver
from robline.robot.model import RobotModel, load_robot


class CellRobot:
    """A `RobotModel` and its IK solver bound to a cell database."""

    def __init__(self, db: CellDatabase, solver: str = "auto") -> None:
        spec = db.spec()
        self.db = db
        self.robot: RobotModel = load_robot(spec.robot, spec.base_dir)
        #: the cell's `robot.home` [rad | m] (None: the cell gives none); a redundant arm's
        #: self-motion is resolved towards it (`robline.robot.ik.numeric`)
        self.home: np.ndarray | None = (
            self.robot.parked(spec.robot.home) if spec.robot.home else None
        )
        self.solver: IKSolver = make_solver(self.robot, solver, self.home)
        self.tools = spec.tools
        #: where the robot is parked [rad | m]: `home`, else the middle of the limits
        self.parked: np.ndarray = self.robot.parked({}) if self.home is None else self.home
        #: the robot's repeatability [m] (the cell's `robot.repeatability`)
        self.repeatability: float = spec.robot.repeatability
        #: the robot's stated absolute accuracy [m] (None: not said)
        self.pose_accuracy: float | None = spec.robot.pose_accuracy

    @cached_property
    def error_jacobian(self) -> ErrorJacobian:
        """The first-order flange error of its kinematic parameters (kinematic local maps),
        built when first asked for."""
        return ErrorJacobian(self.robot)

    def T_e_tcf(self, tool: str) -> np.ndarray:
        """The tool's TCF in the flange frame e, as the database holds it now."""
        if tool not in self.tools:
            raise FrameNotFoundError(
                tool, where="the cell's tools", hint="tools: " + ", ".join(self.tools)
            )
        return self.db.resolve(FLANGE, tool)

    def T_m_frame(self, name: str) -> np.ndarray:
        """Any fixed frame (a name or a path) in the robot base frame m."""
        return self.db.resolve(BASE, name)

    def fk_tcf(self, q: np.ndarray, tool: str) -> np.ndarray:
        """`T_m_tcf = T_m_e(q) @ T_e_tcf`."""
        T_m_tcf: np.ndarray = self.robot.fk(q) @ self.T_e_tcf(tool)
        return T_m_tcf

    def ik_tcf(
        self,
        T_m_tcf: np.ndarray,
        tool: str,
        seed: np.ndarray | None = None,
        configuration: Configuration | None = None,
    ) -> IKSolution:
        """Joint values that put `tool`'s TCF at `T_m_tcf` (nearest `seed`, or the named branch)."""
        return self.solver.solve_tcf(T_m_tcf, self.T_e_tcf(tool), seed, configuration)
