"""Task scripts: every malformed one gets `file:line:col: message` lines, all of them at once."""

from __future__ import annotations

from pathlib import Path

import pytest

from robline.errors import RoblineError, TaskFileError
from robline.task import parse_task, parse_task_text

CELLS = Path(__file__).resolve().parents[2] / "cells"

HEADER = """\
task: t
cell: scara_assembly.yaml
tool: vacuum
steps:
  - home
"""
FIRST_STEP_LINE = 6  #: the line of a step appended to HEADER


def errors_of(text: str, base_dir: Path = CELLS) -> list[tuple[int, int, str]]:
    with pytest.raises(TaskFileError) as info:
        parse_task_text(text, "t.yaml", base_dir)
    err = info.value
    assert isinstance(err, RoblineError)
    lines = str(err).splitlines()
    assert lines == [f"{m}: {msg}" for m, msg in err.errors]
    assert all(line.startswith("t.yaml:") for line in lines)
    return [(m.line, m.col, msg) for m, msg in err.errors]


def step_error(step: str) -> tuple[int, int, str]:
    """The one error of a file with one bad step."""
    (e,) = errors_of(HEADER + f"  - {step}\n")
    assert e[0] == FIRST_STEP_LINE, e
    return e


@pytest.mark.parametrize(
    "step, col, phrase",
    [
        # unknown steps and keys, with the nearest suggestion
        ("hom", 5, "unknown step 'hom' (did you mean 'home'?)"),
        ("movj: a1", 5, "unknown step 'movj' (did you mean 'movej'?)"),
        ("ptp: a1", 5, "unknown step 'ptp' (did you mean 'movej'?)"),
        ("LIN: a1", 5, "(did you mean 'movel'?)"),
        (
            "movej: {to: a1, ofset: [0, 0, 10]}",
            21,
            "unknown key 'ofset' in movej (did you mean 'offset'?)",
        ),
        ("movel: {to: a1, reltool: [0, 0, 10]}", 21, "(did you mean 'tool_offset'?)"),
        ("movel: {target: a1}", 13, "unknown key 'target' in movel (did you mean 'to'?)"),
        (
            "pick: {part: chip1, aproach: 10}",
            25,
            "unknown key 'aproach' in pick (did you mean 'approach'?)",
        ),
        ("speed: {joint: 30%, lin: 20}", 25, "unknown key 'lin' in speed (did you mean 'line'?)"),
        # steps that need arguments
        ("pick", 5, "pick needs arguments: write `- pick: PART`"),
        ("movej", 5, "movej needs arguments: write `- movej: TARGET`"),
        ("movel:", 5, "movel needs arguments"),
        ("wait", 5, "wait needs arguments"),
        ("joints", 5, "joints needs arguments"),
        ("place: chip1", 12, "place needs the part and where it goes"),
        ("place: {part: chip1}", 12, "place is missing required key 'at'"),
        ("calibrate: {tool: camera}", 16, "calibrate is missing required key 'stage'"),
        ("home: 30%", 11, "home takes a mapping {speed}"),
        ("joints: {}", 13, "joints names no joint"),
        ("42", 5, "a step is a keyword"),
        ("[movej, a1]", 5, "a step is a keyword"),
        (
            "movej: [a1]",
            12,
            "movej takes a mapping {to, offset, tool_offset, tool, speed, configuration}, found a list",
        ),
        ("vacuum_on: [vacuum]", 16, "vacuum_on takes a mapping {tool}"),
        (
            "calibrate: [camera_tcf]",
            16,
            "calibrate takes a stage name or {stage: STAGE, ...its options}",
        ),
        ("calibrate: {stage: camera_tcf, 3: x}", 16, "calibrate: option names must be names"),
        ("speed: {}", 12, "speed sets nothing"),
        ("joints: {1: 10}", 14, "joints: a joint name must be a name, found 1"),
        (
            "movel: {to: a1, offset: }",
            29,
            "must be [x, y, z] (mm) or {xyz: [...], rpy: [...]}, found nothing",
        ),
        # offsets
        ("movej: {to: a1, offset: 10}", 29, "write [0, 0, 10] for 10 mm along Z"),
        (
            "movej: {to: a1, tool_offset: '10 mm'}",
            34,
            "is a vector, not one number: write [0, 0, '10 mm']",
        ),
        (
            "movej: {to: a1, offset: [0, 10]}",
            29,
            "must be a list of 3 values [x, y, z], found a list of length 2",
        ),
        (
            "movej: {to: a1, offset: [0, 0, 0.01]}",
            29,
            "did you mean metres? write [0, 0, 10] (mm), or [0, 0, '0.01 mm']",
        ),
        (
            "movel: {to: a1, offset: [0.1, -0.02, 0]}",
            29,
            "did you mean metres? write [100, -20, 0]",
        ),
        ("movel: {to: a1, offset: {rpy: [0, 0, 0.3]}}", 35, "did you mean radians?"),
        (
            "movel: {to: a1, offset: {xyz: [0, 0, 1], pry: [0, 0, 9]}}",
            46,
            "unknown key 'pry' in movel.offset (did you mean 'rpy'?)",
        ),
        ("movel: {to: a1, offset: [0, 0, 3000]}", 36, "= 3000 mm is not plausible"),
        # units
        (
            "movel: {to: a1, offset: ['10 kg', 0, 0]}",
            30,
            "unknown unit 'kg', but a length is expected",
        ),
        (
            "movel: {to: a1, offset: [0, 0, '10 deg']}",
            36,
            "'deg' is a unit of angle, but a length is expected",
        ),
        (
            "movel: {to: a1, speed: 20 mm}",
            28,
            "'mm' is a unit of length, but a velocity is expected",
        ),
        ("movel: {to: a1, speed: 5000}", 28, "= 5000 mm/s is not plausible"),
        ("movel: {to: a1, speed: 0}", 28, "must be positive"),
        ("movel: {to: a1, speed: 20%}", 28, "is a TCF speed such as '20 mm/s', not a percent"),
        ("wait: 5 deg", 11, "'deg' is a unit of angle, but a time is expected"),
        ("wait: -1", 11, "must be positive"),
        ("wait: 7200", 11, "= 7200 s is not plausible"),
        (
            "pick: {part: chip1, approach: 0.02}",
            35,
            "approach 0.02 is read in mm: did you mean metres? write 20",
        ),
        ("pick: {part: chip1, dwell: 100}", 32, "= 100 s is not plausible"),
        (
            "joints: {shoulder: 10 mm/s}",
            24,
            "must be a joint value: deg for a revolute joint, mm for a prismatic",
        ),
        ("joints: {shoulder: 5000 deg}", 24, "= 5000 deg is not plausible"),
        # percents
        ("speed: 150%", 12, "must be more than 0% and at most 100%, found '150%'"),
        ("speed: 0%", 12, "must be more than 0% and at most 100%"),
        (
            "speed: 20",
            12,
            "must be a percent of the joint limits ('30%'), a line speed with its unit",
        ),
        (
            "movej: {to: a1, speed: 0.5}",
            28,
            "is a percent of the joint limits such as '30%', found 0.5",
        ),
        ("movej: {to: a1, speed: 20 mm/s}", 28, "is a percent of the joint limits"),
        ("home: {speed: fast}", 19, "is a percent of the joint limits"),
        # names and branches
        ("movej: {to: 12}", 17, "movej.to must be a name, found 12 (quote a name"),
        ("movej: {to: 'a_region//a1'}", 17, "is not a valid name"),
        ("tool: [camera]", 11, "tool must be a name, found a list"),
        (
            "movej: {to: a1, configuration: 'elbow=upp'}",
            36,
            "elbow must be one of up, down, left, right, found the string 'upp' (did you mean 'up'?)",
        ),
        (
            "movej: {to: a1, configuration: {elbo: up}}",
            37,
            "unknown branch name 'elbo' (did you mean 'elbow'?)",
        ),
        ("movej: {to: a1, configuration: 'elbow up'}", 36, "is not NAME=VALUE"),
        (
            "movej: {to: a1, configuration: 3}",
            36,
            "must be 'elbow=up,wrist=noflip' or {elbow: up, wrist: noflip}",
        ),
        ("movej: {to: a1, configuration: 'elbow=up,elbow=down'}", 36, "elbow is given twice"),
        # YAML 1.1 traps and duplicate keys, inside a task
        ("tool: on", 11, "YAML 1.1 reads 'on' as a boolean"),
        ("wait: 1:30", 11, "YAML 1.1 reads '1:30' as a base-60 number (90)"),
        ("joints: {shoulder: 017}", 24, "YAML 1.1 reads '017' as an octal number (15): write 17"),
        ("movej: {to: a1, to: a2}", 21, "duplicate key 'to' (first given at line 6, column 13)"),
    ],
)
def test_bad_step(step: str, col: int, phrase: str) -> None:
    _line, c, message = step_error(step)
    assert phrase in message, message
    assert c == col, (c, message)


def test_options_written_beside_the_keyword_are_told_to_indent() -> None:
    (e,) = errors_of(HEADER + "  - movej:\n    to: a1\n")
    assert (
        e[:2] == (6, 5)
        and "a step has exactly one keyword, found movej, to; indent to under movej" in e[2]
    )


@pytest.mark.parametrize(
    "header, line, col, phrase",
    [
        (
            "task: t\ncell: scara_assembly.yaml\ntol: vacuum\nsteps: [home]\n",
            3,
            1,
            "unknown key 'tol' in the task header (did you mean 'tool'?)",
        ),
        (
            "task: t\ncell: scara_assembly.yaml\nsteps: [home]\n",
            1,
            1,
            "missing required key 'tool'",
        ),
        ("task: t\ntool: vacuum\nsteps: [home]\n", 1, 1, "name exactly one of `cell: FILE.yaml`"),
        (
            "task: t\ncell: scara_assembly.yaml\ndb: ../cells/ur5_assembly.yaml\ntool: vacuum\nsteps: [home]\n",
            3,
            1,
            "name exactly one of `cell: FILE.yaml` (a cell file) and `db: FILE.db` (an existing database), not both",
        ),
        (
            "task: t\ncell: nowhere.yaml\ntool: vacuum\nsteps: [home]\n",
            2,
            7,
            "cell file not found: 'nowhere.yaml'",
        ),
        (
            "task: t\ndb: nowhere.db\ntool: vacuum\nsteps: [home]\n",
            2,
            5,
            "database not found: 'nowhere.db'",
        ),
        ("task: t\ncell: scara_assembly.yaml\ntool: vacuum\nsteps: []\n", 4, 8, "steps is empty"),
        (
            "task: t\ncell: scara_assembly.yaml\ntool: vacuum\nsteps: home\n",
            4,
            8,
            "steps must be a list",
        ),
        (
            "task: t\ncell: scara_assembly.yaml\ntool: vacuum\nsteps: [home]\nmovej: a1\n",
            5,
            1,
            "'movej' is a step: put it in the steps list",
        ),
        (
            "task: t\ncell: scara_assembly.yaml\ntool: vacuum\nspeed: 200%\nsteps: [home]\n",
            4,
            8,
            "at most 100%",
        ),
        (
            "task: [t]\ncell: scara_assembly.yaml\ntool: vacuum\nsteps: [home]\n",
            1,
            7,
            "task must be a text",
        ),
        (
            "task: t\ncell: scara_assembly.yaml\ntool: vacuum\nhome: [0, 90]\nsteps: [home]\n",
            4,
            7,
            "home must map joint names to values",
        ),
        (
            "- home\n",
            1,
            1,
            "a task file is a mapping with task, cell (or db), tool and steps; this one holds a list",
        ),
        ("", 1, 1, "this one holds nothing"),
        ("task: t\ncell: [scara_assembly.yaml\n", 3, 1, "expected"),  # a YAML syntax error
    ],
)
def test_bad_header(header: str, line: int, col: int, phrase: str) -> None:
    errors = errors_of(header)
    assert any((ln, c) == (line, col) and phrase in msg for ln, c, msg in errors), errors


def test_the_cell_is_looked_for_beside_the_task_file(tmp_path: Path) -> None:
    (tmp_path / "tasks").mkdir()
    (tmp_path / "cells").mkdir()  # the project: the folder holding cells/
    (tmp_path / "cells" / "cell.yaml").write_text("cell: x\n")  # existence is all it asks
    text = "task: t\ncell: ../cells/cell.yaml\ntool: vacuum\nsteps: [home]\n"
    (tmp_path / "tasks" / "t.yaml").write_text(text)
    cell = (tmp_path / "cells" / "cell.yaml").resolve()
    assert parse_task(tmp_path / "tasks" / "t.yaml").cell == str(cell)
    (tmp_path / "cells" / "t.yaml").write_text(text.replace("../cells/", ""))  # beside it
    assert parse_task(tmp_path / "cells" / "t.yaml").cell == str(cell)
    (tmp_path / "t.yaml").write_text(text)  # one folder up, ../cells is out of the project
    with pytest.raises(TaskFileError, match=r"t\.yaml:2:7: the cell file .* lies outside"):
        parse_task(tmp_path / "t.yaml")
    (tmp_path / "tasks" / "u.yaml").write_text(text.replace("cells/cell", "cells/none"))
    with pytest.raises(TaskFileError, match=r"u\.yaml:2:7: cell file not found: '\.\./cells"):
        parse_task(tmp_path / "tasks" / "u.yaml")


def test_a_missing_task_file_is_a_task_error(tmp_path: Path) -> None:
    with pytest.raises(TaskFileError, match=r"missing\.yaml:1:1: cannot read the task file"):
        parse_task(tmp_path / "missing.yaml")


SEVERAL = """\
task: t
cell: scara_assembly.yaml
tool: vacuum
speed: {joint: 150%, lin: 20}
steps:
  - hom
  - movej: {to: a1, offset: 10, speed: 20 mm/s}
  - movel: {to: a1, tool_offset: [0, 0, 0.01]}
  - pick
  - wait: 1:30
  - place: {part: chip1, at: hole1, retract: 5 s}
  - joints: {shoulder: 017, elbow: on}
  - movel: {to: a1, to: a2}
  - calibrate: {stage: camera_tcf, repeats: 10}
  - speed: 30%
"""


def test_every_error_of_a_file_is_reported_in_order() -> None:
    got = errors_of(SEVERAL)
    assert [(ln, c) for ln, c, _ in got] == [
        (4, 16),
        (4, 22),
        (6, 5),
        (7, 29),
        (7, 40),
        (8, 34),
        (9, 5),
        (10, 11),
        (11, 46),
        (12, 24),
        (12, 36),
        (13, 21),
    ]
    words = [
        "at most 100%",
        "did you mean 'line'",
        "did you mean 'home'",
        "write [0, 0, 10]",
        "percent of the joint limits",
        "did you mean metres",
        "pick needs arguments",
        "base-60",
        "'s' is a unit of time",
        "octal",
        "boolean",
        "duplicate key 'to'",
    ]
    assert all(w in msg for w, (_, _, msg) in zip(words, got, strict=True)), got


def test_errors_from_several_steps_in_one_step_are_all_reported() -> None:
    got = errors_of(
        HEADER + "  - movej: {to: 7, offset: 1, speed: 2, tool: [x], configuration: 'wrist=up'}\n"
    )
    assert [c for _, c, _ in got] == [17, 28, 38, 47, 67]
