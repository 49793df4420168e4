"""Designed calibration (`target_yield`): the design against its own prediction and time
model, the planned robot time of each calibrate step against what the virtual cell then
executes, and what a user writes staying as written."""

from __future__ import annotations

import dataclasses
import json
import shutil

import pytest
from helpers.stages import cell_spec

from robline.cell.db import CellDatabase
from robline.cli import main
from robline.job.runner import Job, start_joints
from robline.predict.design import CEILING_MARGIN, LOOKS, TCF, designed_job
from robline.sim import VirtualCell
from robline.task import parse_task
from robline.task import steps as st

#: a calibrate step's planned robot time against its executed one on the default seed (a
#: stage that adapts to what it measures moves a little differently: tcf_z's touches trip
#: where the surface really is, 12 % later than planned on the SCARA)
PLANNED_TIME_REL = 0.15
#: ... and the whole calibration's
PLANNED_TOTAL_REL = 0.05
#: the SCARA job's designed calibration, planned [s] (the issue's goal: 150 s)
DESIGNED_BUDGET = 150.0


def _job(tmp_path, task: str, edit=None, cell: str = "scara_assembly") -> tuple[Job, object]:
    script = parse_task(f"tasks/{task}.yaml")
    if edit is not None:
        script = edit(script)
    db = CellDatabase.create(tmp_path / f"{task}.db", cell_spec(cell).spec)
    job = Job(script, db)
    return job, start_joints(job)


def _asking(target: float):
    def edit(script):
        steps = tuple(
            dataclasses.replace(s, target_yield=target) if isinstance(s, st.Calibrate) else s
            for s in script.steps
        )
        return dataclasses.replace(script, steps=steps)

    return edit


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    job, q0 = _job(tmp_path_factory.mktemp("d"), "assembly_designed")
    out, design = designed_job(job, q0)
    yield out, design, q0
    job.db.close()


def test_the_designed_scara_job_meets_its_goals_in_its_budget(designed) -> None:
    job, design, q0 = designed
    assert design is not None and design.reached
    assert design.target == pytest.approx(0.995)
    assert [s.stage for s in design.steps][:3] == ["tcf_z", "camera_tcf", "tablet_tcf"]
    plan = job.plan(q0)
    assert plan.ok
    cal = [sp for sp in plan.steps if isinstance(sp.planned.step, st.Calibrate)]
    assert len(cal) == 11 and sum(sp.duration for sp in cal) < DESIGNED_BUDGET
    for g in design.parts:  # the target, or the ceiling less the slack where that is lower
        assert g.goal == pytest.approx(min(g.target, g.ceiling - CEILING_MARGIN))
        assert g.predicted >= g.goal - 1e-12
    held = {g.part for g in design.parts if g.held_by_ceiling}
    assert "cylinder3" in held  # its pick and place alone keep it under 99.5 %
    for s in design.steps:  # every designed step moves at full speed, the TCFs as `TCF`
        assert s.options["speed"] == "100%"
        for k, v in TCF.get(s.stage, {}).items():
            assert s.options[k] == v
    camera = next(s for s in design.steps if s.stage == "camera_tcf")
    assert set(camera.options) == {"speed"}  # its error reaches the locations: kept
    # the designed script is the one the job holds, designed once: nothing asks again
    steps = [s for s in job.script.steps if isinstance(s, st.Calibrate)]
    assert all(s.target_yield is None for s in steps)
    looks = {s.options["frame"]: s.options["looks"] for s in steps if s.stage == "rigid_body"}
    assert set(looks.values()) <= set(LOOKS)
    assert looks["cylinder3"] == max(looks.values())  # the tightest hole looks the most


def test_a_lower_target_never_costs_more(tmp_path, designed) -> None:
    job, q0 = _job(tmp_path, "assembly_designed", _asking(0.98))
    _, low = designed_job(job, q0)
    high = designed[1]
    assert low is not None and low.reached
    assert low.planned_s <= high.planned_s + 1e-9
    job.db.close()


def test_what_a_step_writes_stays(tmp_path) -> None:
    def fix_cylinder(script):
        steps = []
        for s in script.steps:
            out = s
            if isinstance(s, st.Calibrate) and s.stage == "rigid_body":
                out = dataclasses.replace(s, target_yield=0.995)
                if s.options["frame"] == "cylinder3":
                    out = dataclasses.replace(
                        out, options={**s.options, "looks": 8, "speed": "40%"}
                    )
            steps.append(out)
        return dataclasses.replace(script, steps=tuple(steps))

    job, q0 = _job(tmp_path, "assembly", fix_cylinder)
    out, design = designed_job(job, q0)
    assert design is not None
    assert {s.stage for s in design.steps} == {"rigid_body"}  # only the steps that ask
    cyl = next(s for s in design.steps if s.subject == "cylinder3")
    assert cyl.options == {}  # looks and speed were written: nothing to fill
    got = next(
        s
        for s in out.script.steps
        if isinstance(s, st.Calibrate)
        and s.stage == "rigid_body"
        and s.options["frame"] == "cylinder3"
    )
    assert got.options["looks"] == 8 and got.options["speed"] == "40%"
    maps = [s for s in out.script.steps if isinstance(s, st.Calibrate) and s.stage == "local_map"]
    assert all("repeats" not in s.options for s in maps)  # not designed: as written
    job.db.close()


def test_a_goal_no_design_reaches_is_said_and_the_rest_stay_lean(tmp_path) -> None:
    # the UR5's cylinder: its locations and maps at their densest still cost it more than
    # the slack below its ceiling
    job, q0 = _job(tmp_path, "ur5_assembly", _asking(0.995), cell="ur5_assembly")
    _, design = designed_job(job, q0)
    assert design is not None and not design.reached
    looks = {s.subject: s.options["looks"] for s in design.steps if s.stage == "rigid_body"}
    assert looks["cylinder3"] == LOOKS[-1]
    assert looks["chip1"] < LOOKS[-1] and looks["chip2"] < LOOKS[-1]  # they reach theirs
    job.db.close()


def test_planned_calibration_time_is_what_the_cell_executes(designed) -> None:
    job, _, q0 = designed
    cell = VirtualCell.from_file(job.db.virtual_cell(), seed=0, q0=q0)
    result = job.run(cell)
    assert result.ok
    cal = [r for r in result.steps if r.label.startswith("calibrate")]
    assert len(cal) == 11
    for r in cal:
        assert r.planned_s == pytest.approx(r.executed_s, rel=PLANNED_TIME_REL), r.label
    planned, executed = sum(r.planned_s for r in cal), sum(r.executed_s for r in cal)
    assert planned == pytest.approx(executed, rel=PLANNED_TOTAL_REL)
    assert executed < DESIGNED_BUDGET


def test_check_prints_the_design_and_the_calibration_time(capsys) -> None:
    assert main(["check", "tasks/assembly_designed.yaml"]) == 0
    out = capsys.readouterr().out
    assert "designed for a predicted yield of 99.50 % per part" in out
    assert "cylinder3 at most" in out and "looks" in out
    assert main(["check", "tasks/assembly_designed.yaml", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    cal = data["calibration"]
    assert len(cal) == 11 and all(c["planned_s"] > 0 for c in cal)
    assert data["calibration_time_s"] == pytest.approx(sum(c["planned_s"] for c in cal))
    assert data["planned_cycle_time_s"] > data["calibration_time_s"]
    assert cal[0]["designed"]["speed"] == "100%"


def test_a_bad_target_yield_is_located(tmp_path, capsys) -> None:
    shutil.copytree("cells", tmp_path / "cells")
    shutil.copytree("tasks", tmp_path / "tasks")
    path = tmp_path / "tasks" / "assembly_designed.yaml"
    text = path.read_text()
    line = next(i for i, t in enumerate(text.splitlines(), 1) if "target_yield: 99.5%" in t)
    for bad, says in (("150%", "must lie in [50%, 99.999%]"), ("high", "is a yield such as")):
        path.write_text(text.replace("target_yield: 99.5%", f"target_yield: {bad}"))
        assert main(["check", str(path)]) == 2
        err = capsys.readouterr().err
        assert f"assembly_designed.yaml:{line}:" in err and says in err, err
