"""Units of the files people write (millimetres, degrees) and SI inside.

Cell and task files give lengths in millimetres and angles in degrees. A value
may also carry its unit as a string, e.g. ``"1 in"``, ``"0.5 rad"``, ``"25.4 mm"``;
a unit of the wrong kind (``"3 deg"`` for a length) is an error. Only loaders
call these functions: everything past them is in [m], [rad], [s].
"""

from __future__ import annotations

import math
import re

from robline.errors import UnitError, excerpt

MM = 1e-3  #: one millimetre [m]
DEG = math.pi / 180.0  #: one degree [rad]

#: dimension -> unit name -> factor to SI. The first unit is the file default.
UNITS: dict[str, dict[str, float]] = {
    "length": {"mm": MM, "m": 1.0, "cm": 1e-2, "um": 1e-6, "in": 0.0254},
    "angle": {"deg": DEG, "rad": 1.0},
    "velocity": {"mm/s": MM, "m/s": 1.0},
    "acceleration": {"mm/s^2": MM, "m/s^2": 1.0},
    "jerk": {"mm/s^3": MM, "m/s^3": 1.0},
    "angular_velocity": {"deg/s": DEG, "rad/s": 1.0},
    "angular_acceleration": {"deg/s^2": DEG, "rad/s^2": 1.0},
    "angular_jerk": {"deg/s^3": DEG, "rad/s^3": 1.0},
    "pixels": {"px": 1.0},
    "time": {"s": 1.0, "ms": 1e-3},
    "number": {"": 1.0},
}

_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([A-Za-z/^0-9]+)?\s*$")


def is_finite_number(value: object) -> bool:
    """A real number (not a bool) that a float holds, finite (an integer past any float is
    not)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False


def default_unit(dimension: str) -> str:
    """The unit a bare number has in a file for `dimension` (mm, deg, ...)."""
    return next(iter(UNITS[dimension]))


def to_si(value: object, dimension: str) -> float:
    """A file value (bare number in the default unit, or ``"<number> <unit>"``) in SI."""
    table = UNITS[dimension]
    if isinstance(value, bool):
        raise UnitError(
            f"expected a {dimension} in {default_unit(dimension)}, found {excerpt(value)}"
        )
    if isinstance(value, (int, float)):
        try:
            number = float(value)
        except OverflowError:  # an integer past any float
            raise UnitError(
                f"expected a {dimension} in {default_unit(dimension)}, found an integer too "
                f"large for any ({int(value).bit_length()} bits)"
            ) from None
        if not math.isfinite(number):
            raise UnitError(f"expected a finite {dimension}, found {excerpt(value)}")
        return number * table[default_unit(dimension)]
    if isinstance(value, str):
        m = _QUANTITY.match(value)
        if not m:
            raise UnitError(
                f"expected a {dimension} such as 12.5 or '12.5 {default_unit(dimension)}', "
                f"found {excerpt(value)}"
            )
        number, unit = float(m.group(1)), m.group(2) or default_unit(dimension)  # inf if huge
        if unit not in table:
            kinds = [d for d, t in UNITS.items() if unit in t]
            why = f"'{unit}' is a unit of {kinds[0]}" if kinds else f"unknown unit '{unit}'"
            raise UnitError(
                f"{why}, but a {dimension} is expected (use one of: {', '.join(table)})"
            )
        if not math.isfinite(number):
            raise UnitError(f"expected a finite {dimension}, found {excerpt(value)}")
        return number * table[unit]
    raise UnitError(f"expected a {dimension} in {default_unit(dimension)}, found {excerpt(value)}")


def from_si(value: float, dimension: str) -> float:
    """An SI value in the file's default unit for `dimension`."""
    return value / UNITS[dimension][default_unit(dimension)]
