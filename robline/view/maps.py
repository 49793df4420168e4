"""The local maps as arrows to draw: the robot's error the camera saw at each feature, the
map's own error at the same looks, and the map's field over its board.

All three are the planar flange error of `robline.compensation.model`, eq. (1)'s
delta = (dx, dy) [m] in the base frame m, drawn in world from where it applies, scaled
(`auto_magnify`: the longest arrow most of the field's spacing) so that it shows on a
board:

- **seen** (`kind` "seen"), at each mapped feature: the mean over its in-focus looks of
  the miss the nominal model leaves, eq. (3)'s r_k = (p_i - p_k - a_k)_xy, with p_i the
  feature and T_e_v the camera as the database held them when the map was made (the
  revision before it), a_k = R_k (R_e_v v_k + p_e_v) the lever to the dot seen. The arrow's
  tip, seen from the feature, is the robot's error there;
- **map**, at each feature: what the map predicts the camera saw at the same looks, eq. (3)
  with the map's delta (`predict`) and its camera lever correction (eps, psi: the lever
  a_k' of the camera as the map has it), r_k = delta_xy + (Rz(dtheta) a_k' - a_k)_xy;
- **field**, on a grid over the region's footprint ([0, size] of its x, y) at the height of
  its features: the map's delta for the camera over each point, at the orientation and on
  the arm branch of the map's first look (the nominal IK, seeded there); a point the arm
  cannot reach so is left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from robline.calibration.local_map.result import LocalMapResult, MapReading
from robline.calibration.registry import result_of
from robline.cell.db import CellDatabase
from robline.cell.snapshot import Snapshot
from robline.cell.spec import BASE, FLANGE, WORLD
from robline.compensation.correct import predict
from robline.compensation.model import as_map
from robline.errors import IKError, LocalMapError, RoblineError
from robline.geometry import se3
from robline.robot.error_jacobian import ErrorJacobian
from robline.robot.ik import make_solver
from robline.robot.model import RobotModel

__all__ = ["ARROW_SPAN", "FIELD_GRID", "Arrow", "auto_magnify", "map_arrows", "nice_factor"]

FIELD_GRID = (7, 5)  #: the field's points along the region's x and y
ARROW_SPAN = 0.8  #: the longest arrow drawn spans this share of the field's spacing


@dataclass(frozen=True)
class Arrow:
    """A vector drawn from `start` (world [m]): `vector` [m] as drawn (magnified), `value`
    its true length [m], `kind` what it is (seen, map, field), `label` what a hover shows."""

    start: np.ndarray
    vector: np.ndarray
    value: float
    kind: str
    label: str


class _Maps:
    """What every map's arrows need: the robot, its IK, its error Jacobian (made once)."""

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self.solver = make_solver(robot)
        self._jac: ErrorJacobian | None = None

    def delta(self, model: dict[str, Any], q: np.ndarray, point_e: np.ndarray) -> np.ndarray:
        """The map's (dx, dy, dtheta) [m, m, rad] at joints q for a point of the tool [m]."""
        if model.get("coordinates") == "kinematic" and self._jac is None:
            self._jac = ErrorJacobian(self.robot)
        T_m_e = self.robot.fk(q)
        return np.asarray(predict(model, T_m_e, q, jacobian=self._jac, point_e=point_e))


def _lever(T_m_e: np.ndarray, T_e_v: np.ndarray, v: tuple[float, float]) -> np.ndarray:
    """a = R (R_e_v v + p_e_v): from the flange to the dot seen at v, base axes [m]."""
    return T_m_e[:3, :3] @ (T_e_v[:3, :3] @ np.array([v[0], v[1], 0.0]) + T_e_v[:3, 3])


def _arrow(
    T_w_m: np.ndarray, at_m: np.ndarray, d_m: np.ndarray, k: float, kind: str, label: str
) -> Arrow:
    start = (T_w_m @ np.append(at_m, 1.0))[:3]
    d_w = T_w_m[:3, :2] @ d_m  # the base frame's x, y axes in world
    value = float(np.linalg.norm(d_m))
    return Arrow(start, k * d_w, value, kind, f"{label}: {value * 1e3:.4f} mm")


def _one_map(
    maps: _Maps,
    r: LocalMapResult,
    model: dict[str, Any] | None,
    before: Snapshot,
    snap: Snapshot,
    k: float,
) -> list[Arrow]:
    out: list[Arrow] = []
    T_w_m = snap.resolve(WORLD, BASE)
    T_e_v = before.resolve(FLANGE, r.camera)
    looks = [rd for rd in r.readings if rd.depth == 0.0]  # in focus: the error is seen
    seen: dict[str, list[np.ndarray]] = {}
    mapped: dict[str, list[np.ndarray]] = {}
    T_e_v_map = as_map(model).camera_tcf(r.camera, T_e_v) if model is not None else T_e_v
    for rd in looks:
        q = np.asarray(rd.q, dtype=float)
        T_m_e = maps.robot.fk(q)
        p_i = before.resolve(BASE, rd.feature)[:3, 3]
        a_k = _lever(T_m_e, T_e_v, rd.v)
        seen.setdefault(rd.feature, []).append((p_i - T_m_e[:3, 3] - a_k)[:2])
        if model is not None:  # eq. (3) as the map predicts it: its delta, its camera lever
            d = maps.delta(model, q, T_e_v[:3, 3])
            a_map = se3.rot_z(float(d[2])) @ _lever(T_m_e, T_e_v_map, rd.v)
            mapped.setdefault(rd.feature, []).append(d[:2] + (a_map - a_k)[:2])
    for kind, vectors in (("seen", seen), ("map", mapped)):
        what = "the robot's error seen by the camera" if kind == "seen" else f"the {r.model} map"
        for feature, v in vectors.items():
            try:
                at = snap.resolve(BASE, feature)[:3, 3]
            except RoblineError:
                continue  # a feature gone since
            label = f"{feature} ({r.region}, {len(v)} looks), {what}"
            out.append(_arrow(T_w_m, at, np.mean(v, axis=0), k, kind, label))
    if model is None or not looks:
        return out
    out += _field(maps, r, model, snap, looks[0], T_e_v, k)
    return out


def _field(
    maps: _Maps,
    r: LocalMapResult,
    model: dict[str, Any],
    snap: Snapshot,
    first: MapReading,
    T_e_v: np.ndarray,
    k: float,
) -> list[Arrow]:
    """The map's delta on a grid over the region (module docstring)."""
    out: list[Arrow] = []
    size = snap.frame(r.region).attrs.get("size")
    if not (isinstance(size, (list, tuple)) and len(size) == 2):
        return out
    T_m_region = snap.resolve(BASE, r.region)
    q0 = np.asarray(first.q, dtype=float)
    T_m_v0 = maps.robot.fk(q0) @ T_e_v
    height = float(np.mean([snap.resolve(BASE, f)[2, 3] for f in r.features]))
    T_w_m = snap.resolve(WORLD, BASE)
    nx, ny = FIELD_GRID
    for x in np.linspace(0.05, 0.95, nx) * float(size[0]):  # the footprint [0, size]
        for y in np.linspace(0.05, 0.95, ny) * float(size[1]):
            p = (T_m_region @ np.array([x, y, 0.0, 1.0]))[:3]
            p[2] = height
            T_m_v = T_m_v0.copy()
            T_m_v[:3, 3] = p
            try:
                q = maps.solver.solve_tcf(T_m_v, T_e_v, seed=q0).q
                d = maps.delta(model, q, T_e_v[:3, 3])[:2]
            except (IKError, LocalMapError):
                continue
            label = f"the {r.model} map of {r.region} at ({x * 1e3:.0f}, {y * 1e3:.0f}) mm"
            out.append(_arrow(T_w_m, p, d, k, "field", label))
    return out


def nice_factor(x: float) -> float:
    """The largest of 1, 2, 5 x 10^n not above `x` (at least 1): a magnification to read."""
    if not (math.isfinite(x) and x > 1.0):
        return 1.0
    n = 10.0 ** math.floor(math.log10(x))
    return max(m * n for m in (1.0, 2.0, 5.0) if m * n <= x)


def auto_magnify(arrows: list[Arrow], snap: Snapshot) -> float:
    """The magnification at which the longest arrow spans `ARROW_SPAN` of the field grid's
    spacing on the smallest mapped region (`nice_factor`; 1 with no arrow)."""
    longest = max((a.value for a in arrows), default=0.0)
    sizes = [
        float(
            min(
                np.asarray(snap.frame(f.name).attrs["size"], dtype=float)
                / (np.array(FIELD_GRID) - 1)
            )
        )
        for f in snap.frames.values()
        if f.kind == "region" and isinstance(f.attrs.get("size"), (list, tuple))
    ]
    if longest <= 0.0 or not sizes:
        return 1.0
    return nice_factor(ARROW_SPAN * 0.9 * min(sizes) / longest)


def map_arrows(db: CellDatabase, robot: RobotModel, snap: Snapshot, k: float) -> list[Arrow]:
    """Every local map's arrows at the scene's revision (module docstring), each region's
    latest map; `k` the magnification."""
    latest: dict[str, tuple[int, LocalMapResult]] = {}
    for rev in db.history():
        if rev.source == "calibration" and rev.id <= snap.revision:
            r = result_of(rev.data)
            if isinstance(r, LocalMapResult):
                latest[r.region] = (rev.id, r)
    maps = _Maps(robot)
    out: list[Arrow] = []
    for region, (rev_id, r) in latest.items():
        model = db.region_model(region, snap.revision)
        out += _one_map(maps, r, model, db.snapshot(rev_id - 1), snap, k)
    return out
