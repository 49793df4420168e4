"""Collision checking of the robot, its tools and a held part against the cell (coal via Pinocchio).

A `CollisionWorld` holds named objects, all placed in the robot base frame m:

- `link`: the robot's URDF collision geometry (meshes as true convex hulls by
  default), named by link, carried by the reduced model's joints;
- `tool`: one body per tool on the flange (placement rules: `robline.robot.shapes`);
- `fixture`, `part`: the cell's shaped frames, static at their database poses; a
  part that is held (`attach`) moves with the flange instead, under its own name.

Pair rules, fixed when the world is built: two objects are checked iff (1) they
can move relative to each other, i.e. different model joints carry them, which
excludes static vs static (parts rest on boards, the base link stands on the
table), a tool vs the link it is mounted on, tools vs tools and a held part vs
the tools; and (2) they are not robot links on neighbouring joints (they meet at
the joint). Then pairs are switched off for good by `allow(a, b)`, for one query
by `ignore=[(a, b), ...]`, or inside `with world.allowing((a, b)):` (a vacuum cup
touching the part it picks, a held part touching the board it is placed on).
Objects closer than `margin` [m] (default 0) plus `GJK_SLACK` count as colliding.

Speed: `collides(q)` runs the forward kinematics, the placements and a naive
AABB broadphase in C++ and stops at the first collision; `check` names the
pairs only when there is one; `distance` (GJK/EPA, slower) is for margins.
`check_path` finds a path's first colliding sample with certified bounds, the
exact check only where they cannot clear a pair (sweep.py; `dense=True` checks
every sample as `collides` does, the reference it is tested against); `bound`
and `certify` take many paths at once, each as the world was when it was asked
(`path_state`).

Robustness (coal 3.0.3): a collision-only query (no contact) may end its GJK at
a distance of ~1e-6 m for shapes that overlap by millimetres, and report them
free; every pair therefore gets `GJK_SLACK` of extra margin, so objects closer
than `margin + GJK_SLACK` collide. The GJK guess Pinocchio caches between
queries is switched off, so an answer never depends on earlier queries: a pair
of primitives or convex hulls starts its GJK from their bounding volumes
(`BoundingVolumeGuess`); a pair with a triangle mesh (a cell `mesh` shape, a
BVH) from coal's fixed default guess, since coal runs GJK on each of the mesh's
triangles, which have no bounding volume (`BoundingVolumeGuess` raises
"computeLocalAABB must have been called" as soon as their AABBs overlap).
Not thread-safe: one world per thread.
"""

from __future__ import annotations

import hashlib
import math
import warnings
from collections import Counter
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from robline.cell.db import CellDatabase
from robline.cell.spec import BASE, WORLD
from robline.errors import CollisionModelError
from robline.robot.chain import JointFrames
from robline.robot.collision.batch import Candidates, PathQuery, Placed
from robline.robot.collision.sweep import Sweep
from robline.robot.model import RobotModel
from robline.robot.shapes import Body, LinkBody, cell_bodies, mounted_tool_body, robot_bodies
from robline.tolerances import COLLISION_BOUND_SLACK, GJK_SLACK

__all__ = ["CollisionModelError", "CollisionReport", "CollisionWorld", "PathCollision"]

Pair = tuple[str, str]
#: a path of fewer samples is checked sample by sample: the bounds' fixed cost (about fifty
#: numpy calls) is more than the dense check's there
SWEEP_MIN = 256
#: paths whose answers `check_path` keeps while the world stays as it is (a calibration
#: stage checks a move when it plans it and again when it makes it)
MEMO_PATHS = 4096
_RANK = {"link": 0, "tool": 1, "held": 2, "fixture": 3, "part": 3}  # report order: moving first


def _gjk_guess(a: coal.CollisionGeometry, b: coal.CollisionGeometry) -> coal.GJKInitialGuess:
    """The GJK start of a pair that never depends on earlier queries (module docstring): from
    the bounding volumes for two shapes (primitives, convex hulls), else coal's default (a
    triangle mesh is checked triangle by triangle, and its triangles have no bounding volume)."""
    if isinstance(a, coal.ShapeBase) and isinstance(b, coal.ShapeBase):
        return coal.GJKInitialGuess.BoundingVolumeGuess
    return coal.GJKInitialGuess.DefaultGuess


@dataclass(frozen=True)
class CollisionReport:
    """The colliding pairs at one configuration, each (moving object, other), e.g.
    ("vacuum", "a_board"). Empty, and false, when nothing collides."""

    pairs: tuple[Pair, ...] = ()

    @property
    def colliding(self) -> bool:
        """True if any pair collides."""
        return bool(self.pairs)

    def __bool__(self) -> bool:
        return self.colliding

    def involves(self, a: str, b: str | None = None) -> bool:
        """True if `a` collides (with `b`, if given)."""
        return any(a in p and (b is None or b in p) for p in self.pairs)

    def __str__(self) -> str:
        return ", ".join(f"{a} with {b}" for a, b in self.pairs) or "no collision"


@dataclass(frozen=True)
class PathCollision:
    """The first colliding sample of a path: its index, configuration and report."""

    index: int
    q: np.ndarray
    report: CollisionReport


class CollisionWorld:
    """The robot, its tools and the cell's fixtures and parts, for collision queries."""

    def __init__(
        self,
        robot: RobotModel,
        links: list[LinkBody],
        tools: dict[str, Body],
        statics: dict[str, tuple[str, Body, np.ndarray]],
        T_m_world: np.ndarray,
        margin: float = 0.0,
        base_dir: str = ".",
    ) -> None:
        """Use `from_cell`. `tools`: body in the flange frame e by tool name; `statics`:
        (kind, body in its frame, `T_m_frame`) by frame name; `margin` [m]; `base_dir`:
        the folder tool mesh paths are relative to."""
        if not (math.isfinite(margin) and margin >= 0.0):
            raise CollisionModelError(f"margin must be a length >= 0 [m], found {margin!r}")
        self.robot, self.margin, self._base_dir = robot, float(margin), base_dir
        # what the bodies' placements and switches are now: every change counts one more
        # (pair activity is read from `_on` itself); the paths checked in that state, by key
        self._version = 0
        self._memo: dict[bytes, PathCollision | None] = {}
        self._memo_of: tuple[int, float] = (-1, 0.0)
        self._model = robot.model
        self._data = robot.model.createData()
        self._gm = pin.GeometryModel()
        self._kind: dict[str, str] = {}
        self._gids: dict[str, list[int]] = {}
        self._gname: list[str] = []
        self._T_geom: dict[str, np.ndarray] = {}  # body placement in its frame
        self._held_gid: dict[str, int] = {}
        self._static_gid: dict[str, int] = {}
        self._held: dict[str, np.ndarray] = {}  # part -> T_e_part
        self._placed: dict[str, np.ndarray] = {}  # part -> T_world_part given to detach
        self._disabled: set[str] = set()
        self._allowed: set[frozenset[str]] = set()  # by `allow`
        self._suspended: Counter[frozenset[str]] = Counter()  # by open `allowing` blocks
        self._T_m_world = np.array(T_m_world, dtype=float)
        # the database revision the static and tool poses were last read at (None: never)
        self._static_revision: int | None = None
        self._tool_revision: int | None = None
        fl = robot.model.frames[robot.flange_id]
        self._flange_joint, self._T_joint_e = int(fl.parentJoint), fl.placement.homogeneous
        for lb in links:
            self._add(lb.link, "link", lb.joint, lb.frame, lb.placement, lb.geometry)
        for name, body in tools.items():
            self._add(
                name,
                "tool",
                self._flange_joint,
                robot.flange_id,
                pin.SE3(self._T_joint_e @ body.T_frame_geom),
                body.geometry,
            )
        for name, (kind, body, T_m_frame) in statics.items():
            self._T_geom[name] = body.T_frame_geom
            self._static_gid[name] = self._add(
                name, kind, 0, 0, pin.SE3(T_m_frame @ body.T_frame_geom), body.geometry
            )
            if kind == "part":
                self._held_gid[name] = self._add(
                    name,
                    kind,
                    self._flange_joint,
                    robot.flange_id,
                    pin.SE3.Identity(),
                    body.geometry,
                )
                self._gm.geometryObjects[self._held_gid[name]].disableCollision = True
        self._build_pairs()

    # ---- building ------------------------------------------------------

    @classmethod
    def from_cell(
        cls,
        robot: RobotModel,
        db: CellDatabase,
        margin: float = 0.0,
        tools: Iterable[str] | None = None,
        hulls: bool = True,
        mesh_hulls: bool = False,
    ) -> CollisionWorld:
        """The world of a cell database at its head: robot geometry from its URDF (meshes as
        convex hulls if `hulls`), every tool (only `tools` enabled, if given), every
        fixture and part with a shape (cell meshes as hulls if `mesh_hulls`)."""
        if robot.urdf is None:
            raise CollisionModelError(f"robot {robot.name!r} has no URDF to read its geometry from")
        snap = db.snapshot()
        spec = db.spec(snap.revision)
        tool_bodies, statics = cell_bodies(snap, spec, mesh_hulls)
        world = cls(
            robot,
            robot_bodies(robot.model, robot.urdf, hulls),
            tool_bodies,
            statics,
            snap.resolve(BASE, WORLD),
            margin,
            spec.base_dir,
        )
        world._static_revision = world._tool_revision = snap.revision
        if tools is not None:
            keep = set(tools)
            for name in sorted(keep):
                world._require(name, "tool")
            for name in tool_bodies:
                world.enable(name, name in keep)
        return world

    def _add(
        self,
        name: str,
        kind: str,
        joint: int,
        frame: int,
        placement: pin.SE3,
        geometry: coal.CollisionGeometry,
    ) -> int:
        if self._kind.get(name, kind) != kind:
            raise CollisionModelError(
                f"two collision objects are named {name!r}: a "
                f"{self._kind[name]} and a {kind}; rename one in the cell"
            )
        gid: int = self._gm.addGeometryObject(
            pin.GeometryObject(f"{name}#{len(self._gname)}", joint, frame, placement, geometry)
        )
        self._kind[name] = kind
        self._gids.setdefault(name, []).append(gid)
        self._gname.append(name)
        return gid

    def _pairable(self, i: int, j: int) -> bool:
        """The pair rules (module docstring) for geometries `i` and `j`."""
        a, b, ja, jb = self._gname[i], self._gname[j], self._joint[i], self._joint[j]
        if a == b or ja == jb:
            return False  # one object, or rigidly joined: never moves relative to itself
        neighbours = self._parents[ja] == jb or self._parents[jb] == ja
        return not (neighbours and self._kind[a] == self._kind[b] == "link")  # meet at a joint

    def _build_pairs(self) -> None:
        """Every pair the rules allow (a held copy's pairs are live only while it is held),
        then the data."""
        self._joint = [int(o.parentJoint) for o in self._gm.geometryObjects]
        self._parents = [int(p) for p in self._model.parents]
        held = set(self._held_gid.values())
        n = len(self._joint)
        order = [(i, j) for i in range(n) for j in range(i + 1, n) if self._pairable(i, j)]
        self._pair_names: list[Pair] = [self._names(i, j, held) for i, j in order]
        self._pairs_of: dict[frozenset[str], list[int]] = {}
        for k, names in enumerate(self._pair_names):
            self._pairs_of.setdefault(frozenset(names), []).append(k)
        for i, j in order:
            self._gm.addCollisionPair(pin.CollisionPair(i, j))
        self._first = np.array([i for i, _ in order], dtype=int)
        self._second = np.array([j for _, j in order], dtype=int)
        self._enabled = np.array([not o.disableCollision for o in self._gm.geometryObjects])
        self._sweep = Sweep(
            JointFrames(self._model), self._gm, self._first, self._second, held=held
        )
        self._make_data()

    def _names(self, i: int, j: int, held: set[int]) -> Pair:
        """The pair's names, the more moving object first (link, tool, held part, static)."""
        ri, rj = (_RANK["held" if g in held else self._kind[self._gname[g]]] for g in (i, j))
        return (self._gname[i], self._gname[j]) if ri <= rj else (self._gname[j], self._gname[i])

    def _make_data(self) -> None:
        """(Re)build the geometry data and the broadphase, keeping pair activity and margin."""
        self._gd = self._gm.createData()
        objs = self._gm.geometryObjects
        with warnings.catch_warnings():  # Pinocchio sets the deprecated flag; gjk_initial_guess
            warnings.simplefilter("ignore", DeprecationWarning)  # alone does not clear it
            for cp, req in zip(self._gm.collisionPairs, self._gd.collisionRequests):
                req.enable_cached_gjk_guess = False
                req.gjk_initial_guess = _gjk_guess(
                    objs[cp.first].geometry, objs[cp.second].geometry
                )
                req.security_margin = self.margin + GJK_SLACK
        self._on = np.ones(len(self._pair_names), dtype=bool)  # active: not allowed now
        self._set_activity(self._ids(self._allowed | {k for k, n in self._suspended.items() if n}))
        self._bp = pin.BroadPhaseManager_NaiveCollisionManager(self._model, self._gm, self._gd)
        self._collect = pin.CollisionCallBackCollect(self._gm, self._gd)
        self._version += 1

    # ---- objects -------------------------------------------------------

    def objects(self) -> dict[str, str]:
        """Every object's name and kind ("link", "tool", "fixture", "part")."""
        return dict(self._kind)

    @property
    def held(self) -> tuple[str, ...]:
        """The parts attached to the flange now."""
        return tuple(self._held)

    def pairs(self) -> list[Pair]:
        """The pairs checked now (rules, `allow` and enabled objects applied), moving first."""
        return sorted({self._pair_names[k] for k in np.flatnonzero(self._checked()).tolist()})

    def _checked(self) -> np.ndarray:
        """(K,) bool: the pairs checked now, active and both objects enabled."""
        checked: np.ndarray = self._on & self._enabled[self._first] & self._enabled[self._second]
        return checked

    def _require(self, name: str, kind: str | None = None) -> None:
        if name not in self._kind or (kind is not None and self._kind[name] != kind):
            known = sorted(n for n, k in self._kind.items() if kind is None or k == kind)
            raise CollisionModelError(
                f"no {kind or 'collision object'} named {name!r}; known: {', '.join(known)}"
            )

    def _refresh(self, name: str) -> None:
        """Set the geometry flags of `name` from its enabled and held state."""
        on = name not in self._disabled
        for gid in self._gids[name]:
            if name in self._held_gid:  # a part: its held copy or its static copy is in use
                on_flange = gid == self._held_gid[name]
                use = on and on_flange == (name in self._held)
            else:
                use = on
            self._gm.geometryObjects[gid].disableCollision = not use
            self._enabled[gid] = use
        self._version += 1

    def enable(self, name: str, on: bool = True) -> None:
        """Switch an object on or off (e.g. a tool that is not mounted)."""
        self._require(name)
        (self._disabled.discard if on else self._disabled.add)(name)
        self._refresh(name)

    def attach(self, part: str, T_e_part: np.ndarray) -> None:
        """Carry `part` with the flange at `T_e_part` (its frame in e [m]) until `detach`."""
        self._require(part, "part")
        if part in self._held:
            raise CollisionModelError(f"part {part!r} is already held: detach it first")
        T = self._T_joint_e @ np.asarray(T_e_part, dtype=float) @ self._T_geom[part]
        self._gm.geometryObjects[self._held_gid[part]].placement = pin.SE3(T)
        self._sweep.place(self._held_gid[part])
        self._held[part] = np.array(T_e_part, dtype=float)
        self._refresh(part)

    def detach(self, part: str, T_world_part: np.ndarray) -> None:
        """Release `part`, now static at `T_world_part` [m] (kept by `update_static_poses`)."""
        if part not in self._held:
            raise CollisionModelError(
                f"part {part!r} is not held; held: {', '.join(self._held) or 'none'}"
            )
        del self._held[part]
        self._placed[part] = np.array(T_world_part, dtype=float)
        self._place_static(part, self._T_m_world @ self._placed[part])
        self._refresh(part)

    def _place_static(self, name: str, T_m_frame: np.ndarray) -> None:
        self._gm.geometryObjects[self._static_gid[name]].placement = pin.SE3(
            T_m_frame @ self._T_geom[name]
        )
        self._sweep.place(self._static_gid[name])
        self._version += 1

    def update_static_poses(self, db: CellDatabase, keep_placed: bool = True) -> None:
        """Re-place fixtures and parts at the database's poses (after a calibration moved a
        board). Parts released by `detach` keep that pose unless `keep_placed` is False.
        At the revision the world last read, only the released parts move (back)."""
        revision = db.head()  # the database keeps a revision's frames (`resolve`)
        if revision == self._static_revision:
            if not keep_placed and self._placed:
                for name in self._placed:
                    self._place_static(name, db.resolve(BASE, name, revision))
                self._placed.clear()
            return
        self._static_revision = revision
        self._T_m_world = db.resolve(BASE, WORLD, revision)
        if not keep_placed:
            self._placed.clear()
        for name in self._static_gid:
            placed = self._placed.get(name)
            self._place_static(
                name,
                db.resolve(BASE, name, revision) if placed is None else self._T_m_world @ placed,
            )

    def update_tool_poses(self, db: CellDatabase) -> None:
        """Re-place the tool bodies from the database's TCFs (after a TCF calibration); nothing
        to do at the revision the world last read."""
        revision = db.head()
        if revision == self._tool_revision:
            return
        self._tool_revision = revision
        snap, spec_tools = db.snapshot(revision), db.tools()
        for name in (n for n, k in self._kind.items() if k == "tool"):
            body = mounted_tool_body(
                snap, name, spec_tools[name].params.get("shape"), self._base_dir
            )
            obj = self._gm.geometryObjects[self._gids[name][0]]
            obj.placement = pin.SE3(self._T_joint_e @ body.T_frame_geom)
            obj.geometry = body.geometry  # a default body's length follows the TCF
            self._sweep.place(self._gids[name][0])
        self._make_data()  # the pair functors hold the geometry

    # ---- allowed contacts ------------------------------------------------

    def _keys(self, pairs: Iterable[Pair]) -> list[frozenset[str]]:
        keys = []
        for pair in pairs:
            a, b = pair if isinstance(pair, tuple) and len(pair) == 2 else (None, None)
            if not (isinstance(a, str) and isinstance(b, str)):
                raise CollisionModelError(
                    f"an allowed contact is a pair of object names (a, b), "
                    f"found {pair!r}; pass a list of pairs"
                )
            self._require(a)
            self._require(b)
            keys.append(frozenset((a, b)))
        return keys

    def _set_activity(self, ks: Iterable[int]) -> None:
        """Switch pairs `ks` on or off from the allowed and suspended sets."""
        for k in ks:
            key = frozenset(self._pair_names[k])
            on = key not in self._allowed and not self._suspended[key]
            if on != self._on[k]:
                self._on[k] = on
                (self._gd.activateCollisionPair if on else self._gd.deactivateCollisionPair)(k)

    def _ids(self, keys: Iterable[frozenset[str]]) -> list[int]:
        return [k for key in keys for k in self._pairs_of.get(key, ())]

    def allow(self, a: str, b: str) -> None:
        """Never check `a` against `b` again (until `forbid`)."""
        keys = self._keys([(a, b)])
        self._allowed.update(keys)
        self._set_activity(self._ids(keys))

    def forbid(self, a: str, b: str) -> None:
        """Check `a` against `b` again (undo `allow`)."""
        keys = self._keys([(a, b)])
        self._allowed.difference_update(keys)
        self._set_activity(self._ids(keys))

    @contextmanager
    def allowing(self, *pairs: Pair) -> Iterator[None]:
        """Inside the block, the given (a, b) pairs are not checked (blocks may nest)."""
        keys = self._keys(pairs)
        self._suspended.update(keys)
        self._set_activity(self._ids(keys))
        try:
            yield
        finally:
            self._suspended.subtract(keys)
            self._set_activity(self._ids(keys))

    # ---- queries -------------------------------------------------------

    def _q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self._model.nq,):
            raise CollisionModelError(
                f"a configuration has {self._model.nq} joint values, found shape {q.shape}"
            )
        return q

    def collides(self, q: np.ndarray, ignore: Iterable[Pair] = ()) -> bool:
        """True if anything collides at `q` [rad|m] (stops at the first colliding pair)."""
        q = self._q(q)
        if ignore:
            with self.allowing(*ignore):
                return bool(pin.computeCollisions(self._model, self._data, self._bp, q, True))
        return bool(pin.computeCollisions(self._model, self._data, self._bp, q, True))

    def check(self, q: np.ndarray, ignore: Iterable[Pair] = ()) -> CollisionReport:
        """Every colliding pair at `q`, by name (cheap when nothing collides)."""
        if not self.collides(q, ignore):
            return CollisionReport()
        with self.allowing(*ignore):
            return self._report(self._q(q))

    def _report(self, q: np.ndarray) -> CollisionReport:
        """Broadphase candidates (checked pairs with overlapping AABBs), then each narrowphase."""
        pin.computeCollisions(self._model, self._data, self._bp, self._collect, q)
        found = [
            self._pair_names[k]
            for k in self._collect.pair_indexes
            if pin.computeCollision(self._gm, self._gd, k)
        ]
        return CollisionReport(tuple(sorted(set(found))))

    def path_state(self, ignore: Iterable[Pair] = ()) -> tuple[np.ndarray, Placed]:
        """What a path asked now is checked against: the pairs it may touch (`ignore`, as pair
        indices) and the bodies as placed and the pairs checked now. With the path's
        samples, a `PathQuery` for `certify`."""
        return self._ignored(ignore), self._bodies_now()

    def _bodies_now(self) -> Placed:
        """The bodies as placed and the pairs checked now (a snapshot: `Sweep.placed`)."""
        return self._sweep.placed(self._checked(), self._enabled)

    def _ignored(self, ignore: Iterable[Pair]) -> np.ndarray:
        """The pairs `ignore` names, as sorted pair indices (CollisionModelError if one
        names no object)."""
        return np.array(sorted(self._ids(self._keys(ignore))), dtype=int)

    @property
    def _threshold(self) -> float:
        """The distance [m] under which the exact check calls a pair colliding, and the bounds'
        slack beyond it (sweep.py)."""
        return self.margin + GJK_SLACK + COLLISION_BOUND_SLACK

    def check_path(
        self, Q: np.ndarray, ignore: Iterable[Pair] = (), dense: bool = False
    ) -> PathCollision | None:
        """The first colliding sample of a path `Q` (N, nq) [rad|m], or None if all are free.
        By certified bounds and the exact check where they do not clear a pair (sweep.py);
        `dense`, a path shorter than `SWEEP_MIN` or one the bounds do not pay for
        (`bounds_pay`): the exact check at every sample instead (the same answer)."""
        Q = np.ascontiguousarray(Q, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != self._model.nq:
            raise CollisionModelError(
                f"a path is an (N, {self._model.nq}) array of configurations, found shape {Q.shape}"
            )
        if not len(Q):
            return None
        ignore = list(ignore)  # read twice: for the key, then by the check
        state = (self._version, self.margin)
        if state != self._memo_of:  # the world changed: no answer before holds
            self._memo.clear()
            self._memo_of = state
        ignored = self._ignored(ignore)
        digest = hashlib.blake2b(digest_size=20)
        for part in (self._on, ignored, np.array([dense], dtype=bool), Q):
            digest.update(part.tobytes())
            digest.update(b"|")
        digest.update(repr(Q.shape).encode())
        key = digest.digest()
        if key in self._memo:  # the same path asked in the same state: the same answer
            return self._memo[key]
        hit = self._check_path(Q, ignore, ignored, dense)
        if len(self._memo) < MEMO_PATHS:
            self._memo[key] = hit
        return hit

    def _check_path(
        self, Q: np.ndarray, ignore: list[Pair], ignored: np.ndarray, dense: bool
    ) -> PathCollision | None:
        """`check_path` without its memo (`ignored`: `ignore` as pair indices)."""
        query = None
        if not dense and len(Q) >= SWEEP_MIN:
            query = PathQuery(Q, ignored, self._bodies_now())
        if query is None or not self.bounds_pay(query):
            samples: Iterable[int] = range(len(Q))
        else:
            samples = self._sweep.candidates([query], self._threshold).samples_of(0)
        compute, model, data, bp = pin.computeCollisions, self._model, self._data, self._bp
        with self.allowing(*ignore):
            for i in samples:  # the dense check has the last word on each candidate
                if compute(model, data, bp, Q[i], True):
                    q = Q[i].copy()
                    q.flags.writeable = False  # the memo hands the same answer out again
                    return PathCollision(i, q, self._report(Q[i]))
        return None

    def bounds_pay(self, query: PathQuery | None = None) -> bool:
        """True if the certified bounds are worth asking for the path (as the world is now, if
        None; `Sweep.pays`): every pair of two robot bodies checked there is certified
        apart; else the dense check is cheaper (an arm whose links stay near one another)."""
        placed = self._bodies_now() if query is None else query.placed
        return self._sweep.pays(placed, self._threshold)

    def bound(self, queries: list[PathQuery]) -> Candidates:
        """The (path, sample, pair)s of the paths whose certified bounds do not clear the pair,
        each path with the pairs and bodies it was asked with (`path_state`); every other
        sample of every path is free."""
        return self._sweep.candidates(queries, self._threshold)

    def certify(self, queries: list[PathQuery], found: Candidates | None = None) -> bool:
        """True if no sample of the paths collides: their bounds (`bound`, or `found`), then
        coal's narrowphase at the samples the bounds do not clear. False if one may (the
        narrowphase says so): check those paths one by one for the first collision and
        its pairs."""
        found = self.bound(queries) if found is None else found
        if not len(found.path):
            return True
        starts = found.starts()
        ends = np.r_[starts[1:], len(found.path)]
        for a, b in zip(starts.tolist(), ends.tolist()):
            query = queries[int(found.path[a])]
            pairs = found.pair[a:b].tolist()
            if self._sweep.collides(query.Q[int(found.sample[a])], pairs, query.placed, self._gd):
                return False
        return True

    def distance(self, q: np.ndarray, a: str, b: str | None = None) -> float:
        """Smallest distance [m] between `a` and `b` at `q` (<= 0 when they touch or overlap;
        a penetration depth for convex shapes). Without `b`: to the nearest object that `a`
        is checked against. Slower than `collides`: use it where a margin matters."""
        self._require(a)
        others = (
            [b]
            if b is not None
            else sorted({n for p in self.pairs() if a in p for n in p if n != a})
        )
        for o in others:
            self._require(o)
        pin.updateGeometryPlacements(self._model, self._data, self._gm, self._gd, self._q(q))
        best = math.inf
        for i in self._live(a):
            for o in others:
                for j in self._live(o):
                    best = min(best, self._distance(i, j))
        return best

    def penetration(self, q: np.ndarray, a: str, b: str) -> float:
        """How far [m] `a` and `b` press into each other at `q` (GJK/EPA, `distance`'s): 0 when
        they are apart or touch. (A collision test first, to skip the distance of a pair
        apart, was measured to cost more than it saves: most expected contacts touch.)"""
        return max(0.0, -self.distance(q, a, b))

    def _live(self, name: str) -> list[int]:
        return [g for g in self._gids[name] if self._enabled[g]]

    def _placed_pair(
        self, i: int, j: int
    ) -> tuple[coal.CollisionGeometry, coal.Transform3s, coal.CollisionGeometry, coal.Transform3s]:
        """Geometries i and j with their placements as the geometry data holds them."""
        objs, oMg = self._gm.geometryObjects, self._gd.oMg
        Mi, Mj = oMg[i], oMg[j]
        return (
            objs[i].geometry,
            coal.Transform3s(Mi.rotation, Mi.translation),
            objs[j].geometry,
            coal.Transform3s(Mj.rotation, Mj.translation),
        )

    def _distance(self, i: int, j: int) -> float:
        return float(
            coal.distance(*self._placed_pair(i, j), coal.DistanceRequest(), coal.DistanceResult())
        )
