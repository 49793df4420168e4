"""Helpers for the calibration stage tests: a database and a virtual cell of a shipped cell,
with the robot's kinematic errors on or off, and the truth the scoring may read."""

from __future__ import annotations

import copy
import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from robline.calibration.base import StageContext
from robline.cell.db import CellDatabase
from robline.cell.loader import CellFile, load_cell_file
from robline.robot.cell_robot import CellRobot
from robline.sim.cell import VirtualCell

CELLS = Path(__file__).resolve().parents[2] / "cells"
SCARA_HOME = np.array([0.0, math.pi / 2, 0.0, 0.0])
#: the robot error model switched off: only the TCF and part errors and the noise remain
NO_ROBOT_ERRORS = {
    "joint_offset_sigma": 0,
    "prismatic_offset_sigma": 0,
    "link_length_sigma": 0,
    "axis_tilt_sigma": 0,
}


def scara_spec(robot_errors: bool = True, **sections: dict[str, Any]) -> CellFile:
    """The SCARA cell file; `robot_errors` False zeroes the kinematic errors; `sections`
    replace (merge into) parts of its simulation section."""
    return cell_spec("scara_assembly", robot_errors, **sections)


def cell_spec(name: str, robot_errors: bool = True, **sections: dict[str, Any]) -> CellFile:
    """A shipped cell file (`cells/NAME.yaml`); `robot_errors` False zeroes the kinematic
    errors; `sections` replace (merge into) parts of its simulation section."""
    cell = load_cell_file(CELLS / f"{name}.yaml")
    sim = copy.deepcopy(dict(cell.simulation))
    if not robot_errors:
        sim["robot"] = dict(NO_ROBOT_ERRORS)
    for key, value in sections.items():
        sim[key] = {**dict(sim.get(key) or {}), **value}
    return dataclasses.replace(cell, simulation=sim)


class Rig:
    """A fresh database of a cell file's spec, the cell's robot and the file's virtual cell
    (its nominal spec and simulation section) at the SCARA's home (`parked`: at the cell's
    own home)."""

    def __init__(self, tmp_path: Path, cell: CellFile, seed: int, parked: bool = False) -> None:
        self.db = CellDatabase.create(tmp_path / f"cell{seed}.db", cell.spec)
        self.robot = CellRobot(self.db)
        q0 = self.robot.parked if parked else SCARA_HOME  # parked: the cell's home
        self.cell = VirtualCell(cell.spec, cell.simulation, seed=seed, q0=q0)

    def context(self, controller: bool = True) -> StageContext:
        return StageContext(
            self.db, self.robot, self.cell if controller else None, self.cell.joints()
        )

    def true_T_e_tcf(self, tool: str) -> np.ndarray:
        return self.cell.truth.T_e_tcf(tool)

    def close(self) -> None:
        self.db.close()
