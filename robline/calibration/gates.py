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

import dataclasses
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
        return dataclasses.replace(
            g,
            std_xy=g.std_xy * self.repeatability,
            std_theta=g.std_theta * self.repeatability,
            change_xy=g.change_xy * self.accuracy,
            change_theta=g.change_theta * self.accuracy,
            residual=g.residual * r,
        )


TO_MM, TO_DEG = 1e3, 180.0 / math.pi  #: SI -> mm, rad -> deg (robline.geometry.MM is 1e-3)


def _fmt(v: float) -> str:
    """A gate's value or limit: four decimals, or four significant digits below 0.001."""
    return f"{v:.4f}" if abs(v) >= 1e-3 or v == 0 else f"{v:.4g}"


def check_gates(
    stage: str,
    gates: Gates,
    std: Sequence[float] | None,
    change: Sequence[float],
    residual: float,
    fit_std: Sequence[float] | None = None,
) -> list[str]:
    """Raise `CalibrationError` naming every failed gate; else the passed gates as text.

    `std` (x, y[, theta]) population standard deviations of the repeats [m, rad] (None: a
    single repeat: refused, as its scatter cannot be checked, unless `gates.std_unchecked`
    says the user accepts that, which the passed gates then record); `change` (dxy, dtheta)
    from the database's value [m, rad] (dtheta may be NaN for a tool without an angle);
    `residual` RMS [m]; `fit_std` (x, y[, theta]) the fit's own standard uncertainties,
    gated by `gates.fit_limits`.
    """
    if std is None and not gates.std_unchecked:
        raise CalibrationError(
            f"{stage}: one repeat gives no scatter for max_std to check: take repeats of 2 or "
            "more, or accept the run unchecked with `max_std: unchecked` (the revision records "
            "it); the database is unchanged"
        )
    checks: list[tuple[str, float, float, float, str]] = []
    if std is not None:
        checks += [
            ("max_std.xy (x)", std[0], gates.std_xy, TO_MM, "mm"),
            ("max_std.xy (y)", std[1], gates.std_xy, TO_MM, "mm"),
        ]
        if len(std) > 2:
            checks.append(("max_std.theta", std[2], gates.std_theta, TO_DEG, "deg"))
    if fit_std is not None:
        xy, th = gates.fit_limits
        checks += [
            ("max_fit_std.xy (x)", fit_std[0], xy, TO_MM, "mm"),
            ("max_fit_std.xy (y)", fit_std[1], xy, TO_MM, "mm"),
        ]
        if len(fit_std) > 2:
            checks.append(("max_fit_std.theta", fit_std[2], th, TO_DEG, "deg"))
    checks.append(("max_change.xy", change[0], gates.change_xy, TO_MM, "mm"))
    if not math.isnan(change[1]):
        checks.append(("max_change.theta", change[1], gates.change_theta, TO_DEG, "deg"))
    checks.append(("max_residual", residual, gates.residual, TO_MM, "mm"))
    failed = [
        f"{name} {_fmt(v * k)} {u} > {_fmt(lim * k)} {u} (by {_fmt((v - lim) * k)} {u})"
        for name, v, lim, k, u in checks
        if v > lim
    ]
    if failed:
        raise CalibrationError(
            f"{stage}: correction rejected, the database is unchanged: "
            f"gate {'; gate '.join(failed)}"
        )
    passed = [f"{name} {_fmt(v * k)} <= {_fmt(lim * k)} {u}" for name, v, lim, k, u in checks]
    if std is None:
        passed.append("max_std unchecked (one repeat; asked for with max_std: unchecked)")
    return passed


__all__ = [
    "ACCURACY_PER_REPEATABILITY",
    "REFERENCE_ACCURACY",
    "REFERENCE_REPEATABILITY",
    "RobotScale",
    "check_gates",
]
