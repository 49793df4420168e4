"""Cell files: known answers for a valid file, and one clear error for every malformed one."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest

from robline.cell.export import export_cell
from robline.cell.loader import load_cell, parse_cell_text
from robline.errors import CellFileError

CELLS = Path(__file__).resolve().parents[2] / "cells"
POSE_TOL = 1e-12  #: [m] / rotation-matrix entries, after mm/deg -> SI conversion

VALID = """\
cell: tiny
robot:
  model: ur5
  flange: tool0
  base: {xyz: [0, 0, 100]}
  repeatability: 0.03
  joints:
    shoulder_pan_joint: {position: [-180, 180], velocity: 90, acceleration: 300, jerk: 3000}
    shoulder_lift_joint: {velocity: 90, acceleration: 300, jerk: 3000}
tools:
  cam:
    kind: camera
    tcf: {xyz: [1, 2, 150], rpy: [0, 0, 90]}
    image: {width: 300, height: 240}
    pixel_size: [0.05, 0.05]
frames:
  board: {kind: region, xyz: [400, 0, 0], rpy: [0, 0, 30], size: [200, 150]}
  ref: {kind: reference, parent: board, xyz: ["1 in", 0, 0]}
  hole: {kind: target, parent: ref, xyz: [10, 0, 0], part: peg, tolerance: {position: 0.05, orientation: 0.2}}
parts:
  peg:
    parent: ref
    shape: {cylinder: {radius: 5, height: 20}}
    targets: {peg_top: {xyz: [0, 0, 20]}}
"""


def error_of(text: str) -> CellFileError:
    with pytest.raises(CellFileError) as info:
        parse_cell_text(text, "cell.yaml", CELLS)
    return info.value


def replaced(old: str, new: str) -> str:
    assert old in VALID, old
    return VALID.replace(old, new, 1)


def test_valid_file_converts_units_and_orders_parents_first() -> None:
    spec = parse_cell_text(VALID, "cell.yaml", CELLS)
    assert spec.robot.home == {} and spec.robot.pose_accuracy is None  # neither is required
    assert spec.frames["base"].T[2, 3] == pytest.approx(0.1, abs=POSE_TOL)
    assert spec.frames["ref"].T[0, 3] == pytest.approx(0.0254, abs=POSE_TOL)
    board = spec.frames["board"].T
    assert board[:3, :3] == pytest.approx(
        np.array(
            [[math.cos(math.radians(30)), -0.5, 0], [0.5, math.cos(math.radians(30)), 0], [0, 0, 1]]
        ),
        abs=POSE_TOL,
    )
    assert spec.robot.joints[0].lower == pytest.approx(-math.pi)
    assert spec.robot.joints[1].lower is None  # taken from the URDF later
    assert spec.robot.repeatability == pytest.approx(3e-5)
    assert spec.tools["cam"].params == {"image_size": [300, 240], "pixel_size": [5e-5, 5e-5]}
    assert spec.frames["hole"].attrs["tolerance"]["orientation"] == pytest.approx(math.radians(0.2))
    order = list(spec.frames)
    for name, f in spec.frames.items():
        if f.parent in spec.frames:
            assert order.index(f.parent) < order.index(name)
    assert spec.frames["peg_top"].parent == "peg" and spec.frames["cam"].parent == "flange"


@pytest.mark.parametrize("cell", sorted(CELLS.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_cells_load_and_export_is_a_fixed_point(cell: Path, tmp_path: Path) -> None:
    spec = load_cell(cell)
    text = export_cell(spec, tmp_path)
    out = tmp_path / "exported.yaml"
    out.write_text(text)
    again = load_cell(out)
    assert export_cell(again, tmp_path) == text
    assert list(again.frames) == list(spec.frames)
    for name, f in spec.frames.items():
        assert np.abs(again.frames[name].T - f.T).max() <= POSE_TOL
        assert again.frames[name].attrs.keys() == f.attrs.keys()
    assert again.tools == spec.tools
    assert dataclasses.replace(again.robot, urdf=None) == dataclasses.replace(spec.robot, urdf=None)
    if spec.robot.urdf:  # rewritten relative to the exported file, the same file
        assert (Path(again.base_dir) / again.robot.urdf).resolve() == (
            Path(spec.base_dir) / spec.robot.urdf
        ).resolve()


# (what is wrong, old text, new text, where the error must point (a unique part of the
# new text), a phrase of the message)
MALFORMED = [
    (
        "unknown key",
        "  base: {xyz: [0, 0, 100]}",
        "  base: {xyz: [0, 0, 100]}\n  bogus: 3",
        "bogus",
        "unknown key 'bogus' in robot",
    ),
    ("misspelt key", "    image: {width", "    imgae: {width", "imgae", "did you mean 'image'"),
    ("wrong type", "repeatability: 0.03", "repeatability: [0.03]", "[0.03]", "repeatability"),
    (
        "boolean from yes",
        "kind: reference, parent: board",
        "kind: yes, parent: board",
        "yes,",
        "boolean",
    ),
    ("missing parent", "parent: board, xyz", "parent: bored, xyz", "bored", "did you mean 'board'"),
    (
        "duplicate name",
        "  ref: {kind: reference",
        "  peg: {kind: reference",
        "peg:\n",
        "duplicate name 'peg' (first used at line 18",
    ),
    (
        "duplicate yaml key",
        "  ref: {kind: reference",
        "  board: {kind: reference",
        "board: {kind: reference",
        "duplicate key 'board'",
    ),
    (
        "non-orthonormal rotation",
        "rpy: [0, 0, 30]",
        "rotation: [[1, 0, 0], [0, 2, 0], [0, 0, 1]]",
        "[[1, 0",
        "not orthonormal",
    ),
    ("unit of the wrong kind", '"1 in"', '"1 deg"', '"1 deg"', "'deg' is a unit of angle"),
    ("unknown unit", '"1 in"', '"1 kg"', '"1 kg"', "unknown unit 'kg'"),
    ("implausible magnitude", "repeatability: 0.03", "repeatability: 30", "30\n", "not plausible"),
    (
        "metres for millimetres",
        "pixel_size: [0.05, 0.05]",
        "pixel_size: [5, 5]",
        "5, 5]",
        "not plausible",
    ),
    (
        "python tag",
        "size: [200, 150]}",
        "size: !!python/object/apply:os.system [ls]}",
        "!!python",
        "unsupported YAML tag",
    ),
    (
        "unknown joint",
        "shoulder_lift_joint:",
        "shoulder_lift:",
        "shoulder_lift:",
        "not a movable joint",
    ),
    ("unknown flange", "flange: tool0", "flange: tool9", "tool9", "not a frame of the robot model"),
    ("target names a missing part", "part: peg,", "part: pig,", "pig", "not a part"),
    (
        "wrong position limits",
        "position: [-180, 180]",
        "position: [180, -180]",
        "[180, -180]",
        "lower < upper",
    ),
    ("unknown tool kind", "kind: camera", "kind: laser", "laser", "must be one of"),
    (
        "home outside the limits",
        "  repeatability: 0.03",
        "  repeatability: 0.03\n  home: {shoulder_pan_joint: 190, shoulder_lift_joint: 0}",
        "190,",
        "outside the joint's limits [-180, 180] deg",
    ),
    (
        "home of a joint that is not actuated",
        "  repeatability: 0.03",
        "  repeatability: 0.03\n  home: {shoulder_pan_joint: 0, elbow_joint: 0}",
        "elbow_joint: 0}",
        "'elbow_joint' is not an actuated joint",
    ),
    (
        "home missing a joint",
        "  repeatability: 0.03",
        "  repeatability: 0.03\n  home: {shoulder_pan_joint: 0}",
        "{shoulder_pan_joint: 0}",
        "missing: shoulder_lift_joint",
    ),
    (
        "pose accuracy in metres",
        "  repeatability: 0.03",
        "  repeatability: 0.03\n  pose_accuracy: 0.0001",
        "0.0001",
        "not plausible",
    ),
]


def position_of(text: str, at: str) -> tuple[int, int]:
    """1-based line and column where the unique substring `at` starts."""
    assert text.count(at) == 1, at
    before = text[: text.index(at)]
    return before.count("\n") + 1, len(before) - (before.rfind("\n") + 1) + 1


@pytest.mark.parametrize("case", MALFORMED, ids=[c[0] for c in MALFORMED])
def test_malformed_file_gives_one_located_error(case) -> None:
    _, old, new, at, phrase = case
    text = replaced(old, new)
    err = error_of(text)
    assert (err.mark.line, err.mark.col) == position_of(text, at), str(err)
    assert re.match(r"^cell\.yaml:\d+:\d+: \S", str(err)) and "\n" not in str(err)
    assert phrase in err.message


def test_broken_yaml_syntax_is_located() -> None:
    err = error_of(replaced("  board: {kind", "  board: [kind"))
    assert err.mark.line > 1 and "\n" not in str(err) and "expected" in err.message


def test_cycle_in_frame_tree_is_named() -> None:
    text = replaced("  board: {kind: region, xyz", "  board: {kind: region, parent: ref, xyz")
    err = error_of(text)
    assert "cycle" in err.message and "board" in err.message and "ref" in err.message


def test_tool_frames_only_under_the_flange() -> None:
    err = error_of(
        replaced("  ref: {kind: reference, parent: board", "  ref: {kind: reference, parent: cam")
    )
    assert "flange" in err.message


def test_missing_urdf_file_names_it(tmp_path: Path) -> None:
    err = error_of(replaced("model: ur5", "urdf: nowhere/robot.urdf"))
    assert "nowhere/robot.urdf" in err.message and err.mark.line == 3


# ------------------------------------------------------------------ mesh shapes
MESH_PEG = ("    shape: {cylinder: {radius: 5, height: 20}}", "    shape: {mesh: peg.stl}")


def mesh_cell() -> str:
    """VALID with the part `peg` as the mesh file peg.stl (beside the cell file)."""
    return replaced(*MESH_PEG)


def mesh_error(tmp_path: Path, content: bytes | None = None) -> CellFileError:
    if content is not None:
        (tmp_path / "peg.stl").write_bytes(content)
    text = mesh_cell()
    with pytest.raises(CellFileError) as info:
        parse_cell_text(text, "cell.yaml", tmp_path)
    err = info.value
    assert (err.mark.line, err.mark.col) == position_of(text, "peg.stl}"), str(err)
    assert re.match(r"^cell\.yaml:\d+:\d+: \S", str(err)) and "\n" not in str(err)
    return err


def test_a_mesh_in_millimetres_loads(tmp_path: Path) -> None:
    import trimesh

    trimesh.creation.box(bounds=[[-5, -5, 0], [5, 5, 20]]).export(tmp_path / "peg.stl")
    spec = parse_cell_text(mesh_cell(), "cell.yaml", tmp_path)
    assert spec.frames["peg"].attrs["shape"] == {"mesh": "peg.stl"}


@pytest.mark.parametrize(
    "content, phrase",
    [
        (b"", "0 vertices and 0 triangles"),
        (b"hello, not a mesh\n", "0 vertices and 0 triangles"),
        (b"\0" * 80 + b"\0\0\0\0", "0 vertices and 0 triangles"),  # a binary STL of no triangles
    ],
    ids=["empty", "garbage", "no triangles"],
)
def test_an_empty_or_unreadable_mesh_is_located(
    tmp_path: Path, content: bytes, phrase: str
) -> None:
    err = mesh_error(tmp_path, content)
    assert "peg.stl" in err.message and phrase in err.message and "expected a solid" in err.message


def test_a_mesh_trimesh_cannot_read_is_located(tmp_path: Path) -> None:
    (tmp_path / "peg.xyz").write_text("solid\n")
    text = replaced(MESH_PEG[0], "    shape: {mesh: peg.xyz}")
    with pytest.raises(CellFileError) as info:
        parse_cell_text(text, "cell.yaml", tmp_path)
    assert (info.value.mark.line, info.value.mark.col) == position_of(text, "peg.xyz}")
    assert "cannot read mesh peg.xyz" in info.value.message


def test_a_mesh_in_metres_is_not_plausible(tmp_path: Path) -> None:
    import trimesh

    trimesh.creation.box(bounds=[[-0.005, -0.005, 0], [0.005, 0.005, 0.02]]).export(
        tmp_path / "peg.stl"
    )
    err = mesh_error(tmp_path)
    assert "not plausible" in err.message and "read in mm" in err.message


def test_a_missing_mesh_is_located(tmp_path: Path) -> None:
    assert "mesh file not found: peg.stl" in mesh_error(tmp_path).message


# ------------------------------------------------------------------ device frames
DEVICE_REF = (
    '  ref: {kind: reference, parent: board, xyz: ["1 in", 0, 0]}',
    '  ref: {kind: reference, parent: board, xyz: ["1 in", 0, 0], device: tablet}',
)


def test_a_reference_frame_may_carry_the_tablet_device(tmp_path: Path) -> None:
    spec = parse_cell_text(replaced(*DEVICE_REF), "cell.yaml", CELLS)
    assert spec.frames["ref"].attrs == {"device": "tablet"}
    assert "device" not in spec.frames["board"].attrs
    again = parse_cell_text(export_cell(spec, CELLS), "exported.yaml", CELLS)
    assert again.frames["ref"].attrs == {"device": "tablet"}
    shipped = load_cell(CELLS / "scara_assembly.yaml")
    assert [n for n, f in shipped.frames.items() if "device" in f.attrs] == ["tablet_ref"]


@pytest.mark.parametrize(
    "old, new, at, phrase",
    [
        (
            *DEVICE_REF[:1],
            DEVICE_REF[1].replace("device: tablet", "device: tablte"),
            "tablte",
            "device must be one of tablet, found 'tablte' (did you mean 'tablet'?)",
        ),
        (
            *DEVICE_REF[:1],
            DEVICE_REF[1].replace("device: tablet", "device: [tablet]"),
            "[tablet]",
            "device must be a non-empty string",
        ),
        (
            "kind: target, parent: ref, xyz: [10, 0, 0],",
            "kind: target, parent: ref, xyz: [10, 0, 0], device: tablet,",
            "device",
            "unknown key 'device' in frame 'hole' (kind target)",
        ),
        (
            "  board: {kind: region, xyz: [400, 0, 0], rpy: [0, 0, 30], size: [200, 150]}",
            (
                "  board: {kind: region, xyz: [400, 0, 0], rpy: [0, 0, 30], size: [200, 150]}\n"
                "  d1: {kind: reference, parent: board, device: tablet}\n"
                "  d2: {kind: reference, parent: board, device: tablet}"
            ),
            "tablet}\n  ref",
            "frame 'd1' is already the tablet frame",
        ),
    ],
    ids=["misspelt", "not a string", "not a reference", "two tablets"],
)
def test_a_bad_device_is_located(old: str, new: str, at: str, phrase: str) -> None:
    text = replaced(old, new)
    err = error_of(text)
    assert (err.mark.line, err.mark.col) == position_of(text, at), str(err)
    assert phrase in err.message, err.message
