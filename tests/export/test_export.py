"""`robline export`: each program read back by a reader of the tests' own
(`helpers/readers.py`, none of the exporter's code) reproduces the plan: the TCF pose of
every target (forward kinematics of a joint target, a Cartesian target through its work
object), the I/O and the dwells; golden files byte for byte; and what cannot be a
program is refused with nothing written."""

from __future__ import annotations

import dataclasses
import math
import shutil
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest
from helpers.readers import Read, read_krl, read_rapid, read_urscript

from robline.cell.db import CellDatabase
from robline.cell.loader import load_cell
from robline.cli import main
from robline.export import render
from robline.geometry import pose_error
from robline.job.runner import Job, start_joints
from robline.plan.motion import Action, Motion
from robline.task import parse_task, parse_task_text
from robline.task.steps import Calibrate

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = Path(__file__).resolve().parent / "golden"
#: a target read back against the plan's TCF pose: 0.001 mm, 0.0001 deg
POSITION_TOL, ANGLE_TOL = 1e-6, math.radians(1e-4)
#: a fixed time for the golden files
WHEN = datetime(2026, 12, 24, 12, 0, 0, tzinfo=UTC)


def _expected(script, db) -> list[tuple[str, object]]:
    """What the plan does, from the planner itself: (kind, TCF pose | (output, on) | s)."""
    tools = db.tools()
    job = Job(script, db)
    bare = dataclasses.replace(
        job.script, steps=tuple(s for s in job.script.steps if not isinstance(s, Calibrate))
    )
    job = Job(bare, db)
    plan = job.plan(start_joints(job))
    assert plan.ok, plan.errors
    out: list[tuple[str, object]] = []
    for sp in plan.steps:
        for t in sp.timed:
            item = t.item
            if isinstance(item, Motion):
                out.append((item.kind, item.T_m_tcf_goal))
            elif isinstance(item, Action) and item.kind in ("vacuum_on", "vacuum_off"):
                out.append(
                    ("out", (tools[item.tool].params.get("output", 1), item.kind == "vacuum_on"))
                )
            elif isinstance(item, Action) and item.kind == "wait" and item.seconds > 0:
                out.append(("dwell", item.seconds))
    return out, job


def _check(read: list[Read], expected, job) -> None:
    robot = job.robot.robot
    assert read[0].kind == "joint"  # the start the plan assumes, then the plan
    assert np.allclose(read[0].q, start_joints(job), atol=1e-9)
    read = read[1:]
    assert [r.kind for r in read] == [k for k, _ in expected]
    for r, (kind, want) in zip(read, expected):
        if kind in ("joint", "line"):
            T = robot.fk(r.q) @ r.T_e_tcf if kind == "joint" else r.T
            dp, da = pose_error(T, want)
            assert dp <= POSITION_TOL and da <= ANGLE_TOL, (kind, dp, da)
        elif kind == "out":
            assert (r.output, r.on) == want
        else:
            assert r.seconds == pytest.approx(want, abs=1e-9)


@pytest.fixture(scope="module")
def calibrated_scara(tmp_path_factory) -> Path:
    """A database of the SCARA cell on which the calibrated assembly ran (seed 0)."""
    folder = tmp_path_factory.mktemp("scara")
    db = folder / "scara.db"
    assert main(["run", str(ROOT / "tasks" / "assembly.yaml"), "--db", str(db)]) == 0
    return db


@pytest.mark.parametrize("language", ["rapid", "krl"])
def test_the_calibrated_scara_job_reads_back(calibrated_scara, language) -> None:
    script = parse_task(ROOT / "tasks" / "assembly.yaml")
    with CellDatabase.open(str(calibrated_scara)) as db:
        program, texts = render(script, db, language, WHEN)
        expected, job = _expected(script, db)
        assert any(c.stage == "local_map" for c in program.calibrations)
        assert len(program.skipped) == 11 and all("calibrate" in s for s in program.skipped)
        # the targets in mapped regions carry the maps' pre-correction
        corrected = [
            c for sp in job.plan(start_joints(job)).steps for c in sp.planned.targets if c.corrected
        ]
        assert len(corrected) == 12
        read = (
            read_rapid(texts[".mod"])
            if language == "rapid"
            else read_krl(texts[".src"], texts[".dat"])
        )
        _check(read, expected, job)
    text = "\n".join(texts.values())
    assert "revision 12" in text and "local_map" in text and "statistics:" in text


def test_the_ur5_job_reads_back(tmp_path) -> None:
    script = parse_task(ROOT / "tasks" / "ur5_assembly_uncalibrated.yaml")
    spec = load_cell(ROOT / "cells" / "ur5_assembly.yaml")
    with CellDatabase.create(str(tmp_path / "ur5.db"), spec) as db:
        program, texts = render(script, db, "urscript", WHEN)
        expected, job = _expected(script, db)
        T_m_base = job.robot.robot.frame_pose(np.zeros(6), "base")  # the controller's base
        _check(read_urscript(texts[".script"], T_m_base), expected, job)
        assert program.calibrations == [] and "none: the nominal cell" in texts[".script"]


SMALL = {
    "scara": (
        "scara_assembly.yaml",
        (
            "home: {shoulder: 0, elbow: 90, quill: 0, wrist: 0}\n"
            "steps:\n  - home\n  - pick: chip1\n  - place: {part: chip1, at: hole1}\n"
            "  - tool: camera\n  - movel: {to: a_region/a1, offset: [0, 0, 10]}\n  - home\n"
        ),
    ),
    "ur5": (
        "ur5_assembly.yaml",
        (
            "home: {shoulder_pan_joint: 0, shoulder_lift_joint: -90, elbow_joint: 90, "
            "wrist_1_joint: -90, wrist_2_joint: -90, wrist_3_joint: 0}\n"
            "steps:\n  - home\n  - pick: chip1\n  - place: {part: chip1, at: hole1}\n  - home\n"
        ),
    ),
}
GOLDEN_CASES = [("scara", "rapid"), ("scara", "krl"), ("ur5", "urscript")]


@pytest.mark.parametrize(("cell", "language"), GOLDEN_CASES)
def test_golden_files(tmp_path, cell, language) -> None:
    """A small task's programs, byte for byte. After a deliberate change of a writer, look
    at the diff, then copy the new files over tests/export/golden/ (the test says where
    it wrote them)."""
    cell_file, steps = SMALL[cell]
    spec = load_cell(ROOT / "cells" / cell_file)
    script = parse_task_text(
        f"task: small\ncell: {ROOT / 'cells' / cell_file}\ntool: vacuum\n{steps}",
        str(tmp_path / "small.yaml"),
    )
    with CellDatabase.create(str(tmp_path / "cell.db"), spec) as db:
        _program, texts = render(script, db, language, WHEN, "cell.db")
    for suffix, text in texts.items():
        (tmp_path / f"small_{cell}{suffix}").write_text(text)
    for suffix, text in texts.items():
        golden = GOLDEN / f"small_{cell}{suffix}"
        assert golden.exists(), f"no golden file {golden}: the new one is in {tmp_path}"
        assert text == golden.read_text(), f"differs from {golden}: see {tmp_path}"


def test_what_cannot_be_a_program_is_refused_and_nothing_is_written(tmp_path, capsys) -> None:
    out = tmp_path / "p"
    # a calibrated task on a database where its calibrations never ran
    assert main(["export", str(ROOT / "tasks" / "assembly.yaml"), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "assembly.yaml:" in err and "holds no tcf_z run" in err and "robline run" in err
    # a language for another robot
    task = ROOT / "tasks" / "assembly_uncalibrated.yaml"
    assert main(["export", str(task), "--format", "urscript", "-o", str(out)]) == 2
    assert "URScript drives a Universal Robots arm" in capsys.readouterr().err
    ur = ROOT / "tasks" / "ur5_assembly_uncalibrated.yaml"
    assert main(["export", str(ur), "--format", "krl", "-o", str(out)]) == 2
    assert "for a 4-axis SCARA" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
    # the cell's own language is the default; a task that plans writes it
    assert main(["export", str(task), "-o", str(out)]) == 0
    assert (tmp_path / "p.mod").exists() and "rapid program" in capsys.readouterr().out


def test_an_output_the_language_cannot_switch_is_refused(tmp_path, capsys) -> None:
    folder = tmp_path / "cell"
    shutil.copytree(ROOT / "cells", folder)
    cell = folder / "ur5_assembly.yaml"
    cell.write_text(cell.read_text().replace("    output: 1 ", "    output: 9 "))
    task = tmp_path / "t.yaml"
    home = SMALL["ur5"][1].split("\n")[0]
    task.write_text(f"task: t\ncell: {cell}\ntool: vacuum\n{home}\nsteps:\n  - pick: chip1\n")
    assert main(["export", str(task), "-o", str(tmp_path / "t")]) == 2
    assert "standard digital outputs are 0 to 7" in capsys.readouterr().err
    assert not (tmp_path / "t.script").exists()
