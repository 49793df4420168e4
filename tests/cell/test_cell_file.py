"""A cell file's simulation section stays in the file: the loader hands it out apart, the
database records only which file's virtual cell it runs on, an export names that file."""

from __future__ import annotations

import json
import re
import shutil
import sqlite3
from pathlib import Path
from typing import Any

import pytest

from robline.cell import dbschema as ds
from robline.cell.db import CellDatabase
from robline.cell.export import export_cell
from robline.cell.loader import load_cell, load_cell_file
from robline.errors import CellFileError

ROOT = Path(__file__).resolve().parents[2]
SCARA = ROOT / "cells" / "scara_assembly.yaml"
#: a section whose values appear nowhere else (file units; what a database must not hold)
MARKED = {
    "seed": 918273645,
    "robot": {"link_length_sigma": "0.123456789 mm", "joint_offset_sigma": 0.0987654321},
    "parts": {"xy_max": 1.87654321, "chip1": {"xyz": [0.3141592, -0.2718281, 0]}},
    "tablet": {"accuracy": "0.00777 in"},
}


def dump(path: Path) -> str:
    """Every table of a database file, as SQL text."""
    conn = sqlite3.connect(path)
    try:
        return "\n".join(conn.iterdump())
    finally:
        conn.close()


def leaves(section: Any, path: str = "") -> list[tuple[str, Any]]:
    """(key, value) of every leaf of a nested section."""
    if isinstance(section, dict):
        return [leaf for k, v in section.items() for leaf in leaves(v, k)]
    if isinstance(section, list):
        return [leaf for v in section for leaf in leaves(v, path)]
    return [(path, section)]


def cell_copy(tmp_path: Path, simulation: dict[str, Any] | None) -> Path:
    """The SCARA cell copied into tmp_path/cells, its simulation section replaced (None:
    removed)."""
    shutil.copytree(ROOT / "cells", tmp_path / "cells")
    path = tmp_path / "cells" / "scara_assembly.yaml"
    text = path.read_text()
    text = text[: text.index("\nsimulation:")] + "\n"
    if simulation is not None:
        text += "simulation: " + json.dumps(simulation) + "\n"
    path.write_text(text)
    return path


def test_the_loader_hands_the_section_out_apart() -> None:
    cell = load_cell_file(SCARA)
    assert not hasattr(cell.spec, "simulation")
    assert cell.simulation["seed"] == 0 and cell.simulation["parts"]["xy_max"] == 2.0
    assert cell.path == cell.virtual_cell == SCARA.resolve() and not cell.names_virtual_cell
    assert load_cell(SCARA).frames.keys() == cell.spec.frames.keys()


def test_a_fresh_database_holds_no_trace_of_the_section(tmp_path: Path) -> None:
    path = cell_copy(tmp_path, MARKED)
    cell = load_cell_file(path)
    assert cell.simulation == MARKED
    with CellDatabase.create(tmp_path / "a.db", cell.spec, virtual_cell=cell.virtual_cell):
        pass
    text = dump(tmp_path / "a.db")
    assert "'simulation'" not in text and "simulation" not in text
    for key, value in leaves(MARKED):  # as a key: the robot's pose_accuracy is the cell's
        assert re.search(rf"\b{key}\b", text) is None, key
        if len(str(value)) > 5:  # the marked values (not the zeros)
            assert str(value) not in text, (key, value)
    for si in ("1.23456789e-07", "0.00187654321", "0.000123456789"):  # nor in SI
        assert si not in text
    # the shipped cell: none of its section's own keys either
    with CellDatabase.create(tmp_path / "b.db", load_cell(SCARA)) as db:
        assert db.virtual_cell() == SCARA.resolve()
    text = dump(tmp_path / "b.db")
    names = {"seed", "robot", "tools", "parts", "camera", "tablet", "vacuum", "ideal"}
    for key, _ in leaves(load_cell_file(SCARA).simulation):
        if key not in names:  # words the cell itself uses (a tool is named camera)
            assert re.search(rf"\b{key}\b", text) is None, key
    assert "0.001 in" not in text and "0.01 in" not in text


def test_a_schema_2_database_is_migrated_on_open(tmp_path: Path) -> None:
    path = tmp_path / "old.db"
    CellDatabase.create(path, load_cell(SCARA)).close()
    conn = sqlite3.connect(path, isolation_level=None)  # make it a version-2 file
    conn.execute("DELETE FROM meta WHERE key = 'virtual_cell'")
    conn.execute("INSERT INTO meta VALUES ('simulation', ?)", (json.dumps(MARKED),))
    conn.execute("UPDATE meta SET value = '2' WHERE key = 'schema_version'")
    conn.execute("PRAGMA user_version=2")
    conn.close()
    with CellDatabase.open(path) as db:
        assert db.virtual_cell() == SCARA.resolve()  # the file it was made from
        assert db.head() == 1
    text = dump(path)
    assert "simulation" not in text and "918273645" not in text
    conn = sqlite3.connect(path)
    assert conn.execute("PRAGMA user_version").fetchone()[0] == ds.SCHEMA_VERSION == 3
    conn.close()


def test_a_migrated_database_whose_file_is_gone_records_none(tmp_path: Path) -> None:
    copy = cell_copy(tmp_path, None)
    path = tmp_path / "old.db"
    CellDatabase.create(path, load_cell(copy)).close()
    conn = sqlite3.connect(path, isolation_level=None)
    conn.execute("DELETE FROM meta WHERE key = 'virtual_cell'")
    conn.execute("INSERT INTO meta VALUES ('simulation', '{}')")
    conn.execute("PRAGMA user_version=2")
    conn.close()
    copy.unlink()
    with CellDatabase.open(path) as db:
        assert db.virtual_cell() is None


def test_an_export_names_the_virtual_cell_instead_of_a_section(tmp_path: Path) -> None:
    with CellDatabase.create(tmp_path / "a.db", load_cell(SCARA)) as db:
        out = tmp_path / "sub" / "exported.yaml"
        out.parent.mkdir()
        text = export_cell(db.spec(), out.parent, db.virtual_cell())
    assert "simulation" not in text.split("\ncell:", 1)[1]
    out.write_text(text)
    again = load_cell_file(out)
    assert again.simulation == {} and again.names_virtual_cell
    assert again.virtual_cell == SCARA.resolve()
    with CellDatabase.create(tmp_path / "b.db", again.spec, virtual_cell=again.virtual_cell) as b:
        assert b.virtual_cell() == SCARA.resolve()
    # without a virtual cell to name: neither key
    assert "virtual_cell" not in export_cell(load_cell(SCARA), tmp_path)


def _with_key(tmp_path: Path, name: str, line: str, simulation: bool = False) -> Path:
    """A copy of the SCARA cell at tmp_path/name (its urdf made absolute), with `line`
    added at the top and its simulation section kept only if `simulation`."""
    text = SCARA.read_text().replace("urdf: scara/", f"urdf: {ROOT}/cells/scara/", 1)
    if not simulation:
        text = text[: text.index("\nsimulation:")] + "\n"
    path = tmp_path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(line + "\n" + text)
    return path


def test_virtual_cell_is_a_path_relative_to_the_file_and_chains_are_followed(
    tmp_path: Path,
) -> None:
    (tmp_path / "cells").mkdir()  # a project (robline.cell.paths): b may name ../a
    a = _with_key(tmp_path, "a/a.yaml", f"virtual_cell: {SCARA}")
    b = _with_key(tmp_path, "b/b.yaml", "virtual_cell: ../a/a.yaml")
    assert load_cell_file(a).virtual_cell == SCARA.resolve()
    assert load_cell_file(b).virtual_cell == SCARA.resolve()  # b -> a -> the shipped file


@pytest.mark.parametrize(
    "line, simulation, words",
    [
        ("virtual_cell: nowhere.yaml", False, "no cell file"),
        ("virtual_cell: 3", False, "path of a cell file"),
        ("virtual_cell: self.yaml", False, "name each other"),
        (f"virtual_cell: {SCARA}", True, "not both"),
    ],
)
def test_a_bad_virtual_cell_is_located(tmp_path: Path, line: str, simulation: bool, words: str):
    path = _with_key(tmp_path, "self.yaml", line, simulation)
    with pytest.raises(CellFileError, match=words) as err:
        load_cell_file(path)
    assert str(err.value).startswith(f"{path}:1:"), str(err.value)


def test_a_loop_of_exports_is_an_error(tmp_path: Path) -> None:
    _with_key(tmp_path, "a.yaml", "virtual_cell: b.yaml")
    b = _with_key(tmp_path, "b.yaml", "virtual_cell: a.yaml")
    with pytest.raises(CellFileError, match="name each other") as err:
        load_cell_file(b)
    assert "a.yaml -> " in str(err.value) and str(err.value).startswith(f"{b}:1:")
