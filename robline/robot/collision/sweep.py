"""Paths' candidate colliding samples from certified bounds, not an exact check at every sample.

`Sweep.candidates(queries, threshold)` takes one path or many (each its
configurations Q (N, nq), the collision pairs checked on it, and the bodies as
placed when it was asked, `Placed`) and returns the (path, sample, pair)s at
which the pair may come within `threshold`: at every other sample each pair is
certified farther apart (bounds.py). Only those are checked exactly
(`CollisionWorld.check_path`, `CollisionWorld.deferring`). All the paths are
bounded together, every array with the samples as its last, contiguous axis, so
the cost is a few hundred numpy calls for a whole plan, not per path:

1. every joint frame at every sample (`JointFrames`), then the points each moving
   geometry is bounded by (its coarse sphere's centre and its capsule's ends),
   one matrix product per joint and placement;
2. a moving geometry against a static one: per path, the moving one's swept box
   (its coarse sphere over the path's samples) against the static one's box in
   the base frame, so that a static body no swept box reaches is not looked at
   again; then, per sample, the coarse sphere against the static body's oriented
   box; where that does not clear the pair, the moving body's fine spheres;
3. two moving geometries: their coarse spheres, then their capsules, per sample.

A pair is cleared where its bound exceeds the threshold the world passes
(`margin + GJK_SLACK + COLLISION_BOUND_SLACK`), the distance under which the
exact check calls it colliding: no colliding sample is passed over, which the
tests prove against the dense check on every shipped task and on random motions.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin

from robline.robot.chain import JointFrames
from robline.robot.collision.bounds import (
    Cover,
    capsule_capsule,
    cover_of,
    sphere_box,
)
from robline.robot.collision.reach import chain_of, levers, never_within

__all__ = ["Candidates", "PathQuery", "Placed", "Sweep"]

#: `never_within` answers, by robot model, the pair's two capsules as placed and threshold
_NEVER: dict[tuple[bytes, bytes, float], bool] = {}


@dataclass(frozen=True)
class Placed:
    """Every geometry's bounding volumes as placed at one moment [m]. Moving geometries (rows
    of `Sweep.moving`), in their joint's frame: `points` (G, 3, 3) their coarse centre and
    capsule ends, radii `r` and `cap_r` (G,), `fine` centres and radii; static ones (rows of
    `Sweep.static`), in the base frame: box centres `so`, axes `sR`, half sizes `sh`,
    AABB `slo`, `shi` (3, [3,] S); every placement `place_R`, `place_t` (n, 3, 3), (n, 3);
    `rho`, `cap_rho` (G, nq): how fast [m/rad | 1] a moving geometry's coarse sphere and
    capsule can move per unit of each joint (`reach.levers`); `on`, `enabled`."""

    points: np.ndarray
    r: np.ndarray
    cap_r: np.ndarray
    fine: tuple[tuple[np.ndarray, np.ndarray], ...]
    so: np.ndarray
    sR: np.ndarray
    sh: np.ndarray
    slo: np.ndarray
    shi: np.ndarray
    place_R: np.ndarray
    place_t: np.ndarray
    rho: np.ndarray
    cap_rho: np.ndarray
    #: (K,): the pairs checked (before a path's own ignored ones); (n,): the geometries in use
    on: np.ndarray
    enabled: np.ndarray
    #: `Sweep.never`'s answers for this snapshot, by pair
    never: dict[int, bool] = field(default_factory=dict, compare=False)


@dataclass(frozen=True)
class PathQuery:
    """A path to bound: configurations `Q` (N, nq) [rad|m], the bodies as placed and the pairs
    checked when it was asked (`placed.on`), less the pairs it may touch (`ignored`,
    indices)."""

    Q: np.ndarray
    ignored: np.ndarray
    placed: Placed


@dataclass(frozen=True)
class Candidates:
    """(path, sample, pair) triples not cleared, sorted by path then sample; `sample` is the
    sample's index in its own path."""

    path: np.ndarray
    sample: np.ndarray
    pair: np.ndarray

    def samples_of(self, path: int) -> list[int]:
        """The distinct candidate samples of one path, ascending."""
        return sorted(set(self.sample[self.path == path].tolist()))


def _ragged(starts: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(owner, index): for ranges [starts[e], starts[e] + counts[e]), every index in them and
    the range it belongs to, without a Python loop."""
    total = int(counts.sum())
    owner = np.repeat(np.arange(len(counts)), counts)
    offset = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
    return owner, starts[owner] + offset


#: a static body wider than this [m] in x or y is tested against every block (the table, the
#: boards); the others are found by a sweep along x
LARGE = 0.1
#: at most this many samples a block: the bounds are taken at each block's middle sample,
#: each body grown by how far it can move within the block; only a block they do not clear
#: is bounded sample by sample (conservative advancement over steps)
BLOCK = 16
#: a path's blocks are as long as keeps that growth within this [m] (a fast joint move gets
#: short blocks, a slow line long ones)
BLOCK_REACH = 0.03


class _Batch:
    """The paths of one `Sweep.candidates` call laid end to end, cut into blocks."""

    def __init__(
        self, queries: Sequence[PathQuery], counts: np.ndarray, npairs: int, lever: np.ndarray
    ) -> None:
        """`lever` (nq,): how fast [m/rad | 1] any moving body moves per unit of each joint."""
        self.Q = np.concatenate([q.Q for q in queries])
        self.starts = np.r_[0, np.cumsum(counts)[:-1]]
        self.snaps: list[Placed] = []  # distinct snapshots; consecutive paths mostly share one
        self.sid = np.empty(len(queries), dtype=int)
        for p, q in enumerate(queries):
            if not self.snaps or self.snaps[-1] is not q.placed:
                self.snaps.append(q.placed)
            self.sid[p] = len(self.snaps) - 1
        self.path_of = np.repeat(np.arange(len(queries)), counts)
        # each path's block length: its fastest step (the bodies' reach per sample) times half
        # a block within BLOCK_REACH
        step = np.zeros(len(self.Q))
        step[1:] = np.abs(np.diff(self.Q, axis=0)) @ lever
        step[self.starts] = 0.0
        fastest = np.maximum.reduceat(step, self.starts)
        length = np.clip(np.floor(2.0 * BLOCK_REACH / np.maximum(fastest, 1e-12)), 1, BLOCK)
        length = length.astype(int)
        self.path_blocks = -(-counts // length)
        self.path_block_start = np.r_[0, np.cumsum(self.path_blocks)[:-1]]
        self.block_path, offset = _ragged(np.zeros(len(queries), dtype=int), self.path_blocks)
        self.block_starts = self.starts[self.block_path] + length[self.block_path] * offset
        ends = np.minimum(
            self.block_starts + length[self.block_path], (self.starts + counts)[self.block_path]
        )
        self.block_counts = ends - self.block_starts
        self.keys = (self.block_starts + ends - 1) // 2
        block_of = np.repeat(np.arange(len(self.block_starts)), self.block_counts)
        # (nq, B): each joint's largest change from the block's middle sample
        self.delta = np.maximum.reduceat(
            np.abs(self.Q - self.Q[self.keys[block_of]]), self.block_starts, axis=0
        ).T
        self._stacks: dict[str, np.ndarray] = {}
        path = np.repeat(np.arange(len(queries)), [len(q.ignored) for q in queries])
        keys = path * npairs + np.concatenate([q.ignored for q in queries] + [np.zeros(0, int)])
        self._ignored, self._npairs = np.sort(keys.astype(int)), npairs

    def ignores(self, path: np.ndarray, pair: np.ndarray) -> np.ndarray:
        """Whether each (path, pair) is one the path may touch (its `ignored`)."""
        keys = path * self._npairs + pair
        at = np.searchsorted(self._ignored, keys)
        hit = at < len(self._ignored)
        hit[hit] = self._ignored[at[hit]] == keys[hit]
        return hit

    def stack(self, name: str) -> np.ndarray:
        """One field of every snapshot, stacked along a first axis."""
        if name not in self._stacks:
            self._stacks[name] = np.stack([getattr(s, name) for s in self.snaps])
        return self._stacks[name]


class Sweep:
    """The bounding volumes of a geometry model's objects, for `candidates` (module docstring).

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
            for j in np.unique(self.mjoint)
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
            self._points, self._so, self._sR, self._sh = (
                self._points.copy(),
                self._so.copy(),
                self._sR.copy(),
                self._sh.copy(),
            )
            self._slo, self._shi, self._r, self._cap_r = (
                self._slo.copy(),
                self._shi.copy(),
                self._r.copy(),
                self._cap_r.copy(),
            )
            self._place_R, self._place_t = self._place_R.copy(), self._place_t.copy()
            self._rho, self._cap_rho = self._rho.copy(), self._cap_rho.copy()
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

    # ---- bounding ---------------------------------------------------------------------------

    def candidates(self, queries: Sequence[PathQuery], threshold: float) -> Candidates:
        """The (path, sample, pair)s of `queries` whose bound does not clear `threshold` [m]."""
        empty = np.zeros(0, dtype=int)
        counts = np.array([len(q.Q) for q in queries], dtype=int)
        if not len(queries) or not counts.sum():
            return Candidates(empty, empty, empty)
        lever = np.max([q.placed.rho.max(axis=0) for q in queries], axis=0)
        b = _Batch(queries, counts, len(self.first), np.where(np.isfinite(lever), lever, 0.0))
        found = [self._static(b, threshold), self._moving(b, threshold)]
        fp = np.concatenate([f[0] for f in found])
        fs = np.concatenate([f[1] for f in found])
        fk = np.concatenate([f[2] for f in found])
        order = np.lexsort((fk, fs, fp))
        fp, fs, fk = fp[order], fs[order], fk[order]
        return Candidates(fp, fs - b.starts[fp], fk)

    def _segments(
        self, b: _Batch, R: np.ndarray, t: np.ndarray, samples: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) (3, G, M): the box of every moving geometry's capsule segment at batch
        samples `samples`, whose joint frames are R, t (as `_centres` gives them): one product
        per joint as the last snapshot places the bodies, then the bodies placed otherwise."""
        n = len(samples)
        E = np.empty((3, len(self.moving), 2, n))
        base = b.snaps[-1].points[:, 1:]  # (G, 2, 3)
        for j, rows in self._groups:
            ends = base[rows].reshape(-1, 3)
            E[:, rows] = (np.matmul(ends, R[j]) + t[j][:, None, :]).reshape(3, -1, 2, n)
        snap_of = b.sid[b.path_of[samples]]
        for k, snap in enumerate(b.snaps[:-1]):
            moved = np.flatnonzero((snap.points[:, 1:] != base).any(axis=(1, 2)))
            at = np.flatnonzero(snap_of == k) if len(moved) else moved
            for i in moved.tolist() if len(at) else []:
                j = self.mjoint[i]
                E[:, i, :, at] = (
                    np.matmul(snap.points[i, 1:], R[j][:, :, at]) + t[j][:, None, at]
                ).transpose(2, 0, 1)
        return E.min(axis=2), E.max(axis=2)

    def _centres(self, b: _Batch, samples: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(3, G, M): every moving geometry's coarse centre at batch samples `samples`, one
        matrix product per joint as the last snapshot places the bodies, then those placed
        otherwise where an earlier snapshot holds; and the joint frames there (R, t)."""
        R, t = self.frames.frames(b.Q[samples])
        C = np.empty((3, len(self.moving), len(samples)))
        base = b.snaps[-1].points[:, 0]
        for j, rows in self._groups:
            np.matmul(base[rows], R[j], out=C[:, rows])
            C[:, rows] += t[j][:, None, :]
        snap_of = b.sid[b.path_of[samples]]
        for k, snap in enumerate(b.snaps[:-1]):
            moved = np.flatnonzero((snap.points[:, 0] != base).any(axis=1))
            at = np.flatnonzero(snap_of == k) if len(moved) else moved
            for i in moved.tolist() if len(at) else []:
                j = self.mjoint[i]
                C[:, i, at] = snap.points[i, 0] @ R[j][:, :, at] + t[j][:, at]
        return C, R, t

    def _static(self, b: _Batch, threshold: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(path, sample in the batch, pair) of the (moving, static) pairs not cleared.

        Per block of samples, each moving geometry in use: its keyframe sphere, grown by how
        far it can move in the block, as a box; the static bodies whose boxes it meets are
        found by a sweep along x over every static box the batch's snapshots hold (the few
        large ones tested against every block), so the work grows with the blocks and the
        bodies near each, not with blocks times bodies."""
        empty = np.zeros(0, dtype=int)
        nsnap = len(b.snaps)
        Ck, Rk, tk = self._centres(b, b.keys)  # (3, G, B)
        kb = b.sid[b.block_path]  # each block's snapshot
        # growth: the largest lever any snapshot gives a body (a held part's differs) - larger
        # grows more, still certified - in one product for all blocks
        rk = b.stack("r")[kb].T + b.stack("rho").max(axis=0) @ b.delta
        used = b.stack("enabled")[:, self.moving][kb].T  # (G, B)
        gq, bq = np.nonzero(used)
        # each query's box: its capsule's segment at the keyframe, grown by its radius, by how
        # far it can move in the block and by the threshold (tighter than the coarse sphere's
        # for a long thin body: a tool, a link)
        seg_lo, seg_hi = self._segments(b, Rk, tk, b.keys)  # (3, G, B)
        grow = b.stack("cap_r")[kb].T + b.stack("cap_rho").max(axis=0) @ b.delta
        r = grow[gq, bq] + threshold
        qlo, qhi = seg_lo[:, gq, bq] - r, seg_hi[:, gq, bq] + r
        # every distinct static box over the snapshots: (static row, first, last snapshot)
        slo, shi = b.stack("slo"), b.stack("shi")  # (nsnap, 3, S)
        same = np.ones((nsnap, slo.shape[2]), dtype=bool)
        same[0] = False
        if nsnap > 1:
            same[1:] = np.all((slo[1:] == slo[:-1]) & (shi[1:] == shi[:-1]), axis=1)
        vk, vs = np.nonzero(~same)  # a version starts at snapshot vk for static row vs
        order = np.lexsort((vk, vs))
        vk, vs = vk[order], vs[order]
        last = np.r_[vk[1:] - 1, 0]
        last[np.r_[vs[1:] != vs[:-1], True]] = nsnap - 1
        vlo, vhi = slo[vk, :, vs].T, shi[vk, :, vs].T  # (3, V)
        big = np.any(vhi[:2] - vlo[:2] > LARGE, axis=0)
        # candidate (query, version): the large ones per path first, then in its blocks; the
        # small ones swept along x
        qi, vi = [], []
        bigv = np.flatnonzero(big)
        if len(bigv):
            q2, v2 = self._large(b, Ck, rk, used, bigv, (vk, vs, last, vlo, vhi), threshold)
            qi.append(q2)
            vi.append(v2)
        small = np.flatnonzero(~big)
        if len(small):  # the queries that reach the small bodies' hull, swept along x
            ulo, uhi = vlo[:, small].min(axis=1), vhi[:, small].max(axis=1)
            reach = np.flatnonzero(np.all((qlo <= uhi[:, None]) & (qhi >= ulo[:, None]), axis=0))
            small = small[np.argsort(vlo[0, small])]
            xs, width = vlo[0, small], float((vhi[0, small] - vlo[0, small]).max())
            a0 = np.searchsorted(xs, qlo[0, reach] - width, "left")
            a1 = np.searchsorted(xs, qhi[0, reach], "right")
            q2, j = _ragged(a0, np.maximum(a1 - a0, 0))
            qi.append(reach[q2])
            vi.append(small[j])
        if not qi:
            return empty, empty, empty
        qv, vv = np.concatenate(qi), np.concatenate(vi)
        kq = kb[bq[qv]]
        meet = np.all((qlo[:, qv] <= vhi[:, vv]) & (qhi[:, qv] >= vlo[:, vv]), axis=0)
        meet &= (vk[vv] <= kq) & (kq <= last[vv])  # that box is the static's at this snapshot
        qv, vv, kq = qv[meet], vv[meet], kq[meet]
        g, srow, blk = gq[qv], vs[vv], bq[qv]
        pair = self.pair_of[self.moving[g], self.static[srow]]
        path = b.block_path[blk]
        ok = pair >= 0
        ok[ok] = b.stack("on")[kq[ok], pair[ok]] & ~b.ignores(path[ok], pair[ok])
        g, srow, blk, kq, pair, path = g[ok], srow[ok], blk[ok], kq[ok], pair[ok], path[ok]
        if not len(g):
            return empty, empty, empty
        so, sR, sh = b.stack("so"), b.stack("sR"), b.stack("sh")
        boxes = so[kq, :, srow].T, sR[kq, :, :, srow].transpose(1, 2, 0), sh[kq, :, srow].T
        close = sphere_box(Ck[:, g, blk], rk[g, blk], *boxes) <= threshold
        # where the coarse sphere does not clear it, the fine spheres grown as much
        grow = rk[g, blk] - b.stack("r")[kq, g]
        close[close] = self._fine_close(
            b,
            Rk,
            tk,
            blk[close],
            g[close],
            kq[close],
            [x[..., close] for x in boxes],
            grow[close],
            threshold,
        )
        g, srow, blk, kq, pair, path = (
            g[close],
            srow[close],
            blk[close],
            kq[close],
            pair[close],
            path[close],
        )
        if not len(g):
            return empty, empty, empty
        # the samples of the blocks not cleared: coarse sphere, then fine spheres
        e, m = _ragged(b.block_starts[blk], b.block_counts[blk])
        samples, inverse = np.unique(m, return_inverse=True)
        C, R, t = self._centres(b, samples)
        ge, ke, se = g[e], kq[e], srow[e]
        boxes = so[ke, :, se].T, sR[ke, :, :, se].transpose(1, 2, 0), sh[ke, :, se].T
        close = sphere_box(C[:, ge, inverse], b.stack("r")[ke, ge], *boxes) <= threshold
        e, m, inverse = e[close], m[close], inverse[close]
        if not len(e):
            return empty, empty, empty
        near = [x[..., close] for x in boxes]
        keep = self._fine_close(b, R, t, inverse, g[e], kq[e], near, np.zeros(len(e)), threshold)
        return path[e[keep]], m[keep], pair[e[keep]]

    def _fine_close(
        self,
        b: _Batch,
        R: np.ndarray,
        t: np.ndarray,
        cols: np.ndarray,
        g: np.ndarray,
        k: np.ndarray,
        boxes: list[np.ndarray],
        grow: np.ndarray,
        threshold: float,
    ) -> np.ndarray:
        """Per entry: moving geometry row g's fine spheres (as snapshot k places them, each grown
        by `grow` [m]) at the frames' column `cols`, against its box (centres, axes, half sizes
        per entry): True where they do not clear it."""
        so, sR, sh = boxes
        out = np.zeros(len(g), dtype=bool)
        nsnap = len(b.snaps)
        key = g * nsnap + k
        for u in np.unique(key).tolist():
            sel = np.flatnonzero(key == u)
            gi, ki = divmod(u, nsnap)
            centres, radii = b.snaps[ki].fine[gi]
            j, c = self.mjoint[gi], cols[sel]
            F = np.matmul(centres, R[j][:, :, c]) + t[j][:, None, c]  # (3, F, n)
            d = sphere_box(
                F,
                radii[:, None] + grow[sel],
                so[:, None, sel],
                sR[:, :, None, sel],
                sh[:, None, sel],
            )
            out[sel] = (d <= threshold).any(axis=0)
        return out

    def _large(
        self,
        b: _Batch,
        Ck: np.ndarray,
        rk: np.ndarray,
        used: np.ndarray,
        bigv: np.ndarray,
        versions: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
        threshold: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(query, version) of the large static versions `bigv` that a moving geometry's block
        box may meet: (path, geometry, version) by the path's swept box first, then its
        blocks. A query is a nonzero of `used` (G, B), in `np.nonzero`'s order; `versions`:
        each version's first snapshot, static row, last snapshot, box low and high."""
        vk, vs, last, vlo, vhi = versions
        npath, G = len(b.starts), len(self.moving)
        lo = np.minimum.reduceat(Ck - rk, b.path_block_start, axis=2) - threshold  # (3, G, P)
        hi = np.maximum.reduceat(Ck + rk, b.path_block_start, axis=2) + threshold
        grid = np.meshgrid(np.arange(npath), np.arange(G), bigv, indexing="ij")
        p, g, v = (x.ravel() for x in grid)
        k = b.sid[p]
        pair = self.pair_of[self.moving[g], self.static[vs[v]]]
        ok = (pair >= 0) & (vk[v] <= k) & (k <= last[v])
        p, g, v, k, pair = p[ok], g[ok], v[ok], k[ok], pair[ok]
        ok = b.stack("on")[k, pair] & ~b.ignores(p, pair)
        ok &= np.all((lo[:, g, p] <= vhi[:, v]) & (hi[:, g, p] >= vlo[:, v]), axis=0)
        p, g, v = p[ok], g[ok], v[ok]
        e, blk = _ragged(b.path_block_start[p], b.path_blocks[p])
        index = np.full(used.shape, -1)
        index[used] = np.arange(int(used.sum()))  # the query of each (geometry, block)
        q = index[g[e], blk]
        keep = q >= 0
        return q[keep], v[e][keep]

    def _ends(
        self, R: np.ndarray, t: np.ndarray, rows: np.ndarray, points: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The capsule ends (3, M) of moving geometries `rows` at frames R (J, 3, 3, M),
        t (J, 3, M), their ends in their joints' frames `points` (M, 2, 3)."""
        j, n = self.mjoint[rows], np.arange(len(rows))
        Rm, tm = R[j, :, :, n], t[j, :, n]  # (M, 3, 3), (M, 3)
        e0 = np.einsum("mij,mj->im", Rm, points[:, 0]) + tm.T
        e1 = np.einsum("mij,mj->im", Rm, points[:, 1]) + tm.T
        return e0, e1

    def _moving(self, b: _Batch, threshold: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(path, sample in the batch, pair) of the pairs of two moving geometries not cleared:
        those that cannot meet anywhere in the joint limits (`never`) left out, then capsules
        at the keyframes grown by how far they can move in their block, then per sample."""
        empty = np.zeros(0, dtype=int)
        if not len(self.mm):
            return empty, empty, empty
        on = b.stack("on")[:, self.mm]  # (nsnap, Kmm)
        never = np.array(
            [
                [
                    self.never(int(k), sn, threshold) if on[i, j] else True
                    for j, k in enumerate(self.mm.tolist())
                ]
                for i, sn in enumerate(b.snaps)
            ],
            dtype=bool,
        ).reshape(len(b.snaps), len(self.mm))
        live = on & ~never
        path, j = np.nonzero(live[b.sid])  # (path, mm pair) checked there
        pair = self.mm[j]
        keep = ~b.ignores(path, pair)
        path, pair = path[keep], pair[keep]
        if not len(pair):
            return empty, empty, empty
        pts, cap = b.stack("points"), b.stack("cap_r")
        grow = b.stack("cap_rho")
        e, blk = _ragged(b.path_block_start[path], b.path_blocks[path])
        ra, rb, k = self.row[self.pm[pair]][e], self.row[self.ps[pair]][e], b.sid[path][e]
        R, t = self.frames.frames(b.Q[b.keys[blk]])
        a0, a1 = self._ends(R, t, ra, pts[k, ra, 1:])
        b0, b1 = self._ends(R, t, rb, pts[k, rb, 1:])
        da = np.einsum("mq,qm->m", grow[k, ra], b.delta[:, blk])
        db = np.einsum("mq,qm->m", grow[k, rb], b.delta[:, blk])
        close = capsule_capsule(a0, a1, cap[k, ra] + da, b0, b1, cap[k, rb] + db) <= threshold
        e, blk = e[close], blk[close]
        if not len(e):
            return empty, empty, empty
        f, m = _ragged(b.block_starts[blk], b.block_counts[blk])
        e = e[f]
        ra, rb, k = self.row[self.pm[pair]][e], self.row[self.ps[pair]][e], b.sid[path][e]
        R, t = self.frames.frames(b.Q[m])
        a0, a1 = self._ends(R, t, ra, pts[k, ra, 1:])
        b0, b1 = self._ends(R, t, rb, pts[k, rb, 1:])
        close = capsule_capsule(a0, a1, cap[k, ra], b0, b1, cap[k, rb]) <= threshold
        return path[e[close]], m[close], pair[e[close]]

    # ---- the exact check of a deferred candidate ---------------------------------------------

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
