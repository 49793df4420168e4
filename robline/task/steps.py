"""The steps of a task script, in SI, each with the position it came from.

A task's motion to a target puts the tool's TCF on the target frame with the
TCF's Z axis along the target's -Z (the tool comes from above; frames on
boards and parts have Z up). Two offsets, never one ambiguous one:

- `offset` is in the TARGET's axes, applied to the target before the tool is
  put on it: `offset: [0, 0, 10]` = 10 mm above the target (like RAPID
  `Offs()` in a work object whose axes are the target's, or URScript
  `pose_trans(target, p[0, 0, 0.01, 0, 0, 0])`).
- `tool_offset` is in the TOOL's axes at the target, applied after: tool Z
  points down into the work, so `tool_offset: [0, 0, -10]` is also 10 mm
  above, and `[5, 0, 0]` is 5 mm along the tool's X (like RAPID `RelTool()`).

Picture: target frame on the board, Z up; tool above it, Z down.

          tool  | Z_tool (down)           offset [0, 0, 10]       -> here, 10 mm up
                v                         tool_offset [0, 0, -10] -> here too
       ---------x---------  board         tool_offset [0, 0, 10]  -> 10 mm INTO the board
            target, Z_target up
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robline.errors import SourceMark, TaskFileError, TaskScriptError, UnitError
from robline.geometry import from_si, from_xyz_rpy, to_si
from robline.geometry.units import default_unit

#: joint kind -> the dimension of its values
JOINT_DIMENSIONS = {"revolute": "angle", "prismatic": "length"}
#: largest plausible joint value by kind [rad] / [m]: beyond it, a unit is wrong
MAX_JOINT = {"revolute": 4 * math.pi, "prismatic": 5.0}


@dataclass(frozen=True)
class JointValue:
    """A joint value as written: a bare number (deg for a revolute joint, mm for a prismatic
    one) or a string with its unit ("90 deg", "-50 mm"). The parser checks that it is an angle
    or a length; which one it must be is known only with the robot, so `si` converts it."""

    raw: float | str
    mark: SourceMark

    def si(self, kind: str, joint: str = "") -> float:
        """The value in [rad] for kind "revolute", [m] for "prismatic"; `TaskFileError` at
        this value's position if its unit is of the other kind."""
        what = f"joint {joint!r} ({kind})" if joint else f"a {kind} joint"
        dimension = JOINT_DIMENSIONS[kind]
        try:
            v = to_si(self.raw, dimension)
        except UnitError as exc:
            raise TaskFileError([(self.mark, f"{what}: {exc}")]) from exc
        if abs(v) > MAX_JOINT[kind]:
            raise TaskFileError(
                [
                    (
                        self.mark,
                        (
                            f"{what}: {from_si(v, dimension):g} "
                            f"{default_unit(dimension)} is not a plausible joint value: "
                            "check the unit (files use deg and mm)"
                        ),
                    )
                ]
            )
        return v


@dataclass(frozen=True)
class Offset:
    """A rigid offset: translation [m] and rotation (URDF rpy) [rad]."""

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def is_zero(self) -> bool:
        return not any(self.xyz) and not any(self.rpy)


@dataclass(frozen=True)
class Step:
    """Base of every step: where it was written (for file:line:col messages).

    `mark` is the step's keyword; `marks` maps each key written in the step, as spelt in
    the file (`to`, `part`, `at`, `tool`, `grip`, `speed`, `offset`, ...; the implied key of
    a short form such as `pick: chip1` -> `part`), to the position of its value.
    """

    mark: SourceMark
    marks: dict[str, SourceMark] = field(default_factory=dict, kw_only=True, compare=False)

    def mark_of(self, key: str) -> SourceMark:
        """Where the value of `key` was written (the step itself if the key was not)."""
        return self.marks.get(key, self.mark)


@dataclass(frozen=True)
class Move(Step):
    """A motion to a target frame: `kind` "joint" (PTP, movej) or "line" (LIN, movel).

    `speed` is a fraction of the joint limits for a joint move, a TCF speed
    [m/s] for a line (None: the task's current speed). `configuration` names
    a branch ("elbow=up,...") or None for the one nearest the current joints.
    """

    kind: str
    target: str
    offset: Offset = Offset()
    tool_offset: Offset = Offset()
    tool: str | None = None
    speed: float | None = None
    configuration: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class JointMove(Step):
    """A joint move to given joint values by joint name (missing joints keep theirs; convert
    each with `JointValue.si(kind)`), or to the task's `home` when `home` is True."""

    joints: dict[str, JointValue] = field(default_factory=dict)
    home: bool = False
    speed: float | None = None


@dataclass(frozen=True)
class Pick(Step):
    """Pick `part` with a vacuum tool: move above its grip target by `approach` [m], line down,
    vacuum on, wait `dwell` [s], line up by `retract` [m]."""

    part: str
    tool: str | None = None
    grip: str | None = None  # the part's target to grip (None: its first target)
    approach: float = 0.02
    retract: float = 0.02
    speed: float | None = None  # approach/retract line speed [m/s]
    dwell: float = 0.2


@dataclass(frozen=True)
class Place(Step):
    """Place the held `part` at target `at`: above by `approach` [m], line down, vacuum off,
    wait `dwell` [s], line up by `retract` [m]."""

    part: str
    at: str
    tool: str | None = None
    approach: float = 0.02
    retract: float = 0.02
    speed: float | None = None
    dwell: float = 0.2


@dataclass(frozen=True)
class Wait(Step):
    """Dwell for `seconds` [s]."""

    seconds: float


@dataclass(frozen=True)
class SetSpeed(Step):
    """From here on, joint moves at `joint_scale` of the limits, lines at `line_speed` [m/s]."""

    joint_scale: float | None = None
    line_speed: float | None = None


@dataclass(frozen=True)
class SetTool(Step):
    """From here on, `tool` is the default tool."""

    tool: str


@dataclass(frozen=True)
class Vacuum(Step):
    """Switch a vacuum tool on or off by hand."""

    on: bool
    tool: str | None = None


@dataclass(frozen=True)
class Calibrate(Step):
    """Run a calibration stage; its correction is applied to the database before later steps.
    `target_yield` (a fraction): its design (looks, repeats, speed) is chosen to reach that
    predicted yield at the least robot time (`robline.predict.design`); None: as written."""

    stage: str
    options: dict[str, Any] = field(default_factory=dict)
    target_yield: float | None = None

    @property
    def subject(self) -> str:
        """What the step calibrates (`subject_of` its options)."""
        return subject_of(self.options)


def subject_of(options: Mapping[str, Any]) -> str:
    """What a calibrate step's options say it calibrates: the region of a map, the frame
    of a rigid body, else the tool ("" if none)."""
    return str(options.get("region") or options.get("frame") or options.get("tool") or "")


@dataclass(frozen=True)
class TaskScript:
    """A parsed, schema-checked task: names are resolved by the planner, not here."""

    name: str
    source: str  # the task file
    cell: str | None  # a cell file (relative paths resolved against the task's folder)
    db: str | None  # or an existing database
    tool: str  # default tool
    joint_scale: float  # default fraction of joint limits for joint moves (0, 1]
    line_speed: float  # default TCF speed of straight lines [m/s]
    home: dict[str, JointValue]  # joint values of `home` (`JointValue.si`); empty: the first joints
    steps: tuple[Step, ...]
    mark: SourceMark
    marks: dict[str, SourceMark] = field(
        default_factory=dict
    )  # header key -> position of its value
    description: str = ""
    #: plan a target in a mapped region uncorrected when its map cannot be used there
    #: (another arm branch, a map of another robot): `uncorrected: accept`; else a problem
    accept_uncorrected: bool = False

    def __post_init__(self) -> None:
        if (self.cell is None) == (self.db is None):  # the parser reports this located
            raise TaskScriptError(
                [(self.mark, "a task names exactly one of a cell file and a database")]
            )

    @property
    def asks_design(self) -> bool:
        """Whether a calibrate step asks for a design (`target_yield`)."""
        return any(isinstance(s, Calibrate) and s.target_yield is not None for s in self.steps)


def offset_pose(o: Offset) -> np.ndarray:
    """The 4x4 transform of an offset."""
    return from_xyz_rpy(o.xyz, o.rpy)
