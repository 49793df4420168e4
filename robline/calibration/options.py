"""Reading a calibration step's options: names, counts, lengths and angles with units, gates.

A `calibrate` step keeps its options verbatim (`robline.task.parser`); each stage reads
them here with the file conventions (bare lengths in mm, angles in deg, or strings with
units such as "0.5 in"). Unknown options are errors that name the stage and suggest the
nearest known name. Values come back in SI [m], [rad].
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from robline.cell.fields import suggest, type_name
from robline.errors import CalibrationError, UnitError
from robline.geometry.units import to_si


@dataclass(frozen=True)
class Gates:
    """Acceptance gates [m], [rad]: largest population standard deviation of the repeats
    (`std_xy` of x and of y, `std_theta`), largest change from the database's value
    (`change_xy` of the origin in the plane, `change_theta`), largest consistency
    residual (`residual`, RMS of the fit's readings), largest standard uncertainty of the
    fit (`fit_std_xy`, `fit_std_theta`; None: `FIT_STD_FACTOR` times the scatter's limit:
    on an uncompensated robot the fit's uncertainty is several times the scatter, from the
    robot's error changing over the set-up). `std_unchecked`: the user accepted a run with
    one repeat, whose scatter cannot be checked (the revision records it)."""

    std_xy: float
    std_theta: float
    change_xy: float
    change_theta: float
    residual: float
    fit_std_xy: float | None = None
    fit_std_theta: float | None = None
    std_unchecked: bool = False

    @property
    def fit_limits(self) -> tuple[float, float]:
        """The fit's uncertainty limits (x, y; theta) [m], [rad]."""
        xy = FIT_STD_FACTOR * self.std_xy if self.fit_std_xy is None else self.fit_std_xy
        th = FIT_STD_FACTOR * self.std_theta if self.fit_std_theta is None else self.fit_std_theta
        return xy, th


#: the fit's uncertainty limit by default, times the repeats' scatter limit (the SCARA's
#: camera TCF on its default seed: fit 0.020 mm, 0.30 deg against a scatter of 0.006 mm,
#: 0.063 deg: the robot's error over the turns, not noise)
FIT_STD_FACTOR = 5.0


class StageOptions:
    """The options of one calibrate step for `stage`; `used` tracks what was read."""

    def __init__(self, stage: str, options: Mapping[str, Any], known: tuple[str, ...]) -> None:
        self.stage = stage
        self.raw = dict(options)
        unknown = [k for k in self.raw if k not in known]
        if unknown:
            k = unknown[0]
            raise CalibrationError(
                f"{stage}: unknown option {k!r}{suggest(k, known)}; options: {', '.join(known)}"
            )

    def _err(self, key: str, msg: str) -> CalibrationError:
        return CalibrationError(f"{self.stage}: option {key!r} {msg}")

    def name(self, key: str, default: str | None) -> str | None:
        v = self.raw.get(key, default)
        if v is not None and (not isinstance(v, str) or not v):
            raise self._err(key, f"must be a name, found {type_name(v)}")
        return v

    def integer(self, key: str, default: int, lo: int, hi: int) -> int:
        v = self.raw.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise self._err(key, f"must be a whole number in [{lo}, {hi}], found {v!r}")
        return v

    def quantity(self, key: str, default: float, dimension: str, lo: float, hi: float) -> float:
        """`dimension` 'length' (bare: mm) or 'angle' (bare: deg); default and range in SI."""
        if key not in self.raw:
            return default
        try:
            v = to_si(self.raw[key], dimension)
        except UnitError as exc:
            raise self._err(key, str(exc)) from exc
        if not lo <= v <= hi:
            unit, scale = ("mm", 1e3) if dimension == "length" else ("deg", 180 / math.pi)
            raise self._err(
                key,
                f"must lie in [{lo * scale:g}, {hi * scale:g}] {unit}, found {v * scale:g} {unit}",
            )
        return v

    def percent(self, key: str, default: float) -> float:
        """A speed as a percent of the joint limits: "30%" or 30 -> 0.3; default a fraction."""
        if key not in self.raw:
            return default
        v = self.raw[key]
        text = (
            v.strip().rstrip("%").strip() if isinstance(v, str) and v.strip().endswith("%") else v
        )
        try:
            x = float(text) if not isinstance(text, bool) else math.nan
        except (TypeError, ValueError, OverflowError):
            x = math.nan
        if not 1.0 <= x <= 100.0:
            raise self._err(
                key,
                f"must be a percent of the joint limits in [1, 100], such as '30%', found {v!r}",
            )
        return x / 100.0

    def number(self, key: str, default: float, lo: float, hi: float) -> float:
        """A plain finite number in [lo, hi] (no unit)."""
        v = self.raw.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= hi:
            raise self._err(key, f"must be a number in [{lo:g}, {hi:g}], found {v!r}")
        return float(v)

    def choice(self, key: str, default: str, choices: tuple[str, ...]) -> str:
        v = self.raw.get(key, default)
        if v not in choices:
            raise self._err(key, f"must be one of {', '.join(choices)}, found {v!r}")
        return str(v)

    def boolean(self, key: str, default: bool) -> bool:
        v = self.raw.get(key, default)
        if not isinstance(v, bool):
            raise self._err(key, f"must be true or false, found {v!r}")
        return v

    def gates(self, defaults: Gates) -> Gates:
        """`max_std: {xy, theta}`, `max_change: {xy, theta}`, `max_residual` (mm, deg)."""
        out: dict[str, Any] = {
            "std_xy": defaults.std_xy,
            "std_theta": defaults.std_theta,
            "change_xy": defaults.change_xy,
            "change_theta": defaults.change_theta,
            "residual": defaults.residual,
        }
        extra: dict[str, Any] = {}
        if self.raw.get("max_std") == "unchecked":  # one repeat, accepted unchecked
            extra["std_unchecked"] = True
        fit = self.raw.get("max_fit_std")
        if fit is not None:
            if not isinstance(fit, Mapping) or set(fit) - {"xy", "theta"}:
                raise self._err(
                    "max_fit_std", f"must be a mapping {{xy: mm, theta: deg}}, found {fit!r}"
                )
            sub = StageOptions(f"{self.stage}: max_fit_std", fit, ("xy", "theta"))
            if "xy" in fit:
                extra["fit_std_xy"] = sub.quantity("xy", 0.0, "length", 0.0, 1.0)
            if "theta" in fit:
                extra["fit_std_theta"] = sub.quantity("theta", 0.0, "angle", 0.0, math.pi)
        for key, prefix in (("max_std", "std"), ("max_change", "change")):
            v = self.raw.get(key)
            if v is None or (key == "max_std" and v == "unchecked"):
                continue
            if not isinstance(v, Mapping) or set(v) - {"xy", "theta"}:
                raise self._err(key, f"must be a mapping {{xy: mm, theta: deg}}, found {v!r}")
            sub = StageOptions(f"{self.stage}: {key}", v, ("xy", "theta"))
            out[f"{prefix}_xy"] = sub.quantity("xy", out[f"{prefix}_xy"], "length", 0.0, 0.1)
            out[f"{prefix}_theta"] = sub.quantity(
                "theta", out[f"{prefix}_theta"], "angle", 0.0, math.radians(45)
            )
        out["residual"] = self.quantity("max_residual", out["residual"], "length", 0.0, 0.1)
        return Gates(**out, **extra)


__all__ = ["FIT_STD_FACTOR", "Gates", "StageOptions"]
