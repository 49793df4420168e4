"""The calibration stages by name, in the order the paper runs them.

Each stage lives in its method's folder (`tcf/`, `rigid/`, `local_map/`) and imports only
`robline.calibration.base`; this module imports them all, and nothing below it imports
this module, so there is no import loop.
"""

from __future__ import annotations

from typing import Any

from robline.calibration.base import CalibrationStage
from robline.calibration.local_map.result import LocalMapResult
from robline.calibration.local_map.stage import LocalMapStage
from robline.calibration.results import StageResult
from robline.calibration.rigid.result import RigidBodyResult
from robline.calibration.rigid.stage import RigidBodyStage
from robline.calibration.tcf.camera_result import CameraTcfResult
from robline.calibration.tcf.camera_stage import CameraTcfStage
from robline.calibration.tcf.pose_result import CameraPoseResult
from robline.calibration.tcf.tablet_result import TabletTcfResult
from robline.calibration.tcf.tablet_stage import TabletTcfStage
from robline.calibration.tcf.z_result import TcfZResult
from robline.calibration.tcf.z_stage import TcfZStage
from robline.errors import CalibrationError

#: stage name -> stage class, in the order the paper runs them
STAGES: dict[str, type[CalibrationStage]] = {
    cls.name: cls
    for cls in (TcfZStage, CameraTcfStage, TabletTcfStage, RigidBodyStage, LocalMapStage)
}

#: stage name -> the types of its results (`StageResult`; camera_tcf's by its method)
RESULTS: dict[str, tuple[type[StageResult], ...]] = {
    "tcf_z": (TcfZResult,),
    "camera_tcf": (CameraTcfResult, CameraPoseResult),
    "tablet_tcf": (TabletTcfResult,),
    "rigid_body": (RigidBodyResult,),
    "local_map": (LocalMapResult,),
}

#: the stages the task language knows of, in the order the paper runs them
PLANNED_STAGES = ("tcf_z", "camera_tcf", "tablet_tcf", "touch_off", "rigid_body", "local_map")


def get_stage(name: str) -> CalibrationStage:
    """The stage called `name`, or a clear error saying it is unknown or not available yet."""
    if name in STAGES:
        return STAGES[name]()
    if name == "touch_off":
        raise CalibrationError(
            "touch_off is not a stage of its own: a tool's Z is touched off by tcf_z, a part's "
            "height by rigid_body (touch: vacuum, mode: 3d)"
        )
    if name in PLANNED_STAGES:
        raise CalibrationError(
            f"calibration stage {name!r} is not available yet in this version "
            f"of robline (available: {', '.join(STAGES) or 'none'})"
        )
    raise CalibrationError(
        f"unknown calibration stage {name!r}; stages: {', '.join(PLANNED_STAGES)}"
    )


def result_of(data: Any) -> StageResult | None:
    """The typed result a calibration revision recorded (its data, with the "stage" key
    `apply_correction` adds), or None if it is not one this robline reads (another
    stage's, or an older robline's record)."""
    if not isinstance(data, dict) or data.get("stage") not in RESULTS:
        return None
    kinds = RESULTS[data["stage"]]
    if data["stage"] == "camera_tcf":  # the whole pose, or the paper's x, y, theta
        kinds = kinds[1:] if data.get("method") == "pose" else kinds[:1]
    for kind in kinds:
        try:
            return kind.from_data(data)
        except CalibrationError:
            continue
    return None


__all__ = ["PLANNED_STAGES", "RESULTS", "STAGES", "get_stage", "result_of"]
