"""A stage's result as a typed record, and how it is written with its revision.

Every stage returns its statistics, raw readings and settings as a frozen dataclass
(`StageResult` subclasses: `CameraTcfResult`, `TabletTcfResult`, `TcfZResult`,
`RigidBodyResult`, `LocalMapResult`, each beside its stage). The database keeps a
revision's data as JSON: `to_data` writes a result as plain mappings (the field names are
the keys, arrays stay arrays for the database's encoder), `from_data` reads one back, so
`robline db history` and the reports show a stored run by its type. cattrs does the
conversion both ways from the dataclasses' own type hints.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

import numpy as np

from robline.errors import CalibrationError

if TYPE_CHECKING:
    import cattrs

_converters: list[cattrs.Converter] = []


def _converter() -> cattrs.Converter:
    """The one converter, made when a record is first read or written (cattrs is imported
    then: a check that reads no record does not pay for it)."""
    if not _converters:
        import cattrs  # noqa: PLC0415 - a check that reads no record does not pay (50 ms)

        c = cattrs.Converter()
        c.register_structure_hook(np.ndarray, lambda v, _: np.asarray(v, dtype=float))
        c.register_unstructure_hook(np.ndarray, lambda a: a)
        _converters.append(c)
    return _converters[0]


R = TypeVar("R", bound="StageResult")


@dataclass(frozen=True, kw_only=True)
class StageResult:
    """The base of every stage's result: its stage's name, and the record's conversion."""

    #: the stage that makes this result (its `CalibrationStage.name`)
    stage: ClassVar[str] = ""

    motion_time: float  #: [s] the robot's time for the stage's moves
    compute_time: float  #: [s] the computer's time, images rendered by a simulator excepted

    def to_data(self) -> dict[str, Any]:
        """The record as the revision stores it (JSON-safe but for numpy arrays)."""
        data: dict[str, Any] = _converter().unstructure(self)
        return data

    @classmethod
    def from_data(cls: type[R], data: dict[str, Any]) -> R:
        """The result a revision recorded (keys it does not know are ignored);
        CalibrationError if the record is not one of this type (an older robline's)."""
        import cattrs  # noqa: PLC0415 - as in _converter

        try:
            return _converter().structure(data, cls)
        except (cattrs.BaseValidationError, KeyError, TypeError, ValueError) as exc:
            raise CalibrationError(
                f"the revision's record is not a {cls.stage} result this robline reads: {exc}"
            ) from exc


__all__ = ["StageResult"]
