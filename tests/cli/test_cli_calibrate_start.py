"""`robline calibrate STAGE` straight after `robline db init`, on every shipped cell: each
stage starts from the cell's `robot.home` (or `--from NAME`) and passes its gates with
limits scaled to the robot (their accuracy against the truth: the stages' own tests and
the assembly Monte Carlo)."""

from __future__ import annotations

from pathlib import Path

import pytest

from robline.cell.db import CellDatabase
from robline.cli import main

ROOT = Path(__file__).resolve().parents[2]
CELLS = {
    "scara": ROOT / "cells" / "scara_assembly.yaml",
    "ur5": ROOT / "cells" / "ur5_assembly.yaml",
    "panda": ROOT / "cells" / "panda_assembly.yaml",
}
STAGES = {  # a few repeats each: the point is the start, the gates and the truth
    "tcf_z": [],
    "camera_tcf": ["-o", "repeats=3", "-o", "extra=20"],
    "tablet_tcf": ["-o", "repeats=3", "-o", "extra=10"],
    "local_map": ["-o", "region=a_region", "-o", "repeats=1", "-o", "max_std=unchecked"],
    "rigid_body": ["-o", "frame=a_ref", "-o", "looks=1"],
    "rigid_body 2d": ["-o", "frame=block6", "-o", "mode=2d", "-o", "looks=2"],
}


def fresh(tmp_path: Path, cell: str) -> Path:
    db = tmp_path / f"{cell}.db"
    assert main(["db", "init", str(CELLS[cell]), "--db", str(db)]) == 0
    return db


@pytest.mark.parametrize("cell", sorted(CELLS))
@pytest.mark.parametrize("stage", list(STAGES))
def test_every_stage_runs_straight_after_db_init(tmp_path, capsys, cell, stage) -> None:
    db = fresh(tmp_path, cell)
    capsys.readouterr()
    assert main(["calibrate", stage.split()[0], "--db", str(db), *STAGES[stage]]) == 0, (
        capsys.readouterr()
    )
    with CellDatabase.open(db) as d:
        assert d.head() == 2  # written: every gate passed
        assert d.history()[-1].data["stage"] == stage.split()[0]


def test_a_stage_starts_where_it_is_told(tmp_path, capsys) -> None:
    db = fresh(tmp_path, "ur5")
    capsys.readouterr()
    args = ["calibrate", "camera_tcf", "--db", str(db), "-o", "repeats=2", "--dry-run"]
    assert main([*args, "--from", "cal_dot"]) == 0
    assert main([*args, "--from", "nowhere"]) == 2
    assert "--from nowhere:" in capsys.readouterr().err


#: UR5 cells whose robot stands far enough off that a stage's first image cuts the dot
#: (seed 1040: tcf_z's focus scan and camera_tcf's locate) or misses it (seed 1007: the
#: part board's second feature, 7 mm off): each stage moves over where it saw the dot
FAR_OFF = {
    1040: [["tcf_z"], ["camera_tcf", "-o", "repeats=3", "-o", "extra=20"]],
    1007: [
        ["tcf_z"],
        ["camera_tcf", "-o", "repeats=3", "-o", "extra=20"],
        ["local_map", "-o", "region=p_region", "-o", "repeats=1", "-o", "max_std=unchecked"],
    ],
}


@pytest.mark.parametrize("seed", sorted(FAR_OFF))
def test_a_robot_far_off_finds_the_dot_again(tmp_path, capsys, seed) -> None:
    db = fresh(tmp_path, "ur5")
    for args in FAR_OFF[seed]:
        capsys.readouterr()
        code = main(["calibrate", *args, "--db", str(db), "--seed", str(seed)])
        assert code == 0, capsys.readouterr()
    with CellDatabase.open(db) as d:
        assert d.head() == 1 + len(FAR_OFF[seed])
