"""The camera TCF stage's plan record, its readings and its result: the closed form per
repeat, the fit over every configuration, the gates, the located dot, the correction
(`camera_stage` plans and measures). Units [m], [rad]."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from robline.calibration.base import Correction
from robline.calibration.gates import check_gates
from robline.calibration.moves import angle_of
from robline.calibration.options import Gates
from robline.calibration.results import StageResult
from robline.calibration.tcf.closed_form import camera_tcf, column_stats, wrap
from robline.calibration.tcf.lsq import fit_camera_tcf
from robline.geometry import se3
from robline.sensors.camera import CameraModel

#: the readings at configuration 1's orientation, where the dot is located for later use
WORKING_ROLES = ("locate", "1", "2")


@dataclass(frozen=True)
class Config:
    """One planned configuration: its role ('locate', '1', '2', '3', 'extra'), repeat
    (0-based; -1 for locate and extras), joints [rad | m], the dot predicted in v [m]."""

    role: str
    repeat: int
    q: np.ndarray
    predicted_v: tuple[float, float]


@dataclass(frozen=True)
class CameraSetup:
    """Everything the run needs, planned before the first motion."""

    tool: str
    dot: str
    T_e_v: np.ndarray  # the database's TCF now
    z_sign: int
    model: CameraModel
    method: str
    gates: Gates
    repeats: int
    move: float
    angle: float
    extra: int
    spread: float
    speed: float
    margin: float
    q_approach: np.ndarray
    q_retract: np.ndarray
    configs: list[Config]


@dataclass(frozen=True)
class CameraReading:
    """One look at the dot: the configuration's role and repeat, the joints the controller
    reported [rad | m], the nominal flange pose there `T_m_e` [m], the dot seen in v [m]."""

    role: str
    repeat: int
    q: np.ndarray
    v: tuple[float, float]
    T_m_e: np.ndarray


@dataclass(frozen=True)
class ClosedFormStats:
    """The paper's table (Table I): each repeat's closed form (x, y, theta) [m, rad], its
    two consistency residuals [m, -], and their mean and population standard deviation."""

    samples: list[list[float]]
    residuals: list[list[float]]
    mean: list[float]
    std: list[float]


@dataclass(frozen=True)
class CameraFit:
    """The least-squares fit over every configuration (`lsq.fit_camera_tcf`): x, y [m],
    theta [rad], their standard uncertainties, the RMS residual [m], the configurations,
    the iterations, the dot it locates in m [m], the covariance of (x, y, theta) [m², m rad,
    rad²] and each configuration's residual (u, v) in the image [m] (None: a record from
    before they were kept)."""

    x: float
    y: float
    theta: float
    std: list[float]
    residual_rms: float
    n: int
    iterations: int
    dot_m: list[float]
    covariance: list[list[float]] | None = None
    residuals: list[list[float]] | None = None


@dataclass(frozen=True)
class CameraSettings:
    """The options the run used [m], [rad], speed a fraction of the joint limits."""

    repeats: int
    move: float
    angle: float
    extra: int
    spread: float
    speed: float
    view_margin: float


@dataclass(frozen=True, kw_only=True)
class CameraTcfResult(StageResult):
    """A camera_tcf run: old and new (x, y, theta) of the camera's TCF [m, rad], the change
    (in the plane [m], in theta [rad]), where it located the dot in m [m], the closed forms,
    the fit, every reading, the settings and the gates passed."""

    stage: ClassVar[str] = "camera_tcf"

    units: str = "m, rad"
    tool: str
    frame: str
    dot: str
    method: str
    z: float
    z_sign: int
    old: list[float]
    new: list[float]
    change: list[float]
    dot_m: list[float]
    closed_form: ClosedFormStats
    lsq: CameraFit
    readings: list[CameraReading]
    settings: CameraSettings
    gates: list[str]


def camera_correction(
    setup: CameraSetup, readings: list[CameraReading], motion_time: float, compute_time: float
) -> Correction:
    """Solve the readings (closed form per repeat, least squares over all), gate, and
    build the correction."""
    z = float(setup.T_e_v[2, 3])
    rows, residuals = [], []
    for r in range(setup.repeats):
        trio = {d.role: d for d in readings if d.repeat == r}
        cf = camera_tcf(
            [trio[k].T_m_e for k in "123"], [trio[k].v for k in "123"], z, z_sign=setup.z_sign
        )
        rows.append([cf.x, cf.y, cf.theta])
        residuals.append([cf.residual, cf.scale_residual])
    fit = fit_camera_tcf(
        [d.T_m_e for d in readings], [d.v for d in readings], z, z_sign=setup.z_sign
    )
    a = np.array(rows)
    a[:, 2] = fit.theta + np.array([wrap(t - fit.theta) for t in a[:, 2]])
    stats = column_stats(a)
    if setup.method == "lsq":
        x, y, theta = fit.x, fit.y, fit.theta
    else:
        x, y, theta = (float(v) for v in stats.mean)
    old = (float(setup.T_e_v[0, 3]), float(setup.T_e_v[1, 3]), angle_of(setup.T_e_v[:3, :3]))
    change = (math.hypot(x - old[0], y - old[1]), abs(wrap(theta - old[2])))
    std = [float(s) for s in stats.std] if setup.repeats > 1 else None
    fit_std = (fit.std_x, fit.std_y, fit.std_theta)
    passed = check_gates("camera_tcf", setup.gates, std, change, fit.residual_rms, fit_std)
    F = np.diag([1.0, float(setup.z_sign), float(setup.z_sign)])
    T_new = se3.pose(se3.rot_z(theta) @ F, (x, y, z))
    # where the calibrated camera sees the dot at configuration 1's orientation (the
    # working one: a robot's error changes as the arm turns, so the fit's own dot, a
    # compromise over every turn, is not where the camera finds it there)
    seen = [
        d.T_m_e @ T_new @ np.array([d.v[0], d.v[1], 0.0, 1.0])
        for d in readings
        if d.role in WORKING_ROLES
    ]
    dot_m = np.mean(np.array(seen)[:, :3], axis=0)
    reason = (
        f"camera TCF of {setup.tool!r} ({setup.method}, {len(readings)} configurations, "
        f"{setup.repeats} repeats): x {x * 1e3:.4f} y {y * 1e3:.4f} mm theta "
        f"{math.degrees(theta):.4f} deg; moved {change[0] * 1e3:.4f} mm, "
        f"{math.degrees(change[1]):.4f} deg"
    )
    result = CameraTcfResult(
        tool=setup.tool,
        frame=setup.tool,
        dot=setup.dot,
        method=setup.method,
        z=z,
        z_sign=setup.z_sign,
        old=list(old),
        new=[x, y, theta],
        change=list(change),
        dot_m=[float(v) for v in dot_m],
        closed_form=ClosedFormStats(
            samples=rows,
            residuals=residuals,
            mean=[float(v) for v in stats.mean],
            std=[float(v) for v in stats.std],
        ),
        lsq=CameraFit(
            x=fit.x,
            y=fit.y,
            theta=fit.theta,
            std=[fit.std_x, fit.std_y, fit.std_theta],
            residual_rms=fit.residual_rms,
            n=fit.n_configurations,
            iterations=fit.iterations,
            dot_m=[float(v) for v in fit.dot_m],
            covariance=np.asarray(fit.covariance)[:3, :3].tolist(),
            residuals=np.asarray(fit.residuals).tolist(),
        ),
        readings=list(readings),
        settings=CameraSettings(
            repeats=setup.repeats,
            move=setup.move,
            angle=setup.angle,
            extra=setup.extra,
            spread=setup.spread,
            speed=setup.speed,
            view_margin=setup.margin,
        ),
        gates=passed,
        motion_time=motion_time,
        compute_time=compute_time,
    )
    return Correction("camera_tcf", {setup.tool: T_new}, reason, result)


__all__ = [
    "WORKING_ROLES",
    "CameraFit",
    "CameraReading",
    "CameraSettings",
    "CameraSetup",
    "CameraTcfResult",
    "ClosedFormStats",
    "Config",
    "camera_correction",
]
