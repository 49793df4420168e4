"""Acceptance gates of a TCF stage: the scatter of the repeats, the change from the
database's value, the fit's consistency residual. A failed gate rejects the whole
correction (the database is unchanged) and the message says which gate, by how much.

A stage's default limits are written for the paper's robot (a SCARA of 2 mm absolute
accuracy and 0.025 mm repeatability, `REFERENCE_ACCURACY`, `REFERENCE_REPEATABILITY`) and
scaled to the cell's robot (`RobotScale`): what a stage absorbs of the robot's error (a
TCF's change from its nominal value, a map's largest correction, a touch-off's search
depth) scales with the robot's stated accuracy (`robot.pose_accuracy`); what the stage's own
noise makes (the repeats' scatter) with its repeatability. A robot that states no accuracy
is taken as `ACCURACY_PER_REPEATABILITY` times its repeatability.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

from robline.calibration.options import Gates
from robline.errors import CalibrationError

#: the robot the stages' default limits are written for (the paper's SCARA) [m]
REFERENCE_ACCURACY = 2.0e-3
REFERENCE_REPEATABILITY = 0.025e-3
#: the accuracy of a robot whose cell states none, per unit of its repeatability [-]
ACCURACY_PER_REPEATABILITY = 80.0


@dataclass(frozen=True)
class RobotScale:
    """The cell's robot against the reference robot: `accuracy` and `repeatability` are the
    ratios [-] the default limits are multiplied by."""

    accuracy: float
    repeatability: float

    @classmethod
    def of(cls, robot: Any) -> RobotScale:
        """The scale of a `CellRobot` (its `pose_accuracy` [m] or None, its
        `repeatability`)."""
        rep = float(robot.repeatability)
        acc = robot.pose_accuracy
        acc = ACCURACY_PER_REPEATABILITY * rep if acc is None else acc
        return cls(acc / REFERENCE_ACCURACY, rep / REFERENCE_REPEATABILITY)

    def gates(self, g: Gates, residual: Literal["accuracy", "repeatability"] = "accuracy") -> Gates:
        """`g` scaled: the scatter by the repeatability, the change by the accuracy, the
        residual by `residual`."""
        r = self.accuracy if residual == "accuracy" else self.repeatability
        return Gates(
            std_xy=g.std_xy * self.repeatability,
            std_theta=g.std_theta * self.repeatability,
            change_xy=g.change_xy * self.accuracy,
            change_theta=g.change_theta * self.accuracy,
            residual=g.residual * r,
        )


TO_MM, TO_DEG = 1e3, 180.0 / math.pi  #: SI -> mm, rad -> deg (robline.geometry.MM is 1e-3)


def check_gates(
    stage: str, gates: Gates, std: Sequence[float] | None, change: Sequence[float], residual: float
) -> list[str]:
    """Raise `CalibrationError` naming every failed gate; else the passed gates as text.

    `std` (x, y[, theta]) population standard deviations of the repeats [m, rad] (None:
    a single repeat, not gated); `change` (dxy, dtheta) from the database's value [m,
    rad] (dtheta may be NaN for a tool without an angle); `residual` RMS [m].
    """
    checks: list[tuple[str, float, float, float, str]] = []
    if std is not None:
        checks += [
            ("max_std.xy (x)", std[0], gates.std_xy, TO_MM, "mm"),
            ("max_std.xy (y)", std[1], gates.std_xy, TO_MM, "mm"),
        ]
        if len(std) > 2:
            checks.append(("max_std.theta", std[2], gates.std_theta, TO_DEG, "deg"))
    checks.append(("max_change.xy", change[0], gates.change_xy, TO_MM, "mm"))
    if not math.isnan(change[1]):
        checks.append(("max_change.theta", change[1], gates.change_theta, TO_DEG, "deg"))
    checks.append(("max_residual", residual, gates.residual, TO_MM, "mm"))
    failed = [
        f"{name} {v * k:.4f} {u} > {lim * k:.4f} {u} (by {(v - lim) * k:.4f} {u})"
        for name, v, lim, k, u in checks
        if v > lim
    ]
    if failed:
        raise CalibrationError(
            f"{stage}: correction rejected, the database is unchanged: "
            f"gate {'; gate '.join(failed)}"
        )
    return [f"{name} {v * k:.4f} <= {lim * k:.4f} {u}" for name, v, lim, k, u in checks]


__all__ = [
    "ACCURACY_PER_REPEATABILITY",
    "REFERENCE_ACCURACY",
    "REFERENCE_REPEATABILITY",
    "RobotScale",
    "check_gates",
]
