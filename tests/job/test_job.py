"""Jobs end to end: check every shipped task, run on an ideal and a real virtual cell, late
binding of a calibration's correction, errors located and collected, nothing moves on failure."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
from conftest import SCARA

from robline.calibration import base, registry
from robline.calibration.results import StageResult
from robline.cell.dbschema import stored
from robline.cell.loader import load_cell
from robline.cli import main
from robline.errors import CalibrationError
from robline.geometry import MM, trans
from robline.job.runner import Job, start_joints
from robline.sim import VirtualCell, placement_report

ROOT = Path(__file__).resolve().parents[2]
TASKS = sorted((ROOT / "tasks").glob("*.yaml"))
IDEAL_TOL = 1e-6  #: [m] placement error on a virtual cell without errors and noise
SHIFT = 5 * MM  #: how far the test calibration moves p_ref [m]


@pytest.mark.parametrize("path", TASKS, ids=lambda p: p.name)
def test_every_shipped_task_passes_check(path: Path) -> None:
    assert main(["check", str(path)]) == 0


def ideal_cell(q0):
    """The SCARA cell's virtual cell without errors or noise (its poses as a database of
    it stores them)."""
    return VirtualCell(stored(load_cell(SCARA)), {"ideal": True}, q0=q0)


def test_ideal_cell_places_every_part_exactly(db, task) -> None:
    script = task(
        "".join(
            f"  - pick: {p}\n  - place: {{part: {p}, at: {h}}}\n"
            for p, h in [
                ("chip1", "hole1"),
                ("chip2", "hole2"),
                ("cylinder3", "hole3"),
                ("block4", "hole4"),
                ("block5", "hole5"),
                ("block6", "hole6"),
            ]
        )
    )
    job = Job(script, db)
    q0 = start_joints(job)
    cell = ideal_cell(q0)
    result = job.run(cell)
    assert result.ok, result.stopped
    report = placement_report(cell)
    assert len(report) == 6 and all(p.placed and p.met for p in report)
    assert max(p.position_error for p in report) < IDEAL_TOL


def test_errors_on_nominal_run_misses(db, task) -> None:
    script = task("  - pick: block6\n  - place: {part: block6, at: hole6}\n")
    job = Job(script, db)
    cell = VirtualCell.from_file(SCARA, seed=3, q0=start_joints(job))
    assert job.run(cell).ok
    (p,) = [p for p in placement_report(cell) if p.part == "block6"]
    assert p.placed and not p.met and p.position_error > 0.05 * MM


@dataclass(frozen=True, kw_only=True)
class ShiftResult(StageResult):
    """The test stage's result: how far it moved p_ref [mm]."""

    stage: ClassVar[str] = "test_shift"
    dx_mm: float


class ShiftBoard(base.CalibrationStage):
    """A test stage: 'measures' that p_ref sits SHIFT further along its X."""

    name = "test_shift"

    def check(self, options, context) -> None:
        if options.get("frame") != "p_ref":
            raise CalibrationError("test_shift moves p_ref only")

    def run(self, options, context) -> base.Correction:
        T = context.db.frame("p_ref").T @ trans(SHIFT, 0.0, 0.0)
        result = ShiftResult(dx_mm=5.0, motion_time=0.0, compute_time=0.0)
        return base.Correction("test_shift", {"p_ref": T}, "test: p_ref moved", result)


@pytest.fixture
def shift_stage():
    registry.STAGES["test_shift"] = ShiftBoard
    yield
    del registry.STAGES["test_shift"]


def test_a_correction_between_two_steps_moves_the_second(db, task, shift_stage) -> None:
    script = task(
        "  - movej: {to: p1, offset: [0, 0, 20]}\n"
        "  - calibrate: {stage: test_shift, frame: p_ref}\n"
        "  - movej: {to: p1, offset: [0, 0, 20]}\n"
    )
    job = Job(script, db)
    q0 = start_joints(job)
    result = job.run(ideal_cell(q0))
    assert result.ok, result.stopped
    first, second = (s.trajectory for s in result.timeline.segments if s.label.startswith("movej"))
    T_e_tcf = db.resolve("flange", "vacuum")
    p1 = (job.robot.robot.fk(first.goal) @ T_e_tcf)[:3, 3]
    p2 = (job.robot.robot.fk(second.goal) @ T_e_tcf)[:3, 3]
    assert np.linalg.norm(p2 - p1) == pytest.approx(SHIFT, abs=1e-9)
    assert [r.revision for r in result.steps] == [1, 1, 2]
    assert db.history()[-1].source == "calibration" and db.history()[-1].data["dx_mm"] == 5.0


def test_calibrate_not_available_yet_is_a_located_error(db, task) -> None:
    plan = Job(task("  - calibrate: {stage: touch_off, frame: p_ref}\n"), db).plan(
        np.array([0.0, 1.5, -0.1, 0.0])
    )
    assert len(plan.errors) == 1 and "not a stage of its own" in plan.errors[0].message
    assert plan.errors[0].mark.line == 6


BAD = [
    ("  - place: {part: chip1, at: hole1}\n", "before it is picked"),
    ("  - pick: chip1\n  - pick: chip1\n", "already holds chip1"),
    ("  - movej: {to: hole9}\n", "did you mean"),
    ("  - movej: {to: p1, tool: gripper}\n", "no tool named 'gripper'"),
    ("  - movej: {to: p1, offset: [0, 0, 900]}\n", "mm"),  # out of reach / quill stroke
    ("  - joints: {elbow: 170}\n", "outside its limits"),
    (
        "  - movej: {to: p1, offset: [0, 0, 2]}\n  - movel: {to: p1, tool_offset: [0, 0, 8]}\n",
        "collision",
    ),  # 6 mm into the part board
    (
        (
            "  - movej: {to: chip1_grip, offset: [0, 0, 20]}\n  - movel: chip1_grip\n"
            "  - vacuum_on\n  - movel: {to: chip1_grip, tool_offset: [0, 0, 3]}\n"
        ),
        "pressed 3.00 mm",
    ),  # into p_board
]


@pytest.mark.parametrize("steps, phrase", BAD, ids=[b[1] for b in BAD])
def test_bad_steps_are_located_and_nothing_moves(db, task, steps: str, phrase: str) -> None:
    script = task("  - home\n" + steps)
    job = Job(script, db)
    cell = ideal_cell(start_joints(job))
    result = job.run(cell)
    assert not result.ok and cell.log == []
    assert any(phrase in e.message for e in result.plan.errors), [
        str(e) for e in result.plan.errors
    ]
    assert all(e.mark is not None and e.mark.line >= 6 for e in result.plan.errors)


def test_all_errors_of_a_script_in_one_check(db, task) -> None:
    plan = Job(
        task(
            "  - movej: {to: nowhere}\n  - home\n  - joints: {elbow: 170}\n"
            "  - place: {part: chip1, at: hole1}\n"
        ),
        db,
    ).plan(np.array([0, 1.5, -0.1, 0]))
    assert [e.mark.line for e in plan.errors] == [6, 8, 9]


def test_a_stopped_run_says_where_and_keeps_the_database(db, task, shift_stage) -> None:
    # the calibration after the stop point must never run: the database stays at revision 1
    script = task(
        "  - home\n  - pick: chip1\n  - place: {part: chip1, at: hole1}\n"
        "  - calibrate: {stage: test_shift, frame: p_ref}\n  - home\n"
    )
    job = Job(script, db)
    cell = ideal_cell(start_joints(job))
    seen = []

    def progress(msg: str) -> None:
        seen.append(msg)
        if len(seen) == 2:  # stop as pick chip1 begins
            job.stop("SIGINT")
            cell.stop()

    result = job.run(cell, progress)
    assert not result.ok and "step 2" in result.stopped and "SIGINT" in result.stopped
    assert [r.index for r in result.steps] == [0, 1] and db.head() == 1
    assert cell.log[-1].stopped  # the pick's first motion was cut short
    again = job.run(ideal_cell(start_joints(job)))  # a new run is not stopped by the old stop
    assert again.ok and db.head() == 2
