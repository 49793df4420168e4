"""The tablet_tcf and tcf_z stages in the virtual cell, against the truth."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from helpers.stages import Rig, scara_spec

from robline.calibration.base import apply_correction
from robline.calibration.registry import get_stage
from robline.errors import CalibrationError

#: a short tablet run for CI: 3 repeats + 4 extras per probe turn
QUICK = {"repeats": 3, "extra": 4}
#: the vacuum TCF x, y from the tablet with the probe averaging, robot errors off [m]
TABLET_XY_TOL = 0.02e-3
#: a single probe turn's fit of 13 readings: about 0.006 mm per axis, 4 sigma [m]
MISALIGNMENT_TOL = 0.025e-3
#: z by touch-off (trip noise and repeatability) and by focus, robot errors off [m]
Z_VAC_TOL = 0.02e-3
Z_CAM_TOL = 0.06e-3
#: the tablet's face by one touch-off (the robot's repeatability, sigma 0.008 mm: 4 sigma) [m]
FACE_TOL = 0.035e-3


def xy_error(rig: Rig, T_new: np.ndarray, tool: str) -> float:
    return float(np.hypot(*(T_new[:2, 3] - rig.true_T_e_tcf(tool)[:2, 3])))


def probe_axis_error(rig: Rig, T_new: np.ndarray, tool: str = "vacuum") -> float:
    """How far [m] the probe's centre on `T_new` lies from where the TRUE tool carries it
    (the probe on the tool's axis, as the database mounts it): what the tablet can see."""
    T_tool_probe = rig.db.resolve(tool, "stylus")
    seen = (rig.true_T_e_tcf(tool) @ T_tool_probe)[:2, 3]
    return float(np.hypot(*((T_new @ T_tool_probe)[:2, 3] - seen)))


@pytest.mark.parametrize("seed", [1, 2])
def test_tablet_tcf_finds_the_tool_axis_through_the_probe_misalignment(tmp_path, seed) -> None:
    rig = Rig(tmp_path, scara_spec(robot_errors=False), seed)
    c = get_stage("tablet_tcf").run(QUICK, rig.context())
    assert probe_axis_error(rig, c.changes["vacuum"]) < TABLET_XY_TOL
    # the tablet reads the stylus 5 mm beyond the cup: a cup mounted askew (each tilt
    # within +-tilt_max) is off the probe's centre by up to 5 mm x the tilt, unseen
    askew = 5e-3 * math.hypot(1.0, 1.0) * math.tan(rig.cell.truth.config.tools.tilt_max)
    assert xy_error(rig, c.changes["vacuum"], "vacuum") < TABLET_XY_TOL + askew
    # one probe turn alone is off by the interface misalignment (uniform within +-0.05 mm),
    # which the two turns measure
    single = get_stage("tablet_tcf").run({**QUICK, "turn_probe": False}, rig.context())
    true_mis = rig.cell.truth.probe_misalignment["stylus"][:2]
    assert np.allclose(c.result.misalignment, true_mis, atol=MISALIGNMENT_TOL)
    assert probe_axis_error(rig, single.changes["vacuum"]) == pytest.approx(
        np.hypot(*true_mis), abs=MISALIGNMENT_TOL
    )
    # the fit uses the readings at the tablet point: configurations 1, 3 and the extras
    assert len(c.result.readings) == 2 * (3 * 3 + 4) and c.result.lsq.n == 2 * (3 * 2 + 4)
    rev = apply_correction(rig.db, c)
    assert rig.db.history()[-1].data["stage"] == "tablet_tcf" and rev == 2
    # the stylus rides on the vacuum TCF: it moved with it
    assert np.allclose(rig.db.resolve("flange", "stylus")[:2, 3], c.changes["vacuum"][:2, 3])


def test_tablet_refuses_a_move_off_the_active_area_before_motion(tmp_path) -> None:
    rig = Rig(tmp_path, scara_spec(), 0)
    with pytest.raises(CalibrationError, match="beyond the active area"):
        get_stage("tablet_tcf").run({"move": 80}, rig.context())
    with pytest.raises(CalibrationError, match="too small"):
        get_stage("tablet_tcf").run({"angle": 1}, rig.context())
    assert rig.cell.log == []


def test_tcf_z_touches_off_and_focuses(tmp_path) -> None:
    rig = Rig(tmp_path, scara_spec(robot_errors=False), 3)
    c = get_stage("tcf_z").run({}, rig.context())
    z_vac, z_cam = c.changes["vacuum"][2, 3], c.changes["camera"][2, 3]
    assert abs(z_vac - rig.true_T_e_tcf("vacuum")[2, 3]) < Z_VAC_TOL
    assert abs(z_cam - rig.true_T_e_tcf("camera")[2, 3]) < Z_CAM_TOL
    assert len(c.result.touch_heights) == 5
    # x, y and the rotation are kept
    for tool in ("vacuum", "camera"):
        old = rig.db.resolve("flange", tool)
        assert np.allclose(c.changes[tool][:3, :3], old[:3, :3])
        assert np.allclose(c.changes[tool][:2, 3], old[:2, 3])


def test_tcf_z_with_a_given_z_vac_skips_the_touch(tmp_path) -> None:
    rig = Rig(tmp_path, scara_spec(), 0)
    c = get_stage("tcf_z").run({"z_vac": 130.1, "camera": "none"}, rig.context())
    assert c.changes["vacuum"][2, 3] == pytest.approx(0.1301) and "camera" not in c.changes
    assert rig.cell.log == []


def test_tcf_z_without_a_surface_in_reach_changes_nothing(tmp_path) -> None:
    rig = Rig(tmp_path, scara_spec(), 0)
    with pytest.raises(CalibrationError, match="found no surface"):  # 30 mm off the plate:
        get_stage("tcf_z").run(
            {
                "offset": [60, 0],
                "overtravel": 1,  # the table is 4 mm lower
                "camera": "none",
            },
            rig.context(),
        )
    assert rig.db.head() == 1


def test_tcf_z_with_a_caliper_z_vac_still_touches_for_the_camera(tmp_path) -> None:
    rig = Rig(tmp_path, scara_spec(robot_errors=False), 3)
    z_true = rig.true_T_e_tcf("vacuum")[2, 3]
    c = get_stage("tcf_z").run({"z_vac": f"{z_true * 1e3} mm"}, rig.context())
    assert c.changes["vacuum"][2, 3] == pytest.approx(z_true, abs=1e-12)  # written as given
    assert len(c.result.touch_heights) == 5  # Z_LJF1 for Z_cam = Z_vac + Z_LJF2 - Z_LJF1
    assert abs(c.changes["camera"][2, 3] - rig.true_T_e_tcf("camera")[2, 3]) < Z_CAM_TOL


def _off_in_height(tmp_path, quill: float) -> Rig:
    """A SCARA whose quill stands `quill` [mm] off its zero (the robot that far off in
    height everywhere), stated as accurate to 4 mm (so the stages search that far)."""
    cell = scara_spec(robot_errors=False, robot={"joint_offsets": {"quill": quill}})
    robot = dataclasses.replace(cell.spec.robot, pose_accuracy=4e-3)
    return Rig(
        tmp_path, dataclasses.replace(cell, spec=dataclasses.replace(cell.spec, robot=robot)), 3
    )


@pytest.mark.parametrize("quill", [3.5, -3.5])
def test_a_robot_off_in_height_is_found_first(tmp_path, quill) -> None:
    rig = _off_in_height(tmp_path, quill)
    # the tablet: at `hover` above the face as the database has it, the stylus is out of
    # the tablet's reading band (5 mm above, 1 mm below)...
    with pytest.raises(CalibrationError, match=r"above its reading height|presses into"):
        get_stage("tablet_tcf").run({**QUICK, "touch": False}, rig.context())
    # ...so with the tool's z not yet calibrated, the stylus touches the face first
    c = get_stage("tablet_tcf").run(QUICK, rig.context())
    tool_dz = rig.true_T_e_tcf("stylus")[2, 3] - rig.db.resolve("flange", "stylus")[2, 3]
    assert c.result.settings.face_shift == pytest.approx(-quill * 1e-3 + tool_dz, abs=FACE_TOL)
    assert probe_axis_error(rig, c.changes["vacuum"]) < TABLET_XY_TOL
    # tcf_z: the focus scan (+-6 mm) centred where the touch-offs put the object plane
    z = get_stage("tcf_z").run({}, rig.context())
    centre = float(np.mean(z.result.focus_dz))
    assert abs(centre + quill * 1e-3) <= 0.25e-3  # whole 0.5 mm steps
    dz = z.changes["camera"][2, 3] - z.changes["vacuum"][2, 3]
    true_dz = rig.true_T_e_tcf("camera")[2, 3] - rig.true_T_e_tcf("vacuum")[2, 3]
    assert abs(dz - true_dz) < Z_CAM_TOL
    # once tcf_z has written the tool's z, the tablet no longer touches first
    apply_correction(rig.db, z)
    again = get_stage("tablet_tcf").run(QUICK, rig.context())
    assert again.result.settings.face_shift is None
