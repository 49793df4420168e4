"""`robline run --trajectory`: every shipped task's whole executed job in one file, read back
with its JSON description and checked as a controller would check a joint stream."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from robline.cell.loader import load_cell
from robline.cli import main
from robline.robot.model import load_robot
from robline.task import parse_task
from robline.trajectory.csvio import read_trajectory, sidecar

ROOT = Path(__file__).resolve().parents[2]
TASKS = sorted(p.name for p in (ROOT / "tasks").glob("*.yaml"))
#: exit status of each shipped task on the default seed: the uncalibrated ones miss
EXIT = {"assembly_uncalibrated.yaml": 1, "tour.yaml": 1, "ur5_assembly_uncalibrated.yaml": 1}
#: slack of the limit checks on the resampled joints [rad | m, /s]
LIMIT_SLACK = 1e-9
#: the velocity column against the positions' finite differences, as a fraction of the
#: largest joint speed (the Hermite cubic is exact at the executed samples)
RATE_TOL = 0.02


def _run(tmp_path: Path, task: str, *extra: str) -> tuple[int, Path, Path]:
    csv, report = tmp_path / "t.csv", tmp_path / "r.json"
    code = main(
        [
            "run",
            str(ROOT / "tasks" / task),
            "--trajectory",
            str(csv),
            "--report",
            str(report),
            *extra,
        ]
    )
    return code, csv, report


@pytest.mark.parametrize("task", TASKS)
def test_every_shipped_task_writes_its_whole_job(tmp_path, task) -> None:
    code, csv, report = _run(tmp_path, task)
    assert code == EXIT.get(task, 0)
    tr, meta = read_trajectory(csv), json.loads(sidecar(csv).read_text())
    rep = json.loads(report.read_text())
    period = meta["period_s"]
    assert period == 0.008 and meta["samples"] == len(tr.t)
    # uniform, strictly increasing, and as long as the run's own clock (dwells included)
    assert np.allclose(np.diff(tr.t), period, rtol=0, atol=1e-9)
    assert tr.t[-1] - period < rep["executed_cycle_time_s"] <= tr.t[-1] + 1e-9
    assert meta["duration_s"] == pytest.approx(rep["executed_cycle_time_s"], abs=1e-9)
    # every step that moved is in the file, calibrations included
    moved = {s["index"] for s in rep["steps"] if s["executed_s"] > 0}
    assert moved <= set(tr.step)
    if any(s["calibrations"] for s in rep["steps"]):
        assert "touch" in {s["kind"] for s in meta["segments"]}
    # within the robot's limits, continuous, its velocity column the positions' rate
    script = parse_task(ROOT / "tasks" / task)
    assert script.cell is not None
    cell = load_cell(script.cell)
    limits = load_robot(cell.robot, cell.base_dir).limits
    assert tr.names == limits.names
    assert np.all(tr.q >= limits.lower - LIMIT_SLACK) and np.all(tr.q <= limits.upper + LIMIT_SLACK)
    assert np.all(np.abs(tr.qd) <= limits.velocity + LIMIT_SLACK)
    rate = np.diff(tr.q, axis=0) / period
    mid = (tr.qd[1:] + tr.qd[:-1]) / 2
    assert np.max(np.abs(rate - mid) / limits.velocity) < RATE_TOL
    # at rest in every dwell, the vacuum switched once per pick and once per place
    dwell = np.array([e == "dwell" for e in tr.event])
    assert np.all(tr.qd[dwell] == 0.0)
    if tr.io:
        (state,) = tr.io.values()
        switches = int(np.count_nonzero(np.diff(state.astype(int))))
        assert switches == len(meta["io_events"]) - _repeats(meta["io_events"])
    assert meta["map_precorrection"] and all("map_corrected" in s for s in meta["segments"])


def _repeats(events: list[dict]) -> int:
    """Switchings to the state the output already has (no edge in the file)."""
    n, last = 0, False
    for e in events:
        n += e["on"] == last
        last = e["on"]
    return n


def test_a_failed_check_still_writes_the_report(tmp_path) -> None:
    task = tmp_path / "bad.yaml"
    task.write_text(
        f"task: bad\ncell: {ROOT / 'cells' / 'scara_assembly.yaml'}\ntool: vacuum\n"
        "steps:\n  - movej: {to: no_such_frame}\n"
    )
    report = tmp_path / "r.json"
    assert (
        main(["run", str(task), "--report", str(report), "--trajectory", str(tmp_path / "t.csv")])
        == 2
    )
    rep = json.loads(report.read_text())
    assert rep["ok"] is False and "no_such_frame" in rep["problems"][0]
    assert not (tmp_path / "t.csv").exists()  # nothing moved


def test_the_period_is_an_option_and_the_report_may_not_take_the_sidecars_name(tmp_path) -> None:
    code, csv, _ = _run(tmp_path, "assembly_uncalibrated.yaml", "--period", "2")
    assert code == 1
    tr = read_trajectory(csv)
    assert np.allclose(np.diff(tr.t), 0.002, rtol=0, atol=1e-9)
    clash = [
        "run",
        str(ROOT / "tasks" / "tour.yaml"),
        "--trajectory",
        str(tmp_path / "x.csv"),
        "--report",
        str(tmp_path / "x.csv.json"),
    ]
    assert main(clash) == 2
    assert main(["run", str(ROOT / "tasks" / "tour.yaml"), "--period", "0"]) == 2
    assert math.isfinite(tr.t[-1])
