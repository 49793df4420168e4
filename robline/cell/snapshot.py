"""What the database hands out: frames at a revision, revisions, and consistent snapshots.

A `Snapshot` is read in one transaction and then answers every question
(a frame, a chain `T_a_b`, a pose in its root, a region's local error model)
from memory, so the answers always agree with each other, whatever a writer
commits meanwhile.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from robline.cell import dbschema as ds
from robline.errors import DatabaseError, FrameNotFoundError
from robline.geometry import se3


@dataclass(frozen=True)
class FrameRecord:
    """A frame at one revision: `T` is T_parent_frame [m] (read-only), `revision` set it."""

    name: str
    parent: str | None
    kind: str
    T: np.ndarray
    attrs: dict[str, Any]
    revision: int


@dataclass(frozen=True)
class Change:
    """One frame's pose before (None in its first revision) and after a revision [m]."""

    frame: str
    old: np.ndarray | None
    new: np.ndarray


@dataclass(frozen=True)
class ModelChange:
    """One region's local error model before and after a revision (None: no model)."""

    region: str
    old: dict[str, Any] | None
    new: dict[str, Any] | None


@dataclass(frozen=True)
class Revision:
    """One revision: `time` ISO-8601 UTC, `source` one of dbschema.SOURCES; `changes`
    the frames it moved, `models` the region models it set (either may be empty)."""

    id: int
    time: str
    source: str
    reason: str
    data: dict[str, Any]
    changes: list[Change] = field(default_factory=list)
    models: list[ModelChange] = field(default_factory=list)


class Snapshot:
    """An immutable view of frames at one revision, read in one transaction.

    A frame may be named by a path, `a_region/a1`: frame `a1`, which must have
    `a_region` among its ancestors (each component an ancestor of the next).
    """

    __slots__ = (
        "_chains",
        "_hint_names",
        "_ids",
        "_models",
        "_poses",
        "_records",
        "head",
        "revision",
    )

    def __init__(
        self,
        revision: int,
        head: int,
        records: dict[str, FrameRecord],
        ids: dict[str, int] | None = None,
        hint_names: Callable[[], Iterable[str]] | None = None,
        models: dict[str, tuple[int, dict[str, Any]]] | None = None,
    ) -> None:
        self.revision = revision  #: the revision this view shows
        self.head = head  #: the newest revision when it was read
        self._records = records
        self._ids = ids or {}
        self._hint_names = hint_names or records.keys
        self._poses: dict[str, tuple[str, np.ndarray]] = {}
        self._chains: dict[tuple[str, str], np.ndarray] = {}  # (a, b) -> T_a_b, read-only
        self._models = models or {}  # region -> (revision that set it, model)

    @property
    def frames(self) -> Mapping[str, FrameRecord]:
        """Every frame of the view by name, roots included, parents first."""
        return MappingProxyType(self._records)

    def __contains__(self, name: object) -> bool:
        return name in self._records

    def __repr__(self) -> str:
        return f"Snapshot(revision={self.revision}, frames={len(self._records)})"

    def _missing(self, name: str, shown: str, why: str = "") -> FrameNotFoundError:
        names = list(self._hint_names())
        near = "" if name in names else ds.near(name, names)
        return FrameNotFoundError(shown, hint=" ".join(h for h in (why, near) if h))

    def frame(self, name: str) -> FrameRecord:
        """The frame named `name` (a plain name or a path); FrameNotFoundError if none."""
        parts = name.split("/")
        if not all(parts):
            raise FrameNotFoundError(name, hint="a frame path joins names with '/': 'a_region/a1'")
        leaf = self._records.get(parts[-1])
        if leaf is None:
            raise self._missing(parts[-1], name)
        below = leaf
        for anc in reversed(parts[:-1]):
            up = below.parent
            while up is not None and up != anc:
                up = self._records[up].parent
            if up is None:
                chain = "/".join(reversed(list(self._ancestors(leaf.name))))
                why = f"{anc!r} is not an ancestor of {below.name!r}: {leaf.name!r} is {chain}"
                raise self._missing(anc, name, why)
            below = self._records[anc]
        return leaf

    def _ancestors(self, name: str) -> Iterator[str]:
        rec: FrameRecord | None = self._records[name]
        while rec is not None:
            yield rec.name
            rec = self._records[rec.parent] if rec.parent is not None else None

    def _root_pose(self, name: str) -> tuple[str, np.ndarray]:
        cached = self._poses.get(name)
        if cached is None:
            rec = self._records[name]
            if rec.parent is None:
                cached = (rec.name, rec.T)
            else:
                root, T_root_parent = self._root_pose(rec.parent)
                cached = (root, T_root_parent @ rec.T)
                cached[1].flags.writeable = False
            self._poses[name] = cached
        return cached

    @property
    def mapped_regions(self) -> tuple[str, ...]:
        """The regions that have a local error model in this view, in frame order."""
        return tuple(self._models)

    def region_model(self, region: str) -> dict[str, Any] | None:
        """The local error model of `region` (a name or a path) in this view, a copy (None:
        the region is not mapped); FrameNotFoundError if there is no such frame."""
        entry = self._models.get(self.frame(region).name)
        return None if entry is None else copy.deepcopy(entry[1])

    def model_revision(self, region: str) -> int | None:
        """The revision that set `region`'s model in this view (None: not mapped)."""
        entry = self._models.get(self.frame(region).name)
        return None if entry is None else entry[0]

    def frame_id(self, name: str) -> int:
        """The database id of a frame (internal: for writing its rows)."""
        return self._ids[self.frame(name).name]

    def root(self, name: str) -> str:
        """The root of the tree that holds `name`: 'world' or 'flange'."""
        return self._root_pose(self.frame(name).name)[0]

    def pose(self, name: str) -> np.ndarray:
        """T_root_name [m], root being 'world' or 'flange' (see `root`)."""
        return self._root_pose(self.frame(name).name)[1].copy()

    def resolve(self, a: str, b: str) -> np.ndarray:
        """T_a_b [m]: frame b in frame a (a new array). Both must be in the same tree."""
        T = self._chains.get((a, b))
        if T is None:
            T = self._chains[(a, b)] = self._resolve(a, b)
            T.flags.writeable = False
        return T.copy()

    def _resolve(self, a: str, b: str) -> np.ndarray:
        root_a, T_ra = self._root_pose(self.frame(a).name)
        root_b, T_rb = self._root_pose(self.frame(b).name)
        if root_a != root_b:
            raise DatabaseError(
                f"cannot resolve {b!r} in {a!r}: {a!r} is in the {root_a} tree and {b!r} in the "
                f"{root_b} tree, which only the robot's kinematics joins; resolve each in its own "
                "tree and compose with the robot's forward kinematics"
            )
        T_a_b: np.ndarray = se3.inv(T_ra) @ T_rb
        return T_a_b
