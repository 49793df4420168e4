"""`robline twin`: the cells on a real two-worker Dask LocalCluster, each the same run as
`robline run --seed S`, failures counted with their reasons, the JSON read by `robline
plot --twin`, and bad input refused before anything runs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from robline.cli import main
from robline.cli.twin_run import CellRun, run_cell
from robline.cli.twin_stats import wilson

ROOT = Path(__file__).resolve().parents[2]
TASK = ROOT / "tasks" / "assembly_uncalibrated.yaml"
SAME = 1e-12  #: [mm] a cell of the twin and the same seed's `robline run` agree to this


@pytest.fixture(scope="module")
def twin(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("twin") / "twin.json"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROBLINE_ALLOW_PATHS", str(ROOT))
        argv = ["twin", str(TASK), "--cells", "4", "--seed-base", "3", "--workers", "2"]
        assert main([*argv, "--ways", "on", "oracle", "--json", str(out)]) == 0
    return json.loads(out.read_text())


def test_each_cell_is_the_run_of_its_seed(twin, tmp_path, capsys) -> None:
    records = twin["records"]
    assert twin["format"] == "robline twin 1" and twin["cells"] == 4
    assert sorted((r["way"], r["seed"]) for r in records) == [
        (w, s) for w in ("on", "oracle") for s in (3, 4, 5, 6)
    ]
    assert all(r["status"] == "ok" and len(r["parts"]) == 6 for r in records)
    report = tmp_path / "r.json"
    assert main(["run", str(TASK), "--seed", "5", "--report", str(report)]) == 1  # misses
    capsys.readouterr()
    ran = {p["part"]: p for p in json.loads(report.read_text())["placements"]}
    (cell,) = [r for r in records if r["way"] == "on" and r["seed"] == 5]
    for p in cell["parts"]:
        assert p["position_error"] * 1e3 == pytest.approx(
            ran[p["part"]]["position_error_mm"], abs=SAME
        )
        assert p["met"] == ran[p["part"]]["met"]
    # the oracle plans with the truth: every part of these cells within tolerance
    assert all(p["met"] for r in records if r["way"] == "oracle" for p in r["parts"])


def test_the_report_and_the_figures(twin, tmp_path, capsys) -> None:
    path = tmp_path / "twin.json"
    path.write_text(json.dumps(twin))
    assert main(["plot", "--twin", str(path), "-o", str(tmp_path / "f")]) == 0
    assert (tmp_path / "f" / "twin_yield.png").stat().st_size > 10_000


def test_a_cell_that_fails_is_counted_with_its_reason(tmp_path) -> None:
    record = run_cell(CellRun(str(tmp_path / "missing.yaml"), "on", 0))
    assert record.status == "error" and "missing.yaml" in record.reason
    bad = tmp_path / "far.yaml"
    bad.write_text(
        f"task: far\ncell: {ROOT / 'cells' / 'scara_assembly.yaml'}\ntool: vacuum\n"
        "steps:\n  - movej: {to: a1, offset: [0, 0, 1500]}\n"
    )
    record = run_cell(CellRun(str(bad), "on", 0))
    assert record.status == "check failed" and "a1" in record.reason


def test_the_interval_is_wilsons() -> None:
    low, high = wilson(199, 200)
    assert (round(low, 2), round(high, 2)) == (97.22, 99.91)  # as R binom.confint, wilson
    assert wilson(0, 6)[0] == 0.0 and wilson(6, 6)[1] == 100.0


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--cells", "0"], "--cells is at least 1"),
        (["--workers", "0"], "--workers is at least 1"),
        (["--json", "/nonexistent/dir/t.json"], "cannot write there"),
    ],
)
def test_bad_input_is_refused_before_anything_runs(extra, message, capsys) -> None:
    assert main(["twin", str(TASK), *extra]) == 2
    assert message in capsys.readouterr().err


def test_a_task_that_does_not_parse_is_refused_with_its_place(tmp_path, capsys) -> None:
    bad = tmp_path / "t.yaml"
    bad.write_text("task: t\nsteps: [\n")
    assert main(["twin", str(bad)]) == 2
    assert f"{bad}:" in capsys.readouterr().err


def test_the_cells_run_on_a_schedulers_workers(tmp_path, capsys) -> None:
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=":0") as cluster:
        out = tmp_path / "t.json"
        argv = ["twin", str(TASK), "--cells", "2", "--scheduler", cluster.scheduler_address]
        assert main([*argv, "--json", str(out)]) == 0
        assert len(cluster.workers) == 1  # the cluster is the caller's: left running
    printed = capsys.readouterr().out
    assert cluster.scheduler_address in printed
    assert [r["status"] for r in json.loads(out.read_text())["records"]] == ["ok", "ok"]
