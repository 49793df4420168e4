"""The stages' default gates scaled to the cell's robot: known answers on the shipped
cells and on a robot that states no accuracy."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
from helpers.stages import Rig, scara_spec

from robline.calibration.gates import (
    ACCURACY_PER_REPEATABILITY,
    REFERENCE_ACCURACY,
    RobotScale,
)
from robline.calibration.local_map.plan import DEFAULT_GATES as MAP_GATES
from robline.calibration.registry import get_stage
from robline.calibration.tcf.camera_stage import DEFAULT_GATES as CAMERA_GATES
from robline.cell.db import CellDatabase
from robline.cell.loader import load_cell
from robline.errors import CalibrationError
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


def test_one_repeat_is_refused_unless_accepted_unchecked(tmp_path) -> None:
    """The scatter of one repeat is 0: a 1 nm limit accepted a 0.51 mm move. Now the stage
    says so and refuses; `max_std: unchecked` accepts it, and the revision records it."""
    rig = Rig(tmp_path, scara_spec(), 5)
    head = rig.db.head()
    one = {"repeats": 1, "extra": 4, "max_std": {"xy": 1e-6}}
    with pytest.raises(CalibrationError, match="one repeat gives no scatter"):
        get_stage("camera_tcf").run(one, rig.context())
    assert rig.db.head() == head
    c = get_stage("camera_tcf").run({**one, "max_std": "unchecked"}, rig.context())
    assert any("max_std unchecked" in g for g in c.result.gates)


def test_the_fits_own_uncertainty_is_gated(tmp_path) -> None:
    """The repeats may agree while the fit is loose (the robot's error over the turns): a
    limit on the fit's uncertainty rejects it, and a tiny limit prints in full."""
    rig = Rig(tmp_path, scara_spec(), 5)
    quick = {"repeats": 3, "extra": 4}
    c = get_stage("camera_tcf").run(quick, rig.context())
    fit_theta = c.result.lsq.std[2]
    assert any(g.startswith("max_fit_std.theta") for g in c.result.gates)
    limit = math.degrees(fit_theta) / 2
    with pytest.raises(CalibrationError, match=r"gate max_fit_std\.theta .* > "):
        get_stage("camera_tcf").run({**quick, "max_fit_std": {"theta": limit}}, rig.context())
    with pytest.raises(CalibrationError, match=r"max_fit_std\.xy \(x\) .* > 1e-05 mm"):
        get_stage("camera_tcf").run({**quick, "max_fit_std": {"xy": 1e-5}}, rig.context())
