"""The virtual cell: a ground-truth twin of the cell with sensors; the default controller.

Outside `robline.sim`, only the CLI may import it, and only `VirtualCell` (to pass it on
as a `Controller`), the scoring API of `robline.sim.score` and `robline.sim.robot_table`
(to report a run against the truth, after the fact) and `check_simulation` (to check a
cell file's `simulation:` section before anything runs). A virtual cell is a cell file and
a seed (`VirtualCell.from_file`): the database never holds its truth.
"""

from typing import TYPE_CHECKING, Any

from robline.cell.loader import CellFile
from robline.errors import SimulationConfigError
from robline.sim.truth import file_config

if TYPE_CHECKING:  # imported when first used (`__getattr__`): the camera's OpenCV among them
    from robline.sim.cell import VirtualCell
    from robline.sim.robot_table import ErrorStats, TargetDeviation, robot_errors, table_iii
    from robline.sim.score import (
        Placement,
        PoseDeviation,
        flange_now,
        placement_report,
        robot_error,
        tcf_error,
        tcf_on_frame_error,
    )

#: name -> the module it comes from, imported when the name is first asked for, so that
#: `check_simulation` (a check of the cell file) does not import the whole virtual cell
_LAZY = {
    "VirtualCell": "robline.sim.cell",
    "ErrorStats": "robline.sim.robot_table",
    "TargetDeviation": "robline.sim.robot_table",
    "robot_errors": "robline.sim.robot_table",
    "table_iii": "robline.sim.robot_table",
    "Placement": "robline.sim.score",
    "PoseDeviation": "robline.sim.score",
    "flange_now": "robline.sim.score",
    "placement_report": "robline.sim.score",
    "robot_error": "robline.sim.score",
    "tcf_error": "robline.sim.score",
    "tcf_on_frame_error": "robline.sim.score",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib  # noqa: PLC0415 - the lazy names above

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'robline.sim' has no attribute {name!r}")


__all__ = [
    "ErrorStats",
    "Placement",
    "PoseDeviation",
    "SimulationConfigError",
    "TargetDeviation",
    "VirtualCell",
    "check_simulation",
    "flange_now",
    "placement_report",
    "robot_error",
    "robot_errors",
    "table_iii",
    "tcf_error",
    "tcf_on_frame_error",
]


def check_simulation(cell: CellFile) -> None:
    """Check a cell file's `simulation:` section against its names; SimulationConfigError
    names the key path, at its line and column in the file (`file:line:col: message`)."""
    file_config(cell)
