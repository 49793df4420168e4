"""Reading one mapping of a cell file's `simulation:` section: known keys, units, key paths.

`Section` is shared by the parsers of `robline.sim.schema` and `robline.sim.schema_tablet`
(which document the section). Values are read in the file's units (mm, deg; a value may
carry its unit: "0.5 mm", "0.01 rad") and returned in SI ([m], [rad]); every error is a
`SimulationConfigError` naming the key path (`simulation.robot.link_length_sigma`).
"""

from __future__ import annotations

from collections.abc import Mapping, Set
from typing import Any

import numpy as np

from robline.cell.fields import suggest
from robline.errors import SimulationConfigError, UnitError, excerpt
from robline.geometry import DEG, MM, from_xyz_rpy, to_si
from robline.geometry.units import is_finite_number

#: the largest magnitude accepted for an error-model value [SI], to catch a wrong unit
MAX_LENGTH, MAX_ANGLE = 20 * MM, 10 * DEG

#: the dimension ("length" | "angle") of each key read with `Section.quantity` by default
DIMENSIONS = {
    "joint_offset_sigma": "angle",
    "prismatic_offset_sigma": "length",
    "link_length_sigma": "length",
    "axis_tilt_sigma": "angle",
    "repeatability": "length",
    "repeatability_angle": "angle",
    "xy_max": "length",
    "z_max": "length",
    "angle_max": "angle",
    "tilt_max": "angle",
    "contact_tolerance": "length",
    "max_tilt": "angle",
    "capture_radius": "length",
    "drop_tolerance": "length",
    "collision_margin": "length",
    "dot_radius": "length",
    "depth_of_field": "length",
    "view_depth": "length",
}


class Section:
    """One mapping of the section being read (`value`, None read as empty), at the key path
    `path` of the cell file `source`; every error names the key path."""

    def __init__(self, value: Any, path: str, source: str) -> None:
        if value is None:
            value = {}
        if not isinstance(value, Mapping):
            raise SimulationConfigError(f"must be a mapping, found {value!r}", path, source)
        self.value: Mapping[str, Any] = value
        self.path, self.source = path, source

    def fail(self, key: str, message: str) -> SimulationConfigError:
        """The error for `key` of this mapping (to raise)."""
        return SimulationConfigError(message, f"{self.path}.{key}", self.source)

    def check_keys(self, allowed: Set[str], names: Set[str] = frozenset()) -> None:
        """Every key is one of `allowed` or of `names` (the cell's names an entry may use)."""
        for key in self.value:
            if key not in allowed and key not in names:
                raise self.fail(
                    str(key),
                    f"unknown key{suggest(str(key), set(allowed) | set(names))}; "
                    f"allowed: {', '.join(sorted(set(allowed) | set(names)))}",
                )

    def quantity(
        self, key: str, default: float, dimension: str | None = None, signed: bool = False
    ) -> float:
        """The value of `key` in SI ([m] or [rad]; `dimension` default: `DIMENSIONS`), or
        `default` when it is absent; magnitudes beyond MAX_LENGTH / MAX_ANGLE betray a
        wrong unit."""
        v = self.optional_quantity(key, dimension, signed)
        return default if v is None else v

    def optional_quantity(
        self, key: str, dimension: str | None = None, signed: bool = False
    ) -> float | None:
        """`quantity` without a default: None when `key` is absent."""
        if key not in self.value:
            return None
        dimension = dimension or DIMENSIONS[key]
        try:
            v = to_si(self.value[key], dimension)
        except UnitError as exc:
            raise self.fail(key, str(exc)) from exc
        if v < 0 and not signed:
            raise self.fail(key, f"must not be negative, found {self.value[key]!r}")
        limit = MAX_LENGTH if dimension == "length" else MAX_ANGLE
        if abs(v) > limit:
            unit, scale = ("mm", MM) if dimension == "length" else ("deg", DEG)
            raise self.fail(
                key,
                f"{v / scale:g} {unit} is not plausible for an error (at most "
                f"{limit / scale:g} {unit}): check the unit (files use mm and deg)",
            )
        return v

    def number(self, key: str, default: float, low: float, high: float) -> float:
        """A plain number (no unit) within [low, high], or `default` when absent."""
        if key not in self.value:
            return default
        v = self.value[key]
        if not is_finite_number(v):
            raise self.fail(key, f"must be a number, found {excerpt(v)}")
        if not low <= v <= high:
            raise self.fail(key, f"must lie within [{low:g}, {high:g}], found {excerpt(v)}")
        return float(v)

    def sub(self, key: str) -> Section:
        """The mapping under `key` (empty if absent)."""
        return Section(self.value.get(key), f"{self.path}.{key}", self.source)

    def deviation(self, key: str, planar: bool, height: bool = False) -> np.ndarray:
        """An explicit deviation `{xyz: [mm], rpy: [deg]}` as Δ (4x4, [m]); `planar`: only
        x, y (and z with `height`: a board on the table) and the angle about Z may be
        non-zero."""
        s = self.sub(key)
        s.check_keys({"xyz", "rpy"})
        xyz = s.vector("xyz", "length")
        rpy = s.vector("rpy", "angle")
        if planar and ((xyz[2] != 0.0 and not height) or rpy[0] != 0.0 or rpy[1] != 0.0):
            raise s.fail(
                "xyz" if xyz[2] != 0.0 and not height else "rpy",
                "parts stay on their board and boards on the table: only x, y"
                + (", z" if height else "")
                + " and the angle about Z may deviate (roll and pitch must be 0)",
            )
        return from_xyz_rpy(xyz, rpy)

    def vector(self, key: str, dimension: str) -> list[float]:
        """A list of 3 values of `dimension` in SI (default [0, 0, 0])."""
        raw = self.value.get(key, [0, 0, 0])
        if not isinstance(raw, (list, tuple)) or len(raw) != 3:
            raise self.fail(key, f"must be a list of 3 values, found {raw!r}")
        out = []
        for i, item in enumerate(raw):
            try:
                out.append(to_si(item, dimension))
            except UnitError as exc:
                raise self.fail(f"{key}[{i}]", str(exc)) from exc
        return out
