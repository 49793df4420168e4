"""A `CellSpec` back to cell-file YAML (mm, deg) that `load_cell` accepts again.

Values are rounded to 1e-9 mm and 1e-10 deg, far below anything a cell can
hold, so that export -> load -> export is a fixed point. Paths (URDF, meshes)
are rewritten relative to the folder the file will be written to.

A cell file has no place for what calibration measured beyond poses: the regions'
local error models (`CellDatabase.region_model`) are not exported (they stay in
the database, with their history); a cell built from an exported file is unmapped.

An export holds the database's values, not a virtual cell: it has no `simulation:`
section. Given the cell file whose virtual cell the database runs on
(`CellDatabase.virtual_cell`), it names it instead, `virtual_cell: PATH` relative to the
folder of the written file, so that a database initialised from the export runs on the
same virtual cell, whose truth stays where it was (`robline.cell.loader`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from robline.cell.spec import BASE, FLANGE, WORLD, CellSpec, FrameSpec, JointSpec
from robline.cell.urdf import find_urdf, read_urdf_names
from robline.geometry import DEG, MM, matrix_to_rpy

LENGTH_DIGITS = 9  #: decimals of mm kept
ANGLE_DIGITS = 10  #: decimals of deg kept


class _Flow(dict):
    """A mapping written on one line: `{kind: feature, parent: p_ref, xyz: [...]}`."""


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(
    _Flow, lambda d, data: d.represent_mapping("tag:yaml.org,2002:map", data, flow_style=True)
)


def _mm(v: float) -> float:
    return round(float(v) / MM, LENGTH_DIGITS) + 0.0


def _deg(v: float) -> float:
    return round(float(v) / DEG, ANGLE_DIGITS) + 0.0


def _pose(T: np.ndarray) -> dict[str, Any]:
    out: dict[str, Any] = {"xyz": [_mm(v) for v in T[:3, 3]]}
    rpy = [_deg(a) for a in matrix_to_rpy(T[:3, :3])]
    if any(rpy):
        out["rpy"] = rpy
    return out


def _path(path: str, base_dir: str, dest_dir: Path | None) -> str:
    """`path` (relative to `base_dir`) relative to `dest_dir`, or absolute without one."""
    p = Path(path)
    full = p if p.is_absolute() else Path(base_dir) / p
    return str(full.resolve()) if dest_dir is None else os.path.relpath(full, dest_dir)


def _shape(shape: dict[str, Any], base_dir: str, dest_dir: Path | None) -> dict[str, Any]:
    if "box" in shape:
        return {"box": [_mm(v) for v in shape["box"]]}
    if "mesh" in shape:
        return {"mesh": _path(shape["mesh"], base_dir, dest_dir)}
    key = "cylinder" if "cylinder" in shape else "sphere"
    return {key: {k: _mm(v) for k, v in shape[key].items()}}


def _attrs(frame: FrameSpec, base_dir: str, dest_dir: Path | None) -> dict[str, Any]:
    a = frame.attrs
    out: dict[str, Any] = {}
    if "size" in a:
        out["size"] = [_mm(v) for v in a["size"]]
    if "shape" in a:
        out["shape"] = _shape(a["shape"], base_dir, dest_dir)
    if "part" in a:
        out["part"] = a["part"]
    if "device" in a:
        out["device"] = a["device"]
    if "tolerance" in a:
        tol = a["tolerance"]
        out["tolerance"] = {k: (_mm(v) if k == "position" else _deg(v)) for k, v in tol.items()}
    return out


def _joint(j: JointSpec) -> dict[str, Any]:
    lin = j.kind == "prismatic"
    unit = _mm if lin else _deg
    out: dict[str, Any] = {}
    if j.lower is not None and j.upper is not None:
        out["position"] = [unit(j.lower), unit(j.upper)]
    out.update(velocity=unit(j.velocity), acceleration=unit(j.acceleration), jerk=unit(j.jerk))
    return out


def cell_to_dict(
    spec: CellSpec,
    dest_dir: str | Path | None = ".",
    virtual_cell: str | os.PathLike[str] | None = None,
) -> dict[str, Any]:
    """The plain-data form of a cell file for `spec` (mm, deg); its paths (URDF, meshes,
    `virtual_cell`, a cell file) relative to `dest_dir`, or absolute with None (a text
    whose folder is not known: standard output)."""
    dest = None if dest_dir is None else Path(dest_dir).resolve()
    base = spec.frames[BASE]
    robot: dict[str, Any] = {"name": spec.robot.name}
    if spec.robot.model is not None:
        robot["model"] = spec.robot.model
    else:
        robot["urdf"] = _path(spec.robot.urdf or "", spec.base_dir, dest)
    robot["flange"] = spec.robot.flange
    robot["base"] = ({"parent": base.parent} if base.parent != WORLD else {}) | _pose(base.T)
    robot["repeatability"] = _mm(spec.robot.repeatability)
    if spec.robot.pose_accuracy is not None:
        robot["pose_accuracy"] = _mm(spec.robot.pose_accuracy)
    if spec.robot.controller is not None:
        robot["controller"] = spec.robot.controller
    robot["joints"] = {j.name: _Flow(_joint(j)) for j in spec.robot.joints}
    if spec.robot.locked:
        types = read_urdf_names(find_urdf(spec.robot.model, spec.robot.urdf, spec.base_dir)).joints
        robot["locked"] = {
            n: (_mm(v) if types.get(n) == "prismatic" else _deg(v))
            for n, v in spec.robot.locked.items()
        }
    if spec.robot.home:
        kinds = {j.name: j.kind for j in spec.robot.joints}
        robot["home"] = _Flow(
            {
                n: (_mm(v) if kinds[n] == "prismatic" else _deg(v))
                for n, v in spec.robot.home.items()
            }
        )
    tools: dict[str, Any] = {}
    for name, tool in spec.tools.items():
        t: dict[str, Any] = {"kind": tool.kind}
        p = tool.params
        if tool.kind == "probe":
            t["mounted_on"] = p["mounted_on"]
        t["tcf"] = _Flow(_pose(spec.frames[name].T))
        if tool.kind == "camera":
            t["image"] = {"width": p["image_size"][0], "height": p["image_size"][1]}
            t["pixel_size"] = [_mm(v) for v in p["pixel_size"]]
        if tool.kind == "vacuum":
            t["cup_diameter"] = _mm(p["cup_diameter"])
            if "output" in p:
                t["output"] = p["output"]
        if "shape" in p:
            t["shape"] = _shape(p["shape"], spec.base_dir, dest)
        tools[name] = t
    frames: dict[str, Any] = {}
    parts: dict[str, Any] = {}
    for name, f in spec.frames.items():
        if name == BASE or name in spec.tools or f.parent == FLANGE:
            continue
        if f.kind == "part":
            parts[name] = {"parent": f.parent} | _pose(f.T) | _attrs(f, spec.base_dir, dest)
        elif f.kind == "target" and f.parent in parts:
            entry = _Flow(_pose(f.T) | _attrs(f, spec.base_dir, dest))
            parts[f.parent].setdefault("targets", {})[name] = entry
        else:
            frames[name] = _Flow(
                {"kind": f.kind, "parent": f.parent} | _pose(f.T) | _attrs(f, spec.base_dir, dest)
            )
    out: dict[str, Any] = {"cell": spec.name}
    if spec.description:
        out["description"] = spec.description
    if virtual_cell is not None:
        out["virtual_cell"] = _path(os.fspath(virtual_cell), spec.base_dir, dest)
    out["robot"] = robot
    out["tools"] = tools
    out["frames"] = frames
    out["parts"] = parts
    return out


def export_cell(
    spec: CellSpec,
    dest_dir: str | Path | None = ".",
    virtual_cell: str | os.PathLike[str] | None = None,
) -> str:
    """Cell-file YAML text for `spec`, with paths relative to `dest_dir` (None: absolute);
    `virtual_cell`: the
    cell file whose virtual cell the cell runs on (the module docstring), if any."""
    header = (
        "# robline cell file (exported). Lengths in mm, angles in deg; poses in the\n"
        "# parent frame: xyz, then rpy = fixed-axis roll X, pitch Y, yaw Z.\n"
    )
    if virtual_cell is not None:
        header += (
            "# The database's values, not a virtual cell: virtual_cell names the cell file\n"
            "# whose virtual cell (its error model around its own values) this cell runs on.\n"
        )
    return header + yaml.dump(
        cell_to_dict(spec, dest_dir, virtual_cell),
        Dumper=_Dumper,
        sort_keys=False,
        default_flow_style=None,
        width=200,
        allow_unicode=True,
    )
