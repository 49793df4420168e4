"""The bodies of a collision world as the certified check bounds them: each geometry's volumes,
where the world has placed it, and the pairs of robot bodies proven apart.

`Bodies` keeps, for every geometry of the world's Pinocchio geometry model, its
bounding volumes (bounds.py) in its own joint's frame (moving) or in the base frame
(static), updated by `place` when the world moves or changes one; `placed` takes a
snapshot of them with the pairs checked; `never` answers, once per robot and pair
placement, whether two robot bodies can meet anywhere in the joint limits
(reach.py); `centres` and `segments` put the moving bodies at many samples at
once; `collides` is coal's narrowphase of some pairs at one configuration.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import coal
import numpy as np
import pinocchio as pin

from robline.robot.chain import JointFrames
from robline.robot.collision.batch import Batch, Placed
from robline.robot.collision.bounds import Cover, cover_of
from robline.robot.collision.reach import chain_of, levers, never_within

__all__ = ["Bodies"]

#: the arrays a `Placed` snapshot shares with `Bodies` until the next `place`
_SNAPSHOT_ARRAYS = (
    "_points",
    "_r",
    "_cap_r",
    "_so",
    "_sR",
    "_sh",
    "_slo",
    "_shi",
    "_place_R",
    "_place_t",
    "_rho",
    "_cap_rho",
)

#: `never_within` answers, by robot model, the pair's two capsules as placed and threshold
_NEVER: dict[tuple[bytes, bytes, float], bool] = {}


class Bodies:
    """The bounding volumes of a geometry model's objects as the world places them, for the
    bounds of `robline.robot.collision.near` and `Sweep.candidates`.

    `first`, `second`: the geometries of each collision pair, in the geometry model's pair
    order; `held`: the geometries of held parts (a new placement at every pick). Call
    `place(g)` whenever geometry g's placement or geometry changes."""

    def __init__(
        self,
        frames: JointFrames,
        gm: pin.GeometryModel,
        first: np.ndarray,
        second: np.ndarray,
        held: Iterable[int] = (),
    ) -> None:
        self.frames, self.gm = frames, gm
        self.held = frozenset(int(g) for g in held)  # placed anew at every pick: no `never`
        n = len(gm.geometryObjects)
        self.joint = np.array([int(o.parentJoint) for o in gm.geometryObjects], dtype=int)
        self.first, self.second = np.asarray(first, dtype=int), np.asarray(second, dtype=int)
        moving = self.joint > 0
        # the moving geometries by joint, so that each joint's are one slice of the rows
        self.moving = np.array(
            sorted(np.flatnonzero(moving), key=lambda g: (self.joint[g], g)), dtype=int
        )
        self.static = np.flatnonzero(~moving)
        self.row = np.full(n, -1)  # a moving geometry's row in the moving arrays
        self.row[self.moving] = np.arange(len(self.moving))
        self.srow = np.full(n, -1)  # a static geometry's row in the static arrays
        self.srow[self.static] = np.arange(len(self.static))
        fm = moving[self.first]
        self.ms = fm != moving[self.second]  # one moving and one static (never two static)
        self.pm = np.where(fm, self.first, self.second)  # the moving one of a pair
        self.ps = np.where(fm, self.second, self.first)  # the static one (or the other moving)
        self.mjoint = self.joint[self.moving]
        self.pair_of = np.full((n, n), -1)  # the pair of two geometries, either order
        self.pair_of[self.first, self.second] = np.arange(len(self.first))
        self.pair_of[self.second, self.first] = np.arange(len(self.first))
        self.mm = np.flatnonzero(~self.ms)  # the pairs of two moving geometries
        self._groups = [
            (
                int(j),
                slice(
                    int(np.searchsorted(self.mjoint, j)),
                    int(np.searchsorted(self.mjoint, j, "right")),
                ),
            )
            for j in sorted(set(self.mjoint.tolist()))
        ]
        self._covers: dict[int, Cover] = {}
        self._geometry: dict[int, coal.CollisionGeometry] = {}
        g, s = len(self.moving), len(self.static)
        self._points, self._r, self._cap_r = np.zeros((g, 3, 3)), np.zeros(g), np.zeros(g)
        self._fine: list[tuple[np.ndarray, np.ndarray]] = [(np.zeros((0, 3)), np.zeros(0))] * g
        self._so, self._sR, self._sh = np.zeros((3, s)), np.zeros((3, 3, s)), np.zeros((3, s))
        self._slo, self._shi = np.zeros((3, s)), np.zeros((3, s))
        self._place_R, self._place_t = np.zeros((n, 3, 3)), np.zeros((n, 3))
        nq = frames.model.nq
        self._rho, self._cap_rho = np.zeros((g, nq)), np.zeros((g, nq))
        self._placed: Placed | None = None
        self._shared = False  # a Placed holds the arrays
        self._data = frames.model.createData()
        self._lever_cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
        for gid in range(n):
            self.place(gid)
        model = frames.model
        self._model_key = (
            b"".join(
                np.asarray(x, dtype=float).tobytes()
                for x in (
                    [M.homogeneous for M in model.jointPlacements],
                    model.lowerPositionLimit,
                    model.upperPositionLimit,
                    [float(p) for p in model.parents],
                )
            )
            + "".join(j.shortname() for j in model.joints).encode()
        )

    def pays(self, placed: Placed, threshold: float) -> bool:
        """True if the bounds can clear every pair of two robot bodies checked in `placed`
        (each certified apart over the joint limits, `never`; held parts aside). An arm whose
        links stay near one another (a UR5's wrist) cannot have them cleared by capsules at
        any sample, and its paths are cheaper to check densely."""
        return all(
            self.never(int(k), placed, threshold)
            for k in self.mm.tolist()
            if placed.on[k]
            and int(self.pm[k]) not in self.held
            and int(self.ps[k]) not in self.held
        )

    def never(self, pair: int, placed: Placed, threshold: float) -> bool:
        """True if the two moving geometries of `pair`, as placed, cannot come within
        `threshold` [m] anywhere in the joint limits (`reach.never_within`, cached)."""
        if pair in placed.never:
            return placed.never[pair]
        a, b = int(self.pm[pair]), int(self.ps[pair])
        if a in self.held or b in self.held:
            return False  # a held part: each grip is new, the bisection would not pay
        ra, rb = self.row[a], self.row[b]
        capsules = np.concatenate(
            [
                placed.points[ra, 1:].ravel(),
                placed.points[rb, 1:].ravel(),
                [placed.cap_r[ra], placed.cap_r[rb], self.joint[a], self.joint[b]],
            ]
        ).tobytes()
        key = (self._model_key, capsules, threshold)
        if key not in _NEVER:
            _NEVER[key] = never_within(
                self.frames,
                int(self.joint[a]),
                placed.points[ra, 1:],
                float(placed.cap_r[ra]),
                int(self.joint[b]),
                placed.points[rb, 1:],
                float(placed.cap_r[rb]),
                threshold,
            )
        placed.never[pair] = _NEVER[key]
        return _NEVER[key]

    def cover(self, gid: int) -> Cover:
        """The bounding volumes of geometry `gid` in its own frame (once per geometry object)."""
        geometry = self.gm.geometryObjects[gid].geometry
        if self._geometry.get(gid) is not geometry:
            self._covers[gid] = cover_of(geometry)
            self._geometry[gid] = geometry
        return self._covers[gid]

    def place(self, gid: int) -> None:
        """Read geometry `gid`'s placement and geometry again (the world changed them)."""
        gid = int(gid)
        M = self.gm.geometryObjects[gid].placement
        R, t = M.rotation, M.translation
        cv = self.cover(gid)
        if self._shared:  # a snapshot holds the arrays: change copies of them
            for name in _SNAPSHOT_ARRAYS:
                setattr(self, name, getattr(self, name).copy())
            self._shared = False
        self._placed = None
        self._place_R[gid], self._place_t[gid] = R, t
        if self.joint[gid] > 0:
            i = self.row[gid]
            self._points[i, 0] = R @ cv.center + t
            self._points[i, 1:] = cv.ends @ R.T + t
            self._r[i], self._cap_r[i] = cv.radius, cv.capsule_radius
            self._fine[i] = (cv.fine_centers @ R.T + t, cv.fine_radii)
            self._rho[i], self._cap_rho[i] = self._levers(i)
        else:
            i = self.srow[gid]
            self._so[:, i], self._sR[:, :, i], self._sh[:, i] = R @ cv.center + t, R, cv.half
            ext = np.abs(R) @ cv.half
            self._slo[:, i], self._shi[:, i] = self._so[:, i] - ext, self._so[:, i] + ext

    def _levers(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """(nq,) each: how fast moving geometry row i's coarse sphere and capsule, as placed
        now, move per unit of each joint (`reach.levers`; inf where a joint is not read)."""
        key = self._points[i].tobytes() + np.array([self._r[i], self.mjoint[i]]).tobytes()
        if key not in self._lever_cache:
            model = self.frames.model
            chain = chain_of(model, int(self.mjoint[i]))
            iq = [int(model.joints[k].idx_q) for k in chain]
            out = []
            for pts, radius in (
                (self._points[i, :1], float(self._r[i])),
                (self._points[i, 1:], 0.0),
            ):
                rho = levers(model, chain, pts, radius)
                row = np.full(model.nq, np.inf)  # a joint it cannot bound: no sample skipped
                if rho is not None:
                    row[:] = 0.0
                    row[iq] = rho
                out.append(row)
            self._lever_cache[key] = (out[0], out[1])
        return self._lever_cache[key]

    def placed(self, on: np.ndarray, enabled: np.ndarray) -> Placed:
        """The bodies as placed now, with the pairs checked `on` (K,) and the geometries in use
        `enabled` (n,) (the same object until either changes or a `place`)."""
        p = self._placed
        if p is None or not (np.array_equal(p.on, on) and np.array_equal(p.enabled, enabled)):
            p = self._placed = Placed(
                self._points,
                self._r,
                self._cap_r,
                tuple(self._fine),
                self._so,
                self._sR,
                self._sh,
                self._slo,
                self._shi,
                self._place_R,
                self._place_t,
                self._rho,
                self._cap_rho,
                on.copy(),
                enabled.copy(),
            )
            self._shared = True
        return p

    def _points_at(
        self, b: Batch, R: np.ndarray, t: np.ndarray, samples: np.ndarray, which: slice
    ) -> np.ndarray:
        """(3, G, P, M): moving geometries' bounding points `which` (of the centre and the two
        capsule ends) at batch samples `samples`, whose joint frames are R, t: one product
        per joint as the last snapshot places the bodies, then, where an earlier snapshot
        holds, the bodies it places otherwise."""
        n = len(samples)
        base = b.snaps[-1].points[:, which]  # (G, P, 3)
        out = np.empty((3, len(self.moving), base.shape[1], n))
        for j, rows in self._groups:
            pts = base[rows].reshape(-1, 3)
            out[:, rows] = (np.matmul(pts, R[j]) + t[j][:, None, :]).reshape(
                3, -1, base.shape[1], n
            )
        snap_of = b.sid[b.path_of[samples]]
        for k, snap in enumerate(b.snaps[:-1]):
            moved = np.flatnonzero((snap.points[:, which] != base).any(axis=(1, 2)))
            at = np.flatnonzero(snap_of == k) if len(moved) else moved
            for i in moved.tolist() if len(at) else []:
                j = self.mjoint[i]
                placed = np.matmul(snap.points[i, which], R[j][:, :, at]) + t[j][:, None, at]
                out[:, i, :, at] = placed.transpose(2, 0, 1)
        return out

    def segments(
        self, b: Batch, R: np.ndarray, t: np.ndarray, samples: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) (3, G, M): the box of every moving geometry's capsule segment at batch
        samples `samples`, whose joint frames are R, t (as `centres` gives them)."""
        E = self._points_at(b, R, t, samples, slice(1, 3))
        return E.min(axis=2), E.max(axis=2)

    def centres(self, b: Batch, samples: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(3, G, M): every moving geometry's coarse centre at batch samples `samples`, and the
        joint frames there (R, t)."""
        R, t = self.frames.frames(b.Q[samples])
        return self._points_at(b, R, t, samples, slice(0, 1))[:, :, 0], R, t

    # ---- the exact check of a sample the bounds leave ------------------------------------------

    def collides(
        self, q: np.ndarray, pairs: Sequence[int], placed: Placed, gd: pin.GeometryData
    ) -> bool:
        """Coal's narrowphase (Pinocchio's `computeCollision`, the pair's own request) of
        `pairs` at configuration q, the geometries placed as in `placed`."""
        model = self.frames.model
        pin.forwardKinematics(model, self._data, np.asarray(q, dtype=float))
        for k in pairs:
            for g in (int(self.first[k]), int(self.second[k])):
                gd.oMg[g] = self._data.oMi[int(self.joint[g])] * pin.SE3(
                    placed.place_R[g], placed.place_t[g]
                )
            if pin.computeCollision(self.gm, gd, int(k)):
                return True
        return False
