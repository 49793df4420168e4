"""`camera_tcf` with `method: pose`: the readings, the fit, the focus, the gates and the
correction (`pose_plan` plans, `pose_stage` measures).

The fit (`pose_fit.fit_camera_pose`) gives the camera's rotation, its origin across the
view and the pattern's pose, weighted by the readings' covariance: the robot's
repeatability (sigma = repeatability / 3 per axis, its turn that over `ARM`, shared by a
view's dots) and each dot's centroid (`CENTROID_PX`). Its origin along the view comes from
the same images: every dot's blur measure against its depth as the fit puts it is even
about the object plane (`focus.symmetry_centre`, as `tcf_z`'s focus scan). Units [m],
[rad].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from robline.calibration.base import Correction
from robline.calibration.gates import check_gates
from robline.calibration.results import StageResult
from robline.calibration.tcf.focus import symmetry_centre
from robline.calibration.tcf.pose_fit import ReadingNoise, fit_camera_pose
from robline.calibration.tcf.pose_plan import PoseSetup, pattern_points
from robline.calibration.tcf.z_result import FOCUS_GRID
from robline.errors import CalibrationError
from robline.geometry import se3

#: a robot's orientation repeatability taken as its position repeatability over this lever
#: [m] (the virtual cell's noise model takes the same lever)
ARM = 0.3
#: a dot centroid's own noise for the weights [px] (measured on the virtual camera: about
#: 0.012 px RMS for defocused pattern dots; taken larger, as unmeasured)
CENTROID_PX = 0.02


@dataclass(frozen=True)
class PoseReading:
    """One view: the joints the controller reported [rad | m], the nominal flange pose
    there [m], which dots it read (indices into the pattern), their readings (X, Y) in v
    [m] and their blur measures [px²]."""

    q: np.ndarray
    T_m_e: np.ndarray
    read: list[int]
    v: list[list[float]]
    blur: list[float]


@dataclass(frozen=True)
class PoseSettings:
    """The options the run used [m], [rad], speed a fraction of the joint limits."""

    views: int
    tilt: float
    depth: float
    across: float
    speed: float


@dataclass(frozen=True, kw_only=True)
class CameraPoseResult(StageResult):
    """A camera_tcf run with method pose: the old and new camera TCF (4x4) [m], the change
    (origin [m], rotation angle [rad]), the fit's standard uncertainties (x, y [m], theta,
    tilt [rad]) and RMS residual [m], the focus (the object plane's shift along the view
    from the fit's origin [m], the curve's RMS mismatch [px²]), the pattern's fitted pose,
    every view's readings, the settings and the gates passed."""

    stage: ClassVar[str] = "camera_tcf"

    units: str = "m, rad"
    method: str = "pose"
    tool: str
    frame: str
    pattern: str
    dots: list[str]
    old: np.ndarray
    new: np.ndarray
    change: list[float]
    std: list[float]
    residual_rms: float
    focus: list[float]
    T_m_pattern: np.ndarray
    iterations: int
    readings: list[PoseReading]
    settings: PoseSettings
    gates: list[str]


def pose_correction(
    setup: PoseSetup,
    readings: list[PoseReading],
    repeatability: float,
    motion_time: float,
    compute_time: float,
) -> Correction:
    """Fit the readings, find the focus, gate, and build the correction."""
    m = len(setup.dots)
    seen = np.full((len(readings), m, 2), np.nan)
    for k, r in enumerate(readings):
        seen[k, r.read] = np.asarray(r.v, dtype=float).reshape(-1, 2)
    sp = repeatability / 3.0
    noise = ReadingNoise(sp, CENTROID_PX * setup.model.pixel_size, sp / ARM)
    T_flange = [r.T_m_e for r in readings]
    fit = fit_camera_pose(T_flange, seen, setup.T_e_v, setup.T_m_pattern, setup.P, noise)
    dots_m = pattern_points(fit.T_m_pattern, setup.P)
    depth, blur = [], []
    for r in readings:
        T_v_m = se3.inv(r.T_m_e @ fit.T_e_v)
        depth += [float(T_v_m[2, :3] @ dots_m[j] + T_v_m[2, 3]) for j in r.read]
        blur += r.blur
    order = np.argsort(depth)
    try:
        shift, mismatch = symmetry_centre(
            np.asarray(depth)[order].tolist(), np.asarray(blur)[order].tolist(), FOCUS_GRID
        )
    except CalibrationError as exc:
        raise CalibrationError(
            f"camera_tcf (pose): {exc}; nothing was changed (widen `depth`)"
        ) from exc
    T_new = fit.T_e_v.copy()
    T_new[:3, 3] += shift * fit.T_e_v[:3, 2]  # the object plane where the dots are sharpest
    old = setup.T_e_v
    d_rot = se3.rotation_angle(old[:3, :3].T @ T_new[:3, :3])
    change = [float(np.linalg.norm(T_new[:3, 3] - old[:3, 3])), d_rot]
    std = [*fit.std_xy, fit.std_theta, fit.std_tilt]
    passed = check_gates("camera_tcf", setup.gates, std[:3], change, fit.residual_rms)
    n_read = sum(len(r.read) for r in readings)
    z_e = T_new[:3, 2]
    reason = (
        f"camera TCF of {setup.tool!r} (pose, {len(readings)} views of {m} dots, {n_read} "
        f"read): x {T_new[0, 3] * 1e3:.4f} y {T_new[1, 3] * 1e3:.4f} z {T_new[2, 3] * 1e3:.4f} "
        f"mm, tilt {math.degrees(math.acos(min(1.0, abs(float(z_e[2]))))):.4f} deg; moved "
        f"{change[0] * 1e3:.4f} mm, {math.degrees(change[1]):.4f} deg"
    )
    result = CameraPoseResult(
        tool=setup.tool,
        frame=setup.tool,
        pattern=setup.pattern,
        dots=list(setup.dots),
        old=old.copy(),
        new=T_new,
        change=change,
        std=[float(s) for s in std],
        residual_rms=fit.residual_rms,
        focus=[float(shift), float(mismatch)],
        T_m_pattern=fit.T_m_pattern,
        iterations=fit.iterations,
        readings=list(readings),
        settings=PoseSettings(setup.n_views, setup.tilt, setup.depth, setup.across, setup.speed),
        gates=passed,
        motion_time=motion_time,
        compute_time=compute_time,
    )
    return Correction("camera_tcf", {setup.tool: T_new}, reason, result)


__all__ = [
    "ARM",
    "CENTROID_PX",
    "CameraPoseResult",
    "PoseReading",
    "PoseSettings",
    "pose_correction",
]
