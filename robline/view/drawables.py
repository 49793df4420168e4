"""What the viewer draws, as plain data: shapes (a box, cylinder, sphere or triangle mesh)
placed in a parent (`world` or a moving robot joint), named, coloured.

Every pose is a 4 x 4 homogeneous matrix [m] `T_parent_shape`; a cylinder's axis is its
shape frame's Z (coal's and URDF's convention; the page turns three.js's Y-axis cylinder
onto Z). A mesh's vertices are in its shape frame [m]. The robot's shapes come from its
URDF's visual elements through Pinocchio (`robot_visuals`: meshes read by coal, the
URDF's materials), the cell's from `robline.robot.shapes` (the same bodies the collision
checker uses, so what is drawn is what is checked).
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from robline.cell.urdf import example_robot_data_dir
from robline.errors import CollisionModelError, RoblineError, RobotModelError

__all__ = ["Shape", "Visual", "from_coal", "robot_visuals"]


@dataclass(frozen=True)
class Shape:
    """A solid: `kind` box (`size` x, y, z [m]), cylinder (`size` radius, height [m], axis
    Z, centred), sphere (`size` radius [m]) or mesh (`vertices` (N, 3) [m], `triangles`
    (M, 3) vertex indices)."""

    kind: str
    size: tuple[float, ...] = ()
    vertices: np.ndarray | None = None
    triangles: np.ndarray | None = None


@dataclass(frozen=True)
class Visual:
    """A shape drawn in a parent: `parent` is "world", "joint:<i>" (the robot model's
    joint i, which moves; joint 0 is the robot's base frame m) or "part:<name>" (a part,
    which the tool may carry); `T` is T_parent_shape [m], `color` RGBA in [0, 1], `name`
    what a hover shows, `kind` the layer it belongs to (link, tool, fixture, part)."""

    name: str
    kind: str
    parent: str
    T: np.ndarray
    shape: Shape
    color: tuple[float, float, float, float]


def from_coal(geometry: coal.CollisionGeometry, what: str = "shape") -> Shape:
    """A coal geometry (box, cylinder, sphere, triangle mesh or convex) as a `Shape`."""
    if isinstance(geometry, coal.Box):
        return Shape("box", tuple(float(v) for v in 2.0 * np.asarray(geometry.halfSide)))
    if isinstance(geometry, coal.Cylinder):
        return Shape("cylinder", (float(geometry.radius), 2.0 * float(geometry.halfLength)))
    if isinstance(geometry, coal.Sphere):
        return Shape("sphere", (float(geometry.radius),))
    if isinstance(geometry, coal.BVHModelBase):
        vertices = np.asarray(geometry.vertices(), dtype=float).reshape(-1, 3)
        triangles = np.array(
            [list(_triangle(geometry.tri_indices(i))) for i in range(geometry.num_tris)],
            dtype=np.int64,
        ).reshape(-1, 3)
        return Shape("mesh", vertices=vertices, triangles=triangles)
    if isinstance(geometry, coal.ConvexBase):
        points = np.asarray(geometry.points(), dtype=float).reshape(-1, 3)
        polys = [geometry.polygons(i) for i in range(geometry.num_polygons)]
        triangles = np.array([list(_triangle(p)) for p in polys], dtype=np.int64).reshape(-1, 3)
        return Shape("mesh", vertices=points, triangles=triangles)
    raise CollisionModelError(f"{what}: cannot draw a {type(geometry).__name__}")


def _triangle(t: coal.Triangle) -> tuple[int, int, int]:
    return int(t[0]), int(t[1]), int(t[2])


def robot_visuals(model: pin.Model, urdf: Path, name: str) -> list[Visual]:
    """The visual elements of a robot's URDF on `model` (which may be reduced), each in
    the joint that carries it; `package://` paths resolve as for collision
    (`robline.robot.shapes.robot_bodies`). A URDF without visual elements falls back on
    its collision elements, so the robot is never invisible."""
    dirs = [str(urdf.parent)]
    with contextlib.suppress(RobotModelError):
        dirs.append(str(example_robot_data_dir().parents[1]))
    out: list[Visual] = []
    for kind in (pin.VISUAL, pin.COLLISION):
        try:
            geom = pin.buildGeomFromUrdf(model, str(urdf), kind, package_dirs=dirs)
        except (RuntimeError, ValueError) as exc:
            raise RoblineError(
                f"cannot read the geometry of robot {name!r} ({urdf}): {exc}"
            ) from exc
        for obj in geom.geometryObjects:
            rgba = tuple(float(c) for c in np.asarray(obj.meshColor).ravel()[:4])
            out.append(
                Visual(
                    f"{name}: {model.frames[obj.parentFrame].name}",
                    "link",
                    f"joint:{int(obj.parentJoint)}",
                    pin.SE3(obj.placement).homogeneous,
                    from_coal(obj.geometry, f"{obj.name} of {urdf.name}"),
                    (rgba + (1.0,) * 4)[:4],  # type: ignore[arg-type]
                )
            )
        if out:
            break
    return out
