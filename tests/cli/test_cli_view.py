"""`robline view` on the command line: the page written, and bad input refused with one line
and nothing written."""

from __future__ import annotations

import pytest
from helpers.stages import cell_spec

from robline.cell.db import CellDatabase
from robline.cli import main


@pytest.fixture
def db(tmp_path):
    path = tmp_path / "c.db"
    CellDatabase.create(path, cell_spec("scara_assembly").spec).close()
    return path


def test_the_cell_at_rest(db, tmp_path, capsys) -> None:
    out = tmp_path / "v.html"
    assert main(["view", "--db", str(db), "--frames", "world", "a1", "-o", str(out)]) == 0
    assert "no motion" in capsys.readouterr().out
    assert out.stat().st_size > 500_000  # three.js inline


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--magnify", "0"], "--magnify is a factor"),
        (["--fps", "nan"], "--fps is in"),
        (["--frames", "nowhere"], "no frame 'nowhere'"),
        (["--run", "tasks/tour.yaml", "--report", "r.json"], "--run records its own"),
        (["--revision", "99"], "revision"),
        (["--trajectory", "nowhere.csv"], "--trajectory nowhere.csv: no such file"),
        (["--report", "nowhere.json"], "--report nowhere.json: no such file"),
    ],
)
def test_bad_input_is_refused_and_writes_nothing(db, tmp_path, capsys, extra, message) -> None:
    out = tmp_path / "v.html"
    assert main(["view", "--db", str(db), *extra, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_run_needs_a_database(tmp_path, capsys) -> None:
    out = tmp_path / "v.html"
    assert main(["view", "--run", "tasks/tour.yaml", "-o", str(out)]) == 2
    assert "--run needs --db" in capsys.readouterr().err
    assert (
        main(["view", "--db", str(tmp_path / "c.db"), "-o", str(tmp_path / "no" / "v.html")]) == 2
    )
    assert "no such folder" in capsys.readouterr().err


def test_run_then_view_keeps_the_runs_files(tmp_path, capsys) -> None:
    out, db = tmp_path / "tour.html", tmp_path / "tour.db"
    # the tour's manual pick misses its hole: the run's exit status, the page written anyway
    assert main(["view", "--db", str(db), "--run", "tasks/tour.yaml", "-o", str(out)]) == 1
    printed = capsys.readouterr().out
    assert "robline run tasks/tour.yaml" in printed and "s of motion" in printed
    for name in ("tour.html", "tour.json", "tour.csv", "tour.csv.json"):
        assert (tmp_path / name).is_file(), name
