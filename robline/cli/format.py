"""Plain-text tables and pose formatting for the command line (mm, deg)."""

from __future__ import annotations

import os
import shutil
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from robline.geometry import DEG, MM, matrix_to_rpy, pose_error


def terminal_width() -> int:
    """The terminal's width in columns (`COLUMNS`, else the terminal's, else 100)."""
    return shutil.get_terminal_size((100, 24)).columns


def table(
    headers: Sequence[str],
    rows: Sequence[Sequence[object]],
    right: Sequence[int] = (),
    width: int | None = None,
) -> str:
    """Rows as an aligned text table; columns listed in `right` are right-aligned. The last
    column is cut (with "...") so that a line fits `width` columns (None: no limit; the
    JSON report keeps every text whole)."""
    cells = [[str(h) for h in headers]] + [[str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    if width is not None and len(headers) > 1:
        room = max(20, width - sum(widths[:-1]) - 2 * (len(headers) - 1))
        if widths[-1] > room:
            for r in cells:
                if len(r[-1]) > room:
                    r[-1] = r[-1][: room - 3] + "..."
            widths[-1] = room

    def line(r: list[str]) -> str:
        return "  ".join(
            c.rjust(w) if i in right else c.ljust(w) for i, (c, w) in enumerate(zip(r, widths))
        ).rstrip()

    rule = "  ".join("-" * w for w in widths)
    return "\n".join([line(cells[0]), rule] + [line(r) for r in cells[1:]])


def xyz_mm(T: np.ndarray) -> str:
    """Translation of a pose in mm, 3 decimals."""
    return " ".join(f"{round(v / MM, 3) + 0.0:9.3f}" for v in T[:3, 3])


def rpy_deg(T: np.ndarray) -> str:
    """Roll, pitch, yaw of a pose in degrees, 3 decimals."""
    return " ".join(f"{round(a / DEG, 3) + 0.0:8.3f}" for a in matrix_to_rpy(T[:3, :3]))


def delta(old: np.ndarray | None, new: np.ndarray) -> str:
    """How far a pose moved: distance [mm] and rotation [deg]."""
    if old is None:
        return "(new)"
    d, a = pose_error(old, new)
    return f"{d / MM:.4f} mm, {a / DEG:.4f} deg"


def pose_json(T: np.ndarray) -> dict[str, list[float]]:
    """A pose for JSON reports: xyz [mm] and rpy [deg]."""
    return {
        "xyz_mm": [float(v) / MM for v in T[:3, 3]],
        "rpy_deg": [a / DEG for a in matrix_to_rpy(T[:3, :3])],
    }


def shown_path(path: str | os.PathLike[str]) -> str:
    """A file's path as a user reads it best: relative to the working folder when the file
    lies under it, else absolute (never a climb of ../../)."""
    p = Path(path).resolve()
    try:
        return str(p.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(p)
