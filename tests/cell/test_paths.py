"""References stay inside the project: a task's cell or database, a cell's URDF, mesh and
virtual cell; a file that is not a cell or task is refused without its content quoted."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from robline.cell.loader import load_cell_file
from robline.cell.paths import ALLOW_ENV, confined, project_root
from robline.errors import CellFileError, TaskFileError
from robline.task import parse_task_text

CELLS = Path(__file__).resolve().parents[2] / "cells"
SECRET = "operator:x:0:0:s3cr3t-hash:/home/op:/bin/sh\n"


@pytest.fixture
def project(tmp_path: Path, monkeypatch) -> Path:
    """A project (its cells/ with the SCARA cell and URDF, tasks/) and a secret beside it."""
    monkeypatch.delenv(ALLOW_ENV, raising=False)
    root = tmp_path / "proj"
    shutil.copytree(CELLS / "scara", root / "cells" / "scara")
    shutil.copy(CELLS / "scara_assembly.yaml", root / "cells")
    (root / "tasks").mkdir()
    (tmp_path / "passwd").write_text(SECRET)
    return root


def task(cell: str) -> str:
    return f"task: t\ncell: {cell}\ntool: vacuum\nsteps: [home]\n"


def test_the_project_is_the_folder_holding_cells(project: Path) -> None:
    assert project_root(project / "tasks") == project.resolve()
    assert project_root(project / "cells" / "scara") == project.resolve()
    assert project_root(project.parent) == project.parent.resolve()  # no cells/ above: itself


def test_a_task_may_name_a_cell_in_its_project(project: Path) -> None:
    script = parse_task_text(task("../cells/scara_assembly.yaml"), "t.yaml", project / "tasks")
    assert Path(script.cell).resolve() == (project / "cells" / "scara_assembly.yaml").resolve()


@pytest.mark.parametrize("ref", ["../../passwd", "/etc/passwd", "PASSWD_ABS"])
def test_a_task_naming_a_file_outside_is_refused_unread(project: Path, ref: str) -> None:
    ref = str(project.parent / "passwd") if ref == "PASSWD_ABS" else ref
    with pytest.raises(TaskFileError) as info:
        parse_task_text(task(ref), "t.yaml", project / "tasks")
    text = str(info.value)
    assert "t.yaml:2:7: the cell file" in text and "lies outside the project" in text
    assert "s3cr3t" not in text and "operator" not in text and ALLOW_ENV in text


def test_a_link_out_of_the_project_is_refused(project: Path) -> None:
    (project / "tasks" / "cell.yaml").symlink_to(project.parent / "passwd")
    with pytest.raises(TaskFileError, match="lies outside the project"):
        parse_task_text(task("cell.yaml"), "t.yaml", project / "tasks")


def test_the_setting_allows_another_folder(project: Path, monkeypatch) -> None:
    elsewhere = project.parent / "elsewhere"
    shutil.copytree(project / "cells", elsewhere)
    ref = str(elsewhere / "scara_assembly.yaml")
    with pytest.raises(TaskFileError, match="lies outside the project"):
        parse_task_text(task(ref), "t.yaml", project / "tasks")
    monkeypatch.setenv(ALLOW_ENV, str(elsewhere))
    assert parse_task_text(task(ref), "t.yaml", project / "tasks").cell == ref


@pytest.mark.parametrize(
    "old, new",
    [
        ("urdf: scara/scara.urdf", "urdf: ../../passwd"),
        ("urdf: scara/scara.urdf", "urdf: /etc/hostname"),
    ],
)
def test_a_cell_naming_a_urdf_outside_is_refused(project: Path, old: str, new: str) -> None:
    path = project / "cells" / "scara_assembly.yaml"
    path.write_text(path.read_text().replace(old, new))
    with pytest.raises(CellFileError, match=r"the URDF .* lies outside the project") as info:
        load_cell_file(path)
    assert "s3cr3t" not in str(info.value)


def test_a_mesh_and_a_virtual_cell_outside_are_refused(project: Path) -> None:
    _, why = confined("../../passwd", project / "cells", "the mesh")
    assert why is not None and why.startswith("the mesh lies outside the project")
    path = project / "cells" / "export.yaml"
    text = (project / "cells" / "scara_assembly.yaml").read_text()
    head = text.split("simulation:")[0]
    path.write_text(head + "virtual_cell: ../../passwd\n")
    with pytest.raises(CellFileError, match=r"virtual_cell .\.\./\.\./passwd. lies outside"):
        load_cell_file(path)


def test_a_file_that_is_not_a_cell_is_refused_without_its_content(tmp_path: Path) -> None:
    p = tmp_path / "passwd"
    p.write_text(SECRET * 3)
    with pytest.raises(CellFileError, match="this is not a cell file") as info:
        load_cell_file(p)
    assert "s3cr3t" not in str(info.value) and "operator" not in str(info.value)
    with pytest.raises(TaskFileError, match="this is not a task file") as tinfo:
        parse_task_text(SECRET, "t.yaml", tmp_path)
    assert "s3cr3t" not in str(tinfo.value)
