"""Crash and concurrency campaign on the cell database (issue 16).

    .venv/bin/python benchmarks/crash.py [--kills 200] [--read-seconds 20] [--seed 0]

1. **Kills.** `--kills` times, one writer is started and SIGKILLed after a random delay
   (uniform over the writer's usual run time, so most die mid-write): `robline db set`,
   `robline db rollback`, `robline calibrate tcf_z`, `robline db init` (a new file), and a
   Python loop writing revisions through the API. After each, the database is checked:
   SQLite's `integrity_check`, no revision without its rows (a partial write), the head
   snapshot complete (every frame), and for `db init` either no file or a whole database.
2. **Concurrent reads.** Two writer processes write revisions that move two frames by the
   same amount in one transaction, while three reader processes take snapshots; a reader
   that sees the two frames disagree has read a torn revision. Every lock error must be
   handled inside robline (a reader or writer that raises counts as a failure).
3. **The lost update.** A `tcf_z` correction computed at revision r, a manual edit of the
   same tool at r + 1: the correction is refused (`ConflictError`), the edit kept.

Prints the counts; a benchmark, not a test (tests/cell/test_db_durability.py,
test_db_concurrency.py and test_db_conflict.py run small versions). Asserts nothing.
"""

from __future__ import annotations

import argparse
import collections
import multiprocessing as mp
import os
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from robline.cell.db import CellDatabase  # noqa: E402
from robline.cell.loader import load_cell  # noqa: E402
from robline.geometry import trans  # noqa: E402

CELL = ROOT / "cells" / "scara_assembly.yaml"
PY = sys.executable
#: each writer's command line and the window its kill is drawn from [s]
WRITERS = {
    "db set": (lambda db, i: [PY, "-m", "robline.cli", "db", "set", "--db", db, "cal_dot",
                              "--xyz", f"{i % 7}", "0", "2", "--reason", f"kill {i}"], 0.2, 1.0),
    "db rollback": (lambda db, i: [PY, "-m", "robline.cli", "db", "rollback", "--db", db, "1"],
                    0.2, 1.0),
    "calibrate tcf_z": (lambda db, i: [PY, "-m", "robline.cli", "calibrate", "tcf_z", "--db",
                                       db, "-o", "camera=none"], 0.3, 2.5),
    "db init": (lambda db, i: [PY, "-m", "robline.cli", "db", "init", str(CELL), "--db",
                               f"{db}.new{i}"], 0.2, 1.2),
    "api loop": (lambda db, i: [PY, "-c", API_LOOP, db], 0.3, 1.5),
}
API_LOOP = """
import sys
from robline.cell.db import CellDatabase
from robline.geometry import trans
db = CellDatabase.open(sys.argv[1])
k = 0
while True:
    T = db.frame("tablet").T
    db.apply({"tablet": T @ trans(1e-6, 0, 0), "cal_dot": db.frame("cal_dot").T}, "manual",
             f"loop {k}")
    k += 1
"""


def check(path: str) -> str | None:
    """None if the database at `path` is whole, else what is wrong."""
    try:
        conn = sqlite3.connect(path)
        if conn.execute("PRAGMA integrity_check").fetchone()[0] != "ok":
            return "integrity_check failed"
        orphan = conn.execute(
            "SELECT count(*) FROM revisions r WHERE r.id > 1 AND NOT EXISTS (SELECT 1 FROM "
            "poses p WHERE p.revision_id = r.id) AND NOT EXISTS (SELECT 1 FROM region_models m "
            "WHERE m.revision_id = r.id)"
        ).fetchone()[0]
        conn.close()
        if orphan:
            return f"{orphan} revision(s) without their rows"
        with CellDatabase.open(path) as db:
            n_frames = len(db.snapshot().frames)
        conn = sqlite3.connect(path)
        n_table = conn.execute("SELECT count(*) FROM frames").fetchone()[0]
        conn.close()
        if n_frames != n_table:
            return f"the head snapshot has {n_frames} of {n_table} frames"
    except Exception as exc:  # what the campaign counts
        return f"{type(exc).__name__}: {exc}"
    return None


def kills(n: int, folder: Path, rng: np.random.Generator) -> None:
    db = str(folder / "cell.db")
    CellDatabase.create(db, load_cell(CELL)).close()
    counts: dict[str, collections.Counter[str]] = collections.defaultdict(collections.Counter)
    t0 = time.perf_counter()
    for i in range(n):
        name = list(WRITERS)[i % len(WRITERS)]
        argv, lo, hi = WRITERS[name]
        proc = subprocess.Popen(argv(db, i), cwd=ROOT, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        time.sleep(float(rng.uniform(lo, hi)))
        finished = proc.poll() is not None
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        problem = check(db)
        if name == "db init":
            new = f"{db}.new{i}"
            if os.path.exists(new):
                problem = problem or check(new)
                os.remove(new)
        counts[name]["finished first" if finished else "killed"] += 1
        counts[name]["corrupt or partial" if problem else "whole"] += 1
        if problem:
            print(f"  kill {i} ({name}): {problem}")
    with CellDatabase.open(db) as d:
        head = d.head()
    print(f"kills: {n} in {time.perf_counter() - t0:.0f} s; the database at revision {head}")
    for name, c in counts.items():
        print(f"  {name:16s} " + ", ".join(f"{k} {v}" for k, v in sorted(c.items())))


def _writer(path: str, seconds: float, out: mp.Queue) -> None:
    """Moves two frames alike, each write computed from one snapshot and checked against
    it (`base`): the other writer's write in between is a conflict, retried."""
    from robline.errors import ConflictError  # noqa: PLC0415

    db = CellDatabase.open(path)
    n, conflicts, fails, end = 0, 0, 0, time.time() + seconds
    while time.time() < end:
        try:
            snap = db.snapshot()
            a, b = snap.frame("tablet").T, snap.frame("cal_plate").T
            db.apply({"tablet": a @ trans(1e-6, 0, 0), "cal_plate": b @ trans(1e-6, 0, 0)},
                     "manual", "pair", base=snap.revision)
            n += 1
        except ConflictError:
            conflicts += 1
        except Exception:  # what the campaign counts
            fails += 1
    out.put(("writes", n, fails, conflicts))


def _reader(path: str, seconds: float, offset: float, out: mp.Queue) -> None:
    db = CellDatabase.open(path)
    n, torn, fails, end = 0, 0, 0, time.time() + seconds
    while time.time() < end:
        try:
            snap = db.snapshot()
            dx = snap.frame("tablet").T[0, 3] - snap.frame("cal_plate").T[0, 3]
            torn += abs(dx - offset) > 1e-9
            n += 1
        except Exception:
            fails += 1
    out.put(("reads", n, fails, torn))


def concurrent(seconds: float, folder: Path) -> None:
    path = str(folder / "conc.db")
    with CellDatabase.create(path, load_cell(CELL)) as db:
        offset = db.frame("tablet").T[0, 3] - db.frame("cal_plate").T[0, 3]
    q: mp.Queue = mp.Queue()
    procs = [mp.Process(target=_writer, args=(path, seconds, q)) for _ in range(2)]
    procs += [mp.Process(target=_reader, args=(path, seconds, offset, q)) for _ in range(3)]
    for p in procs:
        p.start()
    results = [q.get() for _ in procs]
    for p in procs:
        p.join()
    writes = sum(r[1] for r in results if r[0] == "writes")
    wfail = sum(r[2] for r in results if r[0] == "writes")
    clash = sum(r[3] for r in results if r[0] == "writes")
    reads = sum(r[1] for r in results if r[0] == "reads")
    rfail = sum(r[2] for r in results if r[0] == "reads")
    torn = sum(r[3] for r in results if r[0] == "reads")
    print(f"concurrent, {seconds:g} s: {writes} revisions by 2 writers ({wfail} failed, "
          f"{clash} refused as computed from a revision the other had passed, retried), "
          f"{reads} snapshots by 3 readers ({rfail} failed, {torn} torn); "
          f"the database {check(path) or 'whole'}")


def lost_update(folder: Path) -> None:
    from robline.calibration.base import apply_correction, StageContext  # noqa: PLC0415
    from robline.calibration.registry import get_stage  # noqa: PLC0415
    from robline.errors import ConflictError  # noqa: PLC0415
    from robline.robot.cell_robot import CellRobot  # noqa: PLC0415
    from robline.sim.cell import VirtualCell  # noqa: PLC0415
    from robline.cell.loader import load_cell_file  # noqa: PLC0415

    cell = load_cell_file(CELL)
    path = str(folder / "lost.db")
    db = CellDatabase.create(path, cell.spec)
    robot = CellRobot(db)
    vc = VirtualCell(cell.spec, cell.simulation, seed=0, q0=robot.parked)
    base = db.head()
    c = get_stage("tcf_z").run({"camera": "none"}, StageContext(db, robot, vc, vc.joints()))
    with CellDatabase.open(path) as other:
        edited = other.frame("vacuum").T @ trans(0.1e-3, 0, 0)
        other.set_frame("vacuum", edited, "a hand edit while tcf_z measured")
    try:
        apply_correction(db, c, base)
        print("lost update: the correction was applied over the edit (LOST)")
    except ConflictError as exc:
        kept = np.allclose(db.frame("vacuum").T, edited)
        print(f"lost update: refused ({str(exc)[:90]}...); the edit {'kept' if kept else 'LOST'}")
    db.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kills", type=int, default=200)
    ap.add_argument("--read-seconds", type=float, default=20.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        kills(args.kills, folder, np.random.default_rng(args.seed))
        concurrent(args.read_seconds, folder)
        lost_update(folder)
    return 0


if __name__ == "__main__":
    sys.exit(main())
