"""Real runs of the shipped jobs, recorded once per session (report, trajectory, the
calibrated database) for the viewer's tests, and their pages."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import pytest

from robline.cell.paths import ALLOW_ENV
from robline.cli import main

ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Recorded:
    """A `robline run` of a shipped task: its database, report and trajectory, and the
    page `robline view` wrote of them."""

    db: Path
    report: Path
    trajectory: Path
    page: Path


def _record(folder: Path, task: str) -> Recorded:
    db, report, trajectory, page = (
        folder / "cell.db",
        folder / "run.json",
        folder / "run.csv",
        folder / "view.html",
    )
    allowed = os.pathsep.join(str(ROOT / d) for d in ("cells", "tasks"))
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(ALLOW_ENV, allowed)
        argv = ["run", str(ROOT / "tasks" / task), "--db", str(db), "--report", str(report)]
        status = main([*argv, "--trajectory", str(trajectory)])
        assert status == 0, f"robline run {task} exited {status}"
        argv = ["view", "--db", str(db), "--report", str(report), "--trajectory"]
        assert main([*argv, str(trajectory), "-o", str(page)]) == 0
    return Recorded(db, report, trajectory, page)


@pytest.fixture(scope="session")
def scara_run(tmp_path_factory: pytest.TempPathFactory) -> Recorded:
    """The calibrated SCARA job (tasks/assembly.yaml), run and viewed."""
    return _record(tmp_path_factory.mktemp("scara"), "assembly.yaml")


@pytest.fixture(scope="session")
def ur5_run(tmp_path_factory: pytest.TempPathFactory) -> Recorded:
    """The calibrated UR5 job (tasks/ur5_assembly.yaml), run and viewed."""
    return _record(tmp_path_factory.mktemp("ur5"), "ur5_assembly.yaml")
