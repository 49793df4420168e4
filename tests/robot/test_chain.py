"""Every joint frame of many configurations at once (`JointFrames`) against Pinocchio's oMi."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from robline.cell.loader import load_cell
from robline.robot.chain import JointFrames
from robline.robot.model import load_robot

CELLS = Path(__file__).resolve().parents[2] / "cells"
SEED = 20261225
N_RANDOM = 200
#: agreement with Pinocchio's own composition [m], [-] (rounding of a different order)
FRAME_TOL = 1e-12


@pytest.mark.parametrize(
    "cell", ["scara_assembly.yaml", "ur5_assembly.yaml", "panda_assembly.yaml"]
)
def test_frames_match_pinocchio(cell: str) -> None:
    spec = load_cell(CELLS / cell)
    robot = load_robot(spec.robot, spec.base_dir)
    rng = np.random.default_rng(SEED)
    Q = np.array([robot.random_configuration(rng) for _ in range(N_RANDOM)])
    frames = JointFrames(robot.model)
    assert frames.vectorised
    R, t = frames.frames(Q)
    assert R.shape == (robot.model.njoints, 3, 3, N_RANDOM)
    data = robot.model.createData()
    for n, q in enumerate(Q):
        pin.forwardKinematics(robot.model, data, q)
        for i in range(robot.model.njoints):
            assert np.abs(R[i, :, :, n] - data.oMi[i].rotation).max() < FRAME_TOL
            assert np.abs(t[i, :, n] - data.oMi[i].translation).max() < FRAME_TOL


def test_unaligned_axes_and_the_loop_agree() -> None:
    """A revolute joint about an unaligned axis (Rodrigues) and a prismatic one, against
    Pinocchio; and the loop fallback on the same model."""
    model = pin.Model()
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    placement = pin.SE3(pin.rpy.rpyToMatrix(0.1, 0.2, 0.3), np.array([0.1, 0.0, 0.2]))
    j1 = model.addJoint(0, pin.JointModelRevoluteUnaligned(axis), placement, "r")
    j2 = model.addJoint(j1, pin.JointModelPZ(), placement, "p")
    model.addJoint(j2, pin.JointModelRY(), placement, "y")
    rng = np.random.default_rng(SEED)
    Q = rng.uniform(-2.0, 2.0, (50, model.nq))
    frames = JointFrames(model)
    R, t = frames.frames(Q)
    loop = JointFrames(model)
    loop._joints = None  # the fallback, on a model the vectorised path also reads
    R2, t2 = loop.frames(Q)
    data = model.createData()
    for n, q in enumerate(Q):
        pin.forwardKinematics(model, data, q)
        for i in range(model.njoints):
            for RR, tt in ((R, t), (R2, t2)):
                assert np.abs(RR[i, :, :, n] - data.oMi[i].rotation).max() < FRAME_TOL
                assert np.abs(tt[i, :, n] - data.oMi[i].translation).max() < FRAME_TOL
