"""Calibrate steps in a job: checked before motion, run on the virtual cell, applied to the
database; later steps use the correction and start where the stage left the robot."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SCARA

from robline.calibration.tcf.z_result import TcfZResult
from robline.cli import main
from robline.errors import PlanError
from robline.job.runner import Job, start_joints
from robline.sim import VirtualCell

Z_STEPS = (
    "  - home\n"
    "  - calibrate: {stage: tcf_z, camera: none, repeats: 2}\n"
    "  - movej: {to: p1, offset: [0, 0, 20]}\n"
)


def cell_at_start(db, job):
    """The virtual cell of the cell file the database was made from, seed 0, at the job's
    start."""
    return VirtualCell.from_file(db.virtual_cell(), seed=0, q0=start_joints(job))


def test_a_calibration_is_applied_and_the_next_step_uses_it(db, task) -> None:
    job = Job(task(Z_STEPS), db)
    result = job.run(cell_at_start(db, job))
    assert result.ok, result.stopped
    assert [r.revision for r in result.steps] == [1, 1, 2]
    rev, z = result.steps[1].calibrations[0]
    assert isinstance(z, TcfZResult)
    assert (rev, z.stage) == (2, "tcf_z") and len(z.touch_heights) == 2
    assert result.steps[1].executed_s > 0  # the stage's own motion time
    z = db.resolve("flange", "vacuum")[2, 3]
    goal = result.timeline.segments[-1].trajectory.goal
    T = job.robot.robot.fk(goal) @ db.resolve("flange", "vacuum")
    assert np.allclose(T[:3, 3], (db.resolve("base", "p1") @ [0, 0, 0.02, 1])[:3], atol=1e-7)
    assert db.history()[-1].data["z_vac"][1] == z


def test_a_rejected_calibration_stops_the_job_and_changes_nothing(db, task) -> None:
    steps = Z_STEPS.replace("repeats: 2}", "repeats: 3, max_std_z: 0.00001}")
    job = Job(task(steps), db)
    result = job.run(cell_at_start(db, job))
    assert not result.ok and "step 2" in result.stopped and "max_std_z" in result.stopped
    assert db.head() == 1 and len(result.steps) == 2  # the movej never ran


def test_bad_stage_options_are_located_and_nothing_moves(db, task) -> None:
    job = Job(task("  - home\n  - calibrate: {stage: camera_tcf, angle: 1}\n"), db)
    cell = cell_at_start(db, job)
    result = job.run(cell)
    assert not result.ok and cell.log == []
    (err,) = result.plan.errors
    assert "too small" in err.message and err.mark.line == 7


def test_robline_calibrate_prints_the_table_and_writes_the_database(tmp_path, capsys) -> None:
    path = tmp_path / "cell.db"
    assert main(["db", "init", str(SCARA), "--db", str(path)]) == 0
    args = ["calibrate", "camera_tcf", "--db", str(path), "-o", "repeats=3", "-o", "extra=4"]
    assert main([*args, "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "average" in out and "std (pop.)" in out and "database is unchanged" in out
    assert main([*args, "--json", str(tmp_path / "c.json")]) == 0
    assert "revision 2:" in capsys.readouterr().out
    assert main(["db", "history", "--db", str(path)]) == 0
    assert "rev 2: camera_tcf camera: 14 configurations, 3 repeats" in capsys.readouterr().out
    assert main(["calibrate", "camera_tcf", "--db", str(path), "-o", "nope=1"]) == 2
    assert "unknown option 'nope'" in capsys.readouterr().err
    assert main(["calibrate", "touch_off", "--db", str(path)]) == 2
    assert "touch_off is not a stage of its own" in capsys.readouterr().err


def test_a_stop_during_a_stage_is_reported_as_a_stop(db, task) -> None:
    job = Job(task("  - home\n  - calibrate: {stage: camera_tcf, repeats: 2, extra: 2}\n"), db)
    cell = cell_at_start(db, job)
    moves = []

    def stop_soon(t, q) -> None:
        moves.append(t)
        if len(moves) == 200:  # well inside the stage's own moves
            job.stop("test stop")
            cell.stop()

    cell.on_sample = stop_soon
    result = job.run(cell)
    assert not result.ok and "stopped (test stop) at step 2" in result.stopped
    assert db.head() == 1


MAP_STEPS = (
    "  - home\n"
    "  - calibrate: tcf_z\n"
    "  - calibrate: {stage: camera_tcf, repeats: 2, extra: 6}\n"
    "  - calibrate: {stage: local_map, region: a_region, holdout: [a6]}\n"
    "  - movej: {to: a6, tool: camera}\n"
)


def test_a_local_map_made_in_a_job_corrects_the_later_steps(db, task) -> None:
    from robline.sim import tcf_on_frame_error

    job = Job(task(MAP_STEPS), db)
    (checked,) = job.plan(start_joints(job)).steps[-1].planned.targets
    assert not checked.corrected and checked.note == "in a_region (not mapped)"
    cell = cell_at_start(db, job)
    result = job.run(cell)
    assert result.ok, result.stopped
    rev, mapped = result.steps[3].calibrations[0]
    assert mapped.stage == "local_map" and db.region_model("a_region", rev) is not None
    assert result.steps[-1].revision == rev == db.head()  # planned with the new model
    dx, dy, _ = tcf_on_frame_error(cell, "camera", "a6")
    assert np.hypot(dx, dy) < 0.045e-3  # a held-out feature: the robot alone is ~1 mm off


def test_calibrate_auto_derives_the_stages_the_task_needs(db, task) -> None:
    job = Job(
        task(
            "  - home\n  - calibrate: auto\n  - pick: chip1\n  - place: {part: chip1, at: hole1}\n"
        ),
        db,
    )
    stages = [(s.stage, s.options) for s in job.script.steps if hasattr(s, "stage")]
    assert stages == [
        ("tcf_z", {"tool": "vacuum", "camera": "camera"}),
        ("camera_tcf", {"tool": "camera"}),
        ("tablet_tcf", {"tool": "vacuum"}),
        ("local_map", {"region": "p_region"}),
        ("local_map", {"region": "a_region"}),
        ("rigid_body", {"frame": "chip1", "mode": "2d"}),
    ]
    assert all(s.mark.line == 7 for s in job.script.steps[1:7])  # at the auto step


def test_calibrate_auto_can_skip_what_has_not_changed(db, task) -> None:
    from robline.calibration.auto import derive

    script = task(
        "  - calibrate: {stage: auto, skip_unchanged: true}\n  - movej: hole1\n"
        "  - pick: chip1\n  - place: {part: chip1, at: hole1}\n"
    )
    T = db.resolve("flange", "camera")
    db.apply({"camera": T}, "calibration", "test: as if camera_tcf ran", {"stage": "camera_tcf"})
    chip = db.resolve("p_ref", "chip1")
    db.apply({"chip1": chip}, "calibration", "test: as if located", {"stage": "rigid_body"})
    # the camera is left out; the part is located again: it is delivered with every batch
    assert [s for s, _ in derive(script, db, skip_unchanged=True)] == [
        "tcf_z",
        "tablet_tcf",
        "local_map",
        "local_map",
        "rigid_body",
    ]
    with pytest.raises(PlanError, match="unknown option 'skip'"):
        Job(task("  - calibrate: {stage: auto, skip: true}\n"), db)


def test_calibrate_auto_names_what_a_part_or_a_vacuum_lacks(tmp_path, db, task) -> None:
    import dataclasses

    from robline.calibration.auto import derive
    from robline.cell.db import CellDatabase
    from robline.cell.loader import load_cell
    from robline.errors import CalibrationError

    script = task("  - calibrate: auto\n  - pick: chip1\n  - place: {part: chip1, at: hole1}\n")
    spec = load_cell(SCARA)
    one_fiducial = dataclasses.replace(
        spec, frames={n: f for n, f in spec.frames.items() if n != "chip1_f2"}
    )
    with CellDatabase.create(tmp_path / "one.db", one_fiducial) as lacking:
        with pytest.raises(
            CalibrationError, match=r"part 'chip1' cannot be located .*1 \(chip1_f1\)"
        ):
            derive(script, lacking)
        # taken where the database puts it, on the user's word
        assert "rigid_body" not in [s for s, _ in derive(script, lacking, as_placed=("chip1",))]
    with pytest.raises(CalibrationError, match="as_placed names 'block4', which the task does not"):
        derive(script, db, as_placed=("block4",))
    no_probe = dataclasses.replace(
        spec,
        tools={n: t for n, t in spec.tools.items() if t.kind != "probe"},
        frames={n: f for n, f in spec.frames.items() if n != "stylus"},
    )
    with (
        CellDatabase.create(tmp_path / "noprobe.db", no_probe) as lacking,
        pytest.raises(CalibrationError, match="'vacuum' carries no stylus probe"),
    ):
        derive(script, lacking)
    job = Job(
        task(
            "  - calibrate: {stage: auto, as_placed: [chip1]}\n"
            "  - pick: chip1\n  - place: {part: chip1, at: hole1}\n"
        ),
        db,
    )
    assert "rigid_body" not in [getattr(s, "stage", None) for s in job.script.steps]
    with pytest.raises(PlanError, match="as_placed must be a list of part names"):
        Job(task("  - calibrate: {stage: auto, as_placed: chip1}\n"), db)
