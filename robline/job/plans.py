"""A planned job: each item timed, each step, the whole plan (`robline.job.runner.Job.plan`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robline.errors import PlanError
from robline.plan.motion import Action, Motion, PlannedStep
from robline.task.steps import Calibrate
from robline.trajectory.types import JointTrajectory

__all__ = ["Plan", "StepPlan", "Timed"]


@dataclass
class Timed:
    """A planned item and, for a motion, its timed trajectory; for a calibration, the robot
    time its stage plans (`robline.calibration.base.RobotClock`) [s]."""

    item: Motion | Action
    trajectory: JointTrajectory | None = None
    robot_time: float | None = None
    #: a calibration's start: the joints its stage's moves leave from [rad | m]
    q_from: np.ndarray | None = None

    @property
    def duration(self) -> float:
        """Planned time [s] (a wait counts its seconds, a calibration its stage's moves)."""
        if self.trajectory is not None:
            return self.trajectory.duration
        if self.robot_time is not None:
            return self.robot_time
        return self.item.seconds if isinstance(self.item, Action) else 0.0


@dataclass
class StepPlan:
    """One step planned and timed."""

    planned: PlannedStep
    timed: list[Timed]

    @property
    def duration(self) -> float:
        """Planned cycle time of the step [s]."""
        return sum(t.duration for t in self.timed)


@dataclass
class Plan:
    """The whole script planned: steps, every error found, and where the time went [s]."""

    steps: list[StepPlan]
    errors: list[PlanError]
    profile: dict[str, float] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.errors

    @property
    def duration(self) -> float:
        """Planned cycle time [s]."""
        return sum(s.duration for s in self.steps)

    @property
    def calibration_time(self) -> float:
        """The planned robot time of the calibrate steps [s]."""
        return sum(s.duration for s in self.steps if isinstance(s.planned.step, Calibrate))
