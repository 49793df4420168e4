"""The live cell database: one SQLite file per cell, every frame with its full history.

Frames form two trees, rooted at `world` and `flange` (see `robline.cell.spec`).
Each frame's value is its pose `T_parent_frame` [m]; every change adds a
revision, and the value of a frame at revision r is its newest pose row not
after r. A region (a frame of kind region) may also carry a local error model
(a JSON object, `robline.compensation.model`), revisioned the same way: a
revision may set poses, models, or both, in one transaction. Writes run in
`BEGIN IMMEDIATE` transactions, all or nothing; reads that must agree with each
other (a chain, a snapshot) run in one read transaction, so WAL snapshot
isolation shows them one committed state while a calibration writes. A `CellDatabase`
owns one connection: open one per thread.

The database holds what the program knows of the cell, never the virtual cell's truth: it
records only WHICH cell file's virtual cell it runs on (`virtual_cell`), the file it was
made from (for an exported file, the one its `virtual_cell:` names; see
`robline.cell.loader`).
"""

from __future__ import annotations

import copy
import logging
import operator
import os
import sqlite3
import tempfile
import urllib.parse
from collections.abc import Iterator, Mapping
from contextlib import AbstractContextManager, contextmanager, suppress
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from robline.cell import dbschema as ds
from robline.cell.snapshot import Change, FrameRecord, ModelChange, Revision, Snapshot
from robline.cell.spec import CellSpec, FrameSpec, RobotSpec, ToolSpec
from robline.errors import ConflictError, DatabaseError, RevisionNotFoundError
from robline.geometry import se3

__all__ = ["CellDatabase", "Change", "FrameRecord", "ModelChange", "Revision", "Snapshot"]

log = logging.getLogger(__name__)

BUSY_TIMEOUT = 10.0  #: how long a writer waits for another writer's lock [s]
VIEWS_KEPT = 8  #: revisions whose frames `CellDatabase.resolve` keeps in memory
_SIDECARS = ("-wal", "-shm", "-journal")


def _fsync(path: str) -> None:
    """Flush a file or folder to the disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _remove_quietly(path: str) -> None:
    with suppress(FileNotFoundError):
        os.remove(path)


class CellDatabase:
    """The live database of one cell (see the module docstring). Use as a context manager."""

    def __init__(self, path: str, conn: sqlite3.Connection) -> None:
        """Use `open` or `create`."""
        self.path = path
        self._conn: sqlite3.Connection | None = conn
        # every frame at a revision, kept: a revision never changes once committed (the
        # schema's append-only triggers), so `resolve` reads only the head to know which
        self._views: dict[int, Snapshot] = {}
        self._missed = 0  # the revision `resolve` last read without keeping it

    # ---- opening -------------------------------------------------------

    @classmethod
    def create(
        cls,
        path: str | os.PathLike[str],
        spec: CellSpec,
        reason: str = "db init",
        *,
        overwrite: bool = False,
        virtual_cell: str | os.PathLike[str] | None = None,
    ) -> CellDatabase:
        """Build a database at `path` from `spec` as revision 1 (source 'nominal').

        `virtual_cell` is the cell file whose virtual cell the database runs on (recorded
        absolute; `CellFile.virtual_cell` of the file `spec` came from); None: the file
        `spec` was loaded from (`source` in `base_dir`), if it exists, else none is
        recorded. Built in a temporary file beside `path` and moved into place only when
        complete: a failure leaves no file. Do not overwrite a database that another
        process has open.
        """
        path = os.fspath(path)
        if virtual_cell is None:
            virtual_cell = ds.source_file(spec.source, spec.base_dir)
        folder = os.path.dirname(os.path.abspath(path))
        ds.check_reason(reason)
        if os.path.lexists(path) and not overwrite:
            raise DatabaseError(f"{path} already exists: pass overwrite=True to replace it")
        if not os.path.isdir(folder):
            raise DatabaseError(f"cannot create {path}: folder {folder} does not exist")
        tmp = ""
        try:
            fd, tmp = tempfile.mkstemp(
                prefix=f".{os.path.basename(path)}.", suffix=".tmp", dir=folder
            )
            os.close(fd)
            conn = sqlite3.connect(tmp, isolation_level=None)
            try:
                ds.build(conn, spec, reason, virtual_cell)
                if conn.execute("PRAGMA journal_mode=WAL").fetchone()[0] != "wal":
                    raise DatabaseError(f"{path}: the file system does not support SQLite WAL")
            finally:
                conn.close()
            _fsync(tmp)
            # a stale -wal left by an earlier file of this name would be replayed onto the new one
            for suffix in _SIDECARS:
                _remove_quietly(path + suffix)
            if overwrite:
                os.replace(tmp, path)
            else:
                os.link(tmp, path)  # fails if `path` appeared meanwhile: never clobber
                os.remove(tmp)
            _fsync(folder)
        except BaseException as exc:
            for p in (tmp, *(tmp + s for s in _SIDECARS)) if tmp else ():
                _remove_quietly(p)
            if isinstance(exc, (sqlite3.Error, OSError)):
                raise DatabaseError(f"cannot create {path}: {exc}") from exc
            raise
        log.info("created %s for cell %r (%d frames)", path, spec.name, len(spec.frames))
        return cls.open(path)

    @classmethod
    def open(cls, path: str | os.PathLike[str]) -> CellDatabase:
        """Open an existing cell database; DatabaseError if missing or not a robline database."""
        path = os.fspath(path)
        if not os.path.isfile(path):
            raise DatabaseError(f"no cell database at {path}: create it from a cell file first")
        uri = "file:" + urllib.parse.quote(os.path.abspath(path)) + "?mode=rw"
        try:
            conn = sqlite3.connect(uri, uri=True, isolation_level=None, timeout=BUSY_TIMEOUT)
        except sqlite3.Error as e:
            raise DatabaseError(f"cannot open {path}: {e}") from e
        try:
            app_id = conn.execute("PRAGMA application_id").fetchone()[0]
            version = conn.execute("PRAGMA user_version").fetchone()[0]
            if app_id != ds.APPLICATION_ID:
                raise DatabaseError(
                    f"{path} is not a robline cell database (SQLite application_id "
                    f"{app_id:#x}, expected {ds.APPLICATION_ID:#x})"
                )
            if version not in (*ds.MIGRATABLE, ds.SCHEMA_VERSION):
                raise DatabaseError(
                    f"{path} has schema version {version}; this robline reads "
                    f"version {ds.SCHEMA_VERSION} (and migrates versions "
                    f"{', '.join(map(str, ds.MIGRATABLE))})"
                )
            if conn.execute("PRAGMA journal_mode=WAL").fetchone()[0] != "wal":
                raise DatabaseError(f"{path}: cannot use SQLite WAL mode on this file system")
            conn.execute("PRAGMA foreign_keys=ON")
            conn.execute("PRAGMA synchronous=FULL")
            conn.execute(f"PRAGMA busy_timeout={int(BUSY_TIMEOUT * 1000)}")
            if version in ds.MIGRATABLE:
                ds.migrate(conn, path)
                log.info(
                    "migrated %s from schema version %d to %d", path, version, ds.SCHEMA_VERSION
                )
        except sqlite3.Error as e:
            conn.close()
            raise DatabaseError(f"{path} is not a robline cell database: {e}") from e
        except BaseException:
            conn.close()
            raise
        log.debug("opened cell database %s", path)
        return cls(path, conn)

    def close(self) -> None:
        """Close the connection (idempotent)."""
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    def __enter__(self) -> CellDatabase:
        return self

    def __exit__(
        self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"CellDatabase({self.path!r}{'' if self._conn else ', closed'})"

    # ---- transactions --------------------------------------------------

    def _error(self, e: sqlite3.Error) -> DatabaseError:
        msg = f"{self.path}: {e}"
        if "locked" in str(e) or "busy" in str(e):
            msg += f" (another writer held the lock for more than {BUSY_TIMEOUT:g} s)"
        return DatabaseError(msg)

    @contextmanager
    def _transaction(self, begin: str) -> Iterator[sqlite3.Connection]:
        """`begin` ... COMMIT, ROLLBACK on any exception; sqlite errors become DatabaseError."""
        conn = self._conn
        if conn is None:
            raise DatabaseError(f"{self.path}: the database is closed")
        if conn.in_transaction:
            raise DatabaseError(f"{self.path}: a transaction is already open on this connection")
        try:
            conn.execute(begin)
            yield conn
            conn.execute("COMMIT")
        except BaseException as exc:
            if conn.in_transaction:
                try:
                    conn.execute("ROLLBACK")
                except sqlite3.Error:
                    log.exception("ROLLBACK failed on %s", self.path)
            if isinstance(exc, sqlite3.Error):
                raise self._error(exc) from exc
            raise

    def _read(self) -> AbstractContextManager[sqlite3.Connection]:
        """A read transaction: one consistent committed state (WAL snapshot)."""
        return self._transaction("BEGIN")

    def _write(self) -> AbstractContextManager[sqlite3.Connection]:
        """A write transaction holding the write lock from its first statement."""
        return self._transaction("BEGIN IMMEDIATE")

    @staticmethod
    def _head(conn: sqlite3.Connection) -> int:
        return int(conn.execute("SELECT max(id) FROM revisions").fetchone()[0])

    @staticmethod
    def _revision(revision: int | None, head: int) -> int:
        if revision is None:
            return head
        try:
            if isinstance(revision, bool):
                raise TypeError
            r = operator.index(revision)
        except TypeError:
            raise DatabaseError(f"a revision is a whole number, found {revision!r}") from None
        if not 1 <= r <= head:
            raise RevisionNotFoundError(r, head)
        return r

    def _load(
        self, conn: sqlite3.Connection, revision: int | None, names: list[str] | None = None
    ) -> Snapshot:
        """Frames at `revision` (all, or the named ones and their ancestors), in a transaction."""
        head = self._head(conn)
        rev = self._revision(revision, head)
        params: dict[str, Any] = {"rev": rev}
        where = ""
        if names is not None:
            where = f"WHERE f.id IN ({ds.ANCESTOR_IDS})"
            params["names"] = ds.dumps([n.split("/")[-1] for n in names])
        records: dict[str, FrameRecord] = {}
        ids: dict[str, int] = {}
        by_id: dict[int, str] = {}
        for fid, name, parent_id, kind, attrs, prev, *pq in conn.execute(
            ds.FRAMES_AT_REVISION.format(where=where), params
        ):
            T = se3.from_pq(pq)
            T.flags.writeable = False
            by_id[fid] = name
            ids[name] = fid
            records[name] = FrameRecord(name, by_id.get(parent_id), kind, T, ds.loads(attrs), prev)

        def all_names() -> list[str]:  # near-name hints, read only when a lookup fails
            return [n for (n,) in conn.execute("SELECT name FROM frames")]

        models = self._models(conn, rev) if names is None else None
        return Snapshot(rev, head, records, ids, all_names if names is not None else None, models)

    @staticmethod
    def _models(
        conn: sqlite3.Connection, rev: int, region: str | None = None
    ) -> dict[str, tuple[int, dict[str, Any]]]:
        """Each mapped region's (revision that set it, model) at `rev` (or only `region`)."""
        where = ""
        params: dict[str, object] = {"rev": rev}
        if region is not None:
            where, params = "WHERE f.name = :name", {"rev": rev, "name": region}
        return {
            name: (int(r), ds.loads(model))
            for name, r, model in conn.execute(ds.MODELS_AT_REVISION.format(where=where), params)
            if model is not None
        }

    # ---- reading -------------------------------------------------------

    def head(self) -> int:
        """The newest revision."""
        with self._read() as conn:
            return self._head(conn)

    def snapshot(self, revision: int | None = None) -> Snapshot:
        """Every frame at `revision` (default: the head), read in one transaction."""
        with self._read() as conn:
            return self._load(conn, revision)

    def frame(self, name: str, revision: int | None = None) -> FrameRecord:
        """One frame (a name or a path) at `revision`; FrameNotFoundError if none."""
        with self._read() as conn:
            return self._load(conn, revision, [name]).frame(name)

    def frames(self, revision: int | None = None) -> dict[str, FrameRecord]:
        """Every frame at `revision`, roots included, parents first."""
        return dict(self.snapshot(revision).frames)

    def resolve(self, a: str, b: str, revision: int | None = None) -> np.ndarray:
        """T_a_b [m] at `revision` (default: the head, read now); `a` and `b` must be in the
        same tree. A revision asked twice running has its frames read from the file once
        more and kept (a committed revision never changes), for the last `VIEWS_KEPT`
        revisions so asked; a revision asked once (a writer committing all the time) reads
        only the frames of the two chains."""
        with self._read() as conn:
            rev = self._revision(revision, self._head(conn))
            view = self._views.pop(rev, None)
            if view is None:
                if rev != self._missed:  # asked once: read only the two chains' frames
                    self._missed = rev
                    return self._load(conn, rev, [a, b]).resolve(a, b)
                view = self._load(conn, rev)  # asked again: keep the revision's frames
            self._views[rev] = view  # the newest asked last
            while len(self._views) > VIEWS_KEPT:
                del self._views[next(iter(self._views))]
            return view.resolve(a, b)

    def region_model(self, region: str, revision: int | None = None) -> dict[str, Any] | None:
        """The local error model of `region` (a frame of kind region, a name or a path) at
        `revision` (default: the head); None if it has none then. FrameNotFoundError if no
        such frame, DatabaseError if it is not a region."""
        with self._read() as conn:
            snap = self._load(conn, revision, [region])
            rec = snap.frame(region)
            if rec.kind != "region":
                raise DatabaseError(
                    f"{rec.name!r} is a {rec.kind} frame, not a region: only "
                    "regions carry a local error model"
                )
            entry = self._models(conn, snap.revision, rec.name).get(rec.name)
        return None if entry is None else entry[1]

    def robot(self) -> RobotSpec:
        """The robot of the cell."""
        with self._read() as conn:
            (text,) = conn.execute("SELECT value FROM meta WHERE key = 'robot'").fetchone()
        return ds.robot_from_json(ds.loads(text))

    def tools(self) -> dict[str, ToolSpec]:
        """The tools of the cell by name; each one's TCF is the frame of the same name."""
        with self._read() as conn:
            rows = conn.execute("SELECT name, kind, params FROM tools ORDER BY rowid").fetchall()
        return {name: ds.tool_from_row(name, kind, params) for name, kind, params in rows}

    def virtual_cell(self) -> Path | None:
        """The cell file whose virtual cell this database runs on (absolute), as recorded
        when it was made; None if it records none (the file may since have gone)."""
        with self._read() as conn:
            row = conn.execute(
                "SELECT value FROM meta WHERE key = ?", (ds.VIRTUAL_CELL_KEY,)
            ).fetchone()
        return None if row is None else Path(ds.loads(row[0]))

    def spec(self, revision: int | None = None) -> CellSpec:
        """The whole cell at `revision` (frames parent first, roots left out), e.g. to export."""
        with self._read() as conn:
            snap = self._load(conn, revision)
            meta = {k: ds.loads(v) for k, v in conn.execute("SELECT key, value FROM meta")}
            tools = conn.execute("SELECT name, kind, params FROM tools ORDER BY rowid").fetchall()
        frames = {
            r.name: FrameSpec(r.name, r.parent, r.kind, np.array(r.T), copy.deepcopy(r.attrs))
            for r in snap.frames.values()
            if r.parent is not None
        }
        return CellSpec(
            name=meta["name"],
            robot=ds.robot_from_json(meta["robot"]),
            tools={n: ds.tool_from_row(n, k, p) for n, k, p in tools},
            frames=frames,
            description=meta["description"],
            source=meta["source"],
            base_dir=meta["base_dir"],
        )

    def history(self, frame: str | None = None) -> list[Revision]:
        """Every revision, oldest first, or those that changed `frame` (its pose, or its
        model if it is a region), each with all its changes and models."""
        where, params = "", {}
        with self._read() as conn:
            if frame is not None:
                snap = self._load(conn, None, [frame])
                params = {"fid": snap.frame_id(frame)}
                where = (
                    "WHERE revision_id IN (SELECT revision_id FROM poses WHERE frame_id = :fid "
                    "UNION SELECT revision_id FROM region_models WHERE frame_id = :fid)"
                )
            changes: dict[int, list[Change]] = {}
            for rev, name, *vals in conn.execute(ds.HISTORY.format(where=where), params):
                old = None if vals[7] is None else se3.from_pq(vals[7:])
                changes.setdefault(rev, []).append(Change(name, old, se3.from_pq(vals[:7])))
            models: dict[int, list[ModelChange]] = {}
            for rev, name, new, old in conn.execute(ds.MODEL_HISTORY.format(where=where), params):
                models.setdefault(rev, []).append(
                    ModelChange(
                        name,
                        None if old is None else ds.loads(old),
                        None if new is None else ds.loads(new),
                    )
                )
            rows = conn.execute("SELECT id, time, source, reason, data FROM revisions ORDER BY id")
            return [
                Revision(i, t, s, r, ds.loads(d), changes.get(i, []), models.get(i, []))
                for i, t, s, r, d in rows
                if i in changes or i in models
            ]

    def changes(self, revision: int) -> list[Change]:
        """The frame changes of one revision (old and new pose each), read without the rest
        of the history."""
        with self._read() as conn:
            rev = self._revision(revision, self._head(conn))
            # the window over every pose keeps each change's previous value
            rows = conn.execute(
                ds.HISTORY.format(where="WHERE revision_id = :rev"), {"rev": rev}
            ).fetchall()
        return [
            Change(name, None if v[7] is None else se3.from_pq(v[7:]), se3.from_pq(v[:7]))
            for _, name, *v in rows
        ]

    # ---- writing -------------------------------------------------------

    def _insert_revision(
        self,
        conn: sqlite3.Connection,
        source: str,
        reason: str,
        data: str,
        poses: Mapping[int, tuple[float, ...]],
        models: Mapping[int, str | None] | None = None,
    ) -> int:
        cur = conn.execute(
            "INSERT INTO revisions(time, source, reason, data) VALUES (?, ?, ?, ?)",
            (ds.now(), source, reason, data),
        )
        rev = ds.row_id(cur, "the new revision")
        for fid, pq in poses.items():  # one statement per frame
            conn.execute("INSERT INTO poses VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)", (fid, rev, *pq))
        for fid, model in (models or {}).items():
            conn.execute("INSERT INTO region_models VALUES (?, ?, ?)", (fid, rev, model))
        return rev

    @staticmethod
    def _model_json(region: str, model: Any) -> str | None:
        """A region model as stored: a JSON object, or None (the region unmapped)."""
        if model is None:
            return None
        if not isinstance(model, Mapping):
            raise DatabaseError(
                f"the model of region {region!r} must be a mapping (or None to "
                f"unmap it), found {type(model).__name__}"
            )
        return ds.to_json(dict(model), f"the model of region {region!r}")

    def apply(
        self,
        changes: Mapping[str, np.ndarray],
        source: str,
        reason: str,
        data: dict[str, Any] | None = None,
        models: Mapping[str, Mapping[str, Any] | None] | None = None,
        base: int | None = None,
    ) -> int:
        """One new revision setting several frames' poses T_parent_frame [m] and regions'
        local error models, all or nothing.

        `source` is 'calibration', 'manual' or 'nominal'; `data` (JSON-safe, numpy
        allowed) is kept with the revision. `models` maps a region (a frame of kind
        region) to its new model (a JSON-safe mapping; None removes it). At least one
        frame or model must change. Returns the new revision.

        `base`: the revision the new values were computed from (optimistic concurrency).
        If a later revision changed one of the same frames or models, nothing is written
        and `ConflictError` names it (the write would undo it); later revisions that changed
        other frames are kept, the write applied over them (rebased), and the revision's
        data records `base`.
        """
        if source not in ds.SOURCES or source == "rollback":
            raise DatabaseError(
                f"unknown revision source {source!r} "
                "(expected 'calibration', 'manual' or 'nominal')"
            )
        ds.check_reason(reason)
        if data is not None and not isinstance(data, Mapping):
            raise DatabaseError(f"revision data must be a mapping, found {type(data).__name__}")
        data_json = ds.to_json(dict(data or {}), "the revision's data")
        models = dict(models or {})
        if not changes and not models:
            raise DatabaseError("apply() needs at least one frame or region model to change")
        pqs = {name: se3.to_pq(ds.check_pose(name, T)) for name, T in changes.items()}
        texts = {name: self._model_json(name, m) for name, m in models.items()}
        with self._write() as conn:
            snap = self._load(conn, None, [*pqs, *texts])
            poses: dict[int, tuple[float, ...]] = {}
            for name, pq in pqs.items():
                if snap.frame(name).parent is None:
                    raise DatabaseError(f"the root frame {name!r} cannot be changed")
                fid = snap.frame_id(name)
                if fid in poses:
                    raise DatabaseError(f"frame {snap.frame(name).name!r} is given twice")
                poses[fid] = pq
            rows: dict[int, str | None] = {}
            for name, text in texts.items():
                rec = snap.frame(name)
                if rec.kind != "region":
                    raise DatabaseError(
                        f"{rec.name!r} is a {rec.kind} frame, not a region: only "
                        "regions carry a local error model"
                    )
                fid = snap.frame_id(name)
                if fid in rows:
                    raise DatabaseError(f"the model of region {rec.name!r} is given twice")
                rows[fid] = text
            if base is not None and (head := self._check_base(conn, base, [*poses, *rows])) > base:
                log.info("rebased over revisions %d-%d (other frames)", base + 1, head)
                data_json = ds.to_json({**dict(data or {}), "base": base}, "the revision's data")
            rev = self._insert_revision(conn, source, reason, data_json, poses, rows)
        log.info(
            "revision %d (%s): %d frame(s), %d region model(s): %s",
            rev,
            source,
            len(poses),
            len(rows),
            reason,
        )
        return rev

    def _check_base(self, conn: sqlite3.Connection, base: int, fids: list[int]) -> int:
        """The head; ConflictError if a revision after `base` changed one of the frames
        `fids` (its pose, or its model for a region)."""
        head = self._head(conn)
        if not 1 <= base <= head:
            raise RevisionNotFoundError(base, head)
        if base == head or not fids:
            return head
        marks = ", ".join("?" * len(fids))
        rows = conn.execute(
            "SELECT r.id, r.source, r.reason, f.name FROM revisions r JOIN ("
            "SELECT revision_id, frame_id FROM poses UNION "
            "SELECT revision_id, frame_id FROM region_models) c ON c.revision_id = r.id "
            f"JOIN frames f ON f.id = c.frame_id WHERE r.id > ? AND c.frame_id IN ({marks}) "
            "ORDER BY r.id",
            (base, *fids),
        ).fetchall()
        if rows:
            changed = [(int(i), str(s), str(r), str(n)) for i, s, r, n in rows]
            said = "; ".join(f"{n!r} at revision {i} ({s}: {r})" for i, s, r, n in changed[:3])
            raise ConflictError(
                f"not written: computed from revision {base}, but since then {said}"
                + (f" and {len(changed) - 3} more" if len(changed) > 3 else "")
                + "; writing would undo that (nothing was changed: run it again from the head)",
                base,
                changed,
            )
        return head

    def set_frame(self, name: str, T: np.ndarray, reason: str, base: int | None = None) -> int:
        """Set one frame's pose T_parent_frame [m] by hand (source 'manual'): the new revision.
        `base`: the revision `T` was computed from (`apply`)."""
        return self.apply({name: T}, "manual", reason, base=base)

    def rollback(self, revision: int, reason: str) -> int:
        """A new revision (source 'rollback') giving every frame its pose and every region
        its model (or none) at `revision` again.

        Only frames and models that differ are written. DatabaseError if nothing
        differs (e.g. `revision` is the head): no empty revision is made.
        """
        ds.check_reason(reason)
        with self._write() as conn:
            head = self._head(conn)
            rev = self._revision(revision, head)
            query = ds.FRAMES_AT_REVISION.format(where="")
            now = {row[0]: tuple(row[6:]) for row in conn.execute(query, {"rev": head})}
            then = {row[0]: tuple(row[6:]) for row in conn.execute(query, {"rev": rev})}
            poses = {fid: pq for fid, pq in then.items() if now[fid] != pq}
            mq = ds.MODELS_AT_REVISION.format(where="")
            ids = {name: fid for fid, name in conn.execute("SELECT id, name FROM frames")}
            m_now = {ids[n]: m for n, _, m in conn.execute(mq, {"rev": head})}
            m_then = {ids[n]: m for n, _, m in conn.execute(mq, {"rev": rev})}
            models = {
                fid: m_then.get(fid)
                for fid in m_now.keys() | m_then.keys()
                if m_now.get(fid) != m_then.get(fid)
            }
            if not poses and not models:
                raise DatabaseError(
                    f"already at revision {rev}: nothing to roll back"
                    if rev == head
                    else f"already at revision {rev}'s poses: the head {head} has them all"
                )
            data = ds.dumps({"to_revision": rev, "from_revision": head})
            new = self._insert_revision(conn, "rollback", reason, data, poses, models)
        log.info(
            "revision %d: rolled back to %d (%d frame(s), %d model(s)): %s",
            new,
            rev,
            len(poses),
            len(models),
            reason,
        )
        return new
