"""A true robot (`robline.sim.truth.TrueRobot`) from kinematic parameter errors in the order
of `robline.robot.error_jacobian` (per joint: offset, x, y, z, the two tilts)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from robline.geometry import pose
from robline.robot.error_jacobian import PER_JOINT, axis_normals, joint_axis
from robline.robot.model import RobotModel
from robline.sim.truth import TrueRobot


def true_robot(robot: RobotModel, delta: np.ndarray) -> TrueRobot:
    """The nominal `robot` with the errors `delta` [rad | m] (n = 6 per joint)."""
    k = len(PER_JOINT)
    placements = []
    for i in range(robot.nq):
        t, (a, b) = delta[i * k + 1 : i * k + 4], delta[i * k + 4 : i * k + 6]
        u, v = axis_normals(joint_axis(robot, i + 1))
        placements.append(pose(pin.exp3(a * u + b * v), t.tolist()))
    return TrueRobot(robot, np.asarray(delta[::k], dtype=float), placements)
