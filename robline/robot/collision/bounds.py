"""Certified lower bounds on two bodies' distance: spheres, capsules (moving) and boxes (static).

Every collision geometry `g` gets, in its own frame,

- an oriented box, its local axis-aligned bounding box (coal's `aabb_local`), the
  box a static body is bounded by;
- a capsule that contains it (the segment through its box along the box's
  longest axis, the radius that reaches the box's edges along it), the bound of
  two moving bodies against each other;
- a coarse sphere that contains it, and a cover of fine spheres: the geometry's
  box cut into pieces of about `FINE_PIECE` [m] (at most `FINE_MAX`), each piece
  that comes within `COLLISION_BOUND_SLACK` of the geometry (coal's exact test,
  once) kept as the sphere through its corners. The pieces that are left out
  hold no point of the geometry, so the union of the kept spheres contains it.

Two bounds follow, both at most the true distance [m]: a sphere of centre c and
radius r against a box of centre o, axes R and half sizes h is

    d ≥ |max(|Rᵀ (c − o)| − h, 0)| − r,

and two capsules d ≥ (the distance of their segments) − r_a − r_b. Both are
vectorised over the pairs and samples; the coordinates are the first axis, (3, ...),
so every numpy call runs over contiguous rows of samples. A geometry's swept-sphere
radius (coal) is added to its boxes and spheres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import coal
import numpy as np

from robline.tolerances import COLLISION_BOUND_SLACK

__all__ = [
    "FINE_MAX",
    "FINE_PIECE",
    "Cover",
    "capsule_capsule",
    "cover_of",
    "sphere_box",
]

#: the fine pieces' target edge [m]: a piece's sphere is then at most 0.87 × this in radius
FINE_PIECE = 0.03
#: at most this many fine pieces a geometry
FINE_MAX = 96


@dataclass(frozen=True)
class Cover:
    """A geometry's bounding volumes in its own frame [m]: `center`, `half` its box (3,);
    `radius` its coarse sphere about `center`; `fine_centers` (F, 3), `fine_radii` (F,);
    its capsule, the segment `ends` (2, 3) and `capsule_radius`."""

    center: np.ndarray
    half: np.ndarray
    radius: float
    fine_centers: np.ndarray
    fine_radii: np.ndarray
    ends: np.ndarray
    capsule_radius: float


def _coarse_radius(geometry: coal.CollisionGeometry, center: np.ndarray, half: np.ndarray) -> float:
    """A sphere about `center` that holds the geometry: exact for the common primitives and
    for a convex hull (its farthest vertex), else the box's half diagonal."""
    if isinstance(geometry, coal.Sphere):
        return float(geometry.radius)
    if isinstance(geometry, coal.Cylinder):
        return math.hypot(geometry.radius, geometry.halfLength)
    if isinstance(geometry, coal.Capsule):
        return float(geometry.radius + geometry.halfLength)
    if isinstance(geometry, coal.ConvexBase) and geometry.num_points:
        pts = np.asarray(geometry.points(), dtype=float)
        return float(np.sqrt(((pts - center) ** 2).sum(axis=1)).max())
    return float(np.linalg.norm(half))


def _pieces(geometry: coal.CollisionGeometry, lo: np.ndarray, size: np.ndarray) -> np.ndarray:
    """(F, 2, 3): the corners (low, high) of the pieces of the box [lo, lo + size] that come
    within COLLISION_BOUND_SLACK of the geometry."""
    edge = max(FINE_PIECE, float(size.max()) / FINE_MAX)
    counts = np.maximum(np.ceil(size / edge - 1e-9).astype(int), 1)
    while int(np.prod(counts)) > FINE_MAX:
        edge *= 1.25
        counts = np.maximum(np.ceil(size / edge - 1e-9).astype(int), 1)
    step = size / counts
    grid = np.stack(np.meshgrid(*(np.arange(c) for c in counts), indexing="ij"), axis=-1).reshape(
        -1, 3
    )
    lows = lo + grid * step
    boxes = np.stack([lows, lows + step], axis=1)
    if isinstance(geometry, coal.Box) or len(boxes) == 1:
        return boxes  # a box fills its own box
    request = coal.CollisionRequest()
    request.security_margin = COLLISION_BOUND_SLACK
    probe = coal.Box(*step)
    keep = []
    for b in boxes:
        result = coal.CollisionResult()
        at = coal.Transform3s(np.eye(3), 0.5 * (b[0] + b[1]))
        if coal.collide(probe, at, geometry, coal.Transform3s(), request, result):
            keep.append(b)
    return np.array(keep) if keep else boxes[:0]


#: covers by their geometry's content (`_key`): the same shape in another world is not cut again
_COVERS: dict[bytes, Cover] = {}


def _key(geometry: coal.CollisionGeometry) -> bytes | None:
    """What a cover depends on, for the primitives and convex hulls; None for a triangle mesh
    (not cached)."""
    if isinstance(geometry, coal.Box):
        values = list(geometry.halfSide)
    elif isinstance(geometry, (coal.Cylinder, coal.Cone, coal.Capsule)):
        values = [geometry.radius, geometry.halfLength]
    elif isinstance(geometry, coal.Sphere):
        values = [geometry.radius]
    elif isinstance(geometry, coal.ConvexBase):
        values = np.asarray(geometry.points(), dtype=float).ravel().tolist()
    else:
        return None
    swept = float(getattr(geometry, "getSweptSphereRadius", lambda: 0.0)())
    return type(geometry).__name__.encode() + np.array([*values, swept]).tobytes()


def cover_of(geometry: coal.CollisionGeometry) -> Cover:
    """The bounding box, coarse sphere and fine spheres of a geometry, in its own frame (cached
    by the geometry's content)."""
    key = _key(geometry)
    if key is not None and key in _COVERS:
        return _COVERS[key]
    cover = _cover(geometry)
    if key is not None:
        _COVERS[key] = cover
    return cover


def _cover(geometry: coal.CollisionGeometry) -> Cover:
    geometry.computeLocalAABB()
    box = geometry.aabb_local
    lo, hi = np.array(box.min_, dtype=float), np.array(box.max_, dtype=float)
    swept = float(getattr(geometry, "getSweptSphereRadius", lambda: 0.0)())
    center, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    radius = _coarse_radius(geometry, center, half) + swept
    pieces = _pieces(geometry, lo, hi - lo)
    fine_c = 0.5 * (pieces[:, 0] + pieces[:, 1])
    fine_r = 0.5 * np.linalg.norm(pieces[:, 1] - pieces[:, 0], axis=1) + swept
    if not len(fine_c):  # an empty geometry (none seen): its coarse sphere stands for it
        fine_c, fine_r = center[None, :], np.array([radius])
    k = int(np.argmax(half))  # every point of the box is within the others' hypot of the axis
    ends = np.array([center, center])
    ends[0, k] -= half[k]
    ends[1, k] += half[k]
    cap = float(np.hypot(*np.delete(half, k))) + swept
    return Cover(center, half + swept, radius, fine_c, fine_r, ends, cap)


def sphere_box(
    c: np.ndarray, r: np.ndarray, o: np.ndarray, R: np.ndarray, h: np.ndarray
) -> np.ndarray:
    """Lower bound [m] on the distance of spheres to boxes; negative when they overlap.

    Centres c (3, ...), radii r (...); box centres o (3, ...), half sizes h (3, ...) and
    axes R (3, 3, ...) whose columns R[:, i] are the box's axes in c's frame; every
    argument broadcast over the trailing axes (pairs, samples)."""
    d = c - o
    out = np.zeros(np.broadcast_shapes(d.shape[1:], R.shape[2:], h.shape[1:]))
    for i in range(3):  # the offset along each box axis, beyond the half size
        x = d[0] * R[0, i]
        x += d[1] * R[1, i]
        x += d[2] * R[2, i]
        np.abs(x, out=x)
        x -= h[i]
        np.maximum(x, 0.0, out=x)
        x *= x
        out += x
    np.sqrt(out, out=out)
    out -= r
    return out


def capsule_capsule(
    a0: np.ndarray,
    a1: np.ndarray,
    ra: np.ndarray | float,
    b0: np.ndarray,
    b1: np.ndarray,
    rb: np.ndarray | float,
) -> np.ndarray:
    """Lower bound [m] on the distance of capsules a (segment a0-a1, radius ra) and b: the
    distance of their segments less both radii. Ends (3, ...), radii (...). The closest
    points of two segments (Ericson, Real-Time Collision Detection, 5.1.9), each parameter
    clamped onto its segment; a segment of zero length is its point."""
    d1, d2, r = a1 - a0, b1 - b0, a0 - b0
    aa, ee = (d1 * d1).sum(axis=0), (d2 * d2).sum(axis=0)
    f, c = (d2 * r).sum(axis=0), (d1 * r).sum(axis=0)
    b = (d1 * d2).sum(axis=0)
    tiny = 1e-300
    denom = aa * ee - b * b
    # s on a's segment: from the lines' closest points where they are not parallel, else 0
    s = np.where(denom > tiny * (aa * ee + tiny), (b * f - c * ee) / np.maximum(denom, tiny), 0.0)
    s = np.where(aa > tiny, np.clip(s, 0.0, 1.0), 0.0)
    t = np.where(ee > tiny, (b * s + f) / np.maximum(ee, tiny), 0.0)
    # t clamped; s recomputed for the clamped t, clamped again
    lo, hi = t < 0.0, t > 1.0
    t = np.clip(t, 0.0, 1.0)
    s = np.where(lo, np.clip(-c / np.maximum(aa, tiny), 0.0, 1.0), s)
    s = np.where(hi, np.clip((b - c) / np.maximum(aa, tiny), 0.0, 1.0), s)
    s = np.where(aa > tiny, s, 0.0)
    gap = a0 + d1 * s - b0 - d2 * t
    out: np.ndarray = np.sqrt((gap * gap).sum(axis=0)) - ra - rb
    return out
