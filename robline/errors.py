"""The robline error tree: every error a user can cause derives from `RoblineError`.

All of robline's exception classes live here, in the order of the packages that raise
them (docs/architecture.md). Each carries its context as attributes (file and position,
frame, stage, how far out), so that the CLI prints one clear line and tools read fields;
an error raised while handling another keeps it as its cause (`raise ... from exc`).
This module imports nothing of robline.

    RoblineError
    ├── UnitError (also ValueError)               a value with no number or a wrong unit
    ├── CellFileError                             file:line:col of a cell file
    │   └── SimulationConfigError                 its `simulation:` section
    ├── TaskFileError                             file:line:col of a task script (all of them)
    │   └── TaskScriptError (also ValueError)     a TaskScript built inconsistently
    ├── DatabaseError
    │   ├── ConflictError                         a write from a stale revision, what changed
    │   ├── FrameNotFoundError
    │   └── RevisionNotFoundError
    ├── RobotModelError
    ├── CollisionModelError
    │   └── MeshError
    ├── IKError
    │   ├── IKInputError (also ValueError)
    │   ├── UnreachableError                      how far off [m], [rad]
    │   ├── ConfigurationError                    the branch asked for, those that exist
    │   └── JointLimitError                       which joint, by how much
    ├── LocalMapError
    ├── PlanError                                 file:line:col of the step
    ├── TrajectoryError                           where along the line, which joint
    ├── CameraError
    │   ├── DotNotFoundError
    │   ├── MultipleDotsError
    │   └── DotAtBorderError
    ├── TabletError
    │   └── StylusOutOfRangeError
    ├── ControllerError
    ├── CalibrationError                          the stage, the gate and by how much
    └── ExportError                               file:line:col of the step, the language
"""

from __future__ import annotations

import re
from dataclasses import dataclass

#: the most of a user's value an error message quotes [characters]
EXCERPT = 60


def excerpt(value: object, limit: int = EXCERPT) -> str:
    """`repr(value)` for a message, cut to `limit` characters with its length said (a
    message quotes a short excerpt of a value, never a whole file or a huge number)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 200:
        return f"an integer of {value.bit_length()} bits"
    if isinstance(value, str) and len(value) > limit:
        return f"{value[: limit - 5]!r}... ({len(value)} characters)"
    try:
        text = repr(value)
    except ValueError:  # an integer past Python's digit limit
        return f"a value of type {type(value).__name__}"
    if len(text) <= limit:
        return text
    return f"{text[: limit - 1]}... ({len(text)} characters)"


def path_excerpt(path: object, limit: int = EXCERPT) -> str:
    """A path for a message, its end kept (the file's name) when it is long: '...tail'."""
    text = str(path)
    if len(text) <= limit:
        return text
    return f"...{text[-(limit - 3) :]} ({len(text)} characters)"


#: a quoted value in a message ('...' or "...", as repr quotes): after a space or bracket, to
#: a quote not followed by a letter
_QUOTED = re.compile(
    r"(?<![\w])(?:'([^'\n]{N,})'|\"([^\"\n]{N,})\")(?![A-Za-z])".replace("N", str(EXCERPT + 1))
)


def shortened(message: str) -> str:
    """`message` with every quoted value longer than `EXCERPT` cut (a name or value a user
    wrote, quoted by a check that did not cut it), and on one line."""
    text = " ".join(message.splitlines()) if "\n" in message else message

    def cut(m: re.Match[str]) -> str:
        inner, q = (m.group(1), "'") if m.group(1) is not None else (m.group(2), '"')
        return f"{q}{inner[: EXCERPT - 3]}...{q} ({len(inner)} characters)"

    return _QUOTED.sub(cut, text)


class RoblineError(Exception):
    """Base of every error robline raises for a user's mistake or an impossible request."""


@dataclass(frozen=True)
class SourceMark:
    """A position in a user's file: 1-based line and column."""

    file: str
    line: int
    col: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"


# --- values and files -------------------------------------------------------------------


class UnitError(RoblineError, ValueError):
    """A value has no number, an unknown unit, or a unit of the wrong dimension."""


class CellFileError(RoblineError):
    """A cell file is malformed: one line `file:line:col: message`."""

    def __init__(self, message: str, mark: SourceMark | None = None) -> None:
        message = shortened(message)
        self.message = message
        self.mark = mark
        super().__init__(f"{mark}: {message}" if mark is not None else message)


class SimulationConfigError(CellFileError):
    """The `simulation:` section is malformed; `key_path` names the key ("simulation.robot.x")."""

    def __init__(
        self, message: str, key_path: str = "", source: str = "", mark: SourceMark | None = None
    ) -> None:
        self.bare, self.key_path, self.source = message, key_path, source
        super().__init__(f"{key_path}: {message}" if key_path else message, mark)
        if mark is None and source:
            self.args = (f"{source}: {self.message}",)

    def located(self, mark: SourceMark) -> SimulationConfigError:
        """The same error at `mark`: printed as file:line:col: message."""
        return SimulationConfigError(self.bare, self.key_path, self.source, mark)


class TaskFileError(RoblineError):
    """A task script is malformed: every problem found, as `errors` = [(mark, message)]
    sorted by position; str() is one line `file:line:col: message` per problem."""

    def __init__(self, errors: list[tuple[SourceMark, str]]) -> None:
        seen: set[tuple[str, int, int]] = set()
        kept = []
        for mark, message in errors:  # the first problem found at a position explains it
            key = (mark.file, mark.line, mark.col)
            if key not in seen:
                seen.add(key)
                kept.append((mark, shortened(message)))
        self.errors = sorted(kept, key=lambda e: (e[0].file, e[0].line, e[0].col))
        super().__init__("\n".join(f"{mark}: {message}" for mark, message in self.errors))


class TaskScriptError(TaskFileError, ValueError):
    """A `TaskScript` built with inconsistent fields (a ValueError too, as it used to be)."""


# --- the cell database ------------------------------------------------------------------


class DatabaseError(RoblineError):
    """The cell database cannot do what was asked (missing file, bad schema, conflict)."""


class ConflictError(DatabaseError):
    """A write computed from revision `base` would undo a later change of the same frames:
    `changed` = [(revision, source, reason, frame)] of those changes."""

    def __init__(self, message: str, base: int, changed: list[tuple[int, str, str, str]]) -> None:
        super().__init__(message)
        self.base, self.changed = base, changed


class FrameNotFoundError(DatabaseError):
    """A frame name does not exist in the database (or in a robot model)."""

    def __init__(self, name: str, where: str = "the cell database", hint: str = "") -> None:
        self.name = name
        self.where = where
        msg = f"no frame named {name!r} in {where}"
        super().__init__(f"{msg}; {hint}" if hint else msg)


class RevisionNotFoundError(DatabaseError):
    """A revision number does not exist."""

    def __init__(self, revision: int, head: int) -> None:
        self.revision = revision
        self.head = head
        super().__init__(f"no revision {revision}: revisions run from 1 to {head}")


# --- the robot --------------------------------------------------------------------------


class RobotModelError(RoblineError):
    """A robot model cannot be loaded or does not have the expected structure."""


class CollisionModelError(RoblineError):
    """The collision model cannot be built or queried: a bad shape, a missing mesh,
    an unknown object name."""


class MeshError(CollisionModelError):
    """A mesh file is missing, cannot be read, or holds no triangles."""


class IKError(RoblineError):
    """Inverse kinematics found no valid configuration."""


class IKInputError(IKError, ValueError):
    """Malformed input to an IK solver: not a 4x4 pose, a bad solver parameter or kind
    (a ValueError too, for callers that catch that)."""


class UnreachableError(IKError):
    """The pose lies outside the workspace: `distance` says how far [m], `angle` [rad]."""

    def __init__(self, message: str, distance: float = 0.0, angle: float = 0.0) -> None:
        self.distance = distance
        self.angle = angle
        super().__init__(message)


class ConfigurationError(IKError):
    """The requested branch does not exist for this pose or robot, or the solver cannot
    select branches: `configuration` is the branch asked for and `available` lists the
    branches that exist, when known (`robline.robot.ik.Configuration` values; typed
    `object` here so that this module imports nothing of robline)."""

    def __init__(
        self, message: str, configuration: object | None = None, available: tuple[object, ...] = ()
    ) -> None:
        self.configuration = configuration
        self.available = available
        super().__init__(message)


class JointLimitError(IKError):
    """Solutions exist but none respects the joint limits: `violation` is the smallest
    excess [rad | m], `joint` the joint's name."""

    def __init__(self, message: str, violation: float, joint: str) -> None:
        self.violation = violation
        self.joint = joint
        super().__init__(message)


# --- planning and motion ----------------------------------------------------------------


class LocalMapError(RoblineError):
    """A local map cannot be fitted (too few readings, a degenerate set) or a stored model
    is malformed; the message says which and what to do."""


class PlanError(RoblineError):
    """A step cannot be planned: `mark` says where in the task file."""

    def __init__(self, message: str, mark: SourceMark | None = None) -> None:
        self.message = message
        self.mark = mark
        super().__init__(f"{mark}: {message}" if mark is not None else message)


class TrajectoryError(RoblineError):
    """A motion cannot be timed or followed: bad input, a Ruckig failure, a line that
    leaves the workspace, flips branch, passes through a singularity or cannot keep the
    TCF on the line or within the joint limits.

    Context, when known: `where` [m] is the distance along a straight line's
    translation (None for joint moves), `u` its path fraction in [0, 1], `joint` the
    joint's name, `result` the Ruckig result code's name.
    """

    def __init__(
        self,
        message: str,
        *,
        where: float | None = None,
        u: float | None = None,
        joint: str | None = None,
        result: str | None = None,
    ) -> None:
        self.where = where
        self.u = u
        self.joint = joint
        self.result = result
        super().__init__(message)


# --- sensors and controllers ------------------------------------------------------------


class CameraError(RoblineError):
    """The camera image or model cannot give a measurement."""


class DotNotFoundError(CameraError):
    """No dot stands out from the background: `contrast` is the brightest blob's contrast
    [grey levels] (0 if none), `noise_sigma` the image noise [grey levels]."""

    def __init__(self, message: str, contrast: float = 0.0, noise_sigma: float = 0.0) -> None:
        self.contrast = contrast
        self.noise_sigma = noise_sigma
        super().__init__(message)


class MultipleDotsError(CameraError):
    """Several blobs of comparable size: `centres_px` lists their rough (x, y) centres [px]
    and `areas_px` their areas [px], largest first."""

    def __init__(
        self, message: str, centres_px: list[tuple[float, float]], areas_px: list[int]
    ) -> None:
        self.centres_px = centres_px
        self.areas_px = areas_px
        super().__init__(message)


class DotAtBorderError(CameraError):
    """The dot (with its measurement margin) is cut by the image border: `centre_px` is its
    rough (x, y) centre [px], `clearance_px` the smallest distance of its blob to the border."""

    def __init__(self, message: str, centre_px: tuple[float, float], clearance_px: int) -> None:
        self.centre_px = centre_px
        self.clearance_px = clearance_px
        super().__init__(message)


class TabletError(RoblineError):
    """The tablet cannot give a reading."""


class StylusOutOfRangeError(TabletError):
    """The stylus is off the active area or too far from the face: `where` says which,
    `distance` [m] by how much (beyond the edge, or above the reading height)."""

    def __init__(self, message: str, where: str = "", distance: float = 0.0) -> None:
        self.where = where
        self.distance = distance
        super().__init__(message)


class ControllerError(RoblineError):
    """The controller could not do what was asked (a fault, a stop, a lost part)."""


# --- calibration ------------------------------------------------------------------------


class CalibrationError(RoblineError):
    """A stage is unknown, its options are wrong, its set-up is degenerate, or a gate
    failed; the message names the stage (and the gate, by how much)."""


# --- programs for controllers ----------------------------------------------------------


class ExportError(RoblineError):
    """A task cannot become a controller's program: a step the language cannot express, a
    target out of the controller's limits, a calibration that has not run. `mark` says
    where in the task file (None: the whole task), `language` which program."""

    def __init__(self, message: str, language: str, mark: SourceMark | None = None) -> None:
        self.message = message
        self.language = language
        self.mark = mark
        super().__init__(f"{mark}: {message}" if mark is not None else message)


__all__ = [
    "CalibrationError",
    "CameraError",
    "CellFileError",
    "CollisionModelError",
    "ConfigurationError",
    "ConflictError",
    "ControllerError",
    "DatabaseError",
    "DotAtBorderError",
    "DotNotFoundError",
    "ExportError",
    "FrameNotFoundError",
    "IKError",
    "IKInputError",
    "JointLimitError",
    "LocalMapError",
    "MeshError",
    "MultipleDotsError",
    "PlanError",
    "RevisionNotFoundError",
    "RoblineError",
    "RobotModelError",
    "SimulationConfigError",
    "SourceMark",
    "StylusOutOfRangeError",
    "TabletError",
    "TaskFileError",
    "TaskScriptError",
    "TrajectoryError",
    "UnitError",
    "UnreachableError",
    "excerpt",
    "path_excerpt",
    "shortened",
]
