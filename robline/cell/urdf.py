"""Find the URDF a cell names and read the joint and link names a cell file may refer to.

A cell's robot is either an example-robot-data model (PyPI's 6.x ships the
files but no Python loader, so its `share/example-robot-data/robots` folder is
found from the installed package) or a URDF file beside the cell. This module
only reads names and joint types with the XML parser, so that a cell file can
be checked (with line and column) before any robot model is built.
"""

from __future__ import annotations

import sysconfig
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from robline.cell.paths import is_file
from robline.errors import RobotModelError, path_excerpt

#: example-robot-data names robline knows -> URDF path inside its robots folder
EXAMPLE_ROBOTS: dict[str, str] = {
    "ur3": "ur_description/urdf/ur3_robot.urdf",
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "ur10": "ur_description/urdf/ur10_robot.urdf",
    "panda": "panda_description/urdf/panda.urdf",
}


def example_robot_data_dir() -> Path:
    """The installed example-robot-data `robots` folder (raises if not installed)."""
    candidates = []
    for key in ("purelib", "platlib", "data"):
        root = Path(sysconfig.get_paths()[key])
        candidates += [
            root / "cmeel.prefix" / "share" / "example-robot-data" / "robots",
            root / "share" / "example-robot-data" / "robots",
        ]
    for c in candidates:
        if c.is_dir():
            return c
    raise RobotModelError(
        "example-robot-data is not installed (looked for share/example-robot-data/robots "
        f"under {sorted({str(c.parents[2]) for c in candidates})}); "
        "install it with `pip install example-robot-data`"
    )


def find_urdf(model: str | None, urdf: str | None, base_dir: str | Path = ".") -> Path:
    """The URDF file of an example-robot-data `model` name or a `urdf` path (relative to
    `base_dir`)."""
    if urdf is not None:
        path = Path(urdf)
        if not path.is_absolute():
            path = Path(base_dir) / path
        if not is_file(path):
            raise RobotModelError(f"URDF file not found: {path_excerpt(path)}")
        return path
    if model is None:
        raise RobotModelError("give the robot either `model` (example-robot-data) or `urdf`")
    if model not in EXAMPLE_ROBOTS:
        raise RobotModelError(
            f"unknown example-robot-data model {model!r}; known: "
            f"{', '.join(sorted(EXAMPLE_ROBOTS))} (or ship a URDF in cells/)"
        )
    path = example_robot_data_dir() / EXAMPLE_ROBOTS[model]
    if not path.is_file():
        raise RobotModelError(f"example-robot-data file missing: {path}")
    return path


@dataclass(frozen=True)
class UrdfNames:
    """What a URDF declares: joint name -> type ("revolute", "prismatic", ...), link names."""

    joints: dict[str, str]
    links: tuple[str, ...]

    @property
    def frames(self) -> set[str]:
        """Every name Pinocchio makes a frame of: links and joints."""
        return set(self.links) | set(self.joints)


def read_urdf_names(path: Path) -> UrdfNames:
    """Joint names and types and link names of a URDF file."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise RobotModelError(f"cannot read URDF {path}: {exc}") from exc
    joints = {j.get("name", ""): j.get("type", "") for j in root.iter("joint") if j.get("type")}
    links = tuple(link.get("name", "") for link in root.iter("link"))
    return UrdfNames(joints, links)
