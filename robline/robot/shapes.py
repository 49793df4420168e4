"""Cell shapes and tool bodies as coal collision geometry, placed in their frames.

Where a shape sits in its frame (all SI, [m]; a mesh file's vertices are in mm):

- a **fixture** (`anchor="centre"`): box, cylinder and sphere are centred on the
  frame origin; a cylinder's axis is the frame's Z. The cell files put a board's
  frame at its centre (e.g. `p_board` at z = thickness / 2).
- a **part** (`anchor="bottom"`): the frame is at the bottom centre (the cell
  files' "part frames at the bottom centre"), so the solid spans z in [0, height]:
  a box or cylinder is offset by +height/2 along Z, a sphere by +radius.
- a **mesh** (`{"mesh": path}`, relative to the cell's `base_dir`; any format
  trimesh reads) has its vertex coordinates in **millimetres** (`MESH_UNIT`),
  like the rest of the cell file and a CAD STL export, and they ARE the frame's
  coordinates, whatever the anchor: nothing is re-centred or lifted. A part's
  mesh is drawn in the part frame (put the part's bottom on z = 0 and its centre
  on the Z axis to match the primitives' "bottom centre" convention), a
  fixture's in the fixture frame. It stays a triangle mesh (BVH: yes/no
  collision is exact on its surface, but a small body wholly inside a closed
  mesh is not seen) unless `hull=True` asks for its true convex hull (qhull
  through coal; never `buildConvexRepresentation`, which gives wrong distances
  for non-convex meshes). A file that is missing, unreadable or holds no
  triangles raises `MeshError`.
- a **tool body** hangs from the frame the tool is mounted on (the flange e, or
  the TCF of the tool it is mounted on): its mount point A is the TCF origin
  projected onto that frame's XY plane (the flange face). A tool `shape` is
  placed in the frame at A with the TCF's orientation and spans from A along its
  +Z (a box or cylinder over [0, height], a sphere touching A; a mesh in that
  frame's coordinates). A camera's TCF lies at the object plane, beyond its body:
  a body reaching the TCF would hit every board the camera looks at. A tool with
  no shape gets a cylinder of radius `DEFAULT_TOOL_RADIUS` from A to the TCF, so
  that no tool is invisible to collision checking.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, cast

import coal
import numpy as np
import pinocchio as pin

from robline.cell.snapshot import Snapshot
from robline.cell.spec import BASE, FLANGE, CellSpec
from robline.cell.urdf import example_robot_data_dir
from robline.errors import CollisionModelError, MeshError, RobotModelError
from robline.geometry import MM, identity, trans

__all__ = [
    "DEFAULT_TOOL_RADIUS",
    "MESH_UNIT",
    "MIN_TOOL_LENGTH",
    "Body",
    "CollisionModelError",
    "LinkBody",
    "MeshError",
    "cell_bodies",
    "convex_hull",
    "mesh_geometry",
    "mounted_tool_body",
    "read_mesh",
    "robot_bodies",
    "shape_body",
    "tool_body",
]

DEFAULT_TOOL_RADIUS = 0.010  #: radius of the body of a tool without a shape [m]
MIN_TOOL_LENGTH = 0.002  #: shortest default tool body (a TCF on the flange face) [m]
HULL_COMMAND = "Qt"  #: qhull options: triangulated facets
MESH_UNIT = MM  #: the unit of a cell mesh file's vertex coordinates [m]: millimetres


@dataclass(frozen=True)
class Body:
    """A collision geometry and its placement `T_frame_geom` in its frame [m]."""

    geometry: coal.CollisionGeometry
    T_frame_geom: np.ndarray


def convex_hull(mesh: coal.BVHModelBase, what: str = "mesh") -> coal.ConvexBase:
    """The true convex hull of a triangle mesh (qhull), as a coal convex."""
    mesh.buildConvexHull(True, HULL_COMMAND)  # its return value is not meaningful (coal 3.0)
    hull = mesh.convex
    if hull is None or hull.num_points < 4:
        raise CollisionModelError(
            f"cannot build the convex hull of {what}: "
            f"{mesh.num_vertices} vertices, is it flat or empty?"
        )
    return hull


def read_mesh(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """The vertices [m] (N, 3) and triangles (M, 3) of a cell mesh file (any format trimesh
    reads, vertex coordinates in mm: `MESH_UNIT`). Raises `MeshError` if the file is missing
    or unreadable, or holds fewer than 4 vertices, no triangle or a non-finite coordinate."""
    path = Path(path)
    if not path.is_file():
        raise MeshError(f"mesh file not found: {path}")
    import trimesh  # noqa: PLC0415 - only cells with mesh files pay for the import (0.3 s)

    try:
        # force="mesh" makes a `Trimesh` of any file (a scene is concatenated); trimesh's
        # annotation of `load` is its general `Geometry`
        mesh = cast(trimesh.Trimesh, trimesh.load(path, force="mesh"))
        vertices = np.asarray(mesh.vertices, dtype=np.float64).reshape(-1, 3)
        faces = np.asarray(mesh.faces, dtype=np.int64).reshape(-1, 3)
    except Exception as exc:
        raise MeshError(f"cannot read mesh {path}: {type(exc).__name__}: {exc}") from exc
    if len(vertices) < 4 or len(faces) < 1:
        raise MeshError(
            f"mesh {path} has {len(vertices)} vertices and {len(faces)} triangles "
            "(empty, or not a triangle mesh trimesh can read): expected a solid"
        )
    if not np.isfinite(vertices).all():
        raise MeshError(f"mesh {path} has a vertex coordinate that is not a finite number")
    return vertices * MESH_UNIT, faces


def mesh_geometry(path: str | Path, hull: bool = False) -> coal.CollisionGeometry:
    """A mesh file (vertices in mm, see `read_mesh`) as a coal BVH [m], or its convex hull."""
    vertices, faces = read_mesh(path)
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(faces), len(vertices))
    bvh.addVertices(vertices)
    bvh.addTriangles(faces)
    bvh.endModel()
    return convex_hull(bvh, str(path)) if hull else bvh


def _positive(value: Any, what: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        x = math.nan
    if not (math.isfinite(x) and x > 0.0):
        raise CollisionModelError(f"{what} must be a positive length [m], found {value!r}")
    return x


def shape_body(
    shape: Mapping[str, Any],
    anchor: Literal["centre", "bottom"] = "centre",
    base_dir: str | Path = ".",
    hull: bool = False,
    what: str = "shape",
) -> Body:
    """The collision body of a cell shape (SI) in its frame; see the module docstring.

    `shape` is one of `{"box": [x, y, z]}`, `{"cylinder": {"radius", "height"}}`,
    `{"sphere": {"radius"}}`, `{"mesh": path}` (relative to `base_dir`).
    """
    if not isinstance(shape, Mapping) or len(shape) != 1:
        raise CollisionModelError(
            f"{what}: a shape has exactly one of box, cylinder, sphere, mesh; found {shape!r}"
        )
    ((kind, dims),) = shape.items()
    if kind == "mesh":
        if not isinstance(dims, (str, Path)) or not str(dims):
            raise CollisionModelError(f"{what}: a mesh is a file path, found {dims!r}")
        path = Path(dims)
        path = path if path.is_absolute() else Path(base_dir) / path
        return Body(mesh_geometry(path, hull), identity())
    if kind == "box":
        try:
            x, y, z = (_positive(v, f"{what}: box size") for v in dims)
        except (TypeError, ValueError):
            raise CollisionModelError(f"{what}: a box is [x, y, z] [m], found {dims!r}") from None
        geometry: coal.CollisionGeometry = coal.Box(x, y, z)
        lift = z / 2
    elif kind == "cylinder":
        r, h = _cylinder_dims(dims, what)
        geometry, lift = coal.Cylinder(r, h), h / 2
    elif kind == "sphere":
        r = _positive(dims.get("radius") if isinstance(dims, Mapping) else dims, f"{what}: radius")
        geometry, lift = coal.Sphere(r), r
    else:
        raise CollisionModelError(f"{what}: unknown shape {kind!r} (box, cylinder, sphere, mesh)")
    if anchor not in ("centre", "bottom"):
        raise CollisionModelError(f"anchor must be 'centre' or 'bottom', found {anchor!r}")
    return Body(geometry, trans(0.0, 0.0, lift) if anchor == "bottom" else identity())


def _cylinder_dims(dims: Any, what: str) -> tuple[float, float]:
    """(radius, height) of a cylinder given as a mapping or as [radius, height]."""
    try:
        r, h = (dims["radius"], dims["height"]) if isinstance(dims, Mapping) else dims
    except (KeyError, TypeError, ValueError):
        raise CollisionModelError(
            f"{what}: a cylinder is {{radius, height}} [m], found {dims!r}"
        ) from None
    return _positive(r, f"{what}: cylinder radius"), _positive(h, f"{what}: cylinder height")


def tool_body(
    T_parent_tcf: np.ndarray,
    shape: Mapping[str, Any] | None = None,
    base_dir: str | Path = ".",
    what: str = "tool",
) -> Body:
    """A tool's collision body in the frame it is mounted on (flange or parent TCF).

    With `shape`, the shape spans from the mount point A (the TCF origin projected
    onto the parent's XY plane) along the TCF's +Z; without, a cylinder of radius
    `DEFAULT_TOOL_RADIUS` joins A to the TCF origin. See the module docstring.
    """
    T = np.asarray(T_parent_tcf, dtype=float)
    p = T[:3, 3]
    if shape is not None:
        body = shape_body(shape, "bottom", base_dir, what=what)
        T_parent_a = T.copy()
        T_parent_a[2, 3] = 0.0  # the mount point A, with the TCF's orientation
        return Body(body.geometry, T_parent_a @ body.T_frame_geom)
    length = max(abs(float(p[2])), MIN_TOOL_LENGTH)
    centre = (float(p[0]), float(p[1]), float(p[2]) / 2)  # midway between A and the TCF
    return Body(coal.Cylinder(DEFAULT_TOOL_RADIUS, length), trans(*centre))


@dataclass(frozen=True)
class LinkBody:
    """One collision element of a robot link: `placement` is `T_joint_geom` [m] in the
    frame of the model joint `joint` that carries the link (0: the fixed base)."""

    link: str
    joint: int
    frame: int
    placement: pin.SE3
    geometry: coal.CollisionGeometry


def robot_bodies(model: pin.Model, urdf: Path, hulls: bool = True) -> list[LinkBody]:
    """The collision elements of a robot's URDF, on `model` (which may be reduced).

    `package://` paths resolve against the URDF's folder and the installed
    example-robot-data `share` folder. With `hulls`, every mesh becomes its true
    convex hull (conservative, and far cheaper than a mesh); primitives stay as
    they are.
    """
    dirs = [str(urdf.parent)]
    with contextlib.suppress(RobotModelError):
        dirs.append(str(example_robot_data_dir().parents[1]))
    try:
        geom = pin.buildGeomFromUrdf(model, str(urdf), pin.COLLISION, package_dirs=dirs)
    except (RuntimeError, ValueError) as exc:
        raise CollisionModelError(f"cannot read the collision geometry of {urdf}: {exc}") from exc
    out = []
    for obj in geom.geometryObjects:
        geometry = obj.geometry
        if hulls and isinstance(geometry, coal.BVHModelBase):
            geometry = convex_hull(geometry, f"{obj.meshPath} ({obj.name})")
        out.append(
            LinkBody(
                model.frames[obj.parentFrame].name,
                int(obj.parentJoint),
                int(obj.parentFrame),
                pin.SE3(obj.placement),
                geometry,
            )
        )
    return out


def mounted_tool_body(
    snap: Snapshot, tool: str, shape: Mapping[str, Any] | None, base_dir: str | Path = "."
) -> Body:
    """A tool's body placed in the flange frame e (`T_e_geom`), from the TCF in `snap`."""
    frame = snap.frame(tool)
    # only the roots (world, flange) have no parent; a TCF hangs from the flange or a tool
    assert frame.parent is not None, f"tool {tool!r} is a root frame"
    body = tool_body(frame.T, shape, base_dir, what=f"tool {tool!r}")
    T_e_parent = identity() if frame.parent == FLANGE else snap.resolve(FLANGE, frame.parent)
    return Body(body.geometry, T_e_parent @ body.T_frame_geom)


def cell_bodies(
    snap: Snapshot, spec: CellSpec, mesh_hulls: bool = False
) -> tuple[dict[str, Body], dict[str, tuple[str, Body, np.ndarray]]]:
    """The cell's tool bodies in e by tool, and its shaped fixtures and parts by frame:
    (kind, body in the frame, `T_m_frame` [m] from `snap`)."""
    tools = {
        name: mounted_tool_body(snap, name, t.params.get("shape"), spec.base_dir)
        for name, t in spec.tools.items()
    }
    statics: dict[str, tuple[str, Body, np.ndarray]] = {}
    for f in spec.frames.values():
        if f.kind in ("fixture", "part") and "shape" in f.attrs:
            body = shape_body(
                f.attrs["shape"],
                "bottom" if f.kind == "part" else "centre",
                spec.base_dir,
                mesh_hulls,
                what=f"{f.kind} {f.name!r}",
            )
            statics[f.name] = (f.kind, body, snap.resolve(BASE, f.name))
    return tools, statics
