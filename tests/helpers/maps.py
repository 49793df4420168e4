"""Helpers for the local map tests: the SCARA cell with eight mapping features per board,
a rig with its tools calibrated, and the TRUE miss of the camera commanded over a feature
(the truth is used for scoring only)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from helpers.stages import Rig, scara_spec
from robline.calibration.base import apply_correction
from robline.calibration.moves import Mover
from robline.calibration.registry import get_stage
from robline.cell.loader import CellFile
from robline.cell.spec import FrameSpec
from robline.compensation.correct import compensate
from robline.geometry import se3
from robline.plan.targets import tcf_on_target
from robline.robot.ik import Configuration
from robline.sim import tcf_on_frame_error

MM, DEG = 1e-3, math.pi / 180
#: the mapping features the cell file has (or will have) beyond p1..p3, a1..a3 [mm]
EXTRA = {"4": (170, 120), "5": (65, 10), "6": (115, 10), "7": (65, 125), "8": (115, 125)}


def mapping_spec(robot_errors: bool = True, **sections: Any) -> CellFile:
    """The SCARA cell file with p1..p8 and a1..a8 (those missing added under p_ref, a_ref),
    its simulation section as `scara_spec` makes it."""
    cell = scara_spec(robot_errors, **sections)
    frames = dict(cell.spec.frames)
    for board in ("p", "a"):
        for k, (x, y) in EXTRA.items():
            name = f"{board}{k}"
            if name not in frames:
                frames[name] = FrameSpec(
                    name, f"{board}_ref", "feature", se3.trans(x * MM, y * MM, 0.0)
                )
    return dataclasses.replace(cell, spec=dataclasses.replace(cell.spec, frames=frames))


def calibrated_rig(tmp_path: Path, seed: int, spec: CellFile | None = None) -> Rig:
    """A rig with the camera's Z and TCF calibrated (a short camera_tcf)."""
    rig = Rig(tmp_path, mapping_spec() if spec is None else spec, seed)
    for stage, options in (("tcf_z", {}), ("camera_tcf", {"repeats": 2, "extra": 6})):
        apply_correction(rig.db, get_stage(stage).run(options, rig.context()))
    return rig


def camera_misses(
    rig: Rig, features: list[str], model: dict | None, turns: list[float], repeats: int = 2
) -> np.ndarray:
    """(N, 3): the TRUE (dx, dy [m], yaw [rad]) of the camera commanded over each feature at
    each yaw (about the feature's Z), `repeats` times each from elsewhere, with the model's
    compensation (None: uncompensated)."""
    robot, cell = rig.robot, rig.cell
    T_e_v = robot.T_e_tcf("camera")
    conf = Configuration(**model["configuration"]) if model else None
    mover = Mover(robot, cell)
    out = []
    for _ in range(repeats):
        for f in features:
            for t in turns:
                turn = se3.pose(se3.rot_z(t), (0.0, 0.0, 0.0))
                goal = tcf_on_target(robot.T_m_frame(f) @ turn)
                if model is not None:

                    def solve(T: np.ndarray) -> np.ndarray:
                        return robot.ik_tcf(T, "camera", cell.joints(), conf).q

                    goal = compensate(
                        model, goal, T_e_v, solve, "camera", jacobian=robot.error_jacobian
                    )
                q = robot.ik_tcf(goal, "camera", cell.joints(), conf).q
                away = robot.ik_tcf(se3.trans(0.0, 0.0, 0.01) @ goal, "camera", q, conf).q
                mover.go(away, "away")  # every look a fresh arrival
                mover.go(q, f)
                out.append(tcf_on_frame_error(cell, "camera", f, turn))
    return np.array(out)
