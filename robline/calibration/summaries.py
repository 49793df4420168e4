"""One line of a stage's result: the values it wrote and their statistics (for `robline db
history`, the run's report and the header of an exported program)."""

from __future__ import annotations

import math

import numpy as np

from robline.calibration.local_map.result import LocalMapResult
from robline.calibration.results import StageResult
from robline.calibration.rigid.result import RigidBodyResult
from robline.calibration.tcf.camera_result import CameraTcfResult
from robline.calibration.tcf.pose_result import CameraPoseResult
from robline.calibration.tcf.tablet_result import TabletTcfResult
from robline.calibration.tcf.z_result import TcfZResult

TO_MM, TO_DEG = 1e3, 180.0 / math.pi  #: SI -> mm, rad -> deg


def summary(result: StageResult) -> str:
    """One line of a stage's result: the values written and their statistics."""
    if isinstance(result, TcfZResult):
        out = f"tcf_z {result.tool}: z {result.z_vac[1] * TO_MM:.4f} mm"
        if result.touch_heights:
            out += (
                f" ({len(result.touch_heights)} touches, std "
                f"{np.std(result.touch_heights) * TO_MM:.4f} mm)"
            )
        if result.camera and result.z_cam is not None:
            out += f"; {result.camera} z {result.z_cam[1] * TO_MM:.4f} mm (focus)"
        return out
    if isinstance(result, RigidBodyResult):
        return (
            f"rigid_body {result.frame} ({result.mode}, {len(result.deviations)} features): "
            f"moved {result.shift * TO_MM:.4f} mm, {result.angle * TO_DEG:.4f} deg; "
            f"residual {result.residual_rms * TO_MM:.4f} mm"
        )
    if isinstance(result, LocalMapResult):
        return (
            f"local_map {result.region} ({result.model}, {len(result.readings)} looks at "
            f"{len(result.features)} features): residual {result.residual * TO_MM:.4f} mm "
            f"RMS ({'held out' if result.holdout else 'leave-one-out'})"
        )
    if isinstance(result, (CameraTcfResult, TabletTcfResult)):
        std = result.closed_form.std
        lsq = result.lsq
        angle = len(std) > 2
        return (
            f"{result.stage} {result.tool}: {lsq.n} configurations, "
            f"{len(result.closed_form.samples)} repeats; repeats std x {std[0] * TO_MM:.4f} "
            f"y {std[1] * TO_MM:.4f} mm"
            + (f" theta {std[2] * TO_DEG:.4f} deg" if angle else "")
            + f"; fit std x {lsq.std[0] * TO_MM:.4f} y {lsq.std[1] * TO_MM:.4f} mm"
            + (f" theta {lsq.std[2] * TO_DEG:.4f} deg" if angle else "")
            + f"; residual {lsq.residual_rms * TO_MM:.4f} mm"
        )
    if isinstance(result, CameraPoseResult):
        T = np.asarray(result.new)
        return (
            f"camera_tcf {result.tool} (pose): {len(result.readings)} views of "
            f"{len(result.dots)} dots; x {T[0, 3] * TO_MM:.4f} y {T[1, 3] * TO_MM:.4f} z "
            f"{T[2, 3] * TO_MM:.4f} mm; fit std x {result.std[0] * TO_MM:.4f} y "
            f"{result.std[1] * TO_MM:.4f} mm theta {result.std[2] * TO_DEG:.4f} tilt "
            f"{result.std[3] * TO_DEG:.4f} deg; residual {result.residual_rms * TO_MM:.4f} mm"
        )
    return result.stage


__all__ = ["summary"]
