"""The calibration hook: a stage measures, returns a `Correction`; the database applies it.

A stage never writes the database itself (DESIGN.md §2). The task runner
looks a `calibrate` step's stage up in `STAGES`, lets it check its options
before anything moves, runs it, and applies the correction in one
transaction (source 'calibration'), after which later steps see the new
values. Stages are registered by the calibration issues; a planned stage not
yet built is reported by `robline check` as not available yet.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from robline.cell.db import CellDatabase
from robline.errors import RoblineError


class CalibrationError(RoblineError):
    """A stage is unknown, its options are wrong, its set-up is degenerate, or a gate failed."""


@dataclass(frozen=True)
class Correction:
    """New poses `T_parent_frame` [m] by frame, why, the statistics and raw samples behind
    them, and new local error models by region (`robline.plan.local_map`, JSON-safe)."""

    stage: str
    changes: dict[str, np.ndarray]
    reason: str
    data: dict[str, Any] = field(default_factory=dict)
    models: dict[str, dict[str, Any]] = field(default_factory=dict)


@dataclass
class StageContext:
    """What a stage may use: the database, the cell's robot (models, IK), the controller to
    measure with (None while only checking), the joints the robot is at [rad|m], and
    `check_path(Q, label)`, which raises CalibrationError if the joint path Q (N, nq)
    collides with the cell (None: the caller checks no collisions)."""

    db: CellDatabase
    robot: Any  # robline.robot.cell_robot.CellRobot
    controller: Any | None  # robline.control.controller.Controller
    q: np.ndarray
    check_path: Callable[[np.ndarray, str], None] | None = None

    def running(self, stage: str) -> Any:
        """The controller to run `stage` on; CalibrationError while only checking."""
        if self.controller is None:
            raise CalibrationError(f"{stage}: running needs a controller")
        return self.controller

    def sensor(self, stage: str, name: str, hint: str = "") -> Any:
        """The controller's sensor `name` for `stage`; a controller that has none is a
        CalibrationError naming the stage (and `hint`, e.g. "; nothing moved")."""
        try:
            return self.running(stage).sensor(name)
        except CalibrationError:
            raise
        except RoblineError as exc:
            raise CalibrationError(f"{stage}: {exc}{hint}") from None


class CalibrationStage(ABC):
    """One calibration procedure (camera TCF, tablet TCF, Z touch-off, rigid body, local map)."""

    name: str = ""

    @abstractmethod
    def check(self, options: dict[str, Any], context: StageContext) -> np.ndarray | None:
        """Refuse bad options or a degenerate set-up before any motion (raise
        CalibrationError); the joints the stage's own moves end at [rad | m] (None: the
        robot stays where it is), so the steps after it can be checked from there."""

    @abstractmethod
    def run(self, options: dict[str, Any], context: StageContext) -> Correction:
        """Measure on the controller and compute the correction."""


#: stage name -> stage class; filled by the calibration modules
STAGES: dict[str, type[CalibrationStage]] = {}

#: the stages the task language knows of, in the order the paper runs them
PLANNED_STAGES = ("tcf_z", "camera_tcf", "tablet_tcf", "touch_off", "rigid_body", "local_map")


def get_stage(name: str) -> CalibrationStage:
    """The stage called `name`, or a clear error saying it is unknown or not available yet."""
    _register()
    if name in STAGES:
        return STAGES[name]()
    if name in PLANNED_STAGES:
        raise CalibrationError(f"calibration stage {name!r} is not available yet in this version "
                               f"of robline (available: {', '.join(STAGES) or 'none'})")
    raise CalibrationError(f"unknown calibration stage {name!r}; stages: "
                           f"{', '.join(PLANNED_STAGES)}")


def _register() -> None:
    """Fill `STAGES` with the stage modules (imported late: they import this module)."""
    from robline.calibration.camera_stage import CameraTcfStage
    from robline.calibration.map_stage import LocalMapStage
    from robline.calibration.tablet_stage import TabletTcfStage
    from robline.calibration.rigid_stage import RigidBodyStage
    from robline.calibration.z_stage import TcfZStage

    for cls in (TcfZStage, CameraTcfStage, TabletTcfStage, RigidBodyStage, LocalMapStage):
        STAGES.setdefault(cls.name, cls)


def apply_correction(db: CellDatabase, correction: Correction) -> int:
    """Apply a correction (poses and region models) in one transaction with its history
    entry; the new revision."""
    data = {"stage": correction.stage, **correction.data}
    return db.apply(correction.changes, "calibration", correction.reason, data,
                    models=correction.models or None)
