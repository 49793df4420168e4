"""The cell database: create/open, apply, rollback, history, resolution, round trip."""

from __future__ import annotations

import dataclasses
import os
import sqlite3
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from robline.cell.db import VIEWS_KEPT, CellDatabase, Snapshot
from robline.cell.spec import CellSpec, FrameSpec
from robline.errors import DatabaseError, FrameNotFoundError, RevisionNotFoundError
from robline.geometry import se3

POSE_TOL = 1e-12  #: stored and read back poses agree to this [m] and per matrix entry
MM = 1e-3


def random_pose(rng: np.random.Generator, reach: float = 0.5) -> np.ndarray:
    """A uniformly random rotation and a translation within `reach` [m]."""
    q = rng.normal(size=4)
    return se3.pose(se3.quat_to_matrix(q / np.linalg.norm(q)), rng.uniform(-reach, reach, 3))


def normalise(value: Any) -> Any:
    """Tuples to lists, recursively, so that JSON round trips compare equal."""
    if isinstance(value, (tuple, list)):
        return [normalise(v) for v in value]
    if isinstance(value, dict):
        return {k: normalise(v) for k, v in value.items()}
    return value


def pose_of(spec: CellSpec, name: str) -> np.ndarray:
    """T_root_name composed by hand from the spec."""
    T = np.eye(4)
    while name in spec.frames:
        T = spec.frames[name].T @ T
        name = spec.frames[name].parent
    return T


def assert_pose(A: np.ndarray, B: np.ndarray, tol: float = POSE_TOL) -> None:
    assert np.abs(np.asarray(A) - np.asarray(B)).max() <= tol


def assert_unchanged(db: CellDatabase, spec: CellSpec) -> None:
    assert db.head() == 1
    assert len(db.history()) == 1
    for name, f in spec.frames.items():
        rec = db.frame(name)
        assert rec.revision == 1
        assert_pose(rec.T, f.T)


# ---- create and open ----------------------------------------------------------


def test_create_gives_revision_one_with_every_frame(db: CellDatabase, spec: CellSpec) -> None:
    assert db.head() == 1
    (rev,) = db.history()
    assert (rev.id, rev.source, rev.reason, rev.data) == (1, "nominal", "db init", {})
    assert rev.time.endswith("+00:00")
    frames = db.frames()
    assert set(frames) == {"world", "flange", *spec.frames}
    assert {c.frame for c in rev.changes} == set(frames)
    assert all(c.old is None for c in rev.changes)
    for root in ("world", "flange"):
        assert frames[root].parent is None
        assert_pose(frames[root].T, np.eye(4), 0.0)


def test_frames_come_parent_first(db: CellDatabase) -> None:
    seen: set[str] = set()
    for name, rec in db.frames().items():
        assert rec.parent is None or rec.parent in seen
        seen.add(name)


def test_create_sorts_frames_listed_child_first(tmp_path: Path, spec: CellSpec) -> None:
    spec.frames = dict(reversed(list(spec.frames.items())))
    with CellDatabase.create(tmp_path / "c.db", spec) as db:
        assert_pose(db.resolve("world", "p1"), pose_of(spec, "p1"))


def test_reopen_sees_the_same_cell(db_path: Path, spec: CellSpec) -> None:
    with CellDatabase.open(db_path) as db:
        T = random_pose(np.random.default_rng(1))
        db.set_frame("p2", T, "moved by hand")
    with CellDatabase.open(db_path) as db:
        assert db.head() == 2
        assert_pose(db.frame("p2").T, T)


def test_create_refuses_an_existing_path(db_path: Path, spec: CellSpec) -> None:
    before = db_path.read_bytes()
    with pytest.raises(DatabaseError, match="already exists"):
        CellDatabase.create(db_path, spec)
    assert db_path.read_bytes() == before


def test_create_overwrite_replaces_the_file(db_path: Path, spec: CellSpec) -> None:
    with CellDatabase.open(db_path) as db:
        db.set_frame("p1", np.eye(4), "old history")
    spec.name = "second cell"
    with CellDatabase.create(db_path, spec, "rebuilt", overwrite=True) as db:
        assert db.spec().name == "second cell"
        assert db.head() == 1
        assert db.history()[0].reason == "rebuilt"


def _orphan(spec: CellSpec) -> None:
    spec.frames["p9"] = FrameSpec("p9", "nowhere", "feature", np.eye(4))


def _cycle(spec: CellSpec) -> None:
    spec.frames["q1"] = FrameSpec("q1", "q2", "frame", np.eye(4))
    spec.frames["q2"] = FrameSpec("q2", "q1", "frame", np.eye(4))


def _bad_kind(spec: CellSpec) -> None:
    spec.frames["p1"].kind = "feeture"


def _sheared(spec: CellSpec) -> None:
    spec.frames["p2"].T = spec.frames["p2"].T @ np.diag([1.0, 1.01, 1.0, 1.0])


def _unjsonable(spec: CellSpec) -> None:
    spec.frames["a1"].attrs["when"] = object()


def _nan_attr(spec: CellSpec) -> None:
    spec.frames["a1"].attrs["tolerance"]["position"] = float("nan")


def _tool_without_tcf(spec: CellSpec) -> None:
    del spec.frames["camera"]


def _tool_in_world(spec: CellSpec) -> None:
    spec.frames["camera"].parent = "world"


@pytest.mark.parametrize(
    "spoil, match",
    [
        (_orphan, "nowhere"),
        (_cycle, "cycle"),
        (_bad_kind, "feeture"),
        (_sheared, "orthonormal"),
        (_unjsonable, "JSON"),
        (_nan_attr, "JSON"),
        (_tool_without_tcf, "TCF"),
        (_tool_in_world, "TCF"),
    ],
)
def test_create_failure_leaves_no_file(
    tmp_path: Path, spec: CellSpec, spoil: Any, match: str
) -> None:
    spoil(spec)
    with pytest.raises(DatabaseError, match=match):
        CellDatabase.create(tmp_path / "cell.db", spec)
    assert os.listdir(tmp_path) == []


def test_missing_parent_is_a_frame_not_found_error_with_a_hint(
    tmp_path: Path, spec: CellSpec
) -> None:
    spec.frames["p9"] = FrameSpec("p9", "p_rf", "feature", np.eye(4))
    with pytest.raises(FrameNotFoundError, match="p_ref"):
        CellDatabase.create(tmp_path / "cell.db", spec)


def test_create_failure_while_moving_into_place_leaves_nothing(
    tmp_path: Path, spec: CellSpec, monkeypatch: pytest.MonkeyPatch
) -> None:
    def refuse(*args: Any, **kwargs: Any) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "link", refuse)
    with pytest.raises(DatabaseError, match=r"cannot create .*cell.db: disk full"):
        CellDatabase.create(tmp_path / "cell.db", spec)
    assert os.listdir(tmp_path) == []


def test_failed_overwrite_keeps_the_old_database(
    db_path: Path, spec: CellSpec, monkeypatch: pytest.MonkeyPatch
) -> None:
    with CellDatabase.open(db_path) as db:
        db.set_frame("p1", np.eye(4), "keep me")

    def refuse(*args: Any, **kwargs: Any) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(DatabaseError, match="disk full"):
        CellDatabase.create(db_path, spec, overwrite=True)
    monkeypatch.undo()
    assert sorted(os.listdir(db_path.parent)) == ["cell.db"]
    with CellDatabase.open(db_path) as db:
        assert db.head() == 2
        assert db.history()[-1].reason == "keep me"


def test_open_a_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "none.db"
    with pytest.raises(DatabaseError, match=r"none.db"):
        CellDatabase.open(path)
    assert not path.exists()


@pytest.mark.parametrize("content", [b"", b"cell:\n  name: x\n", b"\0" * 4096])
def test_open_a_file_that_is_not_sqlite(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "cell.yaml"
    path.write_bytes(content)
    with pytest.raises(DatabaseError, match=r"cell.yaml.*not a robline"):
        CellDatabase.open(path)
    assert path.read_bytes() == content


def test_open_another_programs_sqlite_file_leaves_it_alone(tmp_path: Path) -> None:
    path = tmp_path / "other.db"
    conn = sqlite3.connect(path)
    conn.execute("CREATE TABLE t(x)")
    conn.commit()
    conn.close()
    with pytest.raises(DatabaseError, match=r"other.db is not a robline cell database"):
        CellDatabase.open(path)
    conn = sqlite3.connect(path)
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "delete"
    conn.close()


def test_open_a_newer_schema(db_path: Path) -> None:
    conn = sqlite3.connect(db_path)
    conn.execute("PRAGMA user_version=99")
    conn.close()
    with pytest.raises(DatabaseError, match="schema version 99"):
        CellDatabase.open(db_path)


def test_connection_settings(db: CellDatabase) -> None:
    conn = db._conn
    assert conn is not None
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert conn.execute("PRAGMA foreign_keys").fetchone()[0] == 1
    assert conn.execute("PRAGMA synchronous").fetchone()[0] == 2  # FULL
    assert conn.execute("PRAGMA busy_timeout").fetchone()[0] >= 1000


def test_a_closed_database_says_so(db_path: Path) -> None:
    db = CellDatabase.open(db_path)
    db.close()
    db.close()
    with pytest.raises(DatabaseError, match="closed"):
        db.head()


# ---- apply --------------------------------------------------------------------


def test_apply_sets_several_frames_in_one_revision(db: CellDatabase, spec: CellSpec) -> None:
    rng = np.random.default_rng(11)
    T1, T2 = random_pose(rng), random_pose(rng)
    data = {"rms": 12e-6, "samples": np.arange(3.0), "n": np.int64(3)}
    rev = db.apply({"p1": T1, "p_region/p2": T2}, "calibration", "rigid-body fit", data)
    assert rev == db.head() == 2
    assert_pose(db.frame("p1").T, T1)
    assert_pose(db.frame("p2").T, T2)
    assert db.frame("p1").revision == 2
    assert db.frame("p3").revision == 1
    last = db.history()[-1]
    assert (last.id, last.source, last.reason) == (2, "calibration", "rigid-body fit")
    assert last.data == {"rms": 12e-6, "samples": [0.0, 1.0, 2.0], "n": 3}
    changes = {c.frame: c for c in last.changes}
    assert set(changes) == {"p1", "p2"}
    assert_pose(changes["p1"].old, spec.frames["p1"].T)
    assert_pose(changes["p1"].new, T1)


def test_set_frame_is_a_manual_revision(db: CellDatabase) -> None:
    T = se3.trans(0.1, 0.2, 0.3)
    assert db.set_frame("base", T, "base moved") == 2
    assert db.history()[-1].source == "manual"
    assert_pose(db.frame("base").T, T)


def _reflection() -> np.ndarray:
    return np.diag([1.0, 1.0, -1.0, 1.0])


def _nan() -> np.ndarray:
    T = np.eye(4)
    T[1, 3] = np.nan
    return T


def _scaled() -> np.ndarray:
    return np.diag([1.001, 1.0, 1.0, 1.0])


def _projective() -> np.ndarray:
    T = np.eye(4)
    T[3, 0] = 0.5
    return T


@pytest.mark.parametrize(
    "changes, source, reason, error, match",
    [
        ({"p1": "good", "p11": "good"}, "calibration", "r", FrameNotFoundError, "'p11'.*'p1'"),
        ({"p1": "good", "p2": _scaled()}, "calibration", "r", DatabaseError, "'p2'.*orthonormal"),
        ({"p1": "good", "p2": _reflection()}, "calibration", "r", DatabaseError, "determinant"),
        ({"p1": "good", "p2": _nan()}, "calibration", "r", DatabaseError, "NaN"),
        ({"p1": "good", "p2": _projective()}, "calibration", "r", DatabaseError, "last row"),
        ({"p1": "good", "p2": np.eye(3)}, "calibration", "r", DatabaseError, "shape"),
        ({"p1": "good", "world": "good"}, "calibration", "r", DatabaseError, "root"),
        ({"p1": "good", "p_ref/p1": "good"}, "calibration", "r", DatabaseError, "twice"),
        ({"p1": "good", "base/p2": "good"}, "calibration", "r", FrameNotFoundError, "ancestor"),
        ({"p1": "good"}, "calibration", "  ", DatabaseError, "reason"),
        ({"p1": "good"}, "guess", "r", DatabaseError, "source"),
        ({"p1": "good"}, "rollback", "r", DatabaseError, "source"),
        ({}, "manual", "r", DatabaseError, "at least one"),
    ],
)
def test_apply_with_one_bad_input_changes_nothing(
    db: CellDatabase,
    spec: CellSpec,
    changes: dict[str, Any],
    source: str,
    reason: str,
    error: type[Exception],
    match: str,
) -> None:
    good = random_pose(np.random.default_rng(5))
    changes = {k: good if isinstance(v, str) else v for k, v in changes.items()}
    with pytest.raises(error, match=match):
        db.apply(changes, source, reason)
    assert_unchanged(db, spec)


def test_apply_with_unstorable_data_changes_nothing(db: CellDatabase, spec: CellSpec) -> None:
    with pytest.raises(DatabaseError, match="JSON"):
        db.apply({"p1": np.eye(4)}, "calibration", "fit", {"residual": float("inf")})
    assert_unchanged(db, spec)


def test_a_nearly_orthonormal_rotation_is_stored_as_an_exact_one(db: CellDatabase) -> None:
    T = se3.pose(se3.rot_z(0.3), (0.1, 0.0, 0.0))
    T[:3, :3] *= 1 + 1e-7  # within se3.ROTATION_TOL
    db.set_frame("p1", T, "rounded input")
    assert se3.rotation_defect(db.frame("p1").T[:3, :3]) < 1e-15
    assert_pose(db.frame("p1").T, T, 1e-6)


# ---- history and rollback -----------------------------------------------------


@pytest.fixture
def three_revisions(db: CellDatabase) -> dict[int, dict[str, np.ndarray]]:
    """Revisions 2 (p1, p2) and 3 (p2, p3) on top of 1; the frames' poses at each."""
    rng = np.random.default_rng(3)
    db.apply({"p1": random_pose(rng), "p2": random_pose(rng)}, "calibration", "fit 1")
    db.apply({"p2": random_pose(rng), "p3": random_pose(rng)}, "calibration", "fit 2")
    return {r: {n: f.T for n, f in db.frames(r).items()} for r in (1, 2, 3)}


def test_history_is_oldest_first_and_filters_by_frame(
    db: CellDatabase, three_revisions: dict[int, dict[str, np.ndarray]]
) -> None:
    assert [r.id for r in db.history()] == [1, 2, 3]
    assert [r.id for r in db.history("p1")] == [1, 2]
    assert [r.id for r in db.history("p_ref/p3")] == [1, 3]
    assert [r.id for r in db.history("a1")] == [1]
    rev3 = db.history("p3")[-1]
    changes = {c.frame: c for c in rev3.changes}
    assert set(changes) == {"p2", "p3"}
    assert_pose(changes["p2"].old, three_revisions[2]["p2"])
    assert_pose(changes["p2"].new, three_revisions[3]["p2"])
    with pytest.raises(FrameNotFoundError):
        db.history("p4")


def test_historic_views(
    db: CellDatabase, three_revisions: dict[int, dict[str, np.ndarray]]
) -> None:
    for r, poses in three_revisions.items():
        snap = db.snapshot(r)
        assert snap.revision == r and snap.head == 3
        for name, T in poses.items():
            assert_pose(snap.frames[name].T, T)
    assert db.frame("p2", 1).revision == 1
    assert db.frame("p2", 2).revision == 2
    assert db.frame("p2").revision == 3
    assert_pose(db.frame("p1", revision=3).T, three_revisions[2]["p1"])
    with pytest.raises(RevisionNotFoundError, match="1 to 3"):
        db.frame("p1", revision=4)
    with pytest.raises(RevisionNotFoundError):
        db.snapshot(0)


def test_rollback_restores_the_changed_frames_only(
    db: CellDatabase, three_revisions: dict[int, dict[str, np.ndarray]]
) -> None:
    rev = db.rollback(2, "fit 2 was wrong")
    assert rev == db.head() == 4
    last = db.history()[-1]
    assert (last.source, last.reason, last.data) == (
        "rollback",
        "fit 2 was wrong",
        {"to_revision": 2, "from_revision": 3},
    )
    assert {c.frame for c in last.changes} == {"p2", "p3"}
    for name, T in three_revisions[2].items():
        assert_pose(db.frame(name).T, T, 0.0)
    assert db.frame("p1").revision == 2
    assert db.frame("p3").revision == 4

    assert db.rollback(1, "back to nominal") == 5
    assert {c.frame for c in db.history()[-1].changes} == {"p1", "p2"}  # p3 is nominal again
    for name, T in three_revisions[1].items():
        assert_pose(db.frame(name).T, T, 0.0)
    assert [r.id for r in db.history("p1")] == [1, 2, 5]


@pytest.mark.parametrize("revision", [0, -1, 4, 99])
def test_rollback_to_a_missing_revision_changes_nothing(
    db: CellDatabase, three_revisions: dict[int, dict[str, np.ndarray]], revision: int
) -> None:
    with pytest.raises(RevisionNotFoundError, match="revisions run from 1 to 3"):
        db.rollback(revision, "oops")
    assert db.head() == 3


def test_rollback_to_the_head_is_refused(
    db: CellDatabase, three_revisions: dict[int, dict[str, np.ndarray]]
) -> None:
    with pytest.raises(DatabaseError, match="already at revision 3"):
        db.rollback(3, "nothing")
    db.rollback(1, "to nominal")
    with pytest.raises(DatabaseError, match="already at revision 1"):
        db.rollback(1, "twice")
    with pytest.raises(DatabaseError, match="reason"):
        db.rollback(2, "")
    assert db.head() == 4


def test_rollback_rejects_a_non_integer_revision(db: CellDatabase) -> None:
    with pytest.raises(DatabaseError, match="whole number"):
        db.rollback(1.5, "float")  # type: ignore[arg-type]


# ---- resolution ---------------------------------------------------------------


def test_resolve_composes_the_chain(db: CellDatabase, spec: CellSpec) -> None:
    F = {n: f.T for n, f in spec.frames.items()}
    T_world_p1 = F["p_region"] @ F["p_ref"] @ F["p1"]
    T_world_p3 = F["p_region"] @ F["p_ref"] @ F["p3"]
    assert_pose(db.resolve("world", "p1"), T_world_p1)
    assert_pose(db.resolve("p1", "p3"), se3.inv(T_world_p1) @ T_world_p3)
    assert_pose(db.resolve("base", "a1"), se3.inv(F["base"]) @ F["p_region"] @ F["p_ref"] @ F["a1"])
    assert_pose(db.resolve("p_ref", "p2"), F["p2"])
    assert_pose(db.resolve("p2", "p_ref"), se3.inv(F["p2"]))
    assert_pose(db.resolve("p2", "p2"), np.eye(4))
    assert_pose(db.resolve("flange", "camera"), F["camera"])


def test_resolve_random_chains(tmp_path: Path, make_spec: Any) -> None:
    rng = np.random.default_rng(2024)
    chain = [
        FrameSpec(f"c{i}", "world" if i == 0 else f"c{i - 1}", "frame", random_pose(rng))
        for i in range(8)
    ]
    spec = make_spec(chain)
    with CellDatabase.create(tmp_path / "c.db", spec) as db:
        for _ in range(20):
            i, j = sorted(rng.choice(8, size=2, replace=False))
            expected = np.eye(4)
            for k in range(i + 1, j + 1):
                expected = expected @ spec.frames[f"c{k}"].T
            assert_pose(db.resolve(f"c{i}", f"c{j}"), expected, 1e-12)
            assert_pose(db.resolve(f"c{j}", f"c{i}"), se3.inv(expected), 1e-12)


def test_resolve_across_the_two_trees_is_refused(db: CellDatabase) -> None:
    with pytest.raises(DatabaseError, match=r"world tree.*flange tree"):
        db.resolve("base", "camera")
    with pytest.raises(DatabaseError, match=r"flange tree.*world tree"):
        db.snapshot().resolve("camera", "world")


def test_resolve_follows_revisions(db: CellDatabase, spec: CellSpec) -> None:
    T = se3.trans(0.0, 0.0, 0.01)
    db.set_frame("p_ref", T, "touch-off")
    F = {n: f.T for n, f in spec.frames.items()}
    assert_pose(db.resolve("world", "p1"), F["p_region"] @ T @ F["p1"])
    assert_pose(db.resolve("world", "p1", revision=1), F["p_region"] @ F["p_ref"] @ F["p1"])


def test_resolve_sees_another_connections_revision_at_once(
    db: CellDatabase, spec: CellSpec
) -> None:
    F = {n: f.T for n, f in spec.frames.items()}
    db.resolve("world", "p2")
    before = db.resolve("world", "p1")  # asked twice: the head's frames now kept in memory
    assert db.head() in db._views
    T = se3.trans(0.002, 0.0, 0.0)
    with CellDatabase.open(db.path) as other:  # another program commits a revision
        other.set_frame("p_ref", T, "touch-off")
    assert_pose(db.resolve("world", "p1"), F["p_region"] @ T @ F["p1"])
    assert_pose(db.resolve("world", "p1", revision=1), before)
    for rev in range(1, db.head() + 1):  # every kept revision answers as its snapshot
        assert_pose(db.resolve("p2", "a1", rev), db.snapshot(rev).resolve("p2", "a1"), 0.0)
    with pytest.raises(FrameNotFoundError, match=r"did you mean.*'p1'"):
        db.resolve("world", "p11")


def test_resolve_keeps_the_revisions_asked_twice_a_bounded_number(db: CellDatabase) -> None:
    for k in range(VIEWS_KEPT + 3):
        db.set_frame("p_ref", se3.trans(0.0, 0.0, 0.001 * k), f"touch-off {k}")
        db.resolve("world", "p1")  # asked once: nothing kept
        assert db.head() not in db._views
        db.resolve("world", "p2")  # asked again: its frames kept
    assert len(db._views) == VIEWS_KEPT
    assert max(db._views) == db.head()


@pytest.mark.parametrize("path", ["p_region/p1", "p_ref/p1", "p_region/p_ref/p1", "world/p1", "p1"])
def test_frame_paths(db: CellDatabase, spec: CellSpec, path: str) -> None:
    rec = db.frame(path)
    assert (rec.name, rec.parent, rec.kind) == ("p1", "p_ref", "feature")
    assert_pose(db.resolve(path, "p_region/p2"), se3.inv(spec.frames["p1"].T) @ spec.frames["p2"].T)


@pytest.mark.parametrize(
    "path, match",
    [
        ("p11", "'p11'.*did you mean.*'p1'"),
        ("p_regoin/p1", "'p_regoin/p1'.*did you mean 'p_region'"),
        ("p_region/p3x", "'p_region/p3x'.*did you mean 'p3'"),
        ("base/p1", "'base' is not an ancestor of 'p1'.*world/p_region/p_ref/p1"),
        ("p_ref/p_region/p1", "'p_ref' is not an ancestor of 'p_region'"),
        ("flange/p1", "not an ancestor"),
        ("p_region//p1", "joins names"),
        ("p2/p1", "not an ancestor"),
    ],
)
def test_bad_frame_paths(db: CellDatabase, path: str, match: str) -> None:
    with pytest.raises(FrameNotFoundError, match=match):
        db.frame(path)
    with pytest.raises(FrameNotFoundError, match=match):
        db.snapshot().frame(path)
    with pytest.raises(FrameNotFoundError):
        db.resolve("world", path)


def test_frame_record(db: CellDatabase, spec: CellSpec) -> None:
    rec = db.frame("a1")
    assert (rec.name, rec.parent, rec.kind, rec.revision) == ("a1", "p_ref", "target", 1)
    assert rec.attrs == spec.frames["a1"].attrs
    assert_pose(rec.T, spec.frames["a1"].T)


# ---- snapshots ----------------------------------------------------------------


def test_snapshot_is_an_immutable_view(db: CellDatabase, spec: CellSpec) -> None:
    snap = db.snapshot()
    assert isinstance(snap, Snapshot) and snap.revision == 1
    with pytest.raises(ValueError):
        snap.frames["p1"].T[0, 3] = 1.0
    with pytest.raises(TypeError):
        snap.frames["p1"] = snap.frames["p2"]  # type: ignore[index]
    with pytest.raises(dataclasses.FrozenInstanceError):
        snap.frames["p1"].name = "x"  # type: ignore[misc]
    db.set_frame("p_ref", np.eye(4), "later")
    assert_pose(snap.pose("p1"), pose_of(spec, "p1"))
    assert snap.root("camera") == "flange" and snap.root("p1") == "world"
    T = snap.pose("p1")
    T[0, 3] += 1.0  # a copy: the snapshot keeps its value
    assert_pose(snap.pose("p1"), pose_of(spec, "p1"))
    assert_pose(snap.resolve("p_region", "p1"), spec.frames["p_ref"].T @ spec.frames["p1"].T)


# ---- round trip ---------------------------------------------------------------


def assert_same_spec(a: CellSpec, b: CellSpec) -> None:
    for f in ("name", "description", "source", "base_dir"):
        assert getattr(a, f) == getattr(b, f)
    assert a.robot == b.robot
    assert normalise({n: dataclasses.asdict(t) for n, t in a.tools.items()}) == normalise(
        {n: dataclasses.asdict(t) for n, t in b.tools.items()}
    )
    assert set(a.frames) == set(b.frames)
    for name, fa in a.frames.items():
        fb = b.frames[name]
        assert (fa.name, fa.parent, fa.kind) == (fb.name, fb.parent, fb.kind)
        assert normalise(fa.attrs) == normalise(fb.attrs)
        assert_pose(fa.T, fb.T)


def test_spec_round_trip(db: CellDatabase, spec: CellSpec) -> None:
    back = db.spec()
    assert_same_spec(back, spec)
    assert list(back.frames) == list(spec.frames)  # already parent first: order kept
    assert db.robot() == spec.robot
    assert normalise(dataclasses.asdict(db.tools()["camera"])) == normalise(
        dataclasses.asdict(spec.tools["camera"])
    )


def test_spec_round_trip_twice_through_the_database(tmp_path: Path, db: CellDatabase) -> None:
    T = random_pose(np.random.default_rng(8))
    db.set_frame("p3", T, "moved")
    with CellDatabase.create(tmp_path / "copy.db", db.spec()) as copy:
        assert_same_spec(copy.spec(), db.spec())
        assert_pose(copy.frame("p3").T, T)
    assert_pose(db.spec(revision=1).frames["p3"].T, db.frame("p3", 1).T)


# ---- append-only --------------------------------------------------------------

P2 = "(SELECT id FROM frames WHERE name = 'p2')"
WORLD = "(SELECT id FROM frames WHERE name = 'world')"


def summary(db: CellDatabase) -> list[Any]:
    return [(r.id, r.reason, [(c.frame, c.new.tolist()) for c in r.changes]) for r in db.history()]


@pytest.mark.parametrize(
    "sql",
    [
        "UPDATE poses SET x = x + 1",
        "DELETE FROM poses",
        "UPDATE revisions SET reason = 'rewritten'",
        "DELETE FROM revisions WHERE id = 2",
        "DELETE FROM frames WHERE name = 'p1'",
        "UPDATE frames SET parent_id = 1 WHERE name = 'p1'",
        f"INSERT INTO poses VALUES ({P2}, 2, 0, 0, 0, 0, 0, 0, 1)",  # into an old revision
        f"INSERT INTO poses VALUES ({WORLD}, 3, 0, 0, 1, 0, 0, 0, 1)",  # a root moves
        f"INSERT INTO poses VALUES ({P2}, 3, 0, 0, 0, 0, 0, 0, 2)",  # not a unit quaternion
        "INSERT INTO revisions(time, source, reason) VALUES ('t', 'guess', 'r')",
        "INSERT INTO frames(name, parent_id, kind) VALUES ('loose', NULL, 'frame')",
    ],
)
def test_the_schema_refuses_to_rewrite_history(db: CellDatabase, db_path: Path, sql: str) -> None:
    db.set_frame("p1", np.eye(4), "revision 2")
    db.set_frame("p1", se3.trans(0.0, 0.0, 0.1), "revision 3")
    before = summary(db)
    conn = sqlite3.connect(db_path, isolation_level=None)
    conn.execute("PRAGMA foreign_keys=ON")
    try:
        with pytest.raises(sqlite3.IntegrityError):
            conn.execute(sql)
    finally:
        conn.close()
    assert summary(db) == before
