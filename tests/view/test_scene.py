"""The scene of a cell database: every link, tool, fixture and part drawn where the robot
model and the database put them, and what calibration changed, magnified as stated."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from helpers.stages import cell_spec

from robline.cell.db import CellDatabase
from robline.geometry.se3 import rot_z, trans
from robline.view.scene import build_scene

TOL = 1e-9  #: [m] poses computed two ways agree to this


@pytest.fixture(params=["scara_assembly", "ur5_assembly", "panda_assembly"])
def db(request, tmp_path) -> CellDatabase:
    return CellDatabase.create(tmp_path / "cell.db", cell_spec(request.param).spec)


def _world(scene, parent: str, T: np.ndarray, q: np.ndarray) -> np.ndarray:
    """A scene pose in world, the robot at joints q."""
    if parent == "world":
        return T
    kind, _, name = parent.partition(":")
    assert kind == "joint", parent
    model = scene.robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    return scene.T_world_m @ data.oMi[int(name)].homogeneous @ T


def test_every_body_is_drawn_where_the_model_puts_it(db: CellDatabase) -> None:
    scene = build_scene(db)
    spec = db.spec()
    names = {v.name for v in scene.visuals}
    for tool in spec.tools:
        assert any(n.startswith(f"tool {tool} ") for n in names)
    for name, f in spec.frames.items():
        if f.kind in ("fixture", "part") and "shape" in f.attrs:
            assert f"{f.kind} {name}" in names
    links = [v for v in scene.visuals if v.kind == "link"]
    assert len(links) >= 4 and all(v.parent.startswith("joint:") for v in links)
    assert not scene.corrections  # nothing calibrated yet
    # a TCF hangs from the flange's joint: drawn in world as FK puts it, at any joints
    rng = np.random.default_rng(5)
    q = scene.robot.random_configuration(rng)
    marks = {f.name: f for f in scene.frames}
    for tool in spec.tools:
        m = marks[tool]
        T_w_tcf = scene.T_world_m @ scene.robot.fk(q) @ db.resolve("flange", tool)
        np.testing.assert_allclose(_world(scene, m.parent, m.T, q), T_w_tcf, atol=TOL)
    # a fixed frame is in world where the database resolves it
    for name in ("a1", "hole1", "cal_dot"):
        if name in marks:
            np.testing.assert_allclose(marks[name].T, db.resolve("world", name), atol=TOL)
    for part, T in scene.parts.items():
        np.testing.assert_allclose(T, db.resolve("world", part), atol=TOL)


def test_a_correction_is_drawn_nominal_and_magnified(tmp_path) -> None:
    db = CellDatabase.create(tmp_path / "cell.db", cell_spec("scara_assembly").spec)
    old = db.frame("chip1").T
    moved = np.asarray(old) @ trans(0.001, -0.0005, 0.0)
    db.set_frame("chip1", moved, "a delivered part off by (1, -0.5) mm")
    turned = np.asarray(db.frame("vacuum").T).copy()
    turned[:3, :3] = turned[:3, :3] @ rot_z(math.radians(0.2))
    db.set_frame("vacuum", turned, "the cup turned 0.2 deg")
    k = 20.0
    scene = build_scene(db, magnify=k)
    by = {c.name: c for c in scene.corrections}
    assert set(by) == {"chip1", "vacuum"}
    c = by["chip1"]
    assert c.parent == "world" and c.revision == 2
    assert c.shift == pytest.approx(math.hypot(0.001, 0.0005), abs=1e-12)
    assert c.turn == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(c.T_nominal, db.resolve("world", "p_ref") @ old, atol=TOL)
    np.testing.assert_allclose(c.T_corrected, db.resolve("world", "chip1"), atol=TOL)
    # the drawn offset is k times the true one, in the part's own axes
    d = np.linalg.inv(c.T_nominal) @ c.T_shown
    np.testing.assert_allclose(d[:3, 3], [k * 0.001, -k * 0.0005, 0.0], atol=1e-9)
    v = by["vacuum"]
    assert v.parent.startswith("joint:") and v.turn == pytest.approx(math.radians(0.2))
    d = np.linalg.inv(v.T_nominal) @ v.T_shown
    assert math.atan2(d[1, 0], d[0, 0]) == pytest.approx(k * math.radians(0.2))
    # the first revision is the nominal cell: no correction to draw there
    assert build_scene(db, revision=1).corrections == []
