"""One virtual cell of `robline twin`: a task run on a fresh database of its cell, on the
virtual cell of one seed, scored against that cell's truth (a worker's unit of work).

A way says what runs: `on` the task as written (its calibrate steps included), `off` the
task without its calibrate steps, `oracle` the task without its calibrate steps planned
with the true cell (`robline.cli.twin_oracle`). Every run ends in a `CellRecord`: a cell
whose check fails, whose calibration fails, that stops, or that raises is recorded with
its status and reason, never dropped. The records are plain data (dataclasses of floats
and strings), so that they cross process and machine boundaries and are the JSON file.
"""

from __future__ import annotations

import os
import re
import tempfile
import time
import traceback
from dataclasses import dataclass, field, replace

import numpy as np

from robline.cell.db import CellDatabase
from robline.cell.loader import CellFile
from robline.cli.run import checked_cell
from robline.cli.twin_oracle import OracleJob, write_truth
from robline.errors import RoblineError
from robline.job.runner import Job, RunResult, start_joints
from robline.sim import VirtualCell, placement_report
from robline.task import parse_task
from robline.task.steps import Calibrate, Place, TaskScript

__all__ = ["WAYS", "CellRecord", "CellRun", "PartResult", "run_cell"]

WAYS = ("off", "on", "oracle")  #: in the order they are reported


@dataclass(frozen=True)
class CellRun:
    """What a worker runs: the task file (absolute path), the way, the seed, another cell
    file's virtual cell to run on (`sim`, None: the task's own), whether the oracle's cell
    has its repeatability noise switched off (a check of the oracle), and a cell file to
    run the task on instead of the one it names (`cell`)."""

    task: str
    way: str
    seed: int
    sim: str | None = None
    noise_free: bool = False
    cell: str | None = None


@dataclass
class PartResult:
    """One part of one run, scored against the truth: its error in the hole's axes (dx,
    dy, |(dx, dy)|, the turn about the hole's Z). SI ([m], [rad])."""

    part: str
    hole: str
    placed: bool
    met: bool
    position_error: float
    angle_error: float
    tolerance: float | None
    dx: float = 0.0
    dy: float = 0.0


@dataclass
class CellRecord:
    """One way on one seed: `status` ok | check failed | calibration failed | stopped |
    error, why (empty when ok), each placed part, the executed robot time of the
    calibrate steps and of the whole job [s], and the computer time of the run [s]."""

    way: str
    seed: int
    status: str
    reason: str = ""
    parts: list[PartResult] = field(default_factory=list)
    calibration_s: float = 0.0
    executed_s: float = 0.0
    wall_s: float = 0.0


_SCRIPTS: dict[tuple[str, bool, str | None], TaskScript] = {}
_CELLS: dict[str, CellFile] = {}
_DESIGNED: dict[tuple[str, str | None], TaskScript] = {}


def script_of(task: str, way: str, cell: str | None = None) -> TaskScript:
    """The task of a way (parsed once per process): without its calibrate steps for `off`
    and `oracle`; on `cell` instead of its own cell file if given. RoblineError if the
    task does not parse."""
    key = (task, way != "on", cell)
    if key not in _SCRIPTS:
        script = parse_task(task)
        if way != "on":
            script = replace(
                script, steps=tuple(s for s in script.steps if not isinstance(s, Calibrate))
            )
        if cell is not None:
            script = replace(script, cell=cell, db=None)
        _SCRIPTS[key] = script
    return _SCRIPTS[key]


def _designed(item: CellRun, job: Job, q0: np.ndarray) -> TaskScript:
    """The task with its `target_yield` steps designed (`robline.predict.design`), once per
    process: a design depends on the fresh database of the cell file alone, the same for
    every cell."""
    key = (item.task, item.sim)
    if key not in _DESIGNED:
        from robline.predict.design import designed_job

        _DESIGNED[key] = designed_job(job, q0)[0].script
    return _DESIGNED[key]


def cell_file(path: str) -> CellFile:
    """A cell file, loaded and checked once per process."""
    if path not in _CELLS:
        _CELLS[path] = checked_cell(path)
    return _CELLS[path]


def _status(script: TaskScript, result: RunResult) -> tuple[str, str]:
    """How a run ended, and why (the first check error, or where it stopped)."""
    if not result.plan.ok:
        return "check failed", str(result.plan.errors[0])
    if result.stopped is None:
        return "ok", ""
    m = re.match(r"step (\d+)", result.stopped)
    if m and isinstance(script.steps[int(m.group(1)) - 1], Calibrate):
        return "calibration failed", result.stopped
    return "stopped", result.stopped


def _run(item: CellRun) -> CellRecord:
    script = script_of(item.task, item.way, item.cell)
    if script.cell is None:
        raise RoblineError(f"{script.source}: the task names no cell file (cell:)")
    cf = cell_file(script.cell)
    sim = cell_file(item.sim) if item.sim is not None else cf
    with (
        tempfile.TemporaryDirectory(prefix="robline-twin-") as tmp,
        CellDatabase.create(
            os.path.join(tmp, f"{cf.spec.name}.db"),
            cf.spec,
            reason=f"robline twin {item.way} seed {item.seed}",
            virtual_cell=sim.virtual_cell,
        ) as db,
    ):
        job = Job(script, db)
        q0 = start_joints(job)
        if item.way == "on" and script.asks_design:
            job = Job(_designed(item, job, q0), db)
        cell = VirtualCell.from_file(sim, seed=item.seed, q0=q0)
        if item.way == "oracle":
            if item.noise_free:
                cell.truth.noise = (0.0, 0.0)
            write_truth(db, cell.truth)  # the oracle's database holds the truth
            job = OracleJob(script, db, cell.truth)
        result = job.run(cell)
        placements = placement_report(cell)
    status, reason = _status(job.script, result)  # `calibrate: auto` expanded
    placed = {s.part for s in script.steps if isinstance(s, Place)}
    parts = [
        PartResult(
            p.part,
            p.hole,
            p.placed,
            p.met,
            p.position_error,
            p.angle_error,
            p.tolerance_position,
            p.dx,
            p.dy,
        )
        for p in placements
        if p.part in placed
    ]
    calibration = sum(  # the job's steps: `calibrate: auto` expanded
        r.executed_s for r in result.steps if isinstance(job.script.steps[r.index], Calibrate)
    )
    executed = sum(r.executed_s for r in result.steps)
    return CellRecord(item.way, item.seed, status, reason, parts, calibration, executed)


def run_cell(item: CellRun) -> CellRecord:
    """Run one way on one seed (module docstring). An exception is recorded (status
    "error", its type, message and where it was raised), not raised: one bad cell does not
    lose the others."""
    t0 = time.perf_counter()
    try:
        record = _run(item)
    except Exception as exc:  # recorded, never dropped: the twin counts it with its reason
        where = traceback.format_exception(type(exc), exc, exc.__traceback__)[-2:]
        record = CellRecord(
            item.way, item.seed, "error", f"{type(exc).__name__}: {exc}\n" + "".join(where)
        )
    record.wall_s = time.perf_counter() - t0
    return record
