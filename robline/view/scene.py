"""The cell as the database holds it at one revision, as a scene to draw: the robot from its
URDF, the tools, boards, fixtures and parts, the frames, and what calibration changed.

Nothing here reads the virtual cell's truth: the scene is robline's model of the cell. A
run report's placement errors (`Placement`) are what the run measured and wrote.

What calibration changed is drawn against the cell's first revision (the cell file as it
was loaded, `NOMINAL_REVISION`): every frame whose own pose in its parent differs
(`Correction`), the nominal pose beside the corrected one with the offset between them
magnified (`magnify`, the screw motion from one to the other scaled: T_nominal
exp(k log(T_nominal^-1 T_corrected))). The local maps' arrows: `robline.view.maps`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from robline.cell.db import CellDatabase
from robline.cell.snapshot import Snapshot
from robline.cell.spec import BASE, FLANGE, WORLD, CellSpec
from robline.errors import RoblineError
from robline.robot.model import RobotModel, load_robot, urdf_path
from robline.robot.shapes import cell_bodies
from robline.tolerances import VIEW_MOVED_SHIFT, VIEW_MOVED_TURN
from robline.view.drawables import Shape, Visual, from_coal, robot_visuals
from robline.view.maps import Arrow, auto_magnify, map_arrows

__all__ = [
    "NOMINAL_REVISION",
    "Arrow",
    "Correction",
    "FrameMark",
    "Placement",
    "Scene",
    "build_scene",
    "placements_of",
]

NOMINAL_REVISION = 1  #: the cell file as loaded: what calibration is drawn against
COLORS: dict[str, tuple[float, float, float, float]] = {
    "fixture": (0.62, 0.66, 0.72, 1.0),
    "board": (0.36, 0.55, 0.42, 1.0),
    "instrument": (0.30, 0.36, 0.47, 1.0),
    "part": (0.93, 0.55, 0.20, 1.0),
    "tool": (0.25, 0.27, 0.30, 1.0),
}


@dataclass(frozen=True)
class FrameMark:
    """A frame drawn as axes: its name and kind, its parent in the scene ("world",
    "joint:<i>" or "part:<name>") and `T` in it [m]."""

    name: str
    kind: str
    parent: str
    T: np.ndarray


@dataclass(frozen=True)
class Correction:
    """A frame calibration moved: nominal and corrected poses in the scene parent [m],
    the corrected one as drawn (offset magnified), and the change (shift [m], turn [rad])."""

    name: str
    kind: str
    parent: str
    T_nominal: np.ndarray
    T_corrected: np.ndarray
    T_shown: np.ndarray
    shift: float
    turn: float
    revision: int


@dataclass(frozen=True)
class Placement:
    """A part against its hole, from a run report: the hole's pose (world, as the database
    holds it) [m], the error in the hole's axes [m], the tolerance [m] (None: none)."""

    hole: str
    part: str
    T_world_hole: np.ndarray
    dx: float
    dy: float
    tolerance: float | None
    met: bool
    placed: bool


@dataclass
class Scene:
    """Everything drawn but the motion: the robot and its visuals, the frames, what
    calibration changed, the maps' arrows, the parts where they lie, the tools' TCFs on
    the joint that carries the flange, the magnifications, and a run's placements."""

    title: str
    cell: str
    robot: RobotModel
    revision: int
    T_world_m: np.ndarray
    visuals: list[Visual]
    frames: list[FrameMark]
    corrections: list[Correction]
    arrows: list[Arrow]
    parts: dict[str, np.ndarray]  #: each part's pose in world at the revision [m]
    part_heights: dict[str, float]  #: [m] (0: no shape)
    tool_joint: int
    T_joint_e: np.ndarray  #: the flange e in the joint that carries it [m]
    tcf: dict[str, np.ndarray]  #: each tool's TCF in e [m]
    magnify: float
    map_magnify: float = 1.0  #: how much the local maps' arrows are drawn magnified
    placements: list[Placement] = field(default_factory=list)
    placement_magnify: float = 100.0


@dataclass(frozen=True)
class _Mount:
    """Where frames hang in the scene: the joint carrying the flange e and e in it [m]."""

    joint: int
    T_joint_e: np.ndarray
    parts: frozenset[str]

    def of(self, spec: CellSpec, name: str) -> tuple[str, str, np.ndarray]:
        """(root, scene parent, T_sceneparent_root) of a frame: under the flange -> (flange,
        "joint:<i>", T_joint_e); under (or being) a part -> (it, "part:<it>", I); else
        (world, "world", I)."""
        f = spec.frames.get(name)
        if name == FLANGE:
            return FLANGE, f"joint:{self.joint}", self.T_joint_e
        while f is not None:
            if f.name in self.parts:
                return f.name, f"part:{f.name}", np.eye(4)
            if f.parent == FLANGE:
                return FLANGE, f"joint:{self.joint}", self.T_joint_e
            f = spec.frames.get(f.parent) if f.parent else None
        return WORLD, "world", np.eye(4)


def _magnified(T_nom: np.ndarray, T_cor: np.ndarray, k: float) -> np.ndarray:
    xi = pin.log6(pin.SE3(np.linalg.inv(T_nom) @ T_cor)).vector
    return T_nom @ pin.exp6(pin.Motion(k * xi)).homogeneous


def _change(T_nom: np.ndarray, T_cor: np.ndarray) -> tuple[float, float]:
    d = np.linalg.inv(T_nom) @ T_cor
    c = np.clip((np.trace(d[:3, :3]) - 1.0) / 2.0, -1.0, 1.0)
    return float(np.linalg.norm(T_cor[:3, 3] - T_nom[:3, 3])), float(np.arccos(c))


def _corrections(
    spec: CellSpec, snap: Snapshot, nominal: Snapshot, mount: _Mount, magnify: float
) -> list[Correction]:
    """The frames whose own pose changed since the nominal revision (module docstring),
    each drawn in its parent as the scene revision holds the parent."""
    out = []
    for name, f in spec.frames.items():
        rec = snap.frame(name)
        try:
            old = nominal.frame(name)
        except RoblineError:
            continue  # a frame added after the nominal revision has no nominal pose
        shift, turn = _change(np.asarray(old.T), np.asarray(rec.T))
        if shift <= VIEW_MOVED_SHIFT and turn <= VIEW_MOVED_TURN:
            continue
        p = f.parent or WORLD
        root, parent, T_s_root = mount.of(spec, p)
        T_s_p = T_s_root @ (snap.resolve(root, p) if p != root else np.eye(4))
        T_nom, T_cor = T_s_p @ np.asarray(old.T), T_s_p @ np.asarray(rec.T)
        out.append(
            Correction(
                name,
                f.kind,
                parent,
                T_nom,
                T_cor,
                _magnified(T_nom, T_cor, magnify),
                shift,
                turn,
                rec.revision,
            )
        )
    return out


def placements_of(report: Mapping[str, Any], snap: Snapshot) -> list[Placement]:
    """A run report's placements against the holes as the database holds them."""
    out = []
    for p in report.get("placements") or []:
        try:
            T = snap.resolve(WORLD, str(p["hole"]))
            tol = p.get("tolerance_mm")
            out.append(
                Placement(
                    str(p["hole"]),
                    str(p["part"]),
                    T,
                    float(p.get("dx_mm") or 0.0) * 1e-3,
                    float(p.get("dy_mm") or 0.0) * 1e-3,
                    None if tol is None else float(tol) * 1e-3,
                    bool(p.get("met")),
                    bool(p.get("placed")),
                )
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise RoblineError(f"the report's placement {p!r} is not one robline wrote") from exc
    return out


def build_scene(
    db: CellDatabase,
    revision: int | None = None,
    magnify: float = 20.0,
    title: str = "",
    map_magnify: float | None = None,
) -> Scene:
    """The scene of the cell in `db` at `revision` (default: the head); `magnify` scales
    what calibration changed (module docstring), `map_magnify` the local maps' arrows
    (None: `robline.view.maps.auto_magnify`)."""
    snap = db.snapshot(revision)
    nominal = db.snapshot(min(NOMINAL_REVISION, snap.revision))
    spec = db.spec(snap.revision)
    robot = load_robot(spec.robot, spec.base_dir)
    T_w_m = snap.resolve(WORLD, BASE)
    visuals = robot_visuals(
        robot.model, robot.urdf or urdf_path(spec.robot, spec.base_dir), spec.robot.name
    )
    flange = robot.model.frames[robot.flange_id]
    tool_joint, T_j_e = int(flange.parentJoint), pin.SE3(flange.placement).homogeneous
    tools, statics = cell_bodies(snap, spec)
    for name, body in tools.items():
        visuals.append(
            Visual(
                f"tool {name} ({spec.tools[name].kind})",
                "tool",
                f"joint:{tool_joint}",
                T_j_e @ body.T_frame_geom,
                from_coal(body.geometry, f"tool {name!r}"),
                COLORS["tool"],
            )
        )
    parts = {n: T_w_m @ T for n, (kind, _, T) in statics.items() if kind == "part"}
    heights: dict[str, float] = {}
    for name, (kind, body, T_m_f) in statics.items():
        shape: Shape = from_coal(body.geometry, f"{kind} {name!r}")
        color = COLORS[_look(spec, name, kind)]
        if kind == "part":
            heights[name] = 2.0 * float(body.T_frame_geom[2, 3])
            visuals.append(
                Visual(f"part {name}", "part", f"part:{name}", body.T_frame_geom, shape, color)
            )
        else:
            visuals.append(
                Visual(
                    f"{kind} {name}", kind, "world", T_w_m @ T_m_f @ body.T_frame_geom, shape, color
                )
            )
    arrows = map_arrows(db, robot, snap, 1.0)
    k_map = auto_magnify(arrows, snap) if map_magnify is None else map_magnify
    arrows = [dataclasses.replace(a, vector=k_map * a.vector) for a in arrows]
    mount = _Mount(tool_joint, T_j_e, frozenset(parts))
    frames = [FrameMark(WORLD, "world", "world", np.eye(4))]
    for name, f in spec.frames.items():
        root, parent, T_s_root = mount.of(spec, name)
        frames.append(FrameMark(name, f.kind, parent, T_s_root @ snap.resolve(root, name)))
    return Scene(
        title=title or f"{spec.name} at revision {snap.revision}",
        cell=spec.name,
        robot=robot,
        revision=snap.revision,
        T_world_m=T_w_m,
        visuals=visuals,
        frames=frames,
        corrections=_corrections(spec, snap, nominal, mount, magnify),
        arrows=arrows,
        parts=parts,
        part_heights=heights,
        tool_joint=tool_joint,
        T_joint_e=T_j_e,
        tcf={t: snap.resolve(FLANGE, t) for t in spec.tools},
        magnify=magnify,
        map_magnify=k_map,
    )


def _look(spec: CellSpec, name: str, kind: str) -> str:
    """How a shaped frame is coloured: a part; a board (a fixture of a region); an
    instrument (a fixture carrying a feature or reference: the cal plate, the tablet); else
    a fixture."""
    if kind != "fixture":
        return kind
    parent = spec.frames[name].parent
    if parent in spec.frames and spec.frames[parent].kind == "region":
        return "board"
    children = {f.kind for f in spec.frames.values() if f.parent == name}
    return "instrument" if children & {"feature", "reference"} else "fixture"
