"""The calibration hook: a stage measures, returns a `Correction`; the database applies it.

A stage never writes the database itself (docs/architecture.md, "The truth stays in the
virtual cell"). The task runner looks a `calibrate` step's stage up in
`robline.calibration.registry`, lets it check its options before anything moves, runs it,
and applies the correction in one transaction (source 'calibration'), after which later
steps see the new values.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from robline.calibration.results import StageResult
from robline.cell.db import CellDatabase
from robline.control.controller import Controller
from robline.errors import CalibrationError, RoblineError
from robline.robot.cell_robot import CellRobot

if TYPE_CHECKING:  # the sensors (OpenCV) are imported by a stage that reads one
    from robline.sensors.camera import Camera
    from robline.sensors.tablet import Tablet

#: `check_path(Q, label)`: raise CalibrationError if the joint path Q (N, nq) [rad | m]
#: collides with the cell; `label` says which move it is
PathCheck = Callable[[np.ndarray, str], None]
#: told of each move a stage makes: (moves done, moves planned or None, the move's name)
Progress = Callable[[int, "int | None", str], None]


@dataclass(frozen=True)
class Correction:
    """What a stage hands the database: new poses `T_parent_frame` [m] by frame, why, the
    stage's typed result (statistics, raw readings, settings), and new local error models
    by region (`robline.compensation.model`, JSON-safe)."""

    stage: str
    changes: dict[str, np.ndarray]
    reason: str
    result: StageResult
    models: dict[str, dict[str, Any]] = field(default_factory=dict)

    @property
    def data(self) -> dict[str, Any]:
        """The result as the revision records it (`StageResult.to_data`)."""
        return self.result.to_data()


@dataclass
class RobotClock:
    """The robot time a stage's check plans [s]: every joint move it plans, the touches at
    the nominal surface, each repeat, added up (`StageContext.clock`)."""

    seconds: float = 0.0

    def add(self, seconds: float) -> None:
        """Count `seconds` [s] more of planned robot time."""
        self.seconds += float(seconds)


@dataclass
class StageContext:
    """What a stage may use: the database, the cell's robot (models, IK), the controller to
    measure with (None while only checking), the joints the robot is at [rad | m],
    `check_path` (None: the caller checks no collisions), `progress` (None: nobody is
    told of each move; the CLI shows a bar on a terminal) and `clock` (None: a check that
    does not time the stage; else its planned robot time is added to it)."""

    db: CellDatabase
    robot: CellRobot
    controller: Controller | None
    q: np.ndarray
    check_path: PathCheck | None = None
    progress: Progress | None = None
    clock: RobotClock | None = None

    def running(self, stage: str) -> Controller:
        """The controller to run `stage` on; CalibrationError while only checking."""
        if self.controller is None:
            raise CalibrationError(f"{stage}: running needs a controller")
        return self.controller

    def _sensor(self, stage: str, name: str, hint: str) -> object:
        try:
            return self.running(stage).sensor(name)
        except CalibrationError:
            raise
        except RoblineError as exc:
            raise CalibrationError(f"{stage}: {exc}{hint}") from exc

    def camera(self, stage: str, name: str, hint: str = "") -> Camera:
        """The controller's camera `name` for `stage`; a controller that has none (or whose
        sensor of that name is not a camera) is a CalibrationError naming the stage (and
        `hint`, e.g. "; nothing moved")."""
        from robline.sensors.camera import Camera  # noqa: PLC0415 - OpenCV where it is used

        sensor = self._sensor(stage, name, hint)
        if not isinstance(sensor, Camera):
            raise CalibrationError(f"{stage}: the controller's sensor {name!r} is not a camera")
        return sensor

    def tablet(self, stage: str, name: str, hint: str = "") -> Tablet:
        """The controller's digitizing tablet `name` for `stage` (as `camera`)."""
        from robline.sensors.tablet import Tablet  # noqa: PLC0415 - with the camera's

        sensor = self._sensor(stage, name, hint)
        if not isinstance(sensor, Tablet):
            raise CalibrationError(f"{stage}: the controller's sensor {name!r} is not a tablet")
        return sensor


class CalibrationStage(ABC):
    """One calibration procedure (camera TCF, tablet TCF, Z touch-off, rigid body, local map)."""

    name: str = ""

    @abstractmethod
    def check(self, options: Mapping[str, Any], context: StageContext) -> np.ndarray | None:
        """Refuse bad options or a degenerate set-up before any motion (raise
        CalibrationError); the joints the stage's own moves end at [rad | m] (None: the
        robot stays where it is), so the steps after it can be checked from there."""

    @abstractmethod
    def run(self, options: Mapping[str, Any], context: StageContext) -> Correction:
        """Measure on the controller and compute the correction."""


def apply_correction(db: CellDatabase, correction: Correction, base: int | None = None) -> int:
    """Apply a correction (poses and region models) in one transaction with its history
    entry; the new revision. `base`: the revision the stage started from (the head when it
    read the frames): if a later revision changed a frame the correction writes, nothing is
    written (`ConflictError`: the correction would undo it); changes of other frames are
    kept (`CellDatabase.apply`)."""
    data = {"stage": correction.stage, **correction.data}
    return db.apply(
        correction.changes,
        "calibration",
        correction.reason,
        data,
        models=correction.models or None,
        base=base,
    )


__all__ = [
    "CalibrationStage",
    "Correction",
    "PathCheck",
    "Progress",
    "RobotClock",
    "StageContext",
    "apply_correction",
]
