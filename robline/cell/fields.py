"""Checked reading of marked YAML mappings: known keys, types, units and plausible ranges.

Every problem becomes a `CellFileError` at the offending key or value, with a
message saying what was expected and what was found.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from robline.cell.yamlio import MarkedList, MarkedMap
from robline.errors import CellFileError, SourceMark, UnitError, excerpt
from robline.geometry import from_si, pose, rotation_defect, rpy_to_matrix, to_si
from robline.geometry.units import default_unit, is_finite_number
from robline.tolerances import ROTATION_TOL

#: plausible translation of a frame in its parent [m]: beyond it, a unit is wrong
MAX_OFFSET = 50.0


def type_name(value: Any) -> str:
    """A user-facing description of a YAML value."""
    if isinstance(value, bool):
        return f"{value} (YAML reads yes/no/on/off as booleans: quote it)"
    if value is None:
        return "nothing (null)"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, str):
        return f"the string {excerpt(value)}"
    return excerpt(value)


def suggest(word: str, options: Iterable[str]) -> str:
    """' (did you mean ...?)' for the nearest option, or ''."""
    near = difflib.get_close_matches(str(word), list(options), n=1, cutoff=0.6)
    return f" (did you mean {near[0]!r}?)" if near else ""


class Fields:
    """One YAML mapping being read: checks keys, converts values, reports positions."""

    def __init__(
        self,
        value: Any,
        mark: SourceMark,
        what: str,
        required: Iterable[str] = (),
        optional: Iterable[str] = (),
    ) -> None:
        if not isinstance(value, MarkedMap):
            raise CellFileError(f"{what} must be a mapping, found {type_name(value)}", mark)
        if not hasattr(value, "mark"):  # a default built in code: it stands where it is asked
            value.mark, value.key_marks, value.value_marks = mark, {}, {}
        self.map, self.what = value, what
        self.required, self.optional = tuple(required), tuple(optional)
        allowed = set(self.required) | set(self.optional)
        for key in value:
            if key not in allowed:
                raise CellFileError(
                    f"unknown key {key!r} in {what}{suggest(key, allowed)}; allowed: "
                    f"{', '.join(sorted(map(str, allowed)))}",
                    value.key_marks[key],
                )
        for key in self.required:
            if key not in value:
                raise CellFileError(f"{what} is missing required key {key!r}", value.mark)

    def __contains__(self, key: str) -> bool:
        return key in self.map

    def mark(self, key: str) -> SourceMark:
        """Where the value of `key` stands (or the mapping, if absent)."""
        return self.map.value_marks.get(key, self.map.mark)

    def raw(self, key: str, default: Any = None) -> Any:
        """The value as parsed, or `default`."""
        return self.map.get(key, default)

    def string(self, key: str, default: str | None = None) -> str | None:
        """A string value."""
        if key not in self.map:
            return default
        v = self.map[key]
        if not isinstance(v, str) or not v.strip():
            raise CellFileError(
                f"{key} must be a non-empty string, found {type_name(v)}", self.mark(key)
            )
        return v

    def choice(self, key: str, options: Iterable[str], default: str | None = None) -> str | None:
        """A string that must be one of `options`."""
        options = tuple(options)
        v = self.string(key, default)
        if v is not None and v not in options:
            raise CellFileError(
                f"{key} must be one of {', '.join(options)}, found {v!r}{suggest(v, options)}",
                self.mark(key),
            )
        return v

    def integer(self, key: str, lo: int, hi: int) -> int:
        """An integer within [lo, hi]."""
        v = self.map.get(key)
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise CellFileError(
                f"{key} must be a whole number from {lo} to {hi}, found {v!r}", self.mark(key)
            )
        return v

    def quantity(
        self,
        key: str,
        dimension: str,
        lo: float | None = None,
        hi: float | None = None,
        default: float | None = None,
    ) -> float:
        """A value with a unit, in SI; `lo`/`hi` (SI) bound its plausible magnitude."""
        if key not in self.map:
            if default is None:
                raise CellFileError(f"{self.what} is missing required key {key!r}", self.map.mark)
            return default
        return quantity(self.map[key], self.mark(key), dimension, f"{key}", lo, hi)

    def vector(
        self, key: str, n: int, dimension: str, lo: float | None = None, hi: float | None = None
    ) -> list[float]:
        """A list of `n` quantities, in SI."""
        return vector(self.map.get(key), self.mark(key), n, dimension, key, lo, hi)


def quantity(
    value: Any,
    mark: SourceMark,
    dimension: str,
    what: str,
    lo: float | None = None,
    hi: float | None = None,
) -> float:
    """One value with a unit in SI, checked to lie in a plausible range [lo, hi] of magnitude.
    With `lo` (a size, a rate, a tolerance: a magnitude) the value must be positive; with
    `hi` alone (an offset) either sign is allowed."""
    try:
        v = to_si(value, dimension)
    except UnitError as exc:
        raise CellFileError(f"{what}: {exc}", mark) from None
    unit = default_unit(dimension)
    if lo is not None and v < 0:
        raise CellFileError(
            f"{what} = {from_si(v, dimension):g} {unit} is negative: it is a magnitude "
            f"(at least {from_si(lo, dimension):g} {unit})",
            mark,
        )
    if (lo is not None and abs(v) < lo) or (hi is not None and abs(v) > hi):
        bounds = " to ".join(f"{from_si(b, dimension):g}" for b in (lo or 0.0, hi or math.inf))
        raise CellFileError(
            f"{what} = {from_si(v, dimension):g} {unit} is not plausible (expected a magnitude "
            f"of {bounds} {unit}): check the unit (files use mm and deg; or write e.g. '0.5 m')",
            mark,
        )
    return v


def vector(
    value: Any,
    mark: SourceMark,
    n: int,
    dimension: str,
    what: str,
    lo: float | None = None,
    hi: float | None = None,
) -> list[float]:
    """A list of `n` quantities in SI."""
    if not isinstance(value, MarkedList) or len(value) != n:
        raise CellFileError(
            f"{what} must be a list of {n} numbers, found {type_name(value)}"
            + (f" of length {len(value)}" if isinstance(value, list) else ""),
            mark,
        )
    return [quantity(v, m, dimension, what, lo, hi) for v, m in zip(value, value.item_marks)]


def read_pose(f: Fields) -> np.ndarray:
    """`xyz` [mm] with `rpy` [deg] (URDF fixed-axis X, Y, Z) or a `rotation` matrix."""
    xyz = f.vector("xyz", 3, "length", hi=MAX_OFFSET) if "xyz" in f else [0.0, 0.0, 0.0]
    if "rpy" in f and "rotation" in f:
        raise CellFileError("give either rpy or rotation, not both", f.mark("rotation"))
    if "rotation" in f:
        rows = f.raw("rotation")
        mark = f.mark("rotation")
        if not isinstance(rows, MarkedList) or len(rows) != 3:
            raise CellFileError("rotation must be a 3x3 matrix: a list of 3 rows", mark)
        R = np.array(
            [vector(r, m, 3, "number", "rotation row") for r, m in zip(rows, rows.item_marks)]
        )
        defect = rotation_defect(R)
        if defect > ROTATION_TOL:
            raise CellFileError(
                f"rotation is not orthonormal with determinant +1 (off by {defect:.3g}; "
                f"tolerance {ROTATION_TOL:g})",
                mark,
            )
        return pose(R, xyz)
    rpy = f.vector("rpy", 3, "angle") if "rpy" in f else [0.0, 0.0, 0.0]
    return pose(rpy_to_matrix(*rpy), xyz)


def plain_problems(value: Any, mark: SourceMark, what: str) -> list[tuple[SourceMark, str]]:
    """What in a verbatim value (a stage's options) is not plain data, each at its position:
    a number that is not finite (.nan, .inf) or past any float, or a value of another kind
    than text, a number, true/false, a list or a mapping (!!binary)."""
    out: list[tuple[SourceMark, str]] = []
    if isinstance(value, MarkedMap):
        for k, x in value.items():
            out += plain_problems(x, value.value_marks.get(k, mark), f"{what}.{k}")
    elif isinstance(value, MarkedList):
        for i, (x, m) in enumerate(zip(value, value.item_marks)):
            out += plain_problems(x, m, f"{what}[{i}]")
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        if not is_finite_number(value):
            out.append((mark, f"{what}: expected a finite number, found {excerpt(value)}"))
    elif value is not None and not isinstance(value, (str, bool)):
        out.append((mark, f"{what}: expected text, a number or true/false, found {excerpt(value)}"))
    return out


def plain(value: Any) -> Any:
    """A marked YAML tree as plain dicts and lists (for verbatim sections)."""
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [plain(v) for v in value]
    return value
