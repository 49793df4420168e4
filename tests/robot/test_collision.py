"""Collision world: known answers on the SCARA and UR5 cells, held parts, allowed contacts,
moved obstacles, and the shape conventions of `robline.robot.shapes`."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import coal
import numpy as np
import pytest
import trimesh

from robline.cell.db import CellDatabase
from robline.cell.loader import load_cell
from robline.cell.spec import BASE, FLANGE, WORLD, JointSpec
from robline.errors import MeshError, RoblineError
from robline.geometry import inv, pose, rot_x, trans
from robline.robot.collision import (
    CollisionModelError,
    CollisionReport,
    CollisionWorld,
    PathCollision,
)
from robline.robot.ik import make_solver
from robline.robot.model import RobotModel, load_example_robot, load_robot
from robline.robot.shapes import (
    DEFAULT_TOOL_RADIUS,
    mesh_geometry,
    robot_bodies,
    shape_body,
    tool_body,
)

CELLS = Path(__file__).resolve().parents[2] / "cells"

#: signed distances from coal's GJK/EPA agree with the designed ones within [m]
DEPTH_TOL = 1e-5
#: placements computed from poses are exact up to rounding [m]
POSE_TOL = 1e-12
#: a designed path keeps every sample at least this far from a touching contact [m]
TOUCH_TOL = 5e-5
#: a true hull has the mesh's support value in every direction, up to rounding [m]
HULL_TOL = 1e-12

A_BOARD_TOP = 0.020  # cells/*: a_region z 0, a_board centre at 10 mm, 20 mm thick [m]
A_BOARD_XY = (0.350, 0.255)  # the a_board centre in the SCARA cell's world (= base) [m]
DOWN = rot_x(math.pi)  # a TCF orientation with Z pointing down
FLIP = pose(DOWN, (0, 0, 0))  # a tool on a target: its Z along the target's -Z


# ------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def scara_db_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("scara") / "cell.db"
    CellDatabase.create(path, load_cell(CELLS / "scara_assembly.yaml")).close()
    return path


@pytest.fixture(scope="module")
def scara() -> RobotModel:
    spec = load_cell(CELLS / "scara_assembly.yaml")
    return load_robot(spec.robot, spec.base_dir)


@pytest.fixture
def db(scara_db_path: Path) -> Iterator[CellDatabase]:
    with CellDatabase.open(scara_db_path) as d:
        yield d


@pytest.fixture
def world(scara: RobotModel, db: CellDatabase) -> CollisionWorld:
    return CollisionWorld.from_cell(scara, db)


def tcf_q(robot: RobotModel, db: CellDatabase, tool: str, T_m_tcf: np.ndarray) -> np.ndarray:
    """The configuration that puts `tool`'s TCF at `T_m_tcf` (analytic IK)."""
    return make_solver(robot).solve_tcf(T_m_tcf, db.resolve(FLANGE, tool)).q


def over_a_board(height: float) -> np.ndarray:
    """A Z-down TCF pose over the a_board centre, `height` [m] above its top (< 0: inside)."""
    return pose(DOWN, (*A_BOARD_XY, A_BOARD_TOP + height))


# ------------------------------------------------------------------ SCARA cell
def test_objects_and_pair_rules(world: CollisionWorld) -> None:
    kinds = world.objects()
    assert {n for n, k in kinds.items() if k == "link"} == {
        "base_link",
        "link1",
        "link2",
        "quill_link",
        "wrist_link",
    }
    assert {n for n, k in kinds.items() if k == "tool"} == {"camera", "vacuum", "stylus"}
    assert kinds["a_board"] == "fixture" and kinds["chip1"] == "part"
    pairs = set(world.pairs())
    assert {
        ("vacuum", "a_board"),
        ("link2", "wrist_link"),
        ("base_link", "camera"),
        ("quill_link", "table"),
    } <= pairs
    never = [
        ("base_link", "table"),  # both static: the base stands on the table
        ("chip1", "p_board"),
        ("p_board", "table"),  # static vs static
        ("link1", "link2"),
        ("quill_link", "wrist_link"),  # neighbouring links
        ("vacuum", "wrist_link"),
        ("camera", "vacuum"),
    ]  # rigid with the flange
    for a, b in never:
        assert (a, b) not in pairs and (b, a) not in pairs, (a, b)


def test_home_and_high_above_are_free(
    world: CollisionWorld, scara: RobotModel, db: CellDatabase
) -> None:
    home = np.zeros(scara.nq)
    assert not world.collides(home)
    report = world.check(home)
    assert not report and report.pairs == () and str(report) == "no collision"
    high = tcf_q(scara, db, "vacuum", over_a_board(0.100))
    assert world.check_path(np.linspace(home, high, 50)) is None


def test_vacuum_inside_the_board_collides_with_readable_names(
    world: CollisionWorld, scara: RobotModel, db: CellDatabase
) -> None:
    q = tcf_q(scara, db, "vacuum", over_a_board(-0.005))
    assert world.collides(q)
    report = world.check(q)
    # the stylus is mounted 5 mm below the vacuum cup
    assert set(report.pairs) == {("vacuum", "a_board"), ("stylus", "a_board")}
    assert report.involves("vacuum", "a_board") and "vacuum with a_board" in str(report)
    assert world.distance(q, "vacuum", "a_board") == pytest.approx(-0.005, abs=DEPTH_TOL)
    assert world.distance(q, "stylus", "a_board") == pytest.approx(-0.010, abs=DEPTH_TOL)
    q_up = tcf_q(scara, db, "vacuum", over_a_board(0.008))
    assert not world.check(q_up)
    assert world.distance(q_up, "stylus") == pytest.approx(0.003, abs=DEPTH_TOL)


def test_ignore_allow_and_allowing(
    world: CollisionWorld, scara: RobotModel, db: CellDatabase
) -> None:
    q = tcf_q(scara, db, "vacuum", over_a_board(-0.005))
    both = [("vacuum", "a_board"), ("a_board", "stylus")]  # either order names a pair
    assert not world.check(q, ignore=both) and not world.collides(q, ignore=both)
    assert world.check(q, ignore=both[:1]).pairs == (("stylus", "a_board"),)
    assert world.check(q).colliding  # an ignore lasts one query
    world.allow("vacuum", "a_board")
    assert world.check(q).pairs == (("stylus", "a_board"),)
    assert ("vacuum", "a_board") not in world.pairs()
    with world.allowing(("stylus", "a_board")):
        assert not world.collides(q)
        with world.allowing(("stylus", "a_board"), ("table", "a_board")):  # nests; unchecked: no-op
            assert not world.collides(q)
        assert not world.collides(q)
    assert world.check(q).pairs == (("stylus", "a_board"),)
    world.forbid("vacuum", "a_board")
    assert len(world.check(q).pairs) == 2
    with pytest.raises(CollisionModelError, match=r"no collision object named 'vacum'.*vacuum"):
        world.check(q, ignore=[("vacum", "a_board")])
    with pytest.raises(CollisionModelError, match="list of pairs"):
        world.check(q, ignore=("vacuum", "a_board"))  # a bare pair, not a list of pairs


def test_check_path_finds_the_first_colliding_sample(
    world: CollisionWorld, scara: RobotModel, db: CellDatabase
) -> None:
    deep = tcf_q(scara, db, "vacuum", over_a_board(-0.005))
    top = deep.copy()
    top[2] = 0.0  # the quill at the top of its stroke: the same x, y, higher
    Q = np.linspace(top, deep, 101)
    T_e_tip = db.resolve(FLANGE, "stylus")  # the lowest point of the tools
    z_tip = np.array([(scara.fk(q) @ T_e_tip)[2, 3] for q in Q])
    assert np.min(np.abs(z_tip - A_BOARD_TOP)) > TOUCH_TOL  # no sample just touches
    hit = world.check_path(Q)
    assert hit is not None
    assert hit.index == int(np.argmax(z_tip < A_BOARD_TOP))
    np.testing.assert_array_equal(hit.q, Q[hit.index])
    assert hit.report.pairs == (("stylus", "a_board"),)
    assert world.check_path(Q, ignore=[("stylus", "a_board"), ("vacuum", "a_board")]) is None
    with pytest.raises(CollisionModelError, match=r"\(N, 4\)"):
        world.check_path(Q[:, :3])


def hit_at(hit: PathCollision | None) -> tuple[int, CollisionReport] | None:
    """A path's first collision as its sample and pairs (None: free)."""
    return None if hit is None else (hit.index, hit.report)


def test_a_path_asked_again_is_answered_for_the_world_as_it_is_now(
    scara: RobotModel, tmp_path: Path
) -> None:
    """check_path keeps its answers while nothing changes; every change of the world (a
    body switched off, a pair allowed, a board moved, a part carried, the margin) asks
    again."""
    path = tmp_path / "cell.db"
    with CellDatabase.create(path, load_cell(CELLS / "scara_assembly.yaml")) as db:
        world = CollisionWorld.from_cell(scara, db, tools=["vacuum"])
        low, high = (tcf_q(scara, db, "vacuum", over_a_board(h)) for h in (-0.005, 0.030))
        Q = np.linspace(high, low, 60)
        first = world.check_path(Q)
        assert first is not None and first.report.pairs == (("vacuum", "a_board"),)
        at = hit_at(first)
        assert hit_at(world.check_path(Q)) == hit_at(world.check_path(Q, dense=True)) == at
        world.enable("a_board", False)
        assert world.check_path(Q) is None
        world.enable("a_board")
        assert hit_at(world.check_path(Q)) == at
        world.allow("vacuum", "a_board")
        assert world.check_path(Q) is None
        world.forbid("vacuum", "a_board")
        assert hit_at(world.check_path(Q)) == at
        with world.allowing(("vacuum", "a_board")):
            assert world.check_path(Q) is None
        assert world.check_path(Q, ignore=[("vacuum", "a_board")]) is None
        assert hit_at(world.check_path(Q)) == at
        free = Q[:20]  # the board's top 30 mm below the cup at most
        assert world.check_path(free) is None
        world.margin = 0.040  # [m]: nearer than this counts
        world._make_data()  # the margin reaches the pairs' requests as `from_cell` sets it
        assert world.check_path(free) is not None
        world.margin = 0.0
        world._make_data()
        assert world.check_path(free) is None
        db.set_frame("a_board", db.frame("a_board").T @ trans(0, 0, 0.050), "test: higher")
        world.update_static_poses(db)  # the board 50 mm higher: the free part hits it
        assert world.check_path(free) is not None


def test_attach_and_detach_a_part(scara: RobotModel, db: CellDatabase) -> None:
    world = CollisionWorld.from_cell(scara, db, tools=["camera", "vacuum"])  # no stylus
    T_m_grip = db.resolve(BASE, "chip1_grip")  # the top centre of chip1 (4 mm high)
    q_in = tcf_q(scara, db, "vacuum", T_m_grip @ trans(0, 0, -0.001) @ FLIP)
    assert world.check(q_in).pairs == (("vacuum", "chip1"),)  # the cup 1 mm into the part
    T_m_tcf = T_m_grip @ FLIP
    T_e_part = db.resolve(FLANGE, "vacuum") @ inv(T_m_tcf) @ db.resolve(BASE, "chip1")
    world.attach("chip1", T_e_part)
    assert world.held == ("chip1",)
    # held: the part left its place (no vacuum-chip1 pair), it rides 1 mm into the board
    assert world.check(q_in).pairs == (("chip1", "p_board"),)
    assert not world.check(tcf_q(scara, db, "vacuum", over_a_board(0.100)))  # in the air
    q_low = tcf_q(scara, db, "vacuum", over_a_board(0.002))  # the part's bottom 2 mm inside
    assert world.check(q_low).pairs == (("chip1", "a_board"),)
    assert world.distance(q_low, "chip1", "a_board") == pytest.approx(-0.002, abs=DEPTH_TOL)
    assert not world.check(q_low, ignore=[("chip1", "a_board")])
    with pytest.raises(CollisionModelError, match="already held"):
        world.attach("chip1", T_e_part)

    T_world_hole = db.resolve(WORLD, "hole1")
    world.detach("chip1", T_world_hole)
    assert world.held == ()
    T_m_top = db.resolve(BASE, "hole1") @ trans(0, 0, 0.004 - 0.001)
    q_hole = tcf_q(scara, db, "vacuum", T_m_top @ FLIP)
    assert world.check(q_hole).pairs == (("vacuum", "chip1"),)  # it stands in hole1 now
    assert not world.check(q_in)  # and no more at its old place
    world.update_static_poses(db)  # keeps the pose given to detach
    assert world.check(q_hole).pairs == (("vacuum", "chip1"),)
    world.update_static_poses(db, keep_placed=False)  # back to the database's pose
    assert not world.check(q_hole)
    assert world.check(q_in).pairs == (("vacuum", "chip1"),)
    with pytest.raises(CollisionModelError, match="not held"):
        world.detach("chip1", T_world_hole)
    with pytest.raises(CollisionModelError, match="no part named 'a_board'"):
        world.attach("a_board", T_e_part)


def test_update_static_poses_moves_an_obstacle(scara: RobotModel, tmp_path: Path) -> None:
    path = tmp_path / "cell.db"
    with CellDatabase.create(path, load_cell(CELLS / "scara_assembly.yaml")) as db:
        world = CollisionWorld.from_cell(scara, db, tools=["vacuum"])
        q = tcf_q(scara, db, "vacuum", over_a_board(0.030))
        assert not world.collides(q)
        T = db.frame("a_board").T @ trans(0, 0, 0.050)  # the board 50 mm higher
        db.set_frame("a_board", T, "test: a calibration moved the board")
        assert not world.collides(q)  # not re-read yet
        world.update_static_poses(db)
        assert world.check(q).pairs == (("vacuum", "a_board"),)
        assert world.distance(q, "vacuum", "a_board") == pytest.approx(-0.020, abs=DEPTH_TOL)


def test_update_tool_poses_follows_a_calibrated_tcf(scara: RobotModel, tmp_path: Path) -> None:
    path = tmp_path / "cell.db"
    with CellDatabase.create(path, load_cell(CELLS / "scara_assembly.yaml")) as db:
        world = CollisionWorld.from_cell(scara, db, tools=["vacuum"])
        q = tcf_q(scara, db, "vacuum", over_a_board(0.010))
        assert world.distance(q, "vacuum", "a_board") == pytest.approx(0.010, abs=DEPTH_TOL)
        db.set_frame("vacuum", db.frame("vacuum").T @ trans(0, 0, 0.015), "test: longer tool")
        world.update_tool_poses(db)
        assert world.check(q).pairs == (("vacuum", "a_board"),)  # now 5 mm into the board
        assert world.distance(q, "vacuum", "a_board") == pytest.approx(-0.005, abs=DEPTH_TOL)


def test_margin_counts_near_objects_as_colliding(scara: RobotModel, db: CellDatabase) -> None:
    q = tcf_q(scara, db, "vacuum", over_a_board(0.008))
    assert not CollisionWorld.from_cell(scara, db, tools=["vacuum"]).collides(q)
    near = CollisionWorld.from_cell(scara, db, margin=0.010, tools=["vacuum"])
    assert near.check(q).pairs == (("vacuum", "a_board"),)
    with pytest.raises(CollisionModelError, match="margin"):
        CollisionWorld.from_cell(scara, db, margin=-0.001)


def test_bad_queries_raise_robline_errors(
    world: CollisionWorld, scara: RobotModel, db: CellDatabase
) -> None:
    assert issubclass(CollisionModelError, RoblineError)
    with pytest.raises(CollisionModelError, match="4 joint values"):
        world.collides(np.zeros(6))
    with pytest.raises(CollisionModelError, match="no collision object named 'gripper'"):
        world.distance(np.zeros(4), "gripper", "table")
    with pytest.raises(CollisionModelError, match="no collision object named 'nothing'"):
        world.enable("nothing")
    with pytest.raises(CollisionModelError, match=r"no tool named 'table'.*camera"):
        CollisionWorld.from_cell(scara, db, tools=["table"])


# ------------------------------------------------------------------ UR5 cell
@pytest.fixture(scope="module")
def ur5_world(tmp_path_factory: pytest.TempPathFactory) -> CollisionWorld:
    spec = load_cell(CELLS / "ur5_assembly.yaml")
    path = tmp_path_factory.mktemp("ur5") / "cell.db"
    with CellDatabase.create(path, spec) as db:
        return CollisionWorld.from_cell(load_robot(spec.robot, spec.base_dir), db)


def test_ur5_forearm_through_the_table_collides(ur5_world: CollisionWorld) -> None:
    upright = np.array([0, -math.pi / 2, 0, -math.pi / 2, 0, 0])
    assert not ur5_world.check(upright)
    down = np.array([0, 0, math.pi / 2, 0, 0, 0])  # upper arm level, forearm straight down
    report = ur5_world.check(down)
    assert report.involves("forearm_link", "table")
    assert all(a.endswith("_link") for a, _ in report.pairs)


def test_ur5_self_collision_of_a_folded_arm(ur5_world: CollisionWorld) -> None:
    folded = np.array([0, -math.pi / 2, 2.8, 0, 0, 0])  # the wrist folded onto the upper arm
    report = ur5_world.check(folded)
    assert report.involves("upper_arm_link", "wrist_2_link")
    assert report.involves("upper_arm_link", "camera")  # tools count too
    assert not report.involves("upper_arm_link", "forearm_link")  # neighbours: never checked


def test_ur5_deep_overlap_that_plain_gjk_misses_is_reported(ur5_world: CollisionWorld) -> None:
    # coal 3.0.3's collision-only GJK ends at ~1e-6 m here and calls the pair free: the
    # world's GJK_SLACK makes it collide (found by comparing with signed distances)
    q = np.array(
        [
            0.9465437251820576,
            -4.438858029650561,
            1.4059756127209377,
            -1.1833675935200496,
            -0.05533522085653519,
            5.375221890249829,
        ]
    )
    assert ur5_world.distance(q, "base_link", "upper_arm_link") < -0.002
    assert ur5_world.check(q).involves("base_link", "upper_arm_link")


def test_ur5_link_hulls_are_true_convex_hulls(ur5_world: CollisionWorld) -> None:
    robot = ur5_world.robot
    meshes = robot_bodies(robot.model, robot.urdf, hulls=False)
    hulls = robot_bodies(robot.model, robot.urdf, hulls=True)
    directions = np.random.default_rng(3).normal(size=(500, 3))
    n_hulls = 0
    for mesh, hull in zip(meshes, hulls):
        assert (mesh.link, mesh.joint) == (hull.link, hull.joint)
        if not isinstance(mesh.geometry, coal.BVHModelBase):
            continue
        assert isinstance(hull.geometry, coal.ConvexBase)
        v = np.array(mesh.geometry.vertices())
        p = np.array(hull.geometry.points())
        assert len(p) < len(v)
        np.testing.assert_allclose(
            (p @ directions.T).max(0), (v @ directions.T).max(0), atol=HULL_TOL
        )
        n_hulls += 1
    assert n_hulls == 7  # base, shoulder, upper arm, forearm, three wrists


def test_reduced_model_carries_locked_links_on_their_joint() -> None:
    joints = [
        JointSpec(n, None, None, 3.0, 10.0, 100.0)
        for n in ("shoulder_pan_joint", "shoulder_lift_joint")
    ]
    robot = load_example_robot("ur5", "tool0", joints)  # elbow and wrists locked at 0
    links = robot_bodies(robot.model, robot.urdf)
    on = {b.link: robot.model.names[b.joint] for b in links}
    assert on["forearm_link"] == on["wrist_3_link"] == "shoulder_lift_joint"
    world = CollisionWorld(robot, links, {}, {}, np.eye(4))
    pairs = set(world.pairs())
    assert ("base_link", "forearm_link") in pairs  # joints 0 and 2
    assert not any({"forearm_link", "wrist_1_link"} == set(p) for p in pairs)  # one rigid body
    q = np.array([0.0, math.pi / 2])  # the stretched arm swung down through its base
    assert world.check(q).involves("base_link")


# ------------------------------------------------------------------ shapes
def test_shape_placement_conventions() -> None:
    board = shape_body({"box": [0.2, 0.15, 0.02]}, "centre")
    np.testing.assert_allclose(board.T_frame_geom, np.eye(4), atol=POSE_TOL)
    assert isinstance(board.geometry, coal.Box)
    part = shape_body({"cylinder": {"radius": 0.006, "height": 0.020}}, "bottom")
    np.testing.assert_allclose(part.T_frame_geom[:3, 3], [0, 0, 0.010], atol=POSE_TOL)
    ball = shape_body({"sphere": {"radius": 0.01}}, "bottom")
    np.testing.assert_allclose(ball.T_frame_geom[:3, 3], [0, 0, 0.010], atol=POSE_TOL)
    for bad in (
        {"box": [0.1, 0.0, 0.1]},
        {"cone": {"radius": 1}},
        {"box": [1, 1, 1], "sphere": 1},
        {"cylinder": {"radius": 0.1}},
    ):
        with pytest.raises(CollisionModelError):
            shape_body(bad)


def test_tool_bodies_hang_from_the_flange_face() -> None:
    T_e_cam = pose(np.eye(3), (-0.046, -0.088, 0.150))  # TCF at the object plane
    cam = tool_body(T_e_cam, {"cylinder": {"radius": 0.020, "height": 0.090}})
    np.testing.assert_allclose(cam.T_frame_geom[:3, 3], [-0.046, -0.088, 0.045], atol=POSE_TOL)
    vac = tool_body(pose(np.eye(3), (-0.054, -0.017, 0.130)))  # no shape: flange face to TCF
    assert isinstance(vac.geometry, coal.Cylinder)
    assert vac.geometry.radius == DEFAULT_TOOL_RADIUS
    assert vac.geometry.halfLength == pytest.approx(0.065, abs=POSE_TOL)
    np.testing.assert_allclose(vac.T_frame_geom[:3, 3], [-0.054, -0.017, 0.065], atol=POSE_TOL)


def test_meshes_stay_meshes_unless_a_hull_is_asked(tmp_path: Path) -> None:
    ell = trimesh.util.concatenate(
        [  # an L in the XY plane, 20 mm thick (vertices in mm)
            trimesh.creation.box(bounds=[[0, 0, 0], [100, 20, 20]]),
            trimesh.creation.box(bounds=[[0, 0, 0], [20, 100, 20]]),
        ]
    )
    path = tmp_path / "ell.stl"
    ell.export(path)
    ball, at_notch = coal.Sphere(0.005), coal.Transform3s(np.eye(3), np.array([0.05, 0.05, 0.01]))
    for hull, expected in ((False, 0.025), (True, None)):
        geometry = mesh_geometry(path, hull)
        d = coal.distance(
            geometry,
            coal.Transform3s(),
            ball,
            at_notch,
            coal.DistanceRequest(),
            coal.DistanceResult(),
        )
        if expected is None:
            assert d < 0  # the hull fills the notch of the L
        else:
            assert d == pytest.approx(expected, abs=DEPTH_TOL)  # the mesh keeps it free
    body = shape_body({"mesh": "ell.stl"}, "bottom", base_dir=tmp_path)
    np.testing.assert_allclose(body.T_frame_geom, np.eye(4), atol=POSE_TOL)  # frame coordinates
    with pytest.raises(CollisionModelError, match="not found"):
        mesh_geometry(tmp_path / "missing.stl")


# ------------------------------------------------------------------ mesh shapes in a world
BLOCK6 = "    xyz: [140, 90, 0]\n    shape: {box: [10, 10, 15]}"  # cells/scara_assembly.yaml


def mesh_world(
    tmp_path: Path, scara: RobotModel, mesh: trimesh.Trimesh, mesh_hulls: bool = False
) -> tuple[CollisionWorld, CellDatabase]:
    """The SCARA cell with block6's box replaced by `mesh` (vertices in mm, in its frame)."""
    text = (CELLS / "scara_assembly.yaml").read_text()
    assert text.count(BLOCK6) == 1
    mesh.export(tmp_path / "block6.stl")
    (tmp_path / "scara").symlink_to(CELLS / "scara")
    (tmp_path / "cell.yaml").write_text(
        text.replace(BLOCK6, "    xyz: [140, 90, 0]\n    shape: {mesh: block6.stl}")
    )
    db = CellDatabase.create(tmp_path / "cell.db", load_cell(tmp_path / "cell.yaml"))
    return CollisionWorld.from_cell(scara, db, mesh_hulls=mesh_hulls), db


def on_block6(
    scara: RobotModel, db: CellDatabase, x: float, z: float, tool: str = "vacuum"
) -> np.ndarray:
    """The configuration that puts `tool` Z down at (x, 0, z) [m] of block6's frame."""
    return tcf_q(scara, db, tool, db.resolve(BASE, "block6") @ trans(x, 0.0, z) @ FLIP)


@pytest.mark.parametrize("hull", [False, True], ids=["bvh", "hull"])
def test_a_mesh_part_collides_and_clears_in_the_world(
    tmp_path: Path, scara: RobotModel, hull: bool
) -> None:
    # block6's own box as a mesh in mm, bottom centre on its frame: the same answers as the box
    box = trimesh.creation.box(bounds=[[-5, -5, 0], [5, 5, 15]])
    world, db = mesh_world(tmp_path, scara, box, hull)
    with db:
        inside, above = on_block6(scara, db, 0.0, 0.010), on_block6(scara, db, 0.0, 0.023)
        assert world.collides(inside)  # the cup 5 mm into the block (was coal's RuntimeError)
        report = world.check(inside)
        assert report.involves("vacuum", "block6") and report.involves("stylus", "block6")
        assert world.check_path(np.stack([above, inside])).index == 1
        assert not world.check(above)  # the stylus tip 3 mm over the top face
        assert world.distance(above, "stylus", "block6") == pytest.approx(0.003, abs=DEPTH_TOL)
        # the held mesh part: 5 mm into the a_board, then 5 mm above it
        T_e_grip = db.resolve(FLANGE, "vacuum") @ inv(FLIP)  # the grip target on the cup
        world.attach("block6", T_e_grip @ inv(db.resolve("block6", "block6_grip")))
        down = tcf_q(scara, db, "vacuum", over_a_board(0.010))
        assert world.check(down).involves("block6", "a_board")
        assert not world.check(tcf_q(scara, db, "vacuum", over_a_board(0.020)))


def test_a_mesh_stays_in_its_own_coordinates(tmp_path: Path, scara: RobotModel) -> None:
    # a block off the frame's Z axis (x in [20, 30] mm): not re-centred on the frame
    off = trimesh.creation.box(bounds=[[20, -5, 0], [30, 5, 15]])
    world, db = mesh_world(tmp_path, scara, off)
    with db:
        assert not world.check(on_block6(scara, db, 0.0, 0.010))  # over the frame origin: free
        assert world.check(on_block6(scara, db, 0.025, 0.010)).involves("vacuum", "block6")
        assert world.distance(
            on_block6(scara, db, 0.025, 0.023), "stylus", "block6"
        ) == pytest.approx(0.003, abs=DEPTH_TOL)


def test_mesh_vertices_are_millimetres(tmp_path: Path) -> None:
    trimesh.creation.box(bounds=[[-5, -5, 0], [5, 5, 15]]).export(tmp_path / "b.stl")
    v = np.array(shape_body({"mesh": "b.stl"}, "bottom", base_dir=tmp_path).geometry.vertices())
    np.testing.assert_allclose(v.min(axis=0), [-0.005, -0.005, 0.0], atol=POSE_TOL)
    np.testing.assert_allclose(v.max(axis=0), [0.005, 0.005, 0.015], atol=POSE_TOL)


@pytest.mark.parametrize(
    "content", [b"", b"hello, not a mesh\n", b"\0" * 84], ids=["empty", "garbage", "no triangles"]
)
def test_an_empty_or_unreadable_mesh_is_a_robline_error(tmp_path: Path, content: bytes) -> None:
    (tmp_path / "bad.stl").write_bytes(content)
    for hull in (False, True):
        with pytest.raises(MeshError, match=r"bad.stl") as info:
            mesh_geometry(tmp_path / "bad.stl", hull)
        assert isinstance(info.value, CollisionModelError) and isinstance(info.value, RoblineError)
    (tmp_path / "bad.xyz").write_text("solid\n")
    with pytest.raises(MeshError, match="cannot read mesh"):
        shape_body({"mesh": "bad.xyz"}, base_dir=tmp_path)
