"""camera_tcf with method: pose in the UR5's virtual cell, against the truth: the whole
camera pose from the dot grid in tilted views; the dots told apart by the pattern; a
refused run changes nothing; a SCARA is refused, naming what it can observe."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.stages import Rig, cell_spec, scara_spec

from robline.calibration.base import apply_correction
from robline.calibration.registry import get_stage, result_of
from robline.calibration.tcf.pose_plan import plan_pose
from robline.calibration.tcf.pose_stage import match_dots
from robline.errors import CalibrationError

#: a shorter run for CI (the stage's default is 30 views)
QUICK = {"method": "pose", "views": 15}
#: the whole pose's accuracy on an accurate arm (its kinematic errors off) from 15 views
#: [m], [rad]: x, y within a few um, z (the blur's) and the angles
XY_TOL = 0.01e-3
Z_TOL = 0.05e-3
THETA_TOL = math.radians(0.03)
TILT_TOL = math.radians(0.02)


def errors(T: np.ndarray, T_true: np.ndarray) -> tuple[float, float, float, float]:
    """|dx, dy| [m], |dz| [m], theta [rad], the tilt of Z [rad] of `T` against `T_true`."""
    d = T[:3, 3] - T_true[:3, 3]
    R = T_true[:3, :3].T @ T[:3, :3]
    tilt = math.acos(min(1.0, float(T[:3, 2] @ T_true[:3, 2])))
    return float(np.abs(d[:2]).max()), abs(float(d[2])), abs(math.atan2(R[1, 0], R[0, 0])), tilt


@pytest.mark.parametrize("seed", [1, 2])
def test_the_whole_pose_against_the_truth(tmp_path, seed) -> None:
    """Every component of the true camera (off by up to 0.3 mm, 0.2 mm in z, 0.3 deg about
    Z and tilted up to 0.3 deg each way) recovered, straight after db init; the nominal
    one is far off; the revision reads back as the pose's result."""
    rig = Rig(tmp_path, cell_spec("ur5_assembly", robot_errors=False), seed, parked=True)
    T_true, T_nominal = rig.true_T_e_tcf("camera"), rig.robot.T_e_tcf("camera")
    c = get_stage("camera_tcf").run(QUICK, rig.context())
    dxy, dz, dth, dtilt = errors(c.changes["camera"], T_true)
    assert dxy < XY_TOL and dz < Z_TOL and dth < THETA_TOL and dtilt < TILT_TOL, (
        dxy * 1e3,
        dz * 1e3,
        math.degrees(dth),
        math.degrees(dtilt),
    )
    assert max(errors(T_nominal, T_true)) > 10 * XY_TOL  # there was something to find
    r = c.result
    assert len(r.readings) == 15 and len(r.dots) == 12
    assert sum(len(v.read) for v in r.readings) >= 0.9 * 15 * 12
    apply_correction(rig.db, c)
    assert np.allclose(rig.db.resolve("flange", "camera"), c.changes["camera"])
    back = result_of(rig.db.history()[-1].data)
    assert back is not None and type(back) is type(r) and np.allclose(back.new, r.new)


def test_a_refused_run_changes_nothing(tmp_path) -> None:
    """The shipped UR5 with its kinematic errors: the fit absorbs the arm's error, its
    uncertainty says so, and a tight gate refuses it, the database as it was."""
    rig = Rig(tmp_path, cell_spec("ur5_assembly"), 0, parked=True)
    head = rig.db.head()
    with pytest.raises(CalibrationError, match="correction rejected, the database is unchanged"):
        get_stage("camera_tcf").run({**QUICK, "max_std": {"xy": 0.001}}, rig.context())
    assert rig.db.head() == head


def test_a_scara_is_refused_naming_what_it_observes(tmp_path) -> None:
    rig = Rig(tmp_path, scara_spec(), 0)
    with pytest.raises(CalibrationError, match=r"cannot tilt its camera.*x, y, theta.*tcf_z"):
        get_stage("camera_tcf").check({"method": "pose"}, rig.context(controller=False))


def test_the_plan_keeps_every_dot_in_view_and_tilts_the_views(tmp_path) -> None:
    rig = Rig(tmp_path, cell_spec("ur5_assembly"), 0, parked=True)
    s = plan_pose(QUICK, rig.context(controller=False))
    half = np.array(s.model.field_of_view) / 2
    tilts = []
    for w in s.views:
        assert np.all(np.abs(w.predicted) < half)
        z = rig.robot.fk_tcf(w.q, "camera")[:3, 2]
        tilts.append(math.degrees(math.acos(-z[2])))
    assert min(tilts) > 18 and max(tilts) < 32
    with pytest.raises(CalibrationError, match="has no frame 'nowhere'"):
        plan_pose({**QUICK, "pattern": "nowhere"}, rig.context(controller=False))
    with pytest.raises(CalibrationError, match="unknown option"):
        plan_pose({**QUICK, "move": 8}, rig.context(controller=False))


def test_dots_are_told_apart_by_the_pattern() -> None:
    """A grid seen shifted by more than its spacing: each dot still its own blob; a dot
    out of view is -1; a single dot in view of a regular grid is ambiguous."""
    grid = np.array([[i * 50.0, j * 50.0] for j in range(3) for i in range(4)])
    seen = grid[1:] + np.array(
        [63.0, -12.0]
    )  # the first dot out of view, the robot 1.3 spacings off
    rng = np.random.default_rng(3)
    order = rng.permutation(len(seen))
    match = match_dots(seen[order], grid, 10.0)
    assert match[0] == -1
    assert [order[m] for m in match[1:]] == list(range(len(seen)))
    with pytest.raises(CalibrationError, match="do not tell where the pattern lies"):
        match_dots(grid[:1] + 63.0, grid, 10.0)
