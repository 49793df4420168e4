"""The in-memory description of a cell, in SI units: what a cell file holds.

`CellSpec` is what `robline.cell.loader` builds from a YAML file, what the
database is initialised from, and what `export` writes back: the cell as the
program knows it. A cell file's `simulation:` section (the virtual cell's error
model) is not part of it: the loader hands it out apart (`CellFile`), and the
database never holds it. Poses are 4x4
arrays `T_parent_frame` [m]. Frame names are unique in a cell.

Two frame trees exist: the fixed one rooted at `world` (robot base, regions,
references, features, parts, targets) and the one carried by the robot, rooted
at `flange` (the last joint frame `e` of the paper), which holds every tool's
TCF (`T_e_tcf`) and what is mounted on it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

WORLD = "world"  #: root of the fixed frame tree
FLANGE = "flange"  #: root of the tree carried by the robot: the last joint frame e
ROOTS = (WORLD, FLANGE)
BASE = "base"  #: the robot base frame m, child of world (or of a fixed frame)

#: kinds of frame a cell may hold
FRAME_KINDS = (
    "base",  # the robot base m
    "region",  # a local calibration region (p_region, a_region)
    "reference",  # a rigid-body reference frame F (p_ref, a_ref)
    "feature",  # a measurement / mapping feature M_i (p1..p3, a1..a3)
    "part",  # a part, with a shape
    "target",  # a target (a hole, a grip point), optionally with a tolerance
    "fixture",  # a fixed object with a shape (table, board, tablet, calibration plate)
    "tcf",  # a tool control frame, parent flange (or another tcf)
    "frame",  # any other named frame
)

TOOL_KINDS = ("camera", "vacuum", "probe", "gripper")
JOINT_KINDS = ("revolute", "prismatic")


@dataclass(frozen=True)
class JointSpec:
    """Limits of one actuated joint, SI: [rad] or [m], and per second, s^2, s^3."""

    name: str
    lower: float | None  # None: take the model's limit
    upper: float | None
    velocity: float
    acceleration: float
    jerk: float
    kind: str = "revolute"  # "revolute" [rad] | "prismatic" [m]


@dataclass(frozen=True)
class RobotSpec:
    """Which robot, where, and its limits.

    Exactly one of `model` (an example-robot-data name, e.g. "ur5") and `urdf`
    (a path, relative to the cell file's folder) is set. `flange` names the
    model frame that is the paper's last joint frame e. `controller` names the language
    of the robot's controller ("urscript", "rapid", "krl"; None: not said), the default
    of `robline export`. `home` is where the robot is parked (every actuated joint [rad |
    m]; empty: not said), the start a calibration stage run on its own moves to first.
    `pose_accuracy` is the robot's stated absolute accuracy [m] (how far an uncalibrated
    robot's TCF may be from where its model puts it; None: not said), from which the
    calibration gates' default limits are scaled (`robline.calibration.gates`).
    """

    name: str
    flange: str
    joints: tuple[JointSpec, ...]
    repeatability: float  # [m]
    model: str | None = None
    urdf: str | None = None
    locked: dict[str, float] = field(default_factory=dict)  # joint -> fixed value [rad|m]
    controller: str | None = None
    home: dict[str, float] = field(default_factory=dict)  # joint -> value [rad|m]
    pose_accuracy: float | None = None  # [m]


@dataclass(frozen=True)
class ToolSpec:
    """A tool mounted on the robot; its TCF is the frame named like the tool.

    `params` holds the kind's parameters in SI: camera `image_size` (width,
    height) [px] and `pixel_size` (x, y) [m]; vacuum `cup_diameter` [m] and `output`
    (the controller's digital output that switches its suction: a number, or a RAPID
    signal's name; default 1); probe `mounted_on` (a tool name).
    """

    name: str
    kind: str
    params: dict[str, Any] = field(default_factory=dict)


@dataclass
class FrameSpec:
    """One named frame: its parent, its pose in the parent, its kind and attributes.

    `attrs` (SI) holds what the kind carries: a part's or fixture's `shape`
    (`{"box": [x, y, z]}`, `{"cylinder": [radius, height]}`,
    `{"sphere": radius}`, `{"mesh": path}`), a target's `tolerance`
    (`{"position": [m], "orientation": [rad]}`) and `part` (which part goes
    there), a region's `size` [m], a reference's `device` (`"tablet"`: the digitizing
    tablet frame D, on its face with Z out of it; readings are in it).
    """

    name: str
    parent: str
    kind: str
    T: np.ndarray  # T_parent_frame [m]
    attrs: dict[str, Any] = field(default_factory=dict)


@dataclass
class CellSpec:
    """A whole cell, SI inside: what the program knows of it (no simulation section)."""

    name: str
    robot: RobotSpec
    tools: dict[str, ToolSpec]
    frames: dict[str, FrameSpec]  # in an order where every parent comes first
    description: str = ""
    source: str = "<memory>"  # the file it came from
    base_dir: str = "."  # folder that relative paths (urdf, meshes) are relative to

    def base_frame(self) -> FrameSpec:
        """The robot base frame m."""
        return next(f for f in self.frames.values() if f.kind == "base")
