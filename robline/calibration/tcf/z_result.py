"""The tcf_z stage's plan record and its result: Z_vac from the touch-offs (or as given),
Z_cam = Z_vac + Z_LJF2 - Z_LJF1 from the focus curve (the paper's TCF Z steps 1-5), the
gates, the correction (`z_stage` plans and measures). Units [m]."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from robline.calibration.base import Correction, StageContext
from robline.calibration.results import StageResult
from robline.calibration.tcf.closed_form import population_stats
from robline.calibration.tcf.focus import symmetry_centre
from robline.errors import CalibrationError

FOCUS_GRID = 0.02e-3  #: the symmetry search's grid [m]


@dataclass(frozen=True)
class ZSetup:
    """The stage's plan: tools, the surface point and normal in m [m], the joints."""

    tool: str
    camera: str | None
    at: str
    p_surface: np.ndarray
    normal: np.ndarray
    repeats: int
    z_vac: float | None  # given (a caliper), else measured
    touch: bool  # touch off: for Z_vac, or for the camera's Z_LJF1
    speed: float
    touch_speed: float
    gates: tuple[float, float, float]  # max std z, max change z [m], max focus mismatch [px²]
    T_top: np.ndarray  # the touch tool's TCF at the clearance above the touch point
    T_bottom: np.ndarray  # ... the overtravel below it
    q_top: np.ndarray
    focus_q: list[np.ndarray]
    focus_dz: list[float]  # the scan's heights about the database's object plane [m]
    q_retract: np.ndarray  # APPROACH above where the stage ends
    T_focus: np.ndarray | None = None  # the camera's TCF on the dot (None: no camera)


@dataclass(frozen=True, kw_only=True)
class TcfZResult(StageResult):
    """A tcf_z run: the touch tool's old and new z (`z_vac`) [m], whether it was given,
    each touch-off's flange height above the nominal surface (`touch_heights`, their mean
    Z_LJF1 and population std) [m], the focus scan (heights `focus_dz` [m] about the
    database's object plane and the blur `focus_curve_px2` [px²] at each), the best focus
    (`focus_centre` [m], its mirror mismatch [px²], Z_LJF2 [m]) and the camera's old and
    new z (`z_cam`) [m]; the focus fields are None without a camera."""

    stage: ClassVar[str] = "tcf_z"

    units: str = "m"
    tool: str
    camera: str | None
    at: str
    touch_heights: list[float]
    focus_dz: list[float]
    focus_curve_px2: list[float]
    z_vac_given: bool
    z_ljf1: float | None
    touch_std: float | None
    z_vac: list[float]
    z_ljf2: float | None
    focus_centre: float | None
    focus_mismatch: float | None
    z_cam: list[float] | None


def z_correction(
    s: ZSetup,
    context: StageContext,
    heights: list[float],
    curve: list[float],
    motion_time: float,
    compute_time: float,
) -> Correction:
    """Z_vac from the touches (or as given), Z_cam = Z_vac + Z_LJF2 - Z_LJF1 from the focus
    curve; gates; the correction."""
    robot = context.robot
    max_std, max_change, max_mismatch = s.gates
    T_e_tool = robot.T_e_tcf(s.tool)
    changes: dict[str, np.ndarray] = {}
    failed: list[str] = []
    h1 = math.nan
    z_vac = s.z_vac
    touch_std: float | None = None
    focus: tuple[float, float, float, list[float]] | None = None  # Z_LJF2, centre, mismatch, z
    if heights:
        stats = population_stats(heights)
        h1 = float(stats.mean)
        touch_std = float(stats.std)
        if len(heights) > 1 and stats.std > max_std:
            failed.append(
                f"max_std_z {stats.std * 1e3:.4f} mm > {max_std * 1e3:.4f} mm (by "
                f"{(stats.std - max_std) * 1e3:.4f} mm)"
            )
        if z_vac is None:
            # the TCF on the surface at the trip: n . (p_e + R_e p_tcf - p_s) = 0, for z
            R = robot.robot.fk(s.q_top)[:3, :3]
            nz = float(s.normal @ R[:, 2])
            z_vac = -(h1 + float(s.normal @ (R[:, :2] @ T_e_tool[:2, 3]))) / nz
    assert z_vac is not None  # measured, or given
    new_tool = T_e_tool.copy()
    new_tool[2, 3] = z_vac
    changes[s.tool] = new_tool
    z_vac_pair = [float(T_e_tool[2, 3]), z_vac]
    if s.camera is not None:
        T_e_cam = robot.T_e_tcf(s.camera)
        centre, mismatch = symmetry_centre(s.focus_dz, curve, FOCUS_GRID)
        h2 = float(T_e_cam[2, 3]) + centre  # the flange's height over the plane at best focus
        z_cam = z_vac + h2 - h1  # the paper's step 5
        focus = (h2, centre, mismatch, [float(T_e_cam[2, 3]), z_cam])
        if mismatch > max_mismatch:
            failed.append(
                f"max_focus_mismatch {mismatch:.3f} px² > {max_mismatch:.3f} px² (by "
                f"{mismatch - max_mismatch:.3f} px²)"
            )
        new_cam = T_e_cam.copy()
        new_cam[2, 3] = z_cam
        changes[s.camera] = new_cam
    for name, T in changes.items():
        d = abs(float(T[2, 3] - robot.T_e_tcf(name)[2, 3]))
        if d > max_change:
            failed.append(
                f"max_change_z ({name}) {d * 1e3:.4f} mm > {max_change * 1e3:.4f} mm "
                f"(by {(d - max_change) * 1e3:.4f} mm)"
            )
    if failed:
        raise CalibrationError(
            "tcf_z: correction rejected, the database is unchanged: gate " + "; gate ".join(failed)
        )
    reason = (
        f"TCF z of {s.tool!r} {z_vac * 1e3:.4f} mm"
        + (" (given)" if s.z_vac is not None else f" ({len(heights)} touch-offs on {s.at!r})")
        + (
            f", of {s.camera!r} {changes[s.camera][2, 3] * 1e3:.4f} mm (focus)"
            if s.camera is not None
            else ""
        )
    )
    result = TcfZResult(
        tool=s.tool,
        camera=s.camera,
        at=s.at,
        touch_heights=heights,
        focus_dz=s.focus_dz,
        focus_curve_px2=curve,
        z_vac_given=s.z_vac is not None,
        z_ljf1=h1 if heights else None,
        touch_std=touch_std,
        z_vac=z_vac_pair,
        z_ljf2=None if focus is None else focus[0],
        focus_centre=None if focus is None else focus[1],
        focus_mismatch=None if focus is None else focus[2],
        z_cam=None if focus is None else focus[3],
        motion_time=motion_time,
        compute_time=compute_time,
    )
    return Correction("tcf_z", changes, reason, result)


__all__ = ["FOCUS_GRID", "TcfZResult", "ZSetup", "z_correction"]
