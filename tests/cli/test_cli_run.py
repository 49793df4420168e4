"""`robline check` and `robline run` from the command line: exit codes, reports, bad input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from robline.cli import main

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def cell_copy(tmp_path: Path) -> Path:
    """A copy of the SCARA cell and the assembly task in tmp_path (cells/, tasks/)."""
    shutil.copytree(ROOT / "cells", tmp_path / "cells")
    shutil.copytree(ROOT / "tasks", tmp_path / "tasks")
    return tmp_path


def set_in_cell(root: Path, old: str, new: str) -> None:
    path = root / "cells" / "scara_assembly.yaml"
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))


def test_run_on_an_ideal_cell_meets_every_tolerance(cell_copy: Path, capsys) -> None:
    set_in_cell(cell_copy, "  ideal: false", "  ideal: true ")
    report, csv = cell_copy / "r.json", cell_copy / "r.csv"
    assert (
        main(
            [
                "run",
                str(cell_copy / "tasks" / "assembly_uncalibrated.yaml"),
                "--report",
                str(report),
                "--trajectory",
                str(csv),
            ]
        )
        == 0
    )
    data = json.loads(report.read_text())
    assert data["ok"] and len(data["placements"]) == 6
    assert all(p["met"] and p["position_error_mm"] < 1e-6 for p in data["placements"])
    assert [s["revision"] for s in data["steps"]] == [1] * 14 and data["seed"] == 0
    assert data["executed_cycle_time_s"] == pytest.approx(data["planned_cycle_time_s"])
    header = csv.read_text().splitlines()[0]
    assert header.startswith("time_s,step,label,event,tool,shoulder_deg") and "quill_mm" in header


def test_run_with_errors_is_the_compensation_off_baseline(capsys) -> None:
    assert main(["run", str(ROOT / "tasks" / "assembly_uncalibrated.yaml"), "--seed", "2"]) == 1
    out = capsys.readouterr().out
    assert "MISSED" in out and "virtual cell seed 2" in out


def test_the_calibrated_assembly_meets_every_tolerance(tmp_path: Path, capsys) -> None:
    """The main job (README): calibrate, map, locate, assemble; default seed, exit 0."""
    report = tmp_path / "r.json"
    assert main(["run", str(ROOT / "tasks" / "assembly.yaml"), "--report", str(report)]) == 0
    out = capsys.readouterr().out
    assert "6 of 6 placed parts within tolerance" in out and "Table III" in out
    data = json.loads(report.read_text())
    assert data["ok"] and all(p["met"] for p in data["placements"])
    rows = data["robot_errors"]
    assert len(rows) == 12 and {r["region"] for r in rows} == {"p_region", "a_region"}
    for r in rows:  # compensation on: within the held-out bar at every one
        off, on = np.hypot(*r["off_mm_mm_deg"][:2]), np.hypot(*r["on_mm_mm_deg"][:2])
        assert on < 0.045 < 0.1 < off, r
        assert abs(r["on_mm_mm_deg"][2]) <= 0.02  # the theta: the camera's yaw fitted
    maps = [c for s in data["steps"] for c in s["calibrations"] if c["stage"] == "local_map"]
    assert maps[0]["data"]["tilt"]["degree"] == 1 and not maps[1]["data"]["tilt"]
    for m in maps:  # a lean in both, its degree chosen by the data (leave-one-out)
        lean = m["data"]["lean"]
        assert lean["degree"] in (0, 1) and [sc["degree"] for sc in lean["scores"]] == [0, 1]
    # the camera's lever and tilt fitted by the first map, kept by the second
    first, second = (m["data"] for m in maps)
    assert first["lever_from"] is None and len(first["camera_tilt"]) == 2
    assert second["lever_from"] == "p_region" and second["camera_tilt"] == first["camera_tilt"]


def test_bad_simulation_key_is_located_before_anything_runs(cell_copy: Path, capsys) -> None:
    set_in_cell(cell_copy, "    xy_max: 2.0 ", "    xy_mx: 2.0  ")
    assert main(["check", str(cell_copy / "tasks" / "assembly.yaml")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(str(cell_copy / "cells" / "scara_assembly.yaml") + ":")
    assert "simulation.parts.xy_mx" in err and "did you mean 'xy_max'" in err
    assert len(err.splitlines()) == 1


def test_check_does_not_create_a_database(tmp_path: Path) -> None:
    target = tmp_path / "new.db"
    assert main(["check", str(ROOT / "tasks" / "assembly.yaml"), "--db", str(target)]) == 0
    assert not target.exists()


@pytest.mark.parametrize(
    "args, phrase",
    [
        (("--report", "/nonexistent/r.json"), "--report"),
        (("--trajectory", "/nonexistent/r.csv"), "--trajectory"),
        (("--seed", "-5"), "--seed"),
    ],
)
def test_bad_run_options_are_refused_before_running(args, phrase: str, capsys) -> None:
    assert main(["run", str(ROOT / "tasks" / "assembly.yaml"), *args]) == 2
    captured = capsys.readouterr()
    assert phrase in captured.err and "[ 1/" not in captured.out


def test_a_bad_home_is_located_with_the_other_errors(tmp_path: Path, capsys) -> None:
    task = tmp_path / "t.yaml"
    task.write_text(
        (ROOT / "tasks" / "assembly.yaml")
        .read_text()
        .replace("home: {shoulder: 0,", "home: {shoulder: 400,")
        .replace("cell: ../cells/", f"cell: {ROOT}/cells/")
    )
    assert main(["check", str(task)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[0].startswith(f"{task}:") and "shoulder at 400 deg" in lines[0]
