"""The stages' default gates scaled to the cell's robot: known answers on the shipped
cells and on a robot that states no accuracy."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from robline.calibration.gates import (
    ACCURACY_PER_REPEATABILITY,
    REFERENCE_ACCURACY,
    RobotScale,
)
from robline.calibration.local_map.plan import DEFAULT_GATES as MAP_GATES
from robline.calibration.tcf.camera_stage import DEFAULT_GATES as CAMERA_GATES
from robline.cell.db import CellDatabase
from robline.cell.loader import load_cell
from robline.robot.cell_robot import CellRobot

CELLS = Path(__file__).resolve().parents[2] / "cells"


def scale_of(tmp_path: Path, cell: str, **robot: object) -> RobotScale:
    spec = load_cell(CELLS / f"{cell}_assembly.yaml")
    spec = dataclasses.replace(spec, robot=dataclasses.replace(spec.robot, **robot))
    with CellDatabase.create(tmp_path / "c.db", spec) as db:
        return RobotScale.of(CellRobot(db))


def test_the_paper_s_scara_keeps_the_written_limits(tmp_path) -> None:
    s = scale_of(tmp_path, "scara")  # 2 mm, 0.025 mm: the reference robot
    assert (s.accuracy, s.repeatability) == pytest.approx((1.0, 1.0))
    assert s.gates(CAMERA_GATES) == CAMERA_GATES


def test_the_ur5_s_limits_scale_with_its_accuracy_and_repeatability(tmp_path) -> None:
    s = scale_of(tmp_path, "ur5")  # 4 mm, 0.03 mm
    assert (s.accuracy, s.repeatability) == pytest.approx((2.0, 1.2))
    g = s.gates(CAMERA_GATES)
    assert g.change_xy == pytest.approx(4e-3) and g.std_xy == pytest.approx(0.024e-3)
    assert g.residual == pytest.approx(2 * CAMERA_GATES.residual)
    m = s.gates(MAP_GATES, "repeatability")  # a map's residual is its own noise
    assert m.residual == pytest.approx(1.2 * MAP_GATES.residual)
    assert m.change_xy == pytest.approx(16e-3)


def test_a_robot_that_states_no_accuracy_is_taken_from_its_repeatability(tmp_path) -> None:
    s = scale_of(tmp_path, "ur5", pose_accuracy=None)
    assert s.accuracy == pytest.approx(ACCURACY_PER_REPEATABILITY * 0.03e-3 / REFERENCE_ACCURACY)
