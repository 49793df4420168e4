"""The motion the page plays, from a real run's trajectory file: the joints' poses are the
robot model's FK of the recorded joints, every part is picked and placed once and carried
rigidly by the tool in between, and the steps and marks are the run's."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from robline.cell.db import CellDatabase
from robline.errors import RoblineError
from robline.trajectory.csvio import read_trajectory
from robline.view.motion import GRIP_REACH, motion_of
from robline.view.scene import build_scene

TOL = 1e-6  #: [m] poses stored as float32 agree with FK to this
#: [m] a part let go is drawn this near its hole at most: the robot is drawn by its nominal
#: model at the commanded joints, which the local maps pre-corrected by up to ~2.3 mm on
#: each board (robline.view.motion's docstring)
SLACK = 0.004


@pytest.fixture(scope="module")
def played(scara_run):
    with CellDatabase.open(scara_run.db) as db:
        scene = build_scene(db)
    trajectory = read_trajectory(scara_run.trajectory)
    return scene, trajectory, motion_of(scene, trajectory)


def _pose(x: np.ndarray) -> np.ndarray:
    return pin.XYZQUATToSE3(np.asarray(x, dtype=float)).homogeneous


def test_the_joints_are_where_fk_puts_them(played) -> None:
    scene, trajectory, motion = played
    assert motion.duration == pytest.approx(float(trajectory.t[-1]))
    assert np.all(np.diff(motion.t) > 0)
    k_e = motion.joints.index(scene.tool_joint)
    for n in np.linspace(0, len(motion.t) - 1, 40).astype(int):
        i = int(np.argmin(np.abs(trajectory.t - motion.t[n])))
        T_w_e = scene.T_world_m @ scene.robot.fk(trajectory.q[i])
        np.testing.assert_allclose(_pose(motion.poses[n, k_e]) @ scene.T_joint_e, T_w_e, atol=TOL)


def test_every_part_is_carried_from_its_pick_to_its_hole(played) -> None:
    scene, _, motion = played
    spec_parts = set(scene.parts)
    for part, phases in motion.parts.items():
        assert part in spec_parts
        assert [p.joint for p in phases] == [None, scene.tool_joint, None], part
        lying, held, placed = phases
        # picked: the tool's TCF at the part's top when the suction switched on
        n = int(np.searchsorted(motion.t, held.start))
        T_w_j = _pose(motion.poses[n, motion.joints.index(scene.tool_joint)])
        T_w_tcf = T_w_j @ scene.T_joint_e @ scene.tcf["vacuum"]
        top = lying.T[:3, 3] + lying.T[:3, 2] * scene.part_heights[part]
        assert np.linalg.norm(top - T_w_tcf[:3, 3]) <= GRIP_REACH
        # held rigidly, let go where the tool was
        np.testing.assert_allclose(T_w_j @ held.T, lying.T, atol=TOL)
        assert placed.start > held.start


def test_the_parts_land_in_their_holes(played, scara_run) -> None:
    motion = played[2]
    with CellDatabase.open(scara_run.db) as db:
        for f in db.spec().frames.values():
            part = f.attrs.get("part")
            if f.kind == "target" and part in motion.parts:
                landed = motion.parts[part][-1].T
                miss = np.linalg.norm(landed[:2, 3] - db.resolve("world", f.name)[:2, 3])
                assert miss < SLACK, f"{part} drawn {miss * 1e3:.2f} mm off {f.name}"


def test_the_steps_and_marks_are_the_runs(played) -> None:
    _, trajectory, motion = played
    assert [s.index for s in motion.steps] == sorted({s.index for s in motion.steps})
    assert {s.label for s in motion.steps} == set(trajectory.label)
    kinds = [m.kind for m in motion.marks]
    assert kinds.count("pick") == kinds.count("place") == 6
    assert kinds.count("touch") >= 5  # tcf_z's touch-offs at least


def test_a_motion_of_another_robot_is_refused(played) -> None:
    scene, trajectory, _ = played
    wrong = type(trajectory)(**{**trajectory.__dict__, "q": trajectory.q[:, :3]})
    with pytest.raises(RoblineError, match="joints"):
        motion_of(scene, wrong)
