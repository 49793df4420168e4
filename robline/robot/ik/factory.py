"""The choice of IK solver for a robot.

`make_solver(robot)` picks the analytic solver when the robot's structure is
one robline knows in closed form (a SCARA: R-R-P-R about parallel vertical
axes; a UR-type 6R arm), otherwise the numeric damped-least-squares solver.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from robline.errors import IKInputError, RobotModelError
from robline.robot.ik.numeric import NumericIK
from robline.robot.ik.scara import ScaraIK
from robline.robot.ik.types import IKSolver
from robline.robot.ik.ur import URIK
from robline.robot.model import RobotModel


def make_solver(robot: RobotModel, kind: str = "auto", rest: np.ndarray | None = None) -> IKSolver:
    """The IK solver for `robot`: kind "auto" | "scara" | "ur" | "numeric"; `rest` [rad | m]:
    the posture a redundant arm's self-motion is resolved towards (the numeric solver's)."""
    if kind == "numeric":
        return NumericIK(robot, rest=rest)
    analytic: dict[str, Callable[[RobotModel], IKSolver]] = {"scara": ScaraIK, "ur": URIK}
    if kind in analytic:
        return analytic[kind](robot)
    if kind != "auto":
        raise IKInputError(f"unknown IK solver kind {kind!r}: use auto, scara, ur or numeric")
    for cls in (ScaraIK, URIK):
        try:
            return cls(robot)
        except RobotModelError:
            continue
    return NumericIK(robot, rest=rest)
