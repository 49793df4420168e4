"""Task scripts: known answers for every step kind (SI conversion, defaults, marks)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from robline.calibration.registry import get_stage
from robline.cell.loader import load_cell
from robline.errors import SourceMark, TaskFileError
from robline.task import TaskScript, parse_task, parse_task_text
from robline.task.parser import DEFAULT_JOINT_SCALE, DEFAULT_LINE_SPEED
from robline.task.steps import (
    Calibrate,
    JointMove,
    JointValue,
    Move,
    Offset,
    Pick,
    Place,
    SetSpeed,
    SetTool,
    Vacuum,
    Wait,
    offset_pose,
)

ROOT = Path(__file__).resolve().parents[2]
CELLS = ROOT / "cells"
TASKS = sorted((ROOT / "tasks").glob("*.yaml"))
SI_TOL = 1e-12  #: [m], [rad], [s], fractions: after mm/deg/percent -> SI conversion
MM, DEG = 1e-3, math.pi / 180

HEADER = """\
task: t
cell: scara_assembly.yaml
tool: vacuum
steps:
"""


def parse(steps: str, header: str = HEADER) -> TaskScript:
    return parse_task_text(header + steps, "t.yaml", CELLS)


def one(step: str):
    (s,) = parse(f"  - {step}\n").steps
    return s


def close(a, b) -> bool:
    return all(math.isclose(x, y, rel_tol=0, abs_tol=SI_TOL) for x, y in zip(a, b, strict=True))


def test_header_defaults_and_resolved_cell() -> None:
    t = parse("  - home\n")
    assert (t.name, t.tool, t.db, t.description) == ("t", "vacuum", None, "")
    assert t.cell == str((CELLS / "scara_assembly.yaml").resolve())
    assert (t.joint_scale, t.line_speed) == (DEFAULT_JOINT_SCALE, DEFAULT_LINE_SPEED) == (0.5, 0.05)
    assert t.home == {} and t.source == "t.yaml"
    assert (t.marks["tool"].line, t.marks["tool"].col) == (3, 7)


def test_header_speed_home_description_and_db(tmp_path: Path) -> None:
    (tmp_path / "cell.db").write_bytes(b"")
    t = parse_task_text(
        "task: t\ndescription: pick / place test\ndb: cell.db\ntool: camera\n"
        "speed: {joint: 30%, line: '0.1 m/s'}\n"
        "home: {shoulder: 10, elbow: '1.5 rad', quill: '-50 mm', wrist: -90}\n"
        "steps: [home]\n",
        "t.yaml",
        tmp_path,
    )
    assert t.cell is None and t.db == str((tmp_path / "cell.db").resolve())
    assert (t.description, t.tool) == ("pick / place test", "camera")
    assert close((t.joint_scale, t.line_speed), (0.3, 0.1))
    assert close(
        [
            t.home["shoulder"].si("revolute"),
            t.home["elbow"].si("revolute"),
            t.home["quill"].si("prismatic"),
            t.home["wrist"].si("revolute"),
        ],
        [10 * DEG, 1.5, -50 * MM, -90 * DEG],
    )
    assert t.home["quill"].mark == SourceMark("t.yaml", 6, 47)


@pytest.mark.parametrize(
    "speed, joint, line",
    [
        ("30%", 0.3, DEFAULT_LINE_SPEED),
        ("20 mm/s", DEFAULT_JOINT_SCALE, 0.02),
        ("{line: 20}", DEFAULT_JOINT_SCALE, 0.02),
        ("{joint: 100%}", 1.0, DEFAULT_LINE_SPEED),
    ],
)
def test_header_speed_forms(speed: str, joint: float, line: float) -> None:
    t = parse("  - home\n", HEADER.replace("steps:", f"speed: {speed}\nsteps:"))
    assert close((t.joint_scale, t.line_speed), (joint, line))


def test_movej_every_option() -> None:
    s = one(
        "movej: {to: a_region/a1, offset: {xyz: [1, 2, '0.5 in'], rpy: [0, 0, 90]}, "
        "tool_offset: [0, 0, '-1 cm'], tool: camera, speed: 30%, configuration: 'elbow=up, wrist=noflip'}"
    )
    assert isinstance(s, Move) and (s.kind, s.target, s.tool) == ("joint", "a_region/a1", "camera")
    assert close(s.offset.xyz + s.offset.rpy, (1 * MM, 2 * MM, 0.0127, 0, 0, 90 * DEG))
    assert close(s.tool_offset.xyz, (0, 0, -0.01)) and s.tool_offset.rpy == (0.0, 0.0, 0.0)
    assert close((s.speed,), (0.3,))
    assert s.configuration == {"elbow": "up", "wrist": "noflip"}
    assert s.mark == SourceMark("t.yaml", 5, 5)
    assert s.mark_of("to") == SourceMark("t.yaml", 5, 17) and s.mark_of("tool").col == 116


def test_offset_pose_is_translation_then_urdf_rpy() -> None:
    T = offset_pose(Offset((0.0, 0.0, 0.01), (0.0, 0.0, 90 * DEG)))
    expected = np.array([[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0.01], [0, 0, 0, 1]], dtype=float)
    assert np.allclose(T, expected, rtol=0, atol=SI_TOL)
    assert np.allclose(offset_pose(Offset()), np.eye(4), rtol=0, atol=SI_TOL)


def test_a_script_names_exactly_one_of_cell_and_db() -> None:
    t = parse("  - home\n")
    with pytest.raises(ValueError, match="exactly one"):
        TaskScript(
            name="t",
            source="t.yaml",
            cell=None,
            db=None,
            tool="v",
            joint_scale=0.5,
            line_speed=0.05,
            home={},
            steps=(),
            mark=t.mark,
        )


def test_movel_short_form_and_defaults() -> None:
    s = one("movel: a1")
    assert isinstance(s, Move) and (s.kind, s.target) == ("line", "a1")
    assert s.offset == Offset() and s.tool_offset == Offset() and s.offset.is_zero
    assert (s.tool, s.speed, s.configuration) == (None, None, {})
    assert s.mark_of("to") == SourceMark("t.yaml", 5, 12)
    assert s.mark_of("speed") == s.mark  # not written: the step itself


@pytest.mark.parametrize(
    "speed, si", [("20", 0.02), ("'20 mm/s'", 0.02), ("0.1 m/s", 0.1), ("2.5", 2.5 * MM)]
)
def test_movel_line_speeds(speed: str, si: float) -> None:
    assert close((one(f"movel: {{to: a1, speed: {speed}}}").speed,), (si,))


def test_configuration_as_a_mapping() -> None:
    s = one("movej: {to: a1, configuration: {shoulder: left, elbow: down, wrist: flip}}")
    assert s.configuration == {"shoulder": "left", "elbow": "down", "wrist": "flip"}


@pytest.mark.parametrize(
    "step, speed", [("home", None), ("home:", None), ("home: {speed: 20%}", 0.2)]
)
def test_home_forms(step: str, speed: float | None) -> None:
    s = one(step)
    assert isinstance(s, JointMove) and s.home and s.joints == {} and s.speed == speed


def test_joints_keep_their_values_until_converted_by_kind() -> None:
    s = one("joints: {shoulder: 10, elbow: '-0.5 rad', quill: -100, speed: 40%}")
    assert isinstance(s, JointMove) and not s.home and s.speed == 0.4
    assert set(s.joints) == {"shoulder", "elbow", "quill"}
    assert s.joints["shoulder"] == JointValue(10.0, SourceMark("t.yaml", 5, 24))
    assert close(
        [
            s.joints["shoulder"].si("revolute"),
            s.joints["elbow"].si("revolute"),
            s.joints["quill"].si("prismatic"),
        ],
        [10 * DEG, -0.5, -0.1],
    )


def test_joint_value_of_the_wrong_kind_is_a_located_error() -> None:
    s = one("joints: {shoulder: '10 mm', quill: 20000}")
    with pytest.raises(TaskFileError) as info:
        s.joints["shoulder"].si("revolute", "shoulder")
    assert str(info.value).startswith(
        "t.yaml:5:24: joint 'shoulder' (revolute): 'mm' is a unit of length"
    )
    with pytest.raises(TaskFileError, match="not a plausible joint value"):
        s.joints["quill"].si("prismatic")
    assert close((s.joints["shoulder"].si("prismatic"),), (0.01,))


def test_pick_short_form_takes_the_defaults() -> None:
    s = one("pick: chip1")
    assert s == Pick(
        s.mark,
        part="chip1",
        tool=None,
        grip=None,
        approach=0.02,
        retract=0.02,
        speed=None,
        dwell=0.2,
    )
    assert s.mark_of("part") == SourceMark("t.yaml", 5, 11)


def test_pick_and_place_every_option() -> None:
    pick, place = parse(
        "  - pick: {part: chip1, grip: chip1_grip, tool: vacuum, approach: 15, retract: '2 cm',"
        " speed: 20 mm/s, dwell: 300 ms}\n"
        "  - place: {part: chip1, at: a_region/hole1, tool: vacuum, approach: 0, retract: 25,"
        " speed: 10, dwell: 0.5}\n"
    ).steps
    assert isinstance(pick, Pick) and (pick.part, pick.grip, pick.tool) == (
        "chip1",
        "chip1_grip",
        "vacuum",
    )
    assert close((pick.approach, pick.retract, pick.speed, pick.dwell), (0.015, 0.02, 0.02, 0.3))
    assert isinstance(place, Place)
    assert (place.part, place.at, place.tool) == ("chip1", "a_region/hole1", "vacuum")
    assert close((place.approach, place.retract, place.speed, place.dwell), (0.0, 0.025, 0.01, 0.5))
    assert place.mark_of("at") == SourceMark("t.yaml", 6, 30)


@pytest.mark.parametrize(
    "value, seconds", [("0.5", 0.5), ("2", 2.0), ("500 ms", 0.5), ("'1.5 s'", 1.5)]
)
def test_wait(value: str, seconds: float) -> None:
    s = one(f"wait: {value}")
    assert isinstance(s, Wait) and close((s.seconds,), (seconds,))


@pytest.mark.parametrize(
    "value, joint, line",
    [
        ("30%", 0.3, None),
        ("20 mm/s", None, 0.02),
        ("{joint: 5%, line: 100}", 0.05, 0.1),
        ("{line: '0.2 m/s'}", None, 0.2),
    ],
)
def test_speed_step(value: str, joint: float | None, line: float | None) -> None:
    s = one(f"speed: {value}")
    assert isinstance(s, SetSpeed)
    assert (s.joint_scale is None, s.line_speed is None) == (joint is None, line is None)
    assert close(
        [x for x in (s.joint_scale, s.line_speed) if x is not None],
        [x for x in (joint, line) if x is not None],
    )


def test_tool_and_vacuum_steps() -> None:
    steps = parse(
        "  - tool: camera\n  - vacuum_on\n  - vacuum_off: vacuum\n"
        "  - {vacuum_on: {tool: vacuum}}\n  - vacuum_off:\n"
    ).steps
    assert isinstance(steps[0], SetTool) and steps[0].tool == "camera"
    assert [(type(s), s.on, s.tool) for s in steps[1:]] == [
        (Vacuum, True, None),
        (Vacuum, False, "vacuum"),
        (Vacuum, True, "vacuum"),
        (Vacuum, False, None),
    ]
    assert steps[2].mark_of("tool") == SourceMark("t.yaml", 7, 17)


def test_calibrate_keeps_its_options_verbatim() -> None:
    short, full = parse(
        "  - calibrate: camera_tcf\n"
        "  - calibrate: {stage: camera_tcf, tool: camera, repeats: 10, "
        "moves: [5, '10 mm'], dot: {name: cal_dot}}\n"
    ).steps
    assert isinstance(short, Calibrate) and (short.stage, short.options) == ("camera_tcf", {})
    assert isinstance(full, Calibrate) and full.stage == "camera_tcf"
    assert full.options == {
        "tool": "camera",
        "repeats": 10,
        "moves": [5, "10 mm"],
        "dot": {"name": "cal_dot"},
    }
    assert (
        type(full.options["moves"]) is list and type(full.options["dot"]) is dict
    )  # plain, not marked
    assert full.mark_of("repeats") == SourceMark("t.yaml", 6, 59)


@pytest.mark.parametrize("path", TASKS, ids=lambda p: p.name)
def test_shipped_tasks_parse_and_name_things_of_their_cell(path: Path) -> None:
    """Names are the planner's to resolve; this only guards the shipped examples against typos."""
    t = parse_task(path)
    spec = load_cell(t.cell)
    joints = {j.name for j in spec.robot.joints}
    # a home of its own, or the cell's robot.home
    assert t.tool in spec.tools and set(t.home or spec.robot.home) == joints
    for s in t.steps:
        names = [getattr(s, k) for k in ("target", "part", "at", "grip") if getattr(s, k, None)]
        assert all(n.split("/")[-1] in spec.frames for n in names), (s, names)
        assert getattr(s, "tool", None) in (None, *spec.tools)
        assert set(getattr(s, "joints", {})) <= joints
        if isinstance(s, Calibrate):  # a stage this version has, its frame options in the cell
            if s.stage != "auto":  # auto: the stages the task needs (robline.calibration.auto)
                get_stage(s.stage)
            assert all(
                s.options[k] in (*spec.frames, *spec.tools, "none")
                for k in ("tool", "camera", "at", "dot", "tablet")
                if k in s.options
            )


@pytest.mark.parametrize("name", ["assembly.yaml", "ur5_assembly.yaml"])
def test_assembly_places_each_part_at_its_hole(name: str) -> None:
    t = parse_task(ROOT / "tasks" / name)
    spec = load_cell(t.cell)
    picks = [s.part for s in t.steps if isinstance(s, Pick)]
    places = [(s.part, s.at) for s in t.steps if isinstance(s, Place)]
    assert picks == ["chip1", "chip2", "cylinder3", "block4", "block5", "block6"]
    assert [p for p, _ in places] == picks
    assert all(spec.frames[hole].attrs["part"] == part for part, hole in places)
    assert isinstance(t.steps[0], JointMove) and t.steps[0].home
    assert isinstance(t.steps[-1], JointMove) and t.steps[-1].home


def test_tour_shows_every_step_kind_but_calibrate() -> None:
    t = parse_task(ROOT / "tasks" / "tour.yaml")
    kinds = {type(s) for s in t.steps}
    assert kinds == {Move, JointMove, Pick, Place, Wait, SetSpeed, SetTool, Vacuum}
    moves = [s for s in t.steps if isinstance(s, Move)]
    assert {m.kind for m in moves} == {"joint", "line"}
    assert any(not m.offset.is_zero for m in moves) and any(
        not m.tool_offset.is_zero for m in moves
    )
    assert {s.on for s in t.steps if isinstance(s, Vacuum)} == {True, False}
    assert any(s.home for s in t.steps if isinstance(s, JointMove))
    assert any(s.joints for s in t.steps if isinstance(s, JointMove))
    camera_at = [i for i, s in enumerate(t.steps) if isinstance(s, SetTool) and s.tool == "camera"]
    assert [m.target for m in t.steps[camera_at[0] :] if isinstance(m, Move)] == [
        "p_region/p1",
        "p2",
        "p3",
    ]
