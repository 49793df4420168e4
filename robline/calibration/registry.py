"""The calibration stages by name, in the order the paper runs them.

Each stage lives in its method's folder (`tcf/`, `rigid/`, `local_map/`) and imports only
`robline.calibration.base`; this module names them all and imports each when it is first
asked for, and nothing below it imports this module, so there is no import loop.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from robline.calibration.base import CalibrationStage
from robline.calibration.results import StageResult
from robline.errors import CalibrationError

# Each stage's module is imported when the stage is first asked for: a check without it
# does not pay for it. The imports are written out (not by name) so that the layer checks
# see them.


def _tcf_z() -> type[CalibrationStage]:
    from robline.calibration.tcf.z_stage import TcfZStage  # noqa: PLC0415

    return TcfZStage


def _camera_tcf() -> type[CalibrationStage]:
    from robline.calibration.tcf.camera_stage import CameraTcfStage  # noqa: PLC0415

    return CameraTcfStage


def _tablet_tcf() -> type[CalibrationStage]:
    from robline.calibration.tcf.tablet_stage import TabletTcfStage  # noqa: PLC0415

    return TabletTcfStage


def _rigid_body() -> type[CalibrationStage]:
    from robline.calibration.rigid.stage import RigidBodyStage  # noqa: PLC0415

    return RigidBodyStage


def _local_map() -> type[CalibrationStage]:
    from robline.calibration.local_map.stage import LocalMapStage  # noqa: PLC0415

    return LocalMapStage


#: stage name -> its class's loader, in the order the paper runs them
STAGE_CLASSES: dict[str, Callable[[], type[CalibrationStage]]] = {
    "tcf_z": _tcf_z,
    "camera_tcf": _camera_tcf,
    "tablet_tcf": _tablet_tcf,
    "rigid_body": _rigid_body,
    "local_map": _local_map,
}

#: the stage classes loaded so far (and any a caller registers), by name
STAGES: dict[str, type[CalibrationStage]] = {}


def _results(stage: str) -> tuple[type[StageResult], ...]:
    """The types of a stage's results (camera_tcf's: the paper's x, y, theta, then the pose)."""
    # imported when a record is first read, as the stages above
    if stage == "tcf_z":
        from robline.calibration.tcf.z_result import TcfZResult  # noqa: PLC0415

        return (TcfZResult,)
    if stage == "camera_tcf":
        from robline.calibration.tcf.camera_result import CameraTcfResult  # noqa: PLC0415
        from robline.calibration.tcf.pose_result import CameraPoseResult  # noqa: PLC0415

        return (CameraTcfResult, CameraPoseResult)
    if stage == "tablet_tcf":
        from robline.calibration.tcf.tablet_result import TabletTcfResult  # noqa: PLC0415

        return (TabletTcfResult,)
    if stage == "rigid_body":
        from robline.calibration.rigid.result import RigidBodyResult  # noqa: PLC0415

        return (RigidBodyResult,)
    if stage == "local_map":
        from robline.calibration.local_map.result import LocalMapResult  # noqa: PLC0415

        return (LocalMapResult,)
    return ()


#: the stages whose results `result_of` reads (`_results`): every stage records one
RESULTS = tuple(STAGE_CLASSES)


#: the stages the task language knows of, in the order the paper runs them
PLANNED_STAGES = ("tcf_z", "camera_tcf", "tablet_tcf", "touch_off", "rigid_body", "local_map")


def get_stage(name: str) -> CalibrationStage:
    """The stage called `name`, or a clear error saying it is unknown or not available yet."""
    if name not in STAGES and name in STAGE_CLASSES:
        STAGES[name] = STAGE_CLASSES[name]()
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
            f"of robline (available: {', '.join(dict.fromkeys([*STAGE_CLASSES, *STAGES]))})"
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
    kinds = _results(data["stage"])
    if data["stage"] == "camera_tcf":  # the whole pose, or the paper's x, y, theta
        kinds = kinds[1:] if data.get("method") == "pose" else kinds[:1]
    for kind in kinds:
        try:
            return kind.from_data(data)
        except CalibrationError:
            continue
    return None


__all__ = ["PLANNED_STAGES", "RESULTS", "STAGES", "get_stage", "result_of"]
