"""The first-order flange error (`robline.robot.error_jacobian`) against the true robot the
virtual cell builds from the same parameters: the difference is of second order."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers.kinematics import true_robot

from robline.cell.loader import load_cell
from robline.robot.error_jacobian import PER_JOINT, ErrorJacobian
from robline.robot.model import load_robot
from robline.sim.truth import TrueRobot

CELLS = Path(__file__).resolve().parents[2] / "cells"
SCALE = 1e-6  #: parameter size [m | rad]: second-order terms ~1e-12 m, far under the check
FIRST_ORDER_TOL = 1e-10  #: [m | rad] the linear prediction's miss for SCALE-sized errors


def _true_robot(cell: str, delta: np.ndarray) -> tuple[ErrorJacobian, TrueRobot]:
    spec = load_cell(CELLS / cell)
    robot = load_robot(spec.robot, spec.base_dir)
    return ErrorJacobian(robot), true_robot(robot, delta)


@pytest.mark.parametrize(
    "cell", ["scara_assembly.yaml", "ur5_assembly.yaml", "panda_assembly.yaml"]
)
def test_twists_predict_the_true_flange_to_first_order(cell: str) -> None:
    rng = np.random.default_rng(7)
    spec = load_cell(CELLS / cell)
    n = len(PER_JOINT) * len(spec.robot.joints)
    delta = rng.standard_normal(n) * SCALE
    jac, true = _true_robot(cell, delta)
    lo, hi = true.model.lowerPositionLimit, true.model.upperPositionLimit
    for _ in range(5):
        q = lo + (hi - lo) * rng.uniform(0.3, 0.7, size=len(lo))
        pin.forwardKinematics(jac.model, jac.data, q)
        T_nom = pin.updateFramePlacement(jac.model, jac.data, jac.flange_id)
        xi = pin.log6(pin.SE3(true.fk(q)) * T_nom.inverse()).vector
        assert np.allclose(jac.twists(q) @ delta, xi, atol=FIRST_ORDER_TOL)
        P = T_nom.act(np.array([0.01, -0.02, 0.1]))
        moved = pin.SE3(true.fk(q)).act(T_nom.actInv(P)) - P
        assert np.allclose(jac.point_jacobian(q, P) @ delta, moved, atol=FIRST_ORDER_TOL)


def test_parameters_are_named_per_joint() -> None:
    spec = load_cell(CELLS / "ur5_assembly.yaml")
    jac = ErrorJacobian(load_robot(spec.robot, spec.base_dir))
    assert jac.n == 36 and jac.names[:2] == ["shoulder_pan_joint.offset", "shoulder_pan_joint.x"]
    assert sum(jac.angular) == 18 and 0.5 < jac.reach() < 1.2
