"""The `robline` command end to end: db init/show/set/history/rollback/export, and bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from robline.cell.db import CellDatabase
from robline.cell.loader import load_cell_file
from robline.cli import main

ROOT = Path(__file__).resolve().parents[2]
SCARA = ROOT / "cells" / "scara_assembly.yaml"
POSE_TOL = 1e-12  #: [m] after a round trip through mm in the exported file


def run(*args: str) -> int:
    return main(list(args))


@pytest.fixture
def db(tmp_path: Path) -> Path:
    path = tmp_path / "cell.db"
    assert run("db", "init", str(SCARA), "--db", str(path)) == 0
    return path


def test_help_teaches_with_examples(capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        run("--help")
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    assert "examples:" in out and "robline db init" in out


#: what `robline --help` (and a mistyped command) must not import: the command table
#: lists every command by its help alone (robline.cli.commands)
HEAVY = ("numpy", "pinocchio", "robline.cell.db", "robline.cli.run", "yaml")


@pytest.mark.parametrize("argv", [["--help"], ["chek"], ["-v"]])
def test_the_command_list_imports_no_command(argv: list[str]) -> None:
    code = (
        "import sys\n"
        "from robline.cli import main\n"
        "try:\n"
        f"    main({argv!r})\n"
        "except SystemExit:\n"
        "    pass\n"
        f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]", out.stdout + out.stderr
    if argv == ["chek"]:
        assert "invalid choice: 'chek'" in out.stderr and "check" in out.stderr


def test_a_command_parses_its_own_arguments(capsys) -> None:
    with pytest.raises(SystemExit):
        run("check", "--help")
    assert "--min-yield" in capsys.readouterr().out  # the module of check is loaded
    with pytest.raises(SystemExit) as exit_info:
        run("check")  # its required task is missing
    assert exit_info.value.code == 2 and "task" in capsys.readouterr().err


def test_init_show_set_history_rollback(db: Path, capsys) -> None:
    capsys.readouterr()
    assert run("db", "show", "--db", str(db)) == 0
    out = capsys.readouterr().out
    assert "hole6" in out and "camera" in out and "rt3000" in out
    assert (
        run(
            "db",
            "set",
            "p_ref",
            "--db",
            str(db),
            "--xyz",
            "10",
            "10.5",
            "12",
            "--reason",
            "re-measured",
        )
        == 0
    )
    assert run("db", "history", "p_ref", "--db", str(db), "--json") == 0
    capsys.readouterr()
    assert run("db", "history", "p_ref", "--db", str(db), "--json") == 0
    hist = json.loads(capsys.readouterr().out)
    assert [h["source"] for h in hist] == ["nominal", "manual"]
    assert hist[1]["changes"][0]["new"]["xyz_mm"] == pytest.approx([10, 10.5, 12])
    assert run("db", "rollback", "1", "--db", str(db)) == 0
    with CellDatabase.open(db) as cell:
        assert cell.head() == 3
        assert cell.frame("p_ref").T[1, 3] == pytest.approx(0.010)
        assert cell.history()[-1].source == "rollback"


def test_show_frame_path_resolves_in_world(db: Path, capsys) -> None:
    capsys.readouterr()
    assert run("db", "show", "--db", str(db), "--frame", "a_region/hole1", "--json") == 0
    shown = json.loads(capsys.readouterr().out)
    # a_region (250, 180, 0) + a_ref (10, 10, 20) + hole1 (40, 40, 0)
    assert shown["in_world"]["xyz_mm"] == pytest.approx([300, 230, 20])


def test_export_round_trip_through_the_command(db: Path, tmp_path: Path) -> None:
    out = tmp_path / "sub" / "exported.yaml"
    out.parent.mkdir()
    assert run("db", "export", "--db", str(db), "-o", str(out)) == 0
    again = tmp_path / "again.db"
    assert run("db", "init", str(out), "--db", str(again)) == 0
    with CellDatabase.open(db) as a, CellDatabase.open(again) as b:
        fa, fb = a.frames(), b.frames()
        assert fa.keys() == fb.keys()
        for name in fa:
            assert np.abs(fa[name].T - fb[name].T).max() <= POSE_TOL
            assert fa[name].attrs == fb[name].attrs and fa[name].kind == fb[name].kind
        assert a.tools() == b.tools()
        sa, sb = a.spec(), b.spec()
        assert sa.robot.joints == sb.robot.joints
        # the export names the cell file whose virtual cell A runs on: B runs on it too
        assert a.virtual_cell() == b.virtual_cell() == SCARA.resolve()
    assert "simulation:" not in out.read_text()
    assert load_cell_file(out).virtual_cell == SCARA.resolve()


def test_malformed_cell_exits_2_with_one_line_and_creates_nothing(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        SCARA.read_text().replace("repeatability: 0.025", "repeatability: 0.025\n  colour: red")
    )
    target = tmp_path / "bad.db"
    proc = subprocess.run(
        [sys.executable, "-m", "robline.cli", "db", "init", str(bad), "--db", str(target)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{bad}:") and "colour" in lines[0]
    assert "Traceback" not in proc.stderr
    assert list(tmp_path.iterdir()) == [bad]


def test_init_refuses_to_overwrite_without_force(db: Path) -> None:
    before = db.read_bytes()
    assert run("db", "init", str(SCARA), "--db", str(db)) == 2
    assert db.read_bytes() == before


@pytest.mark.parametrize(
    "args, phrase",
    [
        (("rollback", "99"), "no revision 99"),
        (("set", "nope", "--xyz", "1", "2", "3", "--reason", "x"), "no frame named 'nope'"),
        (("set", "p_ref", "--reason", "x"), "nothing to set"),
        (("show", "--frame", "a_region/p1"), "p1"),
    ],
)
def test_bad_requests_change_nothing(db: Path, capsys, args, phrase) -> None:
    with CellDatabase.open(db) as cell:
        head = cell.head()
    capsys.readouterr()
    assert run("db", *args, "--db", str(db)) == 2
    err = capsys.readouterr().err
    assert phrase in err and len(err.strip().splitlines()) == 1
    with CellDatabase.open(db) as cell:
        assert cell.head() == head


def test_ik_then_fk_puts_the_tool_on_the_target(db: Path, capsys) -> None:
    capsys.readouterr()
    assert (
        run(
            "ik",
            "a_region/hole3",
            "--tool",
            "vacuum",
            "--offset",
            "0",
            "0",
            "10",
            "--db",
            str(db),
            "--json",
        )
        == 0
    )
    solutions = json.loads(capsys.readouterr().out)["solutions"]
    assert {s["configuration"]["elbow"] for s in solutions} == {"left", "right"}
    assert all(s["at_goal"] == "free" and s["from_home"] == "free" for s in solutions)
    for s in solutions:
        assert (
            run(
                "fk", *map(str, s["joints"].values()), "--tool", "vacuum", "--db", str(db), "--json"
            )
            == 0
        )
        T = json.loads(capsys.readouterr().out)["T_base_tcf"]
        # hole3 in world: a_region (250, 180, 0) + a_ref (10, 10, 20) + (90, 40, 0), 10 mm above
        assert T["xyz_mm"] == pytest.approx([350, 230, 30], abs=1e-6)
        assert abs(T["rpy_deg"][0]) == pytest.approx(180, abs=1e-6)  # tool Z down
        joints = map(str, s["joints"].values())
        assert (
            run("fk", *joints, "--tool", "vacuum", "--frame", "a_ref", "--db", str(db), "--json")
            == 0
        )
        T = json.loads(capsys.readouterr().out)["T_a_ref_tcf"]  # in the board: hole3 (90, 40, 0)
        assert T["xyz_mm"] == pytest.approx([90, 40, 10], abs=1e-6)


def test_ik_out_of_reach_says_how_far(db: Path, capsys) -> None:
    capsys.readouterr()
    assert run("ik", "p1", "--tool", "camera", "--offset", "0", "0", "500", "--db", str(db)) == 2
    err = capsys.readouterr().err
    assert "mm" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "xyz, phrase",
    [
        (("1e7", "0", "0"), "not plausible"),  # 10 km: `db init` of the export would refuse it
        (("1", "2", "1e300"), "not plausible"),  # was "moved by inf mm"
        (("nan", "0", "0"), "finite"),
        (("0", "inf", "0"), "finite"),
    ],
)
def test_set_refuses_what_a_cell_file_could_not_hold(db: Path, capsys, xyz, phrase) -> None:
    with CellDatabase.open(db) as cell:
        head, before = cell.head(), cell.frame("p_ref").T
    capsys.readouterr()
    assert run("db", "set", "p_ref", "--db", str(db), "--xyz", *xyz, "--reason", "x") == 2
    err = capsys.readouterr().err.strip()
    assert phrase in err and len(err.splitlines()) == 1 and err.startswith("robline: error:")
    with CellDatabase.open(db) as cell:
        assert cell.head() == head and np.array_equal(cell.frame("p_ref").T, before)


def test_set_refuses_a_non_finite_rotation(db: Path, capsys) -> None:
    capsys.readouterr()
    assert (
        run("db", "set", "p_ref", "--db", str(db), "--rpy", "0", "nan", "0", "--reason", "x") == 2
    )
    assert "finite" in capsys.readouterr().err


def test_what_set_accepts_exports_and_inits_again(db: Path, tmp_path: Path) -> None:
    assert (
        run(
            "db",
            "set",
            "p_ref",
            "--db",
            str(db),
            "--xyz",
            "49999",
            "-20000",
            "3",
            "--reason",
            "far but plausible",
        )
        == 0
    )
    out = tmp_path / "exported.yaml"
    assert run("db", "export", "--db", str(db), "-o", str(out)) == 0
    assert run("db", "init", str(out), "--db", str(tmp_path / "again.db")) == 0


def test_init_over_an_existing_file_names_the_flag(db: Path, capsys) -> None:
    capsys.readouterr()
    assert run("db", "init", str(SCARA), "--db", str(db)) == 2
    err = capsys.readouterr().err
    assert "--force" in err and "overwrite=True" not in err
    assert run("db", "init", str(SCARA), "--db", str(db), "--force") == 0


@pytest.mark.parametrize(
    "frame, lines",
    [
        ("vacuum", 2),  # a tool frame: parent flange is also its root
        ("a_region", 2),  # a frame right under world
        ("a_region/hole1", 3),  # deeper: in its parent, and in world
    ],
)
def test_show_frame_says_each_frame_once(db: Path, capsys, frame, lines) -> None:
    capsys.readouterr()
    assert run("db", "show", "--db", str(db), "--frame", frame) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == lines
    assert len({line.split(":")[0] for line in out[1:]}) == lines - 1


@pytest.mark.parametrize("joints", [("10", "45", "nan", "30"), ("inf", "0", "0", "0")])
def test_fk_refuses_non_finite_joints(db: Path, capsys, joints) -> None:
    capsys.readouterr()
    assert run("fk", *joints, "--tool", "vacuum", "--db", str(db)) == 2
    err = capsys.readouterr().err.strip()
    assert "finite" in err and len(err.splitlines()) == 1
    assert capsys.readouterr().out == ""


def test_ik_configuration_is_read_like_a_task_script(db: Path, capsys) -> None:
    capsys.readouterr()
    assert (
        run(
            "ik",
            "a_region/hole3",
            "--tool",
            "vacuum",
            "--configuration",
            "elbow=left",
            "--db",
            str(db),
            "--json",
        )
        == 0
    )
    solutions = json.loads(capsys.readouterr().out)["solutions"]
    assert [s["configuration"]["elbow"] for s in solutions] == ["left"]
    assert (
        run(
            "ik",
            "a_region/hole3",
            "--tool",
            "vacuum",
            "--configuration",
            "elbw=left",
            "--db",
            str(db),
        )
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert "did you mean 'elbow'" in err and len(err.splitlines()) == 1
    assert "<command line>" not in err
