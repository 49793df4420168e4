"""Pre-correction in the planner: goals of targets in a mapped region are commanded where the
region's model puts the true tool on them (late binding), the rest are planned uncorrected
and the plan says why."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from robline.cell.db import CellDatabase
from robline.cell.loader import load_cell
from robline.compensation.correct import perturb, predict
from robline.compensation.model import LocalMap
from robline.compensation.regions import summary
from robline.errors import PlanError
from robline.geometry import inv, se3
from robline.job.runner import Job
from robline.plan.motion import Motion
from robline.plan.targets import tcf_on_target
from robline.task import parse_task_text

ROOT = Path(__file__).resolve().parents[2]
SCARA = ROOT / "cells" / "scara_assembly.yaml"
HOME = np.array([0.0, math.pi / 2, 0.0, 0.0])
HEADER = """\
task: test
cell: {cell}
tool: vacuum
home: {{shoulder: 0, elbow: 90, quill: 0, wrist: 0}}
steps:
"""
PICK_PLACE = "  - pick: chip1\n  - place: {part: chip1, at: hole1}\n  - movej: {to: cal_dot, offset: [0, 0, 20]}\n"


@pytest.fixture
def db(tmp_path: Path):
    with CellDatabase.create(tmp_path / "cell.db", load_cell(SCARA)) as d:
        yield d


def script(tmp_path: Path, steps: str):
    return parse_task_text(
        HEADER.format(cell=os.path.relpath(SCARA, tmp_path)) + steps,
        str(tmp_path / "task.yaml"),
        tmp_path,
    )


def model(elbow: str, scale: float = 1.0) -> dict:
    """A joint map of about 0.5 mm and 0.05 deg (and a lever correction for the camera)."""
    lm = LocalMap(
        "joint_quadratic",
        "joints",
        2,
        1,
        True,
        (-0.6, 1.9),
        0.3,
        tuple(scale * v for v in (4e-4, 1e-4, -2e-4, 5e-5, 0.0, 3e-5)),
        tuple(scale * v for v in (-3e-4, 2e-4, 1e-4, 0.0, -4e-5, 2e-5)),
        tuple(scale * v for v in (8e-4, 1e-4, -1e-4)),
        {"camera": (1e-4, 0.0)},
    )
    return lm.to_json() | {"configuration": {"elbow": elbow}}


def branch(db: CellDatabase) -> str:
    """The elbow branch the planner takes from home to hole1."""
    job = Job(script(Path(db.path).parent, "  - place: {part: chip1, at: hole1}\n"), db)
    T = tcf_on_target(job.robot.T_m_frame("hole1"))
    return job.robot.ik_tcf(T, "vacuum", HOME).configuration.elbow


def motions(plan, label: str) -> list[Motion]:
    return [
        t.item
        for s in plan.steps
        for t in s.timed
        if isinstance(t.item, Motion) and label in t.item.label
    ]


def test_compensation_moves_the_joint_targets_by_the_predicted_amount(db, tmp_path) -> None:
    before = Job(script(tmp_path, PICK_PLACE), db).plan(HOME)
    m = model(branch(db))
    rev = db.apply({}, "calibration", "map a_region", models={"a_region": m})
    job = Job(script(tmp_path, PICK_PLACE), db)
    after = job.plan(HOME)
    assert before.ok and after.ok, after.errors
    fk = job.robot.robot.fk
    for label in (
        "place chip1 at hole1: to approach",
        "place chip1 at hole1: approach",
        "place chip1 at hole1: retract",
    ):
        (m0,), (m1,) = motions(before, label), motions(after, label)
        assert m0.compensation is not None and not m0.compensation.corrected
        c = m1.compensation
        assert c is not None and c.corrected and c.region == "a_region" and c.revision == rev
        assert np.allclose(m1.T_m_tcf_target, m0.T_m_tcf_goal, atol=1e-12)
        # the nominal flange of the command, moved by the map's delta there, is the goal's
        flange = fk(m1.q_goal)
        delta = predict(m, flange, m1.q_goal)
        assert delta == pytest.approx(c.delta, abs=1e-7)  # the fixed point, 2 iterations
        true_tcf = perturb(flange, delta) @ m1.T_e_tcf
        assert np.abs(true_tcf - m1.T_m_tcf_target).max() < 1e-7
        # the joints moved by what the map predicts: the flange by -(dx, dy), turned by -dtheta
        f0 = fk(m0.q_goal)
        assert f0[:2, 3] - flange[:2, 3] == pytest.approx(delta[:2], abs=1e-7)
        R = flange[:3, :3] @ f0[:3, :3].T
        assert math.atan2(R[1, 0], R[0, 0]) == pytest.approx(-delta[2], abs=1e-7)
        assert np.linalg.norm(delta[:2]) > 0.2e-3
    # the pick on the unmapped part board and the move to cal_dot are planned as before
    for label in ("pick chip1: approach", "movej to cal_dot"):
        (m0,), (m1,) = motions(before, label), motions(after, label)
        assert np.allclose(m0.q_goal, m1.q_goal, atol=1e-12) and not m1.compensation.corrected
    notes = {c.target: c.note for s in after.steps for c in s.planned.targets}
    assert notes == {
        "chip1_grip": "in p_region (not mapped)",
        "hole1": f"in a_region: joint_quadratic map of revision {rev}",
        "cal_dot": "outside every region",
    }
    text = summary([c for s in after.steps for c in s.planned.targets])
    assert text.startswith(
        "1 targets in mapped regions, 2 uncorrected (in p_region (not "
        "mapped): chip1_grip; outside every region: cal_dot)"
    )


def test_a_held_part_is_where_the_true_cup_holds_it(db, tmp_path) -> None:
    m = model(branch(db))
    db.apply({}, "calibration", "map both", models={"p_region": m, "a_region": m})
    job = Job(script(tmp_path, "  - pick: chip1\n"), db)
    state = job.planner.initial_state(job.script, HOME)
    planned, after = job.planner.plan_step(0, job.script.steps[0], state)
    down = next(
        i for i in planned.items if isinstance(i, Motion) and i.label.endswith(": approach")
    )
    held = after.held["vacuum"]
    T_m_part = job.robot.T_m_frame("chip1")
    goal_flange = down.T_m_tcf_target @ inv(down.T_e_tcf)
    assert np.allclose(held.T_e_part, inv(goal_flange) @ T_m_part, atol=1e-12)
    assert not np.allclose(
        held.T_e_part, inv(job.robot.robot.fk(down.q_goal)) @ T_m_part, atol=1e-5
    )


def test_late_binding_a_branch_mismatch_and_a_stale_map(db, tmp_path) -> None:
    job = Job(script(tmp_path, "  - movej: {to: hole3, offset: [0, 0, 10]}\n"), db)
    step = job.script.steps[0]
    state = job.planner.initial_state(job.script, HOME)
    p0, _ = job.planner.plan_step(0, step, state)
    good = branch(db)
    other = "left" if good == "right" else "right"
    db.apply({}, "manual", "a map of the other arm branch", models={"a_region": model(other)})
    with pytest.raises(PlanError, match=r"'hole3' cannot be planned corrected \(in a_region on"):
        job.planner.plan_step(0, step, state)  # a silent miss otherwise
    job.planner.accept_uncorrected = True  # the task's `uncorrected: accept`
    p1, _ = job.planner.plan_step(0, step, state)
    assert p1.revision == db.head() and not p1.targets[0].corrected
    assert "arm branch" in p1.targets[0].note and p1.targets[0].unusable
    rev = db.apply({}, "calibration", "remap", models={"a_region": model(good)})
    p2, _ = job.planner.plan_step(0, step, state)
    assert p2.revision == rev and p2.targets[0].corrected and p2.targets[0].revision == rev
    assert not np.allclose(p0.items[0].q_goal, p2.items[0].q_goal, atol=1e-6)
    db.set_frame("a_ref", db.frame("a_ref").T @ se3.trans(1e-4, 0.0, 0.0), "board moved")
    p3, _ = job.planner.plan_step(0, step, state)
    assert p3.targets[0].corrected and "warning" in p3.targets[0].note
    assert "else remap a_region" in summary(list(p3.targets))
    db.apply({}, "manual", "a model robline cannot read", models={"a_region": {"kind": "x"}})
    p4, _ = job.planner.plan_step(0, step, state)
    assert not p4.targets[0].corrected and "not a usable local map" in p4.targets[0].note
    job.planner.accept_uncorrected = False
    with pytest.raises(PlanError, match="not a usable local map"):
        job.planner.plan_step(0, step, state)


def test_the_assembly_task_plans_with_both_boards_mapped(db, tmp_path) -> None:
    text = (ROOT / "tasks" / "assembly_uncalibrated.yaml").read_text()
    m = model(branch(db))
    db.apply({}, "calibration", "map both", models={"p_region": m, "a_region": m})
    s = parse_task_text(text, str(ROOT / "tasks" / "assembly_uncalibrated.yaml"), ROOT / "tasks")
    plan = Job(s, db).plan(HOME)
    assert plan.ok, plan.errors
    targets = [c for st in plan.steps for c in st.planned.targets]
    assert summary(targets) == "12 targets in mapped regions, 0 uncorrected"


def test_a_tilted_map_corrects_picks_at_the_part_origin_and_moves_at_the_tcf(db, tmp_path) -> None:
    """Eq. (4) of robline.compensation.model: the tilt term is taken at the height of the point
    that must land. A pick's goals (the cup on the part's top, 4 mm up, and 20 mm above
    it) are all corrected for the part's origin on the board, a plain move for its TCF."""
    tilt = (2e-3, -1e-3)  # [m/m]: 2 um sideways per mm up
    m = model(branch(db), 0.0) | {
        "tilt_degree": 0,
        "height": 0.012,
        "tx": [tilt[0]],
        "ty": [tilt[1]],
    }
    db.apply({}, "calibration", "map p_region", models={"p_region": m})
    steps = "  - pick: chip1\n  - movel: {to: chip1_grip, offset: [0, 0, 10]}\n"
    plan = Job(script(tmp_path, steps), db).plan(HOME)
    assert plan.ok, plan.errors
    fk = Job(script(tmp_path, steps), db).robot.robot.fk
    part_z = db.resolve("base", "chip1")[2, 3]
    for label in ("pick chip1: to approach", "pick chip1: approach", "pick chip1: retract"):
        (mo,) = motions(plan, label)
        flange = fk(mo.q_goal)
        delta = predict(m, flange, mo.q_goal, part_z)
        assert np.linalg.norm(delta[:2]) == pytest.approx(0.0, abs=1e-12)  # on the board
        assert np.abs(perturb(flange, delta) @ mo.T_e_tcf - mo.T_m_tcf_target).max() < 1e-9
    (mv,) = motions(plan, "movel to chip1_grip")
    flange = fk(mv.q_goal)
    z = mv.T_m_tcf_target[2, 3]
    assert z - part_z == pytest.approx(0.014)
    delta = predict(m, flange, mv.q_goal, z)
    assert delta[:2] == pytest.approx(0.014 * np.array(tilt), abs=1e-9)
    assert np.abs(perturb(flange, delta) @ mv.T_e_tcf - mv.T_m_tcf_target).max() < 1e-9


def test_a_leaning_map_corrects_a_pick_at_its_contact_lever_and_a_move_at_the_tcfs(
    db, tmp_path
) -> None:
    """Eq. (6) of robline.compensation.model: a pick's three goals are corrected alike, for the
    part's origin at the contact (4 mm under the cup: 134 mm below the flange), so the line
    down stays vertical; a plain move of the vacuum for its TCF (130 mm), 20 mm nearer the
    flange than the camera's (150 mm)."""
    lean = (1e-3, -2e-3)  # [m/m]
    m = model(branch(db), 0.0) | {
        "lean_degree": 0,
        "lever": 0.150,
        "kx": [lean[0]],
        "ky": [lean[1]],
    }
    db.apply({}, "calibration", "map p_region", models={"p_region": m})
    steps = "  - pick: chip1\n  - movel: {to: chip1_grip, offset: [0, 0, 10]}\n"
    job = Job(script(tmp_path, steps), db)
    plan = job.plan(HOME)
    assert plan.ok, plan.errors
    fk = job.robot.robot.fk
    part_z = db.resolve("base", "chip1")[2, 3]
    for label in ("pick chip1: to approach", "pick chip1: approach", "pick chip1: retract"):
        (mo,) = motions(plan, label)
        flange = fk(mo.q_goal)
        assert mo.T_e_tcf[2, 3] == pytest.approx(0.130)
        delta = predict(m, flange, mo.q_goal, part_z, 0.134)
        assert delta[:2] == pytest.approx(-0.016 * np.array(lean), abs=1e-12)
        assert np.abs(perturb(flange, delta) @ mo.T_e_tcf - mo.T_m_tcf_target).max() < 1e-9
    (mv,) = motions(plan, "movel to chip1_grip")
    flange = fk(mv.q_goal)
    delta = predict(m, flange, mv.q_goal, mv.T_m_tcf_target[2, 3], 0.130)
    assert delta[:2] == pytest.approx(-0.020 * np.array(lean), abs=1e-12)
    assert np.abs(perturb(flange, delta) @ mv.T_e_tcf - mv.T_m_tcf_target).max() < 1e-9
