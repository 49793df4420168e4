"""Reading the values of a task script: names, offsets, speeds, times, branches, joints.

Each reader takes a YAML value and its `SourceMark` and returns it in SI, or
raises `TaskFileError` with one located message. `Problems` collects those
errors, so that one bad value does not stop the checking of the next ones.
Files use mm, deg and s; a value may carry its unit as a string ("10 mm",
"0.5 in", "500 ms", "20 mm/s"); a joint scale is a percent string ("30%").
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable
from typing import Any, TypeVar

from robline.cell.fields import suggest, type_name
from robline.cell.yamlio import MarkedList, MarkedMap
from robline.errors import SourceMark, TaskFileError, UnitError
from robline.geometry import DEG, MM, from_si, to_si
from robline.geometry.units import default_unit
from robline.task.steps import MAX_JOINT, JointValue, Offset

T = TypeVar("T")

#: a bare-number offset whose nonzero components are all below this [mm | deg] is ambiguous
MISREAD_BELOW = 0.5
MAX_OFFSET = 2.0  #: largest plausible offset translation [m]
MAX_OFFSET_ANGLE = 360 * DEG  #: largest plausible offset rotation per axis [rad]
LINE_SPEED = (0.1 * MM, 2.0)  #: plausible TCF speed of a straight line [m/s]
MAX_DISTANCE = 0.5  #: largest plausible approach / retract distance [m]
WAIT = (1e-3, 600.0)  #: plausible wait [s]
MAX_DWELL = 60.0  #: largest plausible vacuum dwell [s]
#: solution branches a move may ask for (see robline.robot.ik.Configuration)
CONFIGURATION = {
    "shoulder": ("left", "right"),
    "elbow": ("up", "down", "left", "right"),
    "wrist": ("flip", "noflip"),
}
_EXAMPLE = {"length": "'0.5 m'", "angle": "'0.1 rad'", "time": "'500 ms'", "velocity": "'0.1 m/s'"}
_PERCENT = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+))\s*%\s*$")


def bad(mark: SourceMark, message: str) -> TaskFileError:
    """One located problem."""
    return TaskFileError([(mark, message)])


class Problems:
    """The errors found so far in one task file."""

    def __init__(self) -> None:
        self.errors: list[tuple[SourceMark, str]] = []

    def __bool__(self) -> bool:
        return bool(self.errors)

    def add(self, mark: SourceMark, message: str) -> None:
        self.errors.append((mark, message))

    def attempt(self, read: Callable[..., T], *args: Any) -> T | None:
        """`read(*args)`, or None with its error recorded."""
        try:
            return read(*args)
        except TaskFileError as exc:
            self.errors.extend(exc.errors)
            return None

    def keys(
        self,
        value: MarkedMap,
        what: str,
        allowed: Iterable[str],
        required: Iterable[str] = (),
        hints: dict[str, str] | None = None,
    ) -> bool:
        """Record every unknown key (with the nearest allowed one) and every missing required
        key of a mapping; True if there was none."""
        allowed = tuple(allowed)
        ok, meant = True, set()
        for key in value:
            if key in allowed:
                continue
            ok = False
            hint = (hints or {}).get(str(key).lower())
            near = f" (did you mean {hint!r}?)" if hint in allowed else suggest(key, allowed)
            meant.add(near.partition("'")[2].rpartition("'")[0])
            self.add(
                value.key_marks[key],
                f"unknown key {key!r} in {what}{near}; allowed: {', '.join(allowed)}",
            )
        for key in required:
            if key not in value:
                ok = False
                if key not in meant:  # a misspelt required key is reported once
                    self.add(value.mark, f"{what} is missing required key {key!r}")
        return ok


def text(value: Any, mark: SourceMark, what: str) -> str:
    """A non-empty string (a task's name, a description)."""
    if not isinstance(value, str) or not value.strip():
        raise bad(mark, f"{what} must be a text, found {type_name(value)}")
    return value


def name(value: Any, mark: SourceMark, what: str) -> str:
    """A frame, tool, part or stage name: `a1`, or a path `a_region/a1`."""
    if not isinstance(value, str) or not value.strip():
        raise bad(
            mark,
            f"{what} must be a name, found {type_name(value)}"
            + (
                " (quote a name that looks like a number)"
                if isinstance(value, (int, float)) and not isinstance(value, bool)
                else ""
            ),
        )
    if any(not part or part != part.strip() for part in value.split("/")):
        raise bad(
            mark,
            f"{what} {value!r} is not a valid name: no spaces around a name, and "
            "a path is written NAME/NAME",
        )
    return value


def file_path(value: Any, mark: SourceMark, what: str) -> str:
    """A file path: a non-empty string (absolute, or relative to the task file's folder)."""
    if not isinstance(value, str) or not value.strip():
        raise bad(mark, f"{what} must be a file path, found {type_name(value)}")
    return value.strip()


def quantity(
    value: Any,
    mark: SourceMark,
    dimension: str,
    what: str,
    lo: float | None = None,
    hi: float | None = None,
) -> float:
    """A value with a unit, in SI, whose magnitude (if nonzero) lies in [lo, hi] [SI]."""
    try:
        si = to_si(value, dimension)
    except UnitError as exc:
        raise bad(mark, f"{what}: {exc}") from exc
    if si and ((lo is not None and abs(si) < lo) or (hi is not None and abs(si) > hi)):
        unit = default_unit(dimension)
        bounds = " to ".join(f"{from_si(b, dimension):g}" for b in (lo or 0.0, hi or math.inf))
        raise bad(
            mark,
            f"{what} = {from_si(si, dimension):g} {unit} is not plausible (expected "
            f"{bounds} {unit}): check the unit (a bare number is in {unit}; or write the "
            f"unit, e.g. {_EXAMPLE.get(dimension, repr('1 ' + unit))})",
        )
    return si


def positive(
    value: Any, mark: SourceMark, dimension: str, what: str, lo: float | None, hi: float
) -> float:
    """A quantity > 0 (or >= 0 when `lo` is None) of plausible magnitude."""
    v = quantity(value, mark, dimension, what, lo, hi)
    if v < 0 or (lo is not None and v == 0):
        raise bad(
            mark,
            f"{what} must be {'positive' if lo is not None else 'zero or more'}, found {value!r}",
        )
    return v


def percent(value: Any, mark: SourceMark, what: str) -> float:
    """A percent string of the joint limits ("30%") as a fraction in (0, 1]."""
    m = _PERCENT.match(value) if isinstance(value, str) else None
    if m is None:
        raise bad(
            mark, f"{what} is a percent of the joint limits such as '30%', found {type_name(value)}"
        )
    fraction = float(m.group(1)) / 100.0
    if not 0.0 < fraction <= 1.0:
        raise bad(mark, f"{what} must be more than 0% and at most 100%, found {value!r}")
    return fraction


#: the predicted yields a designed calibration may aim at (`target_yield`) [-]
TARGET_YIELD = (0.5, 0.99999)


def target_yield(value: Any, mark: SourceMark, what: str) -> float:
    """A predicted yield to design a calibration for: '99.5%' (or 0.995) as a fraction."""
    m = _PERCENT.match(value) if isinstance(value, str) else None
    if m is not None:
        fraction = float(m.group(1)) / 100.0
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        fraction = float(value)
    else:
        raise bad(mark, f"{what} is a yield such as '99.5%', found {type_name(value)}")
    lo, hi = TARGET_YIELD
    if not lo <= fraction <= hi:
        raise bad(
            mark,
            f"{what} must lie in [{100 * lo:g}%, {100 * hi:g}%] (a yield, not a percent of "
            f"anything else), found {value!r}",
        )
    return fraction


def line_speed(value: Any, mark: SourceMark, what: str) -> float:
    """A TCF speed [m/s]: a bare number in mm/s, or '20 mm/s'."""
    if isinstance(value, str) and _PERCENT.match(value):
        raise bad(
            mark, f"{what} of a straight line is a TCF speed such as '20 mm/s', not a percent"
        )
    return positive(value, mark, "velocity", what, *LINE_SPEED)


def speeds(
    value: Any, mark: SourceMark, what: str, problems: Problems
) -> tuple[float | None, float | None, dict[str, SourceMark]]:
    """`30%` (joint scale), `'20 mm/s'` (line speed) or `{joint: 30%, line: 20 mm/s}`:
    (joint scale, line speed [m/s], marks of the values)."""
    if isinstance(value, MarkedMap):
        problems.keys(value, what, ("joint", "line"))
        if not value:
            problems.add(mark, f"{what} sets nothing: give joint (a percent) and/or line (mm/s)")
        joint = (
            problems.attempt(percent, value["joint"], value.value_marks["joint"], f"{what}.joint")
            if "joint" in value
            else None
        )
        line = (
            problems.attempt(line_speed, value["line"], value.value_marks["line"], f"{what}.line")
            if "line" in value
            else None
        )
        return joint, line, {k: value.value_marks[k] for k in value if k in ("joint", "line")}
    if isinstance(value, str) and _PERCENT.match(value):
        return problems.attempt(percent, value, mark, what), None, {"joint": mark}
    if isinstance(value, str) and "/" in value:
        return None, problems.attempt(line_speed, value, mark, f"{what} (line)"), {"line": mark}
    problems.add(
        mark,
        f"{what} must be a percent of the joint limits ('30%'), a line speed "
        f"with its unit ('20 mm/s') or {{joint: 30%, line: 20 mm/s}}, found {type_name(value)}",
    )
    return None, None, {}


def _bare(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _triple(
    value: Any, mark: SourceMark, dimension: str, what: str, hi: float
) -> tuple[float, float, float]:
    """Three components of an offset, with the misreading check."""
    if not isinstance(value, MarkedList) or len(value) != 3:
        raise bad(
            mark,
            f"{what} must be a list of 3 values [x, y, z], found {type_name(value)}"
            + (f" of length {len(value)}" if isinstance(value, list) else ""),
        )
    si = [quantity(v, m, dimension, what, None, hi) for v, m in zip(value, value.item_marks)]
    nonzero = [v for v, s in zip(value, si) if s != 0.0]
    if nonzero and all(_bare(v) and abs(v) < MISREAD_BELOW for v in nonzero):
        big, unit, small = (
            ("metres", "mm", 1000.0) if dimension == "length" else ("radians", "deg", 1 / DEG)
        )
        scaled = ", ".join(f"{v * small:.6g}" if _bare(v) and v else "0" for v in value)
        tiny = ", ".join(f"'{v:g} {unit}'" if v else "0" for v in value)
        raise bad(
            mark,
            f"{what} [{', '.join(f'{v:g}' for v in value)}] is read in {unit}: did you "
            f"mean {big}? write [{scaled}] ({unit}), or [{tiny}] if you mean so little",
        )
    return si[0], si[1], si[2]


def offset(value: Any, mark: SourceMark, what: str) -> Offset:
    """`[x, y, z]` [mm] or `{xyz: [mm], rpy: [deg]}` as an `Offset` in SI."""
    if isinstance(value, MarkedMap):
        problems = Problems()
        problems.keys(value, what, ("xyz", "rpy"))
        xyz = (
            problems.attempt(
                _triple, value["xyz"], value.value_marks["xyz"], "length", f"{what}.xyz", MAX_OFFSET
            )
            if "xyz" in value
            else (0.0, 0.0, 0.0)
        )
        rpy = (
            problems.attempt(
                _triple,
                value["rpy"],
                value.value_marks["rpy"],
                "angle",
                f"{what}.rpy",
                MAX_OFFSET_ANGLE,
            )
            if "rpy" in value
            else (0.0, 0.0, 0.0)
        )
        if problems or xyz is None or rpy is None:
            raise TaskFileError(problems.errors)
        return Offset(xyz, rpy)
    if isinstance(value, MarkedList):
        return Offset(_triple(value, mark, "length", what, MAX_OFFSET))
    if _bare(value) or isinstance(value, str):
        z, said = (f"{value:g}", f"{value:g} mm") if _bare(value) else (repr(value), value)
        raise bad(
            mark,
            f"{what} is a vector, not one number: write [0, 0, {z}] for {said} along Z "
            f"(or {{xyz: [x, y, z], rpy: [roll, pitch, yaw]}})",
        )
    raise bad(
        mark,
        f"{what} must be [x, y, z] (mm) or {{xyz: [...], rpy: [...]}}, found {type_name(value)}",
    )


def duration(value: Any, mark: SourceMark, what: str, lo: float | None, hi: float) -> float:
    """A time [s]: bare seconds or '500 ms'."""
    return positive(value, mark, "time", what, lo, hi)


def distance(value: Any, mark: SourceMark, what: str) -> float:
    """An approach or retract distance [m] >= 0, with the misreading check."""
    if _bare(value) and 0 < abs(value) < MISREAD_BELOW:
        raise bad(
            mark,
            f"{what} {value:g} is read in mm: did you mean metres? write "
            f"{value * 1000:.6g}, or '{value:g} mm' if you mean so little",
        )
    return positive(value, mark, "length", what, None, MAX_DISTANCE)


def configuration(value: Any, mark: SourceMark, what: str = "configuration") -> dict[str, str]:
    """A solution branch: "elbow=up,wrist=noflip" or {elbow: up, wrist: noflip}."""
    items: list[tuple[Any, Any]] = []
    if isinstance(value, MarkedMap):
        items = list(value.items())
    elif isinstance(value, str) and value.strip():
        for part in re.split(r"[,\s]+", value.strip()):
            key, eq, val = part.partition("=")
            if not eq:
                raise bad(
                    mark, f"{what}: {part!r} is not NAME=VALUE (e.g. 'elbow=up,wrist=noflip')"
                )
            items.append((key, val))
    else:
        raise bad(
            mark,
            f"{what} must be 'elbow=up,wrist=noflip' or {{elbow: up, wrist: noflip}}, "
            f"found {type_name(value)}",
        )
    out: dict[str, str] = {}
    for key, val in items:
        where = value.value_marks[key] if isinstance(value, MarkedMap) else mark
        if key not in CONFIGURATION:
            where = value.key_marks[key] if isinstance(value, MarkedMap) else mark
            raise bad(
                where,
                f"{what}: unknown branch name {key!r}{suggest(key, CONFIGURATION)}; "
                f"allowed: {', '.join(CONFIGURATION)}",
            )
        if key in out:
            raise bad(where, f"{what}: {key} is given twice")
        if val not in CONFIGURATION[key]:
            raise bad(
                where,
                f"{what}: {key} must be one of {', '.join(CONFIGURATION[key])}, "
                f"found {type_name(val)}{suggest(val, CONFIGURATION[key])}",
            )
        out[key] = val
    return out


def joint_value(value: Any, mark: SourceMark, what: str) -> JointValue:
    """A joint value: an angle (deg) for a revolute joint or a length (mm) for a prismatic one."""
    if _bare(value):  # deg or mm: the robot says which (JointValue.si checks the range then)
        quantity(value, mark, "number", what)
        return JointValue(float(value), mark)
    for dimension, hi in zip(("angle", "length"), (MAX_JOINT["revolute"], MAX_JOINT["prismatic"])):
        try:
            to_si(value, dimension)
        except UnitError:
            continue
        quantity(value, mark, dimension, what, None, hi)
        return JointValue(value, mark)
    raise bad(
        mark,
        f"{what} must be a joint value: deg for a revolute joint, mm for a prismatic "
        f"one (e.g. 90, '1.5 rad', '-50 mm'), found {type_name(value)}",
    )


def joint_values(
    value: Any, mark: SourceMark, what: str, problems: Problems, skip: Iterable[str] = ()
) -> dict[str, JointValue]:
    """A mapping of joint names to joint values (keys in `skip` are options, not joints)."""
    if not isinstance(value, MarkedMap):
        problems.add(
            mark,
            f"{what} must map joint names to values, e.g. {{shoulder: 0, elbow: 90}}, "
            f"found {type_name(value)}",
        )
        return {}
    out: dict[str, JointValue] = {}
    for key in value:
        if key in skip:
            continue
        if not isinstance(key, str) or not key:
            problems.add(
                value.key_marks[key], f"{what}: a joint name must be a name, found {key!r}"
            )
            continue
        got = problems.attempt(joint_value, value[key], value.value_marks[key], f"{what}.{key}")
        if got is not None:
            out[key] = got
    if not out and not problems:
        problems.add(mark, f"{what} names no joint")
    return out
